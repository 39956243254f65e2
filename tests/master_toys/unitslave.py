"""The base of the master toys and stand-ins: pythonfmu 0.7.0 declares no units, so
`UnitSlave.to_xml` writes each Real variable's unit (`unit(name)`, from `UNITS`) into the
model description. Every toy FMU ships this file beside its script (the builders pass it
as a pythonfmu project file: tests/conftest.py toy_fmu, benchmarks/scenario.py).
"""

from pythonfmu import Fmi2Slave


class UnitSlave(Fmi2Slave):
    UNITS: dict[str, str] = {}

    def unit(self, name: str) -> str | None:
        """The unit of the Real variable `name`, None for none."""
        return self.UNITS.get(name)

    def to_xml(self, model_options=dict()):  # noqa: B006 - pythonfmu's signature
        root = super().to_xml(model_options)
        for sv in root.iter("ScalarVariable"):
            real = sv.find("Real")
            unit = self.unit(sv.get("name"))
            if real is not None and unit:
                real.set("unit", unit)
        return root

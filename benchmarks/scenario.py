"""Which rectangle to time: the real three-FMU mission, or (while the IgcController FMU
is not built) the same file with the open-loop trim stand-in as controller."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECTANGLE = ROOT / "scenarios" / "rectangle.toml"
STANDIN_SRC = ROOT / "tests" / "master_toys" / "standin_igc.py"
STANDIN_BASE = STANDIN_SRC.with_name("unitslave.py")  # what the stand-in imports


def real_controller_available(fmu_dir: Path) -> str | None:
    """None when the real controller can be timed, else the reason it cannot."""
    if not (fmu_dir / "IgcController.fmu").is_file():
        return f"{fmu_dir / 'IgcController.fmu'} not built"
    if importlib.util.find_spec("mavigc.components.igc.law") is None:
        return "mavigc.components.igc.law missing"
    try:
        from mavigc.components.igc.law import load_law_params

        load_law_params()
    except Exception as exc:  # gains missing or invalid
        return f"controller law not loadable: {exc}"
    return None


def scenario_for_bench(fmu_dir: Path, work: Path) -> tuple[Path, str]:
    """(scenario path, controller label). Writes a stand-in variant under `work` if needed."""
    reason = real_controller_available(fmu_dir)
    text = RECTANGLE.read_text()
    text = text.replace("[plant.parameters]",
                        f'[plant]\nfmu = "{fmu_dir / "MavPlant.fmu"}"\n\n[plant.parameters]')
    text = text.replace("[supervisor]\n",
                        f'[supervisor]\nfmu = "{fmu_dir / "WaypointSupervisor.fmu"}"\n')
    text = text.replace("plots = true", "plots = false")
    work.mkdir(parents=True, exist_ok=True)
    if reason is None:
        text += f'\n[controller]\nfmu = "{fmu_dir / "IgcController.fmu"}"\n'
        label = "IgcController (igc.law, packaged gains)"
    else:
        from pythonfmu.builder import FmuBuilder

        fmu = Path(FmuBuilder.build_FMU(STANDIN_SRC, dest=work, project_files=[STANDIN_BASE]))
        text += (f'\n[controller]\nfmu = "{fmu}"\n'
                 "\n[system]\nvalidate = false  # plain pythonfmu stand-in: no InitialUnknowns\n")
        label = f"trim-hold stand-in ({reason})"
    path = work / "rectangle_bench.toml"
    path.write_text(text)
    return path, label


NATIVE_ROLES = {"plant": "MavPlant", "controller": "IgcController",
                "supervisor": "WaypointSupervisor"}


def native_scenario_for_bench(bench_scenario: Path, native_dir: Path) -> tuple[Path | None, str]:
    """The bench scenario with each FMU that has a native build in `native_dir` swapped
    for it: (its path, or None when there is no native FMU; which roles are native)."""
    import tomllib

    text = bench_scenario.read_text()
    doc = tomllib.loads(text)
    native = [r for r, n in NATIVE_ROLES.items() if (native_dir / f"{n}.fmu").is_file()]
    if not native:
        return None, f"no native FMUs in {native_dir} (mav-igc build --native)"
    for role in native:
        old = f'fmu = "{doc[role]["fmu"]}"'
        assert text.count(old) == 1, old
        text = text.replace(old, f'fmu = "{native_dir / (NATIVE_ROLES[role] + ".fmu")}"')
    path = bench_scenario.with_name("rectangle_bench_native.toml")
    path.write_text(text)
    label = ", ".join(native) + " native" + ("" if len(native) == 3 else
                                           " (the others pythonfmu)")
    return path, label

"""A minimal fmpy host for the mavigc.fmi tests: one FMU2Slave with a capturing logger."""

from __future__ import annotations

import shutil
from contextlib import contextmanager
from ctypes import byref
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy


class Host:
    """Instances of one extracted FMU; `messages` collects (instance, status, category, text)."""

    def __init__(self, fmu: Path):
        self.md = read_model_description(str(fmu))
        self.dir = extract(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[str, int, str, str]] = []

        def logger(env, instance, status, category, message):
            def text(b):
                return b.decode() if b is not None else ""
            self.messages.append((text(instance), status, text(category), text(message)))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))  # formats the printf-style message
        self.instances: list[FMU2Slave] = []

    def new(self, name: str, guid: str | None = None) -> FMU2Slave:
        """Instantiate only (state Instantiated), logging on; `guid` overrides the FMU's."""
        fmu = FMU2Slave(guid=self.md.guid if guid is None else guid, unzipDirectory=self.dir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate(loggingOn=True, callbacks=self.callbacks)
        self.instances.append(fmu)
        return fmu

    def instantiate(self, name: str, start: dict | None = None) -> FMU2Slave:
        """Instantiate, set start values (Real/Integer/Boolean by name), initialise at t=0."""
        fmu = self.new(name)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for key, value in (start or {}).items():
            self.set(fmu, key, value)
        fmu.exitInitializationMode()
        return fmu

    def set(self, fmu: FMU2Slave, name: str, value) -> None:
        setter = {bool: fmu.setBoolean, int: fmu.setInteger}.get(type(value), fmu.setReal)
        setter([self.vr[name]], [value])

    def real(self, fmu: FMU2Slave, name: str) -> float:
        return fmu.getReal([self.vr[name]])[0]

    def integer(self, fmu: FMU2Slave, name: str) -> int:
        return fmu.getInteger([self.vr[name]])[0]

    def close(self) -> None:
        """Terminate (where FMI allows it) and free every instance still in `instances`;
        a test drops an instance after fmi2Fatal from the list (no further call)."""
        for fmu in self.instances:
            try:
                fmu.terminate()
            except FMICallException:
                pass  # not initialised, or refused: freeInstance is allowed anyway
            fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@contextmanager
def hosted(fmu: Path):
    host = Host(fmu)
    try:
        yield host
    finally:
        host.close()

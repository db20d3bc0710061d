"""Test support: low-level fmpy drivers of FMUs with captured log messages (on the path via pytest's
`pythonpath` option)."""
from __future__ import annotations

import ctypes
import itertools
import os
import shutil
from pathlib import Path

import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave

import pysim

REPO = Path(__file__).resolve().parents[2]


def glue_test_fmu(fmi_version: int) -> Path:
    """The glue's own test model, built with the C++ tests (scripts/test.sh sets PYSIM_GLUE_TEST_FMU_DIR)."""
    folder = os.environ.get("PYSIM_GLUE_TEST_FMU_DIR")
    if not folder:
        build = os.environ.get("PYSIM_BUILD_DIR")
        folder = str(Path(build) / "python" / "pysim" / "fmus") if build else str(REPO / "build/pip/python/pysim/fmus")
    name = "GlueTestOscillator.fmu" if fmi_version == 2 else "GlueTestOscillator-fmi3.fmu"
    path = Path(folder) / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: build with -DPYSIM_BUILD_TESTS=ON and set PYSIM_GLUE_TEST_FMU_DIR")
    return path


def product_fmus() -> list[str]:
    """The project's FMUs whose sources are in this tree (each must then be installed)."""
    return [n for n in pysim.FMU_NAMES if (REPO / "fmus" / n / "CMakeLists.txt").is_file()]


# fmpy's logger proxy (which formats FMI 2's variadic messages) keeps one process-wide Python logger, so every
# FMI 2 instance's messages reach the callback registered last: route them by instance name instead.
_FMI2_DRIVERS: dict[str, "Driver"] = {}
_instances = itertools.count()


class Driver:
    """One FMU instance driven through fmpy's low-level classes, FMI 2 or 3, with its log captured."""

    def __init__(self, path: Path, unzipdir: Path, instance_name: str = "inst", logging_on: bool = False):
        self.path = Path(path)
        self.md = fmpy.read_model_description(str(path))
        self.version = 2 if self.md.fmiVersion.startswith("2") else 3
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.instance_name = f"{instance_name}-{next(_instances)}"  # unique, for the log routing
        common = dict(guid=self.md.guid, unzipDirectory=str(unzipdir), instanceName=self.instance_name,
                      modelIdentifier=self.md.coSimulation.modelIdentifier)
        if self.version == 2:
            self.fmu = FMU2Slave(**common)

            def logger(env, name, status, category, message):
                target = _FMI2_DRIVERS.get(name.decode(), self)
                target.messages.append((status, message.decode()))

            _FMI2_DRIVERS[self.instance_name] = self

            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
            self._callbacks.allocateMemory = fmpy.fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
            self._callbacks.freeMemory = fmpy.fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(self._callbacks))
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        else:
            self.fmu = FMU3Slave(**common)

            def log3(env, status, category, message):
                self.messages.append((status, message.decode()))

            self.fmu.instantiate(loggingOn=logging_on, logMessage=log3)
        self.time = 0.0

    # ---- variable access by name, flattening FMI 2's scalar names ----
    def _refs(self, name: str) -> tuple[list[int], str, int]:
        if name in self.vars:
            v = self.vars[name]
            n = int(np.prod([int(d.start) for d in v.dimensions])) if getattr(v, "dimensions", None) else 1
            return [v.valueReference], v.type, n
        scalars = [self.vars[k] for k in self.vars if k.startswith(name + "[")]
        if not scalars:
            raise KeyError(name)
        scalars.sort(key=lambda v: int(v.name[len(name) + 1:-1]))
        return [v.valueReference for v in scalars], scalars[0].type, len(scalars)

    def get(self, name: str) -> np.ndarray:
        vrs, typ, n = self._refs(name)
        f = self.fmu
        if typ in ("Real", "Float64"):
            vals = f.getReal(vrs) if self.version == 2 else f.getFloat64(vrs, nValues=n)
        elif typ in ("Integer", "Int32"):
            vals = f.getInteger(vrs) if self.version == 2 else f.getInt32(vrs, nValues=n)
        else:
            vals = f.getBoolean(vrs) if self.version == 2 else f.getBoolean(vrs, nValues=n)
        return np.asarray(vals)

    def set(self, name: str, values) -> None:
        vrs, typ, n = self._refs(name)
        values = list(np.atleast_1d(values).tolist())
        f = self.fmu
        if typ in ("Real", "Float64"):
            f.setReal(vrs, values) if self.version == 2 else f.setFloat64(vrs, values)
        elif typ in ("Integer", "Int32"):
            f.setInteger(vrs, [int(v) for v in values]) if self.version == 2 else f.setInt32(vrs, [int(v) for v in values])
        elif typ == "String":
            f.setString(vrs, values)
        else:
            f.setBoolean(vrs, values)

    def output_names(self) -> list[str]:
        names = []
        for v in self.md.modelVariables:
            if v.causality == "output" and v.type in ("Real", "Float64"):
                base = v.name.split("[")[0]
                if base not in names:
                    names.append(base)
        return names

    def outputs(self) -> np.ndarray:
        return np.concatenate([self.get(n).astype(float).ravel() for n in self.output_names()])

    def initialize(self, t0: float = 0.0) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=t0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=t0)
        self.fmu.exitInitializationMode()
        self.time = t0

    def step(self, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def free(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()



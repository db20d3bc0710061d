"""Fixtures of the detector tests: a fast low-level driver of the PhotonCountingDetector FMU."""
from __future__ import annotations

import ctypes
import shutil

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real, fmi2ValueReference

import pysim

INPUTS = ("uplink.x", "uplink.y", "uplink.flux", "downlink.x", "downlink.y", "downlink.flux")


class FastDetector:
    """The FMI 2 detector driven through fmpy's low-level calls with preallocated ctypes buffers.

    Parameters
    ----------
    unzipdir : str
        Folder the FMU was extracted into.
    params : dict
        Parameter name -> value (Real, Integer or String by the model description).
    h : float
        Communication step [s]; step k spans [k h, k h + h].
    name : str
        Instance name.
    """

    def __init__(self, unzipdir: str, params: dict | None = None, h: float = 1e-3, name: str = "det"):
        path = pysim.fmu_path("PhotonCountingDetector", 2)
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages: list[str] = []
        self.h = h
        self.k = 0
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir, instanceName=name,
                             modelIdentifier=self.md.coSimulation.modelIdentifier)

        def logger(env, inst, status, category, message):
            self.messages.append(message.decode())

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = fmpy.fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self._callbacks.freeMemory = fmpy.fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(self._callbacks))
        self.fmu.instantiate(callbacks=self._callbacks)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for key, value in (params or {}).items():
            self.set_parameter(key, value)
        self.fmu.exitInitializationMode()
        # Preallocated value references and buffers.
        self._in_vr = (fmi2ValueReference * 6)(*[self.vr[n] for n in INPUTS])
        self._in = (fmi2Real * 6)()
        self._win_vr = (fmi2ValueReference * 128)(*([self.vr[f"window.x0[{k}]"] for k in range(1, 65)]
                                                    + [self.vr[f"window.y0[{k}]"] for k in range(1, 65)]))
        self._win = (fmi2Integer * 128)()
        self._out_vr = (fmi2ValueReference * 3072)(*[self.vr[f"{c}[{i}]"] for c in "UVS" for i in range(1, 1025)])
        self._out = (fmi2Real * 3072)()
        self._frame_vr = (fmi2ValueReference * 1)(self.vr["frame"])
        self._frame = (fmi2Integer * 1)()
        self.out = np.ctypeslib.as_array(self._out).reshape(3, 1024)  # view on the buffer: U, V, S

    def set_parameter(self, key: str, value) -> None:
        """Sets one parameter (before initialization ends)."""
        names = [key] if key in self.vr else [f"{key}[{i + 1}]" for i in range(len(value))]
        values = [value] if key in self.vr else list(value)
        for n, v in zip(names, values):
            t = self.types[n]
            if t == "Real":
                self.fmu.setReal([self.vr[n]], [float(v)])
            elif t == "Integer":
                self.fmu.setInteger([self.vr[n]], [int(v)])
            else:
                self.fmu.setString([self.vr[n]], [str(v)])

    def set_windows(self, x0, y0) -> None:
        self._win[:64] = [int(v) for v in x0]
        self._win[64:] = [int(v) for v in y0]
        self.fmu.fmi2SetInteger(self.fmu.component, self._win_vr, 128, self._win)

    def step(self, ux, uy, uflux, dx=90.0, dy=90.0, dflux=0.0) -> None:
        """One communication step with the inputs held."""
        self._in[0], self._in[1], self._in[2], self._in[3], self._in[4], self._in[5] = ux, uy, uflux, dx, dy, dflux
        self.fmu.fmi2SetReal(self.fmu.component, self._in_vr, 6, self._in)
        self.fmu.fmi2DoStep(self.fmu.component, self.k * self.h, self.h, 1)
        self.k += 1

    def read(self) -> tuple[int, np.ndarray]:
        """(frame, counters): counters is a view (3, 1024) of U, V, S, overwritten by the next read."""
        self.fmu.fmi2GetReal(self.fmu.component, self._out_vr, 3072, self._out)
        self.fmu.fmi2GetInteger(self.fmu.component, self._frame_vr, 1, self._frame)
        return int(self._frame[0]), self.out

    def free(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 (an instance in Error state may refuse; free it anyway)
            pass
        self.fmu.freeInstance()


@pytest.fixture
def detector_unzipdir(tmp_path_factory):
    """The FMI 2 detector FMU extracted into a temporary folder."""
    d = fmpy.extract(str(pysim.fmu_path("PhotonCountingDetector", 2)), unzipdir=str(tmp_path_factory.mktemp("det")))
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def make_detector(detector_unzipdir):
    """Factory of FastDetector instances, freed after the test."""
    made = []

    def _make(params: dict | None = None, h: float = 1e-3, name: str = "det") -> FastDetector:
        d = FastDetector(detector_unzipdir, params, h, name)
        made.append(d)
        return d

    yield _make
    for d in made:
        d.free()


@pytest.fixture
def mode1():
    """The default readout (processing's mode 1 layout): 8 x 8 windows centred in 16 x 16 cells."""
    k = np.arange(64)
    return (16 * (k % 8) + 6).astype(np.int32), (16 * (k // 8) + 6).astype(np.int32)


@pytest.fixture
def gauss_fraction():
    """fraction(a, b, c, sigma): a Gaussian's mass on [a, b] (an erf reference independent of the model)."""
    from scipy.special import erf

    def fraction(a, b, c, sigma):
        s = np.sqrt(2.0) * sigma
        return 0.5 * (erf((np.asarray(b, float) - c) / s) - erf((np.asarray(a, float) - c) / s))

    return fraction

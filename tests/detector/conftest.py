"""Fixtures of the detector tests: the PhotonCountingDetector FMU behind the co-simulation's buffers."""
from __future__ import annotations

import shutil

import fmpy
import numpy as np
import pytest

import pysim
from pysim.cosim import FmuError, FmuSlave

INPUTS = ("uplink.x", "uplink.y", "uplink.flux", "downlink.x", "downlink.y", "downlink.flux")


class FastDetector:
    """The FMI 2 detector driven through the co-simulation's preallocated buffers (pysim.cosim.FmuSlave).

    Parameters
    ----------
    unzipdir : str
        Folder the FMU was extracted into.
    params : dict
        Parameter name -> value (by base name; arrays as lists).
    h : float
        Communication step [s]; step k spans [k h, k h + h].
    name : str
        Instance name.
    """

    def __init__(self, unzipdir: str, params: dict | None = None, h: float = 1e-3, name: str = "det"):
        self.slave = FmuSlave(pysim.fmu_path("PhotonCountingDetector", 2), name, unzip_dir=unzipdir)
        self.fmu = self.slave.fmu
        self.md = self.slave.md
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.h = h
        self.k = 0
        self.slave.initialize(0.0, params or {})
        self._in = self.slave.group(list(INPUTS), "float")
        self._win = self.slave.group(["window.x0", "window.y0"], "int")
        self._out = self.slave.group(["U", "V", "S"], "float")
        self._frame = self.slave.group(["frame"], "int")
        self.out = self._out.values.reshape(3, 1024)  # view on the buffer: U, V, S

    @property
    def messages(self) -> list[str]:
        return [m for _, m in self.slave.log]

    def set_windows(self, x0, y0) -> None:
        self._win.values[:64] = x0
        self._win.values[64:] = y0
        self._win.set()

    def step(self, ux, uy, uflux, dx=90.0, dy=90.0, dflux=0.0) -> None:
        """One communication step with the inputs held."""
        self._in.values[:] = (ux, uy, uflux, dx, dy, dflux)
        self._in.set()
        self.slave.do_step(self.k * self.h, self.h)
        self.k += 1

    def read(self) -> tuple[int, np.ndarray]:
        """(frame, counters): counters is a view (3, 1024) of U, V, S, overwritten by the next read."""
        self._out.get()
        return int(self._frame.get()[0]), self.out

    def free(self) -> None:
        try:
            self.slave.call("fmi2Terminate")
        except FmuError:  # an instance in Error state may refuse; free it anyway
            pass
        self.slave.close()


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

"""pysim.constants (from pysim._core.constants, i.e. cpp/common/include/pysim/focal_plane.hpp) agrees with what
the plant, its optics and the detector FMU actually produce."""
from __future__ import annotations

import fmpy
import numpy as np
import pytest

import pysim
from pysim import constants


def test_python_constants_are_the_cores(core):
    c = core.constants
    for name in ("ARRAY_PX", "WINDOW_PX", "N_WINDOWS", "READ_PIXELS", "K_OS", "BORESIGHT_PX", "FOLD_OFFSET_PX"):
        assert getattr(constants, name) == getattr(c, name), name
    assert constants.READ_PIXELS == constants.N_WINDOWS * constants.WINDOW_PX**2 == 1024
    assert constants.URAD_PER_PX == pytest.approx(8.0, rel=1e-15)
    assert constants.TWO_PI == 2 * np.pi


def test_identity_attitudes_put_the_spots_at_boresight_and_fold_offset(core):
    tr = core.transceiver
    plant = tr.Plant()
    y = plant.initialize(0.0, tr.PlantInputs())
    bx, by = constants.BORESIGHT_PX
    fx, fy = constants.FOLD_OFFSET_PX
    assert (y.uplink_x, y.uplink_y) == (bx, by)
    assert (y.downlink_x, y.downlink_y) == (bx + fx, by + fy)
    o = plant.optics()
    assert o["pixels_per_radian"] == constants.K_OS
    np.testing.assert_array_equal(o["centre"], constants.BORESIGHT_PX)
    np.testing.assert_array_equal(o["fold_offset"], constants.FOLD_OFFSET_PX)


def test_a_source_off_boresight_moves_by_K_OS(core):
    tr = core.transceiver
    p = tr.PlantParams()
    a = 2e-5  # [rad] about the platform z axis: the spot moves along -x (eq. 7)
    p.uplink_direction_IF = np.array([np.sin(a), np.cos(a), 0.0])
    y = tr.Plant(p).initialize(0.0, tr.PlantInputs())
    assert y.uplink_x - constants.BORESIGHT_PX[0] == pytest.approx(-constants.K_OS * a, rel=1e-9)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_detector_fmu_reads_READ_PIXELS_counters_of_each_kind_in_N_WINDOWS_windows(fmi_version):
    md = fmpy.read_model_description(str(pysim.fmu_path("PhotonCountingDetector", fmi_version)))

    def size(base):
        if fmi_version == 2:
            return sum(1 for v in md.modelVariables if v.name.split("[")[0] == base)
        (v,) = [v for v in md.modelVariables if v.name == base]
        return int(np.prod([int(d.start) for d in v.dimensions])) if v.dimensions else 1

    for counter in ("U", "V", "S"):
        assert size(counter) == constants.READ_PIXELS
    assert size("window.x0") == size("window.y0") == constants.N_WINDOWS
    by_name = {v.name: v for v in md.modelVariables}
    x0 = by_name["window.x0" if fmi_version == 3 else "window.x0[1]"]
    assert float(x0.max) == constants.ARRAY_PX - constants.WINDOW_PX
    ux = by_name["uplink.x"]
    dx = by_name["downlink.x"]
    assert float(ux.start) == constants.BORESIGHT_PX[0]
    assert float(dx.start) == constants.BORESIGHT_PX[0] + constants.FOLD_OFFSET_PX[0]

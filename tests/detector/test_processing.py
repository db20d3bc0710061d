"""The processing on detector frames through pysim._core and the FMU: layouts the FMU accepts at the array
edges, mode 1 acquisition, the mode 2 combination across window boundaries, and argument errors."""
from __future__ import annotations

import numpy as np
import pytest

from pysim import _core

det = _core.detector
proc = _core.processing


@pytest.mark.parametrize("mode", [2, 3])
def test_layouts_at_the_edges_are_read_by_the_fmu(make_detector, mode):
    c = proc.Config()
    c.mode2_size = 7
    c.mode3_background_windows = 30
    pr = proc.Processor(c)
    d = make_detector({"steps_per_frame": 1})
    for ref in ((0.0, 0.0), (127.9, 3.0), (-50.0, 200.0), (64.0, 127.5)):
        x0, y0 = pr.layout(mode, ref, (ref[1], ref[0]))
        assert det.check_windows(x0, y0) == ""  # never outside the array
        d.set_windows(x0, y0)
        d.step(ref[0], ref[1], 1e5)
        frame, c_ = d.read()
        r = pr.process(c_[0], c_[1], c_[2], x0, y0, mode)
        assert r.mode == mode


def test_mode1_acquisition_through_the_fmu(make_detector):
    pr = proc.Processor(proc.Config())
    x0, y0 = pr.layout(1)
    d = make_detector({"seed": 12})
    d.set_windows(x0, y0)
    spot = (88.9, 40.3)  # inside window 22 (columns 86..89, rows 38..41)
    valid = []
    for _ in range(4):
        for _ in range(10):
            d.step(spot[0], spot[1], 1e5)
        _, c = d.read()
        r = pr.process(c[0], c[1], c[2], x0, y0, 1)
        valid.append(r.uplink_valid)
        assert r.k_star == 21 and r.uplink_valid_raw
    assert valid == [False, False, True, True]  # the 3-sample AND
    # eq 31 centroid in array coordinates; sigma = 0.3 px: pixel-phase error up to 0.2 px (docs/processing.md)
    assert np.allclose(r.uplink_centroid, spot, atol=0.25)


def test_mode2_combination_across_a_window_boundary():
    """A spot on the border of two mode 2 windows: each window alone sees half of it and is biased towards its
    own pixels; the weighted mean of eq 33 (Z weights) recovers the spot (sigma = 0.6 px, high signal)."""
    p = det.ArrayParams()
    p.earth_flux = 0.0
    p.uplink_sigma = 0.6
    c = proc.Config()
    c.and_samples = 1
    pr = proc.Processor(c)
    x0, y0 = pr.layout(2, (50.0, 50.0))
    spot = (52.0, 50.3)  # the border between the centre window (48..51) and its right neighbour (52..55)
    r = det.simulate(p, spot[0], spot[1], 1e7, n_frames=5, x0=x0, y0=y0)
    for f in range(5):
        res = pr.process(r["U"][f], r["V"][f], r["S"][f], x0, y0, 2)
        assert res.window_valid[4] and res.window_valid[5]
        assert res.window_centroid[4][0] < spot[0] - 0.3
        assert res.window_centroid[5][0] > spot[0] + 0.3
        assert abs(res.uplink_centroid[0] - spot[0]) < 0.05
        assert abs(res.uplink_centroid[1] - spot[1]) < 0.05


def test_errors_name_the_problem():
    c = proc.Config()
    c.and_samples = 0
    with pytest.raises(ValueError, match="and_samples = 0"):
        proc.Processor(c)
    pr = proc.Processor(proc.Config())
    with pytest.raises(ValueError, match="mode must be 1, 2 or 3"):
        pr.layout(4)
    x0, y0 = pr.layout(1)
    z = np.zeros(1024)
    with pytest.raises(ValueError, match="U: expected 1024 numbers"):
        pr.process(z[:10], z, z, x0, y0, 1)
    x0[3] = 127
    with pytest.raises(ValueError, match="partly outside"):
        pr.process(z, z, z, x0, y0, 1)
    with pytest.raises(ValueError, match="not finite"):
        pr.layout(2, (np.nan, 3.0))
    p = det.ArrayParams()
    p.earth_phase = 2.0
    with pytest.raises(ValueError, match="earth.phase = 2"):
        det.simulate(p, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="uplink_x: 3 values, expected 1 or 10"):
        det.simulate(det.ArrayParams(), np.zeros(3), 1.0, 1.0)

"""The flight software with the real detector processing (pysim._core.processing) on frames from the
detector library (pysim._core.detector.simulate): the interface contract (layouts per mode, the mode the
processing is told, valid flags and centroids) and the mode 1 -> 2 -> 3 sequence on a fixed spot."""
from __future__ import annotations

import numpy as np
import pytest

from pysim.control import ControlConfig, FlightSoftware, Frame, ProcessingResult

H = 1e-3
SPF = 10


@pytest.fixture(scope="module")
def core():
    try:
        from pysim import _core
    except ImportError as exc:
        pytest.skip(f"needs pysim._core: {exc}")
    if not (hasattr(_core, "processing") and hasattr(_core, "detector")):
        pytest.skip("needs the detector and processing libraries in pysim._core")
    return _core


class CoreAdapter:
    """The C++ processing behind the flight software's interface, AND off (the commander applies it)."""

    def __init__(self, core):
        cfg = core.processing.Config()
        cfg.and_samples = 1
        self.p = core.processing.Processor(cfg)
        self.modes = []

    def reset(self):
        self.p.reset()

    def layout(self, mode, uplink_ref, downlink_ref):
        return self.p.layout(int(mode), tuple(float(v) for v in uplink_ref), tuple(float(v) for v in downlink_ref))

    def process(self, U, V, S, x0, y0, mode):
        self.modes.append(mode)
        d = self.p.process(U, V, S, x0, y0, int(mode))
        return ProcessingResult(bool(d["uplink_valid_raw"]), d["uplink_centroid"], bool(d["downlink_valid"]),
                                d["downlink_centroid"])


def _params(core, seed):
    p = core.detector.ArrayParams()
    p.slot_time = 2.5e-4
    p.background_flux = 1e4
    p.uplink_sigma = 0.5
    p.downlink_sigma = 0.5
    p.earth_flux = 0.0
    p.seed = seed
    return p


def test_fixed_spot_is_detected_dragged_and_tracked(core):
    """A bright spot held inside a mode 1 window: detected on the third frame (the AND), the reference
    starts at the eq. 31 centroid (within a pixel of the spot), the processing is told the mode each frame
    was read in, and the commander reaches mode 3 with its windows on the references."""
    adapter = CoreAdapter(core)
    cfg = ControlConfig()
    fsw = FlightSoftware(cfg, np.eye(6), np.eye(6), H, SPF, adapter)
    fsw.reset()
    spot = (40.3, 39.6)  # inside a mode 1 window (the grid has one at columns and rows 38-41)
    x0, y0 = fsw.commands.window_x0.copy(), fsw.commands.window_y0.copy()
    inside = [(x0[k] <= spot[0] < x0[k] + 4) and (y0[k] <= spot[1] < y0[k] + 4) for k in range(64)]
    assert any(inside), "the test spot must lie in a mode 1 window"
    params = _params(core, 3)
    frame = None
    k = 0
    n_frames = 0
    z = np.zeros(SPF)
    while fsw.commands.mode < 3 and n_frames < 3000:
        for i in range(SPF):
            cmd = fsw.step(k, np.zeros(6), np.zeros(2), np.zeros(2), frame if i == 0 else None)
            if i == 0:
                x0, y0 = cmd.window_x0.copy(), cmd.window_y0.copy()
            k += 1
        lit = fsw.commands.downlink_on
        r = core.detector.simulate(params, spot[0] + z, spot[1] + z, 2e5 + z, 90.0 + z, 90.0 + z,
                                   (1e7 if lit else 0.0) + z, SPF, H, 1, x0, y0, k - SPF)
        frame = Frame(r["U"][0], r["V"][0], r["S"][0], x0, y0)
        n_frames += 1
        if n_frames == 3:
            assert fsw.commands.mode == 1  # two frames processed so far
    names = [e[1] for e in fsw.commands.events]
    assert names[:2] == ["detection", "mode 2"] and names[2:4] == ["mode 3", "laser on"]
    k_det = fsw.commands.events[0][0]
    assert k_det == 3 * SPF  # third frame, seen one step after it completes
    assert adapter.modes[:3] == [1, 1, 1] and adapter.modes[3] == 2
    det_ref = fsw.commander.detection_centroid
    assert np.all(np.abs(det_ref - spot) < 1.0)
    # The layouts are the processing's own for the current mode and references.
    co = fsw.commander.out
    want = adapter.layout(3, co.layout_uplink_ref, co.layout_downlink_ref)
    np.testing.assert_array_equal(fsw.commands.window_x0, want[0])
    np.testing.assert_array_equal(fsw.commands.window_y0, want[1])


def test_spot_that_cannot_follow_is_lost_and_found_again(core):
    """No plant: the spot stays put while mode 2 drags the reference (and the 3 x 3 windows) towards the
    target, so the real processing loses it; after the timeout the commander is back in mode 1 and the
    mode 1 windows detect it again."""
    adapter = CoreAdapter(core)
    cfg = ControlConfig()
    fsw = FlightSoftware(cfg, np.eye(6), np.eye(6), H, SPF, adapter)
    fsw.reset()
    spot = (56.3, 71.6)  # in the mode 1 window at columns 54-57, rows 70-73; 35 px from the target
    params = _params(core, 4)
    frame = None
    k = 0
    z = np.zeros(SPF)
    for _ in range(400):
        for i in range(SPF):
            cmd = fsw.step(k, np.zeros(6), np.zeros(2), np.zeros(2), frame if i == 0 else None)
            if i == 0:
                x0, y0 = cmd.window_x0.copy(), cmd.window_y0.copy()
            k += 1
        r = core.detector.simulate(params, spot[0] + z, spot[1] + z, 2e5 + z, 90.0 + z, 90.0 + z, z, SPF, H, 1,
                                   x0, y0, k - SPF)
        frame = Frame(r["U"][0], r["V"][0], r["S"][0], x0, y0)
    names = [e[1] for e in fsw.commands.events]
    assert names[:2] == ["detection", "mode 2"]
    assert "loss of signal" in names
    i = names.index("loss of signal")
    assert names[i + 1] == "mode 1" and names[i + 2:i + 4] == ["detection", "mode 2"]
    # The loss came once the windows had moved off the spot: the reference was then > 6 px away.
    k_loss = fsw.commands.events[i][0]
    k_mode2 = fsw.commands.events[1][0]
    assert (k_loss - k_mode2) * H >= cfg.commander.loss_timeout_s

"""The flight software with the real detector processing (pysim._core.processing) on frames from the
detector library (pysim._core.detector.simulate): the interface contract (layouts per mode, the mode the
processing is told, valid flags and centroids) and the mode 1 -> 2 -> 3 sequence on a fixed spot."""
from __future__ import annotations

import numpy as np
import pytest

from pysim.control import ControlConfig, DetectorProcessing, FlightSoftware, Frame, ProcessingConfig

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


class CoreAdapter(DetectorProcessing):
    """The flight software's binding of the C++ processing, recording the mode each frame is processed in."""

    def __init__(self):
        super().__init__(ProcessingConfig(), frame_time=H * SPF)
        self.modes = []

    def process(self, frame):
        self.modes.append(frame.mode)
        return super().process(frame)


def _read(frame, r, x0, y0, mode):
    """Fill the preallocated frame as the master does: counters, the windows latched and their mode."""
    frame.U[:], frame.V[:], frame.S[:] = r["U"][0], r["V"][0], r["S"][0]
    frame.x0[:], frame.y0[:], frame.mode = x0, y0, mode
    return frame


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
    adapter = CoreAdapter()
    cfg = ControlConfig()
    fsw = FlightSoftware(cfg, np.eye(6), np.eye(6), H, SPF, adapter)
    fsw.reset()
    spot = (40.3, 39.6)  # inside a mode 1 window (the grid has one at columns and rows 38-41)
    x0, y0 = fsw.commands.window_x0.copy(), fsw.commands.window_y0.copy()
    inside = [(x0[k] <= spot[0] < x0[k] + 4) and (y0[k] <= spot[1] < y0[k] + 4) for k in range(64)]
    assert any(inside), "the test spot must lie in a mode 1 window"
    params = _params(core, 3)
    frame, due = Frame(), None
    k = 0
    n_frames = 0
    z = np.zeros(SPF)
    while fsw.commands.mode < 3 and n_frames < 3000:
        for i in range(SPF):
            cmd = fsw.step(k, np.zeros(6), np.zeros(2), np.zeros(2), due if i == 0 else None)
            if i == 0:
                x0, y0, mode = cmd.window_x0.copy(), cmd.window_y0.copy(), cmd.window_mode
            k += 1
        lit = fsw.commands.downlink_on
        r = core.detector.simulate(params, spot[0] + z, spot[1] + z, 2e5 + z, 90.0 + z, 90.0 + z,
                                   (1e7 if lit else 0.0) + z, SPF, H, 1, x0, y0, k - SPF)
        due = _read(frame, r, x0, y0, mode)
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
    adapter = CoreAdapter()
    cfg = ControlConfig()
    fsw = FlightSoftware(cfg, np.eye(6), np.eye(6), H, SPF, adapter)
    fsw.reset()
    spot = (56.3, 71.6)  # in the mode 1 window at columns 54-57, rows 70-73; 35 px from the target
    params = _params(core, 4)
    frame, due = Frame(), None
    k = 0
    z = np.zeros(SPF)
    for _ in range(400):
        for i in range(SPF):
            cmd = fsw.step(k, np.zeros(6), np.zeros(2), np.zeros(2), due if i == 0 else None)
            if i == 0:
                x0, y0, mode = cmd.window_x0.copy(), cmd.window_y0.copy(), cmd.window_mode
            k += 1
        r = core.detector.simulate(params, spot[0] + z, spot[1] + z, 2e5 + z, 90.0 + z, 90.0 + z, z, SPF, H, 1,
                                   x0, y0, k - SPF)
        due = _read(frame, r, x0, y0, mode)
    names = [e[1] for e in fsw.commands.events]
    assert names[:2] == ["detection", "mode 2"]
    assert "loss of signal" in names
    i = names.index("loss of signal")
    assert names[i + 1] == "mode 1" and names[i + 2:i + 4] == ["detection", "mode 2"]
    # The loss came once the windows had moved off the spot: the reference was then > 6 px away.
    k_loss = fsw.commands.events[i][0]
    k_mode2 = fsw.commands.events[1][0]
    assert (k_loss - k_mode2) * H >= cfg.commander.loss_timeout_s


def test_processing_result_is_one_read_only_object(core):
    """The C++ processor returns its own result object every frame (no dict, no new arrays): read-only
    properties and read-only numpy views of the C++ struct, overwritten by the next frame."""
    proc = DetectorProcessing(ProcessingConfig(), frame_time=H * SPF)
    frame = Frame()
    frame.x0[:], frame.y0[:] = proc.layout(1, (64.0, 64.0), (90.0, 90.0))
    frame.S[:] = 1.0
    a = proc.process(frame)
    views = (a.uplink_centroid, a.Z, a.window_centroid, a.window_valid)
    frame.S[:] = 2.0
    b = proc.process(frame)
    assert b is a and all(v is w for v, w in zip(views, (b.uplink_centroid, b.Z, b.window_centroid,
                                                         b.window_valid)))
    assert a.mode == 1 and not a.uplink_valid and a.uplink_centroid.shape == (2,)
    assert a.Z.shape == (64,) and a.window_centroid.shape == (64, 2) and a.window_valid.dtype == bool
    np.testing.assert_array_equal(a.sum_S[a.npix > 0], 32.0)  # 16 pixels of S = 2: this frame's values
    with pytest.raises(ValueError, match="read-only"):
        a.uplink_centroid[0] = 1.0
    with pytest.raises(AttributeError):
        a.uplink_valid = True

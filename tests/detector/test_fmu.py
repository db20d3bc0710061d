"""Detector-specific checks of the PhotonCountingDetector FMU: reproducibility by seed, agreement with
pysim._core and between FMI versions, readout order and timing, background maps, saved states, and errors
for bad input. (Conformance common to all FMUs is in tests/fmu.)"""
from __future__ import annotations

import shutil

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import Driver

import pysim
from pysim import _core
from pysim.cosim import FmuError

det = _core.detector
H = 1e-3


def run(d, frames, path, spf=10):
    """Steps a FastDetector through `frames` integrations; path(k) gives the 6 inputs of step k."""
    out = []
    for _ in range(frames):
        for _ in range(spf):
            d.step(*path(d.k))
        out.append(d.read()[1].copy())
    return np.array(out)


def moving(k):
    # uplink drifting across pixels within frames, a downlink spot, flux varying per step
    return 40.2 + 0.13 * k, 77.9 - 0.07 * k, 8e4 * (1 + 0.2 * np.sin(k)), 66.6, 80.1, 3e5


def test_same_seed_same_counts_other_seed_other_counts(make_detector):
    a = run(make_detector({"seed": 4}, name="a"), 3, moving)
    b = run(make_detector({"seed": 4}, name="b"), 3, moving)
    c = run(make_detector({"seed": 5}, name="c"), 3, moving)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[:, 2], c[:, 2])


def test_fmu_equals_core_simulation_bit_for_bit(make_detector, mode1):
    x0, y0 = mode1
    x0 = x0.copy()
    y0 = y0.copy()
    x0[[0, 1, 2]] = [38, 65, -1]  # windows on both spots, one off
    y0[[0, 1, 2]] = [74, 78, 0]
    params = {"seed": 123, "counter_offset": 0.35, "earth.phase": 0.5, "earth.diameter": 6.0}
    d = make_detector(params)
    d.set_windows(x0, y0)
    got = run(d, 4, moving)
    p = det.ArrayParams()
    p.seed, p.counter_offset, p.earth_phase, p.earth_diameter = 123, 0.35, 0.5, 6.0
    k = np.arange(40)
    ux, uy, uf, dx, dy, df = (np.broadcast_to(np.asarray(v, float), k.shape) for v in moving(k))
    ref = det.simulate(p, ux, uy, uf, dx, dy, df, steps_per_frame=10, h=H, n_frames=4, x0=x0, y0=y0)
    for i, c in enumerate("UVS"):
        assert np.array_equal(got[:, i], ref[c]), c
    assert np.all(got[:, :, 32:48] == 0.0)  # window 3 off
    assert got[:, 2, 0:16].sum() > 0 and got[:, 2, 16:32].sum() > 0


@pytest.fixture
def unzip(tmp_path_factory):
    made = []

    def _unzip(version):
        d = fmpy.extract(str(pysim.fmu_path("PhotonCountingDetector", version)), unzipdir=str(tmp_path_factory.mktemp("v")))
        made.append(d)
        return d

    yield _unzip
    for d in made:
        shutil.rmtree(d, ignore_errors=True)


def test_fmi2_and_fmi3_builds_give_identical_counts(unzip):
    results = {}
    for version in (2, 3):
        d = Driver(pysim.fmu_path("PhotonCountingDetector", version), unzip(version))
        d.set("seed", 77)
        d.set("earth.flux", 1e5)
        d.initialize(0.0)
        frames = []
        for k in range(30):
            ux, uy, uf, dx, dy, df = moving(k)
            for name, v in (("uplink.x", ux), ("uplink.y", uy), ("uplink.flux", uf), ("downlink.x", dx),
                            ("downlink.y", dy), ("downlink.flux", df)):
                d.set(name, v)
            d.step(H)
            if (k + 1) % 10 == 0:
                frames.append(np.concatenate([d.get("U"), d.get("V"), d.get("S")]))
                assert int(d.get("frame")[0]) == (k + 1) // 10
        results[version] = np.array(frames)
        d.free()
    assert results[2].shape == (3, 3072)
    assert np.array_equal(results[2], results[3])


def test_readout_order_and_window_switch_off(make_detector):
    d = make_detector({"uplink.sigma": 0.02, "background.flux": 0.0, "earth.flux": 0.0})
    x0 = np.full(64, -1)
    y0 = np.zeros(64)
    x0[12], y0[12] = 100, 3   # window 13: the spot pixel (row 5, col 101) is its i = 2, j = 1
    x0[50], y0[50] = 101, 5   # window 51 sees the same pixel at i = 0, j = 0
    d.set_windows(x0, y0)
    for _ in range(10):
        d.step(101.5, 5.5, 1e6)
    frame, c = d.read()
    S = c[2]
    assert frame == 1
    assert np.argmax(S) == 16 * 12 + 4 * 2 + 1  # interface index 16 (k-1) + 4 i + j (+1 in FMI names)
    assert S[16 * 50] == S[16 * 12 + 9] and c[0][16 * 50] == c[0][16 * 12 + 9]  # the pixel's own counts
    off = np.ones(1024, bool)
    off[16 * 12:16 * 13] = off[16 * 50:16 * 51] = False
    assert np.all(c[:, off] == 0.0)


def test_counters_hold_between_frames_and_windows_count_at_readout(make_detector, mode1):
    d = make_detector({"uplink.sigma": 0.3, "earth.flux": 0.0, "steps_per_frame": 5})
    x0, y0 = mode1
    frame, c = d.read()
    assert frame == 0 and np.all(c == 0.0)  # nothing before the first frame completes
    for _ in range(5):
        d.step(24.0, 24.0, 1e6)
    frame, c = d.read()
    first = c.copy()
    assert frame == 1
    d.step(24.0, 24.0, 1e6)
    assert np.array_equal(d.read()[1], first)  # held until the next frame completes
    # Windows moved onto the spot only during the last step of frame 2: every pixel integrated the whole
    # frame, the windows only choose what is read, so the window sees the full 5 ms of the spot.
    for _ in range(3):
        d.step(24.0, 24.0, 1e6)
    x1 = x0.copy()
    y1 = y0.copy()
    x1[0], y1[0] = 22, 22
    d.set_windows(x1, y1)
    d.step(24.0, 24.0, 1e6)
    frame, c = d.read()
    assert frame == 2
    spot = c[2, 0:16].sum() - 16 * 1e4 * 5e-3
    assert spot == pytest.approx(1e6 * 5e-3, abs=5 * np.sqrt(1e6 * 5e-3 + 16 * 50))


def test_motion_within_a_frame_is_integrated_along_the_path(make_detector):
    """The readout centroid of a moving spot is the centroid of its path, not its end position (2.5.1)."""
    d = make_detector({"uplink.sigma": 0.6, "background.flux": 0.0, "earth.flux": 0.0, "seed": 2})
    x0 = np.full(64, -1)
    y0 = np.zeros(64)
    x0[0], y0[0] = 48, 58
    d.set_windows(x0, y0)
    path = 49.2 + 0.18 * np.arange(10)  # 1.6 px across the frame
    for x in path:
        d.step(x, 60.0, 2e7)
    S = d.read()[1][2, :16].reshape(4, 4)
    xc = 48 + (S.sum(axis=0) * (np.arange(4) + 0.5)).sum() / S.sum()
    # sigma = 0.6 px: pixelation error < 0.013 px (docs/processing.md); noise ~ 1e-3 px at 2e5 counts
    assert xc == pytest.approx(path.mean(), abs=0.03)
    assert abs(xc - path[-1]) > 0.5


def test_background_map_file_absolute_and_relative(make_detector, detector_unzipdir, tmp_path):
    rows = np.zeros((128, 128))
    rows[40:44, 70:74] = 1e6  # a stray-light patch
    rows[0, :] = 500.0
    text = "# stray-light map [photons/s/pixel]\n" + "\n".join(" ".join(f"{v:g}" for v in r) for r in rows) + "\n"
    (tmp_path / "map.txt").write_text(text)
    import pathlib

    (pathlib.Path(detector_unzipdir) / "resources" / "local_map.txt").write_text(text)
    for name, value in (("abs", str(tmp_path / "map.txt")), ("rel", "local_map.txt")):
        d = make_detector({"background.file": value, "background.flux": 0.0, "earth.flux": 0.0}, name=name)
        x0 = np.full(64, -1)
        y0 = np.zeros(64)
        x0[7], y0[7] = 70, 40
        x0[8], y0[8] = 10, 0
        d.set_windows(x0, y0)
        for _ in range(10):
            d.step(64.0, 64.0, 0.0)
        S = d.read()[1][2]
        patch = S[16 * 7:16 * 8]
        assert abs(patch.mean() - 1e4) < 5 * np.sqrt(1e4 / 16)
        assert abs(S[16 * 8:16 * 8 + 4].mean() - 5.0) < 5 * np.sqrt(5.0 / 4)  # row 0 of window 9
        assert np.all(S[16 * 8 + 4:16 * 9] == 0.0)  # the map's zeros


def test_saved_state_mid_frame_replays_and_serializes(make_detector):
    d = make_detector({"seed": 31, "earth.flux": 2e5}, name="orig")
    for k in range(14):  # 4 steps into frame 2
        d.step(*moving(k))
    state = d.fmu.getFMUstate()
    blob = d.fmu.serializeFMUstate(state)
    first = run(d, 2, moving)
    d.fmu.setFMUstate(state)
    d.k = 14
    again = run(d, 2, moving)
    assert np.array_equal(first, again)
    e = make_detector({}, name="restored")  # other parameters: the state carries the model's own
    e.fmu.setFMUstate(e.fmu.deSerializeFMUstate(blob))
    e.k = 14
    assert np.array_equal(run(e, 2, moving), first)
    d.fmu.freeFMUstate(state)


def expect_error(action, messages, *needles, error=FmuError):
    """action() must raise ``error`` (FmuError from the test drivers' own calls, fmpy's FMICallException from
    fmpy's); messages() (the log so far) must then contain every needle."""
    with pytest.raises(error):
        action()
    text = "\n".join(messages())
    for n in needles:
        assert n in text, f"{n!r} not in log:\n{text}"


def test_bad_parameters_fail_initialization_with_a_message(detector_unzipdir, tmp_path):
    bad_map = tmp_path / "bad.txt"
    bad_map.write_text("1 2 3\n")
    cases = [
        ({"counter_offset": 1.0}, ["counter_offset = 1, expected 0 <= E < 1"]),
        ({"uplink.sigma": 0.0}, ["uplink.sigma = 0, expected a finite number > 0"]),
        ({"slot_time": 0.0}, ["slot_time = 0"]),
        ({"background.file": str(tmp_path / "missing.txt")}, ["missing.txt", "cannot open"]),
        ({"background.file": str(bad_map)}, ["bad.txt", "line 1: 3 values, expected 128"]),
    ]
    for params, needles in cases:
        d = Driver(pysim.fmu_path("PhotonCountingDetector", 2), detector_unzipdir)
        for key, value in params.items():
            d.set(key, value)
        expect_error(lambda: d.initialize(0.0), lambda: [m for _, m in d.messages], *needles)
        d.fmu.freeInstance()


def test_out_of_range_sets_are_rejected_with_a_message(make_detector):
    for i, (name, value, needle) in enumerate((("uplink.flux", -1.0, "uplink.flux"), ("window.x0[5]", 125, "window.x0[5]"),
                                               ("uplink.x", float("nan"), "uplink.x"))):
        d = make_detector({}, name=f"d{i}")  # an error leaves the instance in Error state: a fresh one each
        vr = [d.vr[name]]
        setter = d.fmu.setInteger if isinstance(value, int) else d.fmu.setReal
        expect_error(lambda: setter(vr, [value]), lambda: d.messages, needle, error=FMICallException)


def test_window_partly_outside_fails_the_step_with_a_message(make_detector, mode1):
    d = make_detector({})
    x0, y0 = mode1
    y0 = y0.copy()
    y0[4] = -3
    d.set_windows(x0, y0)
    expect_error(lambda: d.step(64.0, 64.0, 1e5), lambda: d.messages, "window 5", "y0 = -3", "partly outside")


def test_steps_per_frame_below_one_is_rejected(detector_unzipdir):
    d = Driver(pysim.fmu_path("PhotonCountingDetector", 2), detector_unzipdir)
    expect_error(lambda: d.set("steps_per_frame", 0), lambda: [m for _, m in d.messages], "steps_per_frame")
    d.fmu.freeInstance()

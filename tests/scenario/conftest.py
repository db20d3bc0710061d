"""Fixtures for the master/scenario tests: synthetic runs that follow the master's timing conventions."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pysim.results import VARIABLES, timeseries_dataset


def _columns(n: int) -> SimpleNamespace:
    """One preallocated array per recorded variable (the shapes of timeseries.nc)."""
    widths = {"time": None, "axis": 2, "angle": 2, "component": 3}
    cols = {}
    for name, (dims, _, _) in VARIABLES.items():
        shape = (n,) if len(dims) == 1 else (n, widths[dims[1]])
        dtype = np.int8 if name in ("mode", "uplink_valid", "downlink_on") else np.int32 if name == "frame" else float
        cols[name] = np.zeros(shape, dtype)
    return SimpleNamespace(**cols)


def make_synthetic_run(*, seed=0, n_steps=40000, h=1e-3, spf=10, t_mode2=2.0, t_mode3=4.0,
                       noise_px=0.1, dist_px=0.0, loop_gain=None, inertial_ramp=0.0, inertial_sigma=0.0):
    """A Dataset as the master would record it, built from known signals.

    Rows follow the master: frame n (1-based) integrates the spot at rows (n-1) spf + 1 .. n spf and is
    seen by the flight software at row n spf + 1, where the estimate becomes the frame's mean true
    position plus white noise of ``noise_px``. With ``loop_gain`` g, the uplink spot is driven by a
    frame-rate integrator loop u <- u - g (measurement - ref) against a disturbance of ``dist_px``
    (independent white noise per frame), so the noise-driven jitter is known: sigma sqrt(g / (2 - g)).
    """
    rng = np.random.default_rng(seed)
    rec = _columns(n_steps)
    t = np.arange(n_steps) * h
    mode = np.where(t < t_mode2, 1, np.where(t < t_mode3, 2, 3))
    rec.mode[:] = mode
    rec.uplink_valid[:] = mode > 1
    rec.downlink_on[:] = mode == 3
    n_frames = n_steps // spf
    ref = np.array([40.0, 30.0])
    true_frames = np.empty((n_frames + 1, 2))
    est_frames = np.full((n_frames + 1, 2), np.nan)
    noise = rng.normal(0.0, noise_px, (n_frames + 1, 2))
    dist = rng.normal(0.0, dist_px, (n_frames + 1, 2)) if dist_px else np.zeros((n_frames + 1, 2))
    u = np.zeros(2)
    for m in range(n_frames + 1):
        true_frames[m] = ref + dist[m] + u
        if loop_gain is not None:
            u = u - loop_gain * (true_frames[m] + noise[m] - ref)
    # The spot is constant within a frame: rows (m-1) spf + 1 .. m spf belong to frame m.
    rows = np.arange(n_steps)
    frame_of_row = np.maximum((rows - 1) // spf + 1, 1)
    rec.uplink_true[:] = true_frames[np.minimum(frame_of_row, n_frames)]
    rec.uplink_ref[:] = ref
    seen = np.zeros(n_steps, np.int32)
    for n in range(1, n_frames + 1):
        k = n * spf + 1
        if k < n_steps:
            seen[k:] = n
            est_frames[n] = true_frames[n] + noise[n]
    rec.frame[:] = seen
    rec.uplink_est[:] = np.where(seen[:, None] > 0, est_frames[seen], np.nan)
    rec.downlink_true[:] = ref + 26.0 + rng.normal(0.0, 0.05, (n_steps, 2))
    rec.downlink_ref[:] = ref + 26.0
    rec.downlink_est[:] = rec.downlink_true
    rec.downlink_inertial[:] = (1e-4 + inertial_ramp * t[:, None]
                                + rng.normal(0.0, inertial_sigma, (n_steps, 2)))
    rec.uplink_flux[:] = 1e5
    rec.basebody_angle[:] = 1e-4
    x0 = np.repeat(np.arange(8) * 16 + 6, 8)
    y0 = np.tile(np.arange(8) * 16 + 6, 8)
    attrs = {"scenario": "synthetic", "seed": seed, "h_s": h, "steps_per_frame": spf, "t0_s": 0.0,
             "settle_s": 1.0, "psd_nperseg": 256, "events": [[t_mode2 - 0.03, "detection"]],
             "windows_mode1_x0": x0.tolist(), "windows_mode1_y0": y0.tolist(),
             "windows_mode3_x0": [38, 64] + [-1] * 62, "windows_mode3_y0": [28, 54] + [-1] * 62}
    return timeseries_dataset(vars(rec), n_steps, 0.0, h, attrs)


@pytest.fixture
def synthetic_run():
    """Factory of synthetic run Datasets (see make_synthetic_run)."""
    return make_synthetic_run

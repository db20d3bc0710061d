"""Centroids (eq 23 normalised by Z, S for the downlink) through the detector model and the processing:
bias across sub-pixel positions, the pixel-phase error of small spots, and the noise against the
Cramer-Rao bound for Poisson pixels at the paper's operating point (Figure 3's fluxes: 1e5 photons/s of
beacon, 1e4 photons/s per pixel of background, 10 ms frames), numbers reported in docs/processing.md.

The independent reference is a Python erf model of the expected pixel counts: per counter class c the mean
is lambda_b T/4 + 2 lambda_s p_ij on_c (p_ij the spot's fraction on the pixel, on_c the beacon-on part of the
class), so E[U] = lambda_s T p_ij (E = 0), Var[U] = Var[V] = (lambda_b + lambda_s p_ij) T and
E[W] = E[U]^2 + E[V]^2 + Var[U] + Var[V].
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.special import erf

from pysim import _core

det = _core.detector
proc = _core.processing
T = 0.01
LAM_B = 1e4
REF = (64.0, 64.0)  # tracking point: a pixel corner, the centre of the mode 3 window


def fractions(x, y, sigma, cols, rows):
    s = np.sqrt(2) * sigma
    fx = 0.5 * (erf((cols + 1 - x) / s) - erf((cols - x) / s))
    fy = 0.5 * (erf((rows + 1 - y) / s) - erf((rows - y) / s))
    return np.outer(fy, fx)


def expected_centroid(x, y, sigma, lam_s, cols, rows, statistic="W"):
    """Ratio of expectations of eq 23 (W) or of its S version, from the erf model."""
    P = fractions(x, y, sigma, cols, rows)
    var = (LAM_B + lam_s * P) * T
    if statistic == "W":
        w = (lam_s * T * P) ** 2 + 2 * var
    elif statistic == "W2S":
        w = (lam_s * T * P) ** 2  # E[U^2 + V^2 - 2S] keeps the signal term only
    else:
        w = var  # E[S]
    return (w.sum(0) * (cols + 0.5)).sum() / w.sum(), (w.sum(1) * (rows + 0.5)).sum() / w.sum()


def run_mode3(params, lam_s, spot, frames, track=4, statistic=proc.Statistic.SquareLaw, downlink=None):
    c = proc.Config()
    c.track_window = track
    c.statistic = statistic
    c.and_samples = 1
    c.background_init = LAM_B * T
    pr = proc.Processor(c)
    x0, y0 = pr.layout(3, REF, (90.0, 90.0))
    dx, dy, df = (downlink if downlink else (90.0, 90.0, 0.0))
    r = det.simulate(params, spot[0], spot[1], lam_s, dx, dy, df, n_frames=frames, x0=x0, y0=y0)
    up = np.empty((frames, 2))
    down = np.empty((frames, 2))
    for f in range(frames):
        res = pr.process(r["U"][f], r["V"][f], r["S"][f], x0, y0, 3)
        up[f] = res.uplink_centroid
        down[f] = res.downlink_centroid
    return up, down, x0, y0


def params(sigma, seed=1):
    p = det.ArrayParams()
    p.earth_flux = 0.0
    p.background_flux = LAM_B
    p.uplink_sigma = sigma
    p.downlink_sigma = sigma
    p.seed = seed
    return p


OFFSETS = np.linspace(-0.5, 0.5, 5)  # every sub-pixel phase, about the window centre


@pytest.mark.parametrize("statistic", [proc.Statistic.SquareLaw, proc.Statistic.BackgroundRobust])
def test_bias_below_0p05_px_across_subpixel_positions_for_a_resolved_spot(statistic):
    """High signal (1e5 counts per frame): mean centroid minus true position < 0.05 px on a 5 x 5 grid of
    sub-pixel positions, for a spot of sigma = 0.6 px (the pixel-phase error of eq 23 with W grows fast for
    smaller spots: see the next test and docs/processing.md)."""
    worst = 0.0
    for i, ox in enumerate(OFFSETS):
        for j, oy in enumerate(OFFSETS):
            spot = (REF[0] + ox, REF[1] + oy)
            up, _, _, _ = run_mode3(params(0.6, seed=10 * i + j), 1e7, spot, 20, statistic=statistic)
            bias = up.mean(axis=0) - spot
            worst = max(worst, np.abs(bias).max())
    assert worst < 0.05, f"largest bias {worst:.4f} px"


def test_downlink_centroid_from_S_is_unbiased_across_subpixel_positions():
    worst = 0.0
    for ox in OFFSETS:
        for oy in OFFSETS:
            spot = (90.0 + ox, 90.0 + oy)
            p = params(0.4)
            p.background_flux = 0.0  # the paper's S centroid includes the background; here the optics alone
            _, down, _, _ = run_mode3(p, 0.0, REF, 10, downlink=(spot[0], spot[1], 1e8))
            worst = max(worst, np.abs(down.mean(axis=0) - spot).max())
    assert worst < 0.05, f"largest downlink bias {worst:.4f} px"


def test_small_spot_pixel_phase_error_follows_the_pixelated_model():
    """sigma = 0.3 px (default): eq 23 with W has a pixel-phase (granularity) error of up to ~0.2 px, the
    paper's loss of sensitivity inside a pixel (section 3.4). The measured mean centroid follows the erf model
    to within the noise, so the error is the optics and the estimator, not a simulation artefact."""
    frames = 200
    for ox in (0.0, 0.1, 0.25, 0.4):
        spot = (REF[0] + ox, REF[1])
        up, _, x0, y0 = run_mode3(params(0.3), 1e6, spot, frames)
        cols = np.arange(x0[0], x0[0] + 4)
        rows = np.arange(y0[0], y0[0] + 4)
        ex, ey = expected_centroid(spot[0], spot[1], 0.3, 1e6, cols, rows)
        se = up.std(axis=0) / np.sqrt(frames)
        assert abs(up[:, 0].mean() - ex) < 5 * se[0] + 1e-3, (ox, up[:, 0].mean(), ex)
        assert abs(up[:, 1].mean() - ey) < 5 * se[1] + 1e-3
    # at 0.25 px from the corner the error is large, as the model says
    assert expected_centroid(64.25, 64.0, 0.3, 1e6, cols, rows)[0] - 64.25 > 0.15


def fisher_bound(x, y, sigma, lam_s, cols, rows, E=0.0):
    """Cramer-Rao bound [px] on x for Poisson class counts of the window's pixels (the data U, V, S come
    from), by finite differences of the erf model: I = sum over pixels and classes of (d mu / dx)^2 / mu."""
    on = np.array([1.0, 1.0 - E, E, 0.0]) * T / 4
    e = 1e-6
    P = fractions(x, y, sigma, cols, rows)
    dPx = (fractions(x + e, y, sigma, cols, rows) - fractions(x - e, y, sigma, cols, rows)) / (2 * e)
    dPy = (fractions(x, y + e, sigma, cols, rows) - fractions(x, y - e, sigma, cols, rows)) / (2 * e)
    info = np.zeros((2, 2))
    for c in range(4):
        mu = LAM_B * T / 4 + 2 * lam_s * P * on[c]
        g = np.stack([2 * lam_s * dPx * on[c], 2 * lam_s * dPy * on[c]])
        info += np.einsum("aij,bij->ab", g, g / mu)
    return float(np.sqrt(np.linalg.inv(info)[0, 0]))


@pytest.mark.parametrize("track", [4, 2])
def test_centroid_noise_respects_the_cramer_rao_bound_at_the_operating_point(track):
    """Noise of the W centroid at the tracking point against the CRB. The estimator's gain g = dE[x]/dx is
    not 1 for a small spot (about 2.6 at a pixel corner), so the bound is var >= g^2 CRB^2 (biased-estimator
    form). The sample variance's lower 5-sigma limit must stay above it."""
    lam_s, frames = 1e5, 4000
    up, _, x0, y0 = run_mode3(params(0.3, seed=3), lam_s, REF, frames, track=track)
    a = 1 if track == 2 else 0
    cols = np.arange(x0[0] + a, x0[0] + a + track)
    rows = np.arange(y0[0] + a, y0[0] + a + track)
    crb = fisher_bound(REF[0], REF[1], 0.3, lam_s, cols, rows)
    d = 1e-4
    g = (expected_centroid(REF[0] + d, REF[1], 0.3, lam_s, cols, rows)[0]
         - expected_centroid(REF[0] - d, REF[1], 0.3, lam_s, cols, rows)[0]) / (2 * d)
    std = up[:, 0].std()
    lower = std * (1 - 5 * np.sqrt(1 / (2 * frames)))
    assert lower > abs(g) * crb, f"std {std:.4f} px, gain {g:.2f}, CRB {crb:.4f} px"
    # Not wildly inefficient either at this signal level (1000 counts per frame): within a factor 2.
    assert std / abs(g) < 2 * crb


def test_two_by_two_windows_reduce_the_centroid_noise():
    """Section 5: 4 pixels instead of 16 reduce the centroid noise (fewer squared-noise pixels at long lever
    arms). Compared on the same frames (paired), at a weak beacon of 5e3 photons/s where it matters."""
    frames = 4000
    p = params(0.3, seed=4)
    up4, _, _, _ = run_mode3(p, 5e3, REF, frames, track=4)
    up2, _, _, _ = run_mode3(p, 5e3, REF, frames, track=2)
    e4 = (up4[:, 0] - up4[:, 0].mean()) ** 2
    e2 = (up2[:, 0] - up2[:, 0].mean()) ** 2
    d = e4 - e2
    assert d.mean() > 4 * d.std() / np.sqrt(frames), f"var 4x4 {e4.mean():.4f}, 2x2 {e2.mean():.4f}"

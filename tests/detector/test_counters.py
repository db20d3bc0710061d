"""Counter statistics of the detector model against the paper's eqs 20-21, through pysim._core and the FMU.

With N square-wave periods of four slots in T_int = 4 N T_s, a pixel of signal lambda_s and background
lambda_b gives E[U] = 4N(1-E) lambda_s T_s, E[V] = 4N E lambda_s T_s, Var[U] = Var[V] = 4N (lambda_b +
lambda_s) T_s (eqs 20-21), and E[S] = Var[S] = (lambda_s + lambda_b) T_int. Window sums add over pixels
(the pixels are independent). Tolerances are 5 standard errors of the sample mean and variance over the
frames (variance of a sample variance: (kappa_4 + 2 sigma^4) / n, with kappa_4 = the total mean count for
these sums of Poisson counts).
"""
from __future__ import annotations

import numpy as np
import pytest

from pysim import _core

det = _core.detector
H = 1e-3
SPF = 10
T_INT = SPF * H


def window_sums(c: np.ndarray, k: int) -> np.ndarray:
    """Per-frame sums of a (frames, 1024) readout over window k."""
    return c[:, 16 * k:16 * k + 16].sum(axis=1)


def expected(lam_s_window: float, lam_b: float, E: float, slot_time: float) -> dict:
    """Eqs 20-21 for the sums over a 4 x 4 window."""
    N = T_INT / (4 * slot_time)
    var = 4 * N * (16 * lam_b + lam_s_window) * slot_time
    return {"EU": 4 * N * (1 - E) * lam_s_window * slot_time, "EV": 4 * N * E * lam_s_window * slot_time,
            "ES": var, "var": var}


def check_moments(U, V, S, e, label):
    n = len(U)
    for name, x, mean in (("U", U, e["EU"]), ("V", V, e["EV"]), ("S", S, e["ES"])):
        se_mean = np.sqrt(e["var"] / n)
        se_var = np.sqrt((e["var"] + 2 * e["var"] ** 2) / n)
        assert abs(x.mean() - mean) < 5 * se_mean, f"{label}: mean {name} {x.mean():.2f} vs eq 20-21 {mean:.2f}"
        assert abs(x.var() - e["var"]) < 5 * se_var, f"{label}: var {name} {x.var():.1f} vs {e['var']:.1f}"


@pytest.mark.parametrize("E", [0.0, 0.25, 0.6, 0.95])
def test_eqs_20_21_hold_for_window_sums(E, mode1, gauss_fraction):
    p = det.ArrayParams()
    p.counter_offset = E
    p.earth_flux = 0.0
    p.background_flux = 8e3
    p.uplink_sigma = 0.45
    p.seed = 21
    x0, y0 = mode1
    k = 27  # window at columns 54..57, rows 54..57
    ux, uy, flux = 56.3, 55.6, 6e4
    r = det.simulate(p, ux, uy, flux, steps_per_frame=SPF, h=H, n_frames=3000, x0=x0, y0=y0)
    lam_w = flux * gauss_fraction(54, 58, ux, 0.45) * gauss_fraction(54, 58, uy, 0.45)
    e = expected(lam_w, 8e3, E, p.slot_time)
    check_moments(window_sums(r["U"], k), window_sums(r["V"], k), window_sums(r["S"], k), e, f"E={E}")
    # Background-only windows: zero-mean up-down counters with the background's variance.
    e0 = expected(0.0, 8e3, E, p.slot_time)
    check_moments(window_sums(r["U"], 0), window_sums(r["V"], 0), window_sums(r["S"], 0), e0, f"E={E} background")


def test_pixel_counters_are_uncorrelated_under_uniform_light(mode1):
    """Under a constant intensity U, V and the class counts are uncorrelated (the chi-square basis of eq 22)."""
    p = det.ArrayParams()
    p.earth_flux = 0.0
    p.counter_offset = 0.4
    x0, y0 = mode1
    r = det.simulate(p, 0.0, 0.0, 0.0, steps_per_frame=1, h=T_INT, n_frames=400, x0=x0, y0=y0)
    U, V = r["U"].ravel(), r["V"].ravel()
    n = U.size
    rho = np.corrcoef(U, V)[0, 1]
    assert abs(rho) < 5 / np.sqrt(n)


def test_expected_counts_match_eqs_20_21_exactly(gauss_fraction):
    """The model's mean counts (no noise) equal eqs 20-21 to rounding, for a spot inside one pixel region."""
    for E in (0.0, 0.3, 0.7):
        p = det.ArrayParams()
        p.counter_offset = E
        p.earth_flux = 0.0
        p.background_flux = 2e4
        r = det.simulate(p, 20.5, 99.5, 1e5, steps_per_frame=SPF, h=H, expected=True)
        lam_s = 1e5 * gauss_fraction(20, 21, 20.5, p.uplink_sigma) * gauss_fraction(99, 100, 99.5, p.uplink_sigma)
        N = T_INT / (4 * p.slot_time)
        U, V, S = r["U"][0, 99, 20], r["V"][0, 99, 20], r["S"][0, 99, 20]
        assert U == pytest.approx(4 * N * (1 - E) * lam_s * p.slot_time, rel=1e-9)
        assert V == pytest.approx(4 * N * E * lam_s * p.slot_time, rel=1e-9)
        assert S == pytest.approx((lam_s + 2e4) * T_INT, rel=1e-9)


def test_statistics_through_the_fmu(make_detector, gauss_fraction):
    """The same eqs 20-21 check with counts read from the FMU (FMI 2, low-level calls)."""
    E, lam_b, flux, sigma = 0.3, 1e4, 5e4, 0.5
    d = make_detector({"counter_offset": E, "background.flux": lam_b, "earth.flux": 0.0, "uplink.sigma": sigma,
                       "seed": 9})
    k = 36  # mode 1 window at columns 70..73, rows 70..73
    ux, uy = 72.4, 71.7
    frames = 1500
    sums = np.zeros((frames, 3))
    for f in range(frames):
        for _ in range(SPF):
            d.step(ux, uy, flux)
        frame, c = d.read()
        assert frame == f + 1
        sums[f] = c[:, 16 * k:16 * k + 16].sum(axis=1)
    lam_w = flux * gauss_fraction(70, 74, ux, sigma) * gauss_fraction(70, 74, uy, sigma)
    e = expected(lam_w, lam_b, E, 1e-6)
    check_moments(sums[:, 0], sums[:, 1], sums[:, 2], e, "FMU")

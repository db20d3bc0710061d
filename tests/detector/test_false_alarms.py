"""False alarms on background-only frames against the design PFA, for the thresholds of eq 22.

Frames come from the detector model (Poisson photon counts per counter class), windows of the mode 1
layout, uniform background of mu = lambda_b T_int = 100 counts per pixel (Figure 3's 1e4 photons/s for
0.01 s), no signal. 20000 frames x 64 windows = 1.28e6 independent window trials. A measured number of false
alarms k is checked against a rate p with |k - n p| <= 5 sqrt(n p (1 - p)) (binomial, two-sided, ~6e-7 of
failing by chance).
"""
from __future__ import annotations

import numpy as np
import pytest

from pysim import _core

det = _core.detector
proc = _core.processing
MU = 100.0
FRAMES = 20000
CHUNK = 2500


@pytest.fixture(scope="module")
def background_frames():
    """Window sums Z for both statistics and the readout S of background-only frames."""
    p = det.ArrayParams()
    p.earth_flux = 0.0
    p.background_flux = MU / 0.01
    p.counter_offset = 0.3
    p.seed = 2024
    k = np.arange(64)
    x0, y0 = (16 * (k % 8) + 6).astype(np.int32), (16 * (k // 8) + 6).astype(np.int32)
    Z = {proc.Statistic.SquareLaw: [], proc.Statistic.BackgroundRobust: []}
    raw = []
    for start in range(0, FRAMES, CHUNK):
        # one 10 ms step per frame: the background is constant, so this equals ten 1 ms steps
        r = det.simulate(p, 64.0, 64.0, 0.0, steps_per_frame=1, h=0.01, n_frames=CHUNK, x0=x0, y0=y0,
                         first_step=start)
        w = r["U"] ** 2 + r["V"] ** 2
        Z[proc.Statistic.SquareLaw].append(w.reshape(CHUNK, 64, 16).sum(-1))
        Z[proc.Statistic.BackgroundRobust].append((w - 2 * r["S"]).reshape(CHUNK, 64, 16).sum(-1))
        if start == 0:
            raw = (r["U"], r["V"], r["S"], x0, y0)
    return {s: np.concatenate(z) for s, z in Z.items()}, raw


@pytest.mark.parametrize("statistic", [proc.Statistic.SquareLaw, proc.Statistic.BackgroundRobust])
def test_mean_and_variance_of_z_are_the_exact_ones(background_frames, statistic):
    """Eq 22 uses E[Z] = 32 mu and sd[Z] = 8 mu (T_int = 4 N T_s). The exact counting model gives E[Z] = 32 mu
    (0 for U^2 + V^2 - 2S) and Var[Z] = 64 mu^2 + 64 mu (64 mu^2): the measured moments must match these
    within 5 standard errors (that of the sample variance from the sample's fourth central moment)."""
    Z = background_frames[0][statistic].ravel()
    n = Z.size
    square = statistic == proc.Statistic.SquareLaw
    mean, var = (32 * MU, 64 * MU ** 2 + 64 * MU) if square else (0.0, 64 * MU ** 2)
    exact = proc.ExactDistribution(MU, 16, statistic)
    assert exact.mean() == pytest.approx(mean, abs=1e-6 * MU)
    assert exact.variance() == pytest.approx(var, rel=1e-6)
    m4 = ((Z - Z.mean()) ** 4).mean()
    assert abs(Z.mean() - mean) < 5 * np.sqrt(var / n)
    assert abs(Z.var() - var) < 5 * np.sqrt((m4 - Z.var() ** 2) / n)


def within(k: int, n: int, p: float, sigmas: float = 5.0) -> bool:
    return abs(k - n * p) <= sigmas * np.sqrt(n * p * (1 - p))


THRESHOLDS = {"gaussian": proc.threshold_gaussian, "chi-square": proc.threshold_chi_square,
              "exact": proc.threshold_exact}


@pytest.mark.parametrize("statistic", [proc.Statistic.SquareLaw, proc.Statistic.BackgroundRobust])
@pytest.mark.parametrize("pfa", [1e-2, 1e-3])
def test_false_alarm_rates_against_design(background_frames, statistic, pfa):
    Z = background_frames[0][statistic]
    n = Z.size
    exact = proc.ExactDistribution(MU, 16, statistic)
    rates = {}
    for name, fn in THRESHOLDS.items():
        gamma = fn(pfa, MU, 16, statistic)
        k = int((Z >= gamma).sum())
        p_model = exact.sf(gamma)  # the rate the Poisson counting model predicts for this threshold
        rates[name] = (k / n, p_model)
        # The simulated detector and the exact distribution of Z agree for every threshold.
        assert within(k, n, p_model), f"{name}: {k} false alarms in {n}, model predicts {n * p_model:.0f}"
    # The exact threshold meets the design PFA within its statistical bound; the lattice of Z (even values)
    # only lowers the achieved rate a little.
    k_exact = rates["exact"][0] * n
    assert rates["exact"][1] <= pfa
    assert within(round(k_exact), n, pfa), f"exact threshold: measured {rates['exact'][0]:.3g} vs design {pfa:g}"
    # The Gaussian approximation as printed in eq 22 false-alarms far more often than designed: Z's right
    # tail (chi-square-like) is heavier than the normal's.
    assert rates["gaussian"][0] > pfa + 5 * np.sqrt(pfa * (1 - pfa) / n)
    assert rates["gaussian"][1] > 1.8 * pfa


def test_processor_end_to_end_with_estimated_background(background_frames):
    """The flight path: background estimated from S, exact threshold, mode 1 combination and 3-sample AND."""
    U, V, S, x0, y0 = background_frames[1]
    pfa = 1e-2
    c = proc.Config()
    c.threshold = proc.ThresholdMethod.ExactPoisson
    c.pfa = pfa
    pr = proc.Processor(c)
    flags = np.zeros((len(U), 64), bool)
    raw = np.zeros(len(U), bool)
    anded = np.zeros(len(U), bool)
    for f in range(len(U)):
        r = pr.process(U[f], V[f], S[f], x0, y0, 1)
        flags[f] = r.window_valid
        raw[f] = r.uplink_valid_raw
        anded[f] = r.uplink_valid
    assert pr.background_estimate == pytest.approx(MU, rel=0.02)
    n = flags.size
    assert within(int(flags.sum()), n, pfa), f"{flags.sum()} window false alarms, design {n * pfa:.0f}"
    # eq 30: F_R = F(k*) with k* = argmax Z is high iff any window is: P = 1 - (1 - PFA)^64.
    assert np.array_equal(raw, flags.any(axis=1))
    q = 1 - (1 - pfa) ** 64
    assert within(int(raw.sum()), len(raw), q)
    # The 3-sample AND: indicators of three consecutive raw flags; their sum's variance includes the
    # overlaps of neighbouring triples: n [q^3 - q^6 + 2 (q^4 - q^6) + 2 (q^5 - q^6)].
    m = len(raw) - 2
    expect = m * q ** 3
    var = m * (q ** 3 - q ** 6 + 2 * (q ** 4 - q ** 6) + 2 * (q ** 5 - q ** 6))
    assert np.array_equal(anded[2:], raw[2:] & raw[1:-1] & raw[:-2])
    assert abs(anded.sum() - expect) <= 5 * np.sqrt(var)

"""DiscreteFilter (Tustin with prewarping), Bessel profiles and the margin tool, against independent
references: scipy's filtering and step responses, analytic margins, and the bilinear map's identity."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from pysim.control.analysis import loop_margins
from pysim.control.filters import DiscreteFilter, bessel_profile, tustin_constant


def _random_design(rng, n_p, n_z):
    poles = -np.abs(rng.uniform(0.5, 60.0, n_p))
    zeros = -np.abs(rng.uniform(0.5, 60.0, n_z))
    return zeros, poles, float(rng.uniform(0.5, 5.0))


@pytest.mark.parametrize("seed", range(5))
def test_discrete_response_is_continuous_at_the_warped_frequency(seed):
    """Tustin's map: H_d(exp(j w T)) = H_c(j c tan(w T / 2)) at every frequency below Nyquist."""
    rng = np.random.default_rng(seed)
    z, p, k = _random_design(rng, 4, 2)
    dt = 0.01
    f = np.linspace(0.01, 49.9, 500)
    filt = DiscreteFilter(z, p, k, dt, prewarp_hz=3.0)
    np.testing.assert_allclose(filt.freqresp_d(f), filt.freqresp_c(filt.warped_hz(f)), rtol=1e-9)
    np.testing.assert_allclose(filt.freqresp_d(f), filt.freqresp_warped(f), rtol=1e-9)
    # Exact at the prewarp frequency.
    np.testing.assert_allclose(filt.freqresp_d(3.0), filt.freqresp_c(3.0), rtol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_discretisation_matches_continuous_below_nyquist(seed):
    """|ln H_d(f) - ln H_c(f)| <= (n_z + n_p) |ln(f_w / f)| (each factor has log-slope <= 1)."""
    rng = np.random.default_rng(100 + seed)
    z, p, k = _random_design(rng, 3, 2)
    dt = 0.001
    filt = DiscreteFilter(z, p, k, dt, prewarp_hz=10.0)
    f = np.logspace(-2, math.log10(0.45 / dt), 400)
    err = np.abs(np.log(filt.freqresp_d(f) / filt.freqresp_c(f)))
    bound = (len(z) + len(p)) * np.abs(np.log(filt.warped_hz(f) / f))
    assert np.all(err <= bound * (1 + 1e-9) + 1e-12)
    # Well below Nyquist (f < fs/20) the warping is below 1 %, so is the response error per factor.
    low = f < 1 / (20 * dt)
    assert np.max(err[low]) < (len(z) + len(p)) * 0.01


def test_step_matches_scipy_filtering():
    rng = np.random.default_rng(7)
    z, p, k = _random_design(rng, 5, 3)
    filt = DiscreteFilter(z, p, k, 0.01, prewarp_hz=2.0)
    u = rng.standard_normal(2000)
    y = np.array([filt.step(float(v)) for v in u])
    num, den, _ = filt.tf_d
    np.testing.assert_allclose(y, signal.lfilter(num, den, u), rtol=1e-8, atol=1e-10 * np.max(np.abs(y)))
    # The state-space realisation reproduces the sections.
    A, B, C, D = filt.ss_d()
    x = np.zeros(A.shape[0])
    y_ss = []
    for v in u:
        y_ss.append((C @ x + D[:, 0] * v)[0])
        x = A @ x + B[:, 0] * v
    np.testing.assert_allclose(y_ss, y, rtol=1e-9, atol=1e-12 * np.max(np.abs(y)))


def test_reset_to_steady_state_and_integrator_refusal():
    filt = DiscreteFilter([-2.0], [-1.0, -5.0], 3.0, 0.01, prewarp_hz=1.0)
    filt.reset(2.5)
    dc = 3.0 * 2.0 / 5.0  # H(0)
    for _ in range(50):
        assert filt.step(2.5) == pytest.approx(dc * 2.5, rel=1e-12)
    integ = DiscreteFilter([], [0.0], 1.0, 0.01, name="integrator")
    integ.reset()
    with pytest.raises(ValueError, match="integrator.*steady state"):
        integ.reset(1.0)


def test_cascade_multiplies_responses():
    a = DiscreteFilter([-1.0], [-10.0], 10.0, 0.01, prewarp_hz=1.0)
    b = DiscreteFilter([], [-3.0, -30.0], 90.0, 0.01, prewarp_hz=20.0)
    c = DiscreteFilter.cascade([a, b])
    f = np.logspace(-2, 1.6, 50)
    np.testing.assert_allclose(c.freqresp_d(f), a.freqresp_d(f) * b.freqresp_d(f), rtol=1e-10)
    np.testing.assert_allclose(c.freqresp_c(f), a.freqresp_c(f) * b.freqresp_c(f), rtol=1e-10)
    u = np.sin(np.arange(300) * 0.3)
    y1 = [b.step(a.step(float(v))) for v in u]
    y2 = [c.step(float(v)) for v in u]
    np.testing.assert_allclose(y2, y1, rtol=1e-10, atol=1e-14)


def test_bad_designs_are_rejected():
    with pytest.raises(ValueError, match="proper"):
        DiscreteFilter([-1.0, -2.0], [-3.0], 1.0, 0.01, name="improper")
    with pytest.raises(ValueError, match="prewarp"):
        tustin_constant(0.01, 60.0)
    with pytest.raises(ValueError, match="dt"):
        tustin_constant(0.0, None)


def test_bessel_profile_is_smooth():
    """Step response of the 4th-order Bessel profile: < 1 % overshoot (Bessel: 0.84 % analog), starts
    with zero slope, follows the analog step response, and its velocity is continuous."""
    dt = 0.01
    bw = 0.2
    prof = bessel_profile(4, bw, dt)
    n = 3000
    y = np.array([prof.step(1.0) for _ in range(n)])
    assert y.max() < 1.01
    assert y[-1] == pytest.approx(1.0, abs=1e-6)
    # Analog reference: a step sampled at t_n = n dt acts, under Tustin's trapezoidal rule, as the analog
    # step seen half a sample later; then the error is second order, a fraction of (w_b dt)^2.
    za, pa, ka = signal.bessel(4, 2 * math.pi * bw, analog=True, output="zpk", norm="mag")
    t_fine = np.linspace(0.0, n * dt + 1.0, 200001)
    _, y_fine = signal.step((za, pa, ka), T=t_fine)
    ya = np.interp((np.arange(n) + 0.5) * dt, t_fine, y_fine)
    assert np.max(np.abs(y - ya)) < (2 * math.pi * bw * dt) ** 2
    v = np.diff(np.concatenate([[0.0], y])) / dt
    a = np.diff(v) / dt
    assert abs(v[0]) < 0.02 * v.max()  # no velocity jump at the step
    # Acceleration bounded by the analog peak (w_b^2 scale): no kinks.
    assert np.max(np.abs(a)) < 2.0 * (2 * math.pi * bw) ** 2


def test_margins_of_analytic_loops():
    f = np.logspace(-3, 3, 200001)
    s = 2j * np.pi * f
    # L = K / (s + 1)^3: phase crossover at w = sqrt(3), |L| = K / 8 there.
    K = 2.0
    m = loop_margins(f, K / (s + 1) ** 3)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(8 / K), abs=1e-3)
    assert m.phase_crossover_hz[0] == pytest.approx(math.sqrt(3) / (2 * math.pi), rel=1e-4)
    # L = K / (s (s + 1)): |L| = 1 at w_c with K = w_c sqrt(w_c^2 + 1); PM = 90 - atan(w_c).
    wc = 2.0
    K = wc * math.sqrt(wc ** 2 + 1)
    m = loop_margins(f, K / (s * (s + 1)))
    assert m.crossover_hz[0] == pytest.approx(wc / (2 * math.pi), rel=1e-4)
    assert m.phase_margin_deg == pytest.approx(90 - math.degrees(math.atan(wc)), abs=1e-3)
    assert m.gain_margin_db == math.inf

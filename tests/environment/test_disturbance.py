"""Disturbance cases (paper section 2.3): consistency, spectra, events, determinism, inputs."""

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import trapezoid

from pysim.environment import (
    DISTURBANCE_CASES,
    FOCAL_PLANE_DIAMETER_RAD,
    AttitudeInterpolator,
    disturbance,
    disturbance_psd,
    mlcd_requirement_psd,
)
from pysim.environment import _rotation as rot


def central_rate(q, h):
    """Body rate from attitude samples: rotation from k-1 to k+1, in BB, over 2h."""
    rel = rot.quat_multiply(q[2:], rot.quat_conjugate(q[:-2]))
    return rot.rotvec_from_quat(rel) / (2 * h)


def predicted_residual_rms(case, h, order, fs):
    """RMS of (central difference - derivative) for a stationary process with the case's PSD.

    The central difference has the frequency response j sin(wh)/h, so its error
    on the k-th derivative is w^(k-1) (w - sin(wh)/h) times the angle; its
    variance is the integral of the PSD times that squared, up to Nyquist (the
    synthesis has no aliasing).  It holds at any wh, so also for 67 Hz wheel
    modes sampled at 200 Hz.
    """
    f = np.linspace(0, fs / 2, 400001)[1:]
    w = 2 * np.pi * f
    gain = w ** (order - 1) * (w - np.sin(w * h) / h)
    return np.sqrt(trapezoid(disturbance_psd(case, f) * gain**2, f))


@pytest.mark.parametrize("case,duration", [("mro-orbit", 40000.0), ("mro-orbit-highrate", 1000.0),
                                           ("mro-cruise", 100000.0), ("mlcd", 1000.0)])
def test_rate_and_acceleration_are_derivatives(case, duration):
    ds = disturbance(case, duration, 11, events=False)
    fs = ds.attrs["sample_rate_hz"]
    h = 1 / fs
    q, w, dw = ds.q.values, ds.w.values, ds.dw.values
    r_w = np.sqrt(np.mean((central_rate(q, h) - w[1:-1]) ** 2))
    r_dw = np.sqrt(np.mean(((w[2:] - w[:-2]) / (2 * h) - dw[1:-1]) ** 2))
    # The residuals are near-white (dominated by the highest frequencies), so
    # with >= 1e5 samples x 3 axes their RMS is known to < 1 %; 10 % is > 10 sigma,
    # while a rate wrong by 1 part in 1000 would add 2e-8 rad/s, 10x the mro-orbit residual.
    assert r_w == pytest.approx(predicted_residual_rms(case, h, 1, fs), rel=0.1)
    assert r_dw == pytest.approx(predicted_residual_rms(case, h, 2, fs), rel=0.1)


def test_event_derivatives_are_consistent():
    quiet = disturbance("mro-orbit", 40000.0, 5, events=False)
    loud = disturbance("mro-orbit", 40000.0, 5)
    assert loud.attrs["event_times_s"].size > 40
    h = 1 / loud.attrs["sample_rate_hz"]

    def residual_ms(ds, step):
        q, w, dw = ds.q.values[::step], ds.w.values[::step], ds.dw.values[::step]
        r_w = np.mean((central_rate(q, step * h) - w[1:-1]) ** 2)
        r_dw = np.mean(((w[2:] - w[:-2]) / (2 * step * h) - dw[1:-1]) ** 2)
        return np.array([r_w, r_dw])

    # Same seed, same background: the events' share of the mean-square residual is the
    # difference.  The events are analytic and slow (spectra below 0.1 Hz, wh < 0.13), so
    # their central-difference error is h^2 x'''/6: doubling h multiplies it by 4 (to within
    # (wh)^2 ~ 2 %); an inconsistent event rate would leave an h-independent floor (ratio 1).
    ev_h = np.sqrt(residual_ms(loud, 1) - residual_ms(quiet, 1))
    ev_2h = np.sqrt(residual_ms(loud, 2) - residual_ms(quiet, 2))
    np.testing.assert_allclose(ev_2h / ev_h, 4.0, rtol=0.1)


def expected_welch(psd, fs, nperseg, f_out):
    """Mean of scipy's Hann-window Welch estimate for a process of one-sided PSD ``psd``.

    E[P(f)] = integral of S(nu) |W(f - nu)|^2 d nu / (fs sum w^2), the PSD
    smoothed by the window's spectral kernel.
    """
    win = signal.get_window("hann", nperseg)
    pad = 16
    kernel = np.abs(np.fft.fft(win, pad * nperseg)) ** 2
    dnu = fs / (pad * nperseg)
    nu = np.arange(pad * nperseg // 2 + 1) * dnu
    s = psd(nu[1:])
    out = []
    for f0 in f_out:
        k = np.rint((f0 - nu[1:]) / dnu).astype(int) % (pad * nperseg)
        out.append(np.sum(s * kernel[k]) * dnu / (fs * np.sum(win**2)))
    return np.array(out)


def welch_check(case, duration, fs, nperseg, band, sample_rate_hz=None):
    ds = disturbance(case, duration, 21, events=False, sample_rate_hz=sample_rate_hz)
    f, p = signal.welch(ds.angle.values, fs=fs, nperseg=nperseg, detrend=False, axis=0)
    p = p.mean(axis=1)  # three independent axes
    sel = (f >= band[0]) & (f <= band[1])
    target = disturbance_psd(case, f[sel])
    bias = expected_welch(lambda x: disturbance_psd(case, x), fs, nperseg, f[sel]) / target
    segments = 2 * ds.sizes["time"] // nperseg - 1
    # Welch with a 50 %-overlap Hann window averages K_eff = segments / 1.056 periodograms
    # per axis; relative std 1/sqrt(3 K_eff).
    rel_std = np.sqrt(1.056 / (3 * segments))
    return 10 * np.log10(p[sel] / target), 10 * np.log10(bias), rel_std


@pytest.mark.parametrize("case,duration,fs,nperseg,band,rate", [
    # Bands: where the case has its power and a Hann window resolves the PSD without
    # leakage bias (below ~0.009 Hz the mro-orbit PSD falls as f^6 under leakage).
    ("mro-orbit", 190000.0, 5.0, 8192, (0.0085, 0.5), None),
    ("mro-cruise", 480000.0, 1.0, 4096, (0.003, 0.3), None),
    ("mro-orbit-highrate", 3000.0, 200.0, 4096, (8.0, 90.0), None),
    ("mlcd", 3000.0, 200.0, 4096, (0.5, 50.0), None),
    ("mlcd", 96000.0, 5.0, 4096, (0.002, 1.0), 5.0),
])
def test_psd_matches_target_within_1_db(case, duration, fs, nperseg, band, rate):
    err_db, bias_db, rel_std = welch_check(case, duration, fs, nperseg, band, rate)
    # The window's smoothing and leakage are small against 1 dB in these bands...
    assert np.max(np.abs(bias_db)) < 0.25
    # ...and 1 dB less that bias is more than 4 standard deviations of the estimate
    # (-0.75 dB = -16 %), so a miss means a wrong generator, not bad luck.
    assert 4 * rel_std < 1 - 10 ** (-0.75 / 10)
    assert np.max(np.abs(err_db)) < 1.0


def test_reaction_wheel_peaks_in_the_highrate_case():
    ds = disturbance("mro-orbit-highrate", 2000.0, 2)
    f, p = signal.welch(ds.angle.values, fs=200.0, nperseg=4096, axis=0)
    p = p.mean(axis=1)
    modes = [12.0, 23.0, 41.0, 67.0]
    for f0 in modes:
        near = np.abs(f - f0) < 2.0
        # the peak lies within the mode's half-power band, +-zeta f0 (zeta = 0.02)
        assert abs(f[near][np.argmax(p[near])] - f0) < 0.02 * f0
    for lo, hi in zip(modes[:-1], modes[1:]):
        valley = p[np.argmin(np.abs(f - np.sqrt(lo * hi)))]
        assert p[np.argmin(np.abs(f - lo))] > 10 * valley and p[np.argmin(np.abs(f - hi))] > 10 * valley
    # No such structure in the 5 Hz on-orbit case's model: it stops at Nyquist 2.5 Hz.
    assert ds.attrs["sample_rate_hz"] == 200.0


@pytest.mark.parametrize("case", DISTURBANCE_CASES)
def test_most_power_below_0_05_hz_and_amplitude_of_the_focal_plane(case):
    fs = {"mro-orbit": 5.0, "mro-orbit-highrate": 200.0, "mro-cruise": 1.0, "mlcd": 200.0}[case]
    # Generated data, events included where the case has them.
    ds = disturbance(case, 50000.0, 4, sample_rate_hz=min(fs, 5.0))
    f, p = signal.welch(ds.angle.values, fs=min(fs, 5.0), nperseg=8192, axis=0)
    p = p.mean(axis=1)
    assert np.sum(p[f < 0.05]) / np.sum(p) > 0.5
    # The model: most power in 0.01-0.03 Hz, RMS 0.1-0.25 of the focal-plane diameter
    # (so that +-3 sigma spans 0.6-1.5 diameters).
    fm = np.logspace(-5, np.log10(fs / 2), 200001)
    s = disturbance_psd(case, fm)
    total = trapezoid(s, fm)
    in_band = (fm >= 0.01) & (fm <= 0.03)
    assert trapezoid(s[in_band], fm[in_band]) / total > 0.5
    assert 0.1 < np.sqrt(total) / FOCAL_PLANE_DIAMETER_RAD < 0.25


def test_events_are_about_one_milliradian():
    quiet = disturbance("mro-orbit", 20000.0, 8, events=False)
    loud = disturbance("mro-orbit", 20000.0, 8)
    ev = loud.angle.values - quiet.angle.values  # same seed, same background
    n = loud.attrs["event_times_s"].size
    # 2.5 events per 1000 s on average (EVENT_TYPES): Poisson mean 50, +-4 sigma.
    assert 22 <= n <= 78
    peak = np.max(np.abs(ev), axis=0)
    assert np.all(peak > 0.5e-3) and np.all(peak < 1.5e-3)  # "on the order of +-1.0 mrad"


def test_deterministic_by_seed_and_scaled():
    a = disturbance("mro-orbit", 200.0, 7)
    b = disturbance("mro-orbit", 200.0, 7)
    c = disturbance("mro-orbit", 200.0, 8)
    d = disturbance("mro-orbit", 200.0, 7, scale=2.0)
    np.testing.assert_array_equal(a.q.values, b.q.values)
    assert not np.allclose(a.angle.values, c.angle.values)
    np.testing.assert_allclose(d.angle.values, 2 * a.angle.values, rtol=1e-12)
    # The rate is J_r(theta) dtheta/dt: linear in the scale up to |theta| ~ 2e-3 relative.
    np.testing.assert_allclose(d.w.values, 2 * a.w.values, rtol=0, atol=2e-3 * np.max(np.abs(d.w.values)))


@pytest.mark.parametrize("case", DISTURBANCE_CASES)
def test_dataset_layout(case):
    ds = disturbance(case, 10.0, 1)
    fs = ds.attrs["sample_rate_hz"]
    assert ds.q.dims == ("time", "quat") and ds.w.dims == ("time", "axis") and ds.dw.dims == ("time", "axis")
    assert ds.sizes["time"] == int(10 * fs) + 1
    np.testing.assert_array_equal(ds.time.values, np.arange(ds.sizes["time"]) / fs)  # t_k = k h
    np.testing.assert_allclose(np.linalg.norm(ds.q.values, axis=1), 1.0, atol=1e-15)


@pytest.mark.parametrize("kwargs,name", [
    (dict(case="mro-orbitt", duration_s=10.0), "case"),
    (dict(case="mro-orbit", duration_s=-1.0), "duration_s"),
    (dict(case="mro-orbit", duration_s=float("nan")), "duration_s"),
    (dict(case="mro-orbit", duration_s=True), "duration_s"),
    (dict(case="mro-orbit", duration_s=10.0, scale=-1.0), "scale"),
    (dict(case="mro-orbit", duration_s=10.0, sample_rate_hz=0.0), "sample_rate_hz"),
])
def test_bad_inputs_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name) as info:
        disturbance(**kwargs)
    assert "got" in str(info.value)


def test_missing_file_is_reported():
    with pytest.raises(FileNotFoundError, match="no-such.csv"):
        disturbance("no-such.csv", 10.0, 1)


def test_mlcd_filter_fits_the_requirement():
    f = np.logspace(-3, np.log10(50), 2000)
    err = 10 * np.log10(disturbance_psd("mlcd", f) / mlcd_requirement_psd(f))
    assert np.max(np.abs(err)) < 2.0  # docs/environment.md: worst 1.9 dB, at the 0.03 Hz corner


def test_interpolation():
    ds = disturbance("mro-orbit", 20.0, 3)
    interp = AttitudeInterpolator(ds)
    t = ds.time.values
    q, w, dw = interp(t)
    np.testing.assert_allclose(q, ds.q.values, atol=1e-15)
    np.testing.assert_array_equal(w, ds.w.values)
    mid = 0.5 * (t[:-1] + t[1:])
    q, w, dw = interp(mid)
    qm = 0.5 * (ds.q.values[:-1] + ds.q.values[1:])
    np.testing.assert_allclose(q, qm / np.linalg.norm(qm, axis=1, keepdims=True), atol=1e-15)
    np.testing.assert_allclose(dw, 0.5 * (ds.dw.values[:-1] + ds.dw.values[1:]), rtol=1e-12, atol=1e-18)
    assert interp(np.zeros((2, 5)))[0].shape == (2, 5, 4)
    with pytest.raises(ValueError, match=r"within the disturbance record"):
        interp([20.5])

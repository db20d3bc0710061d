"""Stationary Gaussian processes with a prescribed PSD, synthesised in the frequency domain.

A process with one-sided PSD ``S(f)`` has the same distribution as white noise
through a shaping filter ``H`` with ``S = |H(j 2 pi f)|^2`` (paper section 2.3's
"output of this shaping filter").  Drawing independent complex Gaussian Fourier
coefficients on a grid longer than the record (circulant embedding) gives that
process with an error bounded by its autocovariance at the wrap-around lag, and
makes the time derivatives exact: they are the coefficients times ``j 2 pi f``.
One FFT per output replaces a sample-by-sample filter recursion, which is what
keeps 1000 s at 1 kHz well under a second.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import fft


def synthesize(
    psd: Callable[[np.ndarray], np.ndarray],
    n: int,
    fs: float,
    rng: np.random.Generator,
    *,
    n_series: int = 1,
    derivatives: int = 0,
    margin_samples: int = 0,
    single: bool = False,
) -> np.ndarray:
    """Draw ``n_series`` independent realisations of a Gaussian process and its derivatives.

    Parameters
    ----------
    psd : callable
        One-sided PSD (units^2/Hz) as a function of frequency (Hz) >= 0.
    n : int
        Samples per series, at times ``k / fs``.
    fs : float
        Sample rate (Hz).
    rng : numpy.random.Generator
        Source of the random coefficients.
    n_series : int
        Number of independent series.
    derivatives : int
        Number of time derivatives returned besides the process (0, 1 or 2).
    margin_samples : int
        Extra grid length beyond ``n``; must exceed the lag beyond which the
        autocovariance is negligible, so the circular wrap does not correlate the
        end of the record with its start.
    single : bool
        Work in float32 (half the memory traffic, twice as fast); enough for
        a fluctuation that is then transformed, not differentiated.

    Returns
    -------
    ndarray, shape (derivatives + 1, n_series, n)
        The process (index 0) and its derivatives (units/s, units/s^2).
    """
    m = int(fft.next_fast_len(n + max(int(margin_samples), 1), real=True))
    f = np.arange(m // 2 + 1) * (fs / m)
    s = np.asarray(psd(f), dtype=float)
    # Variance of the real series = sum over +-f of E|X|^2 = sum S df, so each
    # of the real and imaginary parts has variance S df / 4 (irfft scales by 1/m).
    amp = np.sqrt(np.maximum(s, 0.0) * (fs / m) / 4.0) * m
    amp[0] = 0.0  # the processes have zero mean
    if m % 2 == 0:
        amp[-1] = 0.0  # a real Nyquist coefficient has no well-defined derivative
    real = np.float32 if single else np.float64
    # Real and imaginary parts drawn together and viewed as complex: no temporaries.
    coef = rng.standard_normal((n_series, f.size, 2), dtype=real).view(np.complex64 if single else np.complex128)
    coef = coef[..., 0]
    coef *= amp.astype(real)
    spectra = [coef]
    jw = (2j * np.pi * f).astype(coef.dtype)
    for _ in range(derivatives):
        spectra.append(spectra[-1] * jw)
    out = fft.irfft(np.stack(spectra) if derivatives else coef[None], n=m, axis=-1, workers=-1)
    return out[..., :n]

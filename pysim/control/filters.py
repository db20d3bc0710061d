"""Discrete filters made from continuous designs (the margin tools are in :mod:`pysim.control.analysis`).

A controller here *is* its design (after python-control's ``sample(Ts, 'tustin', prewarp)``):
a :class:`DiscreteFilter` keeps the continuous zeros, poles and gain it was made from, the discrete
zeros, poles and gain that Tustin's rule with prewarping gives, and the second-order sections that run
them.  Tests compute margins from the same object that the flight software steps.

Tustin with prewarping at ``w_p`` substitutes ``s = c (z - 1) / (z + 1)`` with
``c = w_p / tan(w_p T / 2)`` (plain Tustin has ``c = 2 / T``), so the discrete response at
``z = exp(j w T)`` equals the continuous one at the warped frequency ``c tan(w T / 2)``; the two agree
exactly at ``w_p``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from ..constants import TWO_PI

__all__ = ["DiscreteFilter", "bessel_profile", "tustin_constant"]


def tustin_constant(dt: float, prewarp_hz: float | None) -> float:
    """Return the constant ``c`` of Tustin's substitution ``s = c (z - 1) / (z + 1)``.

    Parameters
    ----------
    dt : float
        Sample interval [s].
    prewarp_hz : float or None
        Frequency [Hz] where the discrete response equals the continuous one; None for plain Tustin.

    Returns
    -------
    float
        ``2 / dt`` without prewarping, else ``w_p / tan(w_p dt / 2)``.
    """
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ValueError(f"tustin_constant: dt={dt!r}, expected a finite sample interval > 0 s")
    if prewarp_hz is None:
        return 2.0 / dt
    w_p = TWO_PI * prewarp_hz
    if not (0.0 < w_p * dt / 2.0 < math.pi / 2.0):
        raise ValueError(
            f"tustin_constant: prewarp_hz={prewarp_hz!r}, expected 0 < prewarp < Nyquist = {0.5 / dt} Hz"
        )
    return w_p / math.tan(w_p * dt / 2.0)


class DiscreteFilter:
    """SISO discrete filter made from a continuous zero-pole-gain design by Tustin with prewarping.

    Parameters
    ----------
    zeros, poles : array_like of complex
        Continuous zeros and poles [rad/s] (conjugate pairs complete).  ``len(zeros) <= len(poles)``
        (proper designs only).
    gain : float
        Continuous gain ``k`` of ``H(s) = k prod(s - z) / prod(s - p)``.
    dt : float
        Sample interval [s] at which :meth:`step` is called.
    prewarp_hz : float or None
        Frequency [Hz] where the discrete and continuous responses coincide (typically the loop's
        crossover or the filter's corner); None for plain Tustin.
    name : str
        Used in error messages and reprs.

    Notes
    -----
    The discrete filter runs as a cascade of direct-form-II-transposed second-order sections on plain
    Python floats: :meth:`step` allocates nothing, and sections keep clustered low-frequency poles
    (z close to 1) well conditioned where one high-order polynomial would not be.
    """

    def __init__(self, zeros, poles, gain: float, dt: float, prewarp_hz: float | None = None,
                 name: str = "filter"):
        self.name = str(name)
        z = np.atleast_1d(np.asarray(zeros, dtype=complex))
        p = np.atleast_1d(np.asarray(poles, dtype=complex))
        k = float(gain)
        if z.size > p.size:
            raise ValueError(f"{self.name}: {z.size} zeros and {p.size} poles, expected a proper design "
                             "(no more zeros than poles)")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(p)) and math.isfinite(k)):
            raise ValueError(f"{self.name}: zeros={z}, poles={p}, gain={k}: expected finite values")
        self.dt = float(dt)
        self.prewarp_hz = prewarp_hz
        self.zpk_c = (z, p, k)
        c = tustin_constant(self.dt, prewarp_hz)
        self._c = c
        if p.size == 0:
            self.zpk_d = (np.zeros(0, complex), np.zeros(0, complex), k)
            sos = np.zeros((0, 6))
            self._static_gain = k
        else:
            # scipy's bilinear_zpk maps s = 2 fs (z - 1)/(z + 1): an equivalent fs of c/2 gives the prewarp.
            zd, pd, kd = signal.bilinear_zpk(z, p, k, fs=c / 2.0)
            self.zpk_d = (np.asarray(zd, complex), np.asarray(pd, complex), float(np.real(kd)))
            sos = signal.zpk2sos(zd, pd, float(np.real(kd)), pairing="nearest")
            self._static_gain = None
        self._parts = (self,)
        self._set_sections(sos)

    def _set_sections(self, sos) -> None:
        """Store the second-order sections as plain floats and zero the state."""
        self.sos = np.asarray(sos, dtype=float).reshape(-1, 6)
        # Flat lists of plain floats: the per-call work is then a few multiply-adds per section.
        self._sec = [tuple(float(v) for v in (s[0], s[1], s[2], s[4], s[5])) for s in self.sos]
        self._n = len(self._sec)
        self._st = [0.0] * (2 * self._n)
        self.y = 0.0  #: last output

    @classmethod
    def cascade(cls, parts, name: str = "cascade") -> "DiscreteFilter":
        """Series connection of filters with the same ``dt``, each discretised with its own prewarp.

        The result's continuous design is the product of the parts' designs; its discrete response is
        the product of theirs (each part's warping applies to that part).
        """
        parts = list(parts)
        if not parts:
            raise ValueError(f"{name}: cascade of no filters")
        dt = parts[0].dt
        for p in parts:
            if not isinstance(p, DiscreteFilter) or p.dt != dt:
                raise ValueError(f"{name}: cascade parts must be DiscreteFilters with dt = {dt}, got {p!r}")
        self = cls.__new__(cls)
        self.name = str(name)
        self.dt = dt
        self.prewarp_hz = tuple(p.prewarp_hz for p in parts)
        self._c = None
        self.zpk_c = (np.concatenate([p.zpk_c[0] for p in parts]), np.concatenate([p.zpk_c[1] for p in parts]),
                      float(np.prod([p.zpk_c[2] for p in parts])))
        self.zpk_d = (np.concatenate([p.zpk_d[0] for p in parts]), np.concatenate([p.zpk_d[1] for p in parts]),
                      float(np.prod([p.zpk_d[2] for p in parts])))
        static = [p._static_gain for p in parts if p._static_gain is not None]
        dyn = [p.sos for p in parts if p._static_gain is None]
        if dyn:
            sos = np.vstack(dyn)
            if static:
                sos = sos.copy()
                sos[0, :3] *= float(np.prod(static))
            self._static_gain = None
        else:
            sos = np.zeros((0, 6))
            self._static_gain = float(np.prod(static))
        self._parts = tuple(q for p in parts for q in p._parts)
        self._set_sections(sos)
        return self

    # ----------------------------------------------------------------------------------- lifecycle
    def reset(self, u0: float = 0.0) -> None:
        """Set the state to the steady state for a constant input ``u0`` (zero by default).

        Raises
        ------
        ValueError
            If ``u0`` is not zero and the filter has a pole at z = 1 (an integrator has no steady state).
        """
        u = float(u0)
        x = u
        for i, (b0, b1, b2, a1, a2) in enumerate(self._sec):
            den = 1.0 + a1 + a2
            if abs(den) < 1e-14:
                if u != 0.0:
                    raise ValueError(f"{self.name}: reset(u0={u0!r}) has no steady state (pole at z = 1); "
                                     "expected u0 = 0 for a filter with an integrator")
                self._st[2 * i] = 0.0
                self._st[2 * i + 1] = 0.0
                x = 0.0
                continue
            y = (b0 + b1 + b2) / den * x
            self._st[2 * i + 1] = b2 * x - a2 * y
            self._st[2 * i] = (b1 + b2) * x - (a1 + a2) * y
            x = y
        self.y = x * self._static_gain if self._static_gain is not None else x

    def step(self, u: float) -> float:
        """Advance one sample with input ``u`` and return the output."""
        if self._static_gain is not None:
            self.y = self._static_gain * u
            return self.y
        x = u
        st = self._st
        i = 0
        for b0, b1, b2, a1, a2 in self._sec:
            y = b0 * x + st[i]
            st[i] = b1 * x - a1 * y + st[i + 1]
            st[i + 1] = b2 * x - a2 * y
            x = y
            i += 2
        self.y = x
        return x

    # ------------------------------------------------------------------------------------ analysis
    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.zpk_c[1].size)

    @property
    def tf_c(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous transfer function ``(num, den)`` in descending powers of s."""
        z, p, k = self.zpk_c
        return np.real(k * np.poly(z)) if z.size else np.array([k]), np.real(np.poly(p))

    @property
    def tf_d(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Discrete transfer function ``(num, den, dt)`` in descending powers of z."""
        z, p, k = self.zpk_d
        num = np.real(k * np.poly(z)) if z.size else np.array([k])
        return num, np.real(np.poly(p)), self.dt

    def freqresp_c(self, f_hz) -> np.ndarray:
        """Continuous frequency response ``H(j 2 pi f)``."""
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        return _zpk_eval(self.zpk_c, s)

    def freqresp_d(self, f_hz) -> np.ndarray:
        """Discrete frequency response ``H(exp(j 2 pi f dt))``."""
        zz = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) * self.dt)
        return _zpk_eval(self.zpk_d, zz)

    def warped_hz(self, f_hz) -> np.ndarray:
        """Continuous frequency [Hz] whose response the discrete filter shows at ``f_hz``."""
        if self._c is None:
            raise ValueError(f"{self.name}: a cascade of differently prewarped parts has no single warping; "
                             "use freqresp_warped")
        w = 2 * np.pi * np.asarray(f_hz, dtype=float)
        return self._c * np.tan(w * self.dt / 2.0) / (2 * np.pi)

    def freqresp_warped(self, f_hz) -> np.ndarray:
        """Continuous design response at each part's warped frequency: equals :meth:`freqresp_d` exactly
        (the identity of Tustin's map), which tests use to check the discretisation."""
        f = np.asarray(f_hz, dtype=float)
        out = np.ones(f.shape, dtype=complex)
        for p in self._parts:
            w = 2 * np.pi * f
            fw = p._c * np.tan(w * self.dt / 2.0) / (2 * np.pi)
            out = out * p.freqresp_c(fw)
        return out

    def ss_d(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Discrete state-space ``(A, B, C, D)`` realising the same cascade of sections.

        The state ordering is that of the sections (two per section), so a state-space model stepped
        from zero reproduces :meth:`step` to rounding.
        """
        n = 2 * self._n
        if self._n == 0:
            return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[self._static_gain]])
        # Section i: y_i = b0 x_i + s1; s1' = b1 x_i - a1 y_i + s2; s2' = b2 x_i - a2 y_i,
        # with x_0 = u and x_i = y_{i-1}; expand each x_i as (row over states, coefficient of u).
        A = np.zeros((n, n))
        B = np.zeros((n, 1))
        xin_s = np.zeros(n)
        xin_u = 1.0
        for i, (b0, b1, b2, a1, a2) in enumerate(self._sec):
            y_s = b0 * xin_s.copy()
            y_s[2 * i] += 1.0
            y_u = b0 * xin_u
            A[2 * i] = b1 * xin_s - a1 * y_s
            A[2 * i, 2 * i + 1] += 1.0
            B[2 * i, 0] = b1 * xin_u - a1 * y_u
            A[2 * i + 1] = b2 * xin_s - a2 * y_s
            B[2 * i + 1, 0] = b2 * xin_u - a2 * y_u
            xin_s, xin_u = y_s, y_u
        return A, B, xin_s.reshape(1, n), np.array([[xin_u]])

    def __repr__(self) -> str:
        return (f"DiscreteFilter({self.name!r}, order={self.order}, dt={self.dt}, "
                f"prewarp_hz={self.prewarp_hz})")


def _zpk_eval(zpk, x) -> np.ndarray:
    """``k prod(x - z) / prod(x - p)`` at the points ``x``."""
    z, p, k = zpk
    x = np.asarray(x, dtype=complex)
    num = np.full(x.shape, k, dtype=complex)
    for zi in z:
        num = num * (x - zi)
    den = np.ones(x.shape, dtype=complex)
    for pi in p:
        den = den * (x - pi)
    return num / den


def bessel_profile(order: int, bandwidth_hz: float, dt: float, name: str = "bessel") -> DiscreteFilter:
    """Unit-DC-gain Bessel low-pass used to profile reference changes.

    Parameters
    ----------
    order : int
        Filter order (the step response then has ``order - 1`` continuous derivatives).
    bandwidth_hz : float
        -3 dB frequency [Hz] of the continuous design (scipy's ``norm='mag'``).
    dt : float
        Sample interval [s].
    name : str
        Name for messages.

    Returns
    -------
    DiscreteFilter
        Prewarped at ``bandwidth_hz``.
    """
    if not (isinstance(order, int) and 1 <= order <= 8):
        raise ValueError(f"{name}: order={order!r}, expected an integer in [1, 8]")
    w = 2 * np.pi * bandwidth_hz
    z, p, k = signal.bessel(order, w, btype="low", analog=True, output="zpk", norm="mag")
    return DiscreteFilter(z, p, k, dt, prewarp_hz=bandwidth_hz, name=name)

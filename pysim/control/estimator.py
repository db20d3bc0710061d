"""Model-based estimator of the uplink spot position (beyond the paper: its section 5, "estimation").

The paper's future-work paragraph: smooth the centroid measurements with models of the platform
actuator response (eqs 24-25 with the local damping) and of the basebody disturbance, from the pitch
and yaw torque commands and the centroids; handle the poorly known disturbance with multiple-model
adaptive estimation (MMAE), so that the estimator's bandwidth widens during big orbital events.

One axis (pitch -> spot y, yaw -> spot x, eq. 25's sign on yaw), SI before scaling::

    J theta'' = u - k_umb (theta - xi_0),      u = tau - C_local(theta - xi_0)    (eqs 24-25, Figure 4)
    xi_0 = basebody angle, xi_i' = xi_{i+1},   xi_{n-1}' = w  (white, one-sided PSD q)
    y = s K_OS theta  (s = +1 pitch, -1 yaw),  z[n] = mean of y over frame n + eta[n]

``theta`` is the platform's inertial angle about the axis, ``xi`` an n-fold integrated white noise
standing for the basebody angle (the local loop and the umbilical act on ``theta - xi_0``, the LVDTs'
relative angle).  ``q`` is fitted so that ``q / (2 pi f)^(2 n)`` equals the basebody PSD the flight
software is given as data (``disturbance_psd``, a function of frequency: the master passes the
environment's PSD of ``control.estimator.disturbance_case``) where the PSD that reaches the focal plane through the
isolator crosses the centroid noise: that crossing sets the estimator's bandwidth.  The platform with
its local loop is discretised at the step ``h`` (zero-order hold, the local filter as the flight
software runs it), the process noise exactly (Van Loan), and the whole lifted to the frame rate with
the frame's moving average and the one-step latency (:func:`pysim.control.design.lift_to_frame`), so
the torque-to-measurement part is exactly the sampled plant the uplink loop is designed on.

The Kalman filter runs at the frame rate with the steady-state gain of the Riccati equation
(``scipy.linalg.solve_discrete_are``); after the loop closes (and after missed frames) it runs the
time-varying recursion from a prior that knows nothing of the spot's position on the array, until the
gain is back at the steady state.  The MMAE runs a bank of such filters with disturbance
intensities spanning ``mmae_span``; the posterior model probabilities follow from each filter's
innovation likelihood, with a floor so that no model dies, and the estimate is their blend.

The flight software (:class:`pysim.control.FlightSoftware`) uses the filtered frame-mean position
``m[n|n]`` in place of the centroid when ``control.uplink.estimator`` is "kalman" or "mmae".  Since
the filter's model of the torque path equals the loop's plant, the loop transfer with the estimator
is the loop's own wherever the plant matches the model (``pysim.control.analysis.estimator_loops`` and
``full_plant_estimator_loops`` check it); what changes is how measurement noise and disturbance reach
the spot (``pysim.control.analysis.predicted_jitter``).  docs/estimation.md has the equations and numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg
from scipy.integrate import trapezoid  # numpy.trapezoid needs numpy 2

from ..constants import ARRAY_PX, TWO_PI
from .config import ControlConfig
from .design import Designs, lift_to_frame
from .filters import DiscreteFilter

__all__ = [
    "AxisModel",
    "DisturbanceModel",
    "KalmanFilter",
    "MultipleModelEstimator",
    "UplinkEstimator",
    "axis_model",
    "fit_disturbance",
    "isolator_transmissibility",
    "noise_variance_px2",
    "system_freqresp",
]

#: [px] the prior 1-sigma of the spot position when the loop closes: the side of the array.
RESTART_SIGMA_PX = float(ARRAY_PX)


# ------------------------------------------------------------------------------------- disturbance
def isolator_transmissibility(f_hz, J: float, k_umb: float, damping: float, pole_hz: float,
                              position_bw_hz: float) -> np.ndarray:
    """Basebody-to-platform angle transfer of one axis, ``(k + C(s)) / (J s^2 + k + C(s))``.

    ``C(s) = K_p + c s w_d / (s + w_d)`` is the local loop (paper sec. 3.3: damping with a pole at
    ``pole_hz``, position loop at ``position_bw_hz``); the umbilical and the local loop act on the
    platform's angle relative to the basebody, so basebody motion reaches the focal plane through this.
    """
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    w_d = TWO_PI * pole_hz
    spring = k_umb + damping * TWO_PI * position_bw_hz + damping * s * w_d / (s + w_d)
    return spring / (J * s ** 2 + spring)


def noise_variance_px2(noise_psd_urad2_per_hz: float, K_OS: float, frame_dt: float) -> float:
    """Per-frame variance [px^2] of white centroid noise of one-sided PSD ``S`` [urad^2/Hz].

    White samples of variance ``sigma^2`` at rate ``f_s`` have the one-sided PSD ``2 sigma^2 / f_s``,
    so ``sigma^2 = S f_s / 2`` (0.036 urad^2/Hz at 100 Hz: 1.34 urad, 0.168 px).
    """
    return float(noise_psd_urad2_per_hz) * 1e-12 * K_OS ** 2 / (2.0 * frame_dt)


@dataclass(frozen=True)
class DisturbanceModel:
    """The estimator's model of the basebody angle about one axis: white noise integrated ``order`` times.

    Attributes
    ----------
    case : str
        Name of the PSD it was fitted to (``control.estimator.disturbance_case``; a label only).
    order : int
        Number of integrations ``n``.
    fit_hz : float
        [Hz] where the model's PSD equals the case's.
    intensity : float
        [rad^2 s^(-2n) / Hz] one-sided PSD ``q`` of the n-th derivative of the angle.
    rate_rms : float
        [rad/s] RMS basebody rate of the case below ``10 fit_hz`` (the prior on the rate at a restart).
    """

    case: str
    order: int
    fit_hz: float
    intensity: float
    rate_rms: float

    def psd(self, f_hz) -> np.ndarray:
        """One-sided PSD [rad^2/Hz] of the modelled angle, ``q / (2 pi f)^(2 n)``."""
        w = TWO_PI * np.asarray(f_hz, dtype=float)
        return self.intensity / w ** (2 * self.order)


def fit_disturbance(disturbance_psd, noise_psd_px2_per_hz: float, J: float, k_umb: float, damping: float,
                    pole_hz: float, position_bw_hz: float, K_OS: float, nyquist_hz: float, order: int = 3,
                    fit_hz: float = 0.0, case: str = "") -> DisturbanceModel:
    """Fit the n-fold integrated white-noise model to a basebody PSD given as data.

    Parameters
    ----------
    disturbance_psd : callable
        ``f_hz (ndarray) -> one-sided PSD [rad^2/Hz]`` of the basebody angle about the axis (the
        master passes the environment's PSD of ``control.estimator.disturbance_case``, scaled).
    noise_psd_px2_per_hz : float
        One-sided centroid-noise PSD [px^2/Hz].
    J, k_umb, damping, pole_hz, position_bw_hz, K_OS : float
        The axis' design model (platform inertia, umbilical stiffness, local loop) and optical gain.
    nyquist_hz : float
        Frame Nyquist frequency [Hz]: the highest frequency searched.
    order : int
        Number of integrations (2 to 4).
    fit_hz : float
        [Hz] fit frequency; 0 chooses the highest frequency where the focal-plane disturbance PSD,
        ``K_OS^2 |T_iso|^2 S_base``, reaches the noise PSD (where the optimal filter's gain rolls off),
        or the frequency where it comes closest if it never does.
    case : str
        Name of the PSD, kept in the result as a label.

    Returns
    -------
    DisturbanceModel
    """
    f = np.logspace(-4.0, math.log10(0.999 * nyquist_hz), 4001)
    base = np.asarray(disturbance_psd(f), dtype=float)
    if base.shape != f.shape or not np.all(np.isfinite(base)) or not np.any(base > 0):
        raise ValueError(f"control.estimator.disturbance_case = {case!r}: its PSD has no finite motion to "
                         f"estimate (disturbance_psd gave {base.shape} values, max {np.max(base, initial=0.0)!r});"
                         " expected finite values, some > 0, one per frequency")
    if fit_hz <= 0.0:
        fp = K_OS ** 2 * np.abs(isolator_transmissibility(f, J, k_umb, damping, pole_hz, position_bw_hz)) ** 2 * base
        ratio = np.log(np.maximum(fp, 1e-300) / noise_psd_px2_per_hz)
        above = np.nonzero(ratio >= 0.0)[0]
        if above.size == 0 or above[-1] == f.size - 1:
            i = int(np.argmax(ratio)) if above.size == 0 else f.size - 1
            f_fit = float(f[i])
        else:
            i = int(above[-1])  # last point above the noise: interpolate the crossing in log-log
            t = ratio[i] / (ratio[i] - ratio[i + 1])
            f_fit = float(math.exp(math.log(f[i]) + t * (math.log(f[i + 1]) - math.log(f[i]))))
    else:
        f_fit = float(fit_hz)
    s_fit = float(np.asarray(disturbance_psd(np.array([f_fit])), dtype=float)[0])
    q = s_fit * (TWO_PI * f_fit) ** (2 * order)
    band = f <= 10.0 * f_fit
    rate_rms = float(math.sqrt(trapezoid((TWO_PI * f[band]) ** 2 * base[band], f[band])))
    return DisturbanceModel(str(case), int(order), f_fit, q, rate_rms)


# -------------------------------------------------------------------------------------- axis model
@dataclass
class AxisModel:
    """Frame-rate model of one uplink axis: ``x[n+1] = A x[n] + B v[n] + w[n]``, ``z[n] = C x[n] + eta[n]``.

    State (scaled so that every angle is in focal-plane pixels, ``K_OS`` times radians): the fast state
    at the frame's end ``[theta, theta', xi_0 .. xi_{n-1}, local-filter states]``, then the torque held
    over the frame ``v[n-1]`` [N m] and the frame mean ``m[n]`` [px] of ``y`` (lift_to_frame's order).

    Attributes
    ----------
    name : str
    A, B, C : ndarray
        Lifted dynamics, torque input [N m] and measurement row.
    Q : ndarray
        Covariance of ``w[n]`` (the basebody noise integrated over the frame, with its share in ``m``).
    R : float
        [px^2] measurement-noise variance per frame.
    dt : float
        [s] frame interval.
    sign : float
        +1 (pitch, y) or -1 (yaw, x): eq. 25's sign.
    restart_dirs : ndarray (2, nx)
        State directions of a spot offset (1 px, the base and platform together) and a spot rate
        (1 px/s at the frame's end, constant over the past frame).
    disturbance : DisturbanceModel
    i_m : int
        Index of ``m`` in the state.
    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: float
    dt: float
    sign: float
    restart_dirs: np.ndarray
    disturbance: DisturbanceModel
    i_m: int

    @property
    def nx(self) -> int:
        """Number of states."""
        return self.A.shape[0]


def _van_loan(A: np.ndarray, Bw: np.ndarray, qc: float, h: float):
    """Exact discretisation of ``x' = A x + Bw w`` with white ``w`` of intensity ``qc``: ``(Phi, Qd)``."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = qc * (Bw @ Bw.T)
    M[n:, n:] = A.T
    E = linalg.expm(M * h)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


def _fast_axis(J: float, k_umb: float, local: DiscreteFilter, sign: float, K_OS: float, h: float,
               disturbance: DisturbanceModel):
    """Step-rate model of one axis with its local loop: ``(Af, Bf, Hf, Qf)``, state ``[theta, theta',
    xi_0 .. xi_{n-1}, local-filter states]``, torque input, output ``sign K_OS theta``, noise covariance."""
    n = disturbance.order
    nc = 2 + n  # theta, theta', xi_0 .. xi_{n-1}
    Ac = np.zeros((nc, nc))
    Ac[0, 1] = 1.0
    Ac[1, 0] = -k_umb / J
    Ac[1, 2] = k_umb / J  # the umbilical pulls towards the basebody
    for i in range(n - 1):
        Ac[2 + i, 3 + i] = 1.0
    Bu = np.zeros((nc, 1))
    Bu[1, 0] = 1.0 / J
    Bw = np.zeros((nc, 1))
    Bw[nc - 1, 0] = 1.0
    Phi, Qd = _van_loan(Ac, Bw, 0.5 * disturbance.intensity, h)  # two-sided intensity = one-sided PSD / 2
    # ZOH of the torque: the same integral with the input as an extra state.
    Maug = np.zeros((nc + 1, nc + 1))
    Maug[:nc, :nc] = Ac
    Maug[:nc, nc:] = Bu
    Gam = linalg.expm(Maug * h)[:nc, nc:]
    # Local loop at the step rate on the relative angle e = theta - xi_0, its force held over the step
    # (as in the design-model loops of pysim.control.analysis): u = tau - (Cl xl + Dl e).
    Al, Bl, Cl, Dl = local.ss_d()
    nl = Al.shape[0]
    E = np.zeros((1, nc))
    E[0, 0] = 1.0
    E[0, 2] = -1.0
    Af = np.block([[Phi - Gam @ Dl @ E, -Gam @ Cl], [Bl @ E, Al]])
    Bf = np.vstack([Gam, np.zeros((nl, 1))])
    nf = nc + nl
    Hf = np.zeros((1, nf))
    Hf[0, 0] = sign * K_OS
    Qf = np.zeros((nf, nf))
    Qf[:nc, :nc] = Qd
    return Af, Bf, Hf, Qf


def _lifted_noise(Af: np.ndarray, Hf: np.ndarray, Qf: np.ndarray, N: int, nx: int) -> np.ndarray:
    """Covariance of the lifted state's process noise over one frame (lift_to_frame's state order)."""
    nf = Af.shape[0]
    # Process noise of the lifted state: the noise of fast step i of a frame reaches the frame's end
    # state through Af^(N-1-i) and the frame mean through (1/N) sum_{j>i} Hf Af^(j-1-i).
    Q = np.zeros((nx, nx))
    powers = [np.eye(nf)]
    for _ in range(N):
        powers.append(Af @ powers[-1])
    for i in range(N):
        G = np.zeros((nx, nf))
        G[:nf] = powers[N - 1 - i]
        G[nx - 1] = sum(Hf @ powers[j - 1 - i] for j in range(i + 1, N + 1))[0] / N
        Q += G @ Qf @ G.T
    return Q


def axis_model(J: float, k_umb: float, local: DiscreteFilter, sign: float, K_OS: float, h: float, N: int,
               latency: int, disturbance: DisturbanceModel, R_px2: float, name: str = "axis") -> AxisModel:
    """Build the frame-rate model of one axis (see the module docstring for the equations).

    Parameters
    ----------
    J, k_umb : float
        Platform inertia [kg m^2] and umbilical stiffness [N m/rad] about the axis (eqs 24-25).
    local : DiscreteFilter
        The flight software's local-loop filter of that axis (damping and position loop, step rate).
    sign : float
        +1 for pitch (spot y), -1 for yaw (spot x, eq. 25).
    K_OS : float
        [px/rad] optical gain.
    h : float
        [s] communication step.
    N, latency : int
        Steps per frame and steps from a frame's end to the torque change.
    disturbance : DisturbanceModel
        Basebody model (order and intensity).
    R_px2 : float
        [px^2] per-frame centroid-noise variance.
    """
    n = disturbance.order
    if not (isinstance(n, int) and 1 <= n <= 6):
        raise ValueError(f"{name}: disturbance order {n!r}, expected an integer in [1, 6]")
    if not (R_px2 > 0 and math.isfinite(R_px2)):
        raise ValueError(f"{name}: measurement variance R = {R_px2!r} px^2, expected a finite value > 0")
    Af, Bf, Hf, Qf = _fast_axis(J, k_umb, local, sign, K_OS, h, disturbance)
    nf = Af.shape[0]
    A, B, C, _ = lift_to_frame(Af, Bf, Hf, N, latency)
    nx = A.shape[0]
    Q = _lifted_noise(Af, Hf, Qf, N, nx)
    # Scale every angle-like state to pixels (K_OS rad): the Riccati equation is then well conditioned.
    d = np.ones(nx)
    d[:nf] = K_OS
    Dm, Di = np.diag(d), np.diag(1.0 / d)
    A_s = Dm @ A @ Di
    B_s = Dm @ B
    C_s = C @ Di
    Q_s = Dm @ Q @ Dm
    Q_s = 0.5 * (Q_s + Q_s.T)
    i_m = nx - 1
    # Restart directions: a spot offset moves base and platform together (relative angle unchanged,
    # so nothing accelerates); a spot rate at the frame's end moved the past frame's mean back by
    # (N - 1) h / 2 of it.
    dirs = np.zeros((2, nx))
    dirs[0, 0] = dirs[0, 2] = sign
    dirs[0, i_m] = 1.0
    dirs[1, 1] = sign
    if n >= 2:
        dirs[1, 3] = sign  # xi_1 (order 1 has no base rate state: the rate lives in the platform)
    dirs[1, i_m] = -0.5 * (N - 1) * h
    return AxisModel(name, A_s, B_s, C_s, Q_s, float(R_px2), N * h, float(sign), dirs, disturbance, i_m)


# ---------------------------------------------------------------------------------- Kalman filter
class KalmanFilter:
    """Discrete Kalman filter of one :class:`AxisModel`, steady-state gain from the Riccati equation.

    Lifecycle: ``reset()`` -> per frame ``update(z)`` (or ``skip()`` without a measurement), read
    ``estimate``, then ``predict(v)`` with the torque computed from it.  ``restart()`` replaces the
    covariance by the steady state plus an uninformed spot position and rate (the loop has just closed);
    the filter then runs the time-varying recursion until the gain is back at the steady state.

    Attributes
    ----------
    P_ss : ndarray
        Steady-state a-priori covariance (``solve_discrete_are``).
    K_ss : ndarray (nx,)
        Steady-state gain; ``S_ss`` the innovation variance [px^2]; ``P_post_ss`` the a-posteriori
        covariance, whose ``m`` entry :attr:`error_variance` is the filtered estimate's error variance.
    """

    def __init__(self, model: AxisModel, converge_tol: float = 1e-5):
        self.model = model
        A, C, Q, R = model.A, model.C, model.Q, model.R
        P = linalg.solve_discrete_are(A.T, C.T, Q, np.array([[R]]))
        P = 0.5 * (P + P.T)
        resid = A @ P @ A.T - A @ P @ C.T @ np.linalg.solve(C @ P @ C.T + R, C @ P @ A.T) + Q - P
        scale = max(float(np.max(np.abs(P))), 1e-300)
        if not np.all(np.isfinite(P)) or float(np.max(np.abs(resid))) > 1e-6 * scale:
            raise ValueError(f"{model.name}: the Riccati equation has no accurate stabilising solution "
                             f"(residual {float(np.max(np.abs(resid))):.3g} of {scale:.3g}); check the "
                             "disturbance intensity and the noise variance")
        self.P_ss = P
        self.S_ss = float((C @ P @ C.T)[0, 0] + R)
        self.K_ss = (P @ C.T)[:, 0] / self.S_ss
        IKC = np.eye(A.shape[0]) - np.outer(self.K_ss, C[0])
        self.P_post_ss = IKC @ P @ IKC.T + R * np.outer(self.K_ss, self.K_ss)
        # Convergence of the time-varying gain, per state: the correction one measurement sigma makes,
        # in units of the state's steady-state sigma.  (Not the covariance itself: the platform's slow
        # relative mode, 1/(300 s), is barely observable and keeps a covariance deviation long after
        # the gain has settled.)
        sd = np.sqrt(np.maximum(np.diag(P), 0.0))
        self._gain_weight = np.where(sd > 0, math.sqrt(R) / np.where(sd > 0, sd, 1.0), 0.0)
        self._tol = float(converge_tol)
        self._c = C[0].copy()
        self._A = np.ascontiguousarray(A)
        self._AT = np.ascontiguousarray(A.T)
        self._b = model.B[:, 0].copy()
        self.x = np.zeros(A.shape[0])  #: a-priori state m[n|n-1] etc. (updated in place)
        self._x_post = np.zeros(A.shape[0])
        self._bv = np.zeros(A.shape[0])  # b v of the time update, preallocated
        self.reset()

    # ------------------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """State zero, covariance at the steady state."""
        self.x[:] = 0.0
        self.P = self.P_ss.copy()
        self.steady = True
        self.innovation = 0.0  #: [px] last innovation
        self.innovation_var = self.S_ss  #: [px^2] its predicted variance
        self._x_post[:] = 0.0

    def restart(self, sigma_px: float, sigma_rate_px_s: float) -> None:
        """The loop has just closed: the spot's position (1-sigma ``sigma_px``) and rate
        (``sigma_rate_px_s``) relative to the model's prediction are unknown; the torque-driven motion
        the filter has propagated since :meth:`reset` is kept."""
        u0, u1 = self.model.restart_dirs
        self.P = self.P_ss + sigma_px ** 2 * np.outer(u0, u0) + sigma_rate_px_s ** 2 * np.outer(u1, u1)
        self.steady = False

    def update(self, z: float) -> float:
        """Measurement update with the frame's centroid ``z`` [px]; returns the innovation [px]."""
        c = self._c
        nu = float(z) - float(c @ self.x)
        if self.steady:
            S = self.S_ss
            K = self.K_ss
        else:
            Pc = self.P @ c
            S = float(c @ Pc) + self.model.R
            K = Pc / S
            P = self.P - np.outer(K, Pc)
            self.P = 0.5 * (P + P.T)
            if float(np.max(np.abs(K - self.K_ss) * self._gain_weight)) <= self._tol:
                self.steady = True  # from the next frame on: the steady-state gain
        np.multiply(K, nu, out=self._x_post)
        self._x_post += self.x
        self.innovation = nu
        self.innovation_var = S
        return nu

    def skip(self) -> None:
        """No measurement this frame: the estimate is the prediction; the covariance is not reduced."""
        self._x_post[:] = self.x
        if self.steady:
            self.P = self.P_ss.copy()
        self.steady = False

    def predict(self, v: float) -> None:
        """Time update to the next frame with the torque ``v`` [N m] computed in this one."""
        # In place: a bank may hold x and x_post as rows of its own arrays (MultipleModelEstimator).
        np.dot(self._A, self._x_post, out=self.x)
        np.multiply(self._b, float(v), out=self._bv)
        self.x += self._bv
        if not self.steady:
            P = self._A @ self.P @ self._AT + self.model.Q
            self.P = 0.5 * (P + P.T)

    @property
    def estimate(self) -> float:
        """[px] filtered frame-mean spot position ``m[n|n]`` (after :meth:`update` or :meth:`skip`)."""
        return float(self._x_post[self.model.i_m])

    @property
    def prediction(self) -> float:
        """[px] predicted frame-mean spot position ``m[n|n-1]``."""
        return float(self.x[self.model.i_m])

    @property
    def error_variance(self) -> float:
        """[px^2] steady-state variance of ``m[n|n] - m[n]`` (Riccati)."""
        i = self.model.i_m
        return float(self.P_post_ss[i, i])

    # ------------------------------------------------------------------------------- analysis
    def steady_state_system(self):
        """The steady-state filter as a discrete system from ``[z, v]`` to the estimate ``m[n|n]``.

        Returns ``(Ae, Be, Ce, De)``: ``xe[n+1] = Ae xe + Be [z; v]``, ``m[n|n] = Ce xe + De [z; v]``
        with ``xe`` the a-priori state.
        """
        m = self.model
        K = self.K_ss[:, None]
        IKC = np.eye(m.nx) - K @ m.C
        Ae = m.A @ IKC
        Be = np.hstack([m.A @ K, m.B])
        sel = np.zeros((1, m.nx))
        sel[0, m.i_m] = 1.0
        Ce = sel @ IKC
        De = np.hstack([sel @ K, np.zeros((1, 1))])
        return Ae, Be, Ce, De

    def freqresp(self, f_hz) -> tuple[np.ndarray, np.ndarray]:
        """``(F_z, F_v)``: the steady-state estimate's response to the measurement and to the torque."""
        return system_freqresp(self.steady_state_system(), f_hz, self.model.dt)


def system_freqresp(sys, f_hz, dt):
    """Responses ``C (zI - A)^-1 B + D`` at ``z = exp(j 2 pi f dt)`` of a single-output system, one row per input."""
    Ae, Be, Ce, De = sys
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    zz = np.exp(2j * np.pi * f * dt)
    out = np.empty((Be.shape[1], f.size), dtype=complex)
    eye = np.eye(Ae.shape[0])
    for i, z in enumerate(zz):
        out[:, i] = (Ce @ np.linalg.solve(z * eye - Ae, Be))[0] + De[0]
    return tuple(out)


# ------------------------------------------------------------------------------------------ MMAE
class MultipleModelEstimator:
    """Multiple-model adaptive estimator over a bank of :class:`KalmanFilter` (one axis).

    Each frame every filter updates with the same centroid; the model probabilities follow Bayes' rule
    with each filter's innovation likelihood ``N(nu_i; 0, S_i)``, then are floored at ``floor`` (so a
    model that fits badly now can win again when the disturbance changes) and renormalised.  The
    estimate is the probability-weighted blend of the filters' estimates.  A bank of one filter is the
    plain Kalman filter.

    Parameters
    ----------
    filters : list of KalmanFilter
        The bank (same measurement and torque, different disturbance intensities).
    floor : float
        Lower bound of every model probability, 0 <= floor < 1 / len(filters).
    """

    def __init__(self, filters, floor: float = 1e-3):
        self.filters = list(filters)
        if not self.filters:
            raise ValueError("MultipleModelEstimator: expected at least one filter")
        if not (0.0 <= floor < 1.0 / len(self.filters)):
            raise ValueError(f"MultipleModelEstimator: floor = {floor!r}, expected 0 <= floor < 1/{len(self.filters)}")
        self.floor = float(floor)
        self.probabilities = np.full(len(self.filters), 1.0 / len(self.filters))
        self.log_likelihood = np.zeros(len(self.filters))  #: last frame's log-likelihood of each model
        self.estimate = math.nan
        # The bank's models differ only in Q: with the same A, B, C, R the steady-state frames run on
        # stacked states, the filters' own x and x_post being rows of them (views, updated in place).
        f0 = self.filters[0].model
        self._stacked = all(f.model.A.shape == f0.A.shape and np.array_equal(f.model.A, f0.A)
                            and np.array_equal(f.model.B, f0.B) and np.array_equal(f.model.C, f0.C)
                            and f.model.R == f0.R for f in self.filters)
        if self._stacked:
            M, nx = len(self.filters), f0.nx
            self._X = np.zeros((M, nx))
            self._Xp = np.zeros((M, nx))
            for i, f in enumerate(self.filters):
                self._X[i] = f.x
                f.x = self._X[i]
                f._x_post = self._Xp[i]
            self._K = np.array([f.K_ss for f in self.filters])
            self._S = np.array([f.S_ss for f in self.filters])
            self._logS = np.log(TWO_PI * self._S)
            self._AT = np.ascontiguousarray(f0.A.T)
            self._b = f0.B[:, 0].copy()
            self._im = f0.i_m
            # Preallocated work arrays and views of the steady-state frames (nothing made per frame).
            self._m_prior = self._X[:, self._im]
            self._m_post = self._Xp[:, self._im]
            self._nu = np.zeros(M)
            self._nu_col = self._nu[:, None]
            self._bv = np.zeros(nx)
        self._lp = [0.0] * len(self.filters)  # log posterior of each model, reused

    def reset(self) -> None:
        """Every filter reset, equal probabilities."""
        for f in self.filters:
            f.reset()
        self.probabilities[:] = 1.0 / len(self.filters)
        self.log_likelihood[:] = 0.0
        self.estimate = math.nan

    def restart(self, sigma_px: float, sigma_rate_px_s: float) -> None:
        """Restart every filter (see :meth:`KalmanFilter.restart`) and return to equal probabilities."""
        for f in self.filters:
            f.restart(sigma_px, sigma_rate_px_s)
        self.probabilities[:] = 1.0 / len(self.filters)

    def update(self, z: float) -> float:
        """Update the bank with the centroid ``z`` [px]; returns the blended estimate [px]."""
        ll = self.log_likelihood
        if self._stacked and self._all_steady():
            nu = self._nu
            np.subtract(float(z), self._m_prior, out=nu)
            np.multiply(self._K, self._nu_col, out=self._Xp)
            self._Xp += self._X
            np.multiply(nu, nu, out=ll)
            ll /= self._S
            ll += self._logS
            ll *= -0.5
            for i, f in enumerate(self.filters):
                f.innovation, f.innovation_var = float(nu[i]), float(self._S[i])
        else:
            for i, f in enumerate(self.filters):
                nu = f.update(z)
                S = f.innovation_var
                ll[i] = -0.5 * (math.log(TWO_PI * S) + nu * nu / S)
        if len(self.filters) > 1:
            self._bayes(ll)
        return self._blend()

    def _bayes(self, ll: np.ndarray) -> None:
        """Bayes' rule in the log domain (plain floats: a handful of models), then the floor.

        With floor 0 a model whose probability underflows to 0 stays out (log of 1e-300).  The sums run
        left to right, as ``sum`` over a list does.
        """
        lp = self._lp
        probs = self.probabilities
        M = len(lp)
        for i in range(M):
            lp[i] = math.log(max(float(probs[i]), 1e-300)) + float(ll[i])
        top = max(lp)
        total = 0.0
        for i in range(M):
            lp[i] = math.exp(lp[i] - top)
            total += lp[i]
        floored = 0.0
        for i in range(M):
            lp[i] = max(lp[i] / total, self.floor)
            floored += lp[i]
        for i in range(M):
            probs[i] = lp[i] / floored

    def _all_steady(self) -> bool:
        """Every filter of the bank on its steady-state gain."""
        for f in self.filters:
            if not f.steady:
                return False
        return True

    def skip(self) -> float:
        """No measurement: every filter predicts; probabilities unchanged.  Returns the blend."""
        for f in self.filters:
            f.skip()
        return self._blend()

    def predict(self, v: float) -> None:
        """Every filter's time update with the torque ``v`` [N m]."""
        if self._stacked and self._all_steady():
            np.dot(self._Xp, self._AT, out=self._X)
            np.multiply(self._b, float(v), out=self._bv)
            self._X += self._bv
        else:
            for f in self.filters:
                f.predict(v)

    def _blend(self) -> float:
        """The probability-weighted estimate of the bank."""
        if self._stacked:
            self.estimate = float(self.probabilities @ self._m_post)
        else:
            self.estimate = float(sum(p * f.estimate for p, f in zip(self.probabilities, self.filters)))
        return self.estimate


# -------------------------------------------------------------------------------- the two axes
class UplinkEstimator:
    """The uplink estimator of the flight software: one bank per axis, pitch (spot y) and yaw (spot x).

    Parameters
    ----------
    config : ControlConfig
        ``config.uplink.estimator`` ("kalman": one filter at the fitted intensity; "mmae": a bank of
        ``estimator.mmae_models`` intensities spanning ``estimator.mmae_span`` around it) and the
        ``config.estimator`` table.
    designs : Designs
        The flight software's filters (the local loops are part of the model) and rates.
    disturbance_psd : callable
        ``f_hz (ndarray) -> one-sided PSD [rad^2/Hz]`` of the basebody angle per axis, the data the
        disturbance model is fitted to (the master passes the environment's PSD of
        ``config.estimator.disturbance_case`` times ``disturbance_scale``).

    Attributes
    ----------
    axes : list of MultipleModelEstimator
        Pitch (y) then yaw (x).
    intensities : ndarray (M,)
        Disturbance intensity factors of the bank relative to the fitted one.
    """

    AXES = (("pitch", 0, 1, 1.0), ("yaw", 2, 0, -1.0))  # (name, joint axis, spot coordinate, eq. 24/25 sign)

    def __init__(self, config: ControlConfig, designs: Designs, disturbance_psd):
        kind = config.uplink.estimator
        if kind not in ("kalman", "mmae"):
            raise ValueError(f"control.uplink.estimator = {kind!r}: expected 'kalman' or 'mmae' for an estimator")
        if not callable(disturbance_psd):
            raise ValueError(f"control.estimator.disturbance_case = {config.estimator.disturbance_case!r}: the "
                             f"estimator needs its basebody PSD as data (disturbance_psd = {disturbance_psd!r}; "
                             "expected a function f_hz -> PSD [rad^2/Hz])")
        ec = config.estimator
        pm, lc = config.plant, config.local
        self.kind = kind
        self.frame_dt = designs.frame_dt
        K_OS = pm.optical_gain
        R = noise_variance_px2(ec.noise_psd_urad2_per_hz, K_OS, self.frame_dt)
        S_px = 2.0 * R * self.frame_dt  # one-sided noise PSD in px^2/Hz
        if kind == "mmae":
            M = ec.mmae_models
            self.intensities = ec.mmae_span ** (np.arange(M) / (M - 1) - 0.5) if M > 1 else np.ones(1)
        else:
            self.intensities = np.ones(1)
        self.axes: list[MultipleModelEstimator] = []
        self.disturbance: list[DisturbanceModel] = []
        self._restart_sigma: list[tuple[float, float]] = []
        for name, j, _, sign in self.AXES:
            J, k_umb, c = pm.platform_inertia[j], pm.umbilical_rot_stiffness[j], lc.damping_rotation[j]
            dist = fit_disturbance(disturbance_psd, S_px, J, k_umb, c, lc.damping_pole_hz,
                                   lc.position_bandwidth_hz, K_OS, 0.5 / self.frame_dt, order=ec.model_order,
                                   fit_hz=ec.fit_hz, case=ec.disturbance_case)
            self.disturbance.append(dist)
            filters = []
            for g in self.intensities:
                d_i = DisturbanceModel(dist.case, dist.order, dist.fit_hz, dist.intensity * float(g), dist.rate_rms)
                model = axis_model(J, k_umb, designs.local[3 + j], sign, K_OS, designs.h, designs.steps_per_frame,
                                   config.uplink.latency_steps, d_i, R, name=f"estimator {name} x{g:.3g}")
                filters.append(KalmanFilter(model))
            self.axes.append(MultipleModelEstimator(filters, ec.mmae_floor if kind == "mmae" else 0.0))
            self._restart_sigma.append((RESTART_SIGMA_PX, K_OS * dist.rate_rms))
        self.estimate = np.full(2, np.nan)  #: [px] (x, y) latest estimate
        self.reset()

    def reset(self) -> None:
        """Both banks reset, no estimate."""
        for a in self.axes:
            a.reset()
        self.estimate[:] = np.nan

    def restart(self) -> None:
        """The uplink loop has just closed: forget where the spot is (a prior as wide as the array)."""
        for a, (s0, s1) in zip(self.axes, self._restart_sigma):
            a.restart(s0, s1)

    def update(self, centroid_xy) -> np.ndarray:
        """Measurement update with the frame's centroid (x, y) [px]; returns the estimate (x, y) [px]."""
        for a, (_, _, ic, _) in zip(self.axes, self.AXES):
            self.estimate[ic] = a.update(float(centroid_xy[ic]))
        return self.estimate

    def skip(self) -> np.ndarray:
        """A frame without a valid centroid: the estimate is the prediction."""
        for a, (_, _, ic, _) in zip(self.axes, self.AXES):
            self.estimate[ic] = a.skip()
        return self.estimate

    def predict(self, tau_pitch: float, tau_yaw: float) -> None:
        """Propagate to the next frame with the total pitch and yaw torques [N m] just commanded."""
        self.axes[0].predict(tau_pitch)
        self.axes[1].predict(tau_yaw)

    @property
    def probabilities(self) -> np.ndarray:
        """(2, M) model probabilities, pitch row then yaw row."""
        return np.vstack([a.probabilities for a in self.axes])

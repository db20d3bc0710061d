"""Controller designs from continuous specifications, and the sampled-data loops they close.

Each design function returns :class:`~pysim.control.filters.DiscreteFilter` objects made by Tustin with
prewarping from a continuous design; each ``*_loop`` function returns a :class:`SampledLoop`, the
exact discrete-time open loop (plant discretised with a zero-order hold at the communication step,
then, for the detector loops, lifted to the frame rate with the detector's integration and latency),
from which tests compute gain and phase margins and closed-loop poles.

Plant models (joint space, small angles, paper sec. 3.3):

* platform axis: ``J theta'' + k_umb theta = tau`` (umbilical, eq. 24-25 without the damping, which
  the local loop adds) and the same with mass and translational stiffness for translation;
* focal plane: ``y = K_OS theta_x`` (pitch, eq. 24) and ``x = -K_OS theta_z`` (yaw, eq. 25: note the
  sign); the paper's ``k = 40/1e-7`` is ``K_OS / k_umb`` rounded, so eq. 24's numerator
  ``k_umb * k`` is ``K_OS``;
* gimbal axis: ``J_g theta'' = tau``;
* FSM axis: ``J_f theta'' + b_f theta' + k_f theta = tau``, downlink pixels = ``G theta`` (2 K_OS).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from .config import ControlConfig
from .filters import DiscreteFilter, Margins, loop_margins

__all__ = [
    "Designs",
    "SampledLoop",
    "design_controllers",
    "downlink_controller",
    "downlink_loop",
    "eq24_25_response",
    "gimbal_controller",
    "gimbal_loop",
    "lift_to_frame",
    "local_axis_controller",
    "local_loop",
    "spiral_filter",
    "uplink_command_path",
    "uplink_controller",
    "uplink_loop",
    "uplink_plant_continuous",
]

TWO_PI = 2.0 * math.pi


# ------------------------------------------------------------------------------------- state space
def _second_order(m: float, b: float, k: float):
    """Continuous SS of ``m x'' + b x' + k x = u`` with outputs [x; x']."""
    A = np.array([[0.0, 1.0], [-k / m, -b / m]])
    B = np.array([[0.0], [1.0 / m]])
    C = np.eye(2)
    return A, B, C


def _zoh(A, B, h):
    Phi, Gam, _, _, _ = signal.cont2discrete((A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], B.shape[1]))),
                                             h, method="zoh")
    return Phi, Gam


def lift_to_frame(Af, Bf, Hf, N: int, latency: int):
    """Lift a fast-rate system to the detector frame rate.

    The fast system ``x[j+1] = Af x[j] + Bf u[j]``, ``y[j] = Hf x[j]`` runs at the communication step.
    A frame averages ``y`` over its ``N`` steps (the detector integrates the moving spot: a moving
    average); the controller reads the frame at its end and its output changes ``latency`` steps
    later, then holds for ``N`` steps.

    Returns
    -------
    A, B, C, D : ndarray
        Frame-rate system from the controller output ``v[n]`` to the frame measurement ``m[n]``.
        Its state is ``[x[nN], v[n-1], m[n]]``: ``m[n+1]`` is the average of ``y[nN+1 .. nN+N]``.
    """
    if not (isinstance(N, int) and N >= 1 and isinstance(latency, int) and 0 <= latency <= N):
        raise ValueError(f"lift_to_frame: N={N!r}, latency={latency!r}; expected N >= 1, 0 <= latency <= N")
    n = Af.shape[0]
    nu = Bf.shape[1]
    ny = Hf.shape[0]
    Mx = np.eye(n)
    Mp = np.zeros((n, nu))
    Mv = np.zeros((n, nu))
    Sx = np.zeros((ny, n))
    Sp = np.zeros((ny, nu))
    Sv = np.zeros((ny, nu))
    for step in range(N):
        if step < latency:
            Mp = Af @ Mp + Bf
            Mv = Af @ Mv
        else:
            Mp = Af @ Mp
            Mv = Af @ Mv + Bf
        Mx = Af @ Mx
        Sx = Sx + Hf @ Mx
        Sp = Sp + Hf @ Mp
        Sv = Sv + Hf @ Mv
    A = np.block([
        [Mx, Mp, np.zeros((n, ny))],
        [np.zeros((nu, n + nu + ny))],
        [Sx / N, Sp / N, np.zeros((ny, ny))],
    ])
    B = np.vstack([Mv, np.eye(nu), Sv / N])
    C = np.hstack([np.zeros((ny, n + nu)), np.eye(ny)])
    D = np.zeros((ny, nu))
    return A, B, C, D


def _ss_freq(A, B, C, D, zz):
    """SISO response C (zI - A)^-1 B + D at complex points zz."""
    n = A.shape[0]
    out = np.empty(zz.shape, dtype=complex)
    eye = np.eye(n)
    for i, z in enumerate(zz):
        out[i] = (C @ np.linalg.solve(z * eye - A, B))[0, 0] + D[0, 0]
    return out


@dataclass
class SampledLoop:
    """An exact discrete-time open loop ``L = C(z) G(z)`` broken at the controller output.

    Attributes
    ----------
    name : str
    dt : float
        Sample interval of the loop [s] (the step or the frame).
    plant : tuple
        Discrete ``(A, B, C, D)`` from the controller output to the measurement it reads (one output
        per entry of ``controllers``).
    controllers : list of DiscreteFilter or float
        Controller from each measurement to the common output (summed): the loop is
        ``sum_i C_i(z) G_i(z)``, fed back negatively.
    continuous : callable or None
        ``f_hz -> L_c(j 2 pi f)``, the continuous design model (delays as ``exp(-s tau)``).
    """

    name: str
    dt: float
    plant: tuple
    controllers: list
    continuous: object = None

    @property
    def nyquist_hz(self) -> float:
        return 0.5 / self.dt

    def frequencies(self, n: int = 4000, f_min: float = 1e-6) -> np.ndarray:
        """Logarithmic grid from ``f_min`` to just below Nyquist."""
        return np.logspace(math.log10(f_min), math.log10(self.nyquist_hz * 0.9999), n)

    def open_loop(self, f_hz) -> np.ndarray:
        """Discrete open-loop response at ``f_hz``."""
        f = np.asarray(f_hz, dtype=float)
        zz = np.exp(2j * np.pi * f * self.dt)
        A, B, C, D = self.plant
        total = np.zeros(f.shape, dtype=complex)
        for i, ctrl in enumerate(self.controllers):
            g = _ss_freq(A, B, C[i:i + 1], D[i:i + 1], zz)
            cz = ctrl.freqresp_d(f) if isinstance(ctrl, DiscreteFilter) else complex(ctrl)
            total += cz * g
        return total

    def margins(self, n: int = 4000, f_min: float = 1e-6) -> Margins:
        """Gain and phase margins of the discrete loop."""
        f = self.frequencies(n, f_min)
        return loop_margins(f, self.open_loop(f))

    def closed_loop_poles(self) -> np.ndarray:
        """Eigenvalues of the closed loop (negative feedback); stable if all ``|z| < 1``."""
        A, B, C, D = self.plant
        blocks = []
        for ctrl in self.controllers:
            if isinstance(ctrl, DiscreteFilter):
                blocks.append(ctrl.ss_d())
            else:
                blocks.append((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[float(ctrl)]])))
        # Controller: u = -sum_i (Cc_i xc_i + Dc_i y_i), y_i = C_i x (D = 0 for all our plants).
        if np.any(D != 0):
            raise ValueError(f"{self.name}: closed_loop_poles needs a strictly proper plant")
        n = A.shape[0]
        nc = sum(b[0].shape[0] for b in blocks)
        Acl = np.zeros((n + nc, n + nc))
        Acl[:n, :n] = A
        off = n
        for i, (Ac, Bc, Cc, Dc) in enumerate(blocks):
            m = Ac.shape[0]
            Ci = C[i:i + 1]
            Acl[:n, :n] -= B @ (Dc @ Ci)
            if m:
                Acl[:n, off:off + m] -= B @ Cc
                Acl[off:off + m, :n] = Bc @ Ci
                Acl[off:off + m, off:off + m] = Ac
            off += m
        return np.linalg.eigvals(Acl)

    def is_stable(self) -> bool:
        return bool(np.all(np.abs(self.closed_loop_poles()) < 1.0))

    def noise_bandwidth_hz(self, n: int = 20000) -> float:
        """One-sided noise-equivalent bandwidth of the closed loop from measurement noise to output,
        ``integral_0^Nyquist |L / (1 + L)|^2 df`` [Hz]: white measurement noise of one-sided PSD ``S``
        gives an output variance ``S`` times this (section 4's ``sqrt(PSD x bandwidth)``)."""
        f = np.linspace(0.0, self.nyquist_hz, n + 1)[1:]
        L = self.open_loop(f)
        T2 = np.abs(L / (1.0 + L)) ** 2
        return float(np.trapezoid(T2, f))


# ------------------------------------------------------------------------------------ controllers
def local_axis_controller(damping: float, pole_hz: float, position_bw_hz: float, dt: float,
                          name: str = "local") -> DiscreteFilter:
    """Position loop plus electronic damping of one platform joint coordinate.

    ``C(s) = K_p + c s w_d / (s + w_d)``: the damping differentiator with a pole at ``pole_hz`` to make
    it causal (paper sec. 3.3) in parallel with a proportional position loop whose crossover on the
    damped free platform ``1 / (s (J s + c))`` is ``position_bw_hz`` (``K_p = c w_pos``, since the
    damping dominates there).  Output is the force/torque that *opposes* the displacement: the caller
    applies ``-C``.
    """
    w_d = TWO_PI * pole_hz
    kp = damping * TWO_PI * position_bw_hz
    gain = kp + damping * w_d
    zeros = [-kp * w_d / gain] if gain > 0 else []
    if gain == 0.0:
        return DiscreteFilter([], [-w_d], 0.0, dt, prewarp_hz=pole_hz, name=name)
    return DiscreteFilter(zeros, [-w_d], gain, dt, prewarp_hz=pole_hz, name=name)


def gimbal_controller(inertia: float, crossover_hz: float, phase_margin_deg: float, integral_ratio: float,
                      dt: float, name: str = "gimbal") -> tuple[DiscreteFilter, float]:
    """PI on the gimbal angle plus damping on the measured rate: ``tau = -(PI(s) e + K_d w)``.

    On ``1 / (J s^2)`` the loop is ``(K_p (1 + w_i/s) + K_d s) / (J s^2)``; the ratio ``K_d w_c / K_p``
    sets the phase at crossover (net of the integral's lag and half a step of hold), the gain puts the
    crossover at ``crossover_hz``.

    Returns
    -------
    pi : DiscreteFilter
        ``K_p (s + w_i) / s`` (Tustin, prewarped at the crossover).
    kd : float
        Rate gain [N m s/rad].
    """
    w_c = TWO_PI * crossover_hz
    w_i = integral_ratio * w_c
    # arg(1 + j (ratio - w_i/w_c)) = PM + half a step of hold (the hold's phase lag at w_c).
    ratio = math.tan(min(math.radians(phase_margin_deg) + w_c * dt / 2.0, math.radians(85.0))) + w_i / w_c
    # |L(j w_c)| = |K_p (1 - j w_i/w_c) + j K_d w_c| / (J w_c^2) = 1 with K_d w_c = ratio K_p.
    kp = inertia * w_c ** 2 / abs(complex(1.0, ratio - w_i / w_c))
    kd = ratio * kp / w_c
    zeros = [-w_i] if w_i > 0 else []
    poles = [0.0] if w_i > 0 else []
    pi = DiscreteFilter(zeros, poles, kp, dt, prewarp_hz=crossover_hz, name=name)
    return pi, kd


def _lead(w_c: float, ratio: float):
    """Zero and pole of a phase lead centred (geometric mean) on ``w_c``."""
    r = math.sqrt(ratio)
    return -w_c / r, -w_c * r


def uplink_plant_continuous(J: float, k_umb: float, damping: float, pole_hz: float, position_bw_hz: float,
                            K_OS: float):
    """``f_hz -> P(j w)``: focal-plane pixels per N m on one platform axis with the local loop closed.

    ``P(s) = K_OS / (J s^2 + k_umb + C_local(s))``: eq. 24 with the paper's ideal ``c s`` replaced by
    the causal damping and the (tiny) position loop that the flight software adds.
    """
    w_d = TWO_PI * pole_hz
    kp = damping * TWO_PI * position_bw_hz

    def P(f_hz):
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        return K_OS / (J * s ** 2 + k_umb + kp + damping * s * w_d / (s + w_d))

    return P


def uplink_controller(J: float, k_umb: float, damping: float, pole_hz: float, position_bw_hz: float,
                      K_OS: float, cfg, frame_dt: float, name: str = "uplink", fsm_modes=None) -> DiscreteFilter:
    """Uplink loop compensator (torque per pixel of error) for one axis.

    ``C(s) = K (s - z_lead)/(s - p_lead) * (s + w_b)/(s + w_b/beta)``: a phase lead centred on the
    3 Hz crossover (paper sec. 3.3) and a lag-lead adding gain ``beta`` below ``w_b``, i.e. around
    0.04 Hz where the basebody disturbance has its power.  ``K`` puts the crossover of the continuous
    design model ``C P exp(-s tau)`` at ``crossover_hz`` (``tau``, the frame's integration delay
    ``(N - 1) h / 2``, the latency and the frame hold ``N h / 2``, changes only the phase, which the lead
    pays for).

    ``fsm_modes`` (``(J_f, b_f, k_f)`` per FSM axis), when given, adds a notch at each FSM resonance as
    sampled at the frame rate (:func:`_sampled_notch`): the torque sequence then carries nothing there,
    so the platform accelerations it causes (the lead's gain on the centroid noise) do not ring the
    lightly damped mirror, which the downlink loop cannot damp at the frame rate.
    """
    w_c = TWO_PI * cfg.crossover_hz
    zl, pl = _lead(w_c, cfg.lead_ratio)
    w_b = TWO_PI * cfg.boost_zero_hz
    zeros = [zl, -w_b]
    poles = [pl, -w_b / cfg.boost_ratio]
    P = uplink_plant_continuous(J, k_umb, damping, pole_hz, position_bw_hz, K_OS)
    notches = []
    done_hz: list[float] = []
    for i, (Jf, bf, kf) in enumerate(fsm_modes or ()):
        f_n = math.sqrt(kf / Jf) / TWO_PI
        if any(abs(f_n / g - 1.0) < 0.01 for g in done_hz):
            continue  # one notch for FSM axes with the same resonance
        done_hz.append(f_n)
        n = _sampled_notch(Jf, bf, kf, frame_dt, cfg.fsm_notch_damping, 2.0 * cfg.crossover_hz,
                           f"{name} fsm{i + 1}")
        if n is not None:
            notches.append(n)
    unit = DiscreteFilter.cascade([DiscreteFilter(zeros, poles, 1.0, frame_dt, prewarp_hz=cfg.crossover_hz,
                                                  name=name)] + notches, name=name)
    mag = abs(unit.freqresp_c(cfg.crossover_hz) * P(cfg.crossover_hz))
    main = DiscreteFilter(zeros, poles, 1.0 / mag, frame_dt, prewarp_hz=cfg.crossover_hz, name=name)
    return DiscreteFilter.cascade([main] + notches, name=name) if notches else main


def _frame_delay(frame_dt: float, N: int, latency: int) -> float:
    h = frame_dt / N
    return (N - 1) * h / 2.0 + latency * h + N * h / 2.0


def _sampled_notch(J: float, b: float, k: float, frame_dt: float, pole_damping: float, min_hz: float,
                   name: str):
    """Notch cancelling the FSM resonance *as the frame-rate loop sees it*, or None.

    The lifted plant has the resonance's poles at ``z_r = exp(p T)`` (``p`` the roots of
    ``J s^2 + b s + k``), aliased to ``f_a = |arg z_r| / (2 pi T)`` when the resonance lies above the
    frame Nyquist frequency.  The notch's zeros are ``z_r`` and its poles ``exp(-zeta_p theta_a) e^(+-j
    theta_a)``; its continuous design is the inverse Tustin image of these (``s = (2/T)(z-1)/(z+1)``)
    with unit DC gain, so Tustin maps it back exactly.  None when ``f_a`` is below ``min_hz`` (the
    notch would cost phase at crossover; there the frame's integration and hold null the resonance)
    or when the poles are not a lightly damped pair.
    """
    p = np.roots([J, b, k])
    if np.all(np.abs(p.imag) == 0):
        return None
    zr = np.exp(p * frame_dt)
    theta = float(abs(np.angle(zr[0])))
    f_a = theta / (TWO_PI * frame_dt)
    if f_a < min_hz or theta > 0.98 * math.pi:
        return None
    rp = math.exp(-pole_damping * theta)
    zp = rp * np.exp(np.array([1j, -1j]) * theta)
    c = 2.0 / frame_dt
    s_z = c * (zr - 1) / (zr + 1)
    s_p = c * (zp - 1) / (zp + 1)
    gain = float(np.real(np.prod(s_p) / np.prod(s_z)))  # unit DC gain: prod(-z)/prod(-p) inverted
    return DiscreteFilter(s_z, s_p, gain, frame_dt, prewarp_hz=None, name=f"{name} notch")


def downlink_controller(J: float, b: float, k: float, cfg, frame_dt: float,
                        name: str = "downlink") -> DiscreteFilter:
    """FSM loop compensator (torque per radian of FSM-angle error) for one FSM axis.

    The stiff FSM is flat at 3 Hz, so the loop gets its slope from an integrator; a second integrator
    below ``integral_zero_hz`` holds ramps (point-ahead changes) and low-frequency disturbance; a phase
    lead centred on the crossover (paper sec. 3.3) pays for the second integrator and the frame delay;
    a notch (:func:`_sampled_notch`) cancels the lightly damped FSM resonance where the frame-rate loop
    sees it, and an optional roll-off lowers the gain above crossover.  ``K`` puts the crossover of
    ``C(s) / (J s^2 + b s + k)`` at ``crossover_hz``.
    """
    w_c = TWO_PI * cfg.crossover_hz
    zl, pl = _lead(w_c, cfg.lead_ratio)
    zeros = [zl]
    poles = [pl, 0.0]
    if cfg.integral_zero_hz > 0:
        zeros.append(-TWO_PI * cfg.integral_zero_hz)
        poles.append(0.0)
    dc = 1.0
    if cfg.rolloff_hz > 0:
        w_r = TWO_PI * cfg.rolloff_hz
        poles.extend(np.roots([1.0, 2 * cfg.rolloff_damping * w_r, w_r ** 2]).tolist())
        dc = w_r ** 2  # unit DC gain of the roll-off
    notch = (_sampled_notch(J, b, k, frame_dt, cfg.notch_damping, 2.0 * cfg.crossover_hz, name)
             if cfg.notch else None)
    s_c = 1j * w_c
    P = 1.0 / (J * s_c ** 2 + b * s_c + k)
    unit = DiscreteFilter(zeros, poles, dc, frame_dt, prewarp_hz=cfg.crossover_hz, name=name)
    mag = abs(unit.freqresp_c(cfg.crossover_hz) * P * (notch.freqresp_c(cfg.crossover_hz) if notch else 1.0))
    main = DiscreteFilter(zeros, poles, dc / mag, frame_dt, prewarp_hz=cfg.crossover_hz, name=name)
    return DiscreteFilter.cascade([main, notch], name=name) if notch else main


def spiral_filter(J: float, damping: float, k_eff: float, K_OS: float, sign: float, pole_hz: float,
                  frame_dt: float, name: str = "spiral") -> DiscreteFilter:
    """Spiral filter: the inverse of eq. 24 (``sign=+1``, pitch -> y) or eq. 25 (``sign=-1``, yaw -> x)
    with two poles added at ``pole_hz``, so that ``P F = (w_s / (s + w_s))^2``: unit gain below 10 Hz.

    ``F(s) = sign (J s^2 + c s + k_eff) / K_OS * w_s^2 / (s + w_s)^2`` [N m per px]; ``k_eff`` is the
    umbilical stiffness plus the local position gain.
    """
    w_s = TWO_PI * pole_hz
    zeros = np.roots([J, damping, k_eff])
    gain = sign * J * w_s ** 2 / K_OS
    # Plain Tustin (no prewarp): exact as f -> 0, where the spiral lives (its angular rate is
    # s_max / r, a fraction of a hertz); prewarping at 10 Hz would scale the low-frequency zeros by 3 %.
    return DiscreteFilter(zeros, [-w_s, -w_s], gain, frame_dt, prewarp_hz=None, name=name)


def eq24_25_response(f_hz, J: float, damping: float, k_umb: float, K_OS: float, sign: float) -> np.ndarray:
    """The paper's eqs 24-25: ``sign K_OS / (J s^2 + c s + k_umb)`` [px per N m] at ``f_hz``."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    return sign * K_OS / (J * s ** 2 + damping * s + k_umb)


# ----------------------------------------------------------------------------------- sampled loops
def _platform_axis_fast(J: float, k_umb: float, local: DiscreteFilter, h: float, out_gain: float):
    """Fast-rate model of one platform axis with its local loop closed: torque in, ``out_gain * theta``
    out.  The local loop reads the pose at step k and its force acts over [t_k, t_k + h]."""
    A, B, _ = _second_order(J, 0.0, k_umb)
    Phi, Gam = _zoh(A, B, h)
    Cp = np.array([[1.0, 0.0]])
    Ac, Bc, Cc, Dc = local.ss_d()
    nc = Ac.shape[0]
    Af = np.block([[Phi - Gam @ Dc @ Cp, -Gam @ Cc], [Bc @ Cp, Ac]])
    Bf = np.vstack([Gam, np.zeros((nc, 1))])
    Hf = np.hstack([out_gain * Cp, np.zeros((1, nc))])
    return Af, Bf, Hf


def local_loop(mass: float, stiffness: float, ctrl: DiscreteFilter, h: float, name: str = "local") -> SampledLoop:
    """One local loop at the step rate: ``C(z)`` on the ZOH model of ``m x'' + k x = f``."""
    A, B, _ = _second_order(mass, 0.0, stiffness)
    Phi, Gam = _zoh(A, B, h)
    plant = (Phi, Gam, np.array([[1.0, 0.0]]), np.zeros((1, 1)))

    def cont(f_hz):
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        return ctrl.freqresp_c(f_hz) / (mass * s ** 2 + stiffness) * np.exp(-s * h / 2)

    return SampledLoop(name, h, plant, [ctrl], cont)


def gimbal_loop(inertia: float, pi: DiscreteFilter, kd: float, h: float, name: str = "gimbal") -> SampledLoop:
    """Gimbal loop at the step rate: PI on the angle and ``K_d`` on the rate, on ``1 / (J s^2)``."""
    A, B, _ = _second_order(inertia, 0.0, 0.0)
    Phi, Gam = _zoh(A, B, h)
    plant = (Phi, Gam, np.eye(2), np.zeros((2, 1)))

    def cont(f_hz):
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        return (pi.freqresp_c(f_hz) + kd * s) / (inertia * s ** 2) * np.exp(-s * h / 2)

    return SampledLoop(name, h, plant, [pi, kd], cont)


def uplink_loop(J: float, k_umb: float, local: DiscreteFilter, ctrl: DiscreteFilter, K_OS: float, h: float,
                N: int, latency: int, continuous=None, name: str = "uplink") -> SampledLoop:
    """Uplink loop at the frame rate on eqs 24-25 with the local damping, the frame's moving average and
    the latency (the axis sign of eq. 25 is undone by the controller's sign, so the loop is ``C P``)."""
    Af, Bf, Hf = _platform_axis_fast(J, k_umb, local, h, K_OS)
    plant = lift_to_frame(Af, Bf, Hf, N, latency)
    return SampledLoop(name, N * h, plant, [ctrl], continuous)


def uplink_command_path(J: float, k_umb: float, local: DiscreteFilter, K_OS: float, h: float, N: int,
                        latency: int) -> tuple:
    """Frame-rate plant from a pitch (or, with the sign of eq. 25 undone, yaw) torque to the frame
    centroid [px], for checking the spiral command path ``G(z) F(z)``."""
    Af, Bf, Hf = _platform_axis_fast(J, k_umb, local, h, K_OS)
    return lift_to_frame(Af, Bf, Hf, N, latency)


def downlink_loop(J: float, b: float, k: float, ctrl: DiscreteFilter, h: float, N: int, latency: int,
                  name: str = "downlink") -> SampledLoop:
    """FSM loop at the frame rate in angle space (the pixel sensitivity cancels with its inverse)."""
    A, B, _ = _second_order(J, b, k)
    Phi, Gam = _zoh(A, B, h)
    Hf = np.array([[1.0, 0.0]])
    plant = lift_to_frame(Phi, Gam, Hf, N, latency)
    tau = _frame_delay(N * h, N, latency)

    def cont(f_hz):
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        return ctrl.freqresp_c(f_hz) / (J * s ** 2 + b * s + k) * np.exp(-s * tau)

    return SampledLoop(name, N * h, plant, [ctrl], cont)


# ------------------------------------------------------------------------------------ all designs
@dataclass
class Designs:
    """Every filter of the flight software, made from one :class:`ControlConfig`.

    Attributes
    ----------
    local : list of DiscreteFilter
        Six local-loop controllers (x, y, z, theta_x, theta_y, theta_z) at the step rate.
    gimbal_pi : list of DiscreteFilter
        Two gimbal PI controllers at the step rate; ``gimbal_kd`` their rate gains.
    uplink : list of DiscreteFilter
        Pitch (y error) and yaw (x error) compensators at the frame rate; ``uplink_sign`` the axis
        signs of eqs 24 and 25 (+1, -1).
    downlink : list of DiscreteFilter
        FSM axis 1 and 2 compensators at the frame rate.
    spiral : list of DiscreteFilter
        Pitch (from y_pcd) and yaw (from x_pcd) spiral filters at the frame rate.
    h, frame_dt : float
        Step and frame intervals [s].
    """

    config: ControlConfig
    h: float
    steps_per_frame: int
    local: list
    gimbal_pi: list
    gimbal_kd: list
    uplink: list
    uplink_sign: tuple
    downlink: list
    spiral: list

    @property
    def frame_dt(self) -> float:
        return self.h * self.steps_per_frame

    # Loops for analysis -------------------------------------------------------------------------
    def local_loops(self) -> list[SampledLoop]:
        pm = self.config.plant
        masses = [pm.platform_mass] * 3 + list(pm.platform_inertia)
        stiff = list(pm.umbilical_trans_stiffness) + list(pm.umbilical_rot_stiffness)
        names = ["local x", "local y", "local z", "local theta_x", "local theta_y", "local theta_z"]
        return [local_loop(masses[i], stiff[i], self.local[i], self.h, names[i]) for i in range(6)]

    def gimbal_loops(self) -> list[SampledLoop]:
        J = self.config.plant.gimbal_inertia
        return [gimbal_loop(J[i], self.gimbal_pi[i], self.gimbal_kd[i], self.h, f"gimbal {i + 1}")
                for i in range(2)]

    def uplink_loops(self) -> list[SampledLoop]:
        pm, lc, uc = self.config.plant, self.config.local, self.config.uplink
        out = []
        for i, (axis, j) in enumerate((("pitch", 0), ("yaw", 2))):
            P = uplink_plant_continuous(pm.platform_inertia[j], pm.umbilical_rot_stiffness[j],
                                        lc.damping_rotation[j], lc.damping_pole_hz, lc.position_bandwidth_hz,
                                        pm.optical_gain)
            tau = _frame_delay(self.frame_dt, self.steps_per_frame, uc.latency_steps)
            ctrl = self.uplink[i]

            def cont(f_hz, P=P, ctrl=ctrl, tau=tau):
                s = 2j * np.pi * np.asarray(f_hz, dtype=float)
                return ctrl.freqresp_c(f_hz) * P(f_hz) * np.exp(-s * tau)

            out.append(uplink_loop(pm.platform_inertia[j], pm.umbilical_rot_stiffness[j], self.local[3 + j],
                                   ctrl, pm.optical_gain, self.h, self.steps_per_frame, uc.latency_steps,
                                   cont, f"uplink {axis}"))
        return out

    def downlink_loops(self) -> list[SampledLoop]:
        pm, dc = self.config.plant, self.config.downlink
        return [downlink_loop(pm.fsm_inertia[i], pm.fsm_damping[i], pm.fsm_stiffness[i], self.downlink[i], self.h,
                              self.steps_per_frame, dc.latency_steps, f"downlink fsm {i + 1}") for i in range(2)]

    def all_loops(self) -> list[SampledLoop]:
        return self.local_loops() + self.gimbal_loops() + self.uplink_loops() + self.downlink_loops()


def design_controllers(config: ControlConfig, h: float, steps_per_frame: int) -> Designs:
    """Design every controller of the flight software from ``config``.

    Parameters
    ----------
    config : ControlConfig
    h : float
        Communication step [s]: local and gimbal loops run at this rate.
    steps_per_frame : int
        Steps per detector frame: uplink, downlink, spiral and profiles run at ``h * steps_per_frame``.
    """
    pm, lc, gc = config.plant, config.local, config.gimbal
    frame_dt = h * steps_per_frame
    damping = list(lc.damping_translation) + list(lc.damping_rotation)
    names = ["local x", "local y", "local z", "local theta_x", "local theta_y", "local theta_z"]
    local = [local_axis_controller(damping[i], lc.damping_pole_hz, lc.position_bandwidth_hz, h, names[i])
             for i in range(6)]
    gimbal_pi, gimbal_kd = [], []
    for i in range(2):
        pi, kd = gimbal_controller(pm.gimbal_inertia[i], gc.crossover_hz, gc.phase_margin_deg, gc.integral_ratio,
                                   h, name=f"gimbal {i + 1}")
        gimbal_pi.append(pi)
        gimbal_kd.append(kd)
    uplink, spiral = [], []
    for axis, j, sign in (("pitch", 0, 1.0), ("yaw", 2, -1.0)):
        J, k_umb, c = pm.platform_inertia[j], pm.umbilical_rot_stiffness[j], lc.damping_rotation[j]
        fsm_modes = (list(zip(pm.fsm_inertia, pm.fsm_damping, pm.fsm_stiffness)) if config.uplink.fsm_notch
                     else None)
        uplink.append(uplink_controller(J, k_umb, c, lc.damping_pole_hz, lc.position_bandwidth_hz,
                                        pm.optical_gain, config.uplink, frame_dt, name=f"uplink {axis}",
                                        fsm_modes=fsm_modes))
        k_eff = k_umb + c * TWO_PI * lc.position_bandwidth_hz
        spiral.append(spiral_filter(J, c, k_eff, pm.optical_gain, sign, config.spiral.filter_pole_hz, frame_dt,
                                    name=f"spiral {axis}"))
    downlink = [downlink_controller(pm.fsm_inertia[i], pm.fsm_damping[i], pm.fsm_stiffness[i], config.downlink,
                                    frame_dt, name=f"downlink fsm {i + 1}") for i in range(2)]
    return Designs(config, h, steps_per_frame, local, gimbal_pi, gimbal_kd, uplink, (1.0, -1.0), downlink, spiral)



def margins_report(config: ControlConfig | None = None, h: float = 1e-3, steps_per_frame: int = 10,
                   full_plant: bool = True) -> str:
    """Markdown table of every loop's crossover and margins (docs/control.md is made with it).

    Parameters
    ----------
    config : ControlConfig, optional
        Default: ``ControlConfig()``.
    h, steps_per_frame : float, int
        Rates.
    full_plant : bool
        Also analyse the loops on ``pysim._core``'s linearisation when it is built.
    """
    config = config or ControlConfig()
    d = design_controllers(config, h, steps_per_frame)
    loops = [("design model", lp) for lp in d.all_loops()]
    if full_plant:
        try:
            from .flight import FlightSoftware
            from .linear_plant import core_linearization, full_plant_loops

            lin = core_linearization()
            from .. import _core

            plant = _core.transceiver.Plant(_core.transceiver.PlantParams())

            class _Idle:
                def layout(self, mode, u, dn):
                    return np.full(64, -1, np.int32), np.full(64, -1, np.int32)

                def process(self, *args):  # pragma: no cover - never called
                    raise AssertionError

            fsw = FlightSoftware(config, np.asarray(plant.K_pose()), np.asarray(plant.K_vcf()), h, steps_per_frame,
                                 _Idle())
            loops += [("pysim._core linearisation", lp) for lp in full_plant_loops(fsw, lin)]
        except ImportError:
            pass
    rows = ["| plant | loop | rate [Hz] | crossover [Hz] | gain margin [dB] | lower gain margin [dB] | "
            "phase margin [deg] | closed loop stable |", "|---|---|---|---|---|---|---|---|"]
    for where, lp in loops:
        m = lp.margins(n=4000)
        fc = ", ".join(f"{f:.3g}" for f in m.crossover_hz)
        rows.append(f"| {where} | {lp.name.replace('full plant: ', '')} | {1 / lp.dt:g} | {fc} | "
                    f"{m.gain_margin_db:.1f} | {m.lower_gain_margin_db:.1f} | {m.phase_margin_deg:.1f} | "
                    f"{'yes' if lp.is_stable() else 'NO'} |")
    return "\n".join(rows)

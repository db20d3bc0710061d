"""Controller designs from continuous specifications (paper sec. 3.3), and the frame-rate lifting.

Each design function returns :class:`~pysim.control.filters.DiscreteFilter` objects made by Tustin with
prewarping from a continuous design; :func:`design_controllers` makes all of them from one
:class:`~pysim.control.config.ControlConfig` (a :class:`Designs`).  The frame-rate filters (uplink,
downlink, spiral) are stepped by the flight software; the step-rate filters (local, gimbal) are the
design of :func:`pysim.control.step_rate_system`, which is what runs.  :func:`lift_to_frame` is the
sampled-data model of a frame (the estimator's model and the loop analysis use it); the loops and their
margins are in :mod:`pysim.control.analysis`.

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

from ..constants import TWO_PI
from .config import ControlConfig
from .filters import DiscreteFilter

__all__ = [
    "Designs",
    "design_controllers",
    "downlink_controller",
    "frame_delay",
    "gimbal_controller",
    "lift_to_frame",
    "local_axis_controller",
    "spiral_filter",
    "uplink_controller",
    "uplink_plant_continuous",
]


# ---------------------------------------------------------------------------------- frame lifting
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


def frame_delay(frame_dt: float, N: int, latency: int) -> float:
    """[s] delay of the continuous frame-rate loop model: ``(N - 1) h / 2`` (the frame's moving average)
    plus the latency plus ``N h / 2`` (the frame hold), ``h = frame_dt / N``."""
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


# ------------------------------------------------------------------------------------ all designs
@dataclass
class Designs:
    """Every filter of the flight software, made from one :class:`ControlConfig`.

    Attributes
    ----------
    local : list of DiscreteFilter
        Six local-loop controllers (x, y, z, theta_x, theta_y, theta_z) at the step rate.
    gimbal_pi : list of DiscreteFilter
        Two gimbal PI controllers at the step rate; ``gimbal_kd`` their rate gains.  The step-rate
        filters are never stepped themselves: :func:`pysim.control.step_rate_system` assembles their
        state-space realisations into the one system the flight software runs.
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
        """[s] frame interval."""
        return self.h * self.steps_per_frame


def design_controllers(config: ControlConfig, h: float, steps_per_frame: int) -> Designs:
    """Design every controller of the flight software from ``config``.

    Parameters
    ----------
    config : ControlConfig
    h : float
        Communication step [s]: local and gimbal loops run at this rate.
    steps_per_frame : int
        Steps per detector frame: uplink, downlink, spiral and profiles run at ``h * steps_per_frame``.

    Returns
    -------
    Designs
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

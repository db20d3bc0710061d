"""The uplink loops with the estimator in them, and the predicted jitter (docs/estimation.md).

The estimator (:mod:`pysim.control.estimator`) models the torque path exactly as the uplink loop's
sampled plant, so with the estimator between the centroid and the compensator the loop transfer is the
loop's own wherever the plant matches the model; :func:`estimator_loops` (design model) and
:func:`full_plant_estimator_loops` (``pysim._core``'s linearisation) check it, and
:func:`predicted_jitter` says how measurement noise and disturbance reach the spot.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import linalg
from scipy.integrate import trapezoid  # numpy.trapezoid needs numpy 2

from ..design import Designs
from ..estimator import UplinkEstimator, isolator_transmissibility, system_freqresp
from ..step_rate import StepRateSystem
from .linear_plant import FRAME_LOOP_NAMES, close_diag, core_linearization, frame_rate_plant
from .loops import SampledLoop, uplink_command_path

__all__ = ["estimator_loops", "estimator_system", "full_plant_estimator_loops", "predicted_jitter"]


def estimator_system(filters, weights=None):
    """Steady-state filters blended with fixed ``weights``, as one system from ``[z, v]`` to the estimate.

    Returns ``(Ae, Be, Ce, De)``; equal weights by default.
    """
    filters = list(filters)
    w = np.full(len(filters), 1.0 / len(filters)) if weights is None else np.asarray(weights, dtype=float)
    systems = [f.steady_state_system() for f in filters]
    Ae = linalg.block_diag(*[s[0] for s in systems])
    Be = np.vstack([s[1] for s in systems])
    Ce = np.hstack([wi * s[2] for wi, s in zip(w, systems)])
    De = sum(wi * s[3] for wi, s in zip(w, systems))
    return Ae, Be, Ce, De


def _with_estimator(plant, est, i_meas: int, i_in: int):
    """Plant ``(A, B, C)`` (strictly proper) with measurement ``i_meas`` replaced by an estimator's output.

    The estimator reads ``z = C[i_meas] x`` and the plant input ``i_in`` (its torque).  Returns the
    composite ``(A', B', C')``.
    """
    A, B, C = plant
    Ae, Be, Ce, De = est
    n, ne = A.shape[0], Ae.shape[0]
    cz = C[i_meas:i_meas + 1]
    A2 = np.block([[A, np.zeros((n, ne))], [Be[:, :1] @ cz, Ae]])
    B2 = np.vstack([B, Be[:, 1:2] @ np.eye(B.shape[1])[i_in:i_in + 1]])
    C2 = np.hstack([C, np.zeros((C.shape[0], ne))])
    C2[i_meas] = np.hstack([De[0, 0] * cz[0], Ce[0]])
    return A2, B2, C2


def estimator_loops(designs: Designs, estimator: UplinkEstimator, blend: bool = True) -> list[SampledLoop]:
    """Uplink loops of the design model with the estimator between the centroid and the compensator.

    The loop is broken at the compensator output: ``L = C(z) sign (F_z(z) G(z) + F_v(z))`` with
    ``G`` the frame-rate plant from the axis torque to the frame-mean spot (eqs 24-25 with the local
    loop, lift_to_frame) and ``F_z``, ``F_v`` the steady-state estimator's responses to the centroid and
    to the torque.  One loop per bank model (frozen at that model) and, when ``blend`` and the bank has
    several, one with the equal-weight blend.
    """
    pm = designs.config.plant
    uc = designs.config.uplink
    loops = []
    for (name, j, _, sign), bank, ctrl, csign in zip(UplinkEstimator.AXES, estimator.axes, designs.uplink,
                                                     designs.uplink_sign):
        A, B, C, _ = uplink_command_path(pm.platform_inertia[j], pm.umbilical_rot_stiffness[j],
                                         designs.local[3 + j], pm.optical_gain, designs.h,
                                         designs.steps_per_frame, uc.latency_steps)
        C = sign * C  # the physical spot coordinate (eq. 25's sign on yaw)
        variants = [(f"x{g:.3g}", [f]) for g, f in zip(estimator.intensities, bank.filters)]
        if blend and len(bank.filters) > 1:
            variants.append(("blend", bank.filters))
        for label, fs in variants:
            A2, B2, C2 = _with_estimator((A, B, C), estimator_system(fs), 0, 0)
            # The compensator output times the axis sign is the torque (flight software).
            plant = (A2, csign * B2, C2, np.zeros((1, 1)))
            loops.append(SampledLoop(f"uplink {name} + estimator {label}", designs.frame_dt, plant, [ctrl]))
    return loops


def full_plant_estimator_loops(designs: Designs, step_rate: StepRateSystem, estimator: UplinkEstimator,
                               lin: dict | None = None, blend: bool = True) -> list[SampledLoop]:
    """The uplink loops with the estimator on ``pysim._core``'s full linearised plant, loop at a time.

    As :func:`pysim.control.analysis.full_plant_loops` (every other loop closed, the downlink loops on
    the raw centroid), with both uplink measurements replaced by the estimator's outputs; one pair of
    loops per bank model and, with ``blend``, for the equal-weight blend.

    Parameters
    ----------
    designs, step_rate : Designs, StepRateSystem
        The flight software's (``fsw.designs``, ``fsw.step_rate``).
    estimator : UplinkEstimator
        ``fsw.estimator``.
    lin : dict, optional
        A linearisation (default: the built-in plant's).
    blend : bool
        Also the equal-weight blend of a bank.
    """
    if estimator is None:
        raise ValueError("full_plant_estimator_loops: the flight software has no estimator "
                         "(control.uplink.estimator = 'none')")
    lin = lin if lin is not None else core_linearization()
    (A, B, C), ctrls, gains = frame_rate_plant(designs, step_rate, lin)
    est = estimator
    variants = [(f"x{g:.3g}", [i]) for i, g in enumerate(est.intensities)]
    if blend and len(est.intensities) > 1:
        variants.append(("blend", list(range(len(est.intensities)))))
    loops = []
    for label, idx in variants:
        sys = (A, B, C)
        # Measurement 0 is the spot y (pitch, torque input 0), 1 the spot x (yaw, input 1).
        for axis in range(2):
            sys = _with_estimator(sys, estimator_system([est.axes[axis].filters[i] for i in idx]), axis, axis)
        A2, B2, C2 = sys
        for j in range(2):
            Acl, Bcl, Ccl = close_diag(A2, B2, C2, ctrls, gains, skip=j)
            plant = (Acl, gains[j] * Bcl[:, j:j + 1], Ccl[j:j + 1], np.zeros((1, 1)))
            loops.append(SampledLoop(f"full plant: {FRAME_LOOP_NAMES[j]} + estimator {label}", designs.frame_dt,
                                     plant, [ctrls[j]]))
    return loops


def predicted_jitter(designs: Designs, estimator: UplinkEstimator | None, case: str, noise_psd_urad2_per_hz: float,
                     scale: float = 1.0, n: int = 20000) -> list[dict]:
    """Linear prediction of the frame-mean uplink jitter per axis, raw centroid or with the estimator.

    With ``y = G v + d``, the measurement ``z = y + eta``, the estimate ``F_z z + F_v v`` (``F_z = 1,
    F_v = 0`` without estimator) and ``v = -sign C(estimate)``, the spot error is
    ``H_d d + H_eta eta`` with ``H_eta = -sign G C F_z / (1 + L)``, ``H_d = 1 + H_eta`` and ``L = sign C
    (F_z G + F_v)``.  ``d`` has the case's basebody PSD through the isolator and the frame's moving
    average (aliasing ignored), ``eta`` the white centroid noise.  The estimator is frozen at each bank
    model in turn.

    Returns
    -------
    list of dict
        Per axis (pitch/y, yaw/x): ``axis``, and per variant (``"raw"`` and each bank model's label)
        ``{"total_urad", "noise_urad", "disturbance_urad"}``.
    """
    from ...environment import disturbance_psd

    pm, lc, uc = designs.config.plant, designs.config.local, designs.config.uplink
    K_OS = pm.optical_gain
    fN = 0.5 / designs.frame_dt
    f = np.linspace(0.0, fN, n + 1)[1:]
    h, N = designs.h, designs.steps_per_frame
    avg = np.abs(np.sin(np.pi * f * N * h) / (N * np.sin(np.pi * f * h)))
    S_eta = noise_psd_urad2_per_hz * 1e-12 * K_OS ** 2  # px^2/Hz
    out = []
    for ia, ((name, j, _, sign), ctrl, csign) in enumerate(zip(UplinkEstimator.AXES, designs.uplink,
                                                               designs.uplink_sign)):
        J, k_umb, c = pm.platform_inertia[j], pm.umbilical_rot_stiffness[j], lc.damping_rotation[j]
        Tiso = isolator_transmissibility(f, J, k_umb, c, lc.damping_pole_hz, lc.position_bandwidth_hz)
        S_d = K_OS ** 2 * np.abs(Tiso * avg) ** 2 * disturbance_psd(case, f, scale=scale)
        A, B, C, _ = uplink_command_path(J, k_umb, designs.local[3 + j], K_OS, h, N, uc.latency_steps)
        G = sign * system_freqresp((A, B, C, np.zeros((1, 1))), f, designs.frame_dt)[0]
        Cz = csign * ctrl.freqresp_d(f)
        variants = [("raw", np.ones_like(G), np.zeros_like(G))]
        if estimator is not None:
            for g, flt in zip(estimator.intensities, estimator.axes[ia].filters):
                Fz, Fv = flt.freqresp(f)
                variants.append((f"x{g:.3g}", Fz, Fv))
        row = {"axis": name}
        for label, Fz, Fv in variants:
            L = Cz * (Fz * G + Fv)
            H_eta = -G * Cz * Fz / (1.0 + L)
            H_d = 1.0 + H_eta
            to_urad2 = 1e12 / K_OS ** 2
            var_n = float(trapezoid(np.abs(H_eta) ** 2 * S_eta, f)) * to_urad2
            var_d = float(trapezoid(np.abs(H_d) ** 2 * S_d, f)) * to_urad2
            row[label] = {"total_urad": math.sqrt(var_n + var_d), "noise_urad": math.sqrt(var_n),
                          "disturbance_urad": math.sqrt(var_d)}
        out.append(row)
    return out

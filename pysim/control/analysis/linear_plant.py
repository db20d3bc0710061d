"""The loops on the plant library's own linearisation (``pysim._core.transceiver.linearize``).

The designs (:mod:`pysim.control.design`) use one-axis models (eqs 24-25, a gimbal inertia, an FSM
oscillator).  Here the same controllers are closed around the full linear plant: 20 states (gimbals,
platform free joint, FSM, and their rates), inputs gimbal torques, voice-coil forces and FSM torques,
outputs the plant's outputs (docs/fmus.md), all coupled.  The step-rate part is the
:class:`~pysim.control.StepRateSystem` that the flight software steps (``fsw.step_rate``, made by
:func:`~pysim.control.step_rate_system`), so what is analysed is what runs.

Margins are "loop at a time": one loop broken, every other loop closed.  The step-rate loops are
broken at each physical actuator input (six voice coils, two gimbal torques); the frame-rate loops
(uplink pitch, uplink yaw, FSM axes 1 and 2) at their controller outputs, on the fast closed loop
lifted to the frame rate with the detector's integration and latency.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from ..config import PlantModelConfig
from ..design import Designs, lift_to_frame
from ..filters import DiscreteFilter
from ..step_rate import StepRateSystem
from .loops import SampledLoop

__all__ = ["close_diag", "core_linearization", "fast_closed_loop", "frame_rate_plant", "full_plant_loops",
           "indices", "plant_model_from_core", "step_rate_loops"]


def _core_transceiver():
    """``pysim._core.transceiver``, or ImportError saying what is missing."""
    try:
        from ... import _core  # optional C++ module
    except ImportError as exc:  # pragma: no cover - depends on the build
        raise ImportError("pysim._core is not built (set PYSIM_BUILD_DIR or pip install the package)") from exc
    if not hasattr(_core, "transceiver"):  # pragma: no cover - depends on the build
        raise ImportError("pysim._core has no transceiver module (the plant library was not built)")
    return _core.transceiver


def core_linearization(params=None) -> dict:
    """The plant library's linearisation about the reference configuration, base at rest.

    Parameters
    ----------
    params : pysim._core.transceiver.PlantParams, optional
        Plant parameters (default: the built-in description).

    Returns
    -------
    dict
        ``A, B, C`` (ndarrays: ``dx/dt = A x + B u``, ``y = C x``) and ``state_names``,
        ``input_names``, ``output_names`` (the plant variable names of docs/fmus.md).
    """
    t = _core_transceiver()
    lin = t.linearize(params if params is not None else t.PlantParams())
    out = {k: np.asarray(lin[k], dtype=float) for k in ("A", "B", "C", "D")}
    for k in ("state_names", "input_names", "output_names"):
        out[k] = list(lin[k])
    if np.any(out["D"] != 0):
        raise ValueError("core_linearization: the plant has a direct feedthrough D != 0; expected D = 0")
    return out


def indices(names, wanted, what):
    """Positions of ``wanted`` in ``names`` (a linearisation's state, input or output names)."""
    try:
        return [names.index(w) for w in wanted]
    except ValueError as exc:
        raise ValueError(f"core_linearization: {what} {exc}; have {names}") from None


def plant_model_from_core(params=None, lin: dict | None = None, K_vcf=None) -> PlantModelConfig:
    """Design-model parameters read off the plant library's linearisation.

    * optical gain and FSM sensitivity: the output matrix (uplink and downlink rows);
    * platform pitch/yaw inertia and umbilical stiffness: the *absolute* angular acceleration (the
      uplink rows of C applied to the acceleration rows of A and B) per unit torque through K_vcf;
    * gimbal and FSM inertias: the instantaneous response to their torques (at the 3 Hz crossover the
      soft isolator leaves the platform out of the gimbals' inertia); FSM stiffness and damping from A;
    * roll inertia and the translational mass and stiffness from the relative-coordinate rows (which
      include the gimbals' reaction, so they are effective values).

    Returns
    -------
    PlantModelConfig
    """
    lin = lin if lin is not None else core_linearization(params)
    A, B, C = lin["A"], lin["B"], lin["C"]
    sn, inn, on = lin["state_names"], lin["input_names"], lin["output_names"]
    nv = len(sn) // 2
    if K_vcf is None:
        t = _core_transceiver()
        K_vcf = np.asarray(t.Plant(params if params is not None else t.PlantParams()).K_vcf())
    iv = indices(inn, [f"voicecoil.f[{i}]" for i in range(1, 7)], "input")
    ig = indices(inn, ["gimbal.tau[1]", "gimbal.tau[2]"], "input")
    i_f = indices(inn, ["fsm.tau[1]", "fsm.tau[2]"], "input")
    q_pl = indices(sn, ["platform.x", "platform.y", "platform.z", "platform.rx", "platform.ry", "platform.rz"], "state")
    q_g = indices(sn, ["inner_gimbal.q1", "outer_gimbal.q1"], "state")
    q_f = indices(sn, ["fsm.q1", "fsm.q2"], "state")
    o_up = indices(on, ["uplink.x", "uplink.y"], "output")
    o_dn = indices(on, ["downlink.x", "downlink.y"], "output")
    acc_w = B[nv:, iv] @ K_vcf  # joint accelerations per wrench component
    k_os = float(C[o_up[1], q_pl[3]])
    # Absolute platform angles seen on the focal plane: y = K_OS theta_x, x = -K_OS theta_z (eqs 24-25).
    c_pitch = C[o_up[1], :nv] / k_os
    c_yaw = -C[o_up[0], :nv] / k_os
    J = [0.0, 0.0, 0.0]
    k = [0.0, 0.0, 0.0]
    for j, crow in ((0, c_pitch), (2, c_yaw)):
        a_per_tau = float(crow @ acc_w[:, 3 + j])
        J[j] = 1.0 / a_per_tau
        k[j] = -float(crow @ A[nv:, q_pl[3 + j]]) * J[j]
    J[1] = 1.0 / acc_w[q_pl[4], 4]
    k[1] = -A[nv + q_pl[4], q_pl[4]] * J[1]
    m = [1.0 / acc_w[q_pl[i], i] for i in range(3)]
    k_t = [-A[nv + q_pl[i], q_pl[i]] * m[i] for i in range(3)]
    J_g = [1.0 / B[nv + q_g[i], ig[i]] for i in range(2)]
    J_f = [1.0 / B[nv + q_f[i], i_f[i]] for i in range(2)]
    k_f = [-A[nv + q_f[i], q_f[i]] * J_f[i] for i in range(2)]
    b_f = [-A[nv + q_f[i], nv + q_f[i]] * J_f[i] for i in range(2)]
    G = C[np.ix_(o_dn, q_f)]
    return PlantModelConfig(
        optical_gain=k_os,
        platform_inertia=tuple(float(v) for v in J),
        umbilical_rot_stiffness=tuple(float(v) for v in k),
        platform_mass=float(np.mean(m)),
        umbilical_trans_stiffness=tuple(float(v) for v in k_t),
        gimbal_inertia=tuple(float(v) for v in J_g),
        fsm_inertia=tuple(float(v) for v in J_f),
        fsm_stiffness=tuple(float(v) for v in k_f),
        fsm_damping=tuple(float(v) for v in b_f),
        fsm_px_per_rad=tuple(float(v) for v in G.ravel()),
    )


def fast_closed_loop(step_rate: StepRateSystem, lin: dict):
    """Plant (ZOH at the step) with the step-rate system closed around it.

    Parameters
    ----------
    step_rate : StepRateSystem
        The flight software's step-rate system (its constant input is dropped: the references are
        zero in the linearisation).
    lin : dict
        A linearisation as from :func:`core_linearization`.

    Returns
    -------
    Af, B_ext, Cf : ndarray
        The closed fast loop; external inputs ``[tau_pitch, tau_yaw, fsm_tau1, fsm_tau2]``, outputs all
        plant outputs.
    parts : dict
        What loop breaking needs (:func:`step_rate_loops`).
    """
    A, B, C = lin["A"], lin["B"], lin["C"]
    inn, on = lin["input_names"], lin["output_names"]
    n = A.shape[0]
    Phi, Gam, _, _, _ = signal.cont2discrete((A, B, C, np.zeros((C.shape[0], B.shape[1]))), step_rate.dt,
                                             method="zoh")
    i_g = indices(inn, ["gimbal.tau[1]", "gimbal.tau[2]"], "input")
    i_v = indices(inn, [f"voicecoil.f[{i}]" for i in range(1, 7)], "input")
    i_f = indices(inn, ["fsm.tau[1]", "fsm.tau[2]"], "input")
    o_s = indices(on, list(step_rate.input_names[:10]), "output")
    nx = step_rate.nx
    Ac, Bc = step_rate.A, step_rate.B[:, :12]
    Cc, Dc = step_rate.C, step_rate.D[:, :12]
    # FSW input u_c = [y_sel (10), tau_pitch, tau_yaw]; FSW output [f (6), tau_g (2)] -> plant inputs.
    Sel = C[o_s]  # y_sel = Sel x_p
    P_out = np.zeros((B.shape[1], 8))  # plant input from FSW output
    P_out[i_v, np.arange(6)] = 1.0
    P_out[i_g, 6 + np.arange(2)] = 1.0
    Gp = Gam @ P_out
    Af = np.block([[Phi + Gp @ Dc[:, :10] @ Sel, Gp @ Cc], [Bc[:, :10] @ Sel, Ac]])
    B_ext = np.zeros((n + nx, 4))
    B_ext[:n, :2] = Gp @ Dc[:, 10:12]
    B_ext[n:, :2] = Bc[:, 10:12]
    B_ext[:n, 2:] = Gam[:, i_f]
    Cf = np.hstack([C, np.zeros((C.shape[0], nx))])
    parts = dict(Phi=Phi, Gam=Gam, Sel=Sel, Ac=Ac, Bc=Bc, Cc=Cc, Dc=Dc, P_out=P_out, n=n, nx=nx, dt=step_rate.dt)
    return Af, B_ext, Cf, parts


def step_rate_loops(parts: dict) -> list[SampledLoop]:
    """Step-rate loops broken at each actuator input (voice coils 1-6, gimbal torques 1-2), every other
    loop closed; ``parts`` from :func:`fast_closed_loop`."""
    Phi, Gam, Sel, Ac, Bc, Cc, Dc, P_out = (parts[k] for k in ("Phi", "Gam", "Sel", "Ac", "Bc", "Cc", "Dc", "P_out"))
    n, nx = parts["n"], parts["nx"]
    loops = []
    channels = [(f"voicecoil {i + 1}", i) for i in range(6)] + [(f"gimbal torque {i + 1}", 6 + i) for i in range(2)]
    for name, j in channels:
        keep = np.ones(8)
        keep[j] = 0.0
        Gp = Gam @ P_out @ np.diag(keep)  # FSW output j disconnected
        A_ = np.block([[Phi + Gp @ Dc[:, :10] @ Sel, Gp @ Cc], [Bc[:, :10] @ Sel, Ac]])
        B_ = np.zeros((n + nx, 1))
        B_[:n, 0] = Gam @ P_out[:, j]  # injected at plant input j
        # L = -(FSW output j): positive feedback convention of the FSW (it outputs -C(s) e) flipped.
        C_ = -np.hstack([Dc[j, :10] @ Sel, Cc[j]])[None, :]
        loops.append(SampledLoop(f"full plant: {name}", parts["dt"], (A_, B_, C_, np.zeros((1, 1))), [1.0]))
    return loops


def close_diag(A, B, C, ctrls, gains, skip):
    """Close SISO loops ``u_i = -g_i K_i(y_i)`` for every ``i != skip`` on a strictly proper ``(A, B, C)``.

    Returns the closed ``(A, B, C)`` with the controllers' states appended (inputs and outputs as before).
    """
    n = A.shape[0]
    Bs = []
    for i, (K, g) in enumerate(zip(ctrls, gains)):
        if i == skip:
            continue
        Ak, Bk, Ck, Dk = K.ss_d()
        Bs.append((i, Ak, Bk, Ck, Dk, g))
    nk = sum(b[1].shape[0] for b in Bs)
    Acl = np.zeros((n + nk, n + nk))
    Acl[:n, :n] = A
    off = n
    for i, Ak, Bk, Ck, Dk, g in Bs:
        m = Ak.shape[0]
        Ci = C[i:i + 1]
        Bi = B[:, i:i + 1]
        Acl[:n, :n] -= g * Bi @ (Dk @ Ci)
        Acl[:n, off:off + m] -= g * Bi @ Ck
        Acl[off:off + m, :n] = Bk @ Ci
        Acl[off:off + m, off:off + m] = Ak
        off += m
    Bcl = np.vstack([B, np.zeros((nk, B.shape[1]))])
    Ccl = np.hstack([C, np.zeros((C.shape[0], nk))])
    return Acl, Bcl, Ccl


#: The frame-rate loops on the full plant, in the order of :func:`frame_rate_plant`'s measurements.
FRAME_LOOP_NAMES = ("uplink pitch", "uplink yaw", "downlink fsm 1", "downlink fsm 2")


def frame_rate_plant(designs: Designs, step_rate: StepRateSystem, lin: dict):
    """The fast closed loop lifted to the frame rate, with the frame-rate controllers beside it.

    Returns
    -------
    (A, B, C) : tuple of ndarray
        Inputs ``[tau_pitch, tau_yaw, fsm_tau1, fsm_tau2]``; measurements ``[spot y, spot x, FSM angle 1,
        FSM angle 2]`` (the downlink pixels through ``G_fsm^-1``), frame means, with the uplink latency.
    ctrls : list of DiscreteFilter
        Uplink pitch, uplink yaw, downlink 1 and 2 compensators.
    gains : list of float
        Their signs (eqs 24-25 for the uplink).
    """
    Af, B_ext, Cf, _ = fast_closed_loop(step_rate, lin)
    o = indices(lin["output_names"], ["uplink.y", "uplink.x", "downlink.x", "downlink.y"], "output")
    G_inv = np.linalg.inv(np.array(designs.config.plant.fsm_px_per_rad, dtype=float).reshape(2, 2))
    H = np.vstack([Cf[o[0]], Cf[o[1]], G_inv @ Cf[o[2:4]]])
    A, B, C, _ = lift_to_frame(Af, B_ext, H, designs.steps_per_frame, designs.config.uplink.latency_steps)
    d = designs
    ctrls: list[DiscreteFilter] = [d.uplink[0], d.uplink[1], d.downlink[0], d.downlink[1]]
    gains = [d.uplink_sign[0], d.uplink_sign[1], 1.0, 1.0]
    return (A, B, C), ctrls, gains


def full_plant_loops(designs: Designs, step_rate: StepRateSystem, lin: dict | None = None) -> list[SampledLoop]:
    """Every loop of the flight software on the full linearised plant, loop at a time.

    Parameters
    ----------
    designs : Designs
        The frame-rate controllers, the configuration and the rates (``fsw.designs``).
    step_rate : StepRateSystem
        The step-rate system the flight software steps (``fsw.step_rate``).
    lin : dict, optional
        A linearisation as from :func:`core_linearization` (default: the built-in plant's).

    Returns
    -------
    list of SampledLoop
        Eight step-rate loops (voice coils, gimbal torques) and four frame-rate loops (uplink pitch,
        uplink yaw, FSM 1, FSM 2); ``closed_loop_poles`` of the last one's plant with its loop closed are
        those of the whole system.
    """
    lin = lin if lin is not None else core_linearization()
    _, _, _, parts = fast_closed_loop(step_rate, lin)
    loops = step_rate_loops(parts)
    (A, B, C), ctrls, gains = frame_rate_plant(designs, step_rate, lin)
    for j, name in enumerate(FRAME_LOOP_NAMES):
        Acl, Bcl, Ccl = close_diag(A, B, C, ctrls, gains, skip=j)
        plant = (Acl, gains[j] * Bcl[:, j:j + 1], Ccl[j:j + 1], np.zeros((1, 1)))
        loops.append(SampledLoop(f"full plant: {name}", designs.frame_dt, plant, [ctrls[j]]))
    return loops

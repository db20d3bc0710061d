"""The flight software: local, gimbal, uplink and downlink loops, spiral filters and the mode commander,
packaged as one object with a libcosim-style lifecycle (construct -> reset -> step(k) ...).

Rates: the local loops and gimbal loops run every communication step ``h``; the mode commander, the
uplink and downlink loops, the spiral filters and the Bessel profiles run once per detector frame, in
the step where the frame arrives (one step after it completes), and hold their outputs in between.

Signal path per step (paper Figure 4)::

    lvdt_s --K_pose--> pose (x, y, z, theta_x, theta_y, theta_z)
           --> -(K_p + c s w_d / (s + w_d)) per axis --> wrench (+ pitch/yaw torques) --K_vcf--> voicecoil_f
    gimbal angle, rate --> -(PI(angle - ref) + K_d rate) --> gimbal_tau
    frame --processing--> valid, centroids --commander--> mode, references, spiral offset
          spiral offset (y_pcd, x_pcd) --spiral filters--> pitch, yaw torques
          uplink ref - est (y, x) --uplink compensators--> pitch, yaw torques (eq. 25's sign on yaw)
          downlink ref - est --G_fsm^-1--> FSM angle error --downlink compensators--> fsm_tau

The step-rate part is one linear state-space system assembled from the six local-loop filters and the
two gimbal filters, with ``K_pose`` and ``K_vcf`` folded in, stepped with one matrix product into
preallocated buffers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from .commander import ModeCommander
from .config import ControlConfig, validate
from .design import Designs, design_controllers
from .estimator import UplinkEstimator
from .processing import check_processing

__all__ = ["Commands", "FlightSoftware", "Frame"]


@dataclass
class Frame:
    """A detector readout handed to :meth:`FlightSoftware.step`.

    Attributes
    ----------
    U, V, S : ndarray (1024,)
        Counters of the readable pixels in ICD order (index ``16 k + 4 i + j`` for window k, row i,
        column j, all 0-based).
    x0, y0 : ndarray (64,) of int
        The window layout the frame was read with.
    """

    U: np.ndarray = field(default_factory=lambda: np.zeros(1024))
    V: np.ndarray = field(default_factory=lambda: np.zeros(1024))
    S: np.ndarray = field(default_factory=lambda: np.zeros(1024))
    x0: np.ndarray = field(default_factory=lambda: np.zeros(64, np.int32))
    y0: np.ndarray = field(default_factory=lambda: np.zeros(64, np.int32))
    mode: int = 1


@dataclass
class Commands:
    """Outputs of one :meth:`FlightSoftware.step`; the same object and arrays every step.

    Attributes
    ----------
    voicecoil_f : ndarray (6,)
        Voice coil forces [N] (plant input ``voicecoil.f``).
    gimbal_tau : ndarray (2,)
        Inner and outer gimbal torques [N m].
    fsm_tau : ndarray (2,)
        FSM u-joint torques [N m].
    window_x0, window_y0 : ndarray (64,) of int32
        Subwindow layout for the detector (changes only in steps where a frame arrived).
    downlink_on : bool
        Downlink laser on (the master sets ``downlink.flux`` accordingly).
    mode : int
        Mode 1, 2 or 3.
    uplink_valid : bool
        The latest frame's overall uplink valid flag (before the AND).
    uplink_est, downlink_est : ndarray (2,)
        The latest frame's centroids [px]; NaN when that frame had no valid one.
    uplink_filtered : ndarray (2,)
        The uplink estimator's frame-mean spot estimate [px] that the loop used (``control.uplink.estimator``
        not "none", loop closed); NaN otherwise.
    uplink_ref, downlink_ref : ndarray (2,)
        Current references [px]; NaN while the loop has none.
    events : list of (int, str)
        ``(k, name)`` appended when something happens: "detection", "mode 1/2/3", "laser on",
        "laser off", "downlink loop closed", "loss of signal".  Cleared only by ``reset``.
    """

    voicecoil_f: np.ndarray = field(default_factory=lambda: np.zeros(6))
    gimbal_tau: np.ndarray = field(default_factory=lambda: np.zeros(2))
    fsm_tau: np.ndarray = field(default_factory=lambda: np.zeros(2))
    window_x0: np.ndarray = field(default_factory=lambda: np.zeros(64, dtype=np.int32))
    window_y0: np.ndarray = field(default_factory=lambda: np.zeros(64, dtype=np.int32))
    window_mode: int = 1
    downlink_on: bool = False
    mode: int = 1
    uplink_valid: bool = False
    uplink_est: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    uplink_ref: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    downlink_est: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    uplink_filtered: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    downlink_ref: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    events: list = field(default_factory=list)


def _matrix6(name: str, M) -> np.ndarray:
    A = np.asarray(M, dtype=float)
    if A.shape != (6, 6) or not np.all(np.isfinite(A)):
        raise ValueError(f"{name}: shape {A.shape}, expected a finite 6x6 matrix")
    if np.linalg.cond(A) > 1e12:
        raise ValueError(f"{name}: condition number {np.linalg.cond(A):.3g}, expected an invertible matrix")
    return A


class FlightSoftware:
    """Controllers and mode commander of the terminal (paper secs 3.3-3.4), stepped by the master.

    Parameters
    ----------
    config : ControlConfig
        Every gain, bandwidth and target (validated here).
    K_pose : ndarray (6, 6)
        Inverse sensor Jacobian, LVDT displacements -> (x, y, z, theta_x, theta_y, theta_z) (eq. 4),
        from the plant library.
    K_vcf : ndarray (6, 6)
        Wrench (f, tau in OGF) -> voice coil forces (eq. 5), from the plant library.
    h : float
        Communication step [s].
    steps_per_frame : int
        Steps per detector frame.
    processing : object
        The detector processing (see :mod:`pysim.control.processing`).
    """

    def __init__(self, config: ControlConfig, K_pose: np.ndarray, K_vcf: np.ndarray, h: float,
                 steps_per_frame: int, processing, disturbance_psd=None):
        validate(config, h=h, steps_per_frame=steps_per_frame)
        self.config = config
        self.K_pose = _matrix6("K_pose", K_pose)
        self.K_vcf = _matrix6("K_vcf", K_vcf)
        check_processing(processing)
        self.processing = processing
        self.h = float(h)
        self.steps_per_frame = int(steps_per_frame)
        self.frame_dt = self.h * self.steps_per_frame
        self.designs: Designs = design_controllers(config, self.h, self.steps_per_frame)
        self.commander = ModeCommander(config, self.frame_dt)
        G = np.array(config.plant.fsm_px_per_rad, dtype=float).reshape(2, 2)
        self._G_fsm_inv = np.linalg.inv(G)
        # Optional model-based estimate of the uplink spot in place of the centroid (paper sec. 5).
        self.estimator = UplinkEstimator(config, self.designs) if config.uplink.estimator != "none" else None
        self._build_fast_path()
        self.commands = Commands()
        self.reset()

    # ------------------------------------------------------------------------------- fast path
    def _build_fast_path(self) -> None:
        """Assemble local and gimbal loops, K_pose and K_vcf into one discrete state-space system.

        Inputs ``u = [lvdt_s (6), gimbal_angle (2), gimbal_rate (2), tau_pitch, tau_yaw, 1]``;
        outputs ``[voicecoil_f (6), gimbal_tau (2)]``.  The constant input carries the gimbal references.
        """
        d = self.designs
        loc = [f.ss_d() for f in d.local]
        gim = [f.ss_d() for f in d.gimbal_pi]
        AL = linalg.block_diag(*[s[0] for s in loc])
        BL = linalg.block_diag(*[s[1] for s in loc])
        CL = linalg.block_diag(*[s[2] for s in loc])
        DL = np.diag([s[3][0, 0] for s in loc])
        AG = linalg.block_diag(*[s[0] for s in gim])
        BG = linalg.block_diag(*[s[1] for s in gim])
        CG = linalg.block_diag(*[s[2] for s in gim])
        DG = np.diag([s[3][0, 0] for s in gim])
        nL, nG = AL.shape[0], AG.shape[0]
        nx = nL + nG
        nu = 6 + 2 + 2 + 2 + 1
        ref = np.array(self.config.gimbal.reference, dtype=float)
        Kd = np.diag(d.gimbal_kd)
        E = np.zeros((6, 2))
        E[3, 0] = 1.0  # pitch torque about x
        E[5, 1] = 1.0  # yaw torque about z
        # Column blocks of u.
        cs, ca, cr, ct, c1 = slice(0, 6), slice(6, 8), slice(8, 10), slice(10, 12), 12
        A = np.zeros((nx, nx))
        B = np.zeros((nx, nu))
        C = np.zeros((8, nx))
        D = np.zeros((8, nu))
        A[:nL, :nL] = AL
        A[nL:, nL:] = AG
        B[:nL, cs] = BL @ self.K_pose  # local filters read the pose
        B[nL:, ca] = BG  # gimbal PI reads angle - ref
        B[nL:, c1] = -BG @ ref
        # wrench = -(CL xL + DL K_pose s) + E tau  ->  f = K_vcf wrench
        C[:6, :nL] = -self.K_vcf @ CL
        D[:6, cs] = -self.K_vcf @ DL @ self.K_pose
        D[:6, ct] = self.K_vcf @ E
        # gimbal_tau = -(CG xG + DG (angle - ref) + Kd rate)
        C[6:, nL:] = -CG
        D[6:, ca] = -DG
        D[6:, c1] = DG @ ref
        D[6:, cr] = -Kd
        self._M = np.ascontiguousarray(np.block([[A, B], [C, D]]))
        self._nx = nx
        self._buf = np.zeros(nx + nu)  # [x, u]
        self._out = np.zeros(nx + 8)
        self._buf[nx + c1] = 1.0
        self._sl_s = slice(nx, nx + 6)
        self._sl_a = slice(nx + 6, nx + 8)
        self._sl_r = slice(nx + 8, nx + 10)
        self._i_tp = nx + 10
        self._i_ty = nx + 11
        self._sl_f = slice(nx, nx + 6)
        self._sl_g = slice(nx + 6, nx + 8)

    # ------------------------------------------------------------------------------- lifecycle
    def reset(self, initial_uplink_guess_px=None) -> None:
        """Back to the initial state: mode 1, filters at rest, the mode 1 window layout.

        Parameters
        ----------
        initial_uplink_guess_px : array_like (2,), optional
            Believed uplink spot position [px] (e.g. from the star tracker, never the truth); the search
            then slews it towards the boresight pixel while the spiral grows.
        """
        d = self.designs
        for f in d.local + d.gimbal_pi + d.uplink + d.downlink + d.spiral:
            f.reset()
        self._buf[:self._nx] = 0.0
        self._buf[self._i_tp] = 0.0
        self._buf[self._i_ty] = 0.0
        self.commander.reset(initial_uplink_guess_px)
        if callable(getattr(self.processing, "reset", None)):
            self.processing.reset()
        self._tau_loop = [0.0, 0.0]  # uplink loop pitch, yaw [N m]
        self._downlink_active = False
        self._tau_spiral = [0.0, 0.0]  # spiral filters pitch, yaw [N m]
        self._estimating = False  # the estimator has been restarted since the uplink loop (re)closed
        if self.estimator is not None:
            self.estimator.reset()
        c = self.commands
        c.voicecoil_f[:] = 0.0
        c.gimbal_tau[:] = 0.0
        c.fsm_tau[:] = 0.0
        c.downlink_on = False
        c.mode = 1
        c.uplink_valid = False
        c.uplink_est[:] = np.nan
        c.downlink_est[:] = np.nan
        c.uplink_ref[:] = np.nan
        c.downlink_ref[:] = np.nan
        c.uplink_filtered[:] = np.nan
        c.events.clear()
        co = self.commander.out
        self._issue_layout(co.mode, co.layout_uplink_ref, co.layout_downlink_ref)

    def _issue_layout(self, mode: int, up_ref, dn_ref) -> None:
        x0, y0 = self.processing.layout(int(mode), up_ref, dn_ref)
        x0 = np.asarray(x0)
        y0 = np.asarray(y0)
        if x0.shape != (64,) or y0.shape != (64,):
            raise ValueError(f"processing.layout(mode={mode}): returned x0 of shape {x0.shape} and y0 of shape "
                             f"{y0.shape}, expected 64 window corners each")
        self.commands.window_x0[:] = x0
        self.commands.window_y0[:] = y0
        self._layout_mode = int(mode)  # the mode the next frame will be read in
        self.commands.window_mode = int(mode)

    # ------------------------------------------------------------------------------------ step
    def step(self, k: int, lvdt_s: np.ndarray, gimbal_angle: np.ndarray, gimbal_rate: np.ndarray,
             frame=None) -> Commands:
        """Compute the commands for communication step ``k`` (``t = t0 + k h``).

        Parameters
        ----------
        k : int
            Step index.
        lvdt_s : ndarray (6,)
            LVDT displacements [m] at ``t_k``.
        gimbal_angle, gimbal_rate : ndarray (2,)
            Gimbal joint angles [rad] and rates [rad/s] at ``t_k``.
        frame : Frame or None
            The detector readout of a frame that completed at the previous step (any object with
            ``U, V, S, x0, y0``), or None.

        Returns
        -------
        Commands
            The same object every step.
        """
        if frame is not None:
            self._frame(k, frame)
        buf = self._buf
        try:
            buf[self._sl_s] = lvdt_s
            buf[self._sl_a] = gimbal_angle
            buf[self._sl_r] = gimbal_rate
        except ValueError as exc:
            raise ValueError(f"FlightSoftware.step(k={k}): lvdt_s, gimbal_angle, gimbal_rate must have 6, 2 and 2 "
                             f"elements: {exc}") from None
        out = self._out
        np.dot(self._M, buf, out=out)
        buf[:self._nx] = out[:self._nx]
        c = self.commands
        c.voicecoil_f[:] = out[self._sl_f]
        c.gimbal_tau[:] = out[self._sl_g]
        return c

    def _frame(self, k: int, frame) -> None:
        """Frame-rate part: processing, commander, spiral filters, uplink and downlink loops, layout."""
        c = self.commands
        res = self.processing.process(frame.U, frame.V, frame.S, frame.x0, frame.y0, self._layout_mode)
        up_valid = bool(res.uplink_valid)
        up_cen = np.asarray(res.uplink_centroid, dtype=float)
        dn_cen = np.asarray(res.downlink_centroid, dtype=float)
        dn_valid = bool(getattr(res, "downlink_valid", c.downlink_on)) and c.downlink_on
        co = self.commander.update(k, up_valid, up_cen, dn_valid, dn_cen, c.events)
        d = self.designs
        # Open-loop command path: y_pcd drives pitch (eq. 24), x_pcd drives yaw (eq. 25, sign in the filter).
        self._tau_spiral[0] = d.spiral[0].step(float(co.spiral_offset[1]))
        self._tau_spiral[1] = d.spiral[1].step(float(co.spiral_offset[0]))
        # Uplink loop: pitch from the y error, yaw from the x error.  A frame without a valid centroid
        # coasts the loop (zero error): the lead's transient decays and the low-frequency part keeps the
        # platform where it was; freezing the whole output instead would hold a transient torque, which
        # the soft isolator integrates into a drift of tau / c.  In mode 1 (after a loss of signal) the
        # coasted output is held.
        est = self.estimator
        if co.uplink_closed:
            if est is not None and (self._estimating or co.uplink_update):
                # The estimator has propagated the commanded torques since reset; when the loop closes it
                # forgets where the spot is and locks on from the first valid centroid.  On a later frame
                # without a valid centroid the loop follows the estimator's prediction instead of coasting.
                if not self._estimating:
                    est.restart()
                    self._estimating = True
                yx = est.update(up_cen) if co.uplink_update else est.skip()
                e_y, e_x = float(co.uplink_ref[1] - yx[1]), float(co.uplink_ref[0] - yx[0])
                c.uplink_filtered[:] = yx
            elif co.uplink_update:
                e_y, e_x = float(co.uplink_ref[1] - up_cen[1]), float(co.uplink_ref[0] - up_cen[0])
            else:
                e_y = e_x = 0.0
            self._tau_loop[0] = d.uplink_sign[0] * d.uplink[0].step(e_y)
            self._tau_loop[1] = d.uplink_sign[1] * d.uplink[1].step(e_x)
        elif est is not None:
            self._estimating = False
            c.uplink_filtered[:] = np.nan
        self._buf[self._i_tp] = self._tau_spiral[0] + self._tau_loop[0]
        self._buf[self._i_ty] = self._tau_spiral[1] + self._tau_loop[1]
        if est is not None:
            # eqs 24-25: the torques just commanded act on the platform from the next steps on.
            est.predict(self._buf[self._i_tp], self._buf[self._i_ty])
        # Downlink loop in FSM-angle space; coasts on frames without a downlink centroid, and is reset
        # (torques zero) whenever it is open.
        if co.downlink_closed:
            if co.downlink_update:
                e = self._G_fsm_inv @ (co.downlink_ref - dn_cen)
                e0, e1 = float(e[0]), float(e[1])
            else:
                e0 = e1 = 0.0
            c.fsm_tau[0] = d.downlink[0].step(e0)
            c.fsm_tau[1] = d.downlink[1].step(e1)
            self._downlink_active = True
        elif self._downlink_active:
            for f in d.downlink:
                f.reset()
            c.fsm_tau[:] = 0.0
            self._downlink_active = False
        # Outputs for the recorder.
        c.mode = co.mode
        c.downlink_on = co.laser_on
        c.uplink_valid = up_valid
        if up_valid and np.all(np.isfinite(up_cen)):
            c.uplink_est[:] = up_cen
        else:
            c.uplink_est[:] = np.nan
        if dn_valid and np.all(np.isfinite(dn_cen)):
            c.downlink_est[:] = dn_cen
        else:
            c.downlink_est[:] = np.nan
        c.uplink_ref[:] = co.uplink_ref
        c.downlink_ref[:] = co.downlink_ref
        if not math.isfinite(self._buf[self._i_tp] + self._buf[self._i_ty]):
            raise ValueError(f"FlightSoftware.step(k={k}): uplink torques became {self._buf[self._i_tp]!r}, "
                             f"{self._buf[self._i_ty]!r}; expected finite values (check the processing's "
                             "centroids)")
        self._issue_layout(co.mode, co.layout_uplink_ref, co.layout_downlink_ref)

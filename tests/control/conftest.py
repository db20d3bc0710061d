"""Test doubles for the flight software: a fake detector processing and a toy plant.

Both live only in the tests.  The toy plant is the design model of docs/control.md integrated exactly
(zero-order hold, matrix exponential) with base-motion disturbance, so closed-loop tests exercise the
real controllers and commander against an independent implementation of the dynamics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from scipy.linalg import expm

from pysim.constants import WINDOW_PX as WIN
from pysim.control import ControlConfig, FlightSoftware, Frame
from pysim.control.analysis import environment_disturbance_psd


@dataclass
class ProcessingResult:
    """A frame's processing output as the flight software reads it (the fakes' result)."""

    uplink_valid: bool = False
    uplink_centroid: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))  #: [px] (x, y)
    downlink_valid: bool = False
    downlink_centroid: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))  #: [px] (x, y)


class FakeProcessing:
    """Processing stand-in: a spot is 'detected' when its true frame-mean centre lies in an active window.

    The truth for the next ``process`` call is set by the harness in ``pending`` (uplink (x, y),
    downlink (x, y) or None).  Centroids are the truth plus white Gaussian noise of ``sigma_px``
    (seeded).  ``drop`` is a set of frame numbers whose uplink is reported invalid (dropouts).
    """

    def __init__(self, sigma_px: float = 0.0, seed: int = 0, grid_origin: int = 6, grid_step: int = 16):
        self.sigma_px = sigma_px
        self.seed = seed
        self.grid_origin = grid_origin
        self.grid_step = grid_step
        self.drop = set()
        self.pending = None
        self.calls = []
        self.reset()

    def reset(self):
        self.rng = np.random.default_rng(self.seed)
        self.n_frames = 0
        self.calls = []

    def layout(self, mode, uplink_ref, downlink_ref):
        x0 = np.full(64, -1, dtype=np.int32)
        y0 = np.full(64, -1, dtype=np.int32)
        if mode == 1:
            g = self.grid_origin + self.grid_step * np.arange(8)
            xx, yy = np.meshgrid(g, g)
            x0[:] = xx.ravel()
            y0[:] = yy.ravel()
        elif mode == 2:
            cx, cy = int(round(uplink_ref[0])), int(round(uplink_ref[1]))
            i = 0
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    x0[i] = cx - 2 + WIN * dx
                    y0[i] = cy - 2 + WIN * dy
                    i += 1
        elif mode == 3:
            x0[0], y0[0] = int(round(uplink_ref[0])) - 2, int(round(uplink_ref[1])) - 2
            x0[1], y0[1] = int(round(downlink_ref[0])) - 2, int(round(downlink_ref[1])) - 2
        else:
            raise ValueError(f"mode {mode}")
        return x0, y0

    @staticmethod
    def _inside(p, x0, y0, windows):
        for w in windows:
            if x0[w] >= 0 and x0[w] <= p[0] < x0[w] + WIN and y0[w] <= p[1] < y0[w] + WIN:
                return True
        return False

    def process(self, frame):
        x0, y0, mode = frame.x0, frame.y0, frame.mode
        self.calls.append(mode)
        up, dn = self.pending
        self.n_frames += 1
        res = ProcessingResult()
        up_windows = range(64) if mode in (1, 2) else [0]
        noise = self.rng.standard_normal(4) * self.sigma_px
        if up is not None and self._inside(up, x0, y0, up_windows) and self.n_frames not in self.drop:
            res.uplink_valid = True
            res.uplink_centroid = np.asarray(up, dtype=float) + noise[:2]
        if mode == 3 and dn is not None and self._inside(dn, x0, y0, [1]):
            res.downlink_valid = True
            res.downlink_centroid = np.asarray(dn, dtype=float) + noise[2:] * 0.1
        return res


def _zoh(A, B, h):
    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * h)
    return E[:n, :n], E[:n, n:]


@dataclass
class ToyPlant:
    """Joint-space platform (6 decoupled axes), two gimbals and a two-axis FSM, exactly discretised.

    Platform axis i: ``m_i (q_i'' + a_base_i) + k_i q_i = wrench_i`` (relative to the outer gimbal,
    base angular acceleration on the rotations); spots: ``x = x_off - K_OS (q_5 + b_z)``,
    ``y = y_off + K_OS (q_3 + b_x)`` (eqs 24-25 signs) plus the FSM's ``G theta`` for the downlink.
    LVDTs ``s = S q`` and voice coils ``wrench = K_vcf^-1 f`` with random invertible S, K_vcf.
    """

    config: ControlConfig
    h: float
    seed: int = 1
    base_amp: float = 0.0  # [rad] sinusoidal base rotation amplitude about x and z
    base_hz: float = 0.02  # [Hz]

    def __post_init__(self):
        pm = self.config.plant
        rng = np.random.default_rng(self.seed)
        self.S = np.eye(6) + 0.3 * rng.standard_normal((6, 6))
        self.K_pose = np.linalg.inv(self.S)
        self.Kvcf_inv = np.eye(6) + 0.3 * rng.standard_normal((6, 6))
        self.K_vcf = np.linalg.inv(self.Kvcf_inv)
        m = [pm.platform_mass] * 3 + list(pm.platform_inertia)
        k = list(pm.umbilical_trans_stiffness) + list(pm.umbilical_rot_stiffness)
        self.ax = []
        for i in range(6):
            A = np.array([[0.0, 1.0], [-k[i] / m[i], 0.0]])
            B = np.array([[0.0], [1.0 / m[i]]])
            self.ax.append(_zoh(A, B, self.h))
        self.gim = []
        for J in pm.gimbal_inertia:
            self.gim.append(_zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / J]]), self.h))
        self.fsm = []
        for J, b, kf in zip(pm.fsm_inertia, pm.fsm_damping, pm.fsm_stiffness):
            self.fsm.append(_zoh(np.array([[0.0, 1.0], [-kf / J, -b / J]]), np.array([[0.0], [1.0 / J]]), self.h))
        self.G = np.array(pm.fsm_px_per_rad).reshape(2, 2)
        self.m = m
        self.reset()

    def reset(self, uplink_offset=(64.0, 64.0)):
        self.q = np.zeros((6, 2))
        self.g = np.zeros((2, 2))
        self.f = np.zeros((2, 2))
        self.k = 0
        self.offset = np.array(uplink_offset, dtype=float)

    def base(self, t):
        w = 2 * math.pi * self.base_hz
        return self.base_amp * math.sin(w * t), -self.base_amp * w * w * math.sin(w * t)

    def step(self, voicecoil_f, gimbal_tau, fsm_tau):
        # Piecewise-constant inputs over [t_k, t_k+1]; base acceleration at the step midpoint.
        wrench = self.Kvcf_inv @ voicecoil_f
        _, acc = self.base((self.k + 0.5) * self.h)
        for i in range(6):
            Phi, Gam = self.ax[i]
            u = wrench[i] - (self.m[i] * acc if i in (3, 5) else 0.0)
            self.q[i] = Phi @ self.q[i] + Gam[:, 0] * u
        for i in range(2):
            Phi, Gam = self.gim[i]
            self.g[i] = Phi @ self.g[i] + Gam[:, 0] * gimbal_tau[i]
            Phi, Gam = self.fsm[i]
            self.f[i] = Phi @ self.f[i] + Gam[:, 0] * fsm_tau[i]
        self.k += 1

    def lvdt(self):
        return self.S @ self.q[:, 0]

    def spots(self):
        K_OS = self.config.plant.optical_gain
        b, _ = self.base(self.k * self.h)
        up = np.array([self.offset[0] - K_OS * (self.q[5, 0] + b), self.offset[1] + K_OS * (self.q[3, 0] + b)])
        dn = np.array([90.0, 90.0]) + self.G @ self.f[:, 0]
        return up, dn


def run_closed_loop(cfg, n_steps, uplink_offset, sigma_px=0.0, seed=0, base_amp=0.0, drop=(), spf=10, h=1e-3,
                    guess=None, hidden=None):
    """Master-like loop: FSW.step(k), plant step to t_k+1, detector accumulates the spot at t_k+1; a frame
    completed in step k is handed to FSW.step(k + 1) (so its last sample and the torque change coincide:
    zero latency in the sense of lift_to_frame).  ``hidden = (k1, k2)`` hides the uplink spot from frames
    completing in steps k1 <= k < k2.

    Returns a dict of recorded arrays (per step, and per frame: ``frame_up`` the frame-mean spot and
    ``frame_ref`` the reference in force while it was integrated), the FSW and the plant.
    """
    plant = ToyPlant(cfg, h, seed=seed + 1, base_amp=base_amp)
    proc = FakeProcessing(sigma_px=sigma_px, seed=seed)
    proc.drop = set(drop)
    psd = environment_disturbance_psd(cfg) if cfg.uplink.estimator != "none" else None
    fsw = FlightSoftware(cfg, plant.K_pose, plant.K_vcf, h, spf, proc, disturbance_psd=psd)
    fsw.reset(guess)
    plant.reset(uplink_offset)
    rec = {name: np.zeros((n_steps, 2)) for name in ("up", "dn", "up_ref", "dn_ref", "up_est")}
    rec["mode"] = np.zeros(n_steps, dtype=int)
    rec["laser"] = np.zeros(n_steps, dtype=bool)
    acc_up = np.zeros(2)
    acc_dn = np.zeros(2)
    frame = Frame()  # counters stay zero: the fake processing reads only the windows and the truth
    due = None
    frame_up, frame_ref, frame_mode = [], [], []
    for k in range(n_steps):
        cmd = fsw.step(k, plant.lvdt(), plant.g[:, 0], plant.g[:, 1], due)
        due = None
        # The windows in force at the frame's end (this harness latches them every step).
        frame.x0[:], frame.y0[:], frame.mode = cmd.window_x0, cmd.window_y0, cmd.window_mode
        plant.step(cmd.voicecoil_f, cmd.gimbal_tau, cmd.fsm_tau)
        up, dn = plant.spots()
        acc_up += up
        acc_dn += dn
        if (k + 1) % spf == 0:
            lit = cmd.downlink_on
            visible = hidden is None or not (hidden[0] <= k < hidden[1])
            frame_up.append(acc_up / spf)
            frame_ref.append(cmd.uplink_ref.copy())
            frame_mode.append(cmd.mode)
            proc.pending = (acc_up / spf if visible else None, acc_dn / spf if lit else None)
            due = frame
            acc_up[:] = 0.0
            acc_dn[:] = 0.0
        rec["up"][k] = up
        rec["dn"][k] = dn
        rec["up_ref"][k] = cmd.uplink_ref
        rec["dn_ref"][k] = cmd.downlink_ref
        rec["up_est"][k] = cmd.uplink_centroid
        rec["mode"][k] = cmd.mode
        rec["laser"][k] = cmd.downlink_on
    rec["frame_up"] = np.array(frame_up)
    rec["frame_ref"] = np.array(frame_ref)
    rec["frame_mode"] = np.array(frame_mode)
    rec["events"] = list(fsw.commands.events)
    rec["fsw"] = fsw
    rec["plant"] = plant
    return rec


@pytest.fixture
def fake_processing():
    return FakeProcessing


@pytest.fixture
def toy_plant():
    return ToyPlant


@pytest.fixture
def closed_loop():
    return run_closed_loop

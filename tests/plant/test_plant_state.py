"""Saved state and reproducibility of the plant (what FMI get/setFMUstate and serialization rely on)."""
from __future__ import annotations

import numpy as np
import pytest


def _inputs(tr, k, h):
    """Deterministic, varied inputs: base motion, coil forces, torques."""
    t = k * h
    u = tr.PlantInputs()
    a = 2e-4 * t
    u.q_IF2BB = np.array([np.sin(a / 2), 0.0, 0.0, np.cos(a / 2)])
    u.w_BB_BB = np.array([2e-4, 1e-5 * np.sin(3 * t), 0.0])
    u.dw_BB_BB = np.array([0.0, 3e-5 * np.cos(3 * t), 0.0])
    u.voicecoil_f = 1e-4 * np.sin(np.arange(1, 7) * t)
    u.fsm_tau = 1e-8 * np.array([np.cos(5 * t), np.sin(7 * t)])
    u.gimbal_tau = 1e-4 * np.array([np.sin(t), -np.cos(t)])
    return u


def _record(tr, plant, k0, n, h):
    out = []
    for k in range(k0, k0 + n):
        y = plant.step(k * h, h, _inputs(tr, k, h))
        out.append(np.r_[y.lvdt_s, y.uplink_x, y.uplink_y, y.downlink_x, y.downlink_y, y.downlink_az,
                         y.downlink_el, y.q_IF2PF, y.platform_r, y.platform_w, y.fsm_angle, y.gimbal_angle])
    return np.array(out)


@pytest.fixture()
def tr(core):
    return core.transceiver


def test_restored_state_replays_bit_for_bit(tr):
    p = tr.PlantParams()
    p.seed = 99
    plant = tr.Plant(p)
    h = 1e-3
    plant.initialize(0.0, _inputs(tr, 0, h))
    _record(tr, plant, 0, 200, h)
    saved = plant.save_state()
    first = _record(tr, plant, 200, 300, h)
    plant.restore_state(saved)
    again = _record(tr, plant, 200, 300, h)
    np.testing.assert_array_equal(first, again)
    # ... and in a second instance, interleaved with the first
    other = tr.Plant(p)
    other.initialize(0.0, tr.PlantInputs())
    other.restore_state(saved)
    plant.restore_state(saved)
    a = []
    b = []
    for k in range(200, 260):
        a.append(_record(tr, plant, k, 1, h))
        b.append(_record(tr, other, k, 1, h))
    np.testing.assert_array_equal(np.array(a), np.array(b))
    np.testing.assert_array_equal(np.array(a)[:, 0], first[:60])


def test_same_seed_same_trajectory(tr):
    p = tr.PlantParams()
    p.seed = 5
    runs = []
    for _ in range(2):
        plant = tr.Plant(p)
        plant.initialize(0.0, _inputs(tr, 0, 1e-3))
        runs.append(_record(tr, plant, 0, 300, 1e-3))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_bad_state_bytes_are_rejected(tr):
    plant = tr.Plant()
    plant.initialize(0.0, tr.PlantInputs())
    saved = plant.save_state()
    with pytest.raises(ValueError, match="bytes do not hold a TransceiverPlant state"):
        plant.restore_state(saved[:-1])
    with pytest.raises(ValueError, match="PYSIMTP1"):
        plant.restore_state(b"X" + saved[1:])
    nan_state = bytearray(saved)
    nan_state[16:24] = np.array([np.nan]).tobytes()
    with pytest.raises(ValueError, match="non-finite"):
        plant.restore_state(bytes(nan_state))

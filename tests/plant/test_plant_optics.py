"""Optics (paper section 2.2, eqs. 6-19) on the plant's states.

K_OS = 125000 px/rad. Pitch about x moves the uplink spot in y and yaw about z moves it in x (the paper's
summary). The downlink spot lives in the platform's optics and moves only with the FSM; the platform carries the
downlink beam inertially. An FSM turn about pin 1 (normal to the plane of incidence) turns the beam by exactly
twice the angle; about pin 2 (in the plane of incidence) a plane mirror at 22.5 deg incidence turns it by
2 cos(22.5 deg) = 1.848 times the angle, which the paper rounds to "a sensitivity of 2".
"""
from __future__ import annotations

import numpy as np
import pytest

K_OS = 1 / 8e-6


@pytest.fixture(scope="module")
def plant(core):
    p = core.transceiver.PlantParams()
    p.lvdt_noise_density = 0.0
    return core.transceiver.Plant(p)


def _quat(axis, angle):
    """Passive quaternion [x y z w] of a frame turned by +angle about axis."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.r_[np.sin(angle / 2) * axis, np.cos(angle / 2)]


def _state(plant, platform_q=None, fsm=(0.0, 0.0), gimbals=(0.0, 0.0)):
    m = plant.model()
    b = {x["name"]: x for x in m.bodies()}
    q = m.neutral()
    if platform_q is not None:
        q[b["platform"]["q_index"] + 3:b["platform"]["q_index"] + 7] = platform_q
    q[b["fsm"]["q_index"]:b["fsm"]["q_index"] + 2] = fsm
    q[b["inner_gimbal"]["q_index"]] = gimbals[0]
    q[b["outer_gimbal"]["q_index"]] = gimbals[1]
    return q, np.zeros(m.nv)


def test_identity_puts_the_spots_at_64_and_90(plant):
    y = plant.outputs_of(*_state(plant))
    assert (y.uplink_x, y.uplink_y, y.downlink_x, y.downlink_y) == (64.0, 64.0, 90.0, 90.0)
    assert plant.optics()["incidence_angle"] == pytest.approx(np.radians(22.5), abs=1e-15)


@pytest.mark.parametrize("angle", [1e-6, -3e-5, 2e-4])
def test_platform_pitch_moves_uplink_y(plant, angle):
    y = plant.outputs_of(*_state(plant, platform_q=_quat([1, 0, 0], angle)))
    # Exact for a rotation about x: the source appears at elevation -angle in PF (eqs. 6, 10, 7).
    assert y.uplink_y - 64.0 == pytest.approx(K_OS * angle, rel=1e-9)
    assert y.uplink_x == pytest.approx(64.0, abs=1e-9)
    assert (y.downlink_x, y.downlink_y) == pytest.approx((90.0, 90.0), abs=1e-9)
    # The downlink beam leaves along the boresight, which is now at elevation +angle.
    assert y.downlink_el == pytest.approx(angle, rel=1e-9)
    assert y.downlink_az == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("angle", [1e-6, -3e-5, 2e-4])
def test_platform_yaw_moves_uplink_x(plant, angle):
    y = plant.outputs_of(*_state(plant, platform_q=_quat([0, 0, 1], angle)))
    assert y.uplink_x - 64.0 == pytest.approx(-K_OS * angle, rel=1e-9)  # eq. 25's minus sign
    assert y.uplink_y == pytest.approx(64.0, abs=1e-9)
    assert (y.downlink_x, y.downlink_y) == pytest.approx((90.0, 90.0), abs=1e-9)
    assert y.downlink_az == pytest.approx(-angle, rel=1e-9)  # az = atan2(x, y) is positive towards +x


def test_gimbal_azimuth_acts_like_platform_yaw(plant):
    a = 2e-5
    y1 = plant.outputs_of(*_state(plant, gimbals=(a, 0.0)))
    y2 = plant.outputs_of(*_state(plant, platform_q=_quat([0, 0, 1], a)))
    assert (y1.uplink_x, y1.uplink_y) == pytest.approx((y2.uplink_x, y2.uplink_y), abs=1e-9)


@pytest.mark.parametrize("angle", [1e-6, -2e-5])
def test_fsm_pin1_turns_the_downlink_by_twice_the_angle(plant, angle):
    y = plant.outputs_of(*_state(plant, fsm=(angle, 0.0)))
    assert y.downlink_x - 90.0 == pytest.approx(2 * K_OS * angle, rel=1e-9)
    assert y.downlink_y == pytest.approx(90.0, abs=1e-9)
    assert y.downlink_az == pytest.approx(-2 * angle, rel=1e-9)
    assert y.downlink_el == pytest.approx(0.0, abs=1e-15)
    assert (y.uplink_x, y.uplink_y) == (64.0, 64.0)  # the FSM does not touch the receive path


@pytest.mark.parametrize("angle", [1e-7, -2e-7])
def test_fsm_pin2_turns_the_downlink_out_of_plane(plant, angle):
    y = plant.outputs_of(*_state(plant, fsm=(0.0, angle)))
    gain = 2 * np.cos(np.radians(22.5))
    # First order in the angle: the second-order remainder is ~angle^2, i.e. < 1e-6 relative here.
    assert abs(y.downlink_el) == pytest.approx(gain * abs(angle), rel=1e-6)
    assert abs(y.downlink_y - 90.0) == pytest.approx(gain * K_OS * abs(angle), rel=1e-6)
    assert y.downlink_x == pytest.approx(90.0, abs=1e-6)
    # Focal plane and sky move consistently: y rises as the beam goes down, as for the uplink (eq. 18).
    assert np.sign(y.downlink_y - 90.0) == -np.sign(y.downlink_el)


def test_fsm_normal_matches_the_tree_kinematics(core, plant):
    """eqs. 11-13 from the joint angles equal the FSM body's orientation in the multibody tree."""
    mb = core.multibody
    m = plant.model()
    n0 = plant.optics()["fsm_normal_PF"]
    rng = np.random.default_rng(5)
    for _ in range(5):
        th = rng.uniform(-0.3, 0.3, 2)
        q, v = _state(plant, fsm=th, platform_q=_quat(rng.standard_normal(3), 0.1))
        R, _r, _v = mb.kinematics(m, q, v)
        R_pf_fsm = R[m.body_index("platform")].T @ R[m.body_index("fsm")]
        np.testing.assert_allclose(plant.fsm_normal(*th), R_pf_fsm @ n0, atol=1e-14)


def test_fold_mirror_offset_for_a_shared_sky_direction(core, plant):
    """A downlink sent back along the uplink's line of sight lands fold_offset = 26 px from the uplink spot
    (the fold mirror's purpose, eq. 18), for any platform attitude and FSM angles."""
    rng = np.random.default_rng(6)
    for _ in range(5):
        q_IF2PF = _quat(rng.standard_normal(3), rng.uniform(0, 5e-4))
        th = rng.uniform(-5e-5, 5e-5, 2)
        d = plant.downlink(th[0], th[1], q_IF2PF)
        up = plant.uplink_position(q_IF2PF, d["direction_IF"])
        np.testing.assert_allclose(d["position"] - up, [26.0, 26.0], atol=1e-9)


def test_uplink_direction_parameter(core):
    """A source off the boresight by a small angle appears off centre by K_OS times it."""
    tr = core.transceiver
    p = tr.PlantParams()
    a = 3e-5
    p.uplink_direction_IF = np.array([np.sin(a), np.cos(a), 0.0])
    plant = tr.Plant(p)
    y = plant.initialize(0.0, tr.PlantInputs())
    assert y.uplink_x - 64.0 == pytest.approx(-K_OS * a, rel=1e-9)
    assert y.uplink_y == 64.0

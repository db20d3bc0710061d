"""The Plant API the FMU wraps: lifecycle, outputs at the reference, error messages, saved state."""
from __future__ import annotations

import re

import numpy as np
import pytest


@pytest.fixture()
def tr(core):
    return core.transceiver


def _inputs(tr, **kw):
    u = tr.PlantInputs()
    for k, v in kw.items():
        setattr(u, k, v)
    return u


def test_reference_outputs(tr):
    """Identity attitudes, plant at rest: spots at (64, 64) and (90, 90) (docs/interfaces.md), zero pose and sensors."""
    plant = tr.Plant()
    y = plant.initialize(0.0, tr.PlantInputs())
    assert (y.uplink_x, y.uplink_y) == (64.0, 64.0)
    assert (y.downlink_x, y.downlink_y) == (90.0, 90.0)
    assert (y.downlink_az, y.downlink_el) == (0.0, 0.0)
    np.testing.assert_array_equal(y.lvdt_s, np.zeros(6))
    np.testing.assert_array_equal(y.q_IF2PF, [0, 0, 0, 1])
    np.testing.assert_array_equal(y.platform_q, [0, 0, 0, 1])


def test_rest_stays_at_rest(tr):
    """No inputs and no base motion: the reference configuration is an equilibrium (springs unloaded)."""
    p = tr.PlantParams()
    p.lvdt_noise_density = 0.0
    plant = tr.Plant(p)
    plant.initialize(0.0, tr.PlantInputs())
    for k in range(20):
        y = plant.step(k * 1e-3, 1e-3, tr.PlantInputs())
    np.testing.assert_array_equal(y.platform_r, np.zeros(3))
    assert (y.uplink_x, y.uplink_y, y.downlink_x, y.downlink_y) == (64.0, 64.0, 90.0, 90.0)


def test_bad_inputs_are_errors(tr):
    plant = tr.Plant()
    plant.initialize(0.0, tr.PlantInputs())
    with pytest.raises(RuntimeError, match=r"voicecoil\.f\[3\] = nan"):
        plant.step(0.0, 1e-3, _inputs(tr, voicecoil_f=np.array([0, 0, np.nan, 0, 0, 0.0])))
    with pytest.raises(RuntimeError, match=r"basebody\.w\[2\] = inf"):
        plant.step(0.0, 1e-3, _inputs(tr, w_BB_BB=np.array([0, np.inf, 0.0])))
    with pytest.raises(RuntimeError, match=r"basebody\.q .* norm 1\.0001.*unit quaternion"):
        plant.step(0.0, 1e-3, _inputs(tr, q_IF2BB=np.array([0, 0, 0, 1.0001])))
    with pytest.raises(RuntimeError, match=r"h = -0\.001"):
        plant.step(0.0, -1e-3, tr.PlantInputs())
    # A nearly-unit quaternion is accepted and normalised.
    y = plant.step(0.0, 1e-3, _inputs(tr, q_IF2BB=np.array([0, 0, 0, 1 + 5e-7])))
    assert abs(np.linalg.norm(y.q_IF2PF) - 1.0) < 1e-15


def test_step_before_initialize_is_an_error(tr):
    with pytest.raises(RuntimeError, match="not initialised"):
        tr.Plant().step(0.0, 1e-3, tr.PlantInputs())


def _description_with(tr, old, new):
    text = tr.builtin_description()
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    "old, new, pattern",
    [
        ("  mass = 6.0\n", "  mass = -6.0\n", r"mass' value '-6\.0': expected a positive mass"),
        ("  inertia = 0.106 0.060 0.083\n", "  inertia = 0.106 -0.060 0.083\n", r"positive definite inertia"),
        ("  inertia = 0.106 0.060 0.083\n", "  inertia = 0.106 0.01 0.083\n", r"triangle inequality"),
        ("  pin = 1 0 0\n", "  pin = 1 0 zero\n", r"key 'pin' value 'zero': expected a finite number"),
        ("  bodytojoint = 0 0.03 0\n", "  bodytojoint = 0 0.03\n", r"key 'bodytojoint' value '0 0\.03': expected 3 numbers"),
        ("  prescribed = 1\n", "  prescribed = 1\n  colour = red\n", r"unknown key 'colour'"),
        ("joint = ujoint", "joint = hinge", r"key 'joint' value 'hinge': expected pin, ujoint or free"),
        ("inb = outer_gimbal  joint = free", "inb = platform  joint = free", r"key 'inb' value 'platform': no such body before"),
    ],
)
def test_bad_description_names_file_line_key_value(tr, tmp_path, old, new, pattern):
    path = tmp_path / "bad.sys"
    text = _description_with(tr, old, new)
    path.write_text(text)
    p = tr.PlantParams()
    p.description_file = str(path)
    with pytest.raises(ValueError) as err:
        tr.Plant(p)
    msg = str(err.value)
    m = re.match(rf"{re.escape(str(path))}:(\d+): ", msg)
    assert m, msg
    # The line named is the offending one (or its block's first line for block-level checks).
    line = text.splitlines()[int(m.group(1)) - 1]
    changed = new.strip().splitlines()[-1].strip()
    assert changed.split("=")[0].strip() in line or line.startswith("body"), (line, msg)
    assert re.search(pattern, msg), msg


def test_missing_file_is_an_error(tr, tmp_path):
    p = tr.PlantParams()
    p.description_file = str(tmp_path / "none.sys")
    with pytest.raises(ValueError, match=r"none\.sys:0: cannot open"):
        tr.Plant(p)


@pytest.mark.parametrize(
    "field, value, pattern",
    [
        ("lvdt_noise_density", -1e-9, r"lvdt\.noise_density = -1e-09"),
        ("uplink_direction_IF", np.array([0, 2.0, 0]), r"uplink\.direction .*unit vector"),
        ("rtol", 0.0, r"rtol = 0"),
        ("atol", -1.0, r"atol = -1"),
    ],
)
def test_bad_parameters_are_errors(tr, field, value, pattern):
    p = tr.PlantParams()
    setattr(p, field, value)
    with pytest.raises(ValueError, match=pattern):
        tr.Plant(p)


@pytest.mark.parametrize(
    "field, index, check",
    [
        ("gimbal_tau", 0, lambda y: y.gimbal_rate[0] > 0 and abs(y.gimbal_rate[1]) < 1e-3 * y.gimbal_rate[0]),
        ("gimbal_tau", 1, lambda y: y.gimbal_rate[1] > 0 and abs(y.gimbal_rate[0]) < 1e-3 * y.gimbal_rate[1]),
        ("fsm_tau", 0, lambda y: y.fsm_rate[0] > 0 and abs(y.fsm_rate[1]) < 1e-3 * y.fsm_rate[0]),
        ("fsm_tau", 1, lambda y: y.fsm_rate[1] > 0 and abs(y.fsm_rate[0]) < 1e-3 * y.fsm_rate[1]),
    ],
)
def test_inputs_drive_their_own_joints(tr, field, index, check):
    """A positive joint torque accelerates its joint positively, and mostly only that joint."""
    p = tr.PlantParams()
    p.lvdt_noise_density = 0.0
    plant = tr.Plant(p)
    plant.initialize(0.0, tr.PlantInputs())
    value = np.zeros(2)
    value[index] = 1e-6
    y = plant.step(0.0, 1e-3, _inputs(tr, **{field: value}))
    assert check(y), (y.gimbal_rate, y.fsm_rate)


@pytest.mark.parametrize("k", range(6))
def test_voice_coil_k_pushes_along_its_line(tr, k):
    """Coil k's force moves the platform along u_k: its own LVDT reading grows the most (collocation)."""
    p = tr.PlantParams()
    p.lvdt_noise_density = 0.0
    plant = tr.Plant(p)
    plant.initialize(0.0, tr.PlantInputs())
    f = np.zeros(6)
    f[k] = 1e-3
    for j in range(10):
        y = plant.step(j * 1e-3, 1e-3, _inputs(tr, voicecoil_f=f))
    assert y.lvdt_s[k] > 0
    assert np.argmax(y.lvdt_s) == k


def test_inertial_platform_attitude_composes_the_tree(core, tr):
    """q_IF2PF (base attitude, gimbal angles, q_OGF2PF composed) equals the tree's platform orientation."""
    mb = core.multibody
    plant = tr.Plant()
    m = plant.model()
    rng = np.random.default_rng(21)
    for _ in range(5):
        q = m.neutral()
        for b in m.bodies()[1:]:
            if b["joint"] in ("pin", "ujoint"):
                q[b["q_index"]:b["q_index"] + b["nq"]] = rng.uniform(-1, 1, b["nq"])
            else:
                quat = rng.standard_normal(4)
                q[b["q_index"] + 3:b["q_index"] + 7] = quat / np.linalg.norm(quat)
        qb = rng.standard_normal(4)
        qb /= np.linalg.norm(qb)
        y = plant.outputs_of(q, np.zeros(m.nv), qb)
        R = mb.kinematics(m, q, np.zeros(m.nv), qb)[0][m.body_index("platform")]
        x, yy, z, w = y.q_IF2PF
        e = np.array([x, yy, z])
        C = (w * w - e @ e) * np.eye(3) + 2 * np.outer(e, e) - 2 * w * np.array([[0, -z, yy], [z, 0, -x], [-yy, x, 0]])
        np.testing.assert_allclose(C, R.T, atol=1e-14)

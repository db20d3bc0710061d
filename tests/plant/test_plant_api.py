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
    """Identity attitudes, plant at rest: spots at (64, 64) and (90, 90) (ICD), zero pose and sensors."""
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

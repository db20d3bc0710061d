"""The controllers on the plant library's own linearisation (pysim._core.transceiver.linearize): design
model parameters against the plant, and every loop's margins with all the others closed."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pysim.control import ControlConfig, FlightSoftware, design_controllers, step_rate_system
from pysim.control.analysis import core_linearization, fast_closed_loop, full_plant_loops, plant_model_from_core

H = 1e-3
SPF = 10


@pytest.fixture(scope="module")
def core():
    try:
        lin = core_linearization()
    except ImportError as exc:
        pytest.skip(f"needs the plant library in pysim._core: {exc}")
    from pysim import _core

    plant = _core.transceiver.Plant(_core.transceiver.PlantParams())
    return lin, np.asarray(plant.K_pose()), np.asarray(plant.K_vcf())


class _NoProcessing:
    def layout(self, mode, uplink_ref, downlink_ref):
        return np.full(64, -1, np.int32), np.full(64, -1, np.int32)

    def process(self, frame):  # pragma: no cover - never called
        raise AssertionError


def test_design_model_defaults_match_the_plant(core):
    """The defaults of PlantModelConfig are the plant's: exact optics, paper inertias and stiffnesses
    within 0.2 % (the free joint's coupling), gimbal and FSM inertias within 0.1 %."""
    lin, _, K_vcf = core
    got = plant_model_from_core(lin=lin, K_vcf=K_vcf)
    want = ControlConfig().plant
    assert got.optical_gain == pytest.approx(want.optical_gain, rel=1e-9)
    np.testing.assert_allclose(got.fsm_px_per_rad, want.fsm_px_per_rad, rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(got.platform_inertia, want.platform_inertia, rtol=2e-3)
    np.testing.assert_allclose(got.umbilical_rot_stiffness, want.umbilical_rot_stiffness, rtol=2e-3)
    np.testing.assert_allclose(got.gimbal_inertia, want.gimbal_inertia, rtol=1e-3)
    np.testing.assert_allclose(got.fsm_inertia, want.fsm_inertia, rtol=1e-3)
    np.testing.assert_allclose(got.fsm_stiffness, want.fsm_stiffness, rtol=1e-3)
    np.testing.assert_allclose(got.fsm_damping, want.fsm_damping, rtol=1e-3)
    np.testing.assert_allclose(got.umbilical_trans_stiffness, want.umbilical_trans_stiffness, rtol=1e-2)
    assert got.platform_mass == pytest.approx(want.platform_mass, rel=1e-2)


@pytest.fixture(scope="module")
def loops(core):
    lin, K_pose, K_vcf = core
    fsw = FlightSoftware(ControlConfig(), K_pose, K_vcf, H, SPF, _NoProcessing())
    return {lp.name: lp for lp in full_plant_loops(fsw.designs, fsw.step_rate, lin)}


NAMES = [f"full plant: voicecoil {i}" for i in range(1, 7)] + ["full plant: gimbal torque 1",
                                                                "full plant: gimbal torque 2",
                                                                "full plant: uplink pitch", "full plant: uplink yaw",
                                                                "full plant: downlink fsm 1",
                                                                "full plant: downlink fsm 2"]


@pytest.mark.parametrize("name", NAMES)
def test_margins_on_the_full_linearised_plant(loops, name):
    """Loop at a time, everything else closed: >= 6 dB (both ways) and >= 30 deg, and the whole
    system stable."""
    loop = loops[name]
    m = loop.margins(n=4000)
    assert m.gain_margin_db >= 6.0 and m.lower_gain_margin_db >= 6.0, m
    assert m.phase_margin_deg >= 30.0, m
    assert np.max(np.abs(loop.closed_loop_poles())) < 1.0


@pytest.mark.parametrize("name", ["full plant: uplink pitch", "full plant: uplink yaw",
                                  "full plant: downlink fsm 1", "full plant: downlink fsm 2",
                                  "full plant: gimbal torque 1", "full plant: gimbal torque 2"])
def test_crossovers_on_the_full_plant(loops, name):
    """The 3 Hz crossovers survive the coupling (gimbal reaction, FSM on the platform) within 10 %."""
    m = loops[name].margins(n=4000)
    assert len(m.crossover_hz) == 1
    assert m.crossover_hz[0] == pytest.approx(3.0, rel=0.10)


def test_full_plant_check_can_fail(core):
    """A wrong FSM sensitivity sign (the optics' eq. 18 convention) makes the downlink loop unstable."""
    import dataclasses

    lin, K_pose, K_vcf = core
    cfg = ControlConfig()
    g = list(cfg.plant.fsm_px_per_rad)
    g[3] = -g[3]
    bad = dataclasses.replace(cfg, plant=dataclasses.replace(cfg.plant, fsm_px_per_rad=tuple(g)))
    fsw = FlightSoftware(bad, K_pose, K_vcf, H, SPF, _NoProcessing())
    loop = {lp.name: lp for lp in full_plant_loops(fsw.designs, fsw.step_rate, lin)}["full plant: downlink fsm 2"]
    assert not loop.is_stable()
    assert math.isfinite(loop.margins().phase_margin_deg)


def test_step_rate_margins_come_from_the_system_that_flies(core):
    """The full-plant step-rate loops are built from the flight software's own ``step_rate`` object: the
    closed fast loop has exactly the poles of the ZOH plant closed with that system's (A, B, C, D), written
    out here independently, and a system built by ``step_rate_system`` from the same designs and matrices
    gives the same loops bit for bit."""
    from scipy import signal

    lin, K_pose, K_vcf = core
    fsw = FlightSoftware(ControlConfig(), K_pose, K_vcf, H, SPF, _NoProcessing())
    sys = fsw.step_rate
    Af, _, _, _ = fast_closed_loop(sys, lin)
    A, B, C = lin["A"], lin["B"], lin["C"]
    Phi, Gam, _, _, _ = signal.cont2discrete((A, B, C, np.zeros((C.shape[0], B.shape[1]))), H, method="zoh")
    on, inn = lin["output_names"], lin["input_names"]
    Sel = C[[on.index(n) for n in sys.input_names[:10]]]
    P = np.zeros((B.shape[1], 8))
    P[[inn.index(n) for n in sys.output_names], np.arange(8)] = 1.0
    # x_p' = Phi x_p + Gam P (C_c x_c + D_c Sel x_p), x_c' = A_c x_c + B_c Sel x_p (references zero).
    top = np.hstack([Phi + Gam @ P @ sys.D[:, :10] @ Sel, Gam @ P @ sys.C])
    bottom = np.hstack([sys.B[:, :10] @ Sel, sys.A])
    want = np.sort_complex(np.linalg.eigvals(np.vstack([top, bottom])))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(Af)), want, rtol=1e-9, atol=1e-12)
    again = step_rate_system(design_controllers(ControlConfig(), H, SPF), K_pose, K_vcf)
    a = {lp.name: lp for lp in full_plant_loops(fsw.designs, sys, lin)}
    b = {lp.name: lp for lp in full_plant_loops(fsw.designs, again, lin)}
    for name in ("full plant: voicecoil 1", "full plant: gimbal torque 2"):
        np.testing.assert_array_equal(a[name].plant[0], b[name].plant[0])
        np.testing.assert_array_equal(a[name].closed_loop_poles(), b[name].closed_loop_poles())

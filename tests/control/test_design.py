"""Loop designs: margins on the sampled-data loops, crossovers, the local damping, the spiral filters
(eqs 24-25 inverted) and the lifted frame-rate model against a brute-force simulation."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pysim.control import ControlConfig
from pysim.control.analysis import (
    design_loops,
    downlink_loop,
    eq24_25_response,
    local_loops,
    platform_axis_fast,
    uplink_command_path,
)
from pysim.control.design import design_controllers, downlink_controller, lift_to_frame, uplink_plant_continuous

H = 1e-3
SPF = 10
GM_MIN_DB = 6.0
PM_MIN_DEG = 30.0


@pytest.fixture(scope="module")
def designs():
    return design_controllers(ControlConfig(), H, SPF)


def _loops(designs):
    return {lp.name: lp for lp in design_loops(designs)}


@pytest.mark.parametrize("name", ["local x", "local y", "local z", "local theta_x", "local theta_y",
                                  "local theta_z", "gimbal 1", "gimbal 2", "uplink pitch", "uplink yaw",
                                  "downlink fsm 1", "downlink fsm 2"])
def test_margins_and_stability(designs, name):
    loop = _loops(designs)[name]
    m = loop.margins(n=6000)
    assert m.gain_margin_db >= GM_MIN_DB, m
    assert m.lower_gain_margin_db >= GM_MIN_DB, m
    assert m.phase_margin_deg >= PM_MIN_DEG, m
    poles = loop.closed_loop_poles()
    assert np.max(np.abs(poles)) < 1.0 - 1e-9, f"{name}: unstable closed loop, max |z| = {np.max(np.abs(poles))}"


def test_margins_detect_an_unstable_gain(designs):
    """The checks can fail: the uplink loop with 6 dB beyond its gain margin is unstable."""
    loop = _loops(designs)["uplink pitch"]
    gm = loop.margins().gain_margin_db
    ctrl = loop.controllers[0]
    from pysim.control import DiscreteFilter

    hot = DiscreteFilter.cascade([DiscreteFilter([], [], 10 ** ((gm + 6.0) / 20), ctrl.dt), ctrl])
    bad = dataclasses.replace(loop, controllers=[hot])
    assert not bad.is_stable()


@pytest.mark.parametrize("name,f_c", [("gimbal 1", 3.0), ("gimbal 2", 3.0), ("uplink pitch", 3.0),
                                      ("uplink yaw", 3.0), ("downlink fsm 1", 3.0), ("downlink fsm 2", 3.0)])
def test_crossover_frequencies(designs, name, f_c):
    """Paper sec. 3.3: 3 Hz open-loop bandwidth; the discrete loop's single crossover is within 5 %
    (the design sets it on the continuous model with the frame delay as exp(-s tau))."""
    m = _loops(designs)[name].margins(n=6000)
    assert len(m.crossover_hz) == 1
    assert m.crossover_hz[0] == pytest.approx(f_c, rel=0.05)


def test_uplink_closed_loop_bandwidth(designs):
    """Paper sec. 4: the uplink loop's closed-loop bandwidth is about 5 Hz (from a 3 Hz crossover)."""
    loop = _loops(designs)["uplink pitch"]
    f = np.linspace(0.5, 30.0, 3000)
    L = loop.open_loop(f)
    T = np.abs(L / (1 + L))
    f3 = f[np.nonzero(T < 1 / math.sqrt(2))[0][0]]
    assert 4.0 < f3 < 7.0


def test_uplink_extra_gain_near_0p04_hz(designs):
    """The lag-lead adds gain around 0.04 Hz (paper sec. 3.3): the compensator's own discrete response there
    is above the same design without the boost (boost_ratio = 1) by the lag-lead's gain relative to its gain
    at the crossover (where the design normalises), at least 15 dB at 0.04 Hz, and the loop then rejects
    the basebody disturbance band (0.01-0.03 Hz) by more than 60 dB."""
    cfg = ControlConfig()
    uc = cfg.uplink
    plain = design_controllers(dataclasses.replace(cfg, uplink=dataclasses.replace(uc, boost_ratio=1.0)), H, SPF)
    f = np.array([0.01, 0.02, 0.03, 0.04])
    w_b = 2 * np.pi * uc.boost_zero_hz

    def lag_lead(f_hz):
        s = 2j * np.pi * f_hz
        return np.abs((s + w_b) / (s + w_b / uc.boost_ratio))

    for i in range(2):
        ctrl, ref = designs.uplink[i], plain.uplink[i]
        # Tustin prewarped at the crossover: the discrete response at f is the design's at the warped f.
        f_w = uc.crossover_hz / np.tan(np.pi * uc.crossover_hz * ctrl.dt) * np.tan(np.pi * f * ctrl.dt)
        predicted = lag_lead(f_w) / lag_lead(np.array(uc.crossover_hz))
        gain = np.abs(ctrl.freqresp_d(f) / ref.freqresp_d(f))
        np.testing.assert_allclose(gain, predicted, rtol=1e-6)
        assert 20 * np.log10(gain[-1]) > 15.0
    loop = _loops(designs)["uplink pitch"]
    S = np.abs(1 / (1 + loop.open_loop(f)))
    assert np.all(20 * np.log10(S[:3]) < -60.0)


def test_discrete_loops_follow_continuous_design_below_crossover(designs):
    """Discretisation and lifting keep the loop the continuous design intended: within 5 % in magnitude
    and 5 deg in phase up to the crossover (beyond it the frame hold departs from exp(-s tau))."""
    for loop in [lp for lp in design_loops(designs) if lp.name.startswith(("uplink", "downlink"))]:
        f = np.logspace(-3, math.log10(3.0), 200)
        Ld = loop.open_loop(f)
        Lc = loop.continuous(f)
        np.testing.assert_allclose(np.abs(Ld / Lc), 1.0, atol=0.05, err_msg=loop.name)
        assert np.max(np.abs(np.degrees(np.angle(Ld / Lc)))) < 5.0, loop.name


def test_local_damping_collapses_the_umbilical_resonance():
    """Paper sec. 3.3: without damping the umbilical mode is undamped (~0.009 Hz); with the electronic
    damping c = 0.1 N m s/rad every closed-loop pole of a rotational axis is well damped (zeta >= 0.7)."""
    cfg = ControlConfig()
    d = design_controllers(cfg, H, SPF)
    for loop in local_loops(d)[3:]:
        poles = loop.closed_loop_poles().astype(complex)
        poles = poles[np.abs(poles) > 1e-9]  # padding states of first-order sections sit at z = 0
        s = np.log(poles) / H  # continuous equivalents
        slow = s[np.abs(s) < 2 * np.pi * 1.0]  # the platform modes, not the 10 Hz filter pole
        zeta = -slow.real / np.abs(slow)
        assert slow.size >= 2
        assert np.min(zeta) >= 0.7, (loop.name, slow, zeta)
    no_damp = dataclasses.replace(cfg, local=dataclasses.replace(cfg.local, damping_rotation=(0.0, 0.0, 0.0)))
    d0 = design_controllers(no_damp, H, SPF)
    poles = local_loops(d0)[3].closed_loop_poles()
    assert np.max(np.abs(poles)) == pytest.approx(1.0, abs=1e-9)  # undamped oscillator on the unit circle


def test_lifted_model_matches_brute_force_simulation():
    """lift_to_frame against stepping the fast model and averaging each frame's outputs."""
    cfg = ControlConfig()
    d = design_controllers(cfg, H, SPF)
    pm = cfg.plant
    for latency in (0, 1, 4):
        Af, Bf, Hf = platform_axis_fast(pm.platform_inertia[0], pm.umbilical_rot_stiffness[0], d.local[3], H,
                                         pm.optical_gain)
        A, B, C, D = lift_to_frame(Af, Bf, Hf, SPF, latency)
        rng = np.random.default_rng(latency)
        v = rng.standard_normal(40) * 1e-4
        # Brute force: v[n] decided at fast index n N, applied from n N + latency.
        n_fast = SPF * (len(v) + 1)
        u = np.zeros(n_fast)
        for n, vn in enumerate(v):
            u[n * SPF + latency:(n + 1) * SPF + latency] = vn
        x = np.zeros(Af.shape[0])
        y = np.zeros(n_fast + 1)
        for j in range(n_fast):
            x = Af @ x + Bf[:, 0] * u[j]
            y[j + 1] = (Hf @ x)[0]
        m_brute = np.array([y[n * SPF + 1:(n + 1) * SPF + 1].mean() for n in range(len(v))])
        xi = np.zeros(A.shape[0])
        m_lift = []
        for vn in v:
            xi = A @ xi + B[:, 0] * vn
            m_lift.append((C @ xi)[0])
        np.testing.assert_allclose(m_lift, m_brute, rtol=1e-9, atol=1e-12 * np.max(np.abs(m_brute)))


@pytest.mark.parametrize("axis,j,sign", [("pitch", 0, 1.0), ("yaw", 2, -1.0)])
def test_spiral_filter_inverts_eqs_24_25(designs, axis, j, sign):
    """F = inverse of eq. 24 / 25 with two poles at 10 Hz: P F = (w_s / (s + w_s))^2, so the command
    path has unit gain below 10 Hz (within 1 % below 1 Hz, and -6 dB at 10 Hz exactly)."""
    cfg = ControlConfig()
    pm, lc = cfg.plant, cfg.local
    F = designs.spiral[0 if axis == "pitch" else 1]
    k_eff = pm.umbilical_rot_stiffness[j] + lc.damping_rotation[j] * 2 * math.pi * lc.position_bandwidth_hz
    f = np.logspace(-4, 1, 200)
    P = eq24_25_response(f, pm.platform_inertia[j], lc.damping_rotation[j], k_eff, pm.optical_gain, sign)
    PF = P * F.freqresp_c(f)
    np.testing.assert_allclose(PF, 1.0 / (1 + 1j * f / 10.0) ** 2, rtol=1e-9)
    assert np.all(np.abs(np.abs(PF[f < 1.0]) - 1.0) < 0.01)
    # The paper's own eq. 24/25 (k_umb without the position gain, which adds 6 % stiffness below the
    # 0.0005 Hz corner k/c): unit gain within 1 % from 0.005 Hz to 1 Hz.
    P_paper = eq24_25_response(f, pm.platform_inertia[j], 0.1, pm.umbilical_rot_stiffness[j], 1 / 8e-6, sign)
    band = (f > 0.005) & (f < 1.0)
    assert np.all(np.abs(np.abs(P_paper * F.freqresp_c(f))[band] - 1.0) < 0.01)


@pytest.mark.parametrize("axis,j,sign", [("pitch", 0, 1.0), ("yaw", 2, -1.0)])
def test_spiral_command_path_through_sampled_plant(designs, axis, j, sign):
    """Discrete spiral filter through the lifted plant (local damping with its 10 Hz pole, frame
    integration, latency): the spot follows the command with unit gain below 1 Hz and the
    right sign on both axes (eq. 25's minus sign on yaw is undone by the filter)."""
    cfg = ControlConfig()
    pm = cfg.plant
    F = designs.spiral[0 if axis == "pitch" else 1]
    A, B, C, D = uplink_command_path(pm.platform_inertia[j], pm.umbilical_rot_stiffness[j], designs.local[3 + j],
                                     sign * pm.optical_gain, H, SPF, cfg.uplink.latency_steps)
    f = np.logspace(-4, 0, 60)
    zz = np.exp(2j * np.pi * f * designs.frame_dt)
    G = np.array([(C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B))[0, 0] for z in zz])
    GF = G * F.freqresp_d(f)
    # The 10 Hz pole of the damping acts like an inertia of -c / w_d (1.5 % of J), which eq. 24's ideal
    # c s leaves out: unit gain within 2 %, and within 0.5 % of the continuous P_local F.
    assert np.all(np.abs(np.abs(GF) - 1.0) < 0.02)
    lc = cfg.local
    P_local = sign * uplink_plant_continuous(pm.platform_inertia[j], pm.umbilical_rot_stiffness[j],
                                             lc.damping_rotation[j], lc.damping_pole_hz, lc.position_bandwidth_hz,
                                             pm.optical_gain)(f)
    np.testing.assert_allclose(np.abs(GF), np.abs(P_local * F.freqresp_c(f)), rtol=0.005)
    assert np.all(np.abs(np.angle(GF)) < np.radians(30.0))  # positive gain: phase near 0, not 180


def test_uplink_plant_model_is_eq24_at_low_and_mid_frequency():
    """The design plant (local damping with a 10 Hz pole) equals eq. 24 within 2 % up to 3 Hz."""
    cfg = ControlConfig()
    pm, lc = cfg.plant, cfg.local
    P = uplink_plant_continuous(pm.platform_inertia[0], pm.umbilical_rot_stiffness[0], lc.damping_rotation[0],
                                lc.damping_pole_hz, lc.position_bandwidth_hz, pm.optical_gain)
    f = np.logspace(-2, math.log10(3.0), 100)
    P24 = eq24_25_response(f, pm.platform_inertia[0], 0.1, pm.umbilical_rot_stiffness[0], pm.optical_gain, 1.0)
    np.testing.assert_allclose(np.abs(P(f) / P24), 1.0, atol=0.02)


@pytest.mark.parametrize("f_n", [12.0, 20.0, 35.0, 48.0, 60.0, 95.0, 150.0, 400.0])
@pytest.mark.parametrize("zeta", [0.005, 0.05])
def test_downlink_design_holds_for_stiff_fsms(f_n, zeta):
    """Any FSM stiffer than 10 Hz (paper sec. 3.3) gets a stable downlink loop with the margins."""
    cfg = ControlConfig()
    J = 1e-4
    k = J * (2 * math.pi * f_n) ** 2
    b = 2 * zeta * math.sqrt(k * J)
    ctrl = downlink_controller(J, b, k, cfg.downlink, H * SPF)
    loop = downlink_loop(J, b, k, ctrl, H, SPF, cfg.downlink.latency_steps)
    m = loop.margins(n=6000)
    assert loop.is_stable()
    assert m.gain_margin_db >= GM_MIN_DB and m.phase_margin_deg >= PM_MIN_DEG, m
    assert m.crossover_hz[0] == pytest.approx(3.0, rel=0.05)


def test_uplink_torque_has_a_null_at_the_fsm_resonance(designs):
    """The uplink compensator's notch: at the FSM's sampled resonance its gain, relative to the same design
    without it, is the notch's depth (zeros at the sampled FSM poles, poles at radius exp(-zeta_p theta)
    on the same angle, from the z-plane geometry) within 10 %, so the platform does not ring the mirror."""
    cfg = ControlConfig()
    plain_cfg = dataclasses.replace(cfg, uplink=dataclasses.replace(cfg.uplink, fsm_notch=False))
    plain = design_controllers(plain_cfg, H, SPF)
    pm = cfg.plant
    T = H * SPF
    p = np.roots([pm.fsm_inertia[0], pm.fsm_damping[0], pm.fsm_stiffness[0]])[0]
    zr = np.exp(p * T)
    theta = abs(np.angle(zr))
    zp = math.exp(-cfg.uplink.fsm_notch_damping * theta) * np.exp(1j * theta)

    def notch(f):
        z = np.exp(2j * np.pi * f * T)
        return abs((z - zr) * (z - np.conj(zr)) / ((z - zp) * (z - np.conj(zp))))

    f_a = theta / (2 * np.pi * T)
    depth = notch(f_a) / notch(3.0)  # the design re-normalises its gain at the 3 Hz crossover
    assert depth < 0.2  # at least 14 dB
    for i in range(2):
        ratio = abs(designs.uplink[i].freqresp_d(f_a) / plain.uplink[i].freqresp_d(f_a))
        assert ratio == pytest.approx(depth, rel=0.1)
        # Near crossover the notch leaves the design alone (gain re-normalised, phase within 10 deg).
        r3 = designs.uplink[i].freqresp_d(3.0) / plain.uplink[i].freqresp_d(3.0)
        assert abs(np.degrees(np.angle(r3))) < 10.0

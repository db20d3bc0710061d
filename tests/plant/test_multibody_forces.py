"""Force elements of the multibody core: conservative forces derive from the potential, point forces do work
along their lines of action, dampers dissipate; and the base attitude update over a step."""
from __future__ import annotations

import numpy as np
import pytest


def _hamilton(a, b):
    """Hamilton product of [x y z w] quaternions read actively (= composition q_A2B, q_B2C -> q_A2C)."""
    av, aw, bv, bw = a[:3], a[3], b[:3], b[3]
    return np.r_[aw * bv + bw * av + np.cross(av, bv), aw * bw - av @ bv]


def _rotvec_quat(phi):
    a = np.linalg.norm(phi)
    if a == 0:
        return np.array([0, 0, 0, 1.0])
    return np.r_[np.sin(a / 2) * phi / a, np.cos(a / 2)]


def _retract(model, q, j, eps):
    """q moved by eps along velocity coordinate j (free joints: translation in the inboard axes, rotation
    about body axis), the displacement whose virtual work the generalised force Q_j measures."""
    q = q.copy()
    for b in model.bodies():
        if not (b["v_index"] <= j < b["v_index"] + b["nv"]) or b["nv"] == 0:
            continue
        k = j - b["v_index"]
        if b["joint"] in ("pin", "ujoint"):
            q[b["q_index"] + k] += eps
        elif k < 3:
            q[b["q_index"] + k] += eps
        else:
            e = np.zeros(3)
            e[k - 3] = eps
            i = b["q_index"] + 3
            q[i:i + 4] = _hamilton(q[i:i + 4], _rotvec_quat(e))
    return q


def _generalised_force(mb, model, q, point_force):
    """Q at rest (v = 0, base at rest): M qdd from the forward dynamics with only the force elements."""
    nv = model.nv
    a = mb.forward_dynamics(model, q, np.zeros(nv), np.zeros(nv), point_force)
    return mb.mass_matrix(model, q) @ a


@pytest.mark.parametrize("which", ["chain", "transceiver"])
def test_spring_and_bushing_forces_are_minus_the_potential_gradient(mb, load_model, random_state, which):
    model = load_model(which)
    rng = np.random.default_rng(11)
    npf = len(model.point_forces())
    for _ in range(5):
        q, _ = random_state(model, rng, angle=0.5, translation=0.02)
        Q = _generalised_force(mb, model, q, np.zeros(npf))
        eps = 1e-6
        dV = np.empty(model.nv)
        for j in range(model.nv):
            Vp = mb.energy(model, _retract(model, q, j, eps), np.zeros(model.nv))[1]
            Vm = mb.energy(model, _retract(model, q, j, -eps), np.zeros(model.nv))[1]
            dV[j] = (Vp - Vm) / (2 * eps)
        # central differences: O(eps^2) truncation and ~1e-16 |V| / eps rounding, both < 1e-8 of |Q|
        np.testing.assert_allclose(Q, -dV, rtol=0, atol=1e-7 * np.max(np.abs(Q)))


def test_point_forces_work_along_their_lines_of_action(mb, load_model, random_state):
    """Q of a unit point force is the gradient of s = (x_PB - x_PA) . u (A axes): virtual work f ds."""
    model = load_model("chain")
    rng = np.random.default_rng(12)
    pfs = model.point_forces()

    def s_of(q):
        R, x, _ = mb.kinematics(model, q, np.zeros(model.nv))
        out = []
        for c in pfs:
            A, B = c["body_a"], c["body_b"]
            out.append((R[A].T @ (x[B] + R[B] @ c["location_b"] - x[A] - R[A] @ c["location_a"])) @ c["direction_a"])
        return np.array(out)

    for _ in range(5):
        q, _ = random_state(model, rng, angle=0.5, translation=0.02)
        for k in range(len(pfs)):
            f = np.zeros(len(pfs))
            f[k] = 1.0
            Q = _generalised_force(mb, model, q, f)
            eps = 1e-6
            ds = np.array([(s_of(_retract(model, q, j, eps))[k] - s_of(_retract(model, q, j, -eps))[k]) / (2 * eps)
                           for j in range(model.nv)])
            # the chain's bushing and springs also act at q: remove them
            Q0 = _generalised_force(mb, model, q, np.zeros(len(pfs)))
            np.testing.assert_allclose(Q - Q0, ds, rtol=0, atol=1e-8)


def test_dampers_dissipate(mb, load_model):
    """The chain with its dampers, inputs off, base fixed: energy never rises and falls overall."""
    model = load_model("chain")
    integ = mb.Integrator(model, rtol=1e-10, atol=1e-13)
    rng = np.random.default_rng(13)
    q = model.neutral()
    v = 0.3 * rng.standard_normal(model.nv)
    integ.set_state(0.0, q, v)
    E = [mb.energy(model, integ.q, integ.v)[2]]
    for k in range(400):
        integ.advance(k * 0.005, 0.005, np.zeros(model.nv), np.zeros(2))
        E.append(mb.energy(model, integ.q, integ.v)[2])
    E = np.array(E)
    assert np.all(np.diff(E) <= 1e-9 * E[0])
    assert E[-1] < 0.9 * E[0]


def test_base_attitude_follows_constant_angular_acceleration(mb, load_model):
    """Over a step the base turns with omega(t) = omega0 + domega t (body axes). The Magnus update agrees with
    a fine RK4 integration of dq/dt = q (x) [omega/2, 0] to its truncation, here ~1e-13."""
    model = load_model("chain")
    integ = mb.Integrator(model)
    q0 = np.array([0.1, -0.3, 0.2, 0.9])
    q0 /= np.linalg.norm(q0)
    w0 = np.array([0.3, -0.2, 0.5])
    dw = np.array([-0.4, 0.6, 0.2])
    h = 0.02
    integ.set_state(0.0, model.neutral(), np.zeros(model.nv), q0)
    integ.advance(0.0, h, np.zeros(model.nv), np.zeros(2), q0, w0, dw)

    def f(t, q):
        return 0.5 * _hamilton(q, np.r_[w0 + dw * t, 0.0])

    q = q0.copy()
    n = 2000
    dt = h / n
    for i in range(n):
        t = i * dt
        k1 = f(t, q)
        k2 = f(t + dt / 2, q + dt / 2 * k1)
        k3 = f(t + dt / 2, q + dt / 2 * k2)
        k4 = f(t + dt, q + dt * k3)
        q = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    q /= np.linalg.norm(q)
    np.testing.assert_allclose(integ.q_IF2BB, q, atol=1e-12)
    # without the Magnus correction term the error would be |h^3/12 w0 x dw| / 2 ~ 1e-7: the test can fail
    assert np.linalg.norm(np.cross(w0, dw)) * h**3 / 24 > 1e-7


@pytest.mark.parametrize("which", ["chain", "transceiver"])
def test_external_forces_are_an_argument_of_aba_and_rnea(mb, load_model, random_state, which):
    """forward_dynamics = aba with the force elements passed as fext (and the joint springs as joint forces),
    bit for bit; rnea with the same fext inverts it; no fext is the same as zero forces."""
    model = load_model(which)
    rng = np.random.default_rng(5)
    n, npf = len(model.bodies()), len(model.point_forces())
    for _ in range(3):
        q, v = random_state(model, rng, angle=0.3, translation=0.01)
        tau = rng.normal(size=model.nv) * 1e-3
        pf = rng.normal(size=npf) * 1e-2
        fext, tau_passive, _ = mb.external_forces(model, q, v, pf)
        a = mb.forward_dynamics(model, q, v, tau, pf)
        np.testing.assert_array_equal(mb.aba(model, q, v, tau + tau_passive, fext=fext), a)
        np.testing.assert_allclose(mb.rnea(model, q, v, a, fext=fext), tau + tau_passive, rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(tau + tau_passive).max()))
        np.testing.assert_array_equal(mb.aba(model, q, v, tau, fext=np.zeros((n, 6))), mb.aba(model, q, v, tau))
        np.testing.assert_array_equal(mb.rnea(model, q, v, a, fext=np.zeros((n, 6))), mb.rnea(model, q, v, a))
    with pytest.raises(ValueError, match=r"fext: expected an array of shape"):
        mb.aba(model, q, v, tau, fext=np.zeros((n + 1, 6)))

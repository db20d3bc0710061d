"""Mass matrix and forward dynamics of pysim's multibody core against Pinocchio, at random states.

Pinocchio (PyPI ``pin``) is built from the description's exported body data (conftest.PinocchioReference).
Both evaluate the same rigid-body equations in double precision, so they must agree to rounding: 1e-9
relative (issue 2) leaves several orders of magnitude for the conditioning of the tiny FSM inertias.
"""
from __future__ import annotations

import numpy as np
import pytest

RTOL = 1e-9


def _close(actual, expected, rtol=RTOL):
    """Relative agreement, scaled by the largest entry (entries span many orders of magnitude)."""
    scale = np.max(np.abs(expected))
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=rtol * scale)


@pytest.mark.parametrize("which", ["transceiver", "chain"])
def test_mass_matrix_matches_pinocchio(mb, load_model, random_state, pinocchio_reference, which):
    model = load_model(which)
    ref = pinocchio_reference(model)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, _v = random_state(model, rng)
        M = mb.mass_matrix(model, q)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-14 * np.max(np.abs(M)))
        _close(M, ref.mass_matrix(q))


@pytest.mark.parametrize("which", ["transceiver", "chain"])
def test_forward_dynamics_matches_pinocchio(mb, load_model, random_state, pinocchio_reference, which):
    model = load_model(which)
    ref = pinocchio_reference(model)
    rng = np.random.default_rng(2)
    for _ in range(20):
        q, v = random_state(model, rng)
        tau = rng.standard_normal(model.nv)
        qb = rng.standard_normal(4)
        qb /= np.linalg.norm(qb)
        w = 0.3 * rng.standard_normal(3)
        dw = 0.5 * rng.standard_normal(3)
        a = mb.aba(model, q, v, tau, qb, w, dw)
        _close(a, ref.forward_dynamics(q, v, tau, qb, w, dw))


def test_rnea_inverts_aba(mb, load_model, random_state):
    """RNEA(q, v, ABA(q, v, tau)) = tau, and CRBA columns are RNEA differences (Pinocchio's own checks)."""
    model = load_model("chain")
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v = random_state(model, rng)
        tau = rng.standard_normal(model.nv)
        base = dict(q_IF2BB=np.array([0.1, -0.2, 0.3, 0.9]) / np.linalg.norm([0.1, -0.2, 0.3, 0.9]),
                    omega_BB_BB=np.array([0.1, 0.2, -0.1]), domega_BB_BB=np.array([0.3, -0.1, 0.2]))
        a = mb.aba(model, q, v, tau, **base)
        _close(mb.rnea(model, q, v, a, **base), tau)
        M = mb.mass_matrix(model, q)
        b0 = mb.rnea(model, q, v, np.zeros(model.nv), **base)
        for j in range(model.nv):
            e = np.zeros(model.nv)
            e[j] = 1.0
            _close(mb.rnea(model, q, v, e, **base) - b0, M[:, j], rtol=1e-9)

"""Quaternion conventions and kinematics of pysim.environment._rotation (docs/interfaces.md conventions)."""

import numpy as np

from pysim.environment import _rotation as rot


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def test_small_rotation_is_passive():
    # Frame B turned by +theta about z: a vector along x of A has a -theta y-component in B.
    theta = np.array([0.0, 0.0, 1e-3])
    c = rot.dcm_from_quat(rot.quat_from_rotvec(theta))
    np.testing.assert_allclose(c @ np.array([1.0, 0, 0]), [1.0, -1e-3, 0.0], atol=1e-6)
    np.testing.assert_allclose(rot.quat_from_rotvec(np.zeros(3)), [0, 0, 0, 1])


def test_composition_and_round_trip():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(50, 3))
    b = rng.normal(size=(50, 3)) * 0.3
    qa, qb = rot.quat_from_rotvec(a), rot.quat_from_rotvec(b)
    np.testing.assert_allclose(rot.dcm_from_quat(rot.quat_multiply(qa, qb)),
                               rot.dcm_from_quat(qa) @ rot.dcm_from_quat(qb), atol=1e-13)
    # Principal branch: angles below pi come back unchanged.
    small = b[np.linalg.norm(b, axis=1) < np.pi]
    np.testing.assert_allclose(rot.rotvec_from_quat(rot.quat_from_rotvec(small)), small, atol=1e-12)
    np.testing.assert_allclose(rot.rotvec_from_quat(rot.quat_from_rotvec(1e-10 * a)), 1e-10 * a, rtol=1e-12)


def test_rates_match_the_derivative_of_the_dcm():
    # A large, non-commuting motion, so every term of J_r and its derivative matters.
    t = np.linspace(0.0, 10.0, 41)
    f = np.array([0.11, 0.07, 0.05])

    def theta(t):
        return np.stack([0.6 * np.sin(2 * np.pi * f[0] * t), 0.4 * np.cos(2 * np.pi * f[1] * t),
                         0.5 * np.sin(2 * np.pi * f[2] * t + 1)], axis=-1)

    def dtheta(t):
        return np.stack([0.6 * 2 * np.pi * f[0] * np.cos(2 * np.pi * f[0] * t),
                         -0.4 * 2 * np.pi * f[1] * np.sin(2 * np.pi * f[1] * t),
                         0.5 * 2 * np.pi * f[2] * np.cos(2 * np.pi * f[2] * t + 1)], axis=-1)

    def ddtheta(t):
        return -(2 * np.pi * f) ** 2 * theta(t)

    w, dw = rot.rates_from_rotvec(theta(t), dtheta(t), ddtheta(t))
    d = 1e-5
    c0 = rot.dcm_from_quat(rot.quat_from_rotvec(theta(t)))
    cdot = (rot.dcm_from_quat(rot.quat_from_rotvec(theta(t + d)))
            - rot.dcm_from_quat(rot.quat_from_rotvec(theta(t - d)))) / (2 * d)
    wx = -cdot @ np.swapaxes(c0, -1, -2)  # dC/dt = -[w x] C
    w_fd = np.stack([wx[:, 2, 1], wx[:, 0, 2], wx[:, 1, 0]], axis=-1)
    np.testing.assert_allclose(w, w_fd, atol=1e-9)  # central difference error ~ d^2 |w'''| / 6
    wp, _ = rot.rates_from_rotvec(theta(t + d), dtheta(t + d), ddtheta(t + d))
    wm, _ = rot.rates_from_rotvec(theta(t - d), dtheta(t - d), ddtheta(t - d))
    np.testing.assert_allclose(dw, (wp - wm) / (2 * d), atol=1e-9)


def test_series_and_closed_forms_agree_at_the_switch(monkeypatch):
    phi = np.array([rot._SERIES_BELOW_RAD])
    monkeypatch.setattr(rot, "_SERIES_BELOW_RAD", 2 * phi[0])
    series = rot._coefficients(phi)
    monkeypatch.setattr(rot, "_SERIES_BELOW_RAD", 0.5 * phi[0])
    closed = rot._coefficients(phi)
    for s, c in zip(series, closed):
        # closed forms lose about eps / phi^4 to cancellation; the series is exact to 1e-15
        np.testing.assert_allclose(s, c, rtol=1e-9)

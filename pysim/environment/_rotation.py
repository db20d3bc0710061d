"""Attitude kinematics shared by the disturbance models and the attitude-file reader.

Conventions (docs/interfaces.md): quaternions are ``[x, y, z, w]``, scalar last, and
passive: ``q_A2B`` gives ``v_B = C(q_A2B) v_A`` (paper eq. 6).  A rotation
vector ``theta`` (rad) describes frame B turned by ``|theta|`` about
``theta/|theta|`` from frame A, so ``C = exp(-[theta x])``.

The body rate of B relative to A, in B, is ``w = J_r(theta) dtheta/dt`` with
the right Jacobian of SO(3)
``J_r = I - a(phi) [theta x] + b(phi) [theta x]^2``,
``a = (1 - cos phi) / phi^2``, ``b = (phi - sin phi) / phi^3``, ``phi = |theta|``.
Differentiating once more gives the angular acceleration used by the plant
(paper section 2.3: attitude, rate and acceleration must agree).
"""

from __future__ import annotations

import numpy as np

# Below this angle the closed forms of a, b and their derivatives lose digits to
# cancellation; their Taylor series (kept to phi^8, truncation < 1e-15) are used.
_SERIES_BELOW_RAD = 0.1


def _coefficients(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return a, b, a'/phi and b'/phi of the right Jacobian for angles ``phi``."""
    phi = np.asarray(phi, dtype=float)
    small = phi < _SERIES_BELOW_RAD
    p2s = np.where(small, phi, 0.0) ** 2
    # a = sum (-1)^k phi^2k / (2k+2)!,  b = sum (-1)^k phi^2k / (2k+3)!
    a_s = 1 / 2 - p2s / 24 + p2s**2 / 720 - p2s**3 / 40320 + p2s**4 / 3628800
    b_s = 1 / 6 - p2s / 120 + p2s**2 / 5040 - p2s**3 / 362880 + p2s**4 / 39916800
    da_s = -2 / 24 + 4 * p2s / 720 - 6 * p2s**2 / 40320 + 8 * p2s**3 / 3628800
    db_s = -2 / 120 + 4 * p2s / 5040 - 6 * p2s**2 / 362880 + 8 * p2s**3 / 39916800
    pc = np.where(small, 1.0, phi)  # dummy 1.0 keeps the unused closed forms finite
    c, s = np.cos(pc), np.sin(pc)
    a_c = (1 - c) / pc**2
    b_c = (pc - s) / pc**3
    da_c = (pc * s - 2 * (1 - c)) / pc**4
    db_c = (pc * (1 - c) - 3 * (pc - s)) / pc**5
    return (
        np.where(small, a_s, a_c),
        np.where(small, b_s, b_c),
        np.where(small, da_s, da_c),
        np.where(small, db_s, db_c),
    )


def quat_from_rotvec(theta: np.ndarray) -> np.ndarray:
    """Passive quaternion ``[x, y, z, w]`` of the rotation vector ``theta`` (..., 3)."""
    theta = np.asarray(theta, dtype=float)
    phi = np.linalg.norm(theta, axis=-1)
    half = 0.5 * phi
    # sin(phi/2)/phi with its series near zero
    k = np.where(phi < 1e-4, 0.5 - phi**2 / 48, np.sin(half) / np.where(phi < 1e-4, 1.0, phi))
    return np.concatenate([theta * k[..., None], np.cos(half)[..., None]], axis=-1)


def rotvec_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation vector (..., 3) of the quaternion ``q`` (..., 4), principal branch."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., 3:4] < 0, -q, q)  # q and -q are the same attitude
    v, w = q[..., :3], q[..., 3]
    n = np.linalg.norm(v, axis=-1)
    safe_n = np.where(n < 1e-8, 1.0, n)
    k = np.where(n < 1e-8, 2.0 / w * (1 - n**2 / (3 * w**2)), 2.0 * np.arctan2(n, w) / safe_n)
    return v * k[..., None]


def quat_multiply(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Composition ``qa (x) qb`` with ``C(qa (x) qb) = C(qa) C(qb)`` (passive, scalar last).

    Warning: this is not the Hamilton product of the same arrays; the sign of the
    cross term is reversed, as for Shuster's passive convention.
    """
    qa, qb = np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)
    av, aw = qa[..., :3], qa[..., 3:4]
    bv, bw = qb[..., :3], qb[..., 3:4]
    v = aw * bv + bw * av - np.cross(av, bv)
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    return np.concatenate([v, w], axis=-1)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit quaternion."""
    q = np.array(q, dtype=float, copy=True)
    q[..., :3] *= -1
    return q


def dcm_from_quat(q: np.ndarray) -> np.ndarray:
    """Passive direction cosine matrix ``C(q)`` (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    v, w = q[..., :3], q[..., 3]
    eye = np.eye(3)
    vx = np.zeros(q.shape[:-1] + (3, 3))
    vx[..., 0, 1], vx[..., 0, 2] = -v[..., 2], v[..., 1]
    vx[..., 1, 0], vx[..., 1, 2] = v[..., 2], -v[..., 0]
    vx[..., 2, 0], vx[..., 2, 1] = -v[..., 1], v[..., 0]
    return (
        (w**2 - np.sum(v * v, axis=-1))[..., None, None] * eye
        + 2 * v[..., :, None] * v[..., None, :]
        - 2 * w[..., None, None] * vx
    )


def rates_from_rotvec(
    theta: np.ndarray, dtheta: np.ndarray, ddtheta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Body rate and acceleration from a rotation vector and its two time derivatives.

    Parameters
    ----------
    theta, dtheta, ddtheta : ndarray, shape (..., 3)
        Rotation vector (rad) and its first and second time derivatives.

    Returns
    -------
    w : ndarray, shape (..., 3)
        ``J_r(theta) dtheta`` (rad/s), body rate in the rotated frame.
    dw : ndarray, shape (..., 3)
        Its exact time derivative (rad/s^2).
    """
    theta = np.asarray(theta, dtype=float)
    dtheta = np.asarray(dtheta, dtype=float)
    ddtheta = np.asarray(ddtheta, dtype=float)
    phi = np.linalg.norm(theta, axis=-1)
    a, b, da_phi, db_phi = (x[..., None] for x in _coefficients(phi))
    tdt = np.sum(theta * dtheta, axis=-1, keepdims=True)  # phi * dphi/dt

    def jr(x: np.ndarray) -> np.ndarray:
        txx = np.cross(theta, x)
        return x - a * txx + b * np.cross(theta, txx)

    txd = np.cross(theta, dtheta)
    w = jr(dtheta)
    # d/dt(J_r) dtheta; the terms with dtheta x dtheta vanish.
    jdot = -da_phi * tdt * txd + db_phi * tdt * np.cross(theta, txd) + b * np.cross(dtheta, txd)
    dw = jr(ddtheta) + jdot
    return w, dw

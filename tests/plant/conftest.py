"""Shared helpers for the plant tests: the compiled core, description files and an independent Pinocchio model.

The Pinocchio model is built from the body data that the description exports (masses, inertias about the mass
centres, joint vectors and pins), never from pysim's own dynamics, so that it is an independent reference.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
TRANSCEIVER_SYS = ROOT / "cpp" / "transceiver" / "data" / "transceiver.sys"
CHAIN_SYS = Path(__file__).resolve().parent / "data" / "chain.sys"


@pytest.fixture(scope="session")
def core():
    """The compiled module ``pysim._core``."""
    from pysim import _core

    return _core


@pytest.fixture(scope="session")
def mb(core):
    """``pysim._core.multibody``."""
    return core.multibody


DESCRIPTIONS = {"transceiver": TRANSCEIVER_SYS, "chain": CHAIN_SYS}


@pytest.fixture(scope="session")
def load_model(mb):
    """Factory: ``load_model(name_or_path)`` -> Model, letting the transceiver's ``optics`` block through."""

    def load(which):
        path = DESCRIPTIONS.get(which, which)
        return mb.load_description(str(path), ["optics"])

    return load


class PinocchioReference:
    """A Pinocchio model of a pysim multibody description, with coordinate conversions.

    Every pysim body gets one Pinocchio joint frame at its joint point with the body's axes (a u-joint is two
    revolute joints with a massless body between them). The prescribed base is a free-flyer whose frame is
    at the base's mass centre. Pinocchio's free-flyer velocity is [v_local; omega] with v_local the velocity
    of the joint point in the body's axes, where pysim uses [dp/dt in the inboard axes; omega].

    Parameters
    ----------
    bodies : list of dict
        ``Model.bodies()`` of the pysim model.
    """

    def __init__(self, bodies):
        import pinocchio as pin

        self.pin = pin
        self.bodies = bodies
        model = pin.Model()
        self.joint_of = {}  # pysim body index -> pinocchio joint id carrying its inertia
        for i, b in enumerate(bodies):
            if i == 0:
                jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
                model.appendBodyToJoint(jid, pin.Inertia(b["mass"], np.zeros(3), np.asarray(b["inertia"])),
                                        pin.SE3.Identity())
                self.joint_of[0] = jid
                continue
            parent = bodies[b["parent"]]
            parent_joint_point = np.zeros(3) if b["parent"] == 0 else np.asarray(parent["bodytojoint"])
            placement = pin.SE3(np.eye(3), np.asarray(b["inbtojoint"]) - parent_joint_point)
            pj = self.joint_of[b["parent"]]
            if b["joint"] == "pin":
                jid = model.addJoint(pj, pin.JointModelRevoluteUnaligned(np.asarray(b["pins"][0])), placement, b["name"])
            elif b["joint"] == "ujoint":
                j1 = model.addJoint(pj, pin.JointModelRevoluteUnaligned(np.asarray(b["pins"][0])), placement,
                                    b["name"] + "_pin1")
                jid = model.addJoint(j1, pin.JointModelRevoluteUnaligned(np.asarray(b["pins"][1])),
                                     pin.SE3.Identity(), b["name"] + "_pin2")
            elif b["joint"] == "free":
                jid = model.addJoint(pj, pin.JointModelFreeFlyer(), placement, b["name"])
            else:
                raise AssertionError(f"unexpected joint {b['joint']}")
            # The mass centre is at -bodytojoint from the joint point, in the body's axes.
            model.appendBodyToJoint(jid, pin.Inertia(b["mass"], -np.asarray(b["bodytojoint"]),
                                                     np.asarray(b["inertia"])), pin.SE3.Identity())
            self.joint_of[i] = jid
        model.gravity = pin.Motion.Zero()  # a spacecraft in free fall: no gravity (Pinocchio's default is -9.81 z)
        self.model = model
        self.data = model.createData()
        assert model.nv == 6 + sum(b["nv"] for b in bodies)
        assert model.nq == 7 + sum(b["nq"] for b in bodies)

    def _free_rotation(self, q):
        """Rotation matrices R (columns: body axes in the inboard axes) of the pysim free joints."""
        out = {}
        for b in self.bodies:
            if b["joint"] == "free":
                x, y, z, w = q[b["q_index"] + 3: b["q_index"] + 7] / np.linalg.norm(q[b["q_index"] + 3: b["q_index"] + 7])
                # active rotation of the quaternion [x y z w] (= pysim's passive q_inb2body read actively)
                out[b["v_index"]] = np.array([
                    [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        return out

    def velocity_map(self, q):
        """T with v_pin_joints = T v_pysim (identity except R^T blocks on free-joint translations)."""
        n = sum(b["nv"] for b in self.bodies)
        T = np.eye(n)
        for k, R in self._free_rotation(q).items():
            T[k:k + 3, k:k + 3] = R.T
        return T

    def q_pin(self, q, q_IF2BB):
        """Pinocchio configuration: base at the origin with attitude q_IF2BB, then pysim's q unchanged."""
        return np.concatenate([np.zeros(3), q_IF2BB / np.linalg.norm(q_IF2BB), q])

    def mass_matrix(self, q):
        """Joint-space mass matrix in pysim's velocity coordinates."""
        pin = self.pin
        M = pin.crba(self.model, self.data, self.q_pin(q, np.array([0.0, 0, 0, 1])))
        M = np.triu(M) + np.triu(M, 1).T
        T = self.velocity_map(q)
        return T.T @ M[6:, 6:] @ T

    def forward_dynamics(self, q, v, tau, q_IF2BB, omega, domega):
        """Joint accelerations in pysim's coordinates under the prescribed base motion.

        The base rows are dropped: M_jj a_j = tau_pin - rnea(q, v, [a_base, 0])_j, with tau_pin the
        pysim joint forces mapped by T^-T (power-conjugate to v_pin).
        """
        pin = self.pin
        qp = self.q_pin(q, q_IF2BB)
        T = self.velocity_map(q)
        vj = T @ v
        vp = np.concatenate([np.zeros(3), omega, vj])  # base: mass centre at rest
        a0 = np.concatenate([np.zeros(3), domega, np.zeros(len(v))])
        bias = pin.rnea(self.model, self.data, qp, vp, a0)
        M = pin.crba(self.model, self.data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        tau_pin = np.linalg.solve(T.T, tau)
        a_pin = np.linalg.solve(M[6:, 6:], tau_pin - bias[6:])
        # Back to pysim: the free joint's linear part is the spatial acceleration d(v_local)/dt + ... ; convert
        # through the classical acceleration of the joint point, p'' = R (a_local + omega x v_local).
        out = a_pin.copy()
        for k, R in self._free_rotation(q).items():
            w = vj[k + 3:k + 6]
            out[k:k + 3] = R @ (a_pin[k:k + 3] + np.cross(w, vj[k:k + 3]))
        return out


@pytest.fixture(scope="session")
def pinocchio_reference():
    """Factory: ``pinocchio_reference(model)`` -> PinocchioReference."""
    pytest.importorskip("pinocchio")

    def make(model):
        return PinocchioReference(model.bodies())

    return make


def _random_state(model, rng, angle=np.pi, translation=0.01, rate=1.0):
    """Random configuration and velocity of a pysim model (unit quaternions)."""
    q = np.zeros(model.nq)
    v = rate * rng.standard_normal(model.nv)
    for b in model.bodies():
        i = b["q_index"]
        if b["joint"] in ("pin", "ujoint"):
            q[i:i + b["nq"]] = rng.uniform(-angle, angle, b["nq"])
        elif b["joint"] == "free":
            q[i:i + 3] = translation * rng.standard_normal(3)
            quat = rng.standard_normal(4)
            q[i + 3:i + 7] = quat / np.linalg.norm(quat)
    return q, v


@pytest.fixture(scope="session")
def random_state():
    """Factory: ``random_state(model, rng, angle=pi, translation=0.01, rate=1.0)`` -> (q, v)."""
    return _random_state

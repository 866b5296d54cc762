"""The default robots of SPEC section 11 built INDEPENDENTLY of the project's model files and of
their writer: a Pinocchio model assembled joint by joint (``pin.Model.addJoint``,
``appendBodyToJoint``, ``addFrame``) from the numbers of SPEC 11 as written here, and the
oracle's evaluation of ``M, h, g, f, J`` and the forward dynamics at a state.

Nothing here imports ``wavecosim``: a mistake in the writer (a wrong inertia, offset, axis or
order) cannot be repeated here by construction.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

G0 = 9.81
#: SPEC 11 arm7: joint heights in the zero configuration, the tip, axes, masses, radius
ARM_Z = (0.0, 0.36, 0.57, 0.78, 0.98, 1.18, 1.26)
TIP_Z = 1.386
ARM_AXES = "zyzyzyz"
ARM_M = (4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3)
ARM_R = 0.05
Q0_ARM = (0.0, 0.6, 0.0, -1.4, 0.0, 0.9, 0.0)
#: the start of each robot (SPEC 11), in the joint order of the robot
Q0 = {"arm7": Q0_ARM, "mobile-manipulator": (0.0, 0.0, 0.0) + Q0_ARM,
      "upper-body": (0.0, 0.1, 0.1) + Q0_ARM}
NAMES = tuple(Q0)


def cylinder(m: float, r: float, length: float) -> pin.Inertia:
    """Uniform solid cylinder along z from the frame's origin up to ``length``."""
    side = m * (3 * r ** 2 + length ** 2) / 12
    return pin.Inertia(m, np.array([0.0, 0.0, length / 2]), np.diag([side, side, m * r ** 2 / 2]))


def box(m: float, a: float, b: float, c: float, centre) -> pin.Inertia:
    """Uniform box of sides a (x), b (y), c (z) centred at ``centre``."""
    inertia = np.diag([m * (b ** 2 + c ** 2), m * (a ** 2 + c ** 2), m * (a ** 2 + b ** 2)]) / 12
    return pin.Inertia(m, np.array(centre, dtype=float), inertia)


def _se3(p, rot=None) -> pin.SE3:
    return pin.SE3(np.eye(3) if rot is None else np.array(rot, dtype=float),
                   np.array(p, dtype=float))


def _add_arm(model: pin.Model, parent: int, mount: pin.SE3) -> None:
    joint = parent
    points = ARM_Z + (TIP_Z,)
    for i in range(7):
        place = mount if i == 0 else _se3((0, 0, points[i] - points[i - 1]))
        kind = pin.JointModelRZ() if ARM_AXES[i] == "z" else pin.JointModelRY()
        joint = model.addJoint(joint, kind, place, f"arm_{i + 1}")
        model.appendBodyToJoint(joint, cylinder(ARM_M[i], ARM_R, points[i + 1] - points[i]),
                                pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", joint, _se3((0, 0, TIP_Z - ARM_Z[6])),
                             pin.FrameType.OP_FRAME))


def build(name: str) -> pin.Model:
    """The Pinocchio model of the SPEC 11 robot ``name``."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -G0])
    if name == "arm7":
        _add_arm(model, 0, pin.SE3.Identity())
    elif name == "mobile-manipulator":
        jx = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "base_x")
        jy = model.addJoint(jx, pin.JointModelPY(), pin.SE3.Identity(), "base_y")
        jyaw = model.addJoint(jy, pin.JointModelRZ(), pin.SE3.Identity(), "base_yaw")
        model.appendBodyToJoint(jyaw, box(30.0, 0.6, 0.5, 0.3, (0, 0, 0.15)), pin.SE3.Identity())
        _add_arm(model, jyaw, _se3((0.1, 0.0, 0.3)))
    elif name == "upper-body":
        j1 = model.addJoint(0, pin.JointModelRZ(), _se3((0, 0, 0.9)), "spine_yaw")
        model.appendBodyToJoint(j1, box(1.0, 0.1, 0.1, 0.05, (0, 0, 0)), pin.SE3.Identity())
        j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "spine_pitch1")
        model.appendBodyToJoint(j2, cylinder(6.0, 0.1, 0.25), pin.SE3.Identity())
        j3 = model.addJoint(j2, pin.JointModelRY(), _se3((0, 0, 0.25)), "spine_pitch2")
        model.appendBodyToJoint(j3, box(8.0, 0.25, 0.4, 0.35, (0, 0, 0.175)),
                                pin.SE3.Identity())
        # +90 deg about y: the arm's z axis along the chest's x axis
        _add_arm(model, j3, _se3((0, -0.2, 0.25), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]))
    else:
        raise KeyError(name)
    return model


def joint_names(model: pin.Model) -> tuple[str, ...]:
    return tuple(model.names)[1:]


class Oracle:
    """Pinocchio's answers for one model and one frame."""

    def __init__(self, model: pin.Model, frame: str = "tip"):
        self.model = model
        self.data = model.createData()
        self.free = model.copy()                       # no gravity: h alone
        self.free.gravity.linear = np.zeros(3)
        self.free_data = self.free.createData()
        self.fid = model.getFrameId(frame)
        assert self.fid < len(model.frames), frame

    def M(self, q):
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return np.triu(M) + np.triu(M, 1).T

    def h(self, q, v):
        return pin.rnea(self.free, self.free_data, np.asarray(q, dtype=float),
                        np.asarray(v, dtype=float), np.zeros(self.model.nv)).copy()

    def g(self, q):
        return pin.computeGeneralizedGravity(self.model, self.data,
                                             np.asarray(q, dtype=float)).copy()

    def dg(self, q):
        return pin.computeGeneralizedGravityDerivatives(self.model, self.data,
                                                        np.asarray(q, dtype=float)).copy()

    def pose(self, q):
        """``(p, R)`` of the frame in the world."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        placement = self.data.oMf[self.fid]
        return placement.translation.copy(), placement.rotation.copy()

    def J(self, q):
        return pin.computeFrameJacobian(self.model, self.data, np.asarray(q, dtype=float),
                                        self.fid, pin.LOCAL_WORLD_ALIGNED).copy()

    def qdd(self, q, v, tau):
        return pin.aba(self.model, self.data, np.asarray(q, dtype=float),
                       np.asarray(v, dtype=float), np.asarray(tau, dtype=float)).copy()

    def energy(self, q, v):
        """``(kinetic, potential)``."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        kinetic = pin.computeKineticEnergy(self.model, self.data, q, v)
        potential = pin.computePotentialEnergy(self.model, self.data, q)
        return float(kinetic), float(potential)


def random_states(joint_types, count: int, seed: int):
    """``count`` states ``(q, qd, tau)`` (lists): hinges in [-pi, pi] rad, slides in [-2, 2] m,
    velocities in [-2, 2], torques in [-20, 20], from a seeded generator."""
    rng = np.random.default_rng(seed)
    n = len(joint_types)
    span = np.array([math.pi if t == "hinge" else 2.0 for t in joint_types])
    out = []
    for _ in range(count):
        q = rng.uniform(-1, 1, n) * span
        out.append((q.tolist(), rng.uniform(-2, 2, n).tolist(), rng.uniform(-20, 20, n).tolist()))
    return out


def close(a, b, tol: float = 1e-10) -> float:
    """The largest difference of ``a`` and ``b`` over ``tol * max(1, max |b|)``: <= 1 means equal
    to ``tol`` absolutely where the quantity is below one and relatively where it is larger."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)) / (tol * max(1.0, float(np.max(np.abs(b))))))

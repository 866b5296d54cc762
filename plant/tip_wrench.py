"""The arm under an external wrench at its tip (SPEC section 8):
``M(q) qddot + h + g = tau + J(q)^T F_ext``, with ``F_ext = (F_x, F_y, M_z)`` in the world frame
(a spatial robot: force and moment, 6 values).

The wrench is the sum of one held over the step (a value computed elsewhere, e.g. by an
environment component) and an environment evaluated at the state of every RK4 stage (the exact
coupling). ``J^T F`` is taken at each stage's configuration: what is held is the wrench, not
the joint torque it makes.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

from .arm import PlanarArm, rk4

__all__ = ["tip_twist", "pose_and_twist", "joint_torques", "rk4_step_with_wrench"]

Wrench = Callable[[Sequence[float], Sequence[float]], Sequence[float]]


def tip_twist(J: Sequence[Sequence[float]], qd: Sequence[float]) -> list[float]:
    """``rdot = J(q) qd`` for the Jacobian rows ``J`` (x, y, phi)."""
    return [sum(a * b for a, b in zip(row, qd)) for row in J]


def pose_and_twist(arm: PlanarArm, q: Sequence[float],
                   qd: Sequence[float]) -> tuple[list[float], list[float]]:
    """``(f(q), J(q) qd)`` in one pass; the pose is bit for bit `PlanarArm.forward_kinematics`'s
    (the same sums in the same order). A spatial robot answers itself."""
    if arm.task != "planar":
        return arm.pose_and_twist(q, qd)
    x = y = a = ad = xd = yd = 0.0
    l = arm.l
    for i in range(arm.n):
        a += q[i]
        ad += qd[i]
        c, s = math.cos(a), math.sin(a)
        x += l[i] * c
        y += l[i] * s
        xd -= l[i] * s * ad
        yd += l[i] * c * ad
    return [x, y, a], [xd, yd, ad]


def joint_torques(J: Sequence[Sequence[float]], tau: Sequence[float],
                  F: Sequence[float]) -> list[float]:
    """``tau + J^T F``."""
    if len(J) == 3:
        return [tau[k] + J[0][k] * F[0] + J[1][k] * F[1] + J[2][k] * F[2]
                for k in range(len(tau))]
    rows = range(len(J))
    out = []
    for k in range(len(tau)):
        acc = tau[k]
        for r in rows:
            acc += J[r][k] * F[r]
        out.append(acc)
    return out


def _wrench_at(arm: PlanarArm, q, qd, held: Sequence[float], env: Wrench | None):
    """``(J(q), the total wrench at (q, qd))``."""
    pose, J = arm.kinematics(q)
    if env is None:
        return J, held
    w = env(pose, tip_twist(J, qd))
    return J, [h + x for h, x in zip(held, w)]


def rk4_step_with_wrench(arm: PlanarArm, q: Sequence[float], qd: Sequence[float],
                         tau: Sequence[float], held: Sequence[float], env: Wrench | None,
                         dt: float) -> tuple[list[float], list[float]]:
    """One classic RK4 step of length ``dt`` (the same stages as `PlanarArm.rk4_step`) with
    ``tau`` and the wrench ``held`` held constant and ``env(pose, twist)`` evaluated at every
    stage (None: no environment)."""
    fd = arm.forward_dynamics

    def accel(qs, vs):
        J, F = _wrench_at(arm, qs, vs, held, env)
        return fd(qs, vs, joint_torques(J, tau, F))

    return rk4(accel, q, qd, dt)

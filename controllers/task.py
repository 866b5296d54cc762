"""Error signals of SPEC section 6 (shared by the master's derived signals and the tests), and
the joint angles of a pose (the rest pose of a target)."""

from __future__ import annotations

import math
from typing import Sequence

from .linalg import solve_small

__all__ = ["task_error", "target_pose", "inverse_kinematics", "compliance_torques"]


def _rotation(rv: Sequence[float]) -> list[list[float]]:
    """The rotation matrix of the rotation vector ``rv`` (Rodrigues), exactly I for zero."""
    theta = math.sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2])
    if theta == 0.0:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    x, y, z = rv[0] / theta, rv[1] / theta, rv[2] / theta
    s, c = math.sin(theta), 1.0 - math.cos(theta)
    K = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]
    K2 = [[sum(K[i][k] * K[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return [[(1.0 if i == j else 0.0) + s * K[i][j] + c * K2[i][j] for j in range(3)]
            for i in range(3)]


def target_pose(pose0: Sequence[float], r_step: Sequence[float]) -> list[float]:
    """The stepped target (SPEC section 3): ``r_d = f(q0) + r_step`` for the planar arm; for a
    spatial robot (a pose of 12: position, then the rotation matrix row by row) the position
    moved by ``r_step[:3]`` and the orientation turned by the rotation vector ``r_step[3:]``
    in the world frame, ``R_d = Exp(r_step[3:]) R(q0)`` (``R_d = R(q0)`` exactly for none)."""
    if len(pose0) == 3:
        return [a + b for a, b in zip(pose0, r_step)]
    p = [pose0[i] + r_step[i] for i in range(3)]
    rv = r_step[3:6]
    if not any(rv):
        return p + [float(x) for x in pose0[3:12]]
    E = _rotation(rv)
    R0 = [pose0[3 + 3 * i: 6 + 3 * i] for i in range(3)]
    return p + [sum(E[i][k] * R0[k][j] for k in range(3)) for i in range(3) for j in range(3)]


def task_error(r_d: Sequence[float], pose: Sequence[float]) -> list[float]:
    """``r_d - pose`` in task coordinates ``(x, y, phi)``: e_true with ``pose = f(q)``.

    A spatial pose (12: position ``p``, rotation ``R`` row by row): ``(p_d - p; e_o)`` with
    ``e_o = vex((R_d R^T - R R_d^T)/2)`` (SPEC section 11; ``sin(theta) a`` for the rotation
    ``R_d R^T`` of angle theta about a). Elementwise arithmetic only: the entries may be
    arrays (columns of a result)."""
    if len(pose) == 3:
        return [r_d[0] - pose[0], r_d[1] - pose[1], r_d[2] - pose[2]]

    def A(i, j):            # (R_d R^T)_ij
        return (r_d[3 + 3 * i] * pose[3 + 3 * j] + r_d[4 + 3 * i] * pose[4 + 3 * j]
                + r_d[5 + 3 * i] * pose[5 + 3 * j])
    return [r_d[0] - pose[0], r_d[1] - pose[1], r_d[2] - pose[2],
            0.5 * (A(2, 1) - A(1, 2)), 0.5 * (A(0, 2) - A(2, 0)), 0.5 * (A(1, 0) - A(0, 1))]


def _det3(m: list[list[float]]) -> float:
    (a, b, c), (d, e, f), (g, h, i) = m
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def _solve3(M: list[list[float]], b: list[float]) -> list[float]:
    """``M^-1 b`` for a 3x3 ``M`` (Cramer's rule); ZeroDivisionError when singular."""
    det = _det3(M)
    if det == 0.0:
        raise ZeroDivisionError("singular")
    return [_det3([[b[r] if c == k else M[r][c] for c in range(3)] for r in range(3)]) / det
            for k in range(3)]


def inverse_kinematics(arm, pose: Sequence[float], q_guess: Sequence[float], *,
                       tol: float = 1e-13, max_iter: int = 50) -> list[float]:
    """Joint angles ``q`` with ``f(q) = pose``, nearest ``q_guess`` (Newton with the
    minimum-norm step ``J^T (J J^T)^-1 e``, for any number of links >= 3).

    Raises
    ------
    ValueError
        No solution within ``max_iter`` iterations (a pose out of reach, a singular arm).
    """
    q = list(q_guess)
    e = task_error(pose, arm.forward_kinematics(q))
    m = len(e)
    for _ in range(max_iter):
        if max(abs(v) for v in e) <= tol:
            return q
        f, J = arm.kinematics(q)
        JJt = [[sum(J[r][k] * J[c][k] for k in range(arm.n)) for c in range(m)] for r in range(m)]
        try:
            w = _solve3(JJt, e) if m == 3 else solve_small(JJt, e)
        except ZeroDivisionError:
            break
        q = [q[k] + sum(J[r][k] * w[r] for r in range(m)) for k in range(arm.n)]
        e = task_error(pose, arm.forward_kinematics(q))
    raise ValueError(f"no joint angles reach the pose {list(pose)} from {list(q_guess)} "
                     f"(remaining error {max(abs(v) for v in e):.3g})")


def compliance_torques(J: Sequence[Sequence[float]], qd: Sequence[float], e: Sequence[float],
                       Kd: Sequence[float], Dd: Sequence[float],
                       g: Sequence[float]) -> list[float]:
    """``g + J^T (K_d e - D_d J qd)`` with diagonal ``K_d, D_d`` over the task rows of ``J``
    (law (3)'s and Section V's (20) joint torques), summed in the written order."""
    rows = range(len(J))
    n = len(qd)
    w = []
    for k in rows:
        Jk = J[k]
        v = 0.0
        for j in range(n):
            v += Jk[j] * qd[j]
        w.append(Kd[k] * e[k] - Dd[k] * v)
    out = []
    for j in range(n):
        acc = g[j]
        for k in rows:
            acc += J[k][j] * w[k]
        out.append(acc)
    return out

"""Error signals of SPEC section 6 (shared by the master's derived signals and the tests), and
the joint angles of a pose (the rest pose of a target)."""

from __future__ import annotations

from typing import Sequence

__all__ = ["task_error", "target_pose", "inverse_kinematics"]


def target_pose(pose0: Sequence[float], r_step: Sequence[float]) -> list[float]:
    """The stepped target ``r_d = f(q0) + r_step`` (SPEC section 3)."""
    return [a + b for a, b in zip(pose0, r_step)]


def task_error(r_d: Sequence[float], pose: Sequence[float]) -> list[float]:
    """``r_d - pose`` in task coordinates ``(x, y, phi)``: e_true with ``pose = f(q)``."""
    return [r_d[0] - pose[0], r_d[1] - pose[1], r_d[2] - pose[2]]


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
    for _ in range(max_iter):
        if max(abs(v) for v in e) <= tol:
            return q
        f, J = arm.kinematics(q)
        JJt = [[sum(J[r][k] * J[c][k] for k in range(arm.n)) for c in range(3)] for r in range(3)]
        try:
            w = _solve3(JJt, e)
        except ZeroDivisionError:
            break
        q = [q[k] + sum(J[r][k] * w[r] for r in range(3)) for k in range(arm.n)]
        e = task_error(pose, arm.forward_kinematics(q))
    raise ValueError(f"no joint angles reach the pose {list(pose)} from {list(q_guess)} "
                     f"(remaining error {max(abs(v) for v in e):.3g})")

"""Error signals of SPEC section 6, shared by the master's derived signals and the tests."""

from __future__ import annotations

from typing import Sequence

__all__ = ["task_error", "target_pose"]


def target_pose(pose0: Sequence[float], r_step: Sequence[float]) -> list[float]:
    """The stepped target ``r_d = f(q0) + r_step`` (SPEC section 3)."""
    return [a + b for a, b in zip(pose0, r_step)]


def task_error(r_d: Sequence[float], pose: Sequence[float]) -> list[float]:
    """``r_d - pose`` in task coordinates ``(x, y, phi)``: e_true with ``pose = f(q)``."""
    return [r_d[0] - pose[0], r_d[1] - pose[1], r_d[2] - pose[2]]

"""Quasi-static estimate ``q2bar(q1, q_v)`` of C#2's joints (Sec. V-A, eq. 17, Remark 1)."""

from __future__ import annotations

import math
from typing import Sequence

from ..plant import ParameterError, PlanarArm

__all__ = ["QuasiStaticEstimate", "QbarConvergenceError"]


class QbarConvergenceError(ParameterError):
    """The fixed-point iteration for q2bar is not a contraction, or did not converge."""


class QuasiStaticEstimate:
    """Solve ``x = q_v - K_c^-1 g_2(q1, x)`` by fixed-point iteration.

    The map is a contraction with factor ``||dg_2/dq_2|| / K_c``; the constructor refuses
    parameters where the bound of the gravity Hessian over all configurations reaches
    ``K_c`` (then the iteration may not converge), naming the numbers.

    Parameters
    ----------
    model : PlanarArm
        The controller's model of the robot.
    c1, c2 : tuple of int
        0-based indices of C#1's and C#2's joints.
    Kc : float
        Effective stiffness ``(T_d/b + 1/K)^-1`` [Nm/rad].
    tol : float
        Stop when the update is at most ``tol`` (max norm, rad).
    max_iter : int
        Iteration limit; reaching it raises :class:`QbarConvergenceError`.
    """

    __slots__ = ("model", "c1", "c2", "Kc", "tol", "max_iter", "contraction", "_q", "iterations")

    def __init__(self, model: PlanarArm, c1: Sequence[int], c2: Sequence[int], Kc: float,
                 tol: float = 1e-12, max_iter: int = 100):
        self.model = model
        self.c1 = tuple(c1)
        self.c2 = tuple(c2)
        self.Kc = float(Kc)
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        bound = model.gravity_hessian_bound(self.c2)
        self.contraction = bound / self.Kc
        if not self.contraction < 1.0:
            raise QbarConvergenceError(
                f"q2bar cannot be computed: the effective stiffness K_c = (T_d/b + 1/K)^-1 = "
                f"{self.Kc:.6g} Nm/rad does not exceed the largest norm of the gravity Hessian "
                f"dg2/dq2 over all configurations, {bound:.6g} Nm/rad (Remark 1); raise K or b, "
                f"or lower T_d", parameter="K", value=self.Kc, owner="C#1")
        self._q = [0.0] * model.n
        self.iterations = 0

    def solve(self, q1: Sequence[float], qv: Sequence[float], x0: Sequence[float]) -> list[float]:
        """Return q2bar for C#1's joints ``q1`` and virtual joints ``qv``, starting from ``x0``."""
        return self.solve_with_gravity(q1, qv, x0)[0]

    def solve_with_gravity(self, q1: Sequence[float], qv: Sequence[float],
                           x0: Sequence[float]) -> tuple[list[float], list[float], list[float]]:
        """``(q2bar, g(q1, q2bar), f(q1, q2bar))``.

        q2bar is the last iterate ``x`` at which the map was evaluated, once its update
        ``|T(x) - x|`` is at most ``tol``: the residual of (19) there is at most ``K_c tol``, and
        the gravity and pose computed for the update are exactly those at q2bar (no extra
        evaluation).
        """
        q = self._q
        c1, c2, gp = self.c1, self.c2, self.model.gravity_and_pose
        inv = 1.0 / self.Kc
        tol = self.tol
        for i, j in enumerate(c1):
            q[j] = q1[i]
        x = list(x0)
        delta = math.inf
        for it in range(1, self.max_iter + 1):
            for i, j in enumerate(c2):
                q[j] = x[i]
            gq, pose = gp(q)
            delta = 0.0
            xn = [qv[i] - inv * gq[j] for i, j in enumerate(c2)]
            for i in range(len(c2)):
                d = abs(xn[i] - x[i])
                if d > delta:
                    delta = d
            if delta <= tol:
                self.iterations = it
                return x, gq, pose
            x = xn
        raise QbarConvergenceError(
            f"q2bar iteration did not converge in {self.max_iter} iterations (last update "
            f"{delta:.3g} rad > tol {self.tol:g} rad) at q1 = {list(q1)}, q_v = {list(qv)}",
            parameter="qbar_max_iter", value=self.max_iter, owner="C#1")

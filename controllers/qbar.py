"""Quasi-static estimate ``q2bar(q1, q_v)`` of C#2's joints (Sec. V-A, eq. 17, Remark 1)."""

from __future__ import annotations

import math
from typing import Sequence

from ..parameters import ParameterError, per_joint

__all__ = ["QuasiStaticEstimate", "QbarConvergenceError"]


def _spectral_norm(S: list[list[float]]) -> float:
    """``||S||_2`` of a small square matrix: the square root of the largest eigenvalue of
    ``S^T S`` by power iteration (bounded by the Frobenius norm when it does not settle)."""
    n = len(S)
    if n == 0:
        return 0.0
    StS = [[sum(S[k][i] * S[k][j] for k in range(n)) for j in range(n)] for i in range(n)]
    frob = math.sqrt(sum(x * x for row in S for x in row))
    if frob == 0.0:
        return 0.0
    x = [1.0] * n
    lam = 0.0
    for _ in range(200):
        y = [sum(StS[i][j] * x[j] for j in range(n)) for i in range(n)]
        norm = math.sqrt(sum(v * v for v in y))
        if norm == 0.0:
            return 0.0
        new = norm / math.sqrt(sum(v * v for v in x))
        x = [v / norm for v in y]
        if abs(new - lam) <= 1e-12 * new:
            return math.sqrt(new)
        lam = new
    return frob


class QbarConvergenceError(ParameterError):
    """The fixed-point iteration for q2bar is not a contraction, or did not converge."""


class QuasiStaticEstimate:
    """Solve ``x = q_v - K_c^-1 g_2(q1, x)`` by fixed-point iteration.

    The map is a contraction with factor ``||K_c^-1 dg_2/dq_2||``. For the planar arm the
    constructor refuses parameters where the bound of the gravity Hessian over all
    configurations reaches ``K_c`` (then the iteration may not converge), naming the numbers;
    a spatial robot has no such closed-form bound: its factor is checked at the start
    configuration ``q_check`` (SPEC section 11), and at every sample the iteration is bounded
    (``max_iter``; failing it is an error naming the joints, the update and the bound).

    Parameters
    ----------
    model : robot model (`plant.robot`)
        The controller's model of the robot.
    c1, c2 : tuple of int
        0-based indices of C#1's and C#2's joints.
    Kc : float or sequence of float
        Effective stiffness ``(T_d/b + 1/K)^-1`` [Nm/rad], one value or one per C#2 joint.
    tol : float
        Stop when the update is at most ``tol`` (max norm, rad).
    max_iter : int
        Iteration limit; reaching it raises :class:`QbarConvergenceError`.
    q_check : sequence of float, optional
        The configuration at which a spatial robot's contraction is checked (its start).
    """

    __slots__ = ("model", "c1", "c2", "Kc", "tol", "max_iter", "contraction", "_q", "_inv",
                 "iterations")

    def __init__(self, model, c1: Sequence[int], c2: Sequence[int], Kc,
                 tol: float = 1e-12, max_iter: int = 100, q_check: Sequence[float] | None = None):
        self.model = model
        self.c1 = tuple(c1)
        self.c2 = tuple(c2)
        self.Kc = per_joint(Kc, len(self.c2))
        self._inv = [1.0 / k for k in self.Kc]
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        names = ", ".join(model.joint_names[j] for j in self.c2)
        if hasattr(model, "gravity_hessian_bound"):       # the planar arm: over every configuration
            bound = model.gravity_hessian_bound(self.c2)
            kc = min(self.Kc)
            self.contraction = bound / kc
            if not self.contraction < 1.0:
                raise QbarConvergenceError(
                    f"q2bar cannot be computed: the effective stiffness K_c = (T_d/b + 1/K)^-1 = "
                    f"{kc:.6g} Nm/rad does not exceed the largest norm of the gravity Hessian "
                    f"dg2/dq2 over all configurations, {bound:.6g} Nm/rad (Remark 1); raise K or "
                    f"b, or lower T_d", parameter="K", value=kc, owner="C#1")
        else:
            if q_check is None:
                raise ValueError("a spatial robot's q2bar needs the configuration to check")
            H = model.gravity_jacobian(q_check, self.c2)
            S = [[self._inv[i] * x for x in row] for i, row in enumerate(H)]
            self.contraction = _spectral_norm(S)
            if not self.contraction < 1.0:
                raise QbarConvergenceError(
                    f"q2bar cannot be computed for C#2's joints ({names}): at the start "
                    f"configuration the map x -> q_v - K_c^-1 g_2(q1, x) has the contraction "
                    f"factor ||K_c^-1 dg2/dq2|| = {self.contraction:.6g} >= 1 (K_c = "
                    f"{', '.join(f'{k:.6g}' for k in self.Kc)}; Remark 1); raise K or b, or "
                    f"lower T_d", parameter="K", value=tuple(self.Kc), owner="C#1")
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
        inv = self._inv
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
            xn = [qv[i] - inv[i] * gq[j] for i, j in enumerate(c2)]
            for i in range(len(c2)):
                d = abs(xn[i] - x[i])
                if d > delta:
                    delta = d
            if delta <= tol:
                self.iterations = it
                return x, gq, pose
            x = xn
        which = ""
        if not hasattr(self.model, "gravity_hessian_bound"):    # a spatial robot: name them
            which = f" for C#2's joints ({', '.join(self.model.joint_names[j] for j in c2)})"
        bound = ("" if not which
                 else f"; contraction factor at the start {self.contraction:.3g}")
        raise QbarConvergenceError(
            f"q2bar iteration{which} did not converge in {self.max_iter} iterations (last update "
            f"{delta:.3g} rad > tol {self.tol:g} rad{bound}) at q1 = {list(q1)}, q_v = "
            f"{list(qv)}", parameter="qbar_max_iter", value=self.max_iter, owner="C#1")

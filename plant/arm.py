"""Planar serial arm with n revolute joints in a vertical plane (SPEC section 2).

Joint angles ``q`` are relative; the absolute angle of link i is
``a_i = q_1 + ... + q_i``. Links are uniform slender rods: centre of mass at
mid-link, inertia ``m l^2 / 12`` about it. Gravity ``g0`` acts along ``-y``.

The dynamics are written in absolute angles, where they take a compact form
that costs O(n^2) operations and n sines and cosines::

    A(a) a_ddot + s(a, a_dot) + G(a) = Q,   A_jk = C_jk cos(a_j - a_k) (+ I_j on the diagonal)
    s_j = sum_k C_jk sin(a_j - a_k) a_dot_k^2,   G_j = g0 P_j cos(a_j)

with constants ``C_jk = sum_{i >= max(j,k)} m_i L_j(i) L_k(i)`` (``L_j(i)`` is the
lever of joint j's link on the COM of link i: ``l_j`` for j < i, ``l_i/2`` for
j = i) and ``P_k = m_k l_k/2 + l_k sum_{i>k} m_i``. With ``a = S q`` (S lower
triangular ones), the joint-space model is ``M = S^T A S``, ``h = S^T s``,
``g = S^T G`` and ``tau = S^T Q``. Everything works on plain Python floats:
for the small n of this project that is several times faster than numpy.
"""

from __future__ import annotations

import math
from math import cos, sin, sqrt
from typing import Sequence

from ..parameters import Parameter, ParameterError, ParameterSet

__all__ = ["ARM_PARAMETERS", "PRESETS", "PlanarArm", "rk4"]

_DEG = math.pi / 180.0

ARM_PARAMETERS = ParameterSet("plant", [
    Parameter("l", "m", "link lengths, base first", (0.5, 0.5, 0.3), low=0.0, low_open=True,
              high=100.0, kind="vector"),
    Parameter("m", "kg", "link masses, base first", (0.3, 0.3, 0.15), low=0.0, low_open=True,
              high=1e5, kind="vector"),
    Parameter("g0", "m/s2", "gravitational acceleration (along -y)", 9.81, low=0.0, high=100.0),
    Parameter("q0", "rad", "initial joint angles (relative), base first",
              (75 * _DEG, -90 * _DEG, -45 * _DEG), low=-100.0, high=100.0, kind="vector"),
])

#: Named robot presets (SPEC section 2). Values override ``ARM_PARAMETERS`` defaults.
PRESETS: dict[str, dict] = {
    "default": {},
    "heavy": {"m": (2.0, 2.0, 1.0)},
}


def rk4(accel, q: Sequence[float], qd: Sequence[float],
        dt: float) -> tuple[list[float], list[float]]:
    """One classic RK4 step of ``qdd = accel(q, qd)`` of length ``dt``: ``(q, qd)`` after it."""
    n = len(q)
    h2 = 0.5 * dt
    k1v = accel(q, qd)
    q2 = [q[i] + h2 * qd[i] for i in range(n)]
    v2 = [qd[i] + h2 * k1v[i] for i in range(n)]
    k2v = accel(q2, v2)
    q3 = [q[i] + h2 * v2[i] for i in range(n)]
    v3 = [qd[i] + h2 * k2v[i] for i in range(n)]
    k3v = accel(q3, v3)
    q4 = [q[i] + dt * v3[i] for i in range(n)]
    v4 = [qd[i] + dt * k3v[i] for i in range(n)]
    k4v = accel(q4, v4)
    d6 = dt / 6.0
    qn = [q[i] + d6 * (qd[i] + 2.0 * (v2[i] + v3[i]) + v4[i]) for i in range(n)]
    vn = [qd[i] + d6 * (k1v[i] + 2.0 * (k2v[i] + k3v[i]) + k4v[i]) for i in range(n)]
    return qn, vn


class PlanarArm:
    """Rigid planar arm model: kinematics, dynamics, energy and integration.

    Parameters
    ----------
    l, m : sequence of float
        Link lengths [m] and masses [kg], base first; same length n >= 1.
    g0 : float
        Gravitational acceleration [m/s^2].

    All vector arguments and results are plain lists of floats of length n
    (task-space results have length 3: ``x, y, phi``).
    """

    __slots__ = ("n", "l", "m", "g0", "lc", "inertia", "_C", "_P", "_gP", "forward_dynamics",
                 "rk4_step", "gravity_and_pose", "joint_names")

    #: The robot model interface (`plant.robot`): the task space of the planar arm, ``(x, y,
    #: phi)``, its dimension and the length of a pose.
    task = "planar"
    task_size = 3
    pose_size = 3

    def __init__(self, l: Sequence[float] = ARM_PARAMETERS["l"].default,
                 m: Sequence[float] = ARM_PARAMETERS["m"].default,
                 g0: float = ARM_PARAMETERS["g0"].default):
        l = ARM_PARAMETERS["l"].validate(l, "plant")
        m = ARM_PARAMETERS["m"].validate(m, "plant", size=len(l))
        self.g0 = ARM_PARAMETERS["g0"].validate(g0, "plant")
        n = self.n = len(l)
        self.joint_names = tuple(f"joint {i + 1}" for i in range(n))
        self.l = list(l)
        self.m = list(m)
        self.lc = [x / 2.0 for x in l]
        self.inertia = [mi * li * li / 12.0 for mi, li in zip(m, l)]

        def lever(j: int, i: int) -> float:
            return self.l[j] if j < i else self.lc[i]

        C = [[0.0] * n for _ in range(n)]
        for j in range(n):
            for k in range(n):
                C[j][k] = sum(self.m[i] * lever(j, i) * lever(k, i) for i in range(max(j, k), n))
            C[j][j] += self.inertia[j]
        self._C = C
        self._P = [self.m[k] * self.lc[k] + self.l[k] * sum(self.m[k + 1:]) for k in range(n)]
        self._gP = [self.g0 * p for p in self._P]
        # the unrolled 3-link form is ~3x faster than the loops; both are tested equal
        self.forward_dynamics = self._forward_dynamics_3 if n == 3 else self._forward_dynamics_n
        self.rk4_step = self._rk4_step_3 if n == 3 else self._rk4_step_n
        self.gravity_and_pose = self._gravity_and_pose_3 if n == 3 else self._gravity_and_pose_n

    @classmethod
    def preset(cls, name: str = "default", **overrides) -> "PlanarArm":
        """Build a named preset ("default" or "heavy"), optionally overriding l, m, g0."""
        if name not in PRESETS:
            raise ParameterError(f"unknown robot preset {name!r}; valid: {', '.join(PRESETS)}",
                                 parameter="preset", value=name, owner="plant")
        values = {k: v for k, v in ARM_PARAMETERS.defaults().items() if k != "q0"}
        values.update(PRESETS[name])
        values.update(overrides)
        return cls(values["l"], values["m"], values["g0"])

    def __repr__(self) -> str:
        return f"PlanarArm(l={self.l!r}, m={self.m!r}, g0={self.g0!r})"

    def check_vector(self, name: str, v: Sequence[float], size: int | None = None) -> None:
        """Raise :class:`ParameterError` if ``v`` does not have ``size`` (default n) entries."""
        need = self.n if size is None else size
        if len(v) != need:
            raise ParameterError(f"{name} has {len(v)} values but the arm needs {need}",
                                 parameter=name, value=v, owner="plant")

    # -- helpers ----------------------------------------------------------
    def _trig(self, q: Sequence[float]):
        c = [0.0] * self.n
        s = [0.0] * self.n
        a = 0.0
        for i in range(self.n):
            a += q[i]
            c[i] = math.cos(a)
            s[i] = math.sin(a)
        return c, s

    @staticmethod
    def _suffix(x: list[float]) -> list[float]:
        """S^T x: element j is sum_{i >= j} x_i."""
        out = list(x)
        for j in range(len(out) - 2, -1, -1):
            out[j] += out[j + 1]
        return out

    def _abs_inertia(self, c, s):
        n, C = self.n, self._C
        A = [[0.0] * n for _ in range(n)]
        for j in range(n):
            Cj, cj, sj, Aj = C[j], c[j], s[j], A[j]
            Aj[j] = Cj[j]
            for k in range(j + 1, n):
                v = Cj[k] * (cj * c[k] + sj * s[k])
                Aj[k] = v
                A[k][j] = v
        return A

    # -- kinematics ---------------------------------------------------------
    def forward_kinematics(self, q: Sequence[float]) -> list[float]:
        """Tip pose ``[x, y, phi]`` with ``phi`` the absolute angle of the last link."""
        x = y = a = 0.0
        l = self.l
        for i in range(self.n):
            a += q[i]
            x += l[i] * math.cos(a)
            y += l[i] * math.sin(a)
        return [x, y, a]

    def joint_positions(self, q: Sequence[float]) -> list[tuple[float, float]]:
        """Points of the drawn arm: the base ``(0, 0)``, each joint after it and the tip.

        Returns
        -------
        list of (float, float)
            n + 1 points ``(x, y)`` [m], base first; the last is the tip of
            :meth:`forward_kinematics`.
        """
        x = y = a = 0.0
        points = [(0.0, 0.0)]
        for i in range(self.n):
            a += q[i]
            x += self.l[i] * math.cos(a)
            y += self.l[i] * math.sin(a)
            points.append((x, y))
        return points

    def jacobian(self, q: Sequence[float]) -> list[list[float]]:
        """Task Jacobian ``d(x, y, phi)/dq`` as 3 rows of n entries."""
        return self.kinematics(q)[1]

    def kinematics(self, q: Sequence[float]):
        """``(f(q), J(q))`` computed together (one set of sines and cosines)."""
        n, l = self.n, self.l
        c, s = self._trig(q)
        jx = [0.0] * n
        jy = [0.0] * n
        ax = ay = 0.0
        for k in range(n - 1, -1, -1):
            ax += l[k] * c[k]
            ay += l[k] * s[k]
            jx[k] = -ay
            jy[k] = ax
        phi = 0.0
        for v in q:
            phi += v
        return [ax, ay, phi], [jx, jy, [1.0] * n]

    # -- dynamics -----------------------------------------------------------
    def mass_matrix(self, q: Sequence[float]) -> list[list[float]]:
        """Joint-space inertia matrix ``M(q) = S^T A S`` (n x n)."""
        n = self.n
        A = self._abs_inertia(*self._trig(q))
        # column suffix sums, then row suffix sums
        for row in A:
            for k in range(n - 2, -1, -1):
                row[k] += row[k + 1]
        for j in range(n - 2, -1, -1):
            Aj, Aj1 = A[j], A[j + 1]
            for k in range(n):
                Aj[k] += Aj1[k]
        return A

    def coriolis(self, q: Sequence[float], qd: Sequence[float]) -> list[float]:
        """Centrifugal and Coriolis torques ``h(q, qd)``."""
        c, s = self._trig(q)
        return self._suffix(self._abs_coriolis(c, s, qd))

    def _abs_coriolis(self, c, s, qd):
        n, C = self.n, self._C
        w2 = [0.0] * n
        ad = 0.0
        for i in range(n):
            ad += qd[i]
            w2[i] = ad * ad
        out = [0.0] * n
        for j in range(n):
            Cj, cj, sj = C[j], c[j], s[j]
            acc = 0.0
            for k in range(n):
                if k != j:
                    acc += Cj[k] * (sj * c[k] - cj * s[k]) * w2[k]
            out[j] = acc
        return out

    def gravity(self, q: Sequence[float]) -> list[float]:
        """Gravity torques ``g(q) = dV/dq``."""
        c = self._trig(q)[0]
        gP = self._gP
        return self._suffix([gP[k] * c[k] for k in range(self.n)])

    def _gravity_and_pose_3(self, q: Sequence[float]) -> tuple[list[float], list[float]]:
        """:meth:`_gravity_and_pose_n` unrolled for n = 3."""
        l1, l2, l3 = self.l
        gP1, gP2, gP3 = self._gP
        a1 = q[0]
        a2 = a1 + q[1]
        a3 = a2 + q[2]
        c1, c2, c3 = cos(a1), cos(a2), cos(a3)
        g3 = gP3 * c3
        g2 = gP2 * c2 + g3
        return ([gP1 * c1 + g2, g2, g3],
                [l1 * c1 + l2 * c2 + l3 * c3, l1 * sin(a1) + l2 * sin(a2) + l3 * sin(a3), a3])

    def _gravity_and_pose_n(self, q: Sequence[float]) -> tuple[list[float], list[float]]:
        """``(g(q), f(q))`` from one set of sines and cosines (the hot path of C#1's q2bar).

        Bound as :meth:`gravity_and_pose`, which is the public name.
        """
        n, l, gP = self.n, self.l, self._gP
        g = [0.0] * n
        a = x = y = acc = 0.0
        c = [0.0] * n
        for i in range(n):
            a += q[i]
            ci = math.cos(a)
            si = math.sin(a)
            c[i] = ci
            x += l[i] * ci
            y += l[i] * si
        for k in range(n - 1, -1, -1):
            acc += gP[k] * c[k]
            g[k] = acc
        return g, [x, y, a]

    def gravity_hessian(self, q: Sequence[float]) -> list[list[float]]:
        """``dg/dq`` (symmetric n x n): element (j, m) is ``-sum_{k>=max(j,m)} g0 P_k sin a_k``."""
        s = self._trig(q)[1]
        gP = self._gP
        suf = self._suffix([-gP[k] * s[k] for k in range(self.n)])
        return [[suf[max(j, m)] for m in range(self.n)] for j in range(self.n)]

    def gravity_hessian_bound(self, joints: Sequence[int]) -> float:
        """Upper bound over all configurations of ``||dg_J/dq_J||_2`` for the index set J.

        Each element is bounded by ``g0 sum_{k>=max(j,m)} P_k``; the Frobenius norm of
        that bound matrix bounds the spectral norm (exact for a single joint).
        """
        suf = self._suffix(list(self._gP))
        return math.sqrt(sum(suf[max(j, m)] ** 2 for j in joints for m in joints))

    def gravity_jacobian(self, q: Sequence[float], joints: Sequence[int]) -> list[list[float]]:
        """``dg_j/dq_k`` for j, k in ``joints`` (0-based) at ``q``."""
        H = self.gravity_hessian(q)
        return [[H[j][k] for k in joints] for j in joints]

    def kinetic_energy(self, q: Sequence[float], qd: Sequence[float]) -> float:
        c, s = self._trig(q)
        A = self._abs_inertia(c, s)
        ad = []
        acc = 0.0
        for v in qd:
            acc += v
            ad.append(acc)
        return 0.5 * sum(ad[j] * A[j][k] * ad[k] for j in range(self.n) for k in range(self.n))

    def potential_energy(self, q: Sequence[float]) -> float:
        """Gravity potential ``V(q) = g0 sum_i m_i y_ci`` (zero with all links horizontal)."""
        s = self._trig(q)[1]
        return sum(self._gP[k] * s[k] for k in range(self.n))

    def energy(self, q: Sequence[float], qd: Sequence[float]) -> float:
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

    def _forward_dynamics_3(self, q: Sequence[float], qd: Sequence[float],
                            tau: Sequence[float]) -> list[float]:
        """:meth:`_forward_dynamics_n` unrolled for n = 3 (same formulas, same order of terms)."""
        (C11, C12, C13), (_, C22, C23), (_, _, C33) = self._C
        gP1, gP2, gP3 = self._gP
        a1 = q[0]
        a2 = a1 + q[1]
        a3 = a2 + q[2]
        c1, s1, c2, s2, c3, s3 = cos(a1), sin(a1), cos(a2), sin(a2), cos(a3), sin(a3)
        w1 = qd[0]
        w2 = w1 + qd[1]
        w3 = w2 + qd[2]
        w1, w2, w3 = w1 * w1, w2 * w2, w3 * w3
        c12 = c1 * c2 + s1 * s2
        c13 = c1 * c3 + s1 * s3
        c23 = c2 * c3 + s2 * s3
        s12 = s1 * c2 - c1 * s2          # sin(a1 - a2)
        s13 = s1 * c3 - c1 * s3
        s23 = s2 * c3 - c2 * s3
        r1 = tau[0] - tau[1] - gP1 * c1 - C12 * s12 * w2 - C13 * s13 * w3
        r2 = tau[1] - tau[2] - gP2 * c2 + C12 * s12 * w1 - C23 * s23 * w3
        r3 = tau[2] - gP3 * c3 + C13 * s13 * w1 + C23 * s23 * w2
        A12, A13, A23 = C12 * c12, C13 * c13, C23 * c23
        # Cholesky of A = L L^T
        L11 = sqrt(C11)
        L21 = A12 / L11
        L31 = A13 / L11
        L22 = sqrt(C22 - L21 * L21)
        L32 = (A23 - L31 * L21) / L22
        L33 = sqrt(C33 - L31 * L31 - L32 * L32)
        y1 = r1 / L11
        y2 = (r2 - L21 * y1) / L22
        y3 = (r3 - L31 * y1 - L32 * y2) / L33
        x3 = y3 / L33
        x2 = (y2 - L32 * x3) / L22
        x1 = (y1 - L21 * x2 - L31 * x3) / L11
        return [x1, x2 - x1, x3 - x2]

    def _forward_dynamics_n(self, q: Sequence[float], qd: Sequence[float],
                            tau: Sequence[float]) -> list[float]:
        """Joint accelerations from ``M qdd + h + g = tau`` (any n).

        Bound as :meth:`forward_dynamics`, which is the public name.
        """
        n, C, gP = self.n, self._C, self._gP
        c, s = self._trig(q)
        # right-hand side in absolute coordinates: Q - s - G, Q = S^-T tau
        w2 = [0.0] * n
        ad = 0.0
        for i in range(n):
            ad += qd[i]
            w2[i] = ad * ad
        rhs = [0.0] * n
        for j in range(n):
            Cj, cj, sj = C[j], c[j], s[j]
            acc = tau[j] - (tau[j + 1] if j + 1 < n else 0.0) - gP[j] * cj
            for k in range(n):
                if k != j:
                    acc -= Cj[k] * (sj * c[k] - cj * s[k]) * w2[k]
            rhs[j] = acc
        # Cholesky solve of A add = rhs (A symmetric positive definite)
        L = [[0.0] * n for _ in range(n)]
        for j in range(n):
            Cj, cj, sj, Lj = C[j], c[j], s[j], L[j]
            for k in range(j + 1):
                a_jk = Cj[k] * (cj * c[k] + sj * s[k]) if k != j else Cj[j]
                Lk = L[k]
                for p in range(k):
                    a_jk -= Lj[p] * Lk[p]
                Lj[k] = math.sqrt(a_jk) if k == j else a_jk / Lk[k]
        y = [0.0] * n
        for j in range(n):
            acc = rhs[j]
            Lj = L[j]
            for p in range(j):
                acc -= Lj[p] * y[p]
            y[j] = acc / Lj[j]
        for j in range(n - 1, -1, -1):
            acc = y[j]
            for p in range(j + 1, n):
                acc -= L[p][j] * y[p]
            y[j] = acc / L[j][j]
        # back to relative accelerations: qdd = S^-1 add
        qdd = [y[0]] + [y[j] - y[j - 1] for j in range(1, n)]
        return qdd

    def _rk4_step_n(self, q: Sequence[float], qd: Sequence[float], tau: Sequence[float],
                    dt: float) -> tuple[list[float], list[float]]:
        """One classic RK4 step of length ``dt`` with ``tau`` held constant (zero-order hold).

        Bound as :meth:`rk4_step`, which is the public name.
        """
        fd = self.forward_dynamics
        return rk4(lambda qs, vs: fd(qs, vs, tau), q, qd, dt)

    def _rk4_step_3(self, q: Sequence[float], qd: Sequence[float], tau: Sequence[float],
                    dt: float) -> tuple[list[float], list[float]]:
        """:meth:`_rk4_step_n` unrolled for n = 3 (same stages, same order of operations)."""
        fd = self._forward_dynamics_3
        h2 = 0.5 * dt
        q0, q1, q2 = q
        v0, v1, v2 = qd
        a0, a1, a2 = fd(q, qd, tau)
        p0, p1, p2 = q0 + h2 * v0, q1 + h2 * v1, q2 + h2 * v2
        w0, w1, w2 = v0 + h2 * a0, v1 + h2 * a1, v2 + h2 * a2
        b0, b1, b2 = fd((p0, p1, p2), (w0, w1, w2), tau)
        r0, r1, r2 = q0 + h2 * w0, q1 + h2 * w1, q2 + h2 * w2
        x0, x1, x2 = v0 + h2 * b0, v1 + h2 * b1, v2 + h2 * b2
        c0, c1, c2 = fd((r0, r1, r2), (x0, x1, x2), tau)
        s0, s1, s2 = q0 + dt * x0, q1 + dt * x1, q2 + dt * x2
        y0, y1, y2 = v0 + dt * c0, v1 + dt * c1, v2 + dt * c2
        d0, d1, d2 = fd((s0, s1, s2), (y0, y1, y2), tau)
        d6 = dt / 6.0
        return ([q0 + d6 * (v0 + 2.0 * (w0 + x0) + y0), q1 + d6 * (v1 + 2.0 * (w1 + x1) + y1),
                 q2 + d6 * (v2 + 2.0 * (w2 + x2) + y2)],
                [v0 + d6 * (a0 + 2.0 * (b0 + c0) + d0), v1 + d6 * (a1 + 2.0 * (b1 + c1) + d1),
                 v2 + d6 * (a2 + 2.0 * (b2 + c2) + d2)])

"""C#1: Cartesian compliance control through virtual coordinates ``q_v`` (Sections V and VI)."""

from __future__ import annotations

import math
from typing import Sequence

from ..parameters import per_joint
from .linalg import solve_small
from .parameters import CONTROL_PARAMETERS
from .qbar import QuasiStaticEstimate
from .task import compliance_torques, task_error
from .wave import effective_stiffness

__all__ = ["ComplianceController", "solve_small"]


class ComplianceController:
    """C#1's compliance controller, one sample at a time.

    Inputs per sample: C#1's joint angles ``q1`` and velocities ``q1dot`` (measured) and the
    received wave ``v_v``. Outputs: C#1's torques ``tau_1`` and the wave ``u_v`` to send.

    Section V ("V"): ``q_v`` has the virtual inertia ``M_v``; per sample (SPEC section 4)
    q2bar (17), (20), (11), (12), then (4) integrated semi-implicitly.
    Section VI ("VI"): no virtual inertia; (25), (24), (23), (12), then ``q_v += dt q_v_dot``.

    The task space is the model's (`plant.robot`): ``(x, y, phi)`` for the planar arm, the
    tip's pose in SE(3) for a spatial robot (SPEC section 11: ``J`` of 6 rows, the error of
    `controllers.task.task_error`); the formulas are the same with ``J`` of ``task_size`` rows.

    Parameters
    ----------
    model : robot model (`plant.robot`)
        The controller's model of the robot (may differ from the plant's).
    c1, c2 : tuple of int
        0-based indices of C#1's and C#2's joints.
    design : {"V", "VI"}
    Kd, Dd : sequence of task_size floats
        Diagonal Cartesian stiffness and damping.
    r_d : sequence of floats
        Target pose (``(x, y, phi)``, or 12 numbers of a spatial pose).
    b, T_d, K : float (b, K: or one per C#2 joint)
        Wave impedance, one-way delay and C#2's PD stiffness (they set ``K_c``).
    M_v : float or one per C#2 joint
        Virtual inertia (Section V only).
    dt : float
        Sample period.
    qv0, qv_dot0 : sequence of float
        Initial virtual coordinates and velocities (see :func:`controllers.start.consistent_start`).
    tau0, u0 : sequence of float, optional
        Outputs before the first sample (fill the delay line of ``u_v`` at start).
    q2bar0 : sequence of float, optional
        Warm start of the first q2bar iteration (default ``qv0``).
    Dq1 : sequence of float, optional
        Local joint damping of C#1's joints (SPEC section 11), ``tau_1 -= D_q1 q1dot``.
    q_check : sequence of float, optional
        The configuration at which a spatial robot's q2bar contraction is checked (its start).
    """

    def __init__(self, model, c1: Sequence[int], c2: Sequence[int], *, design: str,
                 Kd: Sequence[float], Dd: Sequence[float], r_d: Sequence[float], b,
                 T_d: float, K, M_v, dt: float, qv0: Sequence[float],
                 qv_dot0: Sequence[float] | None = None, tau0: Sequence[float] | None = None,
                 u0: Sequence[float] | None = None, q2bar0: Sequence[float] | None = None,
                 qbar_tol: float = 1e-12, qbar_max_iter: int = 100,
                 Dq1: Sequence[float] | None = None, q_check: Sequence[float] | None = None):
        P = CONTROL_PARAMETERS
        self.design = P["design"].validate(design, "C#1")
        self.model = model
        self.c1, self.c2 = tuple(c1), tuple(c2)
        n1, n2 = len(self.c1), len(self.c2)
        m = self.m = model.task_size
        self.Kd = list(P["Kd"].validate(Kd, "C#1", m))
        self.Dd = list(P["Dd"].validate(Dd, "C#1", m))
        self.r_d = [float(x) for x in r_d]
        model.check_vector("r_d", self.r_d, model.pose_size)
        self.b = per_joint(P["b"].validate(b, "C#1", n2), n2)
        self.T_d = P["T_d"].validate(T_d, "C#1")
        self.K = per_joint(P["K"].validate(K, "C#1", n2), n2)
        self.M_v = per_joint(P["M_v"].validate(M_v, "C#1", n2), n2)
        self.dt = P["dt"].validate(dt, "C#1")
        self.Kc = [effective_stiffness(self.T_d, bi, Ki) for bi, Ki in zip(self.b, self.K)]
        self.qbar = QuasiStaticEstimate(model, self.c1, self.c2, self.Kc,
                                        P["qbar_tol"].validate(qbar_tol, "C#1"),
                                        P["qbar_max_iter"].validate(qbar_max_iter, "C#1"),
                                        q_check=q_check)
        model.check_vector("qv0", qv0, n2)
        self.qv = [float(x) for x in qv0]
        self.qv_dot = [float(x) for x in qv_dot0] if qv_dot0 is not None else [0.0] * n2
        model.check_vector("qv_dot0", self.qv_dot, n2)
        self.q2bar = [float(x) for x in (q2bar0 if q2bar0 is not None else qv0)]
        self.Dq1 = [float(x) for x in Dq1] if Dq1 is not None and any(Dq1) else None
        self._r = [math.sqrt(2.0 * x) for x in self.b]
        self._q = [0.0] * model.n
        self._qd = [0.0] * model.n
        # outputs and diagnostics of the latest sample
        self.tau = [float(x) for x in tau0] if tau0 is not None else [0.0] * n1
        self.u = [float(x) for x in u0] if u0 is not None else [0.0] * n2
        self.qv_used = list(self.qv)
        self.qv_dot_used = list(self.qv_dot)
        self.tau_v2 = [0.0] * n2
        self.e_fig = [0.0] * m
        self.e_ctrl = [0.0] * m
        self.power = 0.0
        self._step = self._step_v if self.design == "V" else self._step_vi

    def step(self, q1: Sequence[float], q1dot: Sequence[float], v_v: Sequence[float]):
        """One sample; returns ``(tau_1, u_v)`` and updates the diagnostics attributes."""
        return self._step(q1, q1dot, v_v)

    # -- shared part: steps 1-2 of SPEC section 4 ---------------------------------
    def _common(self, q1, q1dot):
        model, c1, c2 = self.model, self.c1, self.c2
        q, qd = self._q, self._qd
        for i, j in enumerate(c1):
            q[j] = q1[i]
            qd[j] = q1dot[i]
        qv = self.qv
        for i, j in enumerate(c2):
            q[j] = qv[i]
        # q2bar (17), with g and f at (q1, q2bar) from the same evaluation; warm start: the
        # previous q2bar moved with q_v (dq2bar/dq_v = (1 + K_c^-1 dg2/dq2)^-1, about 1)
        prev, used = self.q2bar, self.qv_used
        x0 = [prev[i] + qv[i] - used[i] for i in range(len(prev))]
        q2bar, gbar, ft = self.qbar.solve_with_gravity(q1, qv, x0)
        self.q2bar = q2bar
        fb, J = model.kinematics(q)
        r_d = self.r_d
        e = task_error(r_d, fb)
        self.e_ctrl = e
        self.e_fig = task_error(r_d, ft)
        self.qv_used = list(qv)
        return q, qd, gbar, J, e

    def _damped(self, tau1, q1dot):
        """C#1's torques with its local joint damping (none: as they are)."""
        Dq = self.Dq1
        if Dq is None:
            return tau1
        return [tau1[i] - Dq[i] * q1dot[i] for i in range(len(tau1))]

    def _step_v(self, q1, q1dot, v_v):
        c1, c2, r, Kd, Dd = self.c1, self.c2, self._r, self.Kd, self.Dd
        b = self.b
        q, qd, gbar, J, e = self._common(q1, q1dot)
        qvd = self.qv_dot
        for i, j in enumerate(c2):
            qd[j] = qvd[i]
        # (20): [tau_1; tau_v1] = gbar - Jbar^T D_d Jbar [q1dot; qv_dot] + Jbar^T K_d (r_d - fbar)
        tau_full = compliance_torques(J, qd, e, Kd, Dd, gbar)
        tau1 = self._damped([tau_full[j] for j in c1], q1dot)
        n2 = len(c2)
        tv2 = [0.0] * n2
        u = [0.0] * n2
        power = 0.0
        M_v, dt = self.M_v, self.dt
        qv = self.qv
        self.qv_dot_used = list(qvd)
        new_qvd = [0.0] * n2
        for i, j in enumerate(c2):
            t2 = b[i] * qvd[i] - r[i] * v_v[i]                     # (11)
            tv2[i] = t2
            u[i] = (b[i] * qvd[i] + t2) / r[i]                     # (12)
            power += t2 * qvd[i]
            new_qvd[i] = qvd[i] + dt * (1.0 / M_v[i]) * (tau_full[j] - t2)   # (4), semi-implicit
        for i in range(n2):
            qv[i] += dt * new_qvd[i]
        self.qv_dot = new_qvd
        self.tau, self.u, self.tau_v2, self.power = tau1, u, tv2, power
        return tau1, u

    def _step_vi(self, q1, q1dot, v_v):
        c1, c2, r, Kd, Dd = self.c1, self.c2, self._r, self.Kd, self.Dd
        b = self.b
        q, qd, gbar, J, e = self._common(q1, q1dot)
        rows = range(self.m)
        # task velocity produced by C#1's joints, and s = Jbar^T K_d (r_d - fbar)
        kd = []                 # K_d e - D_d J_1 q1dot, per task row
        for k in rows:
            Jk = J[k]
            v = 0.0
            for i, j in enumerate(c1):
                v += Jk[j] * q1dot[i]
            kd.append(Kd[k] * e[k] - Dd[k] * v)
        n2 = len(c2)
        # (25): qv_dot = (b I + Dbar_22)^-1 (sqrt(2b) v_v + gbar_2 + s_2 - Dbar_21 q1dot)
        base = []
        for j in c2:
            acc = gbar[j]
            for k in rows:
                acc += J[k][j] * kd[k]
            base.append(acc)
        rhs = [r[i] * v_v[i] + base[i] for i in range(n2)]
        A = []
        for a, ja in enumerate(c2):
            row = []
            for c, jc in enumerate(c2):
                acc = b[a] if a == c else 0.0
                for k in rows:
                    acc += Dd[k] * J[k][ja] * J[k][jc]
                row.append(acc)
            A.append(row)
        qvd = solve_small(A, rhs)
        # (24): tau_v2 = gbar_2 + s_2 - Dbar_21 q1dot - Dbar_22 qv_dot
        ex = []                 # D_d J_2 qv_dot, per task row
        for k in rows:
            Jk = J[k]
            v = 0.0
            for i, j in enumerate(c2):
                v += Jk[j] * qvd[i]
            ex.append(Dd[k] * v)
        tv2 = []
        for i, j in enumerate(c2):
            acc = J[0][j] * ex[0]
            for k in range(1, self.m):
                acc += J[k][j] * ex[k]
            tv2.append(base[i] - acc)
        # (23): tau_1 = gbar_1 + s_1 - Dbar_11 q1dot - Dbar_12 qv_dot
        tau1 = []
        for j in c1:
            acc = gbar[j]
            for k in rows:
                acc += J[k][j] * (kd[k] - ex[k])
            tau1.append(acc)
        tau1 = self._damped(tau1, q1dot)
        u = [(b[i] * qvd[i] + tv2[i]) / r[i] for i in range(n2)]       # (12)
        power = 0.0
        qv, dt = self.qv, self.dt
        for i in range(n2):
            power += tv2[i] * qvd[i]
            qv[i] += dt * qvd[i]
        self.qv_dot = qvd
        self.qv_dot_used = qvd
        self.tau, self.u, self.tau_v2, self.power = tau1, u, tv2, power
        return tau1, u

    # -- state ----------------------------------------------------------------
    def get_state(self):
        """The whole state, as an immutable tuple (restoring it replays bit for bit)."""
        return (tuple(self.qv), tuple(self.qv_dot), tuple(self.q2bar), tuple(self.tau),
                tuple(self.u), tuple(self.qv_used), tuple(self.qv_dot_used), tuple(self.tau_v2),
                tuple(self.e_fig), tuple(self.e_ctrl), self.power)

    def set_state(self, state) -> None:
        (qv, qvd, q2bar, tau, u, qv_used, qvd_used, tv2, e_fig, e_ctrl, power) = state
        self.qv, self.qv_dot, self.q2bar = list(qv), list(qvd), list(q2bar)
        self.tau, self.u, self.qv_used, self.qv_dot_used = list(tau), list(u), list(qv_used), list(qvd_used)
        self.tau_v2, self.e_fig, self.e_ctrl, self.power = list(tv2), list(e_fig), list(e_ctrl), power

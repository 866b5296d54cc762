"""C#2: the joint-side half of the basic wave teleoperator (eqs. 9, 10, corrected 13)."""

from __future__ import annotations

import math
from typing import Sequence

from ..parameters import per_joint

__all__ = ["WaveJointController"]


class WaveJointController:
    """PD coupling of the real joints ``q2`` to the wave channel, one sample at a time.

    Per sample, with inputs ``q2, q2dot`` (measured) and ``u_2`` (received wave)::

        (10) q2d_dot = (b + B)^-1 (sqrt(2b) u_2 + B q2dot + K (q2 - q2d))
        (9)  tau_2   = -K (q2 - q2d) - B (q2dot - q2d_dot)
        (13) v_2     = (b q2d_dot - tau_2) / sqrt(2b)     (corrected: q2d_dot, not q2dot)
             q2d    += dt q2d_dot

    Parameters
    ----------
    b, K, B : float or sequence of float
        Wave impedance [Nms/rad], PD stiffness [Nm/rad] and damping [Nms/rad]: one value for
        every C#2 joint, or one per joint (N s/m, N/m for a prismatic joint).
    dt : float
        Sample period [s].
    q2d0 : sequence of float
        Initial integrator state (``q2 + K^-1 g_2`` for a consistent start).
    tau0, v0 : sequence of float, optional
        Outputs before the first sample (``g_2`` and ``-g_2/sqrt(2b)`` at equilibrium); they
        fill the delay line of ``v_2`` at start. Default zeros.
    Dq : sequence of float, optional
        Local joint damping (SPEC section 11): the applied torque is ``tau_2 - D_q q2dot``,
        while (10) and (13) keep the PD coupling torque (9). None: none.
    """

    __slots__ = ("b", "K", "B", "Dq", "dt", "n", "q2d", "_r", "_inv", "q2d_used", "q2d_dot",
                 "tau", "v", "power")

    def __init__(self, b, K, B, dt: float, q2d0: Sequence[float],
                 tau0: Sequence[float] | None = None, v0: Sequence[float] | None = None,
                 Dq: Sequence[float] | None = None):
        self.n = len(q2d0)
        self.b, self.K, self.B = (per_joint(x, self.n) for x in (b, K, B))
        self.dt = float(dt)
        self.Dq = [float(x) for x in Dq] if Dq is not None and any(Dq) else None
        self.q2d = [float(x) for x in q2d0]
        self._r = [math.sqrt(2.0 * x) for x in self.b]
        self._inv = [1.0 / (x + y) for x, y in zip(self.b, self.B)]
        # outputs of the latest sample
        self.q2d_used = list(self.q2d)
        self.q2d_dot = [0.0] * self.n
        self.tau = [float(x) for x in tau0] if tau0 is not None else [0.0] * self.n
        self.v = [float(x) for x in v0] if v0 is not None else [0.0] * self.n
        self.power = 0.0

    def step(self, q2: Sequence[float], q2dot: Sequence[float], u2: Sequence[float]):
        """One sample; returns ``(tau_2, v_2)`` and updates the diagnostics attributes."""
        b, K, B, r, inv, dt = self.b, self.K, self.B, self._r, self._inv, self.dt
        q2d = self.q2d
        tau = [0.0] * self.n
        v = [0.0] * self.n
        qdd = [0.0] * self.n
        power = 0.0
        for i in range(self.n):
            e = q2[i] - q2d[i]
            xd = inv[i] * (r[i] * u2[i] + B[i] * q2dot[i] + K[i] * e)
            t = -K[i] * e - B[i] * (q2dot[i] - xd)
            tau[i] = t
            v[i] = (b[i] * xd - t) / r[i]
            qdd[i] = xd
            power += t * xd
        if self.Dq is not None:
            Dq = self.Dq
            tau = [tau[i] - Dq[i] * q2dot[i] for i in range(self.n)]
        self.q2d_used = list(q2d)
        for i in range(self.n):
            q2d[i] += dt * qdd[i]
        self.q2d_dot, self.tau, self.v, self.power = qdd, tau, v, power
        return tau, v

    def get_state(self):
        """The whole state, as an immutable tuple (restoring it replays bit for bit)."""
        return (tuple(self.q2d), tuple(self.q2d_used), tuple(self.q2d_dot), tuple(self.tau),
                tuple(self.v), self.power)

    def set_state(self, state) -> None:
        q2d, used, qdd, tau, v, power = state
        self.q2d = list(q2d)
        self.q2d_used, self.q2d_dot, self.tau, self.v = list(used), list(qdd), list(tau), list(v)
        self.power = power

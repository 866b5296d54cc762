"""C#2: the joint-side half of the basic wave teleoperator (eqs. 9, 10, corrected 13)."""

from __future__ import annotations

import math
from typing import Sequence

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
    b, K, B : float
        Wave impedance [Nms/rad], PD stiffness [Nm/rad] and damping [Nms/rad] (same on every
        C#2 joint).
    dt : float
        Sample period [s].
    q2d0 : sequence of float
        Initial integrator state (``q2 + K^-1 g_2`` for a consistent start).
    tau0, v0 : sequence of float, optional
        Outputs before the first sample (``g_2`` and ``-g_2/sqrt(2b)`` at equilibrium); they
        fill the delay line of ``v_2`` at start. Default zeros.
    """

    __slots__ = ("b", "K", "B", "dt", "n", "q2d", "_r", "_inv", "q2d_used", "q2d_dot", "tau",
                 "v", "power")

    def __init__(self, b: float, K: float, B: float, dt: float, q2d0: Sequence[float],
                 tau0: Sequence[float] | None = None, v0: Sequence[float] | None = None):
        self.b, self.K, self.B, self.dt = float(b), float(K), float(B), float(dt)
        self.n = len(q2d0)
        self.q2d = [float(x) for x in q2d0]
        self._r = math.sqrt(2.0 * self.b)
        self._inv = 1.0 / (self.b + self.B)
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
            xd = inv * (r * u2[i] + B * q2dot[i] + K * e)
            t = -K * e - B * (q2dot[i] - xd)
            tau[i] = t
            v[i] = (b * xd - t) / r
            qdd[i] = xd
            power += t * xd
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

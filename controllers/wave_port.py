"""The wave port: a joint controller that was not written for wave variables (a user's PD, an FMU
from another tool) on the C#2 side of the wave channel, in place of C#2's own equations.

C#2's port of the channel (SPEC 4) has velocity ``q2d_dot`` and force ``tau_2``: the wave
transform gives ``u_2 = (b q2d_dot + tau_2)/sqrt(2b)`` and (13) ``v_2 = (b q2d_dot - tau_2)/
sqrt(2b)``, and C#2 solves its PD law (9) together with them, eq. (10). A controller of its own
cannot be solved together with the port: it runs after the port, at the same sample, with the
port's reference ``q_ref = q2d``, ``qd_ref = q2d_dot``, and the port learns its torque one sample
later. If the controller's torque depends on its reference velocity with slope ``B`` (a PD's
damping ``B (qd_ref - qd)``), the port accounts for that slope, per sample, with inputs ``u_2``
(received) and ``tau`` (the controller's torque of the previous sample)::

    q2d_dot = (sqrt(2b) u_2 + B q2d_dot_prev - tau) / (b + B)
    tau_w   = tau + B (q2d_dot - q2d_dot_prev)      (the torque with this sample's velocity)
    v_2     = (b q2d_dot - tau_w) / sqrt(2b)        (13)
    P_port  = tau_w . q2d_dot                       (the power leaving the channel)
    q_ref   = q2d,  qd_ref = q2d_dot;  then q2d += dt q2d_dot

With a PD ``tau = K (q_ref - q) + B (qd_ref - qd)`` of the port's B this is C#2's (10) with the
joint measured one sample (0.1 ms) earlier, and (9) exactly. The port is lossless: ``|u_2|^2/2 -
|v_2|^2/2 = P_port`` at every sample, so the channel energy of section 7 is the same formula as
with C#2. ``B = 0`` for a controller without a reference velocity (its torque taken as it is).
Without the slope the one sample between port and controller closes an algebraic loop of gain
``B/b`` per sample: unstable for ``B > b``.
"""

from __future__ import annotations

import math
from typing import Sequence

from ..parameters import per_joint

__all__ = ["WavePort"]


class WavePort:
    """The wave port of one computer's joints, one sample at a time.

    Parameters
    ----------
    b : float or sequence of float
        Wave impedance [Nms/rad] (one value for every joint, or one per joint).
    B : float or sequence of float
        Slope of the controller's torque in its reference velocity [Nms/rad] (a PD's damping;
        0 if it takes none; one value, or one per joint).
    dt : float
        Sample period [s].
    q2d0 : sequence of float
        The reference position at the start (``q2 + K^-1 g_2`` for a consistent start with a
        PD of stiffness K).
    v0 : sequence of float, optional
        The wave before the first sample (``-g_2/sqrt(2b)`` at equilibrium). Default zeros.
    """

    __slots__ = ("b", "B", "dt", "n", "q2d", "q2d_used", "q2d_dot", "v", "power", "_r", "_inv")

    def __init__(self, b, B, dt: float, q2d0: Sequence[float],
                 v0: Sequence[float] | None = None):
        self.n = len(q2d0)
        self.b, self.B = per_joint(b, self.n), per_joint(B, self.n)
        self.dt = float(dt)
        self.q2d = [float(x) for x in q2d0]
        self._r = [math.sqrt(2.0 * x) for x in self.b]
        self._inv = [1.0 / (x + y) for x, y in zip(self.b, self.B)]
        self.q2d_used = list(self.q2d)
        self.q2d_dot = [0.0] * self.n
        self.v = [float(x) for x in v0] if v0 is not None else [0.0] * self.n
        self.power = 0.0

    def step(self, u2: Sequence[float], tau: Sequence[float]) -> list[float]:
        """One sample (``tau``: the controller's torque of the previous sample); returns
        ``v_2`` and updates ``q2d_used`` (this sample's reference position), ``q2d_dot``,
        ``power`` and ``q2d``."""
        b, B, r, inv, dt = self.b, self.B, self._r, self._inv, self.dt
        q2d, before = self.q2d, self.q2d_dot
        v = [0.0] * self.n
        qdd = [0.0] * self.n
        power = 0.0
        for i in range(self.n):
            xd = inv[i] * (r[i] * u2[i] + B[i] * before[i] - tau[i])
            t = tau[i] + B[i] * (xd - before[i])
            v[i] = (b[i] * xd - t) / r[i]
            qdd[i] = xd
            power += t * xd
        self.q2d_used = list(q2d)
        for i in range(self.n):
            q2d[i] += dt * qdd[i]
        self.q2d_dot, self.v, self.power = qdd, v, power
        return v

    def get_state(self):
        """The whole state, as an immutable tuple (restoring it replays bit for bit)."""
        return (tuple(self.q2d), tuple(self.q2d_used), tuple(self.q2d_dot), tuple(self.v),
                self.power)

    def set_state(self, state) -> None:
        q2d, used, qdd, v, power = state
        self.q2d, self.q2d_used, self.q2d_dot, self.v = list(q2d), list(used), list(qdd), list(v)
        self.power = power

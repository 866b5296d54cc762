"""Consistent start at static equilibrium (SPEC section 5)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from ..parameters import per_joint

from .wave import ChannelEnergy, effective_stiffness

__all__ = ["ConsistentStart", "consistent_start", "series_spring_offset"]


@dataclass(frozen=True)
class ConsistentStart:
    """Initial values that make the whole loop sit still at ``q0`` until the target steps.

    All vectors are tuples; ``*_1`` over C#1's joints, ``*_2`` and ``qv*`` over C#2's.
    """

    g: tuple[float, ...]          #: g(q0), the equilibrium torque of every joint
    tau1: tuple[float, ...]       #: C#1's torques before the first sample, g_1(q0)
    tau2: tuple[float, ...]       #: C#2's torques before the first sample, g_2(q0)
    q2d: tuple[float, ...]        #: C#2's integrator, q2 + K^-1 g_2
    qv: tuple[float, ...]         #: virtual coordinates, q2 + K_c^-1 g_2
    qv_dot: tuple[float, ...]     #: zero
    u_v: tuple[float, ...]        #: forward wave g_2 / sqrt(2b): fills the line C#1 -> C#2
    v_2: tuple[float, ...]        #: return wave -g_2 / sqrt(2b): fills the line C#2 -> C#1
    Kc: tuple[float, ...]         #: effective stiffness (T_d/b + 1/K)^-1 per C#2 joint
    E0: float                     #: energy stored in the filled lines, N dt (|u|^2 + |v|^2)/2


def consistent_start(model, q0: Sequence[float], c1: Sequence[int],
                     c2: Sequence[int], *, b, K, T_d: float, dt: float) -> ConsistentStart:
    """Static-equilibrium initial values for the wave-variable loop, from the model at ``q0``
    (``b`` and ``K``: one value for every C#2 joint, or one per joint).

    C#1 cannot measure ``q2``: these values are computed once at set-up and passed in as
    parameters. An inconsistent start leaves a permanent offset of exactly the inconsistency.
    """
    model.check_vector("q0", q0)
    g = model.gravity(q0)
    g2 = [g[j] for j in c2]
    b, K = per_joint(b, len(c2)), per_joint(K, len(c2))
    Kc = tuple(effective_stiffness(T_d, bi, Ki) for bi, Ki in zip(b, K))
    r = [math.sqrt(2.0 * bi) for bi in b]
    u = tuple(x / ri for x, ri in zip(g2, r))
    v = tuple(-x / ri for x, ri in zip(g2, r))
    N = round(T_d / dt)
    return ConsistentStart(
        g=tuple(g), tau1=tuple(g[j] for j in c1), tau2=tuple(g2),
        q2d=tuple(q0[j] + x / Ki for j, x, Ki in zip(c2, g2, K)),
        qv=tuple(q0[j] + x / Kci for j, x, Kci in zip(c2, g2, Kc)),
        qv_dot=tuple(0.0 for _ in c2), u_v=u, v_2=v, Kc=Kc,
        E0=ChannelEnergy.initial(dt, N, u, v))


def series_spring_offset(model, q: Sequence[float], c2: Sequence[int], Kc) -> list[float]:
    """Static ``q_v - q2 = K_c^-1 g_2(q)`` (Sec. V, eq. 17): the sag of C#2's joints at rest
    (``Kc`` one value, or one per C#2 joint)."""
    g = model.gravity(q)
    Kc = per_joint(Kc, len(c2))
    return [g[j] / k for j, k in zip(c2, Kc)]

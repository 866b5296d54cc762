"""Wave variables (eqs. 5-8) and the energy bookkeeping of the wave channel (SPEC section 7)."""

from __future__ import annotations

import math
from typing import Sequence

__all__ = ["to_waves", "from_waves", "wave_power", "effective_stiffness", "ChannelEnergy",
           "stored_energy"]


def to_waves(b: float, xd: Sequence[float], F: Sequence[float]) -> tuple[list[float], list[float]]:
    """(5), (6): ``u = (b xd + F)/sqrt(2b)``, ``v = (b xd - F)/sqrt(2b)``."""
    r = math.sqrt(2.0 * b)
    return ([(b * x + f) / r for x, f in zip(xd, F)], [(b * x - f) / r for x, f in zip(xd, F)])


def from_waves(b: float, u: Sequence[float], v: Sequence[float]) -> tuple[list[float], list[float]]:
    """(7), (8): ``xd = (u + v)/sqrt(2b)``, ``F = sqrt(b/2) (u - v)``."""
    r = math.sqrt(2.0 * b)
    h = math.sqrt(b / 2.0)
    return ([(a + c) / r for a, c in zip(u, v)], [h * (a - c) for a, c in zip(u, v)])


def wave_power(u: Sequence[float], v: Sequence[float]) -> float:
    """Power into a port in wave form, ``|u|^2/2 - |v|^2/2`` (equals ``F . xd``)."""
    return 0.5 * (sum(x * x for x in u) - sum(x * x for x in v))


def effective_stiffness(T_d: float, b: float, K: float) -> float:
    """Steady-state stiffness of the wave teleoperator, ``K_c = (T_d/b + 1/K)^-1`` (Sec. V)."""
    return 1.0 / (T_d / b + 1.0 / K)


def stored_energy(dt: float, forward: Sequence[Sequence[float]],
                  backward: Sequence[Sequence[float]]) -> float:
    """Energy held in the two delay lines: ``dt/2`` times the sum of all squared waves in transit."""
    return 0.5 * dt * (sum(x * x for w in forward for x in w) + sum(x * x for w in backward for x in w))


class ChannelEnergy:
    """Running energy of the wave channel from the power at its two ports.

    ``E[k] = E0 + sum_{j<=k} dt (tau_v2 . qv_dot - tau_2 . q2d_dot)``: power entering at the
    C#1 port minus power leaving at the C#2 port. With ``E0`` the energy initially stored in
    the delay lines, ``E`` equals the energy stored in the lines after each sample and is never
    negative: the channel is passive. The paper's misprinted (13) breaks this.
    """

    __slots__ = ("dt", "E0", "E")

    def __init__(self, dt: float, E0: float = 0.0):
        self.dt = float(dt)
        self.E0 = float(E0)
        self.E = self.E0

    def reset(self) -> None:
        self.E = self.E0

    def update(self, power_in: float, power_out: float) -> float:
        self.E += self.dt * (power_in - power_out)
        return self.E

    def get_state(self) -> float:
        """The stored energy E (restoring it replays bit for bit)."""
        return self.E

    def set_state(self, E: float) -> None:
        self.E = E

    @staticmethod
    def initial(dt: float, n_delay: int, u0: Sequence[float], v0: Sequence[float]) -> float:
        """Energy in lines filled with ``n_delay`` copies of the initial waves ``u0`` and ``v0``."""
        return 0.5 * dt * n_delay * (sum(x * x for x in u0) + sum(x * x for x in v0))

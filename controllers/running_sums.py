"""The core's running sums on m samples at once: the channel energy (`ChannelEnergy`) and the
environment's port energy (`plant.environment.PortEnergy`) updated from numpy arrays, for the
engine's blocks of samples (`cosim.blocks`).

Each gives the same numbers as m calls of the per-sample ``update``: the same products and
differences elementwise, each step's work summed over the axes in the same order from 0, then
one running sum in order (``numpy.add.accumulate`` adds left to right, unlike ``sum``'s pairwise
reduction). Nothing an FMU carries imports this module (numpy is not among what it carries).
"""

from __future__ import annotations

import numpy as np

__all__ = ["channel_energy_block", "port_energy_block"]


def _running(start: float, increments: np.ndarray) -> np.ndarray:
    """``start + increments[0]``, then ``+ increments[1]``..., left to right."""
    steps = np.empty(len(increments) + 1)
    steps[0] = start
    steps[1:] = increments
    return np.add.accumulate(steps)[1:]


def channel_energy_block(acc, power_in: np.ndarray, power_out: np.ndarray) -> np.ndarray:
    """`ChannelEnergy.update` on m samples: the energy after each; ``acc`` is left as after m
    calls."""
    energy = _running(acc.get_state(), acc.dt * (power_in - power_out))
    if len(energy):
        acc.set_state(float(energy[-1]))
    return energy


def port_energy_block(acc, F: np.ndarray, r: np.ndarray) -> np.ndarray:
    """`PortEnergy.update` on m samples ((m, n) wrenches and poses): ``E_env`` after each;
    ``acc`` is left as after m calls (the first sample of a run does no work)."""
    m = len(F)
    if m == 0:
        return np.empty(0)
    E, F_prev, r_prev = acc.get_state()
    work = np.zeros(m)
    if F_prev is None:
        Fs, rs, into = F, r, work[1:]
    else:
        Fs, rs, into = np.vstack([F_prev, F]), np.vstack([r_prev, r]), work
    w = Fs[:-1] if acc.held else (Fs[:-1] + Fs[1:]) * 0.5
    dr = rs[1:] - rs[:-1]
    total = 0.0 + w[:, 0] * dr[:, 0]
    for j in range(1, w.shape[1]):
        total = total + w[:, j] * dr[:, j]
    into[:] = total
    energy = _running(E, work)
    acc.set_state((float(energy[-1]), tuple(float(x) for x in F[-1]),
                   tuple(float(x) for x in r[-1])))
    return energy

"""The running sums on blocks of samples (controllers/running_sums.py) equal the per-sample
updates bit for bit: random powers, wrenches and poses, a block cut at a random place (the state
carried from one block to the next), both couplings of the environment."""

import numpy as np
import pytest

from wavecosim.controllers.running_sums import channel_energy_block, port_energy_block
from wavecosim.controllers.wave import ChannelEnergy
from wavecosim.plant.environment import PortEnergy


@pytest.mark.parametrize("seed", range(8))
def test_channel_energy_on_blocks_equals_its_updates(seed):
    """E after each sample and the final state identical (array_equal, not a tolerance)."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 3000))
    p_in, p_out = rng.normal(size=m) * 10 ** rng.uniform(-3, 3), rng.normal(size=m)
    one, two = ChannelEnergy(1e-4, float(rng.normal())), ChannelEnergy(1e-4, 0.0)
    two.set_state(one.get_state())
    per_sample = [one.update(float(a), float(b)) for a, b in zip(p_in, p_out)]
    cut = int(rng.integers(0, m + 1))
    blocks = np.concatenate([channel_energy_block(two, p_in[:cut], p_out[:cut]),
                             channel_energy_block(two, p_in[cut:], p_out[cut:])])
    assert np.array_equal(per_sample, blocks) and one.get_state() == two.get_state()


@pytest.mark.parametrize("held", [True, False])
@pytest.mark.parametrize("seed", range(6))
def test_port_energy_on_blocks_equals_its_updates(held, seed):
    """E_env after each sample and the state (E, last wrench, last pose) identical; the first
    sample of a run does no work in both."""
    rng = np.random.default_rng(100 + seed)
    m = int(rng.integers(1, 400))
    F, r = rng.normal(size=(m, 3)) * 100, rng.normal(size=(m, 3))
    one, two = PortEnergy(held), PortEnergy(held)
    per_sample = [one.update([float(x) for x in F[i]], [float(x) for x in r[i]])
                  for i in range(m)]
    cut = int(rng.integers(0, m + 1))
    blocks = np.concatenate([port_energy_block(two, F[:cut], r[:cut]),
                             port_energy_block(two, F[cut:], r[cut:])])
    assert per_sample[0] == 0.0
    assert np.array_equal(per_sample, blocks) and one.get_state() == two.get_state()

"""The paper's controllers as discrete-time objects (pure Python, no FMI code).

Each controller has explicit state, a sample period, a ``step`` method that takes one
sample's inputs and returns its outputs, and ``get_state``/``set_state``.
"""

from .compliance import ComplianceController
from .joint import WaveJointController
from .wave_port import WavePort
from .network import (LOSS_POLICIES, NETWORK_PARAMETERS, PASSIVITY_GUARD, PASSIVITY_MODES,
                      NetworkChannel)
from .parameters import (CONTROL_PARAMETERS, DESIGNS, LINK_PLACEMENTS, PLACEMENTS, delay_samples,
                         joint_indices)
from .qbar import QbarConvergenceError, QuasiStaticEstimate
from .reference import DelayedReference, ReferenceController, reference_law
from .start import ConsistentStart, consistent_start, series_spring_offset
from .wave import ChannelEnergy, effective_stiffness, from_waves, stored_energy, to_waves, wave_power

__all__ = [
    "ChannelEnergy", "ComplianceController", "CONTROL_PARAMETERS", "ConsistentStart", "DESIGNS",
    "DelayedReference", "LINK_PLACEMENTS", "PLACEMENTS", "QbarConvergenceError", "QuasiStaticEstimate",
    "ReferenceController", "WaveJointController", "WavePort", "consistent_start", "delay_samples",
    "effective_stiffness", "from_waves", "joint_indices", "reference_law", "stored_energy",
    "to_waves", "wave_power", "series_spring_offset", "LOSS_POLICIES", "NETWORK_PARAMETERS",
    "NetworkChannel", "PASSIVITY_GUARD", "PASSIVITY_MODES",
]

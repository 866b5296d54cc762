"""Robot plant: planar serial arm models and the environments its tip touches (pure Python, no
FMI code)."""

from .arm import ARM_PARAMETERS, PRESETS, PlanarArm
from .environment import (COUPLINGS, ENVIRONMENT_PARAMETERS, Environment, Hand, PortEnergy, Wall,
                          environment_from, without_environment)
from .tip_wrench import rk4_step_with_wrench, tip_twist
from ..parameters import Parameter, ParameterError, ParameterSet

__all__ = ["ARM_PARAMETERS", "PRESETS", "PlanarArm", "Parameter", "ParameterError", "ParameterSet",
           "COUPLINGS", "ENVIRONMENT_PARAMETERS", "Environment", "Hand", "PortEnergy", "Wall",
           "environment_from", "without_environment", "rk4_step_with_wrench", "tip_twist"]

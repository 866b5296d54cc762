"""Robot plant: planar serial arm models (pure Python, no FMI code)."""

from .arm import ARM_PARAMETERS, PRESETS, PlanarArm
from ..parameters import Parameter, ParameterError, ParameterSet

__all__ = ["ARM_PARAMETERS", "PRESETS", "PlanarArm", "Parameter", "ParameterError", "ParameterSet"]

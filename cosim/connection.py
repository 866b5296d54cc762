"""Connections between component variables, and the whole-step rule for durations.

A connection carries one scalar from an output of one component to an input of
another, optionally delayed. Endpoints are written ``"component.variable"`` and
split at the FIRST dot, because variable names may themselves contain dots and
brackets (``"ctrl.e_fig.x"`` is variable ``"e_fig.x"`` of component ``"ctrl"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..parameters import WHOLE_TOLERANCE, whole_multiple

from .errors import ConfigurationError, WiringError

__all__ = ["Connection", "split_endpoint", "whole_steps", "STEP_TOLERANCE"]

#: Relative tolerance on "duration / step is a whole number".
STEP_TOLERANCE = WHOLE_TOLERANCE


def split_endpoint(endpoint: str) -> tuple[str, str]:
    """Split ``"component.variable"`` at the first dot.

    Raises
    ------
    WiringError
        If `endpoint` is not a string with a non-empty part on each side of a dot.
    """
    if not isinstance(endpoint, str):
        raise WiringError(f"connection endpoint {endpoint!r} is not a string 'component.variable'")
    component, dot, variable = endpoint.partition(".")
    if not dot or not component or not variable:
        raise WiringError(f"connection endpoint {endpoint!r} is not of the form 'component.variable'")
    return component, variable


def whole_steps(duration: float, step: float, what: str) -> int:
    """Return `duration` as a whole number of steps of `step`.

    Accepted iff ``duration >= 0`` and ``|duration/step - n| <= 1e-9 * max(1, |n|)``
    with ``n = round(duration/step)``.

    Parameters
    ----------
    duration, step : float
        In s; `step` must already be known to be > 0.
    what : str
        Names the offender in the message, e.g. ``"connection a.y -> b.u: delay"``.

    Raises
    ------
    ConfigurationError
        Giving both numbers and their ratio.
    """
    if isinstance(duration, bool) or not isinstance(duration, (int, float)):
        raise ConfigurationError(f"{what} must be a number of seconds, not {duration!r}")
    if not math.isfinite(duration) or duration < 0:
        raise ConfigurationError(f"{what} {duration!r} s must be finite and >= 0")
    n, ratio = whole_multiple(duration, step)
    if n is None:
        raise ConfigurationError(
            f"{what} {duration!r} s is not a whole number of steps of {step!r} s ({ratio:.10g} steps)"
        )
    return n


@dataclass(frozen=True)
class Connection:
    """A (possibly delayed) link from an output to an input.

    Parameters
    ----------
    source : str
        ``"component.output"``.
    target : str
        ``"component.input"``.
    delay : float
        Transport delay in s; must be a whole number of communication steps
        (checked by `System.validate`, which knows the step).

    Notes
    -----
    Frozen and hashable: `Execution.latencies` uses connections as keys.
    ``str(connection)`` is ``"source -> target"``, which is unique in a valid
    system (an input has at most one connection).
    """

    source: str
    target: str
    delay: float = 0.0

    @property
    def source_parts(self) -> tuple[str, str]:
        """(component, variable) of the source."""
        return split_endpoint(self.source)

    @property
    def target_parts(self) -> tuple[str, str]:
        """(component, variable) of the target."""
        return split_endpoint(self.target)

    def delay_steps(self, step: float) -> int:
        """The delay as a whole number of steps of `step` (ConfigurationError otherwise)."""
        return whole_steps(self.delay, step, f"connection {self}: delay")

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"

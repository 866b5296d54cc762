"""The whole state of an execution between two macro steps, as `Execution.save` takes it and
`Execution.restore` puts it back (also what a checkpoint of `wavecosim run` holds)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ExecutionState"]


@dataclass(frozen=True)
class ExecutionState:
    """The whole state of an execution between two macro steps (picklable).

    Attributes
    ----------
    step : int
        Steps completed, k: the next step is k, from t_k.
    algorithm : dict
        `FixedStepAlgorithm.get_state`: components, last outputs, delay lines, probe sample.
    derived : tuple
        Each derived signal's ``get_state()``, in evaluation order.
    observers : tuple
        Each observer's ``get_state()``, in the execution's order.
    ended : tuple of (str, str) or None
        ``(status, message)`` if the run had ended (complete or unstable) when saved.
    system : tuple of (str, object)
        What identifies the system (components, time grid, scheme, observers, derived
        signals), checked by `Execution.restore`.
    """

    step: int
    algorithm: dict
    derived: tuple
    observers: tuple
    ended: tuple | None
    system: tuple

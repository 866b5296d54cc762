"""The component (slave) interface every backend implements.

A component is one simulation unit with scalar real inputs and outputs. The
master talks to it only through this interface, so an in-process Python model
and an FMU are interchangeable. Every call is batched: one `set_inputs` with all
inputs and one `get_outputs` with all outputs per communication step.

Timing
------
``timing`` says which instant the outputs after a step describe:

``"sampled"``
    Outputs after step k were computed from the inputs at t_k and are held over
    [t_k, t_k+1) (a discrete controller). They are sample k. The outputs right
    after `setup` are sample -1.
``"continuous"``
    Outputs after step k are the values at t_k+1 (FMI's own meaning, e.g. the
    robot plant). They are sample k+1. The outputs after `setup` are sample 0.

See `cosim.latency` for how samples travel along connections.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping

from .errors import ConfigurationError

__all__ = ["Component", "SAMPLED", "CONTINUOUS", "TIMINGS"]

SAMPLED = "sampled"
CONTINUOUS = "continuous"
TIMINGS = (SAMPLED, CONTINUOUS)


class Component(ABC):
    """Abstract co-simulation component.

    Parameters
    ----------
    name : str
        Instance name, unique in a system; must not contain a dot (connection
        endpoints are ``"component.variable"`` split at the first dot).
    inputs, outputs : iterable of str
        Scalar real variable names, e.g. ``"q[1]"``, in the order of the
        vectors passed to `set_inputs` and returned by `get_outputs`.
    timing : {"sampled", "continuous"}
        Meaning of the outputs after a step (see module docstring).
    input_start : mapping of str to float, optional
        Start values of the inputs that have one. An input without a start
        value must be connected.

    Notes
    -----
    Subclasses that only learn their variables late (e.g. from a model
    description) call ``super().__init__`` once they know them.
    """

    def __init__(
        self,
        name: str,
        inputs: Iterable[str] = (),
        outputs: Iterable[str] = (),
        timing: str = SAMPLED,
        input_start: Mapping[str, float] | None = None,
    ):
        self.name = name
        self.inputs: tuple[str, ...] = tuple(inputs)
        self.outputs: tuple[str, ...] = tuple(outputs)
        self.timing = timing
        self.input_start: dict[str, float] = dict(input_start or {})

    def check_interface(self) -> None:
        """Raise ConfigurationError if the declared interface is inconsistent."""
        who = f"component {self.name!r}"
        if not isinstance(self.name, str) or not self.name or "." in self.name:
            raise ConfigurationError(
                f"component name {self.name!r} must be a non-empty string without '.'"
            )
        if self.timing not in TIMINGS:
            raise ConfigurationError(
                f"{who}: timing must be one of {', '.join(TIMINGS)}, not {self.timing!r}"
            )
        for kind, names in (("input", self.inputs), ("output", self.outputs)):
            seen = set()
            for var in names:
                if not isinstance(var, str) or not var:
                    raise ConfigurationError(f"{who}: {kind} name {var!r} is not a non-empty string")
                if var in seen:
                    raise ConfigurationError(f"{who}: {kind} {var!r} is declared twice")
                seen.add(var)
        for var, value in self.input_start.items():
            if var not in self.inputs:
                raise ConfigurationError(f"{who}: start value given for {var!r}, which is not an input")
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigurationError(
                    f"{who}: start value of input {var!r} must be a finite number, not {value!r}"
                )

    @abstractmethod
    def setup(self, start_time: float, step: float) -> None:
        """Instantiate and enter initialization; afterwards `get_outputs` gives the initial
        outputs (they may change when `exit_initialization` has taken the initial inputs).

        Parameters
        ----------
        start_time : float
            t_0 in s.
        step : float
            Communication step h in s (fixed for the run).
        """

    def exit_initialization(self) -> None:
        """Leave initialization mode (after `setup`, before the first step).

        Between `setup` and this call the master sets every connected input to its producer's
        initial output (one `set_inputs`), so a component can start from consistent inputs,
        e.g. a delay line filled with its input's initial value. Default: nothing to do.
        """

    @abstractmethod
    def set_inputs(self, values: list[float]) -> None:
        """Set all inputs, in `inputs` order.

        The caller reuses the list: copy what must outlive the call.
        """

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from `t` to `t + h`; raise on any failure."""

    @abstractmethod
    def get_outputs(self) -> list[float]:
        """Return all outputs, in `outputs` order.

        The caller reads the list before the next call to this component, so
        an implementation may return (and later overwrite) one list.
        """

    def get_state(self) -> object:
        """Return an opaque snapshot of the component state."""
        raise NotImplementedError(f"component {self.name!r} ({type(self).__name__}) cannot save its state")

    def set_state(self, state: object) -> None:
        """Restore a snapshot taken by `get_state`."""
        raise NotImplementedError(f"component {self.name!r} ({type(self).__name__}) cannot restore a state")

    @abstractmethod
    def terminate(self) -> None:
        """Free all resources; must be idempotent (called in every case)."""

    def __repr__(self) -> str:
        return (
            f"<{type(self).__name__} {self.name!r} {self.timing}: "
            f"{len(self.inputs)} inputs, {len(self.outputs)} outputs>"
        )

"""The component (slave) interface every backend implements.

A component is one simulation unit with scalar inputs and outputs, Float64 unless its `types`
say otherwise (`cosim.variable_types`: every FMI 2.0 and 3.0 type; values are Python floats,
ints, bools, strings and bytes). The master talks to it only through this interface, so an
in-process Python model and an FMU are interchangeable. Every call is batched: one
`set_inputs` with all inputs and one `get_outputs` with all outputs per communication step.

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

State
-----
`Component.get_state` returns an opaque, picklable snapshot of everything a component's future
outputs depend on besides the inputs it will be given; `Component.set_state` restores it. Its
floating-point entries, found by `state_floats` (tuples, lists and dicts are walked in their
own order; ints, bools, strings and None are the fixed template), are the component's state
vector (`Component.state_vector`), e.g. for a linearization by finite differences.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping

from .errors import ConfigurationError, StateError
from .variable_types import FLOAT64, VarType

__all__ = ["Component", "SAMPLED", "CONTINUOUS", "TIMINGS", "state_floats", "with_state_floats"]

SAMPLED = "sampled"
CONTINUOUS = "continuous"
TIMINGS = (SAMPLED, CONTINUOUS)

#: What a state may hold besides floats and containers: the template, never part of the vector.
_TEMPLATE_LEAVES = (bool, int, str, type(None))


def state_floats(state: object, owner: str = "the state") -> list[float]:
    """The floating-point entries of a state, depth first in the state's own order.

    Parameters
    ----------
    state : object
        Nested tuples (named tuples too), lists and dicts (in insertion order) of floats, ints,
        bools, strings and None.
    owner : str
        Who the state is of, for the error message.

    Returns
    -------
    list of float

    Raises
    ------
    StateError
        For an entry of any other type (a float could hide in it).
    """
    out: list[float] = []
    _collect(state, out, owner)
    return out


def _collect(x: object, out: list[float], owner: str) -> None:
    if isinstance(x, float):
        out.append(float(x))
    elif isinstance(x, (tuple, list)):
        for v in x:
            _collect(v, out, owner)
    elif isinstance(x, dict):
        for v in x.values():
            _collect(v, out, owner)
    elif not isinstance(x, _TEMPLATE_LEAVES):
        raise StateError(
            f"{owner}: the state holds a {type(x).__name__} ({repr(x)[:60]}), which is no "
            f"float, int, bool, string, None, tuple, list or dict: its floating-point entries "
            f"cannot be found")


def with_state_floats(state: object, values: Iterable[float], owner: str = "the state") -> object:
    """`state` with its floating-point entries replaced by `values` (in `state_floats` order);
    everything else, and the containers' types, are kept.

    Raises
    ------
    StateError
        If the number of values is not the number of floating-point entries.
    """
    values = [float(v) for v in values]
    n = len(state_floats(state, owner))
    if len(values) != n:
        raise StateError(f"{owner}: {len(values)} values given for a state of {n} "
                         f"floating-point entries")
    return _rebuild(state, iter(values))


def _rebuild(x: object, values) -> object:
    if isinstance(x, float):
        return next(values)
    if isinstance(x, tuple):
        items = [_rebuild(v, values) for v in x]
        if type(x) is tuple:
            return tuple(items)
        return type(x)(*items) if hasattr(x, "_fields") else type(x)(items)
    if isinstance(x, list):
        return type(x)(_rebuild(v, values) for v in x)
    if isinstance(x, dict):
        return type(x)((k, _rebuild(v, values)) for k, v in x.items())
    return x


class Component(ABC):
    """Abstract co-simulation component.

    Parameters
    ----------
    name : str
        Instance name, unique in a system; must not contain a dot (connection
        endpoints are ``"component.variable"`` split at the first dot).
    inputs, outputs : iterable of str
        Scalar variable names, e.g. ``"q[1]"``, in the order of the
        vectors passed to `set_inputs` and returned by `get_outputs`.
    timing : {"sampled", "continuous"}
        Meaning of the outputs after a step (see module docstring).
    input_start : mapping of str to value, optional
        Start values of the inputs that have one. An input without a start
        value must be connected.
    types : mapping of str to VarType, optional
        The type of each input or output that is not Float64.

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
        input_start: Mapping[str, object] | None = None,
        types: Mapping[str, VarType] | None = None,
    ):
        self.name = name
        self.inputs: tuple[str, ...] = tuple(inputs)
        self.outputs: tuple[str, ...] = tuple(outputs)
        self.timing = timing
        self.input_start: dict[str, object] = dict(input_start or {})
        self.types: dict[str, VarType] = {k: v for k, v in (types or {}).items()
                                          if v is not FLOAT64}

    def variable_type(self, name: str) -> VarType:
        """The type of input or output ``name`` (Float64 unless `types` says otherwise)."""
        return self.types.get(name, FLOAT64)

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
        for var, vtype in self.types.items():
            if var not in self.inputs and var not in self.outputs:
                raise ConfigurationError(f"{who}: a type given for {var!r}, which is no input "
                                         f"or output")
            if not isinstance(vtype, VarType):
                raise ConfigurationError(f"{who}: the type of {var!r} is {vtype!r}, not a "
                                         f"VarType")
        for var, value in self.input_start.items():
            if var not in self.inputs:
                raise ConfigurationError(f"{who}: start value given for {var!r}, which is not an input")
            vtype = self.variable_type(var)
            if vtype.kind == "float":
                if isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not math.isfinite(value):
                    raise ConfigurationError(
                        f"{who}: start value of input {var!r} must be a finite number, not "
                        f"{value!r}")
            else:
                try:
                    vtype.check(value, f"{who}: start value of input {var!r}")
                except ValueError as exc:
                    raise ConfigurationError(str(exc)) from None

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
    def set_inputs(self, values: list) -> None:
        """Set all inputs, in `inputs` order (each a value of its type: floats for Float64).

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
        """An opaque, picklable snapshot of the whole internal state (between two steps).

        Everything the future outputs depend on besides the inputs still to come. The default
        raises StateError: a component that can save its state overrides this and `set_state`.
        """
        raise StateError(f"component {self.name!r} ({type(self).__name__}) cannot save its state")

    def set_state(self, state: object) -> None:
        """Restore a snapshot taken by `get_state` (of this component, after `setup`)."""
        raise StateError(f"component {self.name!r} ({type(self).__name__}) cannot restore a state")

    def state_vector(self) -> list[float]:
        """The state as a flat vector: the floating-point entries of `get_state` (see
        `state_floats`); their order is the state's own, the same at every call."""
        return state_floats(self.get_state(), f"component {self.name!r}")

    def set_state_vector(self, values: Iterable[float]) -> None:
        """Set the state whose `state_vector` is `values`: the current state with its
        floating-point entries replaced (see `with_state_floats`).

        Raises
        ------
        StateError
            If `values` has not the length of `state_vector`.
        """
        self.set_state(with_state_floats(self.get_state(), values, f"component {self.name!r}"))

    def fmi_functions(self) -> tuple | None:
        """What a compiled loop (`cosim.compiled_loop`) calls instead of `set_inputs`,
        `do_step` and `get_outputs`: ``(instance, fmi2SetReal, fmi2DoStep, fmi2GetReal,
        input value references, output value references)`` (addresses and ctypes arrays of
        fmi2ValueReference in `inputs` / `outputs` order), after `setup`; with them
        ``call_error(call, status, t, h)`` gives the error the component would raise for a
        failed call. None (the default): only the Python loop can step this component."""
        return None

    @abstractmethod
    def terminate(self) -> None:
        """Free all resources; must be idempotent (called in every case)."""

    def __repr__(self) -> str:
        return (
            f"<{type(self).__name__} {self.name!r} {self.timing}: "
            f"{len(self.inputs)} inputs, {len(self.outputs)} outputs>"
        )

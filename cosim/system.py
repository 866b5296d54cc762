"""The system description: components, connections, time grid and algorithm.

A `System` is plain data plus `validate()`. It does not run anything: an
`cosim.execution.Execution` takes a validated system and runs it once.

Time is an integer step count: t_k = start + k*h, never accumulated, and
``stop - start`` must be a whole number of steps.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

from .latency import canonical_algorithm
from .component import Component
from .connection import Connection, split_endpoint, whole_steps
from .errors import ConfigurationError, WiringError, closest_hint
from .variable_types import connectable

__all__ = ["System"]


class System:
    """A co-simulation system description.

    Parameters
    ----------
    components : mapping of name to Component, or iterable of Component
        The component instances; a mapping's keys must equal the components'
        names. Insertion order is the default stepping order.
    connections : iterable of Connection
        Output -> input links.
    step : float
        Communication step h in s, > 0.
    stop : float
        End time in s; ``stop - start`` must be a whole number of steps.
    start : float
        Start time t_0 in s.
    order : sequence of str, optional
        Stepping order (a permutation of the component names); default:
        insertion order. Matters for Gauss-Seidel only.
    algorithm : str
        ``"gauss-seidel"`` (alias ``"sequential"``) or ``"jacobi"`` (alias
        ``"parallel"``); see `cosim.latency`.
    parameters : dict, optional
        Free-form metadata carried to the result (``Result.meta["parameters"]``).
    """

    def __init__(
        self,
        components: Mapping[str, Component] | Iterable[Component] = (),
        connections: Iterable[Connection] = (),
        *,
        step: float,
        stop: float,
        start: float = 0.0,
        order: Sequence[str] | None = None,
        algorithm: str = "gauss-seidel",
        parameters: Mapping[str, object] | None = None,
    ):
        self.components: dict[str, Component] = {}
        if isinstance(components, Mapping):
            for key, component in components.items():
                if getattr(component, "name", key) != key:
                    raise ConfigurationError(
                        f"component registered as {key!r} is named {component.name!r}"
                    )
                self.add(component)
        else:
            for component in components:
                self.add(component)
        self.connections: list[Connection] = list(connections)
        self.step = step
        self.start = start
        self.stop = stop
        self.order: list[str] | None = list(order) if order is not None else None
        self.algorithm = algorithm
        self.parameters: dict[str, object] = dict(parameters or {})

    # -- building -----------------------------------------------------------

    def add(self, component: Component) -> Component:
        """Add a component (name must be new); returns it."""
        if not isinstance(component, Component):
            raise ConfigurationError(f"{component!r} is not a Component")
        if component.name in self.components:
            raise ConfigurationError(f"component {component.name!r} is added twice")
        self.components[component.name] = component
        return component

    def connect(self, source: str, target: str, delay: float = 0.0) -> Connection:
        """Append ``Connection(source, target, delay)``; returns it."""
        connection = Connection(source, target, delay)
        self.connections.append(connection)
        return connection

    # -- derived quantities (valid after validate) ----------------------------

    @property
    def stepping_order(self) -> list[str]:
        """The stepping order: `order`, or the insertion order when it is None."""
        return list(self.order) if self.order is not None else list(self.components)

    @property
    def n_steps(self) -> int:
        """Number of communication steps, (stop - start) / h."""
        self._check_time()
        return whole_steps(
            self.stop - self.start, self.step,
            f"system: stop {self.stop!r} s - start {self.start!r} s =")

    def time(self, k: int) -> float:
        """t_k = start + k*h (never accumulated)."""
        return self.start + k * self.step

    # -- validation -------------------------------------------------------------

    def validate(self) -> None:
        """Check the whole description; raise on the first problem found.

        Raises
        ------
        ConfigurationError
            Bad step, start, stop, order, algorithm or component interface.
        WiringError
            Unknown component or variable (closest names offered), connection
            into an output or out of an input, between variables of different kinds
            (`cosim.variable_types`), two connections into one input, an unconnected input
            without a start value, a non-whole delay.
        """
        self.n_steps  # step > 0, stop - start whole
        canonical_algorithm(self.algorithm)
        if not self.components:
            raise ConfigurationError("system has no components")
        for component in self.components.values():
            component.check_interface()
        self._check_order()
        self._check_connections()

    def _check_time(self) -> None:
        for key in ("step", "start", "stop"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigurationError(f"system: {key} must be a finite number, not {value!r}")
        if self.step <= 0:
            raise ConfigurationError(f"system: step must be > 0 s, not {self.step!r}")
        if self.stop <= self.start:
            raise ConfigurationError(
                f"system: stop {self.stop!r} s must be after start {self.start!r} s"
            )

    def _check_order(self) -> None:
        if self.order is None:
            return
        names = list(self.components)
        duplicates = sorted({n for n in self.order if self.order.count(n) > 1})
        unknown = [n for n in self.order if n not in self.components]
        missing = [n for n in names if n not in self.order]
        problems = []
        if unknown:
            problems.append(
                "unknown " + ", ".join(f"{n!r}{closest_hint(n, names)}" for n in unknown)
            )
        if duplicates:
            problems.append("repeated " + ", ".join(map(repr, duplicates)))
        if missing:
            problems.append("missing " + ", ".join(map(repr, missing)))
        if problems:
            raise ConfigurationError(
                "system: order must list every component exactly once: " + "; ".join(problems)
            )

    def _check_connections(self) -> None:
        feeding: dict[tuple[str, str], Connection] = {}
        for connection in self.connections:
            if not isinstance(connection, Connection):
                raise WiringError(f"{connection!r} is not a Connection")
            src_comp, src_var = self._endpoint(connection, connection.source, "source")
            dst_comp, dst_var = self._endpoint(connection, connection.target, "target")
            src, dst = self.components[src_comp], self.components[dst_comp]
            if src_var not in src.outputs:
                if src_var in src.inputs:
                    raise WiringError(
                        f"connection {connection}: {connection.source} is an input; "
                        "a connection must start at an output", connection)
                raise WiringError(
                    f"connection {connection}: component {src_comp!r} has no output {src_var!r}"
                    + closest_hint(src_var, src.outputs), connection)
            if dst_var not in dst.inputs:
                if dst_var in dst.outputs:
                    raise WiringError(
                        f"connection {connection}: {connection.target} is an output; "
                        "a connection must end at an input", connection)
                raise WiringError(
                    f"connection {connection}: component {dst_comp!r} has no input {dst_var!r}"
                    + closest_hint(dst_var, dst.inputs), connection)
            src_type, dst_type = src.variable_type(src_var), dst.variable_type(dst_var)
            if not connectable(src_type, dst_type):
                raise WiringError(
                    f"connection {connection}: {connection.source} is {src_type.name} and "
                    f"{connection.target} is {dst_type.name}: a {src_type.kind} output cannot "
                    f"feed a {dst_type.kind} input (connect variables of one kind: "
                    f"floats, integers and enumerations, booleans, strings or binaries)",
                    connection)
            try:
                connection.delay_steps(self.step)
            except WiringError:
                raise
            except ConfigurationError as exc:
                raise WiringError(str(exc), connection) from None
            earlier = feeding.get((dst_comp, dst_var))
            if earlier is not None:
                raise WiringError(
                    f"input {connection.target} has two connections: from {earlier.source} "
                    f"and from {connection.source}", connection)
            feeding[(dst_comp, dst_var)] = connection
        for name, component in self.components.items():
            for var in component.inputs:
                if (name, var) not in feeding and var not in component.input_start:
                    raise WiringError(
                        f"input {name}.{var} is not connected and has no start value")

    def _endpoint(self, connection: Connection, endpoint: str, role: str) -> tuple[str, str]:
        try:
            comp, var = split_endpoint(endpoint)
        except WiringError as exc:
            raise WiringError(f"connection {connection}: {role}: {exc}", connection) from None
        if comp not in self.components:
            raise WiringError(
                f"connection {connection}: unknown component {comp!r} in {role} {endpoint!r}"
                + closest_hint(comp, self.components), connection)
        return comp, var

    def __repr__(self) -> str:
        return (
            f"<System {len(self.components)} components, {len(self.connections)} connections, "
            f"h={self.step!r} s, [{self.start!r}, {self.stop!r}] s, {self.algorithm}>"
        )

"""Fixed-step stepping schemes (Gauss-Seidel, Jacobi) carrying out the latency rule.

Which producer sample each connection delivers, and why a connection's effective
latency may exceed its delay, is the rule of `cosim.latency`.

Implementation
--------------
Each connection whose consumer must read an older value than the newest
(``L - a > 0``) owns a ring buffer of the producer's output (a preallocated
list and an integer head), pushed once per producer step; the consumer reads
the entry ``L - a`` places behind the newest, so the buffer holds L - a + 1
values. Where ``L = a`` the consumer reads the producer's newest output
directly. Probes of one component are captured as one slice. All names are
resolved to integer indices at set-up; per step each component gets exactly one
`set_inputs` (if it has inputs), one `do_step` and one `get_outputs` call, and
no objects are created by the master itself.

State
-----
Between two steps the master's state is every component's state, every unit's last outputs,
the delay lines' contents and heads, and the probe sample: `FixedStepAlgorithm.get_state` and
`set_state`. Its floating-point part that shapes the future is `state_vector` (the layout is
`state_layout`): the components' state vectors, the outputs a component reads over a step
boundary, and the delay lines, oldest first. Saving and restoring costs the hot loop nothing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from .component import CONTINUOUS, Component
from .connection import Connection
from .delay_line import DelayLine
from .errors import ComponentError, StateError
from .latency import GAUSS_SEIDEL, Link, canonical_algorithm, plan_links
from .signal_plan import compile_probes

__all__ = ["FixedStepAlgorithm"]


def _as(vtype, value):
    """An input's value of its type: a float for Float64 (and Float32), else as it is; its
    type's default (0, false, "", b"") when None."""
    if value is None:
        return vtype.default
    return float(value) if vtype.kind == "float" else value


def _both(capture, typed_capture, typed: list):
    """One capture for the probes (``capture(sample, out)``, may be None) and the typed
    probes (into ``typed``)."""
    if capture is None:
        return lambda sample, out: typed_capture(typed, out)

    def both(sample, out):
        capture(sample, out)
        typed_capture(typed, out)
    return both


class _Unit:
    """Per-component plan: everything the hot loop needs, resolved to indices."""

    __slots__ = ("component", "invec", "feeds", "direct", "sources", "pushes", "probe_before",
                 "probe_after", "last", "before", "after")

    def __init__(self, component: Component):
        self.component = component
        start = component.input_start
        self.invec = [_as(component.variable_type(name), start.get(name))
                      for name in component.inputs]
        self.feeds: list[tuple[int, DelayLine]] = []  # (input index, line)
        # zero-latency links read the producer's newest outputs directly: no line needed
        self.direct: list[tuple[int, "_Unit", int]] = []  # (input index, producer, output index)
        # every connected input, for initialization (which reads initial outputs directly)
        self.sources: list[tuple[int, "_Unit", int]] = []  # (input index, producer, output index)
        self.pushes: list[tuple[int, DelayLine]] = []  # (output index, line)
        self.probe_before: list[tuple[int, int]] = []  # (output index, sample slot)
        self.probe_after: list[tuple[int, int]] = []
        self.last: Sequence[float] = ()
        self.before = self.after = None     # compiled probe captures (see _compile_probes)


class FixedStepAlgorithm:
    """Steps a validated system with Gauss-Seidel or Jacobi (see module docstring).

    Parameters
    ----------
    components : sequence of Component
        In stepping order.
    connections : sequence of Connection
    start, step : float
        t_0 and h in s.
    algorithm : str
        Scheme name or alias.
    probes : sequence of (str, str)
        (component, output) pairs whose value of sample k is written to
        ``sample[i]`` by `step(k)` (i = position in `probes`).
    typed_probes : sequence of (str, str)
        Likewise into ``typed_sample``, of outputs of any type, as they are (the values a
        recorder keeps of a variable that is not Float64).

    Attributes
    ----------
    links : list of Link
    latencies : dict of Connection to int
        Effective latency of every connection, in steps.
    sample : list of float
        Values of the probes for the last completed sample.
    """

    def __init__(
        self,
        components: Sequence[Component],
        connections: Sequence[Connection],
        *,
        start: float,
        step: float,
        algorithm: str,
        probes: Sequence[tuple[str, str]] = (),
        typed_probes: Sequence[tuple[str, str]] = (),
    ):
        self.algorithm = canonical_algorithm(algorithm)
        self._start = start
        self._h = step
        self.links = plan_links(components, connections, step, self.algorithm)
        self.latencies = {link.connection: link.latency for link in self.links}
        self._units = [_Unit(c) for c in components]
        self._lines: list[tuple[DelayLine, int, int, Connection]] = []  # (line, producer, output, connection)
        for link in self.links:
            self._plan_link(link)
        self._held = self._held_outputs()
        # what state_vector holds of them: the floating-point ones (the others held fixed)
        self._held_floats = [(u, i) for u, i in self._held if self._is_float(u, i)]
        self._float_lines = [entry for entry in self._lines
                             if self._is_float(entry[1], entry[2])]
        self.sample = [0.0] * len(probes)
        self._plan_probes(probes)
        self.typed_sample: list = [None] * len(typed_probes)
        self._plan_typed_probes(typed_probes)
        self._step = self._step_gauss_seidel if self.algorithm == GAUSS_SEIDEL else self._step_jacobi

    @property
    def units(self) -> list[_Unit]:
        """The per-component plans, in stepping order (what a compiled loop is made from)."""
        return self._units

    @property
    def delay_lines(self) -> list[tuple[DelayLine, int, int, Connection]]:
        """Each delay line with its producer (unit index), output index and connection."""
        return self._lines

    @property
    def start(self) -> float:
        """t_0 in s."""
        return self._start

    @property
    def step_size(self) -> float:
        """h in s."""
        return self._h

    def _plan_link(self, link: Link) -> None:
        """Give the link's consumer its source: the producer's newest output, or a delay line."""
        producer, consumer = self._units[link.producer], self._units[link.consumer]
        consumer.sources.append((link.input, producer, link.output))
        if link.back == 0:
            # the value to deliver is the producer's newest output when the consumer reads
            consumer.direct.append((link.input, producer, link.output))
            return
        line = DelayLine(link.back)
        self._lines.append((line, link.producer, link.output, link.connection))
        producer.pushes.append((link.output, line))
        consumer.feeds.append((link.input, line))

    def _plan_probes(self, probes: Sequence[tuple[str, str]]) -> None:
        """Assign each probe to its component's capture before or after its step."""
        position = {unit.component.name: unit for unit in self._units}
        for slot, (comp_name, var) in enumerate(probes):
            unit = position[comp_name]
            index = unit.component.outputs.index(var)
            # A continuous component's sample k is its output *before* step k.
            target = unit.probe_before if unit.component.timing == CONTINUOUS else unit.probe_after
            target.append((index, slot))
        for unit in self._units:
            unit.before = compile_probes(unit.probe_before)
            unit.after = compile_probes(unit.probe_after)

    def _is_float(self, unit: int, output: int) -> bool:
        comp = self._units[unit].component
        return comp.variable_type(comp.outputs[output]).kind == "float"

    def _plan_typed_probes(self, probes: Sequence[tuple[str, str]]) -> None:
        """The typed probes as the probes: captured before a continuous component's step,
        after a sampled one's (`_after_step` runs both kinds of captures)."""
        position = {unit.component.name: unit for unit in self._units}
        plans: dict[int, tuple[list, list]] = {}
        for slot, (comp_name, var) in enumerate(probes):
            unit = position[comp_name]
            index = unit.component.outputs.index(var)
            before, after = plans.setdefault(id(unit), ([], []))
            (before if unit.component.timing == CONTINUOUS else after).append((index, slot))
        typed = self.typed_sample
        for unit in self._units:
            before, after = plans.get(id(unit), ([], []))
            for kind, plan in (("before", before), ("after", after)):
                capture = compile_probes(plan)
                if capture is None:
                    continue
                previous = getattr(unit, kind)
                setattr(unit, kind, _both(previous, capture, typed))

    def _held_outputs(self) -> list[tuple[int, int]]:
        """(unit, output) of every output some component reads, through a link without a
        delay line, before the producer steps again (a consumer that steps no later than its
        producer under Gauss-Seidel, every such link under Jacobi): state across a step."""
        held = set()
        jacobi = self.algorithm != GAUSS_SEIDEL
        for link in self.links:
            if link.back == 0 and (jacobi or link.consumer <= link.producer):
                held.add((link.producer, link.output))
        return sorted(held)

    def setup(self) -> None:
        """Set up every component, give each connected input its producer's initial output,
        end initialization, and fill the delay lines with the (final) initial outputs.

        Raises
        ------
        ComponentError
            If a component fails, or returns the wrong number of outputs.
        """
        for unit in self._units:
            comp = unit.component
            self._call(comp, "setup", comp.setup, self._start, self._h)
            self._read_outputs(unit, "get_outputs after setup")
        for unit in self._units:
            self._initialize(unit)
        for unit in self._units:
            self._read_outputs(unit, "get_outputs after initialization")
            for index, slot in unit.probe_after:  # sample -1 of a sampled component
                self.sample[slot] = unit.last[index]
            unit.last = list(unit.last)
        for line, producer, output, _ in self._lines:
            comp = self._units[producer].component
            line.fill(_as(comp.variable_type(comp.outputs[output]),
                          self._units[producer].last[output]))

    def _call(self, comp: Component, stage: str, call: Callable, *args) -> object:
        """``call(*args)``, any failure raised as a ComponentError at t_0 naming `stage`."""
        try:
            return call(*args)
        except Exception as exc:
            raise ComponentError(comp.name, self._start,
                                 f"{stage} raised {type(exc).__name__}: {exc}") from exc

    def _read_outputs(self, unit: _Unit, stage: str) -> None:
        """Read a component's outputs during set-up into ``unit.last``, checking their count."""
        comp = unit.component
        out = self._call(comp, stage, comp.get_outputs)
        if len(out) != len(comp.outputs):
            raise ComponentError(
                comp.name, self._start,
                f"get_outputs returned {len(out)} values, expected {len(comp.outputs)} "
                f"({', '.join(comp.outputs)})")
        unit.last = out

    def _initialize(self, unit: _Unit) -> None:
        """Every connected input takes its producer's initial output; then exit_initialization."""
        comp = unit.component
        if unit.invec:
            for j, producer, output in unit.sources:
                unit.invec[j] = _as(comp.variable_type(comp.inputs[j]), producer.last[output])
            self._call(comp, "set_inputs during initialization", comp.set_inputs, unit.invec)
        self._call(comp, "exit_initialization", comp.exit_initialization)

    def step(self, k: int) -> None:
        """Advance every component from t_k to t_k+1 and capture sample k of the probes.

        Raises
        ------
        ComponentError
            Naming the component, t_k and the call that failed.
        """
        self._step(k)

    def _step_gauss_seidel(self, k: int) -> None:
        t = self._start + k * self._h
        h = self._h
        sample = self.sample
        for unit in self._units:
            comp = unit.component
            stage = "set_inputs"
            try:
                if unit.before is not None:
                    unit.before(sample, unit.last)
                if unit.invec:
                    invec = unit.invec
                    for j, line in unit.feeds:
                        invec[j] = line.read()
                    for j, producer, output in unit.direct:
                        invec[j] = producer.last[output]
                    comp.set_inputs(invec)
                stage = "do_step"
                comp.do_step(t, h)
                stage = "get_outputs"
                out = comp.get_outputs()
            except Exception as exc:
                raise ComponentError(comp.name, t, f"{stage} raised {type(exc).__name__}: {exc}") from exc
            unit.last = out
            for index, line in unit.pushes:
                line.push(out[index])
            if unit.after is not None:
                unit.after(sample, out)

    def _step_jacobi(self, k: int) -> None:
        t = self._start + k * self._h
        h = self._h
        sample = self.sample
        # All inputs first, from the values after step k-1 ...
        for unit in self._units:
            comp = unit.component
            if unit.before is not None:
                unit.before(sample, unit.last)
            if unit.invec:
                invec = unit.invec
                for j, line in unit.feeds:
                    invec[j] = line.read()
                for j, producer, output in unit.direct:
                    invec[j] = producer.last[output]
                try:
                    comp.set_inputs(invec)
                except Exception as exc:
                    raise ComponentError(comp.name, t, f"set_inputs raised {type(exc).__name__}: {exc}") from exc
        # ... then all steps.
        for unit in self._units:
            comp = unit.component
            stage = "do_step"
            try:
                comp.do_step(t, h)
                stage = "get_outputs"
                out = comp.get_outputs()
            except Exception as exc:
                raise ComponentError(comp.name, t, f"{stage} raised {type(exc).__name__}: {exc}") from exc
            unit.last = out
            for index, line in unit.pushes:
                line.push(out[index])
            if unit.after is not None:
                unit.after(sample, out)

    def stop_sample(self) -> None:
        """Make `sample` the row at the stop time, after the last step: every probe as its
        component's outputs stand then (a continuous component's describe t_n, sample n; a
        sampled one's are its last sample, held). Takes no step."""
        sample = self.sample
        for unit in self._units:
            if unit.before is not None:
                unit.before(sample, unit.last)

    # -- state ---------------------------------------------------------------------------------

    def get_state(self) -> dict:
        """The whole state between two steps (after `setup`), picklable.

        Returns
        -------
        dict
            ``"components"``: each component's `get_state` (stepping order); ``"outputs"``:
            each unit's last outputs; ``"lines"``: each delay line's ``(values, head)``;
            ``"sample"``: the probe sample.
        """
        return {
            "components": tuple(unit.component.get_state() for unit in self._units),
            "outputs": tuple(tuple(unit.last) for unit in self._units),
            "lines": tuple((tuple(line.values), line.head) for line, *_ in self._lines),
            "sample": tuple(self.sample),
        }

    def set_state(self, state: dict) -> None:
        """Restore a state from `get_state` of an algorithm of the same system (set up).

        Raises
        ------
        StateError
            If the state has other components, outputs or delay lines than this algorithm.
        """
        components, outputs, lines = state["components"], state["outputs"], state["lines"]
        here = [len(unit.component.outputs) for unit in self._units]
        if len(components) != len(self._units) or [len(o) for o in outputs] != here:
            raise StateError(
                f"the state is of {len(components)} components with "
                f"{[len(o) for o in outputs]} outputs; this system has {len(self._units)} "
                f"({', '.join(u.component.name for u in self._units)}) with {here}")
        sizes = [len(values) for values, _ in lines]
        if sizes != [line.size for line, *_ in self._lines]:
            raise StateError(f"the state has delay lines of {sizes} values; this system has "
                             f"{[line.size for line, *_ in self._lines]}")
        for unit, component_state, last in zip(self._units, components, outputs):
            unit.component.set_state(component_state)
            unit.last = list(last)
        for (line, *_), (values, head) in zip(self._lines, lines):
            line.values[:] = values
            line.head = head
        self.sample[:] = state["sample"]

    def state_layout(self) -> list[tuple[str, str, int]]:
        """The segments of `state_vector`, in order, as ``(owner, name, length)``:

        1. ``(component, "state", n)`` for each component in stepping order: its
           `Component.state_vector`;
        2. ``(component, output, 1)`` for each output held over a step boundary (read through
           a link without delay line by a component that steps before its producer, or under
           Jacobi), by component in stepping order and output in declaration order;
        3. ``(connection, "delay line", back + 1)`` for each delay line, in the order the
           connections were planned, oldest first: entry i is the value pushed
           ``back - i`` steps ago, so a step shifts every entry one place older (the oldest
           falls out, the producer's new output is appended). The consumer reads entry 0
           during the next step if it reads before its producer pushes (it steps first, or
           Jacobi), else entry 1.

        Only floating-point values take part: a held output or a delay line of another type
        (an integer, a boolean, a string...) is no entry, and stays as it is when the vector
        is set (a linearization holds it fixed).

        Call it after `setup` (a component's vector length may only be known then).
        """
        layout = [(unit.component.name, "state", len(unit.component.state_vector()))
                  for unit in self._units]
        layout += [(self._units[u].component.name, self._units[u].component.outputs[i], 1)
                   for u, i in self._held_floats]
        layout += [(str(connection), "delay line", line.size)
                   for line, _, _, connection in self._float_lines]
        return layout

    def state_vector(self) -> list[float]:
        """The floating-point state that shapes the future, laid out as `state_layout` says."""
        vector: list[float] = []
        for unit in self._units:
            vector += unit.component.state_vector()
        vector += [float(self._units[u].last[i]) for u, i in self._held_floats]
        for line, *_ in self._float_lines:
            vector += line.chronological()
        return vector

    def set_state_vector(self, values: Sequence[float]) -> None:
        """Set the state whose `state_vector` is `values` (everything else kept).

        Raises
        ------
        StateError
            If `values` has not the length of `state_vector`, naming the layout.
        """
        values = [float(v) for v in values]
        lengths = [len(unit.component.state_vector()) for unit in self._units]
        lines = self._float_lines
        n = sum(lengths) + len(self._held_floats) + sum(line.size for line, *_ in lines)
        if len(values) != n:
            raise StateError(
                f"a state vector of {len(values)} values given; this system's has {n}: "
                f"components {lengths}, {len(self._held_floats)} held outputs, delay lines "
                f"{[line.size for line, *_ in lines]}")
        at = 0
        for unit, length in zip(self._units, lengths):
            unit.component.set_state_vector(values[at:at + length])
            at += length
        for u, i in self._held_floats:
            unit = self._units[u]
            unit.last = list(unit.last)     # a component may return (and keep) its own list
            unit.last[i] = values[at]
            at += 1
        for line, *_ in lines:
            line.set_chronological(values[at:at + line.size])
            at += line.size

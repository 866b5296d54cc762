"""Fixed-step stepping schemes (Gauss-Seidel, Jacobi) and the exact latency rule.

Time grid
---------
Step k advances every component from t_k to t_k+1, with t_k = start + k*h; the
loop counter k is an int, time is never accumulated.

Samples
-------
Every output value carries a sample index:

* a ``"sampled"`` component's outputs after its step k are sample k (computed
  from the inputs at t_k, held over [t_k, t_k+1)); its initial outputs (after
  `setup`, before any step) are sample -1;
* a ``"continuous"`` component's outputs after its step k are sample k+1 (the
  values at t_k+1, FMI's meaning); its initial outputs are sample 0.

Samples older than a producer's initial output are that initial output: delay
lines start filled with it.

Connections
-----------
A connection with delay D steps delivers to the consumer's step k the
producer's sample k - D. When that sample does not exist yet at the moment the
consumer's inputs are set (possible only for D = 0), the consumer gets the
newest sample that exists: the connection's *effective latency* L is then
larger than D. Writing n(k) = k - a for the newest sample available,

    L = max(D, a)

where the lag a depends on the scheme:

* Gauss-Seidel (``"gauss-seidel"``, alias ``"sequential"``): components step one
  after another in the system's order, and each one's inputs are set just
  before it steps. A producer stepped earlier in the order has done its step k:
  a = 0 if sampled, a = -1 if continuous. A producer stepped later (or the
  consumer itself) has done step k-1 only: a = 1 if sampled, 0 if continuous.
* Jacobi (``"jacobi"``, alias ``"parallel"``): all inputs of all components are
  set from the values available at the start of macro step k (after all steps
  k-1), then all components step: a = 1 if sampled, 0 if continuous.

So L = D except for D = 0 from a sampled producer under Jacobi or under
Gauss-Seidel with the producer not before the consumer, where L = 1. Such a
hidden step of delay is computed once at set-up, reported by
`Execution.latencies` and `Result.latencies`, and warned about.

Implementation
--------------
Each connection whose consumer must read an older value than the newest
(``L - a > 0``) owns a ring buffer of the producer's output (a preallocated
list and an integer head), pushed once per producer step; the consumer reads
the entry ``L - a`` places behind the newest, so the buffer holds L - a + 1
values. Where ``L = a`` the consumer reads the producer's newest output
directly. Probes of one component are captured as one slice. All names are resolved to integer indices at set-up; per step each
component gets exactly one `set_inputs` (if it has inputs), one `do_step` and
one `get_outputs` call, and no objects are created by the master itself.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass

from .component import CONTINUOUS, SAMPLED, Component
from .connection import Connection
from .errors import ComponentError, ConfigurationError, closest

__all__ = [
    "GAUSS_SEIDEL",
    "JACOBI",
    "canonical_algorithm",
    "newest_lag",
    "effective_latency",
    "Link",
    "plan_links",
    "FixedStepAlgorithm",
]

GAUSS_SEIDEL = "gauss-seidel"
JACOBI = "jacobi"
_ALIASES = {
    "gauss-seidel": GAUSS_SEIDEL,
    "sequential": GAUSS_SEIDEL,
    "jacobi": JACOBI,
    "parallel": JACOBI,
}


def canonical_algorithm(name: str) -> str:
    """Return ``"gauss-seidel"`` or ``"jacobi"`` for `name` or one of its aliases.

    Raises
    ------
    ConfigurationError
        For any other name, offering the closest valid ones.
    """
    try:
        return _ALIASES[name]
    except (KeyError, TypeError):
        raise ConfigurationError(
            f"system: unknown algorithm {name!r}" + closest(str(name), _ALIASES)
        ) from None


def newest_lag(producer_timing: str, producer_first: bool, algorithm: str) -> int:
    """Lag a of the newest producer sample available when the consumer's step k starts.

    The newest available sample is k - a.

    Parameters
    ----------
    producer_timing : {"sampled", "continuous"}
    producer_first : bool
        Whether the producer steps strictly before the consumer (Gauss-Seidel).
    algorithm : {"gauss-seidel", "jacobi"}
    """
    stepped_this_k = algorithm == GAUSS_SEIDEL and producer_first
    if producer_timing == SAMPLED:
        return 0 if stepped_this_k else 1
    if producer_timing == CONTINUOUS:
        return -1 if stepped_this_k else 0
    raise ConfigurationError(f"unknown timing {producer_timing!r}")


def effective_latency(delay_steps: int, lag: int) -> int:
    """Effective latency L = max(D, a) in steps (see module docstring)."""
    return max(delay_steps, lag)


@dataclass(frozen=True)
class Link:
    """A connection resolved to indices, with its latency.

    Attributes
    ----------
    connection : Connection
    producer, output : int
        Index of the producer in the stepping order, and of its output.
    consumer, input : int
        Index of the consumer in the stepping order, and of its input.
    delay_steps : int
        The requested delay D.
    latency : int
        The effective latency L.
    back : int
        How many places behind the newest pushed value the consumer reads (L - a).
    """

    connection: Connection
    producer: int
    output: int
    consumer: int
    input: int
    delay_steps: int
    latency: int
    back: int


def plan_links(
    components: Sequence[Component], connections: Sequence[Connection], step: float, algorithm: str
) -> list[Link]:
    """Resolve connections to indices and compute each one's effective latency.

    Parameters
    ----------
    components : sequence of Component
        In stepping order.
    connections : sequence of Connection
        Already validated against `components`.
    step : float
        Communication step h, s.
    algorithm : str
        Scheme name or alias.
    """
    algorithm = canonical_algorithm(algorithm)
    position = {c.name: i for i, c in enumerate(components)}
    links = []
    for connection in connections:
        src_name, src_var = connection.source_parts
        dst_name, dst_var = connection.target_parts
        p, c = position[src_name], position[dst_name]
        producer = components[p]
        delay = connection.delay_steps(step)
        lag = newest_lag(producer.timing, p < c, algorithm)
        latency = effective_latency(delay, lag)
        links.append(Link(
            connection=connection,
            producer=p,
            output=producer.outputs.index(src_var),
            consumer=c,
            input=components[c].inputs.index(dst_var),
            delay_steps=delay,
            latency=latency,
            back=latency - lag,
        ))
    return links


class _DelayLine:
    """Ring buffer of one producer output; `read` returns the value `back` pushes ago."""

    __slots__ = ("values", "head", "back", "size")

    def __init__(self, back: int):
        self.size = back + 1
        self.back = back
        self.values = [0.0] * self.size
        self.head = 0

    def fill(self, value: float) -> None:
        values = self.values
        for i in range(self.size):
            values[i] = value
        self.head = 0

    def push(self, value: float) -> None:
        head = self.head + 1
        if head == self.size:
            head = 0
        self.values[head] = value
        self.head = head

    def read(self) -> float:
        return self.values[self.head - self.back]  # negative index wraps: back < size


def _compile_probes(probes: list[tuple[int, int]]):
    """``capture(sample, out)`` writing ``out[index]`` to ``sample[slot]`` for every probe, as
    one slice assignment when the slots are consecutive (the execution numbers them so)."""
    if not probes:
        return None
    indices = [i for i, _ in probes]
    slots = [s for _, s in probes]
    first = slots[0]
    if slots == list(range(first, first + len(slots))):
        stop = first + len(slots)
        if len(indices) == 1:
            only = indices[0]

            def capture(sample, out):
                sample[first] = out[only]
        else:
            get = operator.itemgetter(*indices)

            def capture(sample, out):
                sample[first:stop] = get(out)
        return capture

    def capture(sample, out):
        for index, slot in probes:
            sample[slot] = out[index]
    return capture


class _Unit:
    """Per-component plan: everything the hot loop needs, resolved to indices."""

    __slots__ = ("component", "invec", "feeds", "direct", "pushes", "probe_before",
                 "probe_after", "last", "before", "after")

    def __init__(self, component: Component):
        self.component = component
        start = component.input_start
        self.invec = [float(start.get(name, 0.0)) for name in component.inputs]
        self.feeds: list[tuple[int, _DelayLine]] = []  # (input index, line)
        # zero-latency links read the producer's newest outputs directly: no line needed
        self.direct: list[tuple[int, "_Unit", int]] = []  # (input index, producer, output index)
        self.pushes: list[tuple[int, _DelayLine]] = []  # (output index, line)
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
    ):
        self.algorithm = canonical_algorithm(algorithm)
        self._start = start
        self._h = step
        self.links = plan_links(components, connections, step, self.algorithm)
        self.latencies = {link.connection: link.latency for link in self.links}
        self._units = [_Unit(c) for c in components]
        self._lines: list[tuple[_DelayLine, int, int]] = []  # (line, producer, output)
        for link in self.links:
            if link.back == 0:
                # the value to deliver is the producer's newest output when the consumer reads
                self._units[link.consumer].direct.append(
                    (link.input, self._units[link.producer], link.output))
                continue
            line = _DelayLine(link.back)
            self._lines.append((line, link.producer, link.output))
            self._units[link.producer].pushes.append((link.output, line))
            self._units[link.consumer].feeds.append((link.input, line))
        position = {c.name: i for i, c in enumerate(components)}
        self.sample = [0.0] * len(probes)
        for slot, (comp_name, var) in enumerate(probes):
            unit = self._units[position[comp_name]]
            index = unit.component.outputs.index(var)
            # A continuous component's sample k is its output *before* step k.
            target = unit.probe_before if unit.component.timing == CONTINUOUS else unit.probe_after
            target.append((index, slot))
        for unit in self._units:
            unit.before = _compile_probes(unit.probe_before)
            unit.after = _compile_probes(unit.probe_after)
        self._step = self._step_gauss_seidel if self.algorithm == GAUSS_SEIDEL else self._step_jacobi

    def setup(self) -> None:
        """Set up every component, give each connected input its producer's initial output,
        end initialization, and fill the delay lines with the (final) initial outputs.

        Raises
        ------
        ComponentError
            If a component fails, or returns the wrong number of outputs.
        """
        def read(unit, stage):
            comp = unit.component
            try:
                out = comp.get_outputs()
            except Exception as exc:
                raise ComponentError(comp.name, self._start,
                                     f"{stage} raised {type(exc).__name__}: {exc}") from exc
            if len(out) != len(comp.outputs):
                raise ComponentError(
                    comp.name, self._start,
                    f"get_outputs returned {len(out)} values, expected {len(comp.outputs)} "
                    f"({', '.join(comp.outputs)})")
            unit.last = out

        for unit in self._units:
            comp = unit.component
            try:
                comp.setup(self._start, self._h)
            except Exception as exc:
                raise ComponentError(comp.name, self._start,
                                     f"setup raised {type(exc).__name__}: {exc}") from exc
            read(unit, "get_outputs after setup")
        # initialization: every connected input takes its producer's initial output
        source = {id(line): (producer, output) for line, producer, output in self._lines}
        for unit in self._units:
            comp = unit.component
            if unit.invec:
                for j, line in unit.feeds:
                    producer, output = source[id(line)]
                    unit.invec[j] = float(self._units[producer].last[output])
                for j, producer, output in unit.direct:
                    unit.invec[j] = float(producer.last[output])
                stage = "set_inputs during initialization"
                try:
                    comp.set_inputs(unit.invec)
                    stage = "exit_initialization"
                    comp.exit_initialization()
                except Exception as exc:
                    raise ComponentError(comp.name, self._start,
                                         f"{stage} raised {type(exc).__name__}: {exc}") from exc
            else:
                try:
                    comp.exit_initialization()
                except Exception as exc:
                    raise ComponentError(comp.name, self._start, f"exit_initialization raised "
                                         f"{type(exc).__name__}: {exc}") from exc
        for unit in self._units:
            read(unit, "get_outputs after initialization")
            for index, slot in unit.probe_after:  # sample -1 of a sampled component
                self.sample[slot] = unit.last[index]
            unit.last = list(unit.last)
        for line, producer, output in self._lines:
            line.fill(float(self._units[producer].last[output]))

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

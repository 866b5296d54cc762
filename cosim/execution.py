"""One run of a system: algorithm, derived signals, observers, result.

`Execution` validates the system, resolves every name to an index, computes the
effective latency of each connection (warning where it exceeds the requested
delay, see `cosim.latency`) and, in `run`, steps k = 0 .. n-1 with
t_k = start + k*h. After each macro step it evaluates the derived signals and
calls the observers with sample k. The run ends

* ``"complete"`` after the last step,
* ``"unstable"`` when an observer returns a reason (e.g. `DivergenceStop`),
* ``"failed"`` when a component raises (its `ComponentError` text is the
  message) or on KeyboardInterrupt.

In every case all components are terminated and the rows recorded so far are
kept in the `Result`.
"""

from __future__ import annotations

import operator
import warnings
from collections.abc import Mapping, Sequence

from .algorithm import FixedStepAlgorithm
from .connection import Connection
from .errors import ComponentError, ConfigurationError, closest_hint
from .observers import Recorder, RunInfo
from .result import COMPLETE, FAILED, UNSTABLE, Result
from .system import System

__all__ = ["Execution"]


def _gather(indices: list[int]):
    """A fast ``values -> [values[i] for i in indices]`` (a slice when they are consecutive)."""
    if not indices:
        return lambda values: ()
    first = indices[0]
    if indices == list(range(first, first + len(indices))):
        stop = first + len(indices)
        return lambda values: values[first:stop]
    if len(indices) == 1:
        return lambda values: (values[first],)
    return operator.itemgetter(*indices)


class _SignalPlan:
    """Slots of the signal vector that derived signals and observers read.

    Component outputs that someone reads take the low slots (the algorithm's probes),
    component by component in output order so that each component's are one slice; the
    outputs of the derived signals follow, each one's consecutive (written as one slice).

    Attributes
    ----------
    probes : list of (str, str)
        (component, output) of slot i.
    derived : list of (DerivedSignal, gather, int, int)
        Each derived signal with the gather of its inputs, its first slot and its count.
    observers : list of (Observer, gather)
    size : int
        Length of the signal vector.
    """

    def __init__(self, components: Sequence, names: Mapping, derived: Sequence, observers: Sequence):
        self.probes: list[tuple[str, str]] = []
        self._index: dict[str, int] = {}
        self._names = names
        self._outputs = {f"{c.name}.{var}": (c.name, var) for c in components for var in c.outputs}
        self._derived_names = [n for d in derived for n in d.names]
        wanted = {name for reader in (*derived, *observers)
                  for name in reader.signals if name in self._outputs}
        for name in self._outputs:               # components in stepping order, outputs in order
            if name in wanted:
                self._resolve(name, "")
        self.size = len(self.probes)
        self.derived = [self._plan_derived(d) for d in derived]
        self.observers = [
            (o, _gather([self._resolve(name, repr(o)) for name in o.signals])) for o in observers
        ]

    def _resolve(self, name: str, reader: str) -> int:
        """Slot of `name` (a component output becomes a probe when first read)."""
        index = self._index
        if name in index:
            return index[name]
        if name in self._outputs:
            index[name] = len(self.probes)
            self.probes.append(self._outputs[name])
            return index[name]
        raise ConfigurationError(
            f"{reader} reads unknown signal {name!r}"
            + closest_hint(name, [*self._outputs, *self._derived_names]))

    def _plan_derived(self, d) -> tuple[object, object, int, int]:
        """Resolve what `d` reads, then give its new names consecutive slots."""
        # Reading before defining: a derived signal sees only earlier ones.
        reads = [self._resolve(name, repr(d)) for name in d.signals]
        first = self.size
        for name in d.names:
            # A dotted name is fine unless it could be read as "component.variable".
            if name in self._index or name in self._outputs or name.split(".", 1)[0] in self._names:
                raise ConfigurationError(
                    f"{d!r}: derived signal name {name!r} must be new and must not start "
                    f"with a component name and a dot")
            self._index[name] = self.size
            self.size += 1
        return d, _gather(reads), first, self.size - first


class Execution:
    """Prepare and run a system once (or several times: each run sets up anew).

    Parameters
    ----------
    system : System
        Validated here.
    observers : sequence of Observer
        Read-only watchers; the first `Recorder` among them provides
        `Result.columns` and `Result.data`. Without one, a Recorder of every
        component output at every sample is added.
    derived : sequence of DerivedSignal
        Evaluated in this order at each sample, before the observers.

    Warns
    -----
    UserWarning
        For each connection whose effective latency differs from its delay.
    """

    def __init__(self, system: System, observers: Sequence = (), derived: Sequence = ()):
        system.validate()
        self.system = system
        self._interrupt = False
        self.n_steps = system.n_steps
        self.derived = list(derived)
        self.observers = list(observers)
        self._recorder = next((o for o in self.observers if isinstance(o, Recorder)), None)
        if self._recorder is None:
            self._recorder = Recorder([f"{name}.{var}" for name, c in system.components.items()
                                       for var in c.outputs])
            self.observers.append(self._recorder)
        components = [system.components[name] for name in system.stepping_order]
        self._components = components
        signals = _SignalPlan(components, system.components, self.derived, self.observers)
        self._derived_plan = signals.derived
        self._observer_plan = signals.observers
        self._n_values = signals.size
        self._algorithm = FixedStepAlgorithm(
            components, system.connections, start=system.start, step=system.step,
            algorithm=system.algorithm, probes=signals.probes)
        self._warn_hidden_latencies()

    def _warn_hidden_latencies(self) -> None:
        """Warn of each connection whose effective latency exceeds its delay."""
        components = self._components
        for link in self._algorithm.links:
            if link.latency != link.delay_steps:
                warnings.warn(
                    f"connection {link.connection}: delay {link.delay_steps} steps gives an "
                    f"effective latency of {link.latency} steps under {self._algorithm.algorithm} "
                    f"(sampled producer {components[link.producer].name!r} has not stepped yet "
                    f"when {components[link.consumer].name!r} reads it)",
                    UserWarning, stacklevel=3)   # the caller of Execution(...)

    def interrupt(self) -> None:
        """Ask a running `run` to stop before its next step, as a KeyboardInterrupt would (safe
        to call from a signal handler: the run checks it between steps)."""
        self._interrupt = True

    def latencies(self) -> dict[Connection, int]:
        """Effective latency of every connection, in steps."""
        return dict(self._algorithm.latencies)

    def run(self, *, raise_on_error: bool = False) -> Result:
        """Run from start to stop (or until an observer stops it, or a failure).

        Parameters
        ----------
        raise_on_error : bool
            If True, a component failure is raised as ComponentError (after
            terminating all components) with the partial result as ``.result``.

        Returns
        -------
        Result

        Raises
        ------
        KeyboardInterrupt
            Re-raised after terminating components, with ``.result`` attached.
        """
        system = self.system
        info = RunInfo(start=system.start, step=system.step, stop=system.stop,
                       n_steps=self.n_steps, algorithm=self._algorithm.algorithm,
                       parameters=dict(system.parameters))
        for d in self.derived:
            d.reset()
        for observer in self.observers:
            observer.start(info)
        completed = 0      # stays 0 only if _advance raises: then no termination problem is kept
        try:
            status, message, completed, failure = self._advance()
        finally:
            self._interrupt = False       # the request was for this run
            problems = self._terminate(system.start + completed * system.step)
            for observer in self.observers:
                observer.finish()
        if problems and failure is None:
            status, message, failure = FAILED, str(problems[0]), problems[0]
        elif problems:
            message += "; also " + "; ".join(map(str, problems))
        result = self._result(status, message, completed)
        if isinstance(failure, KeyboardInterrupt) or (raise_on_error and failure is not None):
            failure.result = result
            raise failure
        return result

    def _advance(self) -> tuple[str, str, int, BaseException | None]:
        """Set up, then step until the stop time, an observer's reason or a failure.

        Returns
        -------
        status, message : str
        completed : int
            The number of steps done.
        failure : ComponentError or KeyboardInterrupt or None
            What ended the run early; any other exception propagates.
        """
        start, h = self.system.start, self.system.step
        algorithm = self._algorithm
        sample = algorithm.sample
        values = [0.0] * self._n_values
        n_probes = len(sample)
        derived_plan, observer_plan = self._derived_plan, self._observer_plan
        completed = 0
        try:
            algorithm.setup()      # an interrupt requested meanwhile is seen before step 0
            for k in range(self.n_steps):
                if self._interrupt:       # requested between two steps, never inside an FMU call
                    raise KeyboardInterrupt
                algorithm.step(k)
                completed = k + 1
                t = start + k * h
                values[:n_probes] = sample
                for d, gather, first, count in derived_plan:
                    out = d.compute(gather(values))
                    if len(out) != count:
                        raise ConfigurationError(
                            f"{d!r} returned {len(out)} values for {count} names")
                    values[first:first + count] = out
                reason = None
                for observer, gather in observer_plan:
                    said = observer.observe(k, t, gather(values))
                    if said and reason is None:
                        reason = said
                if reason:
                    return UNSTABLE, str(reason), completed, None
        except ComponentError as exc:
            return FAILED, str(exc), completed, exc
        except KeyboardInterrupt as exc:
            return FAILED, f"interrupted at t={start + completed * h:.10g} s", completed, exc
        return COMPLETE, "", completed, None

    def _result(self, status: str, message: str, completed: int) -> Result:
        """The recorded rows and the facts of the run."""
        system, algorithm = self.system, self._algorithm
        return Result(
            columns=self._recorder.columns,
            data=self._recorder.data,
            status=status,
            message=message,
            t_end=system.start + completed * system.step,
            steps=completed,
            latencies={str(c): latency for c, latency in algorithm.latencies.items()},
            meta={
                "algorithm": algorithm.algorithm,
                "start": system.start,
                "step": system.step,
                "stop": system.stop,
                "n_steps": self.n_steps,
                "order": [c.name for c in self._components],
                "timing": {c.name: c.timing for c in self._components},
                "parameters": dict(system.parameters),
            },
        )

    def _terminate(self, t: float) -> list[ComponentError]:
        """Terminate every component; collect their failures. A KeyboardInterrupt meanwhile
        (a second Ctrl-C) does not stop the others from being freed; it is raised after."""
        problems = []
        interrupted = None
        for component in self._components:
            try:
                component.terminate()
            except Exception as exc:
                problems.append(ComponentError(
                    component.name, t, f"terminate raised {type(exc).__name__}: {exc}"))
            except KeyboardInterrupt as exc:
                interrupted = exc
                try:
                    component.terminate()     # idempotent: finishes freeing what it can
                except BaseException:
                    pass
        if interrupted is not None:
            raise interrupted
        return problems

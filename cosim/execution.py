"""One run of a system: algorithm, derived signals, observers, result.

`Execution` validates the system, resolves every name to an index, computes the
effective latency of each connection (warning where it exceeds the requested
delay, see `cosim.algorithm`) and, in `run`, steps k = 0 .. n-1 with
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
from collections.abc import Sequence

from .algorithm import FixedStepAlgorithm
from .connection import Connection
from .errors import ComponentError, ConfigurationError, closest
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

        # Signal vector: component probes first, then derived outputs.
        probes: list[tuple[str, str]] = []
        index: dict[str, int] = {}
        outputs = {f"{c.name}.{var}": (c.name, var) for c in components for var in c.outputs}

        def resolve(name: str, reader: str) -> int:
            if name in index:
                return index[name]
            if name in outputs:
                index[name] = len(probes)
                probes.append(outputs[name])
                return index[name]
            raise ConfigurationError(
                f"{reader} reads unknown signal {name!r}"
                + closest(name, [*outputs, *derived_names]))

        derived_names = [n for d in self.derived for n in d.names]
        # Two passes: component outputs get the low slots, derived values follow. The probes are
        # numbered component by component in output order, so each component's are one slice.
        wanted = {name for reader in (*self.derived, *self.observers)
                  for name in reader.signals if name in outputs}
        for name in outputs:                     # components in stepping order, outputs in order
            if name in wanted:
                resolve(name, "")
        n_probes = len(probes)
        slot = n_probes
        self._derived_plan: list[tuple[object, object, int, int]] = []  # (signal, gather, first slot, count)
        for d in self.derived:
            # Reading before defining: a derived signal sees only earlier ones.
            reads = [resolve(name, repr(d)) for name in d.signals]
            writes = []
            for name in d.names:
                # A dotted name is fine unless it could be read as "component.variable".
                if name in index or name in outputs or name.split(".", 1)[0] in system.components:
                    raise ConfigurationError(
                        f"{d!r}: derived signal name {name!r} must be new and must not start "
                        f"with a component name and a dot")
                index[name] = slot
                writes.append(slot)
                slot += 1
            # a derived signal's outputs take consecutive slots (written as one slice)
            self._derived_plan.append((d, _gather(reads), writes[0] if writes else slot, len(writes)))
        self._observer_plan = [
            (o, _gather([resolve(name, repr(o)) for name in o.signals])) for o in self.observers
        ]
        self._n_values = slot

        self._algorithm = FixedStepAlgorithm(
            components, system.connections, start=system.start, step=system.step,
            algorithm=system.algorithm, probes=probes)
        for link in self._algorithm.links:
            if link.latency != link.delay_steps:
                warnings.warn(
                    f"connection {link.connection}: delay {link.delay_steps} steps gives an "
                    f"effective latency of {link.latency} steps under {self._algorithm.algorithm} "
                    f"(sampled producer {components[link.producer].name!r} has not stepped yet "
                    f"when {components[link.consumer].name!r} reads it)",
                    UserWarning, stacklevel=2)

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
        start, h, n = system.start, system.step, self.n_steps
        info = RunInfo(start=start, step=h, stop=system.stop, n_steps=n,
                       algorithm=self._algorithm.algorithm, parameters=dict(system.parameters))
        algorithm = self._algorithm
        sample = algorithm.sample
        values = [0.0] * self._n_values
        n_probes = len(sample)
        derived_plan, observer_plan = self._derived_plan, self._observer_plan

        status, message, completed = COMPLETE, "", 0
        failure: BaseException | None = None
        for d in self.derived:
            d.reset()
        for observer in self.observers:
            observer.start(info)
        try:
            algorithm.setup()      # an interrupt requested meanwhile is seen before step 0
            for k in range(n):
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
                    status, message = UNSTABLE, str(reason)
                    break
        except ComponentError as exc:
            status, message, failure = FAILED, str(exc), exc
        except KeyboardInterrupt as exc:
            status, message, failure = FAILED, f"interrupted at t={start + completed * h:.10g} s", exc
        finally:
            self._interrupt = False       # the request was for this run
            problems = self._terminate(start + completed * h)
            for observer in self.observers:
                observer.finish()
        if problems and failure is None:
            status, message, failure = FAILED, str(problems[0]), problems[0]
        elif problems:
            message += "; also " + "; ".join(map(str, problems))

        result = Result(
            columns=self._recorder.columns,
            data=self._recorder.data,
            status=status,
            message=message,
            t_end=start + completed * h,
            steps=completed,
            latencies={str(c): latency for c, latency in algorithm.latencies.items()},
            meta={
                "algorithm": algorithm.algorithm,
                "start": start,
                "step": h,
                "stop": system.stop,
                "n_steps": n,
                "order": [c.name for c in self._components],
                "timing": {c.name: c.timing for c in self._components},
                "parameters": dict(system.parameters),
            },
        )
        if isinstance(failure, KeyboardInterrupt) or (raise_on_error and failure is not None):
            failure.result = result
            raise failure
        return result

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

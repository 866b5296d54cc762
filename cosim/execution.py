"""One run of a system: algorithm, derived signals, observers, result.

`Execution` validates the system, resolves every name to an index (`cosim.signal_plan`), computes the
effective latency of each connection (warning where it exceeds the requested
delay, see `cosim.latency`) and, in `run`, steps k = 0 .. n-1 with
t_k = start + k*h. The derived signals and the observers see the samples in blocks, through
the one protocol of `cosim.observers` (``compute_block``, ``observe_block``): a block of one
sample after each macro step in the per-sample loop, of up to `blocks.CHUNK` in the compiled
loop. The run ends

* ``"complete"`` after the last step (and the sample at the stop time, k = n, which every loop
  observes and records: the outputs as they stand after the last step),
* ``"unstable"`` when an observer returns a reason (e.g. `DivergenceStop`),
* ``"failed"`` when a component raises (its `ComponentError` text is the
  message) or on KeyboardInterrupt.

In every case all components are terminated and the rows recorded so far are
kept in the `Result`.

A run in parts
--------------
`run` is `prepare` (set-up of the components and the algorithm, observers started),
`advance` to the stop time, and `finish` (components terminated, observers finished, the
`Result`). Between two steps, `save` takes the whole state of the co-simulation (the
algorithm's: components, delay lines, last outputs; every observer's and derived signal's)
as an `ExecutionState`, and `restore` puts it back into a prepared execution of the same
system, which then continues bit for bit as the uninterrupted run would.

Two loops, one behaviour
------------------------
The steps are taken by the algorithm's per-sample Python loop (the reference), or in blocks:
when every component is an FMU whose state can be saved and every derived signal and observer
takes blocks (`cosim.blocks.refusal`), by the compiled loop (`cosim.compiled_loop`: up to
`blocks.CHUNK` steps in C per call); when the compiled loop cannot take the steps (in-process
components, no C compiler) but the rest takes blocks, by the algorithm's own steps in Python
(`cosim.blocks.PythonSteps`). Either way the derived signals and the observers then see the
block. Every loop calls the same methods (`cosim.observers.SampleBlocks`), and every result,
stop, failure and saved state is the same bit for bit (tests/cosim/test_compiled_loop.py,
tests/cosim/test_observer_protocol.py); an interrupt is taken between two blocks instead of two
steps. ``loop`` chooses: "auto" (the compiled loop when it can, else the Python steps in
blocks when they can), "compiled" (a ConfigurationError if it cannot), "python" (the
per-sample loop). `loop_used` says which ran: "compiled", "blocks" or "python"; `loop_reason`
why not the compiled loop.

When "auto" falls back to the per-sample loop for a run long enough to take blocks (an
observer or a derived signal written per sample, a component whose state cannot be saved...),
the run says so once, when it first advances: a `PerSampleLoopNote` warning naming the
offender and why (`loop_reason`; the command line prints it as ``wavecosim: note: ...``).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from .algorithm import FixedStepAlgorithm
from .blocks import BlockRun
from .connection import Connection
from .errors import ComponentError, ConfigurationError, PerSampleLoopNote, StateError
from .execution_state import ExecutionState
from .observers import Recorder, RunInfo, SampleBlocks
from .result import COMPLETE, FAILED, UNSTABLE, Result
from .signal_plan import SignalPlan
from .system import System

__all__ = ["Execution", "LOOPS"]

#: How the steps are taken: "auto" (compiled when it can, else Python), "compiled", "python".
LOOPS = ("auto", "compiled", "python")
#: Fewer steps than this in one `advance` take the Python loop (a block costs a checkpoint).
MIN_BLOCK_RUN = 64


class _Interrupted(KeyboardInterrupt):
    """An interrupt asked for by `Execution.interrupt`, taken between two steps (so the
    execution's state is that of a step boundary, and can be saved)."""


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
        Evaluated in this order on each block of samples, before the observers.
    loop : {"auto", "compiled", "python"}
        Who takes the steps (see the module docstring); `loop_used` and `loop_reason` say
        which did, once prepared.

    Warns
    -----
    UserWarning
        For each connection whose effective latency differs from its delay.
    PerSampleLoopNote
        Once per run, from `advance`, when "auto" runs the per-sample loop for a reason of the
        system (see the module docstring).
    """

    def __init__(self, system: System, observers: Sequence = (), derived: Sequence = (),
                 loop: str = "auto"):
        if loop not in LOOPS:
            raise ConfigurationError(f"execution: loop must be one of {', '.join(LOOPS)}, "
                                     f"not {loop!r}")
        system.validate()
        self.loop = loop
        self.loop_used: str | None = None     # "compiled", "blocks" or "python", once prepared
        self.loop_reason = ""                 # why not the compiled loop, when loop is "auto"
        self._note: str | None = None         # that reason, until the run has said it
        self._blocks: BlockRun | None = None
        self.system = system
        self._interrupt = False
        self._live = False             # prepared, and not finished: components set up
        self._k = 0                    # steps completed
        self._ending = None            # (status, message, failure) once the run has ended
        self._at_boundary = True       # the state is that of a step boundary (can be saved)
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
        # the recorder keeps the values of variables of other types than Float64 as they are
        self._recorder.bind_types({f"{c.name}.{v}": c.types[v] for c in components
                                   for v in c.outputs if v in c.types})
        typed = [tuple(s.split(".", 1)) for s in self._recorder.typed_signals]
        self._typed = bool(typed)
        signals = SignalPlan(components, system.components, self.derived, self.observers)
        self._signals = signals
        # the per-sample loop's blocks: one sample wide
        self._memory = [None] * len(self.derived)      # their last outputs (both loops)
        self._samples = SampleBlocks(signals, self.derived, self.observers, 1, self._memory)
        self._times = np.zeros(1)
        self._algorithm = FixedStepAlgorithm(
            components, system.connections, start=system.start, step=system.step,
            algorithm=system.algorithm, probes=signals.probes, typed_probes=typed)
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
        """Ask a running `run` (or `advance`) to stop before its next step, as a
        KeyboardInterrupt would (safe to call from a signal handler: the run checks it
        between steps, so the execution can still be saved)."""
        self._interrupt = True

    def latencies(self) -> dict[Connection, int]:
        """Effective latency of every connection, in steps."""
        return dict(self._algorithm.latencies)

    @property
    def algorithm(self) -> FixedStepAlgorithm:
        """The stepping algorithm (its `state_vector` and `state_layout`, for instance)."""
        return self._algorithm

    @property
    def step_index(self) -> int:
        """Steps completed so far, k (the next step is k, from t_k)."""
        return self._k

    @property
    def at_step_boundary(self) -> bool:
        """True while the state is that of a step boundary, so `save` can take it: always,
        except after a failure (or a KeyboardInterrupt) inside a step."""
        return self._at_boundary

    def run(self, *, raise_on_error: bool = False) -> Result:
        """Run from start to stop (or until an observer stops it, or a failure).

        `prepare`, `advance` to the stop time, `finish`.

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
        self.prepare()
        try:
            self.advance(self.n_steps)
        except BaseException:
            self._close()              # any other exception propagates, components freed
            raise
        return self.finish(raise_on_error=raise_on_error)

    def prepare(self) -> None:
        """Everything a run does before step 0: reset the derived signals, start the
        observers, set up the components and the algorithm (initial outputs, delay lines).

        A component that fails during set-up ends the run as failed (see `advance` and
        `finish`); any other exception propagates.
        """
        system = self.system
        info = RunInfo(start=system.start, step=system.step, stop=system.stop,
                       n_steps=self.n_steps, algorithm=self._algorithm.algorithm,
                       parameters=dict(system.parameters))
        for d in self.derived:
            d.reset()
        self._memory[:] = [None] * len(self.derived)
        for observer in self.observers:
            observer.start(info)
        self._k = 0
        self._ending = None
        self._at_boundary = True
        self._live = True
        try:
            self._algorithm.setup()   # an interrupt requested meanwhile is seen before step 0
            self._choose_loop()
        except ComponentError as exc:
            self._end(FAILED, str(exc), exc, at_boundary=False)
        except KeyboardInterrupt as exc:
            self._end(FAILED, f"interrupted at t={system.start:.10g} s", exc, at_boundary=False)
        except BaseException:
            self._close()
            raise

    def _choose_loop(self) -> None:
        """The compiled loop in blocks (`cosim.blocks`) when ``loop`` allows it and everything
        takes part, else the Python loop (``loop="compiled"``: a ConfigurationError saying
        what does not take part)."""
        self._blocks = reason = self._note = None
        used = "compiled"
        if self.loop == "python":
            reason = "the Python loop was asked for"
        else:
            args = (self._algorithm, self.derived, self.observers, self._signals,
                    self._components)
            sink = self._recorder.record_typed if self._typed else None
            run = BlockRun.plan(*args, memory=self._memory, typed=sink)
            if isinstance(run, str) and self.loop == "auto":
                # the compiled loop cannot take the steps (in-process components, no C
                # compiler): the Python steps in blocks, unless the observers or the
                # components refuse blocks too (then the per-sample loop, and the note)
                steps = BlockRun.plan(*args, python_steps=True, memory=self._memory,
                                      typed=sink)
                if not isinstance(steps, str):
                    run, used, self.loop_reason = steps, "blocks", run
            if isinstance(run, str):
                reason = run
            else:
                self._blocks = run
        if reason is not None and self.loop == "compiled":
            raise ConfigurationError(f"execution: the compiled loop cannot run this system: "
                                     f"{reason}")
        self.loop_used = "python" if self._blocks is None else used
        if used != "blocks":
            self.loop_reason = reason or ""
        if reason is not None and self.loop == "auto":
            self._note = reason

    def _say_per_sample(self) -> None:
        """The note that "auto" runs the per-sample loop, and why (once per run)."""
        reason, self._note = self._note, None
        warnings.warn(PerSampleLoopNote(f"the per-sample loop runs this system: {reason}"),
                      stacklevel=3)     # the caller of advance (run, or the user's code)

    def _take_interrupt(self) -> None:
        if self._interrupt:       # requested between two steps, never inside an FMU call
            self._interrupt = False       # taken
            raise _Interrupted

    def _end(self, status: str, message: str, failure: BaseException | None, *,
             at_boundary: bool = True) -> None:
        self._ending = (status, message, failure)
        self._at_boundary = at_boundary

    def advance(self, n: int) -> str | None:
        """Take up to `n` macro steps from the current step index, the derived signals and
        the observers seeing each sample as in `run`.

        Returns
        -------
        str or None
            The status once the run has ended (``"complete"``, ``"unstable"`` or
            ``"failed"``; further calls return it again), None while it can go on.

        Raises
        ------
        StateError
            If the execution is not prepared, or finished.
        """
        if not self._live:
            raise StateError("execution: advance needs a prepared execution (call prepare; "
                             "after finish, prepare again)")
        if self._ending is not None:
            return self._ending[0]
        start, h = self.system.start, self.system.step
        algorithm = self._algorithm
        sample = algorithm.sample
        samples = self._samples
        probes = samples.block[:len(sample), 0]     # sample k, as a block of one
        times = self._times
        completed = self._k
        stop = min(self.n_steps, completed + max(0, int(n)))
        blocks = self._blocks if stop - completed >= MIN_BLOCK_RUN else None
        if self._note is not None and stop - completed >= MIN_BLOCK_RUN:
            self._say_per_sample()
        try:
            if blocks is not None:
                blocks.completed = completed
                try:
                    reason = blocks.advance(stop, self._take_interrupt)
                finally:
                    completed = blocks.completed
                if reason:
                    self._k = completed
                    self._end(UNSTABLE, str(reason), None)
                    return UNSTABLE
            for k in range(completed, stop):
                self._take_interrupt()
                algorithm.step(k)
                completed = k + 1
                times[0] = start + k * h
                probes[:] = sample
                samples.derive(1)
                _, reason = samples.observe(k, times, 1)
                if self._typed:
                    self._recorder.record_typed(k, (tuple(algorithm.typed_sample),))
                if reason is not None:
                    self._k = completed
                    self._end(UNSTABLE, str(reason), None)
                    return UNSTABLE
        except ComponentError as exc:
            self._k = completed
            self._end(FAILED, str(exc), exc, at_boundary=False)
            return FAILED
        except KeyboardInterrupt as exc:
            self._k = completed
            self._end(FAILED, f"interrupted at t={start + completed * h:.10g} s", exc,
                      at_boundary=isinstance(exc, _Interrupted))
            return FAILED
        except BaseException:
            self._k = completed
            self._at_boundary = False
            raise
        self._k = completed
        if completed == self.n_steps:
            reason = self._observe_stop()
            if reason is not None:
                self._end(UNSTABLE, str(reason), None)
                return UNSTABLE
            self._end(COMPLETE, "", None)
            return COMPLETE
        return None

    def _observe_stop(self):
        """The sample at the stop time (k = n_steps, after the last step: see
        `FixedStepAlgorithm.stop_sample`) through the derived signals and the observers, as
        every loop does; an observer's reason to stop there, or None."""
        algorithm, samples = self._algorithm, self._samples
        algorithm.stop_sample()
        samples.block[:len(algorithm.sample), 0] = algorithm.sample
        self._times[0] = self.system.start + self.n_steps * self.system.step
        samples.derive_stop()
        _, reason = samples.observe(self.n_steps, self._times, 1)
        if self._typed:
            self._recorder.record_typed(self.n_steps, (tuple(algorithm.typed_sample),))
        return reason

    def finish(self, *, raise_on_error: bool = False) -> Result:
        """Terminate every component, finish the observers, and return the `Result`.

        A run finished before its end (neither complete, unstable nor failed) is marked
        failed, its message saying where it stopped.

        Parameters
        ----------
        raise_on_error : bool
            As in `run`.

        Raises
        ------
        KeyboardInterrupt
            If the run was interrupted, with ``.result`` attached (after terminating).
        """
        if not self._live:
            raise StateError("execution: finish needs a prepared execution (call prepare)")
        system = self.system
        completed = self._k
        status, message, failure = self._ending or (
            FAILED, f"finished at t={system.start + completed * system.step:.10g} s after "
                    f"{completed} of {self.n_steps} steps", None)
        problems = self._close()
        if problems and failure is None:
            status, message, failure = FAILED, str(problems[0]), problems[0]
        elif problems:
            message += "; also " + "; ".join(map(str, problems))
        result = self._result(status, message, completed)
        if isinstance(failure, KeyboardInterrupt) or (raise_on_error and failure is not None):
            failure.result = result
            raise failure
        return result

    def _close(self) -> list[ComponentError]:
        """Terminate the components and finish the observers (once per prepare)."""
        self._interrupt = False       # the request was for this run
        self._live = False
        problems = self._terminate(self.system.start + self._k * self.system.step)
        for observer in self.observers:
            observer.finish()
        return problems

    # -- state ---------------------------------------------------------------------------------

    def _signature(self) -> tuple:
        """What a saved state must share with this execution to be restored into it."""
        system = self.system
        return (("components", tuple(c.name for c in self._components)),
                ("start", system.start), ("step", system.step), ("n_steps", self.n_steps),
                ("algorithm", self._algorithm.algorithm),
                ("observers", tuple(type(o).__name__ for o in self.observers)),
                ("derived signals", tuple(n for d in self.derived for n in d.names)))

    def _check_live(self, what: str) -> None:
        if not self._live:
            raise StateError(f"execution: cannot {what} a state: the execution is not "
                             f"prepared (call prepare first; a finished one is prepared anew)")

    def save(self) -> ExecutionState:
        """The whole state between two steps (see `ExecutionState`).

        Raises
        ------
        StateError
            If the execution is not prepared or finished, if it failed inside a step (its
            state is no step boundary's), or if a component, observer or derived signal
            cannot save its state.
        """
        self._check_live("save")
        if not self._at_boundary:
            raise StateError(f"execution: cannot save the state: the run failed inside step "
                             f"{self._k} ({self._ending[1] if self._ending else 'an exception'})")
        derived = []
        for d in self.derived:
            if not hasattr(d, "get_state"):
                raise StateError(f"derived signal {d!r} has no get_state: it cannot be saved")
            derived.append(d.get_state())
        ending = self._ending
        ended = None if ending is None or ending[0] == FAILED else ending[:2]
        return ExecutionState(
            step=self._k, algorithm=self._algorithm.get_state(), derived=tuple(derived),
            observers=tuple(o.get_state() for o in self.observers), ended=ended,
            system=self._signature())

    def restore(self, state: ExecutionState) -> None:
        """Continue from a saved state: into a prepared execution of the same system (which
        then continues bit for bit as the one it was saved from).

        Raises
        ------
        StateError
            If the execution is not prepared, or the state is of another system (naming
            what differs).
        """
        self._check_live("restore")
        for (what, saved), (_, here) in zip(state.system, self._signature()):
            if saved != here:
                raise StateError(f"execution: the state was saved from a system with {what} "
                                 f"{saved!r}; this one has {here!r}")
        self._algorithm.set_state(state.algorithm)
        for d, saved in zip(self.derived, state.derived):
            d.set_state(saved)
        for observer, saved in zip(self.observers, state.observers):
            observer.set_state(saved)
        self._k = state.step
        self._ending = None if state.ended is None else (*state.ended, None)
        self._at_boundary = True

    def _result(self, status: str, message: str, completed: int) -> Result:
        """The recorded rows and the facts of the run."""
        system, algorithm = self.system, self._algorithm
        return Result(
            columns=self._recorder.columns,
            data=self._recorder.data,
            typed=self._recorder.typed,
            types={c: t.name for c, t in self._recorder.types.items()},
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

"""A run in blocks of steps: the compiled loop (`cosim.compiled_loop`), or where it cannot serve
(in-process components, no C compiler) the algorithm's Python steps (`PythonSteps`), takes up
to `CHUNK` steps at a time, writing every sample into an array (a row of samples per signal,
so that each signal's samples are contiguous), and the derived signals and the observers see the
block as arrays through the one protocol both loops use (`cosim.observers.SampleBlocks`:
``compute_block`` and ``observe_block``), with the same results as sample by sample.

What runs in blocks
-------------------
`refusal` says why a run cannot: a derived signal or observer written per sample, or whose
state a stop inside a block would have to restore and cannot be saved
(`cosim.observers.per_sample_reason`), a component whose state cannot be got, set and
serialized (a stop inside a block rewinds to a checkpoint). `Execution` then keeps its
per-sample loop, and says so.

A stop inside a block
---------------------
The observers say where they stop and take in the rows up to it only (`SampleBlocks.observe`:
the earliest row wins; among observers stopping at the same row, the first in order gives the
reason), as they would have seen them one by one. The derived signals are computed again up to
that row from their state at the start of the block, and the components are brought back to the
stop: the algorithm's state saved at the last checkpoint (taken every `REWIND` steps) is restored
and the steps from there to the stop replayed (in C, or in Python), unrecorded. So the run ends exactly where and
as the per-sample loop ends it.
"""

from __future__ import annotations

import numpy as np

from .compiled_loop import CompiledLoop
from .observers import SampleBlocks, per_sample_reason

__all__ = ["BlockRun", "PythonSteps", "refusal", "CHUNK", "REWIND"]

#: Steps per block (one call into C, then the observers on the block).
CHUNK = 4096
#: Padding of a block's rows, in samples: rows CHUNK apart (32 KiB) all fall in one set of
#: the L1 cache, so that the loop's writes of a sample (one per row) evicted each other.
PAD = 8
#: Steps between two checkpoints of the algorithm (the most a stop inside a block replays).
REWIND = 8 * CHUNK


def refusal(derived, observers, components) -> str | None:
    """Why a run cannot go in blocks (None if it can): `per_sample_reason` of the derived
    signals and observers, or a component whose state cannot be got, set and serialized (a
    stop inside a block rewinds to a checkpoint)."""
    reason = per_sample_reason(derived, observers)
    if reason is not None:
        return reason
    for c in components:
        if not (getattr(c, "can_get_set_state", False)
                and getattr(c, "can_serialize_state", False)):
            return (f"component {c.name!r} cannot get, set and serialize its state (a stop "
                    f"inside a block rewinds to a checkpoint)")
    return None


class PythonSteps:
    """The algorithm's own steps (`FixedStepAlgorithm.step`, as the per-sample loop takes them)
    behind the compiled loop's ``run``, for a system the compiled loop cannot serve: the steps
    in Python, the derived signals and the observers on blocks."""

    def __init__(self, algorithm):
        self.algorithm = algorithm
        self.typed_rows: list[tuple] = []   # the typed sample of each step recorded

    def run(self, k0: int, n: int, block=None):
        """Steps k0 .. k0+n-1, sample i into column i of ``block`` (when given; the typed
        sample into `typed_rows`, emptied first); ``(done, failure)``: the steps taken and
        the ComponentError that stopped them, or None."""
        from .errors import ComponentError
        step, sample = self.algorithm.step, self.algorithm.sample
        typed = self.algorithm.typed_sample if block is not None else None
        rows = self.typed_rows
        rows.clear()
        m = len(sample)
        for i in range(n):
            try:
                step(k0 + i)
            except ComponentError as exc:
                return i, exc
            if block is not None:
                block[:m, i] = sample
                if typed:
                    rows.append(tuple(typed))
        return n, None


class BlockRun:
    """The block-by-block `advance` of one prepared `Execution` (see the module docstring).

    Parameters
    ----------
    algorithm : FixedStepAlgorithm
        Set up.
    loop : CompiledLoop
        Its compiled loop.
    samples : SampleBlocks
        The derived signals and observers on blocks of ``CHUNK + PAD`` samples.
    """

    @classmethod
    def plan(cls, algorithm, derived, observers, signals, components, *,
             python_steps: bool = False, memory: list | None = None,
             typed=None) -> "BlockRun | str":
        """The block run of a set-up algorithm with its compiled loop (with ``python_steps``:
        with its Python steps), or a str saying why there is none (`CompiledLoop.plan`'s
        reason, or `refusal`'s); ``signals`` is the execution's `SignalPlan`, ``memory`` its
        derived signals' last outputs (`SampleBlocks`), ``typed(k0, rows)`` where the typed
        samples of the rows the observers took go (the recorder's `record_typed`)."""
        loop = PythonSteps(algorithm) if python_steps else CompiledLoop.plan(algorithm)
        reason = loop if isinstance(loop, str) else refusal(derived, observers, components)
        if reason is not None:
            return reason
        return cls(algorithm, loop, SampleBlocks(signals, derived, observers, CHUNK + PAD,
                                                 memory), typed)

    def __init__(self, algorithm, loop, samples: SampleBlocks, typed=None):
        self.algorithm, self.loop, self.samples = algorithm, loop, samples
        self.typed = typed
        self.completed = 0
        self._checkpoint = None

    def advance(self, stop: int, between) -> str | None:
        """Steps `completed` .. stop-1 in blocks, calling ``between()`` before each block
        (it may raise to interrupt). Returns the reason of an observer's stop (with
        `completed` just after that sample), or None; a component's failure is raised as
        the per-sample loop raises it, after the observers have seen the samples before it."""
        algorithm, samples = self.algorithm, self.samples
        start, h = algorithm.start, algorithm.step_size
        self._checkpoint = None
        while self.completed < stop:
            between()
            k0 = self.completed
            if self._checkpoint is None or k0 - self._checkpoint[0] >= REWIND:
                self._checkpoint = (k0, algorithm.get_state())
            saved = samples.derived_states()
            done, failure = self.loop.run(k0, min(CHUNK, stop - k0), samples.block)
            times = start + np.arange(k0, k0 + done, dtype=np.float64) * h
            samples.derive(done)
            n, reason = samples.observe(k0, times, done)
            if self.typed is not None:       # only the Python steps carry typed values
                self.typed(k0, getattr(self.loop, "typed_rows", ())[:n])
            if reason is not None:
                if n < done or failure is not None:
                    self._back_to(k0 + n, saved, n)
                self.completed = k0 + n
                return reason
            self.completed = k0 + done
            if failure is not None:
                raise failure
        return None

    def _back_to(self, k: int, saved: list, n: int) -> None:
        """The derived signals to sample k-1 (from their state at the block's start) and the
        algorithm to step k (from the checkpoint, replayed)."""
        self.samples.set_derived_states(saved)
        self.samples.derive(n)
        at, state = self._checkpoint
        self.algorithm.set_state(state)
        done, failure = self.loop.run(at, k - at)
        if failure is not None or done != k - at:      # the same steps passed before
            raise RuntimeError(f"replaying steps {at}..{k - 1} from a checkpoint failed: "
                               f"{failure}") from failure

"""A run in blocks of steps: the compiled loop (`cosim.compiled_loop`) takes up to `CHUNK`
steps at a time, writing every sample into an array (a row of samples per signal, so that
each signal's samples are contiguous), and the derived signals and the
observers then see the block as arrays, with the same results as sample by sample.

The block protocol
------------------
A derived signal takes part with ``compute_block(columns)``: ``columns`` is an (m, n) array of
its signals over m samples, it returns one array of m values per name, and it leaves its state
as ``compute`` would after the m samples. An observer takes part with
``stop_in_block(k0, times, rows)``, which only looks (no side effect) and returns
``(i, reason)`` for the first row i where ``observe`` would stop the run, or None, and
``observe_block(k0, times, rows)``, which does what ``observe`` does on each row. Both must be
defined where ``observe`` / ``compute`` is (a subclass that overrides ``observe`` alone does
not take part). `block_capable` checks this; `Execution` runs in blocks only when every derived
signal and every observer takes part, and keeps its Python loop otherwise. ``columns`` and
``rows`` are views into the run's buffers (not to be written), valid during the call only
(the next block overwrites them: copy what must be kept); each signal's samples are
contiguous in them (``rows[:, j]``).

A stop inside a block
---------------------
The observers first say where they would stop (the earliest row wins; among observers stopping
at the same row, the first in order gives the reason), then observe the rows up to it only, as
they would have seen them one by one. The derived signals are computed again up to that row from
their state at the start of the block, and the components are brought back to the stop: the
algorithm's state saved at the last checkpoint (taken every `REWIND` steps) is restored and
the steps from there to the stop replayed in C, unrecorded. So the run ends exactly where and as
the Python loop ends it.
"""

from __future__ import annotations

import numpy as np

from .compiled_loop import CompiledLoop
from .errors import ConfigurationError

__all__ = ["BlockRun", "block_capable", "refusal", "CHUNK", "REWIND"]

#: Steps per block (one call into C, then the observers on the block).
CHUNK = 4096
#: Padding of a block's rows, in samples: rows CHUNK apart (32 KiB) all fall in one set of
#: the L1 cache, so that the loop's writes of a sample (one per row) evicted each other.
PAD = 8
#: Steps between two checkpoints of the algorithm (the most a stop inside a block replays).
REWIND = 8 * CHUNK


def block_capable(obj, scalar: str, block: str) -> bool:
    """True if ``obj`` has ``block`` defined where (or below where) ``scalar`` is."""
    here = vars(obj) if hasattr(obj, "__dict__") else {}
    if block in here:
        return here[block] is not None
    if scalar in here:
        return False                 # a per-sample method given to this object alone
    mro = type(obj).__mro__
    owner = next((c for c in mro if scalar in vars(c)), None)
    has = next((c for c in mro if block in vars(c)), None)
    return (owner is not None and has is not None and issubclass(has, owner)
            and vars(has)[block] is not None)


def refusal(derived, observers, components) -> str | None:
    """Why a run cannot go in blocks (None if it can): a derived signal without
    ``compute_block`` or whose state cannot be saved (a stop inside a block restores it), an
    observer without ``observe_block`` and ``stop_in_block``, a component whose state cannot
    be got, set and serialized (a stop inside a block rewinds to a checkpoint)."""
    for d in derived:
        if not block_capable(d, "compute", "compute_block"):
            return f"derived signal {d!r} has no compute_block"
        try:
            d.get_state()
        except Exception as exc:
            return f"derived signal {d!r} cannot save its state ({exc})"
    for o in observers:
        if not (block_capable(o, "observe", "observe_block")
                and block_capable(o, "observe", "stop_in_block")):
            return f"observer {type(o).__name__} has no observe_block and stop_in_block"
    for c in components:
        if not (getattr(c, "can_get_set_state", False)
                and getattr(c, "can_serialize_state", False)):
            return f"component {c.name!r} cannot get, set and serialize its state"
    return None


def _columns(slots: list[int], width: int):
    """``(block, n) ->`` the (n, len(slots)) samples of those signals, ``block[slots, :n].T``
    (the block holds a row per signal, ``width`` samples wide, so each signal's samples are
    contiguous, and so are they in what this returns, read down a column): a view of the
    block when the slots are consecutive, else gathered into a buffer of its own, made (and
    touched) once and refilled at every block (a fresh array per block and observer made
    the page faults of new memory a third of the observers' time). What it returns is valid
    until the next block."""
    if slots and slots == list(range(slots[0], slots[0] + len(slots))):
        a, b = slots[0], slots[0] + len(slots)
        return lambda block, n: block[a:b, :n].T
    index = np.asarray(slots, dtype=np.intp)
    buffer = _touched((len(index), width))

    def gathered(block, n):
        np.take(block, index, axis=0, out=buffer, mode="clip")   # whole rows: the fast path
        return buffer[:, :n].T
    return gathered


def _touched(shape) -> np.ndarray:
    """A float64 array of zeros whose memory has been written (np.zeros maps it lazily: each
    4 KiB page would fault at its first write inside the step loop)."""
    a = np.empty(shape, dtype=np.float64)
    a.fill(0.0)
    return a


class BlockRun:
    """The block-by-block `advance` of one prepared `Execution` (see the module docstring).

    Parameters
    ----------
    algorithm : FixedStepAlgorithm
        Set up.
    loop : CompiledLoop
        Its compiled loop.
    derived, observers : list of (object, list of int)
        Each derived signal / observer with the slots it reads, in evaluation order; each
        derived signal's outputs go to ``first .. first + count - 1`` (given in ``outputs``).
    outputs : list of (int, int)
        (first, count) of each derived signal.
    n_values : int
        Width of the signal vector.
    """

    @classmethod
    def plan(cls, algorithm, derived, observers, signals, components) -> "BlockRun | str":
        """The block run of a set-up algorithm with its compiled loop, or a str saying why
        there is none (`CompiledLoop.plan`'s reason, or `refusal`'s); ``signals`` is the
        execution's `SignalPlan`."""
        loop = CompiledLoop.plan(algorithm)
        reason = loop if isinstance(loop, str) else refusal(derived, observers, components)
        if reason is not None:
            return reason
        return cls(algorithm, loop, list(zip(derived, signals.derived_slots)),
                   list(zip(observers, signals.observer_slots)),
                   [(first, count) for _, _, first, count in signals.derived], signals.size)

    def __init__(self, algorithm, loop, derived, observers, outputs, n_values):
        self.algorithm, self.loop = algorithm, loop
        width = CHUNK + PAD
        self._derived = [(d, _columns(slots, width), first, count)
                         for (d, slots), (first, count) in zip(derived, outputs)]
        self._observers = [(o, _columns(slots, width)) for o, slots in observers]
        self._block = _touched((n_values, width))        # a row per signal
        self.completed = 0
        self._checkpoint = None

    def advance(self, stop: int, between) -> str | None:
        """Steps `completed` .. stop-1 in blocks, calling ``between()`` before each block
        (it may raise to interrupt). Returns the reason of an observer's stop (with
        `completed` just after that sample), or None; a component's failure is raised as
        the Python loop raises it, after the observers have seen the samples before it."""
        algorithm, block = self.algorithm, self._block
        start, h = algorithm.start, algorithm.step_size
        self._checkpoint = None
        while self.completed < stop:
            between()
            k0 = self.completed
            if self._checkpoint is None or k0 - self._checkpoint[0] >= REWIND:
                self._checkpoint = (k0, algorithm.get_state())
            saved = [d.get_state() for d, *_ in self._derived]
            done, failure = self.loop.run(k0, min(CHUNK, stop - k0), block)
            times = start + np.arange(k0, k0 + done, dtype=np.float64) * h
            self._derive(done)
            seen = [columns(block, done) for _, columns in self._observers]   # gathered once
            first = self._first_stop(k0, times, seen)
            if first is not None:
                n, reason = first[0] + 1, first[1]
                if n < done or failure is not None:
                    self._back_to(k0 + n, saved, n)
                self._observe(k0, times, [rows[:n] for rows in seen], n)
                self.completed = k0 + n
                return reason
            self._observe(k0, times, seen, done)
            self.completed = k0 + done
            if failure is not None:
                raise failure
        return None

    def _derive(self, n: int) -> None:
        block = self._block
        for d, columns, first, count in self._derived:
            out = d.compute_block(columns(block, n))
            if len(out) != count:
                raise ConfigurationError(f"{d!r} returned {len(out)} values for {count} names")
            for i, column in enumerate(out):
                block[first + i, :n] = column

    def _first_stop(self, k0: int, times, seen: list) -> tuple[int, str] | None:
        best = None
        for (observer, _), rows in zip(self._observers, seen):
            said = observer.stop_in_block(k0, times, rows)
            if said is not None and (best is None or said[0] < best[0]):
                best = said
        return best

    def _observe(self, k0: int, times, seen: list, n: int) -> None:
        for (observer, _), rows in zip(self._observers, seen):
            observer.observe_block(k0, times[:n], rows)

    def _back_to(self, k: int, saved: list, n: int) -> None:
        """The derived signals to sample k-1 (from their state at the block's start) and the
        algorithm to step k (from the checkpoint, replayed)."""
        for (d, *_), state in zip(self._derived, saved):
            d.set_state(state)
        self._derive(n)
        at, state = self._checkpoint
        self.algorithm.set_state(state)
        done, failure = self.loop.run(at, k - at)
        if failure is not None or done != k - at:      # the same steps passed before
            raise RuntimeError(f"replaying steps {at}..{k - 1} from a checkpoint failed: "
                               f"{failure}") from failure

"""Observers (read-only watchers of a run) and derived signals, on blocks of samples.

Signals
-------
An observer declares the names it reads in ``signals``: ``"component.variable"``
for a component output, or the name of a derived signal (which must not begin
with a component's name and a dot, e.g. ``e_true.x`` beside a component ``plant``). The
execution resolves them to indices once. Sample k of a signal is, for a continuous component,
its output at t_k, for a sampled one its output after step k (see `cosim.latency`).

One protocol, on blocks of samples
----------------------------------
Derived signals and observers are written once, on a block of consecutive samples, and both
loops of a run call that one method (`SampleBlocks`): the compiled loop with up to
`cosim.blocks.CHUNK` samples at a time, the per-sample Python loop (the reference) with one.

* A derived signal: ``compute_block(columns)``, ``columns`` an (m, n) array of its signals
  over m samples (column j: signal j); it returns one array of m values per name, and leaves
  its state (an accumulator) as after those m samples. Derived signals are evaluated in the
  order given, before the observers, so one may read the outputs of an earlier one; they are
  reset at the start of each run.
* An observer: ``observe_block(k0, times, rows)``: samples k0 .. k0+m-1, ``times`` their t_k
  (m,), ``rows`` its signals (m, n). It returns None, or ``(i, reason)`` to stop the run as
  ``"unstable"`` at row i (the first row where it would stop), having then taken in rows
  0 .. i only, as it would have seen them one by one.

``columns`` and ``rows`` are views into the run's buffers, not to be written and valid during
the call only (copy what must be kept); each signal's samples are contiguous (``rows[:, j]``).

A stop
------
The run stops after the earliest row where an observer stops; every observer has then seen
the rows up to it and no further, and among the observers stopping at that row the first in
order gives the reason, exactly as sample by sample. An observer that never stops says so with
``stops = False`` (`Recorder`, a progress bar): it is called after the others, with the rows up
to the stop. The others (``stops = True``, the default) are called first, in order, each with
the rows up to the earliest stop so far; one that was given rows past a stop found later is
rewound (`set_state` of what `get_state` returned before the block) and given the rows up to
it again. So, in blocks, an observer that may stop and is followed by another that may stop
must have `get_state` and `set_state` (or the per-sample loop runs).

Written per sample
------------------
An observer with only the per-sample ``observe(k, t, values)`` (returning a non-empty reason
to stop), or a derived signal with only ``compute(values)`` (one value per name), written for
the loop before blocks, still runs, one sample at a time: it forces the per-sample loop, and
the execution says so (`cosim.errors.PerSampleLoopNote`, once per run).

State
-----
`Execution.save` takes every observer's and derived signal's ``get_state()`` (picklable) and
`Execution.restore` gives it back through ``set_state``, so that a restored run records and
decides as the uninterrupted one. An observer that keeps nothing between samples returns None.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigurationError, StateError

__all__ = ["RunInfo", "Observer", "Recorder", "DivergenceStop", "ChannelEnergyMonitor",
           "DerivedSignal", "SampleBlocks", "per_sample_reason"]

_LARGEST = float(np.finfo(np.float64).max)


@dataclass(frozen=True)
class RunInfo:
    """What an observer learns at the start of a run.

    Attributes
    ----------
    start, step, stop : float
        t_0, h and the end time, s.
    n_steps : int
        Number of macro steps; samples 0 .. n_steps are observed, the last one (at ``stop``)
        after the last step: the outputs as they stand at the stop time (a sampled
        component's last sample, held).
    algorithm : str
        ``"gauss-seidel"`` or ``"jacobi"``.
    parameters : dict
        The system's free-form parameters.
    """

    start: float
    step: float
    stop: float
    n_steps: int
    algorithm: str
    parameters: dict = field(default_factory=dict)


class Observer:
    """Base class of observers: give `signals` and `observe_block` (see the module docstring).

    Attributes
    ----------
    signals : tuple of str
        The signals read, in the order of the columns of ``rows``.
    stops : bool
        False for an observer that never stops a run (it is then called after those that
        may, with the rows up to their stop only, and never rewound).
    """

    signals: tuple[str, ...] = ()
    stops: bool = True

    def start(self, info: RunInfo) -> None:
        """Called once before sample 0."""

    def observe_block(self, k0: int, times: np.ndarray, rows: np.ndarray
                      ) -> tuple[int, str] | None:
        """See samples k0 .. k0+m-1 (``times`` (m,), ``rows`` (m, len(signals))); return None,
        or ``(i, reason)`` for the first row i where the run must stop, having taken in rows
        0 .. i only."""
        raise NotImplementedError(f"observer {type(self).__name__} does not implement "
                                  f"observe_block")

    def finish(self) -> None:
        """Called once after the last sample, also when the run stopped or failed."""

    def get_state(self) -> object:
        """What the observer keeps between samples, picklable (None if nothing).

        The default raises StateError: an observer that can be saved says what it keeps.
        """
        raise StateError(f"observer {type(self).__name__} cannot save its state: give it "
                         f"get_state and set_state (get_state returning None if it keeps "
                         f"nothing between samples)")

    def set_state(self, state: object) -> None:
        """Restore what `get_state` returned (after `start` of a run of the same system)."""
        raise StateError(f"observer {type(self).__name__} cannot restore a state")


class Recorder(Observer):
    """Record signals every `every` samples into a preallocated array.

    Parameters
    ----------
    columns : mapping of column name to signal name, or sequence of signal names
        A plain sequence uses the signal names as column names. ``"time"`` is
        always the first column and may not be given.
    every : int
        Record sample k when ``k % every == 0``, and the sample at the stop time (k =
        ``n_steps``) always.

    Notes
    -----
    Memory is ``(ceil(n_steps / every) + 1) * (1 + ncolumns)`` floats, allocated (and touched) once
    in `start` and kept a row per column (each column's samples contiguous, as a block
    delivers them and as `Result.column` reads them); `data` is the (rows, columns) view of
    it.

    A signal of another type than Float64 (`bind_types`: an integer, a boolean, a string, a
    binary) is also kept as its values are (`typed`): the execution hands them over for the
    rows it records (`record_typed`); its column in `data` is its number (NaN for strings
    and bytes, which are not in the signal vector).
    """

    stops = False

    def __init__(self, columns: Mapping[str, str] | Sequence[str], every: int = 1):
        if isinstance(columns, Mapping):
            names, signals = list(columns), list(columns.values())
        else:
            names = signals = list(columns)
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ConfigurationError(f"Recorder: every must be an integer >= 1, not {every!r}")
        seen = set()
        for name in names:
            if name == "time" or name in seen:
                raise ConfigurationError(
                    f"Recorder: column {name!r} is " + ("reserved" if name == "time" else "given twice"))
            seen.add(name)
        self.columns: tuple[str, ...] = ("time", *names)
        self.signals = tuple(signals)
        self._all_signals = self.signals     # what bind_types splits (it may run again)
        self.every = every
        self._store = np.empty((len(self.columns), 0))     # a row per column
        self._rows = 0
        self._last = 0          # the stop sample's k, recorded whatever `every` says
        self._placed = None     # with strings or bytes: the store rows of `signals`
        self.typed_columns: tuple[str, ...] = ()        # columns of another type than Float64
        self.typed_signals: tuple[str, ...] = ()        # their signals
        self.types: dict = {}                           # column -> VarType
        self._typed: list[list] = []                    # per typed column, its values

    def bind_types(self, types) -> None:
        """Learn the type of each signal that is not Float64 (``{signal: VarType}``, before
        the run's signals are resolved): those are kept as they are too (`typed`), and strings
        and bytes leave `signals` (their `data` column is NaN)."""
        columns = self.columns[1:]
        signals = self._all_signals
        typed = [(c, s) for c, s in zip(columns, signals) if s in types]
        self.typed_columns = tuple(c for c, _ in typed)
        self.typed_signals = tuple(s for _, s in typed)
        self.types = {c: types[s] for c, s in typed}
        numeric = [i for i, s in enumerate(signals) if s not in types or types[s].numeric]
        self.signals = tuple(signals[i] for i in numeric)
        self._placed = (None if len(numeric) == len(signals)
                        else np.array([1 + i for i in numeric], dtype=np.intp))

    def start(self, info: RunInfo) -> None:
        self._last = info.n_steps
        rows = -(-info.n_steps // self.every) + 1  # ceil, and the stop sample
        self._store = np.empty((len(self.columns), rows), dtype=np.float64)
        # touched now, before the first step: new memory costs a page fault per 4 KiB at its
        # first write (2-5 us each on a VM; a third of a compiled 2 s run's observer time),
        # which belongs to the set-up of a run, not to its steps
        self._store.fill(0.0 if self._placed is None else math.nan)
        self._rows = 0
        self._typed = [[] for _ in self.typed_columns]

    def record_typed(self, k0: int, rows) -> None:
        """The values of `typed_signals` at samples k0, k0 + 1, ... (a sequence of tuples),
        of which those this recorder records (as `observe_block` picks them) are kept."""
        if not self.typed_columns:
            return
        every, last = self.every, self._last
        for i, row in enumerate(rows):
            k = k0 + i
            if k % every == 0 or k == last:
                for column, value in zip(self._typed, row):
                    column.append(value)

    @property
    def typed(self) -> dict:
        """Each typed column's recorded values, in its type's column form (`VarType.dtype`:
        int64, uint64, bool, or object arrays of str or bytes)."""
        return {c: np.array(values, dtype=self.types[c].dtype)
                for c, values in zip(self.typed_columns, self._typed)}

    def observe_block(self, k0: int, times, rows) -> None:
        """Record the rows k0 + i with ``(k0 + i) % every == 0``, and the stop sample."""
        first = (-k0) % self.every
        picked = slice(first, len(times), self.every)
        n = len(range(first, len(times), self.every))
        row = self._rows
        placed = slice(1, None) if self._placed is None else self._placed
        self._store[0, row:row + n] = times[picked]
        self._store[placed, row:row + n] = rows[picked].T
        self._rows = row + n
        last = self._last - k0
        if 0 <= last < len(times) and last % self.every != first % self.every:
            self._store[0, self._rows] = times[last]       # the stop sample, off the grid
            self._store[placed, self._rows] = rows[last]
            self._rows += 1
        return None             # a recorder never stops a run

    def get_state(self) -> tuple:
        """``(rows, the rows so far)`` (a copy, shape (rows, 1 + ncolumns)), and the typed
        columns' values when there are any."""
        if self.typed_columns:
            return (self._rows, self.data.copy(), tuple(tuple(c) for c in self._typed))
        return (self._rows, self.data.copy())

    def set_state(self, state) -> None:
        rows, data = state[:2]
        typed = state[2] if len(state) > 2 else ()
        if rows > self.capacity or np.shape(data) != (rows, len(self.columns)) \
                or len(typed) != len(self.typed_columns):
            raise StateError(
                f"Recorder: the state has {rows} rows of shape {np.shape(data)} and "
                f"{len(typed)} typed columns; this run has room for {self.capacity} rows of "
                f"{len(self.columns)} columns, {len(self.typed_columns)} typed")
        self._store[:, :rows] = np.asarray(data).T
        self._rows = rows
        self._typed = [list(c) for c in typed]

    @property
    def data(self) -> np.ndarray:
        """The recorded rows (a view), shape (rows, 1 + ncolumns)."""
        return self._store[:, : self._rows].T

    @property
    def capacity(self) -> int:
        """Rows allocated for the run."""
        return self._store.shape[1]


class DivergenceStop(Observer):
    """Stop the run at the first sample where a watched signal diverges.

    Parameters
    ----------
    limits : mapping of signal name to float
        Stop when ``|value| > limit`` (or the value is not finite).
    check_finite : sequence of str
        Further signals that stop the run when not finite.
    """

    def __init__(self, limits: Mapping[str, float], check_finite: Sequence[str] = ()):
        bounds: dict[str, float] = {}
        for name, limit in limits.items():
            if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit >= 0:
                raise ConfigurationError(f"DivergenceStop: limit of {name!r} must be a number >= 0, not {limit!r}")
            bounds[name] = float(limit)
        for name in check_finite:
            bounds.setdefault(name, math.inf)
        self.signals = tuple(bounds)
        self._bounded = [(i, lim) for i, lim in enumerate(bounds.values()) if lim != math.inf]
        # |v| <= bound for every value of a sample that goes on: the limit, or the largest
        # float for a signal only checked to be finite (so that an infinity fails too, as a
        # NaN fails every comparison)
        self._bounds = np.array([min(lim, _LARGEST) for lim in bounds.values()])

    def observe_block(self, k0: int, times, rows) -> tuple[int, str] | None:
        """The first row with a value not finite or past its limit, and why."""
        within = np.abs(rows) <= self._bounds       # v > limit or -v > limit: not within
        if within.all():
            return None        # the usual block
        i = int(np.flatnonzero(~within.all(axis=1))[0])
        return i, self._reason(float(times[i]), [float(v) for v in rows[i]])

    def _reason(self, t: float, values: list[float]) -> str:
        """Why the run stops at this sample (one that has a value not finite or past its
        limit): the first value not finite, else the first past its limit."""
        for name, v in zip(self.signals, values):
            if not math.isfinite(v):
                return f"{name} = {v} is not finite at t = {t:.10g} s"
        for i, limit in self._bounded:
            v = values[i]
            if v > limit or -v > limit:
                return f"{self.signals[i]} = {v:.6g} exceeds the limit {limit:g} at t = {t:.10g} s"
        raise AssertionError(f"DivergenceStop: no reason to stop at t = {t:.10g} s")

    def get_state(self) -> None:
        """Nothing: each sample is judged on its own."""
        return None

    def set_state(self, state: None) -> None:
        pass


class ChannelEnergyMonitor(Observer):
    """Watch the energy stored in a wave channel: its minimum, and a passivity guard.

    The energy itself is a derived signal computed by the controllers' formula
    (`controllers.ChannelEnergy`); this observer only reads it.

    Parameters
    ----------
    signal : str
        Name of the energy signal (J).
    floor : float or None
        Stop the run as unstable when the energy falls below this (a passive channel never
        goes below zero; a small negative floor leaves room for rounding). None: never stop.

    Attributes
    ----------
    minimum, t_minimum : float
        Smallest energy seen and when (NaN before the first sample; a NaN sample resets it:
        the next sample is the new minimum).
    """

    def __init__(self, signal: str = "E_channel", floor: float | None = -1e-9):
        self.signals = (signal,)
        self.floor = floor
        self.stops = floor is not None
        self.minimum = math.nan
        self.t_minimum = math.nan

    def start(self, info: RunInfo) -> None:
        self.minimum = math.nan
        self.t_minimum = math.nan

    def observe_block(self, k0: int, times, rows) -> tuple[int, str] | None:
        """The minimum over the rows up to the first below the floor (which stops the run)."""
        e = rows[:, 0]
        if not len(e):
            return None
        i = int(np.argmin(e))        # the first of equal minima, or the first NaN
        low = e[i]
        stop = None
        if self.floor is not None and not low >= self.floor:    # below, or a NaN among them
            below = np.flatnonzero(e < self.floor)
            if len(below):
                j = int(below[0])
                stop = j, (f"{self.signals[0]} = {float(e[j]):.6g} J fell below "
                           f"{self.floor:g} J at t = {float(times[j]):.10g} s: the wave "
                           f"channel generated energy (passivity violated)")
                e = e[:j + 1]
                i = int(np.argmin(e))
                low = e[i]
        if math.isnan(low):          # a NaN resets the minimum: the samples in order
            for t, v in zip(times, e):
                if not v >= self.minimum:    # also true while minimum is NaN
                    self.minimum, self.t_minimum = float(v), float(t)
        elif not low >= self.minimum:
            self.minimum, self.t_minimum = float(low), float(times[i])
        return stop

    def get_state(self) -> tuple[float, float]:
        """``(minimum, t_minimum)``."""
        return (self.minimum, self.t_minimum)

    def set_state(self, state) -> None:
        self.minimum, self.t_minimum = state


class DerivedSignal:
    """A named computation on other signals, on blocks of samples, evaluated before observers.

    Subclass and override `compute_block` (and `reset`, `get_state` and `set_state` if it keeps
    state), or use `from_function`. Any object with the same members is accepted (and saved by
    `Execution.save` if it has `get_state` and `set_state` too).

    Parameters
    ----------
    names : sequence of str
        Names of the values produced (new; not starting with ``<component>.``).
    signals : sequence of str
        Names of the values read (component outputs or earlier derived names).
    """

    def __init__(self, names: Sequence[str], signals: Sequence[str]):
        self.names = tuple(names)
        self.signals = tuple(signals)

    def reset(self) -> None:
        """Forget any state; called at the start of each run."""

    def get_state(self) -> object:
        """What the signal keeps between samples, picklable.

        The default: None for a signal without state; StateError for one that has its own
        `reset` (so it keeps state) but not its own `get_state`.
        """
        self._check_stateless()
        return None

    def set_state(self, state: object) -> None:
        """Restore what `get_state` returned (the default: nothing to restore)."""
        self._check_stateless()

    def _check_stateless(self) -> None:
        if type(self).reset is not DerivedSignal.reset or "reset" in vars(self):
            raise StateError(f"{self!r} keeps state (it has a reset) but cannot save it: "
                             f"give it get_state and set_state")

    def compute_block(self, columns: np.ndarray) -> Sequence[np.ndarray]:
        """One array of m values per name from ``columns``, the (m, len(signals)) samples of
        `signals`; the state left as after those m samples."""
        raise NotImplementedError(f"{type(self).__name__} {self.names} does not implement "
                                  f"compute_block")

    @classmethod
    def from_function(
        cls,
        names: Sequence[str],
        signals: Sequence[str],
        fn: Callable[[Sequence[float]], Sequence[float]] | None = None,
        reset: Callable[[], None] | None = None,
        *,
        get_state: Callable[[], object] | None = None,
        set_state: Callable[[object], None] | None = None,
        block: Callable[[np.ndarray], Sequence[np.ndarray]] | None = None,
    ) -> "DerivedSignal":
        """Wrap ``block(columns) -> outputs`` as a derived signal (see `compute_block`).

        A signal that keeps state (``block`` is a closure over an accumulator) gives
        ``reset()`` and, to be saved with the execution, ``get_state()`` and
        ``set_state(state)``. ``fn(values) -> outputs``, one sample at a time, is the form
        written before blocks: used only without ``block``, it forces the per-sample loop.
        """
        if (get_state is None) != (set_state is None):
            raise ConfigurationError(f"DerivedSignal {tuple(names)}: give both get_state and "
                                     f"set_state, or neither")
        if fn is None and block is None:
            raise ConfigurationError(f"DerivedSignal {tuple(names)}: give block (the function "
                                     f"on blocks of samples)")
        signal = cls(names, signals)
        if block is not None:
            signal.compute_block = block
        else:
            signal.compute = fn
        if reset is not None:
            signal.reset = reset
        if get_state is not None:
            signal.get_state, signal.set_state = get_state, set_state
        return signal

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {', '.join(self.names)} <- {', '.join(self.signals)}>"


# -- the protocol, as both loops call it -----------------------------------------------------

def _written_per_sample(obj, block: str, sample: str, base: type) -> bool | None:
    """False if ``obj``'s nearest definition (the object's own, then its classes' below
    ``base``) is the block method, True if it is the per-sample one, None if neither."""
    spaces = [vars(obj)] if hasattr(obj, "__dict__") else []
    spaces += [vars(c) for c in type(obj).__mro__ if c not in (base, object)]
    for space in spaces:
        if space.get(block) is not None:
            return False
        if space.get(sample) is not None:
            return True
    return None


def _name(observer) -> str:
    return type(observer).__name__


def per_sample_reason(derived: Sequence, observers: Sequence) -> str | None:
    """Why these derived signals and observers must be run sample by sample (None if they
    can take blocks): one written per sample, a derived signal that cannot save its state (a
    stop inside a block restores it), an observer that may stop, is followed by another that
    may, and cannot save its state (a stop by the later one inside a block rewinds it)."""
    for d in derived:
        if _written_per_sample(d, "compute_block", "compute", DerivedSignal):
            return f"derived signal {d!r} is written per sample (compute, no compute_block)"
        try:
            d.get_state()
        except Exception as exc:
            return f"derived signal {d!r} cannot save its state ({exc})"
    for o in observers:
        if _written_per_sample(o, "observe_block", "observe", Observer):
            return (f"observer {_name(o)} is written per sample (observe(k, t, values), no "
                    f"observe_block)")
    stoppers = [o for o in observers if getattr(o, "stops", True)]
    for o in stoppers[:-1]:
        try:
            o.get_state()
        except Exception as exc:
            return (f"observer {_name(o)} may stop the run and cannot save its state ({exc}): a "
                    f"stop by a later observer inside a block would rewind it")
    return None


def _touched(shape) -> np.ndarray:
    """A float64 array of zeros whose memory has been written (np.zeros maps it lazily: each
    4 KiB page would fault at its first write inside the step loop)."""
    a = np.empty(shape, dtype=np.float64)
    a.fill(0.0)
    return a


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
    if not slots:
        return lambda block, n: block[0:0, :n].T
    index = np.asarray(slots, dtype=np.intp)
    buffer = _touched((len(index), width))

    def gathered(block, n):
        np.take(block, index, axis=0, out=buffer, mode="clip")   # whole rows: the fast path
        return buffer[:, :n].T
    return gathered


def _observe_per_sample(observer):
    """``observe_block`` of an observer written per sample: its ``observe(k, t, values)`` on
    each row (values as floats), the first non-empty reason stopping at that row."""
    observe = observer.observe

    def observe_block(k0, times, rows):
        for i in range(len(times)):
            said = observe(k0 + i, float(times[i]), [float(v) for v in rows[i]])
            if said:
                return i, str(said)
        return None
    return observe_block


def _compute_per_sample(d, count: int):
    """``compute_block`` of a derived signal written per sample: its ``compute(values)`` on
    each row."""
    compute = d.compute

    def compute_block(columns):
        out = []
        for row in columns:
            values = compute([float(v) for v in row])
            if len(values) != count:
                raise ConfigurationError(f"{d!r} returned {len(values)} values for {count} names")
            out.append(values)
        return np.array(out, dtype=np.float64).reshape(len(out), count).T
    return compute_block


def _protocol_method(obj, block: str, sample: str, base: type, adapt):
    """The block method both loops call: ``obj``'s own, or its per-sample one adapted."""
    per_sample = _written_per_sample(obj, block, sample, base)
    if per_sample is None:
        what = "derived signal" if base is DerivedSignal else "observer"
        raise ConfigurationError(f"{what} {obj!r} has no {block} (nor a per-sample {sample})")
    return adapt() if per_sample else getattr(obj, block)


class SampleBlocks:
    """The derived signals and observers of one execution on blocks of consecutive samples,
    as both loops call them: the compiled loop with up to `width` samples per block, the
    per-sample loop with one (see the module docstring for the protocol and a stop).

    A loop writes the probes of samples k0 .. k0+n-1 into the first rows of `block` (a row
    per signal of the execution's `SignalPlan`, `width` samples wide), then calls `derive`
    and `observe`.

    Parameters
    ----------
    signals : SignalPlan
        Where each signal lives.
    derived, observers : sequence
        As given to the execution (in its order).
    width : int
        Samples per block at most.
    memory : list, optional
        Where each derived signal's outputs at the last sample derived are kept (one entry per
        derived signal; shared by the SampleBlocks of one execution, so that the stop sample
        sees the last ones whichever loop derived them).
    """

    def __init__(self, signals, derived: Sequence, observers: Sequence, width: int,
                 memory: list | None = None):
        self.width = width
        self.block = _touched((signals.size, width))      # a row per signal
        self.fresh_at_stop = signals.fresh_at_stop
        self.memory = memory if memory is not None else [None] * len(derived)
        self.derived = list(derived)
        self._derived = []
        for d, slots, (_, _, first, count) in zip(self.derived, signals.derived_slots,
                                                  signals.derived):
            compute = _protocol_method(d, "compute_block", "compute", DerivedSignal,
                                       lambda d=d, count=count: _compute_per_sample(d, count))
            self._derived.append((compute, _columns(slots, width), first, count, d))
        stoppers, others = [], []
        for o, slots in zip(observers, signals.observer_slots):
            call = _protocol_method(o, "observe_block", "observe", Observer,
                                    lambda o=o: _observe_per_sample(o))
            (stoppers if getattr(o, "stops", True) else others).append(
                (o, call, _columns(slots, width)))
        # every stopper but the last may be told rows past a later one's stop: rewound
        self._stoppers = [(o, call, columns, i < len(stoppers) - 1)
                          for i, (o, call, columns) in enumerate(stoppers)]
        self._others = others

    def derived_states(self) -> list:
        """Each derived signal's `get_state`."""
        return [d.get_state() for d in self.derived]

    def set_derived_states(self, states: list) -> None:
        for d, state in zip(self.derived, states):
            d.set_state(state)

    def derive(self, n: int) -> None:
        """The derived signals on the block's first n samples, their outputs into its rows."""
        block = self.block
        memory = self.memory
        for j, (compute, columns, first, count, d) in enumerate(self._derived):
            out = compute(columns(block, n))
            if len(out) != count:
                raise ConfigurationError(f"{d!r} returned {len(out)} values for {count} names")
            for i, column in enumerate(out):
                block[first + i, :n] = column
            if n:
                memory[j] = block[first:first + count, n - 1].copy()

    def derive_stop(self) -> None:
        """The derived signals on the sample at the stop time (in the block's first column):
        one that reads a fresh value there (a continuous component's output, or a derived
        signal that does) is computed on it; one whose every input is held (sampled
        components' last samples) holds its last outputs, its state untouched (an
        accumulator of their samples must not count the last one twice)."""
        block = self.block
        fresh = self.fresh_at_stop
        for j, (compute, columns, first, count, d) in enumerate(self._derived):
            last = self.memory[j]
            if fresh[first] or last is None:
                out = compute(columns(block, 1))
                if len(out) != count:
                    raise ConfigurationError(f"{d!r} returned {len(out)} values for {count} "
                                             f"names")
                for i, column in enumerate(out):
                    block[first + i, :1] = column
            else:
                block[first:first + count, 0] = last

    def observe(self, k0: int, times: np.ndarray, n: int) -> tuple[int, str | None]:
        """The observers on the block's first n samples (k0 .. k0+n-1 at ``times``).

        Returns
        -------
        (int, str or None)
            The samples the observers took in (n, or up to and with the row of a stop) and
            the reason of the stop (None: no stop).
        """
        block = self.block
        cut, best = n, None              # rows handed out; (row, reason) of the stop
        told = []                        # the stoppers called: (call, rows, state before)
        for o, call, columns, rewound in self._stoppers:
            rows = columns(block, cut)
            state = o.get_state() if rewound and cut > 1 else None
            said = call(k0, times[:cut], rows)
            if said is not None:
                i, reason = self._stop(o, said, cut)
                if best is None or i < best[0]:
                    if i + 1 < cut:      # the earlier ones saw rows past the stop: rewind
                        for p, p_call, p_rows, p_state in told:
                            p.set_state(p_state)
                            p_call(k0, times[:i + 1], p_rows[:i + 1])
                    best, cut = (i, reason), i + 1
            told.append((o, call, rows, state))
        for o, call, columns in self._others:
            said = call(k0, times[:cut], columns(block, cut))
            if said is not None:
                raise ConfigurationError(f"observer {_name(o)} stopped the run ({said!r}) but "
                                         f"says it never does (stops = False)")
        return cut, None if best is None else best[1]

    @staticmethod
    def _stop(observer, said, m: int) -> tuple[int, str]:
        """``said`` checked: ``(row, reason)``, 0 <= row < m, the reason a non-empty str."""
        try:
            i, reason = said
            ok = 0 <= int(i) < m and isinstance(reason, str) and reason != ""
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ConfigurationError(
                f"observer {_name(observer)}: observe_block returned {said!r}; expected None "
                f"or (row, reason) with 0 <= row < {m} and a non-empty reason")
        return int(i), reason

"""Observers (read-only watchers of a run) and derived signals.

Signals
-------
An observer declares the names it reads in ``signals``: ``"component.variable"``
for a component output, or the name of a derived signal (which must not begin
with a component's name and a dot, e.g. ``e_true.x`` beside a component ``plant``). The
execution resolves them to indices once. After each completed macro step k it
calls ``observe(k, t_k, values)`` with sample k of each signal, in the
observer's own order (for a continuous component that is its output at t_k, for
a sampled one its output after step k; see `cosim.latency`). Returning a
non-empty string stops the run as ``"unstable"`` with that reason; all observers
still see that sample.

Derived signals
---------------
A derived signal computes named values from other signals, per sample, before
the observers run; it may keep state (an accumulator) and is reset at the start
of each run. Derived signals are evaluated in the order given, so one may read
the outputs of an earlier one.

State
-----
`Execution.save` takes every observer's and derived signal's ``get_state()`` (picklable) and
`Execution.restore` gives it back through ``set_state``, so that a restored run records and
decides as the uninterrupted one. An observer that keeps nothing between samples returns None.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigurationError, StateError

__all__ = ["RunInfo", "Observer", "Recorder", "DivergenceStop", "ChannelEnergyMonitor",
           "DerivedSignal"]


@dataclass(frozen=True)
class RunInfo:
    """What an observer learns at the start of a run.

    Attributes
    ----------
    start, step, stop : float
        t_0, h and the end time, s.
    n_steps : int
        Number of macro steps; samples 0 .. n_steps-1 are observed.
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


class Observer(ABC):
    """Base class of observers; only `signals` and `observe` are required."""

    signals: tuple[str, ...] = ()

    def start(self, info: RunInfo) -> None:
        """Called once before sample 0."""

    @abstractmethod
    def observe(self, k: int, t: float, values: Sequence[float]) -> str | None:
        """See sample k (time t_k); return a non-empty reason to stop the run."""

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
        Record sample k when ``k % every == 0``.

    Notes
    -----
    Memory is ``ceil(n_steps / every) * (1 + ncolumns)`` floats, allocated (and touched) once
    in `start` and kept a row per column (each column's samples contiguous, as a block run
    delivers them and as `Result.column` reads them); `data` is the (rows, columns) view of
    it.
    """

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
        self.every = every
        self._store = np.empty((len(self.columns), 0))     # a row per column
        self._rows = 0

    def start(self, info: RunInfo) -> None:
        rows = -(-info.n_steps // self.every)  # ceil
        self._store = np.empty((len(self.columns), rows), dtype=np.float64)
        # touched now, before the first step: new memory costs a page fault per 4 KiB at its
        # first write (2-5 us each on a VM; a third of a compiled 2 s run's observer time),
        # which belongs to the set-up of a run, not to its steps
        self._store.fill(0.0)
        self._rows = 0

    def observe(self, k: int, t: float, values: Sequence[float]) -> None:
        if k % self.every == 0:
            row = self._rows
            self._store[0, row] = t
            self._store[1:, row] = values
            self._rows = row + 1
        return None

    def stop_in_block(self, k0: int, times, rows) -> None:
        return None             # a recorder never stops a run

    def observe_block(self, k0: int, times, rows) -> None:
        """`observe` on each row: rows k0 + i with ``(k0 + i) % every == 0`` are recorded."""
        first = (-k0) % self.every
        picked = slice(first, len(times), self.every)
        n = len(range(first, len(times), self.every))
        row = self._rows
        self._store[0, row:row + n] = times[picked]
        self._store[1:, row:row + n] = rows[picked].T
        self._rows = row + n

    def get_state(self) -> tuple[int, np.ndarray]:
        """``(rows, the rows so far)`` (a copy, shape (rows, 1 + ncolumns))."""
        return (self._rows, self.data.copy())

    def set_state(self, state) -> None:
        rows, data = state
        if rows > self.capacity or np.shape(data) != (rows, len(self.columns)):
            raise StateError(
                f"Recorder: the state has {rows} rows of shape {np.shape(data)}; this run has "
                f"room for {self.capacity} rows of {len(self.columns)} columns")
        self._store[:, :rows] = np.asarray(data).T
        self._rows = rows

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
        self._limits = list(bounds.values())
        self._bounded = [(i, lim) for i, lim in enumerate(self._limits) if lim != math.inf]

    def observe(self, k: int, t: float, values: Sequence[float]) -> str | None:
        total = sum(values)
        if total - total != 0.0:    # a NaN or an infinity among the values (or an overflow)
            for i, v in enumerate(values):
                if not math.isfinite(v):
                    return f"{self.signals[i]} = {v} is not finite at t = {t:.10g} s"
        for i, limit in self._bounded:
            v = values[i]
            if v > limit or -v > limit:
                return f"{self.signals[i]} = {v:.6g} exceeds the limit {limit:g} at t = {t:.10g} s"
        return None

    def stop_in_block(self, k0: int, times, rows) -> tuple[int, str] | None:
        """The first row where `observe` stops, and its reason (from `observe` itself)."""
        if not len(rows):
            return None
        total = rows.sum()     # not finite iff a value is not (or the sum overflows)
        if total - total == 0.0:
            if not any(rows[:, i].max() > limit or -rows[:, i].min() > limit
                       for i, limit in self._bounded):
                return None    # the usual block: all finite, all within (no temporaries)
            bad = np.zeros(len(rows), dtype=bool)
        else:
            bad = ~np.isfinite(rows).all(axis=1)
        for i, limit in self._bounded:
            bad |= np.abs(rows[:, i]) > limit     # v > limit or -v > limit; NaN: neither
        hits = np.flatnonzero(bad)
        if not len(hits):
            return None
        i = int(hits[0])
        return i, self.observe(k0 + i, float(times[i]), [float(v) for v in rows[i]])

    def observe_block(self, k0: int, times, rows) -> None:
        pass                    # each sample is judged on its own: nothing kept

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
        Smallest energy seen and when (NaN before the first sample).
    """

    def __init__(self, signal: str = "E_channel", floor: float | None = -1e-9):
        self.signals = (signal,)
        self.floor = floor
        self.minimum = math.nan
        self.t_minimum = math.nan

    def start(self, info: RunInfo) -> None:
        self.minimum = math.nan
        self.t_minimum = math.nan

    def observe(self, k: int, t: float, values: Sequence[float]) -> str | None:
        e = values[0]
        if not e >= self.minimum:  # also true while minimum is NaN
            self.minimum, self.t_minimum = e, t
        if self.floor is not None and e < self.floor:
            return self._violation(e, t)
        return None

    def _violation(self, e: float, t: float) -> str:
        return (f"{self.signals[0]} = {e:.6g} J fell below {self.floor:g} J at t = {t:.10g} s: "
                f"the wave channel generated energy (passivity violated)")

    def stop_in_block(self, k0: int, times, rows) -> tuple[int, str] | None:
        if self.floor is None:
            return None
        hits = np.flatnonzero(rows[:, 0] < self.floor)
        if not len(hits):
            return None
        i = int(hits[0])
        return i, self._violation(float(rows[i, 0]), float(times[i]))

    def observe_block(self, k0: int, times, rows) -> None:
        """The minimum over the rows, as `observe` keeps it sample by sample (the first of
        equal minima; a NaN resets it, so a block with NaNs goes sample by sample)."""
        e = rows[:, 0]
        if not len(e):
            return
        if np.isnan(e).any():
            for t, v in zip(times, e):
                if not v >= self.minimum:
                    self.minimum, self.t_minimum = float(v), float(t)
            return
        i = int(np.argmin(e))
        if not e[i] >= self.minimum:
            self.minimum, self.t_minimum = float(e[i]), float(times[i])

    def get_state(self) -> tuple[float, float]:
        """``(minimum, t_minimum)``."""
        return (self.minimum, self.t_minimum)

    def set_state(self, state) -> None:
        self.minimum, self.t_minimum = state


class DerivedSignal:
    """A named computation on other signals, evaluated per sample before observers.

    Subclass and override `compute` (and `reset`, `get_state` and `set_state` if it keeps
    state), or use `from_function`. Any object with the same four members is accepted (and
    saved by `Execution.save` if it has `get_state` and `set_state` too).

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

    def compute(self, values: Sequence[float]) -> Sequence[float]:
        """Return one value per name from the current values of `signals`."""
        raise NotImplementedError(f"{type(self).__name__} {self.names} does not implement compute")

    @classmethod
    def from_function(
        cls,
        names: Sequence[str],
        signals: Sequence[str],
        fn: Callable[[Sequence[float]], Sequence[float]],
        reset: Callable[[], None] | None = None,
        *,
        get_state: Callable[[], object] | None = None,
        set_state: Callable[[object], None] | None = None,
        block: Callable[[np.ndarray], Sequence[np.ndarray]] | None = None,
    ) -> "DerivedSignal":
        """Wrap ``fn(values) -> outputs`` as a derived signal.

        A signal that keeps state (``fn`` is a closure over an accumulator) gives ``reset()``
        and, to be saved with the execution, ``get_state()`` and ``set_state(state)``.
        ``block(columns) -> outputs`` is ``fn`` on m samples at once (an (m, n) array in, one
        array of m values per name out, the state left as after m calls of ``fn``: the same
        numbers, see `cosim.blocks`); with it the signal runs in the compiled loop's blocks.
        """
        if (get_state is None) != (set_state is None):
            raise ConfigurationError(f"DerivedSignal {tuple(names)}: give both get_state and "
                                     f"set_state, or neither")
        signal = cls(names, signals)
        signal.compute = fn
        if block is not None:
            signal.compute_block = block
        if reset is not None:
            signal.reset = reset
        if get_state is not None:
            signal.get_state, signal.set_state = get_state, set_state
        return signal

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {', '.join(self.names)} <- {', '.join(self.signals)}>"

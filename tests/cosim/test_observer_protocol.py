"""The one observer protocol (cosim/observers.py): derived signals and observers are written once,
on blocks of consecutive samples (``compute_block``, ``observe_block``), and both loops call
those methods through `SampleBlocks`, the per-sample loop (the reference) with blocks of one
sample. A run cut into blocks anyhow gives exactly what its samples give one by one, with
several observers that stop (the earliest stop wins, the first in order at that row gives the
reason, an observer told rows past a later one's stop is rewound); code written per sample
(``observe(k, t, values)``, ``compute(values)``) still runs and forces the per-sample loop; a
run that falls back to the per-sample loop says so on stderr once, naming the offender and why,
and one the compiled loop serves says nothing."""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from wavecosim.cosim import execution as execution_module
from wavecosim.cosim.app.system.scenarios import build
from wavecosim.cosim.errors import ConfigurationError, PerSampleLoopNote
from wavecosim.cosim.execution import Execution
from wavecosim.cosim.observers import (
    ChannelEnergyMonitor,
    DerivedSignal,
    DivergenceStop,
    Observer,
    Recorder,
    RunInfo,
    SampleBlocks,
    per_sample_reason,
)
from wavecosim.cosim.system import System

from tests.cosim.mocks import Accumulator, Counter, Identity
from tests.cosim.test_cli import wavecosim

H = 1e-4


# -- a block gives what its samples give one by one --------------------------------------------

class Streak(Observer):
    """Stops when its signal has been above `level` for `need` samples in a row (a state kept
    from block to block: the streak so far)."""

    def __init__(self, signal, level, need):
        self.signals, self.level, self.need = (signal,), level, need
        self.streak = 0

    def start(self, info):
        self.streak = 0

    def observe_block(self, k0, times, rows):
        for i, v in enumerate(rows[:, 0]):
            self.streak = self.streak + 1 if v > self.level else 0
            if self.streak >= self.need:
                return i, f"{self.signals[0]} above {self.level} for {self.need} samples at k = {k0 + i}"
        return None

    def get_state(self):
        return self.streak

    def set_state(self, state):
        self.streak = state


class Seen(Observer):
    """Never stops; counts the rows it is given and sums its signal (what a stop must cut)."""

    stops = False

    def __init__(self, signal):
        self.signals = (signal,)
        self.rows, self.total = 0, 0.0

    def observe_block(self, k0, times, rows):
        assert k0 == self.rows      # the samples in order, each once
        self.rows += len(rows)
        self.total = float(np.add.accumulate(np.concatenate(([self.total], rows[:, 0])))[-1])
        return None

    def get_state(self):
        return (self.rows, self.total)

    def set_state(self, state):
        self.rows, self.total = state


def running_sum() -> DerivedSignal:
    """``acc`` = running sum of ``b``, in order (a state that a stop inside a block restores)."""
    total = [0.0]

    def block(columns):
        with np.errstate(invalid="ignore"):      # inf + -inf: NaN, as one by one
            out = np.add.accumulate(np.concatenate(([total[0]], columns[:, 0])))[1:]
        if len(out):
            total[0] = float(out[-1])
        return (out,)
    return DerivedSignal.from_function(["acc"], ["b"], block=block,
                                       reset=lambda: total.__setitem__(0, 0.0),
                                       get_state=lambda: total[0],
                                       set_state=lambda x: total.__setitem__(0, x))


def fresh(every):
    """The derived signal, and the observers in an order that rewinds: a stateful stopper
    first, a recorder between, two stoppers after (one on the derived signal), a counter."""
    derived = [running_sum()]
    observers = [Streak("a", 0.5, 4), Recorder(["a", "b", "acc"], every=every),
                 DivergenceStop({"acc": 6.0}, ["a"]), ChannelEnergyMonitor("b", floor=-2.2),
                 Seen("b")]
    return derived, observers


def plan(derived, observers):
    """What SampleBlocks needs of a SignalPlan: a, b in slots 0, 1, acc in 2 (all of them
    fresh at the stop time, as a continuous component's outputs are)."""
    slot = {"a": 0, "b": 1, "acc": 2}
    return SimpleNamespace(size=3, derived=[(None, None, 2, 1)], fresh_at_stop=[True] * 3,
                           derived_slots=[[slot[n] for n in d.signals] for d in derived],
                           observer_slots=[[slot[n] for n in o.signals] for o in observers])


def drive(data, cuts, every, width):
    """The samples of ``data`` (m, 2: a, b) given in blocks ending at ``cuts``, as a loop does
    (`BlockRun`: the derived signals restored and computed again up to a stop). Returns the
    stop ((k, reason) or None), the derived signal and the observers."""
    derived, observers = fresh(every)
    m = len(data)
    info = RunInfo(start=0.0, step=H, stop=m * H, n_steps=m, algorithm="gauss-seidel")
    for d in derived:
        d.reset()
    for o in observers:
        o.start(info)
    samples = SampleBlocks(plan(derived, observers), derived, observers, width)
    k0 = 0
    for end in cuts:
        n = end - k0
        samples.block[:2, :n] = data[k0:end].T
        saved = samples.derived_states()
        samples.derive(n)
        times = np.arange(k0, end, dtype=np.float64) * H
        taken, reason = samples.observe(k0, times, n)
        if reason is not None:
            samples.set_derived_states(saved)
            samples.derive(taken)
            return (k0 + taken - 1, reason), derived, observers
        assert taken == n
        k0 = end
    return None, derived, observers


def state(x):
    """A state as comparable plain data (arrays as lists, NaN as a marker)."""
    if isinstance(x, np.ndarray):
        return state(x.tolist())
    if isinstance(x, (tuple, list)):
        return [state(v) for v in x]
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return x


def random_run(seed):
    """The samples (a, b) of a random run, its recorder's `every` and its cuts into blocks."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(20, 300))
    data = rng.normal(size=(m, 2)) * [0.6, rng.uniform(0.2, 1.0)]
    for _ in range(int(rng.integers(0, 3))):
        data[rng.integers(0, m), rng.integers(0, 2)] = rng.choice([np.nan, np.inf, -np.inf])
    every = int(rng.integers(1, 5))
    cuts = sorted(set(rng.integers(1, m, size=int(rng.integers(1, 8))).tolist()) | {m})
    return data, every, cuts


@pytest.mark.parametrize("seed", range(24))
def test_a_run_cut_into_blocks_anyhow_gives_what_its_samples_give_one_by_one(seed):
    """Random samples (some NaN and inf, streaks, energy dips) through a derived running sum
    and five observers (three that may stop, before and after a recorder): given as one block,
    one sample at a time (the per-sample loop), or in blocks cut at random, the run stops at
    the same sample with the same reason, and the derived signal and every observer end in
    the same state (the recorder's rows, the streak, the minimum, the rows a counter saw)."""
    data, every, cuts = random_run(seed)
    m = len(data)
    runs = [drive(data, [m], every, m), drive(data, range(1, m + 1), every, 1),
            drive(data, cuts, every, max(np.diff([0, *cuts])))]
    reference = runs[1]
    for stop, derived, observers in (runs[0], runs[2]):
        assert stop == reference[0]
        assert [state(d.get_state()) for d in derived] == \
            [state(d.get_state()) for d in reference[1]]
        assert [state(o.get_state()) for o in observers] == \
            [state(o.get_state()) for o in reference[2]]
        assert [(o.minimum, o.t_minimum) for o in observers[3:4]] == \
            [(o.minimum, o.t_minimum) for o in reference[2][3:4]] or \
            math.isnan(observers[3].minimum)
    seen = reference[2][4]
    assert seen.rows == (m if reference[0] is None else reference[0][0] + 1)


def test_the_stops_of_many_seeds_are_of_every_kind():
    """The seeds above stop the run in each way (streak, divergence, non-finite, passivity)
    and some run to the end: the comparison is not vacuous."""
    kinds = set()
    for seed in range(24):
        data, every, _ = random_run(seed)
        stop, *_ = drive(data, range(1, len(data) + 1), every, 1)
        kinds.add("end" if stop is None else
                  next(w for w in ("above", "not finite", "exceeds", "passivity") if w in stop[1]))
    assert kinds == {"end", "above", "not finite", "exceeds", "passivity"}, kinds


class At(Observer):
    """Stops at sample `k` with its own reason (a state: the samples seen)."""

    signals = ()

    def __init__(self, name, k):
        self.name, self.k, self.seen = name, k, 0

    def observe_block(self, k0, times, rows):
        if k0 <= self.k < k0 + len(times):
            self.seen += self.k - k0 + 1
            return self.k - k0, f"{self.name} at {self.k}"
        self.seen += len(times)
        return None

    def get_state(self):
        return self.seen

    def set_state(self, state):
        self.seen = state


@pytest.mark.parametrize("ka, kb, reason", [(7, 3, "b at 3"), (3, 7, "a at 3"),
                                            (3, 3, "a at 3"), (20, 9, "b at 9")])
def test_the_earliest_stop_wins_and_an_observer_told_rows_past_it_is_rewound(ka, kb, reason):
    """Two observers stopping in one block of 12: the earliest row wins, the first in order
    gives the reason at a tie, and the first, told the rows up to its own stop before the
    second stopped earlier, is rewound: both have seen exactly the rows up to the stop, and a
    recorder after them records those rows only."""
    a, b, rec = At("a", ka), At("b", kb), Recorder([])
    rec.start(RunInfo(start=0.0, step=H, stop=12 * H, n_steps=12, algorithm="jacobi"))
    observers = [a, rec, b]
    signals = SimpleNamespace(size=0, derived=[], derived_slots=[], fresh_at_stop=[],
                              observer_slots=[[] for _ in observers])
    samples = SampleBlocks(signals, [], observers, 12)
    taken, said = samples.observe(0, np.arange(12) * H, 12)
    stop = min(ka, kb)
    assert (taken, said) == (stop + 1, reason)
    assert a.seen == b.seen == len(rec.data) == stop + 1


def test_a_stop_given_wrongly_is_refused_naming_the_observer():
    """observe_block returning a row outside the block, or a bare reason, is a
    ConfigurationError naming the observer; so is a stop from an observer that says it never
    stops, and an observer with neither method."""
    class Bad(Observer):
        def __init__(self, said, stops=True):
            self.said, self.stops = said, stops

        def observe_block(self, k0, times, rows):
            return self.said

    signals = SimpleNamespace(size=0, derived=[], derived_slots=[], observer_slots=[[]],
                              fresh_at_stop=[])
    for said in [(5, "far"), "a bare reason", (0, "")]:
        with pytest.raises(ConfigurationError, match=r"observer Bad: observe_block returned"):
            SampleBlocks(signals, [], [Bad(said)], 4).observe(0, np.zeros(4), 4)
    with pytest.raises(ConfigurationError, match=r"observer Bad stopped the run .*\(stops = False\)"):
        SampleBlocks(signals, [], [Bad((0, "x"), stops=False)], 4).observe(0, np.zeros(4), 4)
    with pytest.raises(ConfigurationError, match=r"observer .* has no observe_block"):
        SampleBlocks(signals, [], [object()], 4)


# -- code written per sample -------------------------------------------------------------------

def counter_identity(n, delay=2):
    system = System([Counter("counter"), Identity("id")], step=H, stop=n * H)
    system.connect("counter.y", "id.u", delay * H)
    return system


class PerSampleStop(Observer):
    """An observer written per sample: stops when id.y reaches `at`."""

    signals = ("id.y", "acc")

    def __init__(self, at):
        self.at, self.seen = at, []

    def observe(self, k, t, values):
        self.seen.append((k, t, *values))
        return f"id.y = {values[0]} at t = {t:.10g} s" if values[0] >= self.at else None


class BlockStop(PerSampleStop):
    """The same, on blocks."""

    def observe(self, k, t, values):        # not called: observe_block is nearer
        raise AssertionError

    def observe_block(self, k0, times, rows):
        for i, (t, row) in enumerate(zip(times, rows)):
            said = PerSampleStop.observe(self, k0 + i, float(t), [float(v) for v in row])
            if said:
                return i, said
        return None


def test_code_written_per_sample_runs_sample_by_sample_with_the_same_result():
    """A derived signal with only compute(values) (`Accumulator`, and a from_function without
    block) and an observer with only observe(k, t, values) give the same run as their block
    forms: the same rows, the same stop and reason, every sample seen once, in order; each is
    the per-sample reason of a run in blocks, named."""
    twice_per_sample = DerivedSignal.from_function(["twice"], ["acc"], lambda v: (2.0 * v[0],))
    twice = DerivedSignal.from_function(["twice"], ["acc"], block=lambda c: (2.0 * c[:, 0],))
    results = []
    for derived, stop in (([Accumulator("id.y"), twice_per_sample], PerSampleStop(40.0)),
                          ([running_sum_of("id.y"), twice], BlockStop(40.0))):
        ex = Execution(counter_identity(200), derived=derived,
                       observers=[Recorder(["id.y", "acc", "twice"]), stop], loop="python")
        results.append((ex.run(), stop.seen))
    (a, seen_a), (b, seen_b) = results
    assert a.status == b.status == "unstable" and a.message == b.message == "id.y = 40.0 at t = 0.0042 s"
    assert np.array_equal(a.data, b.data) and seen_a == seen_b
    assert [s[0] for s in seen_a] == list(range(43))
    assert per_sample_reason([Accumulator()], []) == (
        "derived signal <Accumulator acc <- counter.y> is written per sample (compute, no "
        "compute_block)")
    assert per_sample_reason([], [PerSampleStop(1.0)]) == (
        "observer PerSampleStop is written per sample (observe(k, t, values), no observe_block)")
    assert per_sample_reason([twice], [BlockStop(1.0)]) is None


def running_sum_of(signal) -> DerivedSignal:
    """`Accumulator` on blocks."""
    total = [0.0]

    def block(columns):
        out = np.add.accumulate(np.concatenate(([total[0]], columns[:, 0])))[1:]
        total[0] = float(out[-1]) if len(out) else total[0]
        return (out,)
    return DerivedSignal.from_function(["acc"], [signal], block=block,
                                       reset=lambda: total.__setitem__(0, 0.0),
                                       get_state=lambda: total[0],
                                       set_state=lambda x: total.__setitem__(0, x))


# -- the note on stderr ------------------------------------------------------------------------

def notes(run):
    """``run()``'s value and the text of every PerSampleLoopNote it issued (each issue, however
    often the same text comes)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        value = run()
    return value, [str(w.message) for w in caught if issubclass(w.category, PerSampleLoopNote)]


NOTE = ("the per-sample loop runs this system: component 'counter' (Counter) is not an FMU: it "
        "has no FMI functions for the compiled loop to call")


def test_a_run_the_compiled_loop_cannot_take_says_so_once_naming_the_component():
    """Mock components (no FMI functions), 1000 steps: the run says once why the per-sample loop
    runs it, naming the first component, however many parts it advances in; a second run of
    the same execution says it again (once per run); asked for the per-sample loop, or too
    short to take blocks, a run says nothing."""
    ex = Execution(counter_identity(1000))

    def in_parts():
        ex.prepare()
        for n in (300, 300, 10, 1000):
            ex.advance(n)
        return ex.finish()

    result, said = notes(in_parts)
    assert result.status == "complete" and said == [NOTE]
    assert ex.loop_reason == NOTE.split(": ", 1)[1]
    assert notes(ex.run)[1] == [NOTE]
    assert notes(Execution(counter_identity(1000), loop="python").run)[1] == []
    short = Execution(counter_identity(execution_module.MIN_BLOCK_RUN - 1))
    assert notes(short.run)[1] == []
    assert PerSampleLoopNote.label == "note" and issubclass(PerSampleLoopNote, UserWarning)


def test_the_command_line_prints_nothing_when_no_per_sample_loop_runs(tmp_path, fmu_dir):
    """`wavecosim run` of an in-process scenario (the Python steps in blocks) and through the
    FMUs (the compiled loop) prints nothing at all on stderr: the note is only for a run that
    the per-sample loop takes (tested above with observers written per sample)."""
    out = wavecosim("run", "fig13", "--backend", "inprocess", "--set", "stop=0.05", "--quiet",
                    "--out", tmp_path / "inprocess")
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""
    fmu = wavecosim("run", "fig13", "--backend", "fmu", "--fmus", fmu_dir, "--set", "stop=0.05",
                    "--quiet", "--out", tmp_path / "fmu")
    assert fmu.returncode == 0, fmu.stderr
    assert fmu.stderr == ""


def test_a_scenario_the_compiled_loop_serves_says_nothing(fmu_dir):
    """Every kind of scenario through the FMUs (wave, contact held, network, law (3)), 0.05 s:
    the compiled loop runs it and no PerSampleLoopNote is issued."""
    for name in ("wave-no-virtual-inertia", "wall-wave-no-virtual-inertia-held",
                 "network-VI-burst-zero-pc-on", "reference-law-on-c1"):
        built = build(name, {"stop": 0.05}, backend="fmu", fmu_dir=fmu_dir)
        ex = built.execution()
        result, said = notes(ex.run)
        assert result.status == "complete" and ex.loop_used == "compiled" and said == [], name

"""The compiled loop (cosim/compiled_loop.c, driven block by block by cosim/blocks.py) against the
per-sample Python loop it stands in for (the reference): the same runs bit for bit (every
recorded value, status, message, steps, and every observer's and derived signal's state at the
end), the same end at a stop or a failure inside a block (the state saved there equal too, so
the rewind to the stop is exact), the observers' one block method giving on a block what it
gives sample by sample, and the cases that keep the per-sample loop saying why."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.cosim.loops import _same, assert_same_run, assert_same_state
from wavecosim.cosim import blocks
from wavecosim.cosim.app.system.scenarios import ALL_SCENARIOS, build
from wavecosim.cosim.errors import ConfigurationError, PerSampleLoopNote
from wavecosim.cosim.execution import Execution
from wavecosim.cosim.observers import ChannelEnergyMonitor, DivergenceStop, Observer, Recorder


def execution(built, loop: str) -> Execution:
    return Execution(built.system, observers=built.observers, derived=built.derived, loop=loop)


def both(name: str, overrides: dict, fmu_dir=None):
    """The scenario run by the Python loop and by the compiled loop (fresh builds)."""
    out = []
    for loop in ("python", "compiled"):
        ex = execution(build(name, overrides, backend="fmu", fmu_dir=fmu_dir), loop)
        out.append((ex, ex.run()))
    assert out[0][0].loop_used == "python" and out[1][0].loop_used == "compiled"
    return out


def assert_same_observers(x: Execution, y: Execution) -> None:
    """Two executions of one system (finished or not) whose observers and derived signals are
    in the same state: each one's `get_state` equal (arrays exactly, NaN equal to NaN)."""
    assert [type(o) for o in x.observers] == [type(o) for o in y.observers]
    for a, b in zip(x.observers, y.observers):
        assert _same_state(a.get_state(), b.get_state()), type(a).__name__
    for a, b in zip(x.derived, y.derived):
        assert _same_state(a.get_state(), b.get_state()), repr(a)


def _same_state(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape
                and np.array_equal(a, b, equal_nan=True))
    if isinstance(a, (tuple, list)):
        return isinstance(b, (tuple, list)) and len(a) == len(b) and all(map(_same_state, a, b))
    return _same(a, b) or (isinstance(a, float) and isinstance(b, float) and a == b)


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of 700 steps and a checkpoint every 2100: short runs cross many blocks, and a
    stop replays from a checkpoint that is not the block's start."""
    monkeypatch.setattr(blocks, "CHUNK", 700)
    monkeypatch.setattr(blocks, "REWIND", 2100)


# -- every scenario ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", [s.name for s in ALL_SCENARIOS])
def test_every_scenario_runs_the_same_in_the_compiled_loop(name, small_blocks):
    """Every scenario, whole (1 to 6 s: 14 to 86 blocks of 700 steps; those that diverge end
    at their stop, 270 steps and more), through the compiled FMUs: the compiled loop's result
    equals the per-sample loop's in every recorded value, its status, message, step count and
    end time (a divergence stop included), and every observer (the recorder's rows, the
    divergence stop, the channel energy monitor's minimum and its time) and every derived
    signal (the energy accumulators) ends in the same state."""
    (px, p), (cx, c) = both(name, {})
    assert_same_run(p, c)
    assert p.status == "complete" or (p.status == "unstable" and p.steps > 100)
    assert_same_observers(px, cx)
    kinds = {type(o) for o in px.observers}
    assert {Recorder, DivergenceStop} <= kinds
    kind = next(s.kind for s in ALL_SCENARIOS if s.name == name)
    assert (ChannelEnergyMonitor in kinds) == (kind == "wave")      # the channel's energy


#: In-process runs (0.3 s: 4300 steps, 7 blocks of 700), and the four that diverge by 0.34 s
#: run to their stop (inside a block: the rewind to a checkpoint and the replay in Python).
DIVERGING = {"reference-law-on-c1", "reference-law-on-c2", "network-law3-6ms-loss5",
             "network-law3-6ms-burst"}


@pytest.mark.parametrize("name", [s.name for s in ALL_SCENARIOS])
def test_every_scenario_in_process_runs_the_same_in_python_blocks(name, small_blocks):
    """Every scenario in-process: the Python steps in blocks ("auto": `loop_used` "blocks")
    give the per-sample loop's result in every recorded value, status, message, step count
    and end time, and every observer and derived signal ends in the same state; the four
    scenarios that diverge stop at the same sample (270 to 3356 steps)."""
    stop = {"stop": 1.5 if name in DIVERGING else 0.3}
    runs = []
    for loop in ("python", "auto"):
        ex = execution(build(name, stop, backend="inprocess"), loop)
        runs.append((ex, ex.run()))
    (px, p), (bx, b) = runs
    assert (px.loop_used, bx.loop_used) == ("python", "blocks")
    assert_same_run(p, b)
    assert_same_observers(px, bx)
    assert (p.status == "unstable") == (name in DIVERGING)


@pytest.mark.parametrize("name", ["wave-no-virtual-inertia", "reference-cross",
                                  "network-VI-burst-zero-pc-on"])
def test_python_fmus_run_the_same_in_the_compiled_loop(fmu_dir, name, small_blocks):
    """The compiled loop calls the Python flavour's FMUs (pythonfmu) as it calls the compiled
    ones: 0.2 s, equal to the Python loop bit for bit."""
    (px, p), (cx, c) = both(name, {"stop": 0.2}, fmu_dir)
    assert_same_run(p, c)
    assert_same_observers(px, cx)


@pytest.mark.parametrize("name", ["wave-no-virtual-inertia", "wall-wave-no-virtual-inertia-held",
                                  "network-VI-jitter-hold-pc-on", "reference-law-on-c1"])
def test_jacobi_runs_the_same_in_the_compiled_loop(name, small_blocks):
    """Under Jacobi (every input set from the outputs after step k-1, then every step) the
    compiled loop equals the Python loop bit for bit (0.5 s; law (3) on C#1 diverging)."""
    (px, p), (cx, c) = both(name, {"stop": 0.5, "algorithm": "jacobi"})
    assert p.meta["algorithm"] == "jacobi"
    assert_same_run(p, c)
    assert_same_observers(px, cx)


# -- a stop or a failure inside a block -------------------------------------------------------

def test_a_divergence_inside_a_block_ends_where_the_python_loop_ends_it(small_blocks):
    """Law (3) on C#1 at T_d = 6 ms diverges: the tip error passes 1 m at t = 0.2936 s, inside
    a block (2800..3499) whose checkpoint is at step 2100. Both loops end "unstable" at the same
    sample with the same reason and the same rows, and the state saved at the stop (serialized
    FMU states, last outputs, delay lines, probes, derived signals, observers) is equal: the
    rewind from the checkpoint replayed exactly to the stop."""
    runs = []
    for loop in ("python", "compiled"):
        ex = execution(build("reference-law-on-c1", {"stop": 1.0}), loop)
        ex.prepare()
        assert ex.advance(ex.n_steps) == "unstable"
        runs.append(ex)
    assert runs[1].loop_used == "compiled"
    k = runs[0].step_index
    assert k == 2937 and k > blocks.REWIND and k % blocks.CHUNK not in (0, blocks.CHUNK - 1)
    assert_same_state(*runs)
    p, c = (ex.finish() for ex in runs)
    assert p.message == "e_true.x = 1.00954 exceeds the limit 1 at t = 0.2936 s"
    assert_same_run(p, c)


# -- state and interrupts ---------------------------------------------------------------------

def test_saved_in_the_compiled_loop_and_restored_it_continues_bit_for_bit(small_blocks):
    """Section VI, 0.6 s: advanced 2345 steps (three blocks and a part), saved, restored into a
    fresh execution and advanced to the end, the result equals the uninterrupted compiled run
    and the Python loop's."""
    whole = execution(build("wave-no-virtual-inertia", {"stop": 0.6}), "compiled").run()
    first = execution(build("wave-no-virtual-inertia", {"stop": 0.6}), "compiled")
    first.prepare()
    first.advance(2345)
    state = first.save()
    first.finish()
    second = execution(build("wave-no-virtual-inertia", {"stop": 0.6}), "compiled")
    second.prepare()
    second.restore(state)
    second.advance(second.n_steps)
    assert_same_run(whole, second.finish())
    (_, p), _ = both("wave-no-virtual-inertia", {"stop": 0.6})
    assert_same_run(whole, p)


class _InterruptAt(Observer):
    """Asks its execution to stop once it has seen sample `k` (a signal handler would)."""

    signals = ()
    stops = False

    def __init__(self, k):
        self.k, self.execution = k, None

    def observe_block(self, k0, times, rows):
        if k0 + len(times) - 1 >= self.k:
            self.execution.interrupt()

    def get_state(self):
        return None

    def set_state(self, state):
        pass


def test_an_interrupt_is_taken_between_two_blocks_and_the_run_can_go_on(small_blocks):
    """interrupt() during block 2 (samples 700..1399) is taken before block 3: the run ends
    "failed", interrupted at t = 0.14 s after 1400 steps, its state at that step boundary can
    be saved, and restored it continues to the uninterrupted result bit for bit."""
    built = build("wave-virtual-inertia-0.1", {"stop": 0.5})
    stopper = _InterruptAt(1000)
    ex = Execution(built.system, observers=[*built.observers, stopper], derived=built.derived,
                   loop="compiled")
    stopper.execution = ex
    ex.prepare()
    assert ex.advance(ex.n_steps) == "failed" and ex.step_index == 1400
    state = ex.save()
    with pytest.raises(KeyboardInterrupt):
        ex.finish()
    again = build("wave-virtual-inertia-0.1", {"stop": 0.5})
    quiet = _InterruptAt(10 ** 9)
    rest = Execution(again.system, observers=[*again.observers, quiet], derived=again.derived,
                     loop="compiled")
    rest.prepare()
    rest.restore(state)
    rest.advance(rest.n_steps)
    whole = execution(build("wave-virtual-inertia-0.1", {"stop": 0.5}), "python").run()
    assert_same_run(whole, rest.finish())


# -- what keeps the per-sample loop -----------------------------------------------------------

def test_in_process_components_take_python_steps_in_blocks_without_a_note(recwarn):
    """In-process blocks have no FMI functions: "auto" takes the algorithm's own steps in
    Python, in blocks (`loop_used` "blocks"), names the first component in `loop_reason` (why
    not the compiled loop) and prints no note (the per-sample loop does not run); "compiled"
    refuses with that reason; an unknown loop name is refused."""
    built = build("wave-no-virtual-inertia", {"stop": 0.05}, backend="inprocess")
    ex = execution(built, "auto")
    assert ex.run().status == "complete"
    assert ex.loop_used == "blocks"
    assert ex.loop_reason.startswith("component 'c1'") and "no FMI functions" in ex.loop_reason
    assert [w for w in recwarn if issubclass(w.category, PerSampleLoopNote)] == []
    with pytest.raises(ConfigurationError, match="compiled loop cannot run this system: "
                                                 "component 'c1'"):
        execution(build("wave-no-virtual-inertia", {"stop": 0.05}, backend="inprocess"),
                  "compiled").run()
    with pytest.raises(ConfigurationError, match="loop must be one of auto, compiled, python, "
                                                 "not 'fast'"):
        execution(built, "fast")


# -- a block gives what its samples give one by one -------------------------------------------

def one_by_one(observers, k0, times, rows):
    """The observers given the rows one at a time (blocks of one, as the per-sample loop gives
    them): the first stop (row, reason; the first observer in order stopping there) or None,
    every observer having seen the rows up to it."""
    for i in range(len(rows)):
        said = [o.observe_block(k0 + i, times[i:i + 1], rows[i:i + 1]) for o in observers]
        stops = [s for s in said if s is not None]
        if stops:
            assert all(s[0] == 0 for s in stops)
            return i, stops[0][1]
    return None


@pytest.mark.parametrize("seed", range(12))
def test_a_block_gives_what_its_samples_give_one_by_one(seed):
    """Random blocks (normal values, a few NaN and inf, values past the limits) at a random
    first sample: DivergenceStop and ChannelEnergyMonitor given the whole block stop at the
    same row with the same reason as given its rows one at a time (the per-sample loop), and
    up to it the recorder (every 1 to 7) and the monitor keep the same rows and minimum."""
    rng = np.random.default_rng(seed)
    m, k0 = int(rng.integers(1, 400)), int(rng.integers(0, 10_000))
    rows = rng.normal(size=(m, 3)) * 0.3
    for _ in range(int(rng.integers(0, 3))):
        rows[rng.integers(0, m), rng.integers(0, 3)] = rng.choice([np.nan, np.inf, -np.inf, 5.0])
    times = 1e-4 * np.arange(k0, k0 + m, dtype=np.float64)
    every = int(rng.integers(1, 8))

    def fresh():
        rec = Recorder(["a", "b", "c"], every=every)
        rec.start(type("Info", (), {"n_steps": k0 + m})())
        return (rec, DivergenceStop({"a": 1.0, "b": 0.8}, ["c"]),
                ChannelEnergyMonitor("a", floor=-0.5))

    one, block = fresh(), fresh()
    expected = one_by_one(one[1:], k0, times, rows)
    stops = [o.observe_block(k0, times, rows) for o in block[1:]]
    found = [s for s in stops if s is not None]
    n = min(s[0] for s in found) + 1 if found else m
    assert (None if not found else (n - 1, next(r for i, r in found if i == n - 1))) == expected
    for i in range(n):
        one[0].observe_block(k0 + i, times[i:i + 1], rows[i:i + 1])
    block[0].observe_block(k0, times[:n], rows[:n])
    assert np.array_equal(one[0].data, block[0].data, equal_nan=True)
    # the monitor given the rows up to the stop (a monitor that saw more is rewound to that)
    monitor = fresh()[2]
    said = monitor.observe_block(k0, times[:n], rows[:n])
    assert said is None or said[0] == n - 1
    assert (one[2].minimum, one[2].t_minimum) == (monitor.minimum, monitor.t_minimum) or \
        (math.isnan(one[2].minimum) and math.isnan(monitor.minimum)
         and one[2].t_minimum == monitor.t_minimum)

"""The compiled loop on the faulty FMU (faulty_fmu.c): a failing step and a NaN inside a block
end the run as the Python loop ends it (same message, rows and saved state: the rewind to a stop
is exact); what keeps the Python loop says why."""

from __future__ import annotations

import pytest

from tests.cosim.loops import assert_same_run, assert_same_state
from wavecosim.cosim import blocks, compiled_loop
from wavecosim.cosim.execution import Execution
from wavecosim.cosim.fmu import FmuComponent
from wavecosim.cosim.observers import DivergenceStop, Observer, Recorder
from wavecosim.cosim.system import System


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of 700 steps and a checkpoint every 2100 (as tests/cosim/test_compiled_loop.py)."""
    monkeypatch.setattr(blocks, "CHUNK", 700)
    monkeypatch.setattr(blocks, "REWIND", 2100)


def faulty_system(fmu, **parameters) -> System:
    return System([FmuComponent("f", fmu, parameters=parameters)], [], step=1e-3, stop=10.0)


def run_faulty(fmu, loop, observers=(), **parameters):
    ex = Execution(faulty_system(fmu, **parameters), observers=list(observers), loop=loop)
    return ex, ex.run()


def test_a_failing_step_inside_a_block_fails_the_run_as_the_python_loop_does(
        faulty_fmu, small_blocks):
    """The faulty C FMU fails its fmi2DoStep at step 5000 (the ninth block): both loops end
    "failed" after 5000 steps with the same message (component, call with t and h, status,
    the FMU's logged line) and the rows 0..4999."""
    (_, p), (cx, c) = [run_faulty(faulty_fmu, loop, fail_at=5000) for loop in ("python", "compiled")]
    assert cx.loop_used == "compiled"
    assert p.status == "failed" and p.steps == 5000 and len(p) == 5000
    assert "do_step raised FmuError: fmi2DoStep(t=5, h=0.001) failed" in p.message
    assert "injected fault (fail_at = 5000)" in p.message
    assert_same_run(p, c)


def test_a_nan_inside_a_block_stops_the_run_and_the_saved_state_is_the_python_loops(
        faulty_fmu, small_blocks):
    """y turns NaN from step 4444 on: a DivergenceStop watching it ends both runs "unstable" at
    the same sample with the same reason; the rest of the block was stepped by C and then
    rewound, so the execution saved at the stop equals the Python loop's."""
    runs = [run_faulty(faulty_fmu, loop, [Recorder(["f.y"]), DivergenceStop({}, ["f.y"])],
                       nan_at=4444) for loop in ("python", "compiled")]
    (px, p), (cx, c) = runs
    assert p.status == "unstable" and p.steps == 4446 and "f.y = nan is not finite" in p.message
    assert_same_run(p, c)


def test_a_stop_inside_a_block_leaves_the_state_of_the_stop(faulty_fmu, small_blocks):
    """Prepared and advanced by hand: after the NaN stop at sample 4445 the compiled loop's
    execution saves the same state as the Python loop's (the FMU's step count, its last
    output, the recorder's rows, the stop)."""
    states = []
    for loop in ("python", "compiled"):
        ex = Execution(faulty_system(faulty_fmu, nan_at=4444),
                       observers=[Recorder(["f.y"]), DivergenceStop({}, ["f.y"])], loop=loop)
        ex.prepare()
        assert ex.advance(10_000) == "unstable" and ex.step_index == 4446
        states.append(ex)
    assert_same_state(*states)
    for ex in states:
        ex.finish()


def test_an_observer_without_blocks_keeps_the_python_loop(faulty_fmu):
    """An observer with only `observe` (or a subclass overriding `observe` of one that has
    blocks) is seen sample by sample: the Python loop runs, the reason names it."""

    class Counting(Recorder):
        def observe(self, k, t, values):
            return super().observe(k, t, values)

    for observer, name in ((Counting(["f.y"]), "Counting"), (_Plain(), "_Plain")):
        ex, result = run_faulty(faulty_fmu, "auto", [observer])
        assert result.status == "complete" and ex.loop_used == "python"
        assert ex.loop_reason == f"observer {name} has no observe_block and stop_in_block"


class _Plain(Observer):
    signals = ()

    def observe(self, k, t, values):
        return None


def test_without_a_compiler_the_python_loop_runs_and_says_why(monkeypatch, tmp_path, faulty_fmu):
    """No compiled library in the cache and CC naming no program: the run still completes, in
    the Python loop, and the reason says the loop could not be built."""
    monkeypatch.setattr(compiled_loop, "_library", [])
    monkeypatch.setenv("WAVECOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    ex, result = run_faulty(faulty_fmu, "auto")
    assert result.status == "complete" and result.steps == 10_000
    assert ex.loop_used == "python"
    assert "the compiled loop could not be built" in ex.loop_reason and "no-such-cc" in ex.loop_reason

"""The compiled loop on the faulty FMU (faulty_fmu.c): a failing step and a NaN inside a block
end the run as the Python loop ends it (same message, rows and saved state: the rewind to a stop
is exact); what keeps the per-sample loop says why, on stderr too (a PerSampleLoopNote)."""

from __future__ import annotations

import warnings

import pytest
from wavecosim.cosim import blocks, compiled_loop
from wavecosim.cosim.errors import PerSampleLoopNote
from wavecosim.cosim.execution import Execution
from wavecosim.cosim.fmu import FmuComponent
from wavecosim.cosim.observers import DivergenceStop, Observer, Recorder
from wavecosim.cosim.system import System

from tests.cosim.loops import assert_same_run, assert_same_state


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


def noted(run):
    """``run()``'s result, and the text of each PerSampleLoopNote it issued (every one, however
    often the same text comes)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run()
    return result, [str(w.message) for w in caught if w.category is PerSampleLoopNote]


def test_an_observer_written_per_sample_keeps_the_python_loop(faulty_fmu):
    """An observer with only the per-sample `observe(k, t, values)` (or a subclass of a block
    observer overriding it with a per-sample `observe`) is seen sample by sample: the
    per-sample loop runs, the reason names it, and the run says so once."""

    class Counting(Recorder):
        def observe(self, k, t, values):
            self.seen = getattr(self, "seen", 0) + 1

    for observer, name in ((Counting(["f.y"]), "Counting"), (_Plain(), "_Plain")):
        (ex, result), notes = noted(lambda o=observer: run_faulty(faulty_fmu, "auto", [o]))
        assert result.status == "complete" and ex.loop_used == "python"
        assert ex.loop_reason == (f"observer {name} is written per sample (observe(k, t, "
                                  f"values), no observe_block)")
        assert notes == [f"the per-sample loop runs this system: {ex.loop_reason}"]
    assert observer.seen == 10_001 and len(result) == 10_001   # every sample (and the stop's), each once


class _Plain(Observer):
    signals = ()

    def observe(self, k, t, values):
        self.seen = getattr(self, "seen", 0) + 1
        return None


def test_an_observer_that_may_stop_and_cannot_be_rewound_keeps_the_python_loop(faulty_fmu):
    """Two observers that may stop, the first without get_state (another's stop inside a block
    would have to rewind it): the per-sample loop runs, saying why; as the last one it would
    not be rewound, and the compiled loop runs, silent."""

    class Quiet(Observer):
        signals = ("f.y",)

        def observe_block(self, k0, times, rows):
            return None

    (ex, result), notes = noted(lambda: run_faulty(faulty_fmu, "auto",
                                                   [Quiet(), DivergenceStop({}, ["f.y"])]))
    assert result.status == "complete" and ex.loop_used == "python"
    assert ex.loop_reason.startswith("observer Quiet may stop the run and cannot save its "
                                     "state (observer Quiet cannot save its state")
    assert notes == [f"the per-sample loop runs this system: {ex.loop_reason}"]
    (ex, result), notes = noted(lambda: run_faulty(faulty_fmu, "auto",
                                                   [DivergenceStop({}, ["f.y"]), Quiet()]))
    assert result.status == "complete" and ex.loop_used == "compiled" and notes == []


def test_without_a_compiler_the_python_steps_run_in_blocks(monkeypatch, tmp_path, faulty_fmu):
    """No compiled library in the cache and CC naming no program: the run still completes,
    with the algorithm's Python steps in blocks (no note: the observers still see blocks), and
    the reason says the compiled loop could not be built."""
    monkeypatch.setattr(compiled_loop, "_library", [])
    monkeypatch.setenv("WAVECOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    (ex, result), notes = noted(lambda: run_faulty(faulty_fmu, "auto"))
    assert result.status == "complete" and result.steps == 10_000
    assert ex.loop_used == "blocks"
    assert "the compiled loop could not be built" in ex.loop_reason and "no-such-cc" in ex.loop_reason
    assert notes == []

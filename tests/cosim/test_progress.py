"""The progress bar: drawn on a terminal-like stream after the delay, silent otherwise."""

import io
import math

import pytest
from wavecosim.cosim import blocks
from wavecosim.cosim.app.cli.progress import Progress, SweepProgress
from wavecosim.cosim.app.system.scenarios import build

# the in-process runs here take the per-sample loop, as they say: not what is tested
pytestmark = pytest.mark.filterwarnings("ignore::wavecosim.cosim.errors.PerSampleLoopNote")


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_draws_time_rate_and_eta_on_a_terminal(monkeypatch):
    """On a terminal, with no delay and no refresh interval, a 0.2 s run (2000 steps, in
    blocks of 100) redraws its bar at least 10 times (after each block); the last shows the
    label, the simulated time of the stop, the steps per second and the time left; a newline
    ends it."""
    monkeypatch.setattr(blocks, "CHUNK", 100)
    stream = Tty()
    built = build("fig13", {"stop": 0.2}, backend="inprocess")
    built.execution(extra_observers=[Progress("fig13", stream=stream, delay=0.0,
                                              refresh=0.0)]).run()
    text = stream.getvalue()
    assert text.count("\r") >= 10
    last = text.strip().split("\r")[-1]
    assert "fig13 [" in last and "/0.200 s" in last and "steps/s" in last and "s left" in last
    assert text.endswith("\n")


def test_progress_is_an_observer_on_blocks_in_the_compiled_loop(fmu_dir):
    """Through the FMUs the bar is one more observer on blocks (it never stops a run and keeps
    nothing): the compiled loop runs with it, and it redraws after a block, ending at the stop
    time with its newline."""
    stream = Tty()
    built = build("fig13", {"stop": 0.2}, backend="fmu", fmu_dir=fmu_dir)
    ex = built.execution(extra_observers=[Progress("fig13", stream=stream, delay=0.0,
                                                   refresh=0.0)])
    assert ex.run().status == "complete" and ex.loop_used == "compiled"
    text = stream.getvalue()
    last = text.strip().split("\r")[-1]
    assert "fig13 [" in last and "t = 0.200/0.200 s" in last and text.endswith("\n")


def test_progress_is_silent_when_not_a_terminal_or_short():
    """Nothing is written on a stream that is not a terminal (even with no delay), nor on a
    terminal by a run shorter than the delay (an infinite one: whatever the machine's
    speed)."""
    quiet = io.StringIO()           # not a terminal
    built = build("fig13", {"stop": 0.05}, backend="inprocess")
    built.execution(extra_observers=[Progress("x", stream=quiet, delay=0.0)]).run()
    assert quiet.getvalue() == ""
    short = Tty()                   # a terminal, but the run is shorter than the delay
    built.execution(extra_observers=[Progress("x", stream=short, delay=math.inf)]).run()
    assert short.getvalue() == ""


def test_sweep_progress_counts_runs_with_the_same_bar():
    """The sweep's bar shows runs done of the total and the rate, full after the last run and
    closed with one newline; silent on a non-terminal stream."""
    stream = Tty()
    progress = SweepProgress("sweep fig13", 4, stream=stream, width=8)
    for done in range(1, 5):
        progress.update(done)
    progress.finish()
    lines = stream.getvalue().split("\r")[1:]
    assert len(lines) == 4
    assert lines[0].startswith("sweep fig13 [##......] 1/4 runs  ")
    assert lines[-1].startswith("sweep fig13 [########] 4/4 runs  ")
    assert lines[-1].endswith(" runs/s  0 s left \n")      # the newline of finish()
    quiet = io.StringIO()
    silent = SweepProgress("sweep fig13", 4, stream=quiet)
    silent.update(4)
    silent.finish()
    assert quiet.getvalue() == "" and silent.done == 4

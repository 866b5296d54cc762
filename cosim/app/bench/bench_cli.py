"""The benchmark's command-line section: what a user waits for around the work.

`phases` times ``wavecosim run fig13`` (the compiled FMUs) in fresh processes, ``repeat`` times,
interleaved:

- a *phases* process: the interpreter starts and imports what ``run fig13 --figures none``
  imports (the modules a first such run loaded, in their order), then runs the command line's
  own ``run fig13`` (figures drawn) with `runs.PHASES` set, which marks the end of each phase
  on the wall clock: *interpreter and imports* (from the moment the parent starts the process),
  *set-up* (parsing, the scenario, the FMUs loaded, the set-up check), *steps*, *writing
  results* (the CSV, the metrics and the JSON), *figures* (matplotlib imported, the PNG drawn,
  the animation written) and *exit*;
- a *whole* process: ``wavecosim run fig13 --figures none``, timed from outside.

Its targets (`targets`): the whole ``--figures none`` process at most the interpreter and
imports plus :data:`RUN_STEPS_FACTOR` x the steps; the results written in at most
:data:`WRITE_STEPS_FACTOR` x the steps; and ``reproduce --scenarios planar`` (timed by the
bench's long stage) at least :data:`REPRODUCE_SPEEDUP` x faster than on the day the target was
set, as a number of the bench's yardstick runs (the compiled 2 s fig13 run's median of the same
bench) so that it compares across machines: then 19.6 s with a yardstick of 0.068 s.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["SCENARIO", "PHASES", "phases", "targets", "report_lines", "reproduce_in_runs",
           "REPRODUCE_THEN_S", "YARDSTICK_THEN_S", "REPRODUCE_SPEEDUP", "RUN_STEPS_FACTOR",
           "WRITE_STEPS_FACTOR"]

SCENARIO = "fig13"
#: The phases of a run, in order (each ends where the next begins).
PHASES = ("interpreter and imports", "set-up", "steps", "writing results", "figures", "exit")
#: ``reproduce --scenarios planar`` when the target was set (2026-12-19, 2-core VM) ...
REPRODUCE_THEN_S = 19.6
#: ... and that day's yardstick, the compiled 2 s fig13 run (a whole run, set-up included).
YARDSTICK_THEN_S = 0.068
#: ``reproduce --scenarios planar`` at least this much faster than then, in yardstick runs.
REPRODUCE_SPEEDUP = 2.0
#: ``run --figures none``: the whole process at most the interpreter and imports plus this
#: many times the steps.
RUN_STEPS_FACTOR = 3.0
#: Writing the results (CSV, metrics, JSON) at most this many times the steps.
WRITE_STEPS_FACTOR = 2.0

_MARKS = ("start", "setup", "steps", "results", "figures")

#: A fresh process listing the modules ``run --figures none`` imports, in their order.
_LIST = """
import json, sys
before = set(sys.modules)
from wavecosim.cosim.app.cli.cli import main
main(sys.argv[1:])
print(json.dumps([m for m in sys.modules if m not in before]))
"""

#: The phases process: the imports, then ``run`` with its phases marked.
_PHASES = """
import importlib, json, sys, time
for name in json.loads(sys.argv[1]):
    try:
        importlib.import_module(name)
    except Exception:
        pass
imported = time.time()
from wavecosim.cosim.app.cli import runs
from wavecosim.cosim.app.cli.cli import main
runs.PHASES = {}
code = main(sys.argv[2:])
print(json.dumps({"imported": imported, "code": code, **runs.PHASES}))
"""


def _run_args(fmu_dir, out: Path, stop: float | None) -> list[str]:
    args = ["run", SCENARIO, "--out", str(out), "--fmus", str(fmu_dir), "--quiet"]
    return args + (["--set", f"stop={stop!r}"] if stop is not None else [])


def _child(cmd: list[str]) -> tuple[float, float, str]:
    """``(started, ended, stdout)`` of a fresh process (wall clock, ``time.time()``)."""
    started = time.time()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    ended = time.time()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:6])} ... failed:\n{proc.stderr[-3000:]}")
    return started, ended, proc.stdout


def phases(fmu_dir, repeat: int, tmp: Path, say=lambda *a: None,
           stop: float | None = None) -> dict:
    """Time ``run fig13`` on the compiled FMUs in ``fmu_dir``, ``repeat`` times interleaved
    (see the module docstring); ``stop``: another simulated time (tests). Returns each phase's
    times and median, the whole ``--figures none`` process's, and a bare interpreter's."""
    tmp = Path(tmp)
    none = ["--figures", "none"]
    say(f"run {SCENARIO} --figures none: the modules it imports")
    _, _, listed = _child([sys.executable, "-c", _LIST,
                           *_run_args(fmu_dir, tmp / "cli-list", stop), *none])
    modules = json.dumps(json.loads(listed.strip().splitlines()[-1]))
    runs: list[dict] = []
    whole, bare = [], []
    for rep in range(repeat):
        say(f"run {rep + 1}/{repeat}: {SCENARIO}'s phases, the whole --figures none process")
        started, ended, out = _child([sys.executable, "-c", _PHASES, modules,
                                      *_run_args(fmu_dir, tmp / f"cli-phases-{rep}", stop)])
        marks = json.loads(out.strip().splitlines()[-1])
        points = [started, marks["imported"], *(marks[m] for m in _MARKS[1:]), ended]
        runs.append(dict(zip(PHASES, (b - a for a, b in zip(points, points[1:])))))
        runs[-1]["whole"] = ended - started
        s, e, _ = _child([sys.executable, "-m", "wavecosim",
                          *_run_args(fmu_dir, tmp / f"cli-none-{rep}", stop), *none])
        whole.append(e - s)
        s, e, _ = _child([sys.executable, "-c", "pass"])
        bare.append(e - s)
    median = {p: statistics.median(r[p] for r in runs) for p in (*PHASES, "whole")}
    return {"scenario": SCENARIO, "stop": stop, "repeat": repeat, "runs": runs,
            "median_s": median, "figures_none_s": whole,
            "figures_none_median_s": statistics.median(whole),
            "bare_interpreter_median_s": statistics.median(bare),
            "modules_imported": len(json.loads(modules))}


def reproduce_in_runs(seconds: float, yardstick: float) -> float:
    """A time as a number of yardstick runs."""
    return seconds / yardstick


def targets(cli: dict | None, long: dict | None, yardstick: float | None, add) -> None:
    """The command line's targets (``add(name, value, limit, better)``, bench._targets'):
    none without the section; the reproduce target also needs the long stage (which times
    reproduce) and the yardstick."""
    if not cli:
        return
    m = cli["median_s"]
    add(f"run {SCENARIO} --figures none: the whole process no more than the interpreter "
        f"and imports plus {RUN_STEPS_FACTOR:g}x the steps (ratio to that sum)",
        lambda: cli["figures_none_median_s"] / (m["interpreter and imports"]
                                                + RUN_STEPS_FACTOR * m["steps"]),
        1.0, "lower")
    add(f"run {SCENARIO}: its results (CSV, metrics, JSON) written in no more than "
        f"{WRITE_STEPS_FACTOR:g}x the steps' time",
        lambda: m["writing results"] / m["steps"], WRITE_STEPS_FACTOR, "lower")
    if long is not None and yardstick:
        then = REPRODUCE_THEN_S / YARDSTICK_THEN_S
        add(f"wavecosim reproduce --scenarios planar at least {REPRODUCE_SPEEDUP:g}x faster "
            f"than on 2026-12-19 ({REPRODUCE_THEN_S:g} s = {then:.0f} yardstick runs of "
            f"{YARDSTICK_THEN_S:g} s), in yardstick runs (the compiled 2 s fig13 run's median)",
            lambda: reproduce_in_runs(long["reproduce_s"], yardstick),
            then / REPRODUCE_SPEEDUP, "lower")


def report_lines(cli: dict | None, long: dict | None, yardstick: float | None) -> list[str]:
    """The section's lines in the printed report."""
    lines = []
    if not cli:
        return lines
    m = cli["median_s"]
    spans = ", ".join(f"{p} {m[p]:.3f}" for p in PHASES)
    lines.append(f"run {SCENARIO} in a fresh process ({cli['repeat']} runs, medians [s]): "
                 f"{spans}; whole {m['whole']:.3f}; --figures none "
                 f"{cli['figures_none_median_s']:.3f} (a bare interpreter "
                 f"{cli['bare_interpreter_median_s']:.3f})")
    if long is not None and yardstick:
        runs = {g: reproduce_in_runs(long[k], yardstick) for g, k in
                (("planar", "reproduce_s"), ("spatial", "reproduce_spatial_s"),
                 ("all", "reproduce_all_s"))}
        lines.append(f"reproduce in yardstick runs ({yardstick:.4f} s): "
                     + ", ".join(f"{g} {runs[g]:.0f}" for g in runs))
    return lines

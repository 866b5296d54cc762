"""The benchmark's sweep stage: issue 18's target, the README's ``wavecosim sweep`` command
(:data:`SWEEP_GRID`), timed on the Python FMUs and on the compiled ones, each run's rows checked
against the other flavour's (:func:`sweep_agreement`) before any time is reported; `bench` runs
it after the engines and prints its target."""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

__all__ = ["SWEEP_SCENARIO", "SWEEP_GRID", "SWEEP_STOP", "SWEEP_SPEEDUP", "SWEEP_FLAVOURS",
           "SWEEP_METRICS", "SWEEP_TOLERANCE", "sweeps", "sweep_agreement", "sweep_label"]

#: Issue 18's sweep target, the README's command: ``wavecosim sweep fig13 --grid b=5:50:10 --grid
#: K=300:3000:10 --set stop=0.5`` (100 points; the default executor: a local Dask cluster of a
#: worker per core, unless the first points show the sweep is done sooner here, see
#: `sweep.PROBE_POINTS`), at least :data:`SWEEP_SPEEDUP` times faster with the compiled FMUs.
SWEEP_SCENARIO = "fig13"
SWEEP_GRID = ("b=5:50:10", "K=300:3000:10")
SWEEP_STOP = 0.5
SWEEP_SPEEDUP = 10.0
#: The flavours of FMUs the sweep runs on, in the order each repetition runs them.
SWEEP_FLAVOURS = ("python", "compiled")
#: The numeric columns of a sweep row that must agree between the two flavours, to
#: :data:`SWEEP_TOLERANCE` (absolute; the compiled FMUs equal the Python core to 1e-12 on every
#: recorded column, so this bound is not loose); ``status`` and ``verdict`` must be identical.
SWEEP_METRICS = ("settling_time_x", "overshoot_x", "peak_abs_y", "steady_state_x",
                 "steady_state_y", "steady_state_phi", "min_channel_energy", "envelope_rate",
                 "t_end")
SWEEP_TOLERANCE = 1e-9


def sweeps(folders: dict[str, str], grid: list[str], stop: float, repeat: int, tmp: Path,
            say) -> dict:
    """Time ``wavecosim sweep`` of :data:`SWEEP_SCENARIO` over ``grid`` at ``stop`` (its default
    executor, which each run's ``where`` names), on each flavour's FMU folder (``folders``,
    by :data:`SWEEP_FLAVOURS`), ``repeat`` times each, interleaved, one subprocess each.

    Each run gives three times: the sweep's own wall time (``wall_time`` of its summary.json:
    the choice of executor, a cluster's start-up, the points, its close; the one the target
    uses), the command's (the
    subprocess: interpreter start, imports and the heat maps too) and the runs' work (the sum of
    the ``wall_time`` column of its sweep.csv). Every run's rows must agree with those of the
    other flavour in the same repetition (:func:`sweep_agreement`) before any time is returned.
    """
    from ..studies.sweep import CSV_NAME, SUMMARY_NAME, read_rows

    times: dict[str, dict[str, list[float]]] = {
        f: {"sweep_wall_s": [], "command_wall_s": [], "work_s": []} for f in SWEEP_FLAVOURS}
    counts, where, points, max_diff = {}, {}, None, 0.0
    for rep in range(repeat):
        rows = {}
        for flavour in SWEEP_FLAVOURS:
            say(f"sweep {rep + 1}/{repeat}: {flavour} FMUs")
            out = tmp / f"sweep-{flavour}-{rep}"
            cmd = [sys.executable, "-m", "wavecosim", "sweep", SWEEP_SCENARIO]
            for g in grid:
                cmd += ["--grid", g]
            cmd += ["--set", f"stop={stop!r}", "--fmus", folders[flavour], "--out", str(out),
                    "--quiet"]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
            command_s = time.perf_counter() - t0
            if proc.returncode != 0:
                raise RuntimeError(f"sweep on the {flavour} FMUs ({folders[flavour]}) failed:\n"
                                   f"{proc.stderr[-3000:]}")
            summary = json.loads((out / SUMMARY_NAME).read_text(encoding="utf-8"))
            if summary.get("state") != "finished" or summary.get("rows") != summary["points"]:
                raise RuntimeError(f"sweep on the {flavour} FMUs ({out}) did not finish: state "
                                   f"{summary.get('state')!r}, {summary.get('rows')} rows of "
                                   f"{summary['points']} points")
            rows[flavour] = read_rows(out / CSV_NAME)
            times[flavour]["sweep_wall_s"].append(float(summary["wall_time"]))
            times[flavour]["command_wall_s"].append(command_s)
            times[flavour]["work_s"].append(sum(float(r["wall_time"]) for r in rows[flavour]
                                                if r["wall_time"]))
            counts[flavour] = {k: summary[k] for k in
                               ("converged", "not_converged", "diverged", "failed")}
            points = summary["points"]
            where.setdefault(flavour, set()).add(summary["where"].split(":", 1)[0])
        max_diff = max(max_diff, sweep_agreement(rows["python"], rows["compiled"]))
    stats = {f: {k: {"median": statistics.median(v), "min": min(v), "max": max(v)}
                 for k, v in t.items()} for f, t in times.items()}
    for f in SWEEP_FLAVOURS:
        stats[f]["verdicts"] = counts[f]
        stats[f]["where"] = " / ".join(sorted(where[f]))     # e.g. "local Dask cluster (2 ...)"
    return {"scenario": SWEEP_SCENARIO, "grid": grid, "stop": stop, "points": points,
            "repeat": repeat, "flavours": stats,
            "agreement": {"max_abs_diff": max_diff, "tolerance": SWEEP_TOLERANCE,
                          "columns": ["status", "verdict", *SWEEP_METRICS]}}


def sweep_agreement(python_rows: Sequence[Mapping[str, str]],
                     compiled_rows: Sequence[Mapping[str, str]]) -> float:
    """The largest absolute difference of :data:`SWEEP_METRICS` between the two flavours' rows
    (as `sweep.read_rows` gives them: text; an empty cell on both sides counts as equal, as does
    "nan"); the points must be the same, in the same order, with identical ``status`` and
    ``verdict``.

    Raises RuntimeError naming the point and the column that disagree (then no sweep time is
    reported: the two sweeps did not do the same work).
    """
    from ..studies.sweep import COLUMNS

    if len(python_rows) != len(compiled_rows):
        raise RuntimeError(f"sweeps disagree: {len(python_rows)} rows with the Python FMUs, "
                           f"{len(compiled_rows)} with the compiled ones; no sweep time reported")
    worst = 0.0
    for p, c in zip(python_rows, compiled_rows):
        names = [k for k in p if k not in COLUMNS]        # the grid values
        where = ", ".join(f"{k}={p[k]}" for k in names)
        if [c.get(k) for k in names] != [p[k] for k in names]:
            other = ", ".join(f"{k}={c.get(k)}" for k in names)
            raise RuntimeError(f"sweeps disagree: point {where} with the Python FMUs where the "
                               f"compiled ones have {other}; no sweep time reported")
        for col in ("status", "verdict"):
            if p.get(col) != c.get(col):
                raise RuntimeError(f"sweeps disagree at {where}: {col} {p.get(col)!r} with the "
                                   f"Python FMUs, {c.get(col)!r} with the compiled ones; no "
                                   f"sweep time reported")
        for col in SWEEP_METRICS:
            a, b = p.get(col) or "", c.get(col) or ""
            if a == b:            # both empty, or the same text
                continue
            if not (a and b):
                d = math.inf
            else:
                x, y = float(a), float(b)
                d = 0.0 if (math.isnan(x) and math.isnan(y)) or x == y else abs(x - y)
            if not d <= SWEEP_TOLERANCE:
                raise RuntimeError(f"sweeps disagree at {where}: {col} {a or 'empty'} with the "
                                   f"Python FMUs, {b or 'empty'} with the compiled ones (|diff| "
                                   f"{d:.3g}, tol {SWEEP_TOLERANCE:g}); no sweep time reported")
            worst = max(worst, d)
    return worst


def sweep_label(sweep: dict) -> str:
    """E.g. "fig13 b x K, stop 0.5 s, default executor"."""
    axes = " x ".join(g.split("=", 1)[0] for g in sweep["grid"])
    return f"{sweep['scenario']} {axes}, stop {sweep['stop']:g} s, default executor"

"""The atlas row of ``wavecosim bench``: the time of ``wavecosim atlas`` over the Section VI
loop (Fig. 13, ``b`` x ``K``, 20 x 20, delays 0-50 ms) as a ratio to the same bench's compiled
2 s Fig. 13 run (its median), target at most :data:`ATLAS_LIMIT`.

The full 20 x 20 grid (:data:`ATLAS_GRID`) took a quarter of an hour or more while each
linearization cost about 0.3 s; with the wave loop's delays counted on short delay lines (about
50 ms a delay, 2026-12-20) it takes a few minutes, still longer than a bench should; by default
the bench runs the sample :data:`ATLAS_SAMPLE` (8 points spread over the same ranges, the same
delays, the same default executor) and extrapolates: the command's start (the process, its
imports, the executor's start: its wall time less the atlas's own) plus the atlas's own time scaled by
400 / 8 points. The report says which (``"measured"`` or ``"extrapolated from N points"``).
``full=True`` runs the whole grid.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

__all__ = ["ATLAS_GRID", "ATLAS_SAMPLE", "ATLAS_BETWEEN", "ATLAS_LIMIT", "time_atlas",
           "targets", "lines"]

ATLAS_SCENARIO = "fig13"
ATLAS_GRID = ("b=5:50:20", "K=300:3000:20")
ATLAS_SAMPLE = ("b=5:50:4", "K=300:3000:2")
ATLAS_BETWEEN = "0:0.05"
#: At most this many compiled 2 s Fig. 13 runs' time.
ATLAS_LIMIT = 4000.0


def _points(grid: Sequence[str]) -> int:
    from ..studies.atlas import parse_axis
    n = 1
    for spec in grid:
        n *= len(parse_axis(spec).values)
    return n


def time_atlas(tmp: Path, say: Callable[..., None], *, full: bool = False) -> dict:
    """Run ``wavecosim atlas`` on the sample (or, ``full``, the whole grid) in a subprocess;
    its wall time, the atlas's own, and the full grid's time (measured or extrapolated)."""
    grid = ATLAS_GRID if full else ATLAS_SAMPLE
    out = Path(tmp) / "atlas"
    cmd = [sys.executable, "-m", "wavecosim", "atlas", ATLAS_SCENARIO, "--between",
           ATLAS_BETWEEN, "--out", str(out), "--quiet"]
    for g in grid:
        cmd += ["--grid", g]
    say(f"atlas {ATLAS_SCENARIO} {' '.join(grid)} over {ATLAS_BETWEEN} s")
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=7200)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"wavecosim atlas failed:\n{proc.stderr[-3000:]}")
    summary = json.loads((out / "atlas.json").read_text(encoding="utf-8"))
    n, full_n = summary["points"], _points(ATLAS_GRID)
    own = float(summary["wall_time"])
    start = max(0.0, wall - own)
    return {"scenario": ATLAS_SCENARIO, "grid": list(grid), "full_grid": list(ATLAS_GRID),
            "between": ATLAS_BETWEEN, "points": n, "full_points": full_n,
            "command_wall_s": wall, "atlas_wall_s": own, "start_s": start,
            "where": summary.get("where"), "every": summary.get("every"),
            "full_grid_s": wall if n == full_n else start + own * full_n / n,
            "how": "measured" if n == full_n else f"extrapolated from {n} points",
            "stable_throughout": summary.get("stable_throughout"),
            "paths": summary.get("paths"),
            "failed": summary.get("failed")}


def targets(atlas: dict | None, table: dict, add) -> None:
    """The atlas's target, in the bench's ``add(name, value, limit, better)``."""
    if atlas is None:
        return
    add(f"atlas {atlas['scenario']} {' x '.join(atlas['full_grid'])} over {atlas['between']} s "
        f"({atlas['how']}) within {ATLAS_LIMIT:g} compiled 2 s runs' time",
        lambda: atlas["full_grid_s"] / table["ours-compiled"]["median_s"], ATLAS_LIMIT,
        "lower")


def lines(report: dict) -> list[str]:
    """The atlas's line of the bench's text report."""
    a = report.get("atlas")
    if not a:
        return []
    return [f"atlas {a['scenario']} ({' '.join(a['grid'])}, {a['points']} points, every "
            f"{a['every']} samples of {a['between']} s then bisected; {a['where']}): command "
            f"{a['command_wall_s']:.1f} s (atlas {a['atlas_wall_s']:.1f} s, start "
            f"{a['start_s']:.1f} s); the {a['full_points']}-point grid {a['full_grid_s']:.0f} s "
            f"({a['how']})" + (f"; delays linearized: " + ", ".join(
                f"{k} {v}" for k, v in a["paths"].items()) if a.get("paths") else "")]

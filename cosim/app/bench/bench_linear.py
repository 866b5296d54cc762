"""The benchmark's linearization stage: the linearized scan of ``wavecosim critical-delay fig8
--linear-only`` (law (3)'s three placements, every sample of the command's default range),
timed as the command runs it (its own ``linearized_wall_time``: the scan, without the
interpreter and the imports), ``repeat`` times, each scan's thresholds checked (law (3) on C#1
first grows at 3.6 ms) before any time is reported; `bench` divides its median by the same
bench's compiled 2 s Section VI run (the yardstick of the targets) and prints the target."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from typing import Callable

__all__ = ["LINEAR_SCENARIO", "LINEAR_LIMIT", "LINEAR_CRITICAL", "linear_scans", "target"]

#: The scan timed: ``wavecosim critical-delay fig8 --linear-only`` (its default range and
#: executor).
LINEAR_SCENARIO = "fig8"
#: The target: the scan within this many of the bench's compiled 2 s fig13 runs.
LINEAR_LIMIT = 165.0
#: What the scan must find (placement: first delay with a growing mode, s) for its time to
#: count: the thresholds of the stability guide's table.
LINEAR_CRITICAL = {"law_on_c1": 0.0036, "law_on_c2": 0.0002, "cross": None}


def _one_scan(extra: tuple = ()) -> dict:
    """One ``critical-delay fig8 --linear-only --json`` in a fresh process: its report."""
    cmd = [sys.executable, "-m", "wavecosim", "critical-delay", LINEAR_SCENARIO, "--linear-only",
           "--json", *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(f"the linearized scan failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout)


def linear_scans(repeat: int, say: Callable[..., None] = lambda *a: None) -> dict:
    """The scan ``repeat`` times: ``{"scan_wall_s": {median, min, max}, "paths",
    "kernel", "critical", "delays"}``.

    Raises
    ------
    RuntimeError
        A scan failed, or found another threshold than :data:`LINEAR_CRITICAL`.
    """
    walls, report = [], None
    for rep in range(repeat):
        say(f"linearized scan {rep + 1}/{repeat}: critical-delay {LINEAR_SCENARIO} "
            f"--linear-only")
        report = _one_scan()
        found = {s["placement"]: s["critical"] for s in report["linearized"]}
        for placement, critical in LINEAR_CRITICAL.items():
            got = found.get(placement)
            if (got is None) != (critical is None) or \
                    (critical is not None and abs(got - critical) > 1e-9):
                raise RuntimeError(f"the linearized scan of {placement} found its first "
                                   f"growing mode at {got} s, not {critical} s")
        walls.append(float(report["linearized_wall_time"]))
    scans = report["linearized"]
    paths: dict = {}
    for s in scans:
        for path, k in s.get("paths", {}).items():
            paths[path] = paths.get(path, 0) + k
    return {"scenario": LINEAR_SCENARIO, "repeat": repeat,
            "delays": sum(len(s["delays"]) for s in scans),
            "placements": [s["placement"] for s in scans],
            "critical": {s["placement"]: s["critical"] for s in scans},
            "paths": paths, "kernel": report.get("linearized_kernel"),
            "executor": report.get("linearized_executor"),
            "scan_wall_s": {"median": statistics.median(walls), "min": min(walls),
                            "max": max(walls), "all": walls}}


def target(linear: dict | None, yardstick: Callable[[], float], add) -> None:
    """Add the target row (``add(name, value, limit, better)``, as `bench._targets` does):
    the scan's median over the yardstick run's median."""
    if linear is None:
        return
    add(f"linearized scan of critical-delay {LINEAR_SCENARIO} --linear-only ({linear['delays']} "
        f"delays, every placement) no more than {LINEAR_LIMIT:g} compiled 2 s fig13 runs",
        lambda: linear["scan_wall_s"]["median"] / yardstick(), LINEAR_LIMIT, "lower")


def describe(linear: dict | None) -> str | None:
    """The report's line, or None."""
    if not linear:
        return None
    w = linear["scan_wall_s"]
    paths = ", ".join(f"{k} {v}" for k, v in linear["paths"].items())
    return (f"linearized scan, critical-delay {linear['scenario']} --linear-only "
            f"({linear['delays']} delays; {linear['repeat']} runs, median [min-max]): "
            f"{w['median']:.2f} [{w['min']:.2f}-{w['max']:.2f}] s ({paths}; count in "
            f"{linear['kernel']}; {linear['executor']}); first growing modes "
            + ", ".join(f"{p} {'none' if c is None else format(c * 1e3, '.1f') + ' ms'}"
                        for p, c in linear["critical"].items()))


if __name__ == "__main__":
    print(json.dumps(linear_scans(int(sys.argv[1]) if len(sys.argv) > 1 else 1,
                                  lambda *a: print(*a, file=sys.stderr)), indent=1))

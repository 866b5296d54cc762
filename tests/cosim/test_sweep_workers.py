"""Sweeps survive their workers (issue 15, point 7): worker processes of a local Dask cluster
are killed for real (SIGKILL) in the middle of a sweep.

Every sweep runs fig13 for 0.05 s at the 12 points of GRID (about 0.1 s each), so that a local
cluster's start dominates and each test takes a few seconds. Each test is bounded in time
(:func:`_deadline`) and checks that no process it started is left (:func:`_no_new_children`).
"""

from __future__ import annotations

import csv
import importlib
import os
import signal
import time
from collections import Counter
from contextlib import contextmanager

import dask
import psutil
import pytest
from distributed import default_client

from wavecosim.cosim.app import sweep as sw

GRID = [("b", [5, 10, 20]), ("T_d", [0.002, 0.003, 0.004, 0.006])]
FIXED = {"stop": 0.05}
SECONDS = 120   # per test: a few seconds normally, far more on a loaded machine


def _csv(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _comparable(rows):
    """Rows without the one column that may differ between two runs of a point."""
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


def _points(rows) -> Counter:
    return Counter((r["b"], r["T_d"]) for r in rows)


@contextmanager
def _deadline(seconds: float):
    """Raise TimeoutError in this (the main) thread if the block takes longer than ``seconds``;
    the sweep's own clean-up (closing the cluster) still runs on the way out."""
    def expire(signum, frame):
        raise TimeoutError(f"the test took more than {seconds:g} s")
    before = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, before)


def _children() -> dict[int, str]:
    """This process's descendants, but multiprocessing's resource tracker (one per process,
    started with the first worker process and kept until this process exits)."""
    found = {}
    for p in psutil.Process().children(recursive=True):
        try:
            cmd = " ".join(p.cmdline())
        except psutil.NoSuchProcess:
            continue
        if "resource_tracker" not in cmd:
            found[p.pid] = cmd
    return found


@pytest.fixture
def _no_new_children(tmp_path, monkeypatch):
    """Workers' temporary files in tmp_path; afterwards no process started by the test is left
    (given 15 s to exit)."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    before = set(_children())
    yield
    deadline = time.monotonic() + 15
    while (left := {p: c for p, c in _children().items() if p not in before}) and \
            time.monotonic() < deadline:
        time.sleep(0.2)
    assert not left, f"processes left behind: {left}"


@pytest.fixture(scope="module")
def serial_rows(tmp_path_factory, fmu_dir):
    """The rows of GRID run serially."""
    out = tmp_path_factory.mktemp("serial")
    sw.sweep("fig13", GRID, out, fixed=FIXED, workers=0, fmu_dir=fmu_dir, quiet=True,
             plots=False)
    return _csv(out / "sweep.csv")


def _kill(pid: int) -> None:
    os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("workers", [2, 1])
def test_sweep_survives_a_killed_worker(workers, serial_rows, tmp_path, fmu_dir,
                                        _no_new_children):
    """A worker busy with a point is killed after the third row: Dask runs its points on
    another worker (the nanny's replacement, with a single worker, which also has to get the
    FMUs again: the killed worker had the only copy), every point is in the CSV exactly once
    with the serial rows, and the summary counts the lost worker and the retried points."""
    seen, killed = [], []

    def kill_a_busy_worker(row):
        seen.append(row)
        if len(seen) == 3:
            client = default_client()
            busy = [a for a, keys in client.processing().items() if keys]
            assert busy, "no worker busy after 3 of 12 rows"
            pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
            _kill(pid)
            killed.append(pid)

    with _deadline(SECONDS):
        summary = sw.sweep("fig13", GRID, tmp_path / "out", fixed=FIXED, workers=workers,
                           fmu_dir=fmu_dir, quiet=True, plots=False, on_row=kill_a_busy_worker)
    assert len(killed) == 1 and not psutil.pid_exists(killed[0])
    rows = _csv(tmp_path / "out" / "sweep.csv")
    assert len(rows) == 12 and set(_points(rows).values()) == {1}
    assert _comparable(rows) == _comparable(serial_rows)
    assert (summary["state"], summary["rows"], summary["run"], summary["failed"]) == \
        ("finished", 12, 12, 0)
    lost = summary["dask"]
    assert (lost["workers_lost"], lost["tasks_given_up"]) == (1, 0)
    # the replacement may come after the other worker has run every point left
    assert lost["workers_joined"] in ({1} if workers == 1 else {0, 1})
    assert 1 <= lost["tasks_retried"] <= 2     # 1 thread: one point running, maybe one waiting
    assert lost["allowed_failures"] == 3


def test_a_point_that_kills_its_worker_every_time_is_a_failed_row(serial_rows, tmp_path,
                                                                    fmu_dir, monkeypatch,
                                                                    _no_new_children):
    """A point whose run kills its worker process each time (a stand-in for a run that crashes
    its process: the task is replaced by one that SIGKILLs itself at b=5, T_d=0.002 before
    running the point) fails with KilledWorker after allowed-failures + 1 = 2 deaths: its row
    is failed and says so, naming the point; the 11 others are the serial rows.

    worker-saturation = 1 gives each worker (one thread) one point at a time, so that no other
    point is on a worker when it dies (else it would count a death too and might be given up
    as well).
    """
    def run_point_or_die(scenario, point, fmus, fixed=None):
        if point == {"b": 5, "T_d": 0.002}:
            os.kill(os.getpid(), signal.SIGKILL)
        return importlib.import_module("wavecosim.cosim.app.sweep").run_point(
            scenario, point, fmus, fixed)

    monkeypatch.setattr(sw, "run_point", run_point_or_die)   # sent by value to the workers
    with _deadline(SECONDS), dask.config.set({"distributed.scheduler.allowed-failures": 1,
                                              "distributed.scheduler.worker-saturation": 1.0}):
        summary = sw.sweep("fig13", GRID, tmp_path / "out", fixed=FIXED, workers=2,
                           fmu_dir=fmu_dir, quiet=True, plots=False)
    rows = _csv(tmp_path / "out" / "sweep.csv")
    assert len(rows) == 12 and set(_points(rows).values()) == {1}
    failed, others = rows[0], rows[1:]
    assert (failed["b"], failed["T_d"], failed["status"], failed["stable"]) == \
        ("5", "0.002", "failed", "False")
    assert failed["error"].startswith("WorkerLost at b=5, T_d=0.002: the worker process "
                                      "running it died 2 times (last tcp://127.0.0.1:")
    assert "Dask gave up (distributed.scheduler.allowed-failures = 1)" in failed["error"]
    assert _comparable(others) == _comparable(serial_rows[1:])
    # the 11 others complete; 0.05 s is too short for any to have converged (the verdict)
    assert (summary["state"], summary["rows"], summary["failed"], summary["not_converged"]) == \
        ("finished", 12, 1, 11)
    lost = summary["dask"]
    assert (lost["workers_lost"], lost["tasks_retried"], lost["tasks_given_up"],
            lost["allowed_failures"]) == (2, 0, 1, 1), lost
    # at least one replacement (both workers died), the other maybe after the last point;
    # results_recomputed is not fixed: the points the second victim finished before the
    # scheduler saw the first die may be lost before their results came back (run again: still
    # one row each, as checked above)
    assert lost["workers_joined"] in (1, 2), lost

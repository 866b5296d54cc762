"""Sweeps survive their workers (issue 15, point 7): worker processes of a local Dask cluster
are killed for real (SIGKILL) in the middle of a sweep.

Every sweep runs fig13 for 0.05 s at the 12 points of GRID (about 0.1 s each), so that a local
cluster's start dominates and each test takes a few seconds. Each test is bounded in time
(:func:`_deadline`) and checks that no process it started is left (:func:`_no_new_children`).
"""

from __future__ import annotations

import csv
import importlib
import json
import os
import signal
import threading
import time
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

import dask
import psutil
import pytest
from distributed import default_client

from wavecosim.cosim.app.studies import sweep as sw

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
    (given up to 60 s to exit: a guard against a hang, ended as soon as none is left)."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    before = set(_children())
    yield
    deadline = time.monotonic() + 60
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


def _held_once(folder: str):
    """A stand-in for `sw.run_point` (sent by value to the workers) that holds the first point
    to start for good: it publishes ``folder/held`` (``{"pid": its worker process, "point": the
    point}``, written whole before it appears) and waits to be killed. That point's second run
    waits for ``folder/go``, then runs; every other point runs at once."""
    def run_point(scenario, point, fmus, fixed=None):
        held, me = Path(folder) / "held", Path(folder) / f"{os.getpid()}.{id(point)}"
        me.write_text(json.dumps({"pid": os.getpid(), "point": point}))
        try:
            os.link(me, held)                    # fails if a point started before
            first = True
        except FileExistsError:
            first = False
        finally:
            me.unlink()
        if first:
            threading.Event().wait()             # until its process is killed
        if json.loads(held.read_text())["point"] == point:
            deadline = time.monotonic() + SECONDS      # a guard against a hang only
            while not (Path(folder) / "go").exists():
                if time.monotonic() > deadline:
                    raise TimeoutError(f"no {folder}/go within {SECONDS} s")
                time.sleep(0.01)
        return importlib.import_module("wavecosim.cosim.app.studies.sweep").run_point(
            scenario, point, fmus, fixed)
    return run_point


def _kill_the_held_worker(folder: Path, outcome: dict) -> None:
    """Wait for ``folder/held``, check that its pid is one of the cluster's worker processes,
    SIGKILL it, wait for a worker process the cluster did not have (the nanny's replacement)
    to answer, then create ``folder/go``; ``outcome`` gets the held point and pid, or the
    error (the held process is killed then too, so that the sweep ends)."""
    killed = False
    try:
        held, deadline = folder / "held", time.monotonic() + SECONDS   # guards against a hang
        while not held.exists():
            assert time.monotonic() < deadline, f"no point started within {SECONDS} s"
            time.sleep(0.01)
        outcome.update(json.loads(held.read_text()))
        client = default_client()

        def pids() -> set[int]:      # of the workers that answer (not a dead one still listed)
            answers = client.run(os.getpid, on_error="return").values()
            return {pid for pid in answers if isinstance(pid, int)}
        before = pids()
        assert outcome["pid"] in before, (outcome, before)
        _kill(outcome["pid"])
        killed = True
        while not pids() - before:
            assert time.monotonic() < deadline, f"no replacement worker within {SECONDS} s"
            time.sleep(0.01)
    except BaseException as exc:
        outcome["error"] = exc
        if not killed and "pid" in outcome:
            _kill(outcome["pid"])
    finally:
        (folder / "go").touch()


@pytest.mark.parametrize("workers", [2, 1])
def test_sweep_survives_a_killed_worker(workers, serial_rows, tmp_path, fmu_dir, monkeypatch,
                                        _no_new_children):
    """The first point to start is held on its worker (`_held_once`) and that worker process
    is killed (SIGKILL) while it runs it: Dask runs the point again on another worker (with a
    single worker, the nanny's replacement, which also has to get the FMUs again: the killed
    worker had the only copy), where it waits until the replacement has joined. Every point is
    in the CSV exactly once with the serial rows, and the summary counts exactly: 1 worker
    lost, 1 joined (the replacement), 1 task retried (the held point), no result recomputed
    (the killed worker had finished no point), none given up, allowed-failures 3 (Dask's
    default).

    worker-saturation = 1 gives each worker (one thread) one point at a time, so that the
    killed worker had the held point only.
    """
    folder = tmp_path / "held"
    folder.mkdir()
    monkeypatch.setattr(sw, "run_point", _held_once(str(folder)))
    outcome: dict = {}
    killer = threading.Thread(target=_kill_the_held_worker, args=(folder, outcome), daemon=True)
    killer.start()
    try:
        with _deadline(SECONDS), dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
            summary = sw.sweep("fig13", GRID, tmp_path / "out", fixed=FIXED, workers=workers,
                               fmu_dir=fmu_dir, quiet=True, plots=False)
    finally:
        (folder / "go").touch()
        killer.join(SECONDS)
    assert "error" not in outcome, outcome
    assert not psutil.pid_exists(outcome["pid"])
    rows = _csv(tmp_path / "out" / "sweep.csv")
    assert len(rows) == 12 and set(_points(rows).values()) == {1}
    assert _comparable(rows) == _comparable(serial_rows)
    assert (summary["state"], summary["rows"], summary["run"], summary["failed"]) == \
        ("finished", 12, 12, 0)
    lost = summary["dask"]
    assert lost == {"workers_lost": 1, "workers_joined": 1, "tasks_retried": 1,
                    "results_recomputed": 0, "tasks_given_up": 0, "allowed_failures": 3}, lost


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
        return importlib.import_module("wavecosim.cosim.app.studies.sweep").run_point(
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

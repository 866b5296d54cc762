"""Sweeps on a cluster that is not this process: a ``dask scheduler`` and two ``dask worker``
processes started apart, as an operator starts them on machines of their own.

The workers run in a venv of their own (:func:`wheel_venv`, built once for the module) where
only the wheel built from this checkout is installed, with its dependencies at this process's
versions; each worker has a folder of its own as working directory, ``HOME``, ``TMPDIR`` and
cache, and no ``PYTHONPATH``: it sees neither the checkout nor this process's FMUs, which reach it
as bytes through the scheduler (`executors.fmu_bundle`). The workers have no nanny, so a worker
killed (SIGKILL) is gone for good, as a lost machine is.

Every sweep runs fig13 on the compiled FMUs for 0.2 s on the 3 x 3 grid GRID; its rows must
equal, column for column (wall_time aside), the rows of the same sweep run serially here.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

import wavecosim
from wavecosim.cosim.app.cli.cli import main
from wavecosim.cosim.app.studies import executors
from wavecosim.cosim.app.studies import sweep as sw
from wavecosim.fmus.build import FMUS

GRID = [("b", [5, 20, 50]), ("K", [300, 1000, 3000])]
GRID_ARGS = ["--grid", "b=5,20,50", "--grid", "K=300,1000,3000"]
FIXED = {"stop": 0.2}
SECONDS = 120          # guards against a hang only: each wait ends with its event
CHECKOUT = Path(wavecosim.__file__).resolve().parent


def _csv(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _comparable(rows):
    """Rows without the one column that may differ between two runs of a point."""
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


def _run(cmd, **kwargs) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kwargs)
    assert done.returncode == 0, f"{' '.join(map(str, cmd))}:\n{done.stdout}\n{done.stderr}"


def _source_copy(dest: Path) -> Path:
    """The checkout's files (tracked, and new ones not ignored) copied to ``dest``: the wheel
    is built there, so that building it writes nothing into the checkout."""
    try:
        listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"],
                                cwd=CHECKOUT, capture_output=True, check=True).stdout
        names = [n for n in listed.decode().split("\0") if n]
    except (OSError, subprocess.CalledProcessError):     # not a git checkout
        names = None
    if names is None:
        shutil.copytree(CHECKOUT, dest, ignore=shutil.ignore_patterns(
            ".git", ".venv", "build", "out", "__pycache__", "*.egg-info", "*.fmu", "site"))
        return dest
    for name in names:
        if (CHECKOUT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(CHECKOUT / name, dest / name)
    return dest


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory) -> Path:
    """A venv with only the wheel of this checkout installed (``pip wheel --no-deps``, then
    ``pip install`` of it), its dependencies pinned to this process's versions (the client and
    the workers must agree on dask, distributed, cloudpickle, numpy...); returns its ``bin``."""
    base = tmp_path_factory.mktemp("wheel-venv")
    src = _source_copy(base / "src")
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", base / "dist", src])
    wheel, = (base / "dist").glob("wavecosim-*.whl")
    frozen = subprocess.run([sys.executable, "-m", "pip", "freeze", "--exclude-editable"],
                            capture_output=True, text=True, check=True).stdout
    pins = [line for line in frozen.splitlines()
            if "==" in line and not line.lower().startswith("wavecosim==")]
    (base / "constraints.txt").write_text("\n".join(pins) + "\n")
    _run([sys.executable, "-m", "venv", "--without-pip", base / "venv"])
    _run([sys.executable, "-m", "pip", "--python", base / "venv" / "bin" / "python", "install",
          "-q", "--no-compile", "-c", base / "constraints.txt", wheel])
    return base / "venv" / "bin"


@pytest.fixture(scope="module")
def serial_rows(tmp_path_factory, compiled_dir):
    """The rows of GRID run serially in this process."""
    out = tmp_path_factory.mktemp("serial")
    sw.sweep("fig13", GRID, out, fixed=FIXED, workers=0, fmu_dir=compiled_dir, quiet=True,
             plots=False)
    rows = _csv(out / "sweep.csv")
    assert len(rows) == 9
    return rows


def _machine(folder: Path) -> dict:
    """The environment of a process on a machine of its own: its home, temporary folder and
    caches in ``folder``, nothing of this checkout on its path."""
    for sub in ("home", "tmp", "cache"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(HOME=str(folder / "home"), TMPDIR=str(folder / "tmp"),
               XDG_CACHE_HOME=str(folder / "cache"), WAVECOSIM_CACHE=str(folder / "cache"))
    return env


class Cluster:
    """A scheduler and worker processes of the wheel's venv, each in a folder of its own."""

    def __init__(self, venv: Path, root: Path):
        self.venv, self.root = venv, root
        self.scheduler: subprocess.Popen | None = None
        self.workers: list[subprocess.Popen] = []
        self.folders: list[Path] = []
        self.logs: list = []           # the processes' stderr files, closed by stop()
        self.address = ""

    def _log(self, folder: Path):
        self.logs.append(open(folder / "log", "w"))
        return self.logs[-1]

    def start_scheduler(self) -> None:
        folder = self.root / "scheduler"
        env = _machine(folder)
        # a worker holds one task at a time (it has one thread): what a killed one takes with
        # it is then the task it was running, no other
        env["DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION"] = "1.0"
        file = folder / "scheduler.json"
        self.scheduler = subprocess.Popen(
            [self.venv / "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", file], cwd=folder, env=env,
            stdout=subprocess.DEVNULL, stderr=self._log(folder))
        self.address = self._address(file)

    def _address(self, file: Path) -> str:
        """The address in the scheduler file once it is complete (written in place: it can be
        there and still empty or cut short); polled, failing at once if the scheduler died."""
        deadline = time.monotonic() + SECONDS
        while True:
            try:
                return json.loads(file.read_text())["address"]
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                assert self.scheduler.poll() is None, (file.parent / "log").read_text()
                assert time.monotonic() < deadline, f"no complete {file} in {SECONDS} s"
                time.sleep(0.05)

    def start_workers(self, n: int) -> list[subprocess.Popen]:
        """``n`` more workers (one process, one thread each), returned once the scheduler has
        them all."""
        started = []
        for _ in range(n):
            folder = self.root / f"worker-{len(self.workers) + 1}"
            env = _machine(folder)
            started.append(subprocess.Popen(
                [self.venv / "dask", "worker", self.address, "--nworkers", "1", "--nthreads",
                 "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                 "--name", folder.name], cwd=folder, env=env, stdout=subprocess.DEVNULL,
                stderr=self._log(folder)))
            self.workers.append(started[-1])
            self.folders.append(folder)
        self._wait_for_workers(started)
        return started

    def _wait_for_workers(self, started: list[subprocess.Popen]) -> None:
        """Until the scheduler has every worker alive (``started`` among them), failing at
        once, with its log, if one of ``started`` dies first."""
        from distributed import Client
        n = sum(p.poll() is None for p in self.workers)
        logs = {p: f / "log" for p, f in zip(self.workers, self.folders)}
        with Client(self.address, timeout=SECONDS) as client:
            for _ in range(SECONDS):
                try:
                    client.wait_for_workers(n, timeout=1)
                    return
                except TimeoutError:       # meanwhile: has a worker died starting?
                    dead = [p for p in started if p.poll() is not None]
                    assert not dead, "\n".join(logs[p].read_text() for p in dead)
            raise AssertionError(f"no {n} workers in {SECONDS} s")

    def stop(self) -> None:
        for proc in [*reversed(self.workers), self.scheduler]:
            if proc is not None and proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=20)
        for f in self.logs:
            f.close()


@contextmanager
def _cluster(venv: Path, root: Path):
    c = Cluster(venv, root)
    c.root.mkdir()
    try:
        c.start_scheduler()
        c.start_workers(2)
        yield c
    finally:
        c.stop()


@pytest.fixture(scope="module")
def shared_cluster(wheel_venv, tmp_path_factory):
    """A scheduler and two workers of the wheel's venv for the tests that leave them as they
    found them."""
    with _cluster(wheel_venv, tmp_path_factory.mktemp("shared") / "cluster") as c:
        yield c


@pytest.fixture
def cluster(wheel_venv, tmp_path):
    """A scheduler and two workers of the wheel's venv of this test's own (it kills them)."""
    with _cluster(wheel_venv, tmp_path / "cluster") as c:
        yield c


def test_sweep_on_a_cluster_of_wheel_workers_equals_the_serial_sweep(
        shared_cluster, serial_rows, compiled_dir, tmp_path):
    """``wavecosim sweep ... --scheduler ADDRESS`` against the two workers: the serial rows;
    both workers ran points, each from the wheel's install (not the checkout), each with the
    FMUs written from the bytes it was sent into its own temporary folder, equal to ours."""
    from distributed import Client
    cluster = shared_cluster
    out = tmp_path / "out"
    code = main(["sweep", "fig13", *GRID_ARGS, "--set", "stop=0.2", "--out", str(out),
                 "--scheduler", cluster.address, "--fmus", str(compiled_dir), "--quiet"])
    assert code == 0
    assert _comparable(_csv(out / "sweep.csv")) == _comparable(serial_rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["where"] == f"Dask scheduler {cluster.address} (2 workers)"
    assert (summary["rows"], summary["failed"], summary["dask"]["workers_lost"]) == (9, 0, 0)
    with Client(cluster.address, timeout=SECONDS) as client:
        where = client.run(lambda: __import__("wavecosim").__file__)
    assert len(where) == 2 and all(
        w.startswith(str(cluster.venv.parent)) for w in where.values()), where
    for folder in cluster.folders:
        copies = list((folder / "tmp").glob("wavecosim-fmus-*"))
        assert len(copies) == 1, (folder, copies)
        for spec in FMUS:
            assert (copies[0] / spec.file).read_bytes() == \
                (compiled_dir / spec.file).read_bytes(), spec.file


def test_atlas_on_a_cluster_of_wheel_workers_equals_the_serial_atlas(shared_cluster, tmp_path):
    """``wavecosim atlas ... --scheduler ADDRESS`` (law (3) on C#1, 2 x 2 scales of K_d and
    D_d, 0-6 ms): its rows equal a serial atlas's (every column but the wall time: the
    intervals, the critical delay, the growth rate and frequency at 6 ms, the linearizations
    made), its summary names the cluster, and the workers ran it from the wheel's install."""
    from distributed import Client
    cluster = shared_cluster
    args = ["atlas", "fig8", "--grid", "Kd*=0.5,1", "--grid", "Dd*=0.5,1", "--between",
            "0:0.006", "--quiet"]
    here, there = tmp_path / "serial", tmp_path / "cluster"
    assert main([*args, "--workers", "0", "--out", str(here)]) == 0
    assert main([*args, "--scheduler", cluster.address, "--out", str(there)]) == 0
    rows = _comparable(_csv(there / "atlas.csv"))
    assert rows == _comparable(_csv(here / "atlas.csv")) and len(rows) == 4
    # and the grid spans the boundary: the paper's gains stop converging at 3.6 ms
    assert [(r["status"], r["critical_delay"]) for r in rows] == [
        ("complete", ""), ("complete", "0.0037"), ("complete", ""), ("complete", "0.0036")], rows
    summary = json.loads((there / "atlas.json").read_text())
    assert summary["where"] == f"Dask scheduler {cluster.address} (2 workers)"
    with Client(cluster.address, timeout=SECONDS) as client:
        where = client.run(lambda: __import__("wavecosim").__file__)
    assert all(w.startswith(str(cluster.venv.parent)) for w in where.values()), where


def _held_once(queue_name: str, folder: str):
    """A stand-in for `sw.run_point` (sent by value: it refers to nothing of this module) that
    holds the first point to start on its worker for good: it puts ``{"pid", "point"}`` in the
    Dask queue ``queue_name`` and waits to be killed. Every other run, that point's second
    included, is `sw.run_point` of the worker's own install."""
    def run_point(scenario, point, fmus, fixed=None):
        import importlib
        import os
        import threading
        from pathlib import Path
        me = Path(folder) / f"{os.getpid()}.{id(point)}"
        me.write_text("")
        try:
            os.link(me, Path(folder) / "held")         # fails if a point started before
            first = True
        except FileExistsError:
            first = False
        finally:
            me.unlink()
        if first:
            from distributed import Queue
            Queue(queue_name).put({"pid": os.getpid(), "point": dict(point)})
            threading.Event().wait()                   # until its process is killed
        return importlib.import_module("wavecosim.cosim.app.studies.sweep").run_point(
            scenario, point, fmus, fixed)
    return run_point


def test_sweep_survives_a_worker_killed_mid_run(cluster, serial_rows, compiled_dir, tmp_path,
                                                monkeypatch):
    """The first point to start is held on its worker (`_held_once`); once another point's
    row is in, that worker process is killed (SIGKILL). The scheduler gives the held point to
    the other worker: every point is in the CSV once with the serial rows, and the summary
    counts exactly 1 worker lost, none joined (no nanny: a lost machine), 1 task retried (the
    held point: a worker holds one task at a time here), no result recomputed (the killed
    worker finished none), none given up."""
    from distributed import Client, Queue
    folder = tmp_path / "held"
    folder.mkdir()
    name = f"held-{os.getpid()}-{id(folder)}"
    monkeypatch.setattr(sw, "run_point", _held_once(name, str(folder)))
    first_row, outcome = threading.Event(), {}

    def kill_the_held_worker():
        try:
            with Client(cluster.address, timeout=SECONDS) as client:
                outcome.update(Queue(name, client=client).get(timeout=SECONDS))
            assert first_row.wait(SECONDS), "no row in time"
            assert outcome["pid"] in [p.pid for p in cluster.workers], outcome
            os.kill(outcome["pid"], signal.SIGKILL)
            outcome["killed"] = True
        except BaseException as exc:      # noqa: BLE001 - reported by the test below
            outcome["error"] = exc
            for p in cluster.workers:     # so that the sweep ends
                p.kill()

    killer = threading.Thread(target=kill_the_held_worker, daemon=True)
    killer.start()
    summary = sw.sweep("fig13", GRID, tmp_path / "out", fixed=FIXED,
                       scheduler=cluster.address, fmu_dir=compiled_dir, quiet=True,
                       plots=False, on_row=lambda row: first_row.set())
    killer.join(SECONDS)
    assert "error" not in outcome and outcome.get("killed"), outcome
    victim, = [p for p in cluster.workers if p.pid == outcome["pid"]]
    assert victim.wait(SECONDS) == -signal.SIGKILL
    rows = _csv(tmp_path / "out" / "sweep.csv")
    assert _comparable(rows) == _comparable(serial_rows)
    assert (summary["state"], summary["rows"], summary["run"], summary["failed"]) == \
        ("finished", 9, 9, 0)
    assert summary["dask"] == {"workers_lost": 1, "workers_joined": 0, "tasks_retried": 1,
                               "results_recomputed": 0, "tasks_given_up": 0,
                               "allowed_failures": None}, summary["dask"]


def test_a_cluster_left_without_workers_stops_and_resume_completes_the_sweep(
        cluster, serial_rows, compiled_dir, tmp_path, monkeypatch, capsys):
    """Both workers are killed once the first row is in. The scheduler keeps the other points
    waiting for workers; after `executors.NO_WORKERS_TIMEOUT_S` (here 2 s) with none the sweep
    stops with an error saying so (exit status 2 on the command line): the CSV keeps the rows
    that came back, each the serial one, and the summary says "aborted by an error". Two new
    workers join and the same command with ``--resume`` runs only the missing points: then
    the CSV is the serial sweep's."""
    monkeypatch.setattr(executors, "NO_WORKERS_TIMEOUT_S", 2.0)

    def kill_all(row):
        if all(p.poll() is None for p in cluster.workers):
            for p in cluster.workers:
                p.send_signal(signal.SIGKILL)
            for p in cluster.workers:
                p.wait(SECONDS)

    out = tmp_path / "out"
    with pytest.raises(executors.NoWorkers) as lost:
        sw.sweep("fig13", GRID, out, fixed=FIXED, scheduler=cluster.address,
                 fmu_dir=compiled_dir, quiet=True, plots=False, on_row=kill_all)
    rows = _csv(out / "sweep.csv")
    assert 1 <= len(rows) < 9
    by_point = {(r["b"], r["K"]): r for r in _comparable(serial_rows)}
    assert _comparable(rows) == [by_point[(r["b"], r["K"])] for r in rows]
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["state"], summary["rows"]) == ("aborted by an error", len(rows))
    assert summary["dask"]["workers_lost"] == 2
    message = str(lost.value)
    assert message.startswith(f"Dask scheduler {cluster.address} (2 workers): no worker left "
                              f"for 2 s, {9 - len(rows)} tasks unfinished")
    assert message.endswith(f"keeps the {len(rows)} rows finished, the same command with "
                            f"--resume runs the {9 - len(rows)} missing")

    cluster.start_workers(2)
    code = main(["sweep", "fig13", *GRID_ARGS, "--set", "stop=0.2", "--out", str(out),
                 "--scheduler", cluster.address, "--fmus", str(compiled_dir), "--quiet",
                 "--resume"])
    assert code == 0
    assert _comparable(_csv(out / "sweep.csv")) == _comparable(serial_rows)
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["state"], summary["skipped"], summary["run"], summary["rows"]) == \
        ("finished", len(rows), 9 - len(rows), 9)


def _digest_made(value: str):
    """A function (sent by value) that makes a worker's `executors.code_digest` ``value``
    ("": computed again on next use)."""
    def run():
        import importlib
        digest = importlib.import_module("wavecosim.cosim.app.studies.executors")._CODE_DIGEST
        digest[:] = [value] if value else []
    return run


def test_a_worker_of_other_code_is_refused_before_anything_runs(shared_cluster, compiled_dir,
                                                                tmp_path, capsys):
    """Workers whose wavecosim is not this process's code (here: the digest they report is
    made another) are refused when the sweep connects, in one line naming them; nothing
    runs."""
    from distributed import Client
    cluster = shared_cluster
    with Client(cluster.address, timeout=SECONDS) as client:
        client.run(_digest_made("0" * 16))
    try:
        code = main(["sweep", "fig13", *GRID_ARGS, "--set", "stop=0.2", "--out",
                     str(tmp_path / "out"), "--scheduler", cluster.address, "--fmus",
                     str(compiled_dir), "--quiet"])
    finally:
        with Client(cluster.address, timeout=SECONDS) as client:
            client.run(_digest_made(""))
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"wavecosim: error: Dask scheduler {cluster.address}: worker tcp://"
                          "127.0.0.1:"), err
    assert err.count("runs other wavecosim code (code digest 0000000000000000 in ") == 2, err
    assert "pip install wavecosim-*.whl" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out" / "sweep.csv").exists() or \
        len(_csv(tmp_path / "out" / "sweep.csv")) == 0

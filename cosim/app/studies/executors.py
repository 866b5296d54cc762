"""Where the tasks of a sweep or a critical-delay search run, and how the FMUs get there.

Three executors run the same task (a function of plain, picklable arguments that never raises):

* :class:`Serial`, in this process (``workers=0``);
* :class:`Dask` with an embedded local cluster (``distributed.LocalCluster``, one thread per
  worker process, loopback only);
* :class:`Dask` on an existing cluster given by its scheduler address.

Shipping the FMUs to the workers. A worker may be on another machine, so no shared disk is
assumed: the client reads the five FMU files once (:func:`fmu_bundle`) and sends their bytes
(a few MB) to the cluster as one task whose result is the bundle; each task depends on it,
and :func:`local_fmu_dir` writes it to a worker-local temporary folder named after the
:func:`fmus.build.source_hash` the FMUs were built from and a digest of the bytes, once per worker
machine (written to a scratch folder, then renamed into place, so concurrent worker processes
never see a half-written folder; later tasks of the process find it in a cache). A worker gets
the bundle from a peer the first time it needs it. The bundle is a task rather than scattered
data (the scheduler keeps its bytes in the task) so that it can be computed again when every
worker holding it has died: scattered data would be lost, and every point still to run
cancelled with it. Sending the bytes rather than building the FMUs on each worker makes every
worker run exactly the FMUs the client built, and costs one transfer per worker instead of a
build. Workers still need this package installed (same version): the master and the wiring run
there. The serial executor passes the FMU folder itself.

Workers that die. Dask gives the tasks of a dead worker to others (a local cluster's nanny also
starts a new worker process in its place); a task whose worker dies while running it more than
``distributed.scheduler.allowed-failures`` times (default 3) fails with ``KilledWorker``, which
:meth:`Dask.run` hands to the caller's ``lost`` as a :class:`WorkerLost` saying so. The tasks
of a run go to the scheduler as one graph, so that it queues them and a worker holds only about
as many as it has threads: a dying worker takes no more with it. Each result comes back once:
a task run twice (its first worker died) still has one future, and a future is released as soon
as its result is in, so that the loss of the worker holding it does not run it again.
:meth:`Dask.incidents` counts what happened, from the scheduler's events. A cluster left with
no worker at all (every machine gone; a scheduler of its own keeps the tasks waiting for workers
that may never come) is given :data:`NO_WORKERS_TIMEOUT_S`: then :meth:`Dask.run` cancels what
is left and raises :class:`NoWorkers`, the results that came back kept by the caller (a sweep's
``--resume`` runs the rest).

A cluster of its own (``scheduler``). Its workers are checked when the executor connects: each
must import this package and run the same code as this process (:func:`code_digest`, a hash of
the package's sources as installed, the same for a source checkout and the wheel built from
it); a worker that cannot, or runs other code, is refused in one error naming it, before any
task runs (workers that join later are not checked).

Any task. :func:`run_tasks` runs a module-level function of this package (a sweep's point, an
atlas's point...) on any executor: on a worker, through :func:`on_worker`, which keeps the FMUs
it loads loaded for the worker's life; the task finds its FMUs with :func:`fmu_folder`.
"""

from __future__ import annotations

import functools
import hashlib
import os
import queue
import shutil
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from ...errors import ConfigurationError

__all__ = ["Serial", "Dask", "executor", "fmu_paths", "fmu_bundle", "local_fmu_dir",
           "fmu_folder", "run_tasks", "on_worker", "code_digest", "Calls", "Lost", "WorkerLost",
           "NoWorkers", "NO_WORKERS_TIMEOUT_S"]

#: ``(tag, args)`` pairs: the task is called as ``task(*args)``; its result comes back with tag.
Calls = Sequence[tuple[Any, tuple]]
#: ``lost(args, exc)``: the result standing for a task whose worker was lost (it never ran).
Lost = Callable[[tuple, BaseException], dict]


#: How long a cluster may have no worker at all before :meth:`Dask.run` stops (s).
NO_WORKERS_TIMEOUT_S = 60.0
#: How often :meth:`Dask.run`, while no result comes, asks whether the cluster has workers (s).
_POLL_S = 1.0


class WorkerLost(RuntimeError):
    """A task that Dask gave up on because its worker process kept dying while running it."""


class NoWorkers(ConfigurationError):
    """The cluster had no worker for :data:`NO_WORKERS_TIMEOUT_S`; the tasks left were cancelled
    (``unfinished`` of them)."""

    def __init__(self, message: str, unfinished: int = 0):
        super().__init__(message)
        self.unfinished = unfinished


# -- FMUs on workers --------------------------------------------------------------------------

def fmu_paths(params: Mapping[str, Any], fmu_dir) -> dict:
    """The FMU files a structure needs (built into ./build/fmus when ``fmu_dir`` is None; a
    spatial robot's into its own folder, its model file, tip and C#2's joints the structure)."""
    from ....fmus.build import ensure_fmus
    if params.get("robot"):
        return ensure_fmus(fmu_dir, robot=params["robot"], tip=params.get("tip", "tip"),
                           c2_joints=params["c2_joints"])
    return ensure_fmus(fmu_dir, n_links=len(params["l"]), c2_joints=params["c2_joints"])


def fmu_bundle(paths: Mapping[str, str | os.PathLike]) -> dict:
    """The FMU files of ``paths`` (kind -> file) as bytes, to send to workers.

    A plain dict (``{"source_hash", "digest", "files": {file name: bytes}}``) so that it unpickles
    on any worker that has this package, without classes of the sending process.
    ``source_hash`` is the :func:`fmus.build.source_hash` the FMUs were built from (stored in
    them); ``digest`` hashes the bytes themselves.
    """
    from ....fmus.build import read_config
    files = {Path(p).name: Path(p).read_bytes() for p in paths.values()}
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode())
        h.update(files[name])
    built_from = read_config(next(iter(paths.values()))).get("source_hash", "unknown")
    return {"source_hash": built_from, "digest": h.hexdigest()[:12], "files": files}


_LOCAL_FMU_DIRS: dict[str, Path] = {}   # per process: bundle key -> folder already written


def local_fmu_dir(bundle: Mapping[str, Any]) -> Path:
    """A worker-local folder holding the bundle's FMUs, written once per machine and bundle."""
    key = f"{bundle['source_hash']}-{bundle['digest']}"
    folder = _LOCAL_FMU_DIRS.get(key)
    if folder is not None and folder.is_dir():
        return folder
    folder = Path(tempfile.gettempdir()) / f"wavecosim-fmus-{key}"
    if not folder.is_dir():
        scratch = Path(tempfile.mkdtemp(prefix=f".wavecosim-fmus-{key}-", dir=folder.parent))
        try:
            for name, data in bundle["files"].items():
                (scratch / name).write_bytes(data)
            try:
                os.rename(scratch, folder)     # atomic; fails if another process was first
            except OSError:
                if not folder.is_dir():
                    raise
        finally:
            if scratch.exists():
                shutil.rmtree(scratch, ignore_errors=True)
    _LOCAL_FMU_DIRS[key] = folder
    return folder


def fmu_folder(fmus) -> Path:
    """The FMU folder a task was given (:meth:`Serial.share`), or the worker-local folder of the
    bundle it was given (:meth:`Dask.share`, written on first use by :func:`local_fmu_dir`)."""
    return local_fmu_dir(fmus) if isinstance(fmus, Mapping) else Path(fmus)


_CODE_DIGEST: list[str] = []


def code_digest() -> str:
    """A hash of this package's code as this process runs it: every ``.py``, ``.c`` and ``.h``
    file of its packages (the folders with an ``__init__.py`` from the package's root down, so a
    source checkout's tests and benchmarks are not part of it), by path and content. A source
    checkout and the wheel built from it give the same; computed once per process."""
    if not _CODE_DIGEST:
        root = Path(__file__).resolve().parents[3]
        h = hashlib.sha256()
        for folder, dirs, files in os.walk(root):
            dirs[:] = sorted(d for d in dirs if (Path(folder) / d / "__init__.py").is_file())
            for name in sorted(files):
                if name.endswith((".py", ".c", ".h")):
                    path = Path(folder) / name
                    h.update(path.relative_to(root).as_posix().encode() + b"\0")
                    h.update(path.read_bytes() + b"\0")
        _CODE_DIGEST.append(h.hexdigest()[:16])
    return _CODE_DIGEST[0]


def _identity() -> dict:
    """What a worker says of itself when the executor connects (see :meth:`Dask._check`)."""
    import sys
    return {"code": code_digest(), "python": "%d.%d" % sys.version_info[:2],
            "package": str(Path(__file__).resolve().parents[3])}


def on_worker(task: Callable[..., Any], *args) -> Any:
    """``task(*args)`` in a worker process, which keeps the FMUs it loads loaded for the rest of
    its life (`cosim.fmu_library.keep_loaded`): its every task runs the same FMUs."""
    from ...fmu_library import keep_loaded
    keep_loaded()
    return task(*args)


def run_tasks(executor: "Serial | Dask", task: Callable[..., Any], calls: Calls, lost: Lost
              ) -> Iterator[tuple[Any, Any]]:
    """``(tag, task(*args))`` for each ``(tag, args)`` of ``calls`` on ``executor``, as they
    finish (in order when serial), ``lost(args, exc)`` standing for a task whose worker was lost.

    ``task`` is a module-level function of this package that never raises (workers look it up
    by module and name: give the one of the module as imported under this package's name, e.g.
    ``import_module(f"{__package__}.mymodule").task``), its FMUs an argument made by
    ``executor.share(paths)`` and read with :func:`fmu_folder`. From one task to the next each
    process keeps its FMUs loaded (`cosim.fmu_library`): this process while the iteration
    lasts (serial), a worker for its life.
    """
    if isinstance(executor, Serial):
        return _keeping_loaded(executor.run(task, calls, lost))
    remote = functools.partial(on_worker, task)
    remote.__name__ = getattr(task, "__name__", "task")      # the Dask keys' prefix
    return executor.run(remote, calls, lost)


def _keeping_loaded(results: Iterator) -> Iterator:
    from ...fmu_library import keeping_loaded
    with keeping_loaded():
        yield from results


def _the_bundle(bundle: dict) -> dict:
    """The task whose result is the FMU bundle on a worker (see the module notes)."""
    return bundle


# -- executors --------------------------------------------------------------------------------

class Serial:
    """Runs the tasks one after the other in this process."""

    workers = 1

    def __init__(self, where: str = "serial (in this process)"):
        self.where = where

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def share(self, paths: Mapping[str, Path]):
        """What the tasks are given for the FMUs: here, their folder."""
        return Path(next(iter(paths.values()))).parent

    def run(self, task: Callable[..., dict], calls: Calls, lost: Lost
            ) -> Iterator[tuple[Any, dict]]:
        """``(tag, task(*args))`` for each call, in order (``lost`` is unused: a task run here
        is never lost, and an exception, Ctrl-C included, propagates)."""
        for tag, args in calls:
            yield tag, task(*args)

    def incidents(self) -> dict:
        """Nothing to report: no worker to lose (see :meth:`Dask.incidents`)."""
        return {}


class Dask:
    """Runs the tasks on a Dask cluster: an embedded local one, or one at ``scheduler``."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 timeout: float = 30.0, no_workers_timeout: float | None = None):
        self.n, self.scheduler, self.timeout = workers, scheduler, timeout
        self.no_workers_timeout = (NO_WORKERS_TIMEOUT_S if no_workers_timeout is None
                                   else no_workers_timeout)
        self._no_workers_since: float | None = None
        self.cluster = self.client = None
        self._events: list[dict] = []      # remove-worker / add-worker events seen while running
        self._keys: set = set()            # keys of the tasks submitted by run()
        self._received: set = set()        # ... whose result (or error) came back
        self._given_up: set = set()        # ... that failed with KilledWorker
        self._watching = False
        self._allowed_failures = None      # the scheduler's, when known

    def __enter__(self):
        try:
            if self.scheduler:
                self._connect()
            else:
                self._start_local()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _connect(self) -> None:
        from distributed import Client
        self.client = Client(self.scheduler, timeout=self.timeout)
        try:
            self.client.wait_for_workers(1, timeout=self.timeout)
        except TimeoutError:
            raise ConfigurationError(
                f"Dask scheduler {self.scheduler} has no workers after "
                f"{self.timeout:g} s (start some with `dask worker {self.scheduler}`)"
            ) from None
        self._check()
        self.workers = len(self.client.nthreads())
        self.where = f"Dask scheduler {self.scheduler} ({self.workers} workers)"

    def _check(self) -> None:
        """Refuse a cluster with a worker that cannot import this package or runs other code
        than this process (see the module notes)."""
        mine = _identity()
        found = self.client.run(_identity, on_error="return")
        bad = []
        for address, them in sorted(found.items()):
            if isinstance(them, BaseException):
                text = (str(them).splitlines() or [""])[0]
                bad.append(f"{address} cannot run this package's tasks "
                           f"({type(them).__name__}: {text})")
            elif them.get("code") != mine["code"]:
                bad.append(f"{address} runs other wavecosim code (code digest {them.get('code')} "
                           f"in {them.get('package')}, this process {mine['code']})")
        if bad:
            raise ConfigurationError(
                f"Dask scheduler {self.scheduler}: worker " + "; worker ".join(bad)
                + ": install this version's wheel on every worker machine "
                  "(`pip wheel --no-deps .` here, then `pip install wavecosim-*.whl` there)")

    def _start_local(self) -> None:
        import logging

        import dask
        from distributed import Client, LocalCluster
        self.workers = self.n or os.cpu_count() or 1
        self._allowed_failures = dask.config.get("distributed.scheduler.allowed-failures")
        self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                    processes=True, host="127.0.0.1", dashboard_address=None,
                                    # no dashboard; its health server on any free port
                                    scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                    silence_logs=logging.ERROR)
        self.client = Client(self.cluster)
        self.where = f"local Dask cluster ({self.workers} worker processes)"

    def __exit__(self, *exc):
        if self._watching:   # else the scheduler sends our own departure to a closed client
            try:
                self.client.unsubscribe_topic("all")
            except Exception:
                pass
            self._watching = False
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:   # closing after Ctrl-C: nothing left to save
                    pass
        return False

    def share(self, paths: Mapping[str, Path]):
        """What the tasks are given for the FMUs: the future of the task whose result is the
        :func:`fmu_bundle` (see the module notes for why not ``scatter``)."""
        return self.client.submit(_the_bundle, fmu_bundle(paths), pure=False)

    def run(self, task: Callable[..., dict], calls: Calls, lost: Lost
            ) -> Iterator[tuple[Any, dict]]:
        """``(tag, result)`` for each call as it finishes, once each; ``lost(args, exc)`` stands
        for a task that did not come back (``exc`` a :class:`WorkerLost` when Dask gave up on
        it because its workers kept dying). Tasks not yet finished are cancelled when the caller
        stops, and when the cluster has had no worker for ``no_workers_timeout`` seconds: then
        :class:`NoWorkers` is raised."""
        from distributed import KilledWorker
        if not calls:
            return
        if len({len(args) for _, args in calls}) != 1:
            raise ValueError("the calls of one run take the same number of arguments")
        self._watch()
        # one graph, keys in call order: the scheduler sees every task at once and queues
        # them, so that a worker holds only about as many as it has threads (worker-
        # saturation; what a dying worker takes with it), and runs them in about that order
        prefix = f"{getattr(task, '__name__', 'task')}-{uuid.uuid4().hex}"
        keys = [f"{prefix}-{i:06d}" for i in range(len(calls))]
        submitted = self.client.map(task, *zip(*(args for _, args in calls)), key=keys,
                                    pure=False)
        futures = dict(zip(submitted, calls))
        del submitted
        self._keys.update(keys)
        done: queue.SimpleQueue = queue.SimpleQueue()
        for fut in futures:        # each future's callback comes once, when it is done
            fut.add_done_callback(done.put)
        try:
            while futures:
                try:
                    fut = done.get(timeout=_POLL_S)
                except queue.Empty:   # nothing for a while: has the cluster still workers?
                    self._still_has_workers(len(futures))
                    continue
                if fut not in futures:      # never twice
                    continue
                tag, args = futures[fut]
                try:
                    row = self._result(fut, len(futures))
                except NoWorkers:
                    raise
                except KilledWorker as exc:
                    self._given_up.add(fut.key)
                    self._allowed_failures = exc.allowed_failures
                    row = lost(args, _worker_lost(exc))
                except Exception as exc:   # the task is lost, not failed: say so in its row
                    row = lost(args, exc)
                del futures[fut]
                self._received.add(fut.key)
                fut.release()   # the result is in: losing its worker must not run it again
                yield tag, row
        finally:   # those not done, and those whose result was lost before it came back
            if futures:
                self.client.cancel(list(futures))

    def _result(self, fut, unfinished: int):
        """The result of a future that is done; a result lost with its worker before it came
        back is computed again, and waited for as long as the cluster has workers."""
        while True:
            try:
                return fut.result(timeout=_POLL_S)
            except TimeoutError:
                if fut.status == "error":     # the task's own TimeoutError
                    raise
                self._still_has_workers(unfinished)

    def _still_has_workers(self, unfinished: int) -> None:
        """Raise :class:`NoWorkers` once the cluster has had no worker (or the scheduler did not
        answer) for ``no_workers_timeout`` seconds."""
        try:
            n = len(self.client.nthreads())
        except Exception:     # the scheduler does not answer: no worker we can reach
            n = 0
        now = time.monotonic()
        if n:
            self._no_workers_since = None
            return
        if self._no_workers_since is None:
            self._no_workers_since = now
        if now - self._no_workers_since >= self.no_workers_timeout:
            raise NoWorkers(
                f"{self.where}: no worker left for {self.no_workers_timeout:g} s, "
                f"{unfinished} tasks unfinished (cancelled; the results that came back are kept): "
                f"start workers (`dask worker {self.scheduler or 'SCHEDULER'}`) and run again",
                unfinished)

    def _watch(self) -> None:
        """Follow the scheduler's worker events (once per executor)."""
        if not self._watching:
            self.client.subscribe_topic("all", self._on_event)
            self._watching = True

    def _on_event(self, event) -> None:
        """Keep a worker's arrival or loss; called in the client's event-loop thread."""
        _, msg = event
        if not isinstance(msg, dict) or msg.get("action") not in ("add-worker", "remove-worker"):
            return
        if msg["action"] == "remove-worker":   # decide now which results were not in yet
            msg = {**msg, "lost-results": set(msg.get("lost-computed-tasks", ())) - self._received}
        self._events.append(msg)

    def incidents(self) -> dict:
        """What the scheduler reported while tasks ran, as ``{"dask": {...}}``: workers lost
        (removed without being retired: they died or stopped answering) and workers that joined
        (on a local cluster, the nanny's replacements), tasks of ours that were on a lost
        worker and went to another (a sweep's task is one grid point; those given up are not
        counted), finished results lost with a worker before they reached us and computed again,
        tasks given up (``KilledWorker``), and the scheduler's ``allowed-failures`` (None for a
        remote scheduler unless a ``KilledWorker`` told it)."""
        removed = [e for e in self._events if e["action"] == "remove-worker"]
        retried, recomputed = set(), set()
        for e in removed:
            retried.update(set(e.get("processing-tasks", ())) & self._keys)
            recomputed.update(e["lost-results"] & self._keys)
        return {"dask": {
            "workers_lost": sum(not e.get("expected") for e in removed),
            "workers_joined": sum(e["action"] == "add-worker" for e in self._events),
            "tasks_retried": len(retried - self._given_up),
            "results_recomputed": len(recomputed),
            "tasks_given_up": len(self._given_up),
            "allowed_failures": self._allowed_failures,
        }}


def _worker_lost(exc) -> WorkerLost:
    """``KilledWorker`` in words (its own text names the task by its Dask key only)."""
    return WorkerLost(f"the worker process running it died {exc.allowed_failures + 1} times "
                      f"(last {exc.last_worker.address}) and Dask gave up (distributed.scheduler."
                      f"allowed-failures = {exc.allowed_failures}): the run itself may crash or "
                      f"exhaust its process")


def executor(workers: int | None, scheduler: str | None) -> Serial | Dask:
    """The executor of ``--workers`` / ``--scheduler`` (``workers=0``: serial; None: a local
    cluster of one worker process per core).

    Raises
    ------
    ValueError
        Both given, or a negative ``workers``.
    """
    if scheduler and workers is not None:
        raise ValueError("give either --workers or --scheduler, not both")
    if workers is not None and workers < 0:
        raise ValueError(f"--workers {workers}: expected 0 (serial) or more")
    if scheduler:
        return Dask(scheduler=scheduler)
    if workers == 0:
        return Serial()
    return Dask(workers=workers)

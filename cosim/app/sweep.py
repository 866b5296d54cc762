"""Parameter sweeps and the critical-delay search: one task, run serially or on a Dask cluster.

A sweep runs one scenario at every point of a grid (the product of ``NAME=VALUES`` axes) through
the FMUs and writes one row of metrics per point (:func:`run_point`, a pure task that never
raises: a refused parameter or a failed run becomes a row with ``status = "failed"`` and the
error text). The same task runs in three executors:

* serial, in this process (``workers=0``);
* an embedded local Dask cluster (``distributed.LocalCluster``, one thread per worker process,
  loopback only);
* an existing Dask cluster given by its scheduler address.

Shipping the FMUs to the workers. A worker may be on another machine, so no shared disk is
assumed: the client reads the five FMU files once and sends their bytes (about 4 MB) to every
worker with ``Client.scatter(..., broadcast=True)``; each task gets that one scattered bundle
and :func:`local_fmu_dir` writes it to a worker-local temporary folder named after the
:func:`fmus.build.source_hash` the FMUs were built from and a digest of the bytes, once per
worker machine (written to a scratch folder, then renamed into place, so concurrent worker
processes never see a half-written folder; later tasks of the process find it in a cache).
Sending the bytes rather than building the FMUs on each worker makes every worker run exactly
the FMUs the client built, and costs one transfer per worker instead of a build. Workers still
need this package installed (same version): the master and the wiring run there. The serial
executor passes the FMU folder itself.

Rows stream into ``DIR/sweep.csv`` as they finish (header first, each row appended and flushed),
so an interrupted sweep keeps every finished row; at the end (also after Ctrl-C) the file is
rewritten atomically in grid order. ``resume=True`` keeps the rows already in the file and runs
only the missing grid points (matched on the grid values; a finished point is never re-run,
failed ones included). ``DIR/summary.json`` says what ran where, and heat maps over the first two
axes (line plots for a one-axis grid) show the main metrics.

:func:`critical_delay` bisects, over whole numbers of samples, for the smallest one-way delay at
which a scenario diverges, for each placement of law (3) or for the wave-variable loop.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import itertools
import json
import math
import os
import shutil
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

from ..errors import ConfigurationError
from .options import parse_overrides, parse_value
from .progress import draw_bar
from ..files import atomic_write

__all__ = ["parse_grid", "parse_value", "grid_points", "point_key", "run_point", "fmu_bundle",
           "local_fmu_dir", "sweep", "read_rows", "draw_sweep", "SweepProgress", "critical_delay",
           "DelaySearch", "PLACEMENTS", "COLUMNS", "PLOTTED", "add_commands", "main"]

#: Columns of a sweep row after the grid values (``wall_time`` is the only one that varies
#: between two runs of the same point).
COLUMNS = ("status", "stable", "t_end", "settling_time_x", "overshoot_x", "peak_abs_y",
           "steady_state_x", "steady_state_y", "steady_state_phi", "min_channel_energy",
           "wall_time", "error")

#: Metrics drawn as heat maps (``min_channel_energy`` only for wave-variable scenarios).
PLOTTED = ("settling_time_x", "overshoot_x", "peak_abs_y", "steady_state_y", "min_channel_energy")

PLACEMENTS = ("law_on_c1", "cross", "law_on_c2")

_CSV = "sweep.csv"
_SUMMARY = "summary.json"


# -- grid -------------------------------------------------------------------------------------

def _clean(x: float) -> float:
    """``x`` without the last-digit noise of linspace (0.006000000000000001 -> 0.006)."""
    return float(f"{x:.12g}")


def parse_grid(spec: str) -> tuple[str, list]:
    """One grid axis from ``NAME=VALUES``.

    ``VALUES`` is a comma list (``b=5,10,20``; numbers or words such as placements) or an
    inclusive range ``start:stop:count`` (``T_d=0:0.02:11`` gives 0, 0.002, ..., 0.02). Values
    are passed to the scenario as given (a ``T_d`` that is no whole number of samples becomes a
    failed row, not an error here).

    Raises
    ------
    ValueError
        A malformed spec, naming it: no ``=``, an empty name or value, a range that is not
        ``start:stop:count`` with numbers and ``count >= 2`` (or 1 with ``start == stop``),
        or a value listed twice.
    """
    if "=" not in spec:
        raise ValueError(f"--grid {spec!r}: expected NAME=VALUES, e.g. b=5,10,20 or "
                         f"T_d=0:0.02:11")
    name, values = (s.strip() for s in spec.split("=", 1))
    if not name.isidentifier():
        raise ValueError(f"--grid {spec!r}: {name!r} is not a parameter name")
    if not values:
        raise ValueError(f"--grid {spec!r}: no values after '='")
    if ":" in values:
        parts = values.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ValueError(f"--grid {spec!r}: a range is start:stop:count with numbers "
                             f"start, stop and a whole count, e.g. T_d=0:0.02:11") from None
        if not (math.isfinite(start) and math.isfinite(stop)):
            raise ValueError(f"--grid {spec!r}: start and stop must be finite")
        if count < 1 or (count == 1 and start != stop):
            raise ValueError(f"--grid {spec!r}: count = {count}; expected at least 2 values "
                             f"from {start:g} to {stop:g} (or 1 with start = stop)")
        if count == 1:
            return name, [_clean(start)]
        out = [_clean(start + (stop - start) * i / (count - 1)) for i in range(count)]
    else:
        items = [s.strip() for s in values.split(",")]
        if any(not s for s in items):
            raise ValueError(f"--grid {spec!r}: an empty value in the list")
        out = [parse_value(s) for s in items]
    keys = [point_key_value(v) for v in out]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ValueError(f"--grid {spec!r}: value {dup} is listed twice")
    return name, out


def point_key_value(value) -> str:
    """How a grid value is compared (numbers by value: ``0``, ``0.0`` and ``0e0`` are one)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return repr(float(value))
    return str(value).strip()


def point_key(point: Mapping[str, Any], names: Sequence[str]) -> tuple[str, ...]:
    """The key of a grid point (CSV text or parsed values alike)."""
    return tuple(point_key_value(parse_value(v) if isinstance(v, str) else v)
                 for v in (point[n] for n in names))


def grid_points(axes: Sequence[tuple[str, Sequence]]) -> list[dict]:
    """Every point of the grid, the last axis varying fastest (the CSV's grid order)."""
    names = [n for n, _ in axes]
    return [dict(zip(names, combo)) for combo in itertools.product(*(v for _, v in axes))]


# -- FMUs on workers --------------------------------------------------------------------------

def fmu_bundle(paths: Mapping[str, str | os.PathLike]) -> dict:
    """The FMU files of ``paths`` (kind -> file) as bytes, to send to workers.

    A plain dict (``{"source_hash", "digest", "files": {file name: bytes}}``) so that it unpickles
    on any worker that has this package, without classes of the sending process.
    ``source_hash`` is the :func:`fmus.build.source_hash` the FMUs were built from (stored in
    them); ``digest`` hashes the bytes themselves.
    """
    from ...fmus.build import read_config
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


# -- the task ---------------------------------------------------------------------------------

def _number(x) -> float | None:
    return None if x is None else float(x)


def run_point(scenario: str, point: Mapping[str, Any], fmus, fixed: Mapping[str, Any] | None = None
              ) -> dict:
    """Run one grid point through the FMUs and return its row; never raises.

    Parameters
    ----------
    scenario : str
        Scenario name.
    point : mapping
        The grid values of this point (overriding ``fixed``).
    fmus : path-like or dict
        The FMU folder, or a :func:`fmu_bundle` (written to a worker-local folder first).
    fixed : mapping, optional
        Overrides common to every point (``--set``).

    Returns
    -------
    dict
        The grid values, then :data:`COLUMNS`: ``status`` ("complete", "unstable" or
        "failed"), ``stable``, ``t_end`` (s), ``settling_time_x`` (s, 2 % band; None if it did
        not settle), ``overshoot_x`` (m), ``peak_abs_y`` (m), final ``e_true`` as
        ``steady_state_x/y/phi`` (m, m, rad), ``min_channel_energy`` (J, wave runs only),
        ``wall_time`` (s) and ``error`` (the reason of a failure, else "").
        The same inputs give the same row, apart from ``wall_time``.
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = dict(point)
    row.update({c: None for c in COLUMNS})
    row["error"] = ""
    try:
        from .scenarios import build
        folder = local_fmu_dir(fmus) if isinstance(fmus, Mapping) else fmus
        built = build(scenario, {**(fixed or {}), **point}, backend="fmu", fmu_dir=folder)
        result = built.execution().run()
        row.update(status=result.status, stable=result.stable, t_end=float(result.t_end))
        if result.status == "failed":
            row["error"] = _one_line(result.message)
        if len(result):
            m = built.metrics(result)
            row.update(settling_time_x=_number(m["settling_time_x"]),
                       overshoot_x=_number(m["overshoot_x"]),
                       peak_abs_y=_number(m["peak_abs_y"]),
                       min_channel_energy=_number(m.get("min_channel_energy")))
            for a in ("x", "y", "phi"):
                row[f"steady_state_{a}"] = float(m["steady_state"][a])
    except Exception as exc:   # a refused parameter or a broken FMU is a result of this point
        row.update(status="failed", stable=False, error=_one_line(f"{type(exc).__name__}: {exc}"))
    row["wall_time"] = time.perf_counter() - t0
    return row


def _one_line(message: str) -> str:
    """A failure as one CSV-friendly line: its first line and, if it goes on (an FMU log with a
    traceback), its last, which names the exception raised inside the FMU."""
    lines = [x.strip() for x in str(message).splitlines() if x.strip()]
    if len(lines) <= 1:
        return lines[0] if lines else ""
    return f"{lines[0]} | {lines[-1]}"


def _failed_row(point: Mapping[str, Any], exc: BaseException) -> dict:
    """The row of a point whose task itself was lost (e.g. its worker died)."""
    row = dict(point)
    row.update({c: None for c in COLUMNS})
    row.update(status="failed", stable=False, error=f"{type(exc).__name__}: {exc}")
    return row


# -- executors --------------------------------------------------------------------------------

def _task():
    # by module name, so that workers unpickle it even when this file runs as __main__
    from importlib import import_module
    return import_module("wavecosim.cosim.app.sweep").run_point


class _Serial:
    """Runs the tasks one after the other in this process."""

    workers = 1

    def __init__(self):
        self.where = "serial (in this process)"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def share(self, paths: Mapping[str, Path]):
        return Path(next(iter(paths.values()))).parent

    def run(self, calls: Sequence[tuple[Any, tuple]]) -> Iterator[tuple[Any, dict]]:
        task = _task()
        for tag, args in calls:
            yield tag, task(*args)


class _Dask:
    """Runs the tasks on a Dask cluster: an embedded local one, or one at ``scheduler``."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 timeout: float = 30.0):
        self.n, self.scheduler, self.timeout = workers, scheduler, timeout
        self.cluster = self.client = None

    def __enter__(self):
        import logging

        from distributed import Client, LocalCluster
        try:
            if self.scheduler:
                self.client = Client(self.scheduler, timeout=self.timeout)
                try:
                    self.client.wait_for_workers(1, timeout=self.timeout)
                except TimeoutError:
                    raise ConfigurationError(
                        f"Dask scheduler {self.scheduler} has no workers after "
                        f"{self.timeout:g} s (start some with `dask worker {self.scheduler}`)"
                    ) from None
                self.workers = len(self.client.scheduler_info()["workers"])
                self.where = f"Dask scheduler {self.scheduler} ({self.workers} workers)"
            else:
                self.workers = self.n or os.cpu_count() or 1
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                            processes=True, host="127.0.0.1",
                                            dashboard_address=None,
                                            # no dashboard; its health server on any free port
                                            scheduler_kwargs={"dashboard_address":
                                                              "127.0.0.1:0"},
                                            silence_logs=logging.ERROR)
                self.client = Client(self.cluster)
                self.where = f"local Dask cluster ({self.workers} worker processes)"
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc):
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:   # closing after Ctrl-C: nothing left to save
                    pass
        return False

    def share(self, paths: Mapping[str, Path]):
        return self.client.scatter([fmu_bundle(paths)], broadcast=True, hash=False)[0]

    def run(self, calls: Sequence[tuple[Any, tuple]]) -> Iterator[tuple[Any, dict]]:
        from distributed import as_completed
        task = _task()
        futures = {self.client.submit(task, *args, pure=False): (tag, args) for tag, args in calls}
        try:
            for fut in as_completed(futures):
                tag, args = futures[fut]
                try:
                    row = fut.result()
                except Exception as exc:   # the task is lost, not failed: say so in its row
                    row = _failed_row(args[1], exc)
                yield tag, row
        finally:
            pending = [f for f in futures if not f.done()]
            if pending:
                self.client.cancel(pending)


def _executor(workers: int | None, scheduler: str | None):
    if scheduler and workers is not None:
        raise ValueError("give either --workers or --scheduler, not both")
    if workers is not None and workers < 0:
        raise ValueError(f"--workers {workers}: expected 0 (serial) or more")
    if scheduler:
        return _Dask(scheduler=scheduler)
    if workers == 0:
        return _Serial()
    return _Dask(workers=workers)


def _fmu_paths(params: Mapping[str, Any], fmu_dir) -> dict:
    """The FMU files a structure needs (built into ./build/fmus when ``fmu_dir`` is None)."""
    from ...fmus.build import ensure_fmus
    return ensure_fmus(fmu_dir, n_links=len(params["l"]), c2_joints=params["c2_joints"])


# -- progress ---------------------------------------------------------------------------------

class SweepProgress:
    """Runs done of the total, runs per second and the time left, on one refreshed line.

    Silent unless ``enabled`` (default: only when ``stream`` is a terminal).
    """

    def __init__(self, label: str, total: int, stream=None, enabled: bool | None = None,
                 width: int = 24):
        self.label, self.total, self.width = label, total, width
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.t0 = time.perf_counter()
        self.done = 0
        self.shown = False

    def update(self, done: int) -> None:
        self.done = done
        if not self.enabled:
            return
        elapsed = max(time.perf_counter() - self.t0, 1e-9)
        rate = done / elapsed
        left = f"{(self.total - done) / rate:.0f} s left" if rate > 0 else "-"
        draw_bar(self.stream, self.label, done, self.total,
                 f"{done}/{self.total} runs  {rate:.2f} runs/s  {left}", self.width)
        self.shown = True

    def finish(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


# -- CSV --------------------------------------------------------------------------------------

def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _line(row: Mapping[str, Any], header: Sequence[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_cell(row.get(c)) for c in header])
    return buf.getvalue()


def read_rows(path: str | os.PathLike, header: Sequence[str] | None = None) -> list[dict]:
    """The finished rows of a sweep CSV, as text; a last line cut short is left out.

    Raises ConfigurationError if ``header`` is given and the file's header differs.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]    # the row being written when interrupted
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        return []
    found = lines[0]
    if header is not None and list(found) != list(header):
        raise ConfigurationError(
            f"{path}: expected the columns {', '.join(header)} but found {', '.join(found)} "
            f"(another grid: use another --out)")
    return [dict(zip(found, r)) for r in lines[1:] if len(r) == len(found)]


def _write_all(path: Path, header: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    def write(f):
        f.write(_line({c: c for c in header}, header))
        for r in rows:
            f.write(_line(r, header))
    atomic_write(path, write)


# -- sweep ------------------------------------------------------------------------------------

def _check_axes(scenario, axes, fixed) -> None:
    from .scenarios import SCENARIO_PARAMETERS
    if not axes:
        raise ValueError("a sweep needs at least one --grid NAME=VALUES")
    names = [n for n, _ in axes]
    for n in names:
        if names.count(n) > 1:
            raise ValueError(f"--grid {n}: the axis is given twice")
        if n in (fixed or {}):
            raise ValueError(f"{n} is both a --grid axis and a --set value")
    SCENARIO_PARAMETERS.check_names(dict.fromkeys(names, None))


def sweep(scenario: str, axes: Sequence[tuple[str, Sequence]], out: str | os.PathLike, *,
          fixed: Mapping[str, Any] | None = None, workers: int | None = None,
          scheduler: str | None = None, resume: bool = False, fmu_dir=None,
          quiet: bool = False, plots: bool = True, stream=None,
          on_row: Callable[[dict], None] | None = None) -> dict:
    """Run ``scenario`` at every grid point; write ``out/sweep.csv``, ``summary.json``, plots.

    Parameters
    ----------
    scenario : str
        Scenario name or alias.
    axes : sequence of (name, values)
        The grid (see :func:`parse_grid`); the CSV lists the points in their product order.
    out : path-like
        Output folder.
    fixed : mapping, optional
        Overrides of every point (``--set``), validated before anything runs.
    workers, scheduler :
        ``workers=0``: serial; ``workers=N`` (default: number of cores): a local Dask cluster
        of N worker processes; ``scheduler="tcp://host:port"``: an existing cluster.
    resume : bool
        Keep the rows of an existing ``sweep.csv`` and run only the missing points. Without
        it an existing ``sweep.csv`` is refused, never overwritten.
    fmu_dir : path-like, optional
        Folder of the built FMUs (default: ``build/fmus``, built when missing or stale).
    on_row : callable, optional
        Called with each new row after it is written (tests use it to interrupt).

    Returns
    -------
    dict
        The summary also written to ``summary.json``. On Ctrl-C the finished rows are kept
        (the CSV is rewritten in grid order, the summary says ``"interrupted": true``) and the
        KeyboardInterrupt propagates.
    """
    from .scenarios import find_scenario, resolve_parameters
    t0 = time.perf_counter()
    scen = find_scenario(scenario)
    fixed = dict(fixed or {})
    axes = [(n, list(v)) for n, v in axes]
    _check_axes(scen, axes, fixed)
    params = resolve_parameters(scen, fixed)     # a bad --set is refused before anything runs
    executor = _executor(workers, scheduler)
    names = [n for n, _ in axes]
    header = [*names, *COLUMNS]
    points = grid_points(axes)
    order = {point_key(p, names): i for i, p in enumerate(points)}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, summary_path = out / _CSV, out / _SUMMARY

    rows: list[dict] = []
    if csv_path.exists():
        if not resume:
            raise ConfigurationError(f"{csv_path} exists: give --resume to continue it, or "
                                     f"another --out")
        if summary_path.exists():
            before = json.loads(summary_path.read_text(encoding="utf-8"))
            if before.get("scenario") != scen.name or before.get("fixed") != _jsonable(fixed):
                raise ConfigurationError(
                    f"{summary_path}: that sweep ran {before.get('scenario')} with --set "
                    f"{before.get('fixed')}, this one {scen.name} with {_jsonable(fixed)}; "
                    f"resume with the same settings or use another --out")
        rows = read_rows(csv_path, header)
    done = {point_key(r, names) for r in rows}
    todo = [p for p in points if point_key(p, names) not in done]
    skipped = len(points) - len(todo)

    fmu_paths = _fmu_paths(params, fmu_dir)
    summary = {"scenario": scen.name, "axes": [{"name": n, "values": v} for n, v in axes],
               "fixed": _jsonable(fixed), "stop": params["stop"], "points": len(points),
               "skipped": skipped, "run": 0, "fmus": str(Path(fmu_paths["plant"]).parent),
               "csv": str(csv_path), "interrupted": False, "state": "running",
               "date": time.strftime("%Y-%m-%d %H:%M:%S %Z")}
    _write_all(csv_path, header, rows)   # header first; drops a row cut short before
    if not todo:   # nothing to run: no cluster to start
        executor = _Serial()
        executor.where = "nothing left to run (every point already in sweep.csv)"
    summary["where"] = executor.where if isinstance(executor, _Serial) else "starting"
    atomic_write(summary_path, lambda f: json.dump(summary, f, indent=1))

    progress = SweepProgress(f"sweep {scen.name}", len(todo), stream,
                             enabled=False if quiet else None)
    interrupted = finished = False
    try:
        with executor, open(csv_path, "a", encoding="utf-8", newline="") as f:
            summary["where"], summary["workers"] = executor.where, executor.workers
            if todo:
                shared = executor.share(fmu_paths)
                calls = [(i, (scen.name, p, shared, fixed)) for i, p in enumerate(todo)]
                for _, row in executor.run(calls):
                    f.write(_line(row, header))
                    f.flush()
                    rows.append(row)
                    summary["run"] += 1
                    progress.update(summary["run"])
                    if on_row is not None:
                        on_row(row)
        finished = True
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        progress.finish()
        rows.sort(key=lambda r: order.get(point_key(r, names), len(order)))
        _write_all(csv_path, header, rows)
        summary.update(_counts(rows), interrupted=interrupted,
                       state="finished" if finished else
                       "interrupted" if interrupted else "aborted by an error",
                       wall_time=time.perf_counter() - t0)
        if plots and finished and rows:
            summary["plots"] = [str(p) for p in draw_sweep(rows, axes, out, scen.kind)]
        atomic_write(summary_path, lambda f: json.dump(summary, f, indent=1))
    return summary


def _counts(rows: Sequence[Mapping[str, Any]]) -> dict:
    status = [str(r.get("status")) for r in rows]
    return {"rows": len(rows), "stable": status.count("complete"),
            "unstable": status.count("unstable"), "failed": status.count("failed")}


def _jsonable(values: Mapping[str, Any]) -> dict:
    return json.loads(json.dumps(dict(values), default=str))


# -- plots ------------------------------------------------------------------------------------

def _float(text) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except (TypeError, ValueError):
        return math.nan


_LABELS = {"settling_time_x": "settling time of x (2 % band) [s]",
           "overshoot_x": "overshoot of x [m]",
           "peak_abs_y": "peak |e_true.y| [m]", "steady_state_y": "final e_true.y [m]",
           "min_channel_energy": "minimum channel energy [J]"}


def draw_sweep(rows: Sequence[Mapping[str, Any]], axes: Sequence[tuple[str, Sequence]],
               out: str | os.PathLike, kind: str = "wave") -> list[Path]:
    """One PNG per metric of :data:`PLOTTED`: a heat map over the first two axes (a line plot
    for one axis); unstable points hatched with 'x', failed ones with dots.

    With more than two axes the maps show the slice where the other axes take their first value.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    names = [n for n, _ in axes]
    first = {n: point_key_value(v[0]) for n, v in axes[2:]}
    index = {}
    for r in rows:
        key = point_key(r, names)
        if all(key[i] == first[n] for i, n in enumerate(names) if n in first):
            index[key[:2]] = r
    metrics = [m for m in PLOTTED if kind == "wave" or m != "min_channel_energy"]
    sliced = "" if len(axes) <= 2 else " (" + ", ".join(f"{n} = {axes[i][1][0]}" for i, n in
                                                       enumerate(names) if i >= 2) + ")"
    written = []
    xs = axes[0][1]
    for metric in metrics:
        fig = Figure(figsize=(6.4, 4.8), layout="constrained")
        ax = fig.add_subplot()
        if len(axes) == 1:
            cells = [index.get((point_key_value(x),)) for x in xs]
            pos = list(range(len(xs)))
            ax.plot(pos, [_float(c.get(metric)) if c else math.nan for c in cells], "o-",
                    color="k", label=metric)
            for i, c in enumerate(cells):
                status = c.get("status") if c else None
                if status in ("unstable", "failed"):
                    ax.axvline(i, color="r" if status == "unstable" else "0.5",
                               ls="--" if status == "unstable" else ":")
            ax.set_xticks(pos, [str(x) for x in xs])
            ax.set_xlabel(names[0])
            ax.set_ylabel(_LABELS[metric])
            ax.plot([], [], "r--", label="unstable")
            ax.plot([], [], color="0.5", ls=":", label="failed")
            ax.legend(loc="best", fontsize="small")
        else:
            import numpy as np
            ys = axes[1][1]
            grid = np.full((len(ys), len(xs)), np.nan)
            for i, x in enumerate(xs):
                for j, y in enumerate(ys):
                    c = index.get((point_key_value(x), point_key_value(y)))
                    if c is not None:
                        grid[j, i] = _float(c.get(metric))
                        status = c.get("status")
                        if status in ("unstable", "failed"):
                            ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, fill=False,
                                                   hatch="xx" if status == "unstable" else "..",
                                                   edgecolor="r" if status == "unstable"
                                                   else "0.4", lw=0))
            im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
            fig.colorbar(im, ax=ax, label=_LABELS[metric])
            if grid.size <= 64:
                for (j, i), v in np.ndenumerate(grid):
                    if math.isfinite(v):
                        ax.text(i, j, f"{v:.3g}", ha="center", va="center", fontsize=7,
                                bbox={"boxstyle": "round,pad=0.15", "fc": "w", "alpha": 0.7,
                                      "lw": 0})
            ax.set_xticks(range(len(xs)), [str(x) for x in xs])
            ax.set_yticks(range(len(ys)), [str(y) for y in ys])
            ax.set_xlabel(names[0])
            ax.set_ylabel(names[1])
            ax.legend(handles=[Patch(fill=False, hatch="xx", edgecolor="r", label="unstable"),
                               Patch(fill=False, hatch="..", edgecolor="0.4", label="failed")],
                      loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
                      fontsize="small")
        ax.set_title(f"{metric}{sliced}", fontsize="medium")
        path = Path(out) / (f"{'line' if len(axes) == 1 else 'heatmap'}_{metric}.png")
        fig.savefig(path, dpi=100)
        written.append(path)
    return written


# -- critical delay ---------------------------------------------------------------------------

@dataclass
class DelaySearch:
    """Outcome of the bisection for one placement (None: the wave-variable loop).

    ``outcome`` is "critical" (``critical`` = smallest unstable delay, ``stable_below`` = the
    largest stable one, one sample less), "stable" (stable at the upper bound, hence, assuming
    monotonicity, over the whole range), "lower" (diverges at the lower bound) or "failed"
    (a run neither completed nor diverged; ``error`` says why).
    """

    placement: str | None
    lo: float
    hi: float
    dt: float
    stop: float
    outcome: str = "running"
    critical: float | None = None
    stable_below: float | None = None
    runs: list = field(default_factory=list)   # [T_d, status] in the order run
    run_time: float = 0.0                      # s, wall time of its runs added up
    error: str = ""
    where: str = ""

    def describe(self) -> str:
        name = self.placement or "wave loop"
        n = len(self.runs)
        tail = f"({n} run{'s' if n != 1 else ''}, {self.run_time:.1f} s)"
        if self.outcome == "critical":
            return (f"{name}: diverges from T_d = {self.critical * 1e3:.1f} ms (stable at "
                    f"{self.stable_below * 1e3:.1f} ms) {tail}")
        if self.outcome == "stable":
            return (f"{name}: stable over the whole range {self.lo * 1e3:g}-{self.hi * 1e3:g} ms "
                    f"(stable at the upper bound; by monotonicity one run suffices) {tail}")
        if self.outcome == "lower":
            return f"{name}: diverges at the lower bound T_d = {self.lo * 1e3:g} ms {tail}"
        return f"{name}: search failed: {self.error} {tail}"


def _delay(n: int, dt: float) -> float:
    return _clean(n * dt)


def _bisect(n_lo: int, n_hi: int):
    """Generator of sample counts to try; send back True when the run diverged.

    Stability is assumed monotonic in the delay. Returns (outcome, n_unstable, n_stable).
    """
    if not (yield n_hi):
        return "stable", None, n_hi
    if n_lo == n_hi or (yield n_lo):
        return "lower", n_lo, None
    stable, unstable = n_lo, n_hi
    while unstable - stable > 1:
        mid = (stable + unstable) // 2
        if (yield mid):
            unstable = mid
        else:
            stable = mid
    return "critical", unstable, stable


def critical_delay(scenario: str, placements: Sequence[str] | None = PLACEMENTS,
                   between: tuple[float, float] = (0.0, 0.05), *,
                   fixed: Mapping[str, Any] | None = None, workers: int | None = 0,
                   scheduler: str | None = None, fmu_dir=None) -> list[DelaySearch]:
    """The smallest one-way delay ``T_d`` in ``between`` at which ``scenario`` diverges.

    Bisection over whole numbers of samples (resolution one sample, ``dt``), assuming that the
    run is stable below some delay and unstable from it on. "Diverges" means the run stopped as
    unstable (``|e_true.x|`` or ``|e_true.y|`` beyond ``diverge_limit``) before ``stop``: a
    longer ``stop`` can only find a smaller delay. For a reference scenario the search runs for
    each placement of law (3) (the searches run side by side on the executor); a wave-variable
    scenario has no placement (give ``placements=None``) and is searched on ``T_d`` alone. All
    other parameters (``b``, ``K``, ...) keep the scenario's values or ``fixed``.
    """
    from .scenarios import find_scenario, resolve_parameters
    scen = find_scenario(scenario)
    fixed = dict(fixed or {})
    lo, hi = map(float, between)
    if not (0.0 <= lo <= hi):
        raise ValueError(f"--between {lo:g}:{hi:g}: expected 0 <= lo <= hi (seconds)")
    if "T_d" in fixed:
        raise ValueError("T_d is what critical-delay searches: do not --set it")
    if scen.kind == "wave":
        if placements and list(placements) != list(PLACEMENTS):
            raise ValueError(f"{scen.name} is a wave-variable scenario: --placement applies to "
                             f"the reference law (3) only")
        placements = [None]
    else:
        placements = list(placements or PLACEMENTS)
        for p in placements:
            if p not in PLACEMENTS:
                raise ValueError(f"--placement {p!r}: expected one of {', '.join(PLACEMENTS)}")
        if "placement" in fixed:
            raise ValueError("give the placement with --placement, not --set")
    params = resolve_parameters(scen, fixed)
    dt = float(params["dt"])
    n_lo, n_hi = math.ceil(lo / dt - 1e-9), math.floor(hi / dt + 1e-9)
    if n_lo > n_hi:
        raise ValueError(f"--between {lo:g}:{hi:g} holds no whole number of samples of "
                         f"dt = {dt:g} s")
    executor = _executor(workers, scheduler)
    fmu_paths = _fmu_paths(params, fmu_dir)
    searches = [DelaySearch(p, _delay(n_lo, dt), _delay(n_hi, dt), dt, float(params["stop"]))
                for p in placements]
    gens = [_bisect(n_lo, n_hi) for _ in searches]
    asks = {i: g.send(None) for i, g in enumerate(gens)}
    with executor:
        shared = executor.share(fmu_paths)
        for s in searches:
            s.where = executor.where
        while asks:
            calls = []
            for i, n in asks.items():
                point = {"T_d": _delay(n, dt)}
                if searches[i].placement is not None:
                    point["placement"] = searches[i].placement
                calls.append((i, (scen.name, point, shared, fixed)))
            nxt = {}
            for i, row in executor.run(calls):
                s = searches[i]
                s.runs.append([row["T_d"], row["status"]])
                s.run_time += row["wall_time"] or 0.0
                try:
                    if row["status"] == "failed":
                        s.outcome, s.error = "failed", f"at T_d = {row['T_d']:g} s: {row['error']}"
                        continue
                    nxt[i] = gens[i].send(row["status"] == "unstable")
                except StopIteration as stop:
                    s.outcome, unstable, stable = stop.value
                    s.critical = None if unstable is None else _delay(unstable, dt)
                    s.stable_below = None if stable is None else _delay(stable, dt)
            asks = nxt
    return searches


def describe_searches(scenario: str, searches: Sequence[DelaySearch], fixed=None,
                      elapsed: float | None = None) -> str:
    """The report printed by ``critical-delay``."""
    s0 = searches[0]
    others = ", ".join(f"{k}={v}" for k, v in (fixed or {}).items()) or "none"
    lines = [f"{scenario}: smallest one-way delay T_d at which the run diverges, searched over "
             f"[{s0.lo * 1e3:g}, {s0.hi * 1e3:g}] ms by bisection in whole samples "
             f"(resolution 1 sample = dt = {s0.dt * 1e3:g} ms)",
             "  assumes stability is monotonic in T_d (stable below the critical delay, unstable "
             "from it on)",
             f"  diverges = stopped as unstable (|e_true.x| or |e_true.y| above diverge_limit) "
             f"before stop = {s0.stop:g} s; a longer stop can only lower the value found",
             f"  other parameters (b, K, B, M_v, ...) stay at the scenario's values; --set: "
             f"{others}"]
    lines += ["  " + s.describe() for s in searches]
    if elapsed is not None:
        lines.append(f"  ran {s0.where}, {elapsed:.1f} s in all")
    return "\n".join(lines)


# -- command line -----------------------------------------------------------------------------

_overrides = parse_overrides


def _between(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LO:HI in seconds, e.g. 0:0.05"
                                         ) from None
    return lo, hi


def _executor_options(p: argparse.ArgumentParser, default: str) -> None:
    group = p.add_mutually_exclusive_group()
    group.add_argument("--workers", type=int, metavar="N", default=None,
                       help=f"worker processes of an embedded local Dask cluster (default: "
                            f"{default}); 0 runs serially in this process")
    group.add_argument("--scheduler", metavar="ADDR", default=None,
                       help="run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786 (workers "
                            "need this package installed, not a shared disk)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a parameter at every point, e.g. --set stop=0.2")
    p.add_argument("--fmus", metavar="DIR", default=None,
                   help="folder of the built FMUs (default: build/fmus, built when missing or "
                        "out of date)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _cmd_sweep(args) -> int:
    axes = [parse_grid(g) for g in args.grid]
    summary = sweep(args.scenario, axes, args.out, fixed=_overrides(args.set),
                    workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                    fmu_dir=args.fmus, quiet=args.quiet)
    if not args.quiet:
        print(f"sweep {summary['scenario']}: {summary['rows']} of {summary['points']} points "
              f"({summary['run']} run now, {summary['skipped']} already done): "
              f"{summary['stable']} stable, {summary['unstable']} unstable, "
              f"{summary['failed']} failed; {summary['where']}, {summary['wall_time']:.1f} s; "
              f"wrote {summary['csv']}, {Path(args.out) / _SUMMARY} and "
              f"{len(summary.get('plots', []))} plots")
    return 0


def _cmd_critical_delay(args) -> int:
    from .scenarios import find_scenario
    scen = find_scenario(args.scenario)
    placements = args.placement or (None if scen.kind == "wave" else PLACEMENTS)
    fixed = _overrides(args.set)
    workers = args.workers
    if workers is None and args.scheduler is None:
        workers = min(os.cpu_count() or 1, 1 if scen.kind == "wave" else len(placements))
        workers = 0 if workers == 1 else workers    # one search at a time: no cluster needed
    t0 = time.perf_counter()
    searches = critical_delay(scen.name, placements, args.between, fixed=fixed,
                              workers=workers, scheduler=args.scheduler, fmu_dir=args.fmus)
    elapsed = time.perf_counter() - t0
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write(out / "critical_delay.json", lambda f: json.dump(
            {"scenario": scen.name, "fixed": _jsonable(fixed), "resolution": searches[0].dt,
             "monotonic_assumed": True, "wall_time": elapsed,
             "searches": [asdict(s) for s in searches]}, f, indent=1))
    if not args.quiet:
        print(describe_searches(scen.name, searches, fixed, elapsed))
    return 1 if any(s.outcome == "failed" for s in searches) else 0


def _wrap(text: str) -> str:
    import textwrap
    return textwrap.fill(text, 79)


def add_commands(subparsers) -> None:
    """Register the ``sweep`` and ``critical-delay`` sub-commands on an argparse subparsers."""
    raw = argparse.RawDescriptionHelpFormatter
    sw = subparsers.add_parser(
        "sweep", help="run a scenario over a parameter grid (serially or on Dask); CSV, plots",
        description=_wrap("Run one scenario at every point of a grid through the FMUs and write "
                    "DIR/sweep.csv (one row per point: grid values, status, stable, t_end, "
                    "settling time, overshoot, final errors, minimum channel energy, wall "
                    "time, error), DIR/summary.json and heat maps of the metrics over the "
                    "first two axes. Rows are written as they finish; Ctrl-C keeps them and "
                    "--resume runs only the missing points. A point the scenario refuses "
                    "(e.g. a T_d that is no whole number of samples) is a failed row."),
        epilog="examples:\n"
               "  wavecosim sweep fig13 --grid b=5,10,20 --grid T_d=0.002:0.02:10 --out sweep\n"
               "  wavecosim sweep fig8 --grid T_d=0:0.006:7 --set stop=0.3 --workers 0\n"
               "  wavecosim sweep fig13 --grid M_v=0.1,1 --scheduler tcp://127.0.0.1:8786",
        formatter_class=raw)
    sw.add_argument("scenario", help="scenario name or alias (see `wavecosim scenarios`)")
    sw.add_argument("--grid", action="append", required=True, metavar="NAME=VALUES",
                    help="a grid axis: a comma list (b=5,10,20) or start:stop:count, inclusive "
                         "(T_d=0:0.02:11); repeat for more axes")
    sw.add_argument("--out", default="sweep", metavar="DIR", help="output folder (default: sweep)")
    sw.add_argument("--resume", action="store_true",
                    help="keep the rows of an existing DIR/sweep.csv, run only missing points")
    _executor_options(sw, "number of cores")
    sw.set_defaults(func=_cmd_sweep)

    cd = subparsers.add_parser(
        "critical-delay", help="bisect for the smallest one-way delay at which a run diverges",
        description=_wrap("For each placement of law (3) (reference scenarios) or for the "
                    "wave-variable loop, find by bisection over whole numbers of samples "
                    "(resolution dt = 0.1 ms) the smallest one-way delay T_d in LO:HI at which "
                    "the run diverges before its stop time, assuming stability is monotonic in "
                    "T_d. Reports 'stable over the whole range' or 'diverges at the lower "
                    "bound' where that holds. Exit status 1 if a run failed."),
        epilog="examples:\n"
               "  wavecosim critical-delay fig8 --between 0:0.01\n"
               "  wavecosim critical-delay fig8 --placement law_on_c1 --set stop=1.5\n"
               "  wavecosim critical-delay fig13 --between 0.001:0.05",
        formatter_class=raw)
    cd.add_argument("scenario", help="scenario name or alias (see `wavecosim scenarios`)")
    cd.add_argument("--between", type=_between, default=(0.0, 0.05), metavar="LO:HI",
                    help="delay range in seconds (default: 0:0.05)")
    cd.add_argument("--placement", action="append", choices=PLACEMENTS,
                    help="placement of law (3) to search (repeatable; default: all three)")
    cd.add_argument("--out", default=None, metavar="DIR",
                    help="also write DIR/critical_delay.json")
    _executor_options(cd, "one per placement searched, at most the number of cores; serial "
                          "for a single search")
    cd.set_defaults(func=_cmd_critical_delay)


def main(argv=None) -> int:
    """``python -m wavecosim.cosim.app.sweep``: the ``sweep`` and ``critical-delay`` commands of ``wavecosim``."""
    from .cli import main as cli_main
    return cli_main(argv)


if __name__ == "__main__":
    raise SystemExit(main())

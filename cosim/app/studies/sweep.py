"""Parameter sweeps: one scenario at every point of a grid, one row of metrics per point.

A sweep runs one scenario at every point of a grid (the product of ``NAME=VALUES`` axes, see
:mod:`.grid`) through the FMUs and writes one row of metrics per point. :func:`run_point` is the
task: pure, and it never raises (a refused parameter or a failed run becomes a row with
``status = "failed"`` and the error text). It runs serially or on a Dask cluster
(:mod:`.executors`, which also ships the FMUs to the workers).

A grid whose values the scenario can never take as given (a delay that is no whole number of
samples) is refused before anything runs (:func:`.grid.check_axes`); a point refused for its
own reasons (a ``K_c`` too weak for q2bar, ...) is a failed row.

Rows stream into ``DIR/sweep.csv`` as they finish (header first, each row appended and flushed),
so an interrupted sweep keeps every finished row; at the end (also after Ctrl-C) the file is
rewritten atomically in grid order. ``resume=True`` keeps the rows already in the file and runs
only the missing grid points (matched on the grid values; a finished point is never re-run,
failed ones included). ``DIR/summary.json`` says what ran where, and heat maps over the first two
axes (line plots for a one-axis grid, :mod:`.maps`) show the main metrics.
"""

from __future__ import annotations

import csv
import io
import json
import os
import time
from importlib import import_module
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

from ...errors import ConfigurationError
from ...files import atomic_write
from ...fmu_library import keeping_loaded
from ...result import strict_json
from .executors import (Calls, Dask, NoWorkers, Serial, executor as make_executor, fmu_folder,
                        fmu_paths, run_tasks)
from .grid import check_axes, grid_points, point_key
from .maps import draw_sweep
from ..cli.progress import SweepProgress

__all__ = ["run_point", "run_points", "sweep", "read_rows", "jsonable", "COLUMNS",
           "CSV_NAME", "SUMMARY_NAME"]

#: Columns of a sweep row after the grid values (``wall_time`` is the only one that varies
#: between two runs of the same point).
COLUMNS = ("status", "stable", "verdict", "trend", "envelope_rate", "t_end", "settling_time_x",
           "overshoot_x", "peak_abs_y", "steady_state_x", "steady_state_y", "steady_state_phi",
           "min_channel_energy", "wall_time", "error")

CSV_NAME = "sweep.csv"
SUMMARY_NAME = "summary.json"

#: The default executor (neither ``workers`` nor ``scheduler`` given) first runs up to
#: PROBE_POINTS points in this process, or as many as take PROBE_SECONDS, then starts a local
#: Dask cluster for the rest only if that saves time: a cluster costs about DASK_COST_S to
#: start and stop (measured 2026-12-16 on 2 cores: importing distributed 0.45 s, the cluster
#: 0.6 s, its workers' first imports 0.2 s, closing it 0.3 s), and a point on one of its
#: workers takes about 1 / DASK_EFFICIENCY of its time here (the scheduler and this process
#: share the cores: 19.5 ms against 13 ms for a compiled Section VI point of 0.5 s).
PROBE_POINTS = 3
PROBE_SECONDS = 0.25
DASK_COST_S = 1.5
DASK_EFFICIENCY = 0.7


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
        The FMU folder, or a :func:`.executors.fmu_bundle` (written to a worker-local folder
        first).
    fixed : mapping, optional
        Overrides common to every point (``--set``).

    Returns
    -------
    dict
        The grid values, then :data:`COLUMNS`: ``status`` ("complete", "unstable" or
        "failed"), ``stable`` (``verdict == "converged"``), ``verdict`` ("converged",
        "not-converged", "diverged" or "failed", see `controllers.metrics.run_verdict`),
        for a run that did not converge its ``trend`` ("decaying", "growing", "sustained" or
        "drifting") and ``envelope_rate`` (1/s, the fitted rate of its error envelope), ``t_end`` (s); for converged runs only (else None) ``settling_time_x`` (s, 2 % band;
        None also if it did not settle), ``overshoot_x`` (m), ``peak_abs_y`` (m), final
        ``e_true`` as ``steady_state_x/y/phi`` (m, m, rad); ``min_channel_energy`` (J, wave
        runs only), ``wall_time`` (s) and ``error`` (the reason of a failure, else "").
        The same inputs give the same row, apart from ``wall_time``.
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = dict(point)
    row.update({c: None for c in COLUMNS})
    row["error"] = ""
    try:
        from ..system.scenarios import build
        folder = fmu_folder(fmus)
        built = build(scenario, {**(fixed or {}), **point}, backend="fmu", fmu_dir=folder)
        result = built.execution().run()
        m = built.metrics(result)
        evidence = m["evidence"] or {}
        row.update(status=result.status, stable=m["stable"], verdict=m["verdict"],
                   trend=evidence.get("trend"),
                   envelope_rate=_number(evidence.get("envelope_rate")),
                   t_end=float(result.t_end))
        if result.status == "failed":
            row["error"] = _one_line(result.message)
        row.update(settling_time_x=_number(m["settling_time_x"]),
                   overshoot_x=_number(m["overshoot_x"]),
                   peak_abs_y=_number(m["peak_abs_y"]),
                   min_channel_energy=_number(m.get("min_channel_energy")))
        for a in ("x", "y", "phi"):
            row[f"steady_state_{a}"] = _number((m["steady_state"] or {}).get(a))
    except Exception as exc:   # a refused parameter or a broken FMU is a result of this point
        row.update(status="failed", stable=False, verdict="failed",
                   error=_one_line(f"{type(exc).__name__}: {exc}"))
    row["wall_time"] = time.perf_counter() - t0
    return row


def _one_line(message: str) -> str:
    """A failure as one CSV-friendly line: its first line and, if it goes on (an FMU log with a
    traceback), its last, which names the exception raised inside the FMU."""
    lines = [x.strip() for x in str(message).splitlines() if x.strip()]
    if len(lines) <= 1:
        return lines[0] if lines else ""
    return f"{lines[0]} | {lines[-1]}"


def _lost_row(args: tuple, exc: BaseException) -> dict:
    """The row of a point whose task itself was lost (e.g. its worker died); ``args`` are the
    task's arguments, the point second."""
    row = dict(args[1])
    row.update({c: None for c in COLUMNS})
    where = ", ".join(f"{k}={v}" for k, v in args[1].items())
    row.update(status="failed", stable=False, verdict="failed",
               error=_one_line(f"{type(exc).__name__} at {where}: {exc}"))
    return row


def run_points(executor: Serial | Dask, calls: Calls) -> Iterator[tuple[Any, dict]]:
    """``(tag, row)`` of :func:`run_point` for each ``(tag, args)`` of ``calls``, as they finish.

    From one point to the next a process keeps its FMUs loaded (`cosim.fmu_library`: a fresh
    instance each run, without unpacking and loading again): this process while the
    iteration lasts (serial), a worker for its life.
    Workers get the task by reference and look it up by module name: ``__package__`` is this
    package's name also where the module was loaded under another (``python -m``).
    """
    module = import_module(f"{__package__}.sweep")
    return run_tasks(executor, module.run_point, calls, _lost_row)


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


def _write_summary(path: Path, summary: Mapping[str, Any]) -> None:
    atomic_write(path, lambda f: json.dump(strict_json(summary), f, indent=1, allow_nan=False))


# -- sweep ------------------------------------------------------------------------------------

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
        The grid (see :func:`.grid.parse_grid`); the CSV lists the points in their product
        order.
    out : path-like
        Output folder.
    fixed : mapping, optional
        Overrides of every point (``--set``), validated before anything runs.
    workers, scheduler :
        ``workers=0``: serial; ``workers=N``: a local Dask cluster of N worker processes;
        ``scheduler="tcp://host:port"``: an existing cluster. Neither (the default): the
        first points run in this process, the rest on a local cluster of one worker per core
        if that takes less time than here, its start-up included (see `PROBE_POINTS`;
        ``summary["executor_choice"]`` says what was measured and chosen).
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

    Raises
    ------
    ValueError
        Before anything runs: a bad grid (:func:`.grid.check_axes`, e.g. a ``T_d`` axis with
        values that are no whole number of samples), ``--set``, or executor options;
        :class:`ConfigurationError` for an existing ``sweep.csv`` without ``resume`` or one of
        another sweep.
    """
    t0 = time.perf_counter()
    scen, fixed, axes, params = _validated(scenario, axes, fixed)
    executor = make_executor(workers, scheduler)
    choose = workers is None and scheduler is None     # the default: see PROBE_POINTS
    names = [n for n, _ in axes]
    header = [*names, *COLUMNS]
    points = grid_points(axes)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, summary_path = out / CSV_NAME, out / SUMMARY_NAME
    rows = _previous_rows(csv_path, summary_path, header, resume, scen.name, fixed)
    done = {point_key(r, names) for r in rows}
    todo = [p for p in points if point_key(p, names) not in done]
    paths = fmu_paths(params, fmu_dir)
    summary = _new_summary(scen.name, axes, fixed, params["stop"], len(points),
                           len(points) - len(todo), paths, csv_path)
    _write_all(csv_path, header, rows)   # header first; drops a row cut short before
    if not todo:   # nothing to run: no cluster to start
        executor = Serial("nothing left to run (every point already in sweep.csv)")
    summary["where"] = executor.where if isinstance(executor, Serial) else "starting"
    _write_summary(summary_path, summary)

    progress = SweepProgress(f"sweep {scen.name}", len(todo), stream,
                             enabled=False if quiet else None)
    def took(row: dict) -> None:
        rows.append(row)
        summary["run"] += 1
        progress.update(summary["run"])
        if on_row is not None:
            on_row(row)

    state = "aborted by an error"
    try:
        # this process keeps its FMUs loaded from point to point until the sweep ends
        with keeping_loaded(), open(csv_path, "a", encoding="utf-8", newline="") as f:
            left = todo
            if choose and todo:
                executor = Serial()   # the first points run here; a cluster, if any, after
                summary["where"] = executor.where
                left, executor, summary["executor_choice"] = _probe(
                    scen.name, todo, paths, fixed, f, header, took)
            with executor:
                summary["where"], summary["workers"] = executor.where, executor.workers
                if left:
                    shared = executor.share(paths)
                    calls = [(i, (scen.name, p, shared, fixed)) for i, p in enumerate(left)]
                    for row in _stream(executor, calls, f, header):
                        took(row)
        state = "finished"
    except KeyboardInterrupt:
        state = "interrupted"
        raise
    except NoWorkers as exc:   # every worker gone: the rows in are kept, --resume runs the rest
        summary["error"] = str(exc)
        raise NoWorkers(f"{exc}; {csv_path} keeps the {len(rows)} rows finished, the same "
                        f"command with --resume runs the {len(points) - len(rows)} missing",
                        exc.unfinished) from None
    except Exception as exc:
        summary["error"] = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        progress.finish()
        summary.update(executor.incidents())   # a Dask sweep's lost workers; nothing if serial
        _finish(rows, points, names, header, csv_path, summary, state, time.perf_counter() - t0)
        if plots and state == "finished" and rows:
            summary["plots"] = [str(p) for p in draw_sweep(rows, axes, out, scen.kind)]
        _write_summary(summary_path, summary)
    return summary


def _probe(scenario: str, todo: list, paths: Mapping[str, Any], fixed, f, header,
           took: Callable[[dict], None]) -> tuple[list, Serial | Dask, dict]:
    """The default executor's choice: the first points run here (each row written and passed
    to ``took``), then the points left, the executor for them, and why (see PROBE_POINTS):
    this process if running them here takes no longer than a local cluster would, else a
    local cluster of one worker per core."""
    serial, times, began = Serial(), [], time.perf_counter()
    shared = serial.share(paths)
    stream = _stream(serial, [(i, (scenario, p, shared, fixed))
                              for i, p in enumerate(todo[:PROBE_POINTS])], f, header)
    try:
        for row in stream:
            took(row)
            times.append((row["wall_time"], row["status"] != "failed"))
            if time.perf_counter() - began >= PROBE_SECONDS:
                break
    finally:
        stream.close()
    left = todo[len(times):]
    cores = os.cpu_count() or 1
    # the last that ran (the first pays this process's first-run costs; a refused point's
    # millisecond says nothing of the others)
    point = next((t for t, ran in reversed(times) if ran), times[-1][0])
    here = len(left) * point
    there = DASK_COST_S + len(left) * point / (cores * DASK_EFFICIENCY)
    why = {"probe_points": len(times), "point_s": point, "left": len(left), "cores": cores,
           "estimate_here_s": here, "estimate_dask_s": there}
    if left and cores > 1 and there < here:
        return left, Dask(workers=cores), {**why, "chosen": "dask"}
    if not left:
        where = "serial (in this process): every point ran among the first"
    else:
        where = (f"serial (in this process): a point takes {point * 1e3:.3g} ms, the "
                 f"{len(left)} left about {here:.3g} s here, {there:.3g} s on a local Dask "
                 f"cluster of {cores} workers (its start and stop included); --workers N "
                 f"to use one")
    return left, Serial(where), {**why, "chosen": "serial"}


def _validated(scenario: str, axes: Sequence[tuple[str, Sequence]],
               fixed: Mapping[str, Any] | None):
    """``(scenario, fixed, axes, parameters)`` checked before anything runs: the axes (names,
    whole samples) and ``fixed`` (every ``--set``), resolved with the scenario's values."""
    from ..system.scenarios import SCENARIO_PARAMETERS, find_scenario, resolve_parameters
    scen = find_scenario(scenario)
    fixed = dict(fixed or {})
    axes = [(n, v if isinstance(v, list) else list(v)) for n, v in axes]
    check_axes(axes, fixed, SCENARIO_PARAMETERS,
               lambda overrides: resolve_parameters(scen, overrides))
    params = resolve_parameters(scen, fixed)     # a bad --set is refused before anything runs
    return scen, fixed, axes, params


def _new_summary(scenario: str, axes: Sequence[tuple[str, Sequence]], fixed: Mapping[str, Any],
                 stop: float, points: int, skipped: int, paths: Mapping[str, Any],
                 csv_path: Path) -> dict:
    """The summary of a sweep about to run (completed by :func:`_finish`)."""
    return {"scenario": scenario, "axes": [{"name": n, "values": v} for n, v in axes],
            "fixed": jsonable(fixed), "stop": stop, "points": points, "skipped": skipped,
            "run": 0, "fmus": str(Path(paths["plant"]).parent), "csv": str(csv_path),
            "interrupted": False, "state": "running",
            "date": time.strftime("%Y-%m-%d %H:%M:%S %Z")}


def _previous_rows(csv_path: Path, summary_path: Path, header: Sequence[str], resume: bool,
                   scenario: str, fixed: Mapping[str, Any]) -> list[dict]:
    """The rows of an earlier run of this sweep to keep (none if there is no ``sweep.csv``).

    Raises
    ------
    ConfigurationError
        ``sweep.csv`` exists but ``resume`` is false, or it holds another sweep (another
        scenario or ``--set`` in its summary, other columns).
    """
    if not csv_path.exists():
        return []
    if not resume:
        raise ConfigurationError(f"{csv_path} exists: give --resume to continue it, or "
                                 f"another --out")
    if summary_path.exists():
        before = json.loads(summary_path.read_text(encoding="utf-8"))
        if before.get("scenario") != scenario or before.get("fixed") != jsonable(fixed):
            raise ConfigurationError(
                f"{summary_path}: that sweep ran {before.get('scenario')} with --set "
                f"{before.get('fixed')}, this one {scenario} with {jsonable(fixed)}; "
                f"resume with the same settings or use another --out")
    return read_rows(csv_path, header)


def _stream(executor: Serial | Dask, calls: Calls, f, header: Sequence[str]) -> Iterator[dict]:
    """The rows of the calls as they finish, each appended to ``f`` and flushed first (so that
    a row is on disk before anything else can interrupt)."""
    for _, row in run_points(executor, calls):
        f.write(_line(row, header))
        f.flush()
        yield row


def _finish(rows: list[dict], points: Sequence[Mapping[str, Any]], names: Sequence[str],
            header: Sequence[str], csv_path: Path, summary: dict, state: str,
            wall_time: float) -> None:
    """Rewrite the CSV in grid order and complete the summary (also after Ctrl-C)."""
    order = {point_key(p, names): i for i, p in enumerate(points)}
    rows.sort(key=lambda r: order.get(point_key(r, names), len(order)))
    _write_all(csv_path, header, rows)
    summary.update(_counts(rows), interrupted=state == "interrupted", state=state,
                   wall_time=wall_time)


def _counts(rows: Sequence[Mapping[str, Any]]) -> dict:
    """How many rows of each verdict; ``stable`` counts the converged ones, ``unstable`` the
    diverged ones (a limit tripped), as the run statuses say."""
    verdict = [str(r.get("verdict")) for r in rows]
    return {"rows": len(rows), "stable": verdict.count("converged"),
            "converged": verdict.count("converged"),
            "not_converged": verdict.count("not-converged"),
            "diverged": verdict.count("diverged"), "unstable": verdict.count("diverged"),
            "failed": verdict.count("failed")}


def jsonable(values: Mapping[str, Any]) -> dict:
    """``values`` as JSON gives them back (tuples as lists, other objects as text)."""
    return json.loads(json.dumps(dict(values), default=str))

"""The stability atlas: for every point of a gain grid, the linearized stability over a range of
delays (SPEC section 10), the critical delay, and the growth rate and frequency of the dominant
mode at the scenario's own delay.

A point's scan (:func:`scan_intervals`) linearizes about the rest state at the target every
``every``-th whole number of samples of delay in the range (and its last), then refines every
change of verdict between two neighbouring samples by bisection to one sample: no monotonicity is
assumed, every interval where the loop converges is reported (a delay system can switch more than
once), to one sample at each of its ends, provided the verdict does not change twice between two
coarse samples (``every = 1`` looks at every sample). The counts are those of
:func:`.stability.unstable_mode_count` (growing modes by the argument principle), each Newton
started at the previous sample's rest state; the growth rate and frequency at the scenario's own
``T_d`` are those of :func:`.stability.scenario_linearization` (the spectrum, from its own
guess: the wave loop's rest states are a family along its neutral mode, and a rest found from
a scanned delay's would move the growth rate in its fourth or fifth digit). The wave loop's
delays are linearized on its components with short delay lines
(:func:`.stability.unstable_mode_count_path`, path "short lines"); the summary's ``paths``
counts the delays of the points run now by path.

An axis is ``NAME=VALUES`` as for a sweep (:func:`.grid.parse_grid`), of a parameter of the
scenario other than ``T_d`` (the delay is what is scanned); for a vector parameter (``Kd``,
``Dd``: x, y, phi) ``NAME*=VALUES`` scales the scenario's vector by each value and
``NAME[i]=VALUES`` sets its component ``i`` (from 0), the others as the scenario has them.

Rows stream into ``DIR/atlas.csv`` as points finish (flushed), and the file is rewritten
atomically in grid order at the end (also after Ctrl-C); ``resume=True`` keeps its rows and
scans only the points missing. ``DIR/atlas.json`` holds the summary and every point's
intervals; ``DIR/atlas_critical_delay.png`` and ``DIR/atlas_growth_rate.png`` the maps
(:func:`draw_atlas`). The points run on the sweep executors (:mod:`.executors`): by default the
first here, the rest on a local Dask cluster if that takes less time (as a sweep decides).
"""

from __future__ import annotations

import json
import math
import os
import re
import time
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from ....parameters import ParameterError
from ...errors import ConfigurationError, CosimError
from ...linearize import LinearizationError
from ...result import strict_json
from .grid import Linspace, clean, grid_points, parse_grid, point_key, sample_range
from .sweep import _line, _write_all, _write_summary   # the sweep's rows, the same format

__all__ = ["Axis", "parse_axis", "scan_intervals", "intervals", "atlas_point", "atlas",
           "read_atlas", "draw_atlas", "COLUMNS", "CSV_NAME", "SUMMARY_NAME", "COARSE_SAMPLES"]

#: Columns of an atlas row after the grid values. Delays in seconds; ``stable_over`` and
#: ``unstable_over`` are intervals ``first:last`` (both included) separated by ``;``.
COLUMNS = ("status", "critical_delay", "stable_over", "unstable_over", "changes", "own_delay",
           "own_verdict", "growth_rate", "frequency", "linearizations", "wall_time", "error")

CSV_NAME = "atlas.csv"
SUMMARY_NAME = "atlas.json"

#: The default ``every``: about this many coarse samples over the delay range (then each change
#: of verdict is bisected to one sample).
COARSE_SAMPLES = 11

#: The default executor runs the first point here and the rest on a local Dask cluster of one
#: worker per core when that takes less time, its start and stop included (the sweep's figures:
#: :data:`.sweep.DASK_COST_S`, :data:`.sweep.DASK_EFFICIENCY`).
PROBE_POINTS = 1

_ERRORS = (ParameterError, CosimError, LinearizationError, ValueError)


# -- axes -------------------------------------------------------------------------------------

_AXIS = re.compile(r"^([A-Za-z_]\w*)(\*|\[(\d+)\])?$")


@dataclass
class Axis:
    """One axis of an atlas: ``label`` as written (``b``, ``Kd*``, ``Kd[2]``), the parameter it
    sets, how (``"value"``, ``"scale"`` of the scenario's vector, ``"component"`` ``index``),
    and its values."""

    label: str
    parameter: str
    mode: str
    values: list
    index: int | None = None

    def override(self, value, base) -> Any:
        """The parameter's value at this axis value (``base``: the scenario's own)."""
        if self.mode == "scale":
            return tuple(clean(float(value) * float(x)) for x in base)
        if self.mode == "component":
            out = list(base)
            out[self.index] = value
            return tuple(out)
        return value


def parse_axis(spec: str) -> Axis:
    """One ``--grid`` of an atlas: ``NAME=VALUES``, ``NAME*=VALUES`` (a scale of the scenario's
    vector) or ``NAME[i]=VALUES`` (its component ``i``). Values as :func:`.grid.parse_grid`.

    Raises
    ------
    ValueError
        A malformed spec, naming it.
    """
    if "=" not in spec:
        raise ValueError(f"--grid {spec!r}: expected NAME=VALUES, e.g. b=5:50:20, Kd*=0.5:2:4 "
                         f"or Kd[2]=10:200:5")
    label, values = (s.strip() for s in spec.split("=", 1))
    m = _AXIS.match(label)
    if not m:
        raise ValueError(f"--grid {spec!r}: {label!r} is not NAME, NAME* or NAME[i]")
    name = m.group(1)
    try:
        _, parsed = parse_grid(f"{name}={values}")
    except ValueError as exc:
        raise ValueError(str(exc).replace(repr(f"{name}={values}"), repr(spec))) from None
    if m.group(2) is None:
        return Axis(label, name, "value", parsed)
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in parsed):
        raise ValueError(f"--grid {spec!r}: a scale or a component takes numbers")
    if m.group(2) == "*":
        return Axis(label, name, "scale", parsed)
    return Axis(label, name, "component", parsed, int(m.group(3)))


def _check_axes(scen, axes: Sequence[Axis], fixed: Mapping[str, Any]) -> dict:
    """Refuse an atlas grid before anything runs; return the scenario's parameters (with
    ``fixed``). Every point is resolved (about 30 us each): a value the scenario refuses is
    refused here, naming the axis and the value."""
    from ..system.scenarios import SCENARIO_PARAMETERS, resolve_parameters
    if not axes:
        raise ValueError("an atlas needs at least one --grid NAME=VALUES")
    params = [a.parameter for a in axes]
    SCENARIO_PARAMETERS.check_names(dict.fromkeys(params, None))
    for a in axes:
        if a.parameter == "T_d":
            raise ValueError(f"--grid {a.label}: the atlas scans the delay T_d itself "
                             f"(--between LO:HI); grid the gains")
        if params.count(a.parameter) > 1:
            raise ValueError(f"--grid {a.label}: {a.parameter} is set by two axes")
        if a.parameter in fixed:
            raise ValueError(f"{a.parameter} is both a --grid axis and a --set value")
    if "T_d" in fixed and not isinstance(fixed["T_d"], (int, float)):
        raise ValueError("--set T_d: expected a number (the delay the growth rate is given at)")
    base = resolve_parameters(scen, fixed)
    for a in axes:
        if a.mode == "value":
            continue
        own = base.get(a.parameter)
        if not isinstance(own, (list, tuple)):
            raise ValueError(f"--grid {a.label}: {a.parameter} = {own!r} is not a vector; "
                             f"grid it as {a.parameter}=VALUES")
        if a.mode == "component" and not 0 <= a.index < len(own):
            raise ValueError(f"--grid {a.label}: {a.parameter} has {len(own)} components "
                             f"(0 to {len(own) - 1})")
    for labels in grid_points([(a.label, a.values) for a in axes]):
        try:
            resolve_parameters(scen, {**fixed, **_overrides(axes, labels, base)})
        except ParameterError as exc:
            where = ", ".join(f"{k} = {v}" for k, v in labels.items())
            raise ParameterError(f"--grid at {where}: {exc}", parameter=exc.parameter,
                                 value=exc.value, owner="atlas") from None
    return base


def _overrides(axes: Sequence[Axis], labels: Mapping[str, Any], base: Mapping[str, Any]) -> dict:
    """The parameter overrides of the grid point ``labels`` (axis label -> value)."""
    return {a.parameter: a.override(labels[a.label], base.get(a.parameter)) for a in axes}


# -- one point --------------------------------------------------------------------------------

def _class(count) -> str:
    return "error" if count is None else ("stable" if count == 0 else "growing")


def scan_intervals(count: Callable[[int], int | None], n_lo: int, n_hi: int, every: int
                   ) -> dict[int, int | None]:
    """The growing-mode counts of a scan: at every ``every``-th sample count from ``n_lo`` (and
    ``n_hi``), then, between each two neighbouring samples whose verdicts differ (converges, a
    mode grows, not linearized), by bisection to one sample. ``count(n)`` is called in
    increasing order on the coarse pass. Returns ``{sample count: count or None}``."""
    if int(every) != every or every < 1:
        raise ValueError(f"every = {every}: expected a whole number of samples >= 1")
    seen: dict[int, int | None] = {}
    coarse = sorted(set(range(n_lo, n_hi + 1, int(every))) | {n_hi})
    for n in coarse:
        seen[n] = count(n)
    pending = list(zip(coarse, coarse[1:]))
    while pending:      # bisect each pair of samples whose verdicts differ, to one sample
        lo, hi = pending.pop()
        if hi - lo > 1 and _class(seen[lo]) != _class(seen[hi]):
            mid = (lo + hi) // 2
            seen[mid] = count(mid)
            pending += [(lo, mid), (mid, hi)]
    return dict(sorted(seen.items()))


def intervals(samples: Mapping[float, int | None], stable: bool = True
              ) -> list[tuple[float, float]]:
    """The intervals ``(first, last)`` of consecutive samples (in order of delay) where the loop
    converges (``stable=False``: where a mode grows)."""
    from .linear_scan import delay_intervals
    return delay_intervals(sorted(samples.items()), stable)


def atlas_point(scenario: str, overrides: Mapping[str, Any], labels: Mapping[str, Any],
                fixed: Mapping[str, Any], lo: float, hi: float, every: int) -> dict:
    """The atlas row of one grid point (a task of :func:`atlas`; never raises).

    Parameters
    ----------
    scenario : str
    overrides : mapping
        The point's parameter values (see :class:`Axis`).
    labels : mapping
        Its grid values, by axis label (the row's first columns).
    fixed : mapping
        The ``--set`` values of every point.
    lo, hi : float
        The delay range, s.
    every : int
        Samples between two coarse delays of the scan (:func:`scan_intervals`).

    Returns
    -------
    dict
        ``labels``, then :data:`COLUMNS`, plus ``"samples"`` (delay -> growing modes, None where
        not linearized; for the summary, not the CSV).
    """
    from ..system.scenarios import find_scenario, resolve_parameters
    from .stability import scenario_linearization, unstable_mode_count_path
    t0 = time.perf_counter()
    row: dict[str, Any] = dict(labels)
    row.update({c: None for c in COLUMNS})
    row.update(error="", samples={}, paths={})
    try:
        scen = find_scenario(scenario)
        point = {**fixed, **overrides}
        p = resolve_parameters(scen, point)
        dt, own = float(p["dt"]), float(p["T_d"])
        n_lo, n_hi = sample_range(lo, hi, dt)
        rests: dict[int, Any] = {}
        errors: dict[float, str] = {}

        def count(n: int):
            below = [k for k in rests if k < n]
            near = rests[max(below)] if below else (rests[min(rests)] if rests else None)
            try:
                c, rests[n], path = unstable_mode_count_path(
                    scen, {**point, "T_d": clean(n * dt)}, near=near)
                row["paths"][path] = row["paths"].get(path, 0) + 1
                return c
            except _ERRORS as exc:
                errors[clean(n * dt)] = f"{type(exc).__name__}: {exc}"
                return None

        seen = scan_intervals(count, n_lo, n_hi, every)
        samples = {clean(n * dt): c for n, c in seen.items()}
        stable, growing = intervals(samples), intervals(samples, stable=False)
        critical = next((d for d, c in samples.items() if c), None)
        classes = [_class(c) for c in samples.values()]
        row.update(samples=samples, critical_delay=critical, stable_over=_text(stable),
                   unstable_over=_text(growing),
                   changes=sum(a != b for a, b in zip(classes, classes[1:])),
                   own_delay=own, linearizations=len(samples) + 1)
        try:
            lin = scenario_linearization(scen, {**point, "T_d": own})
            row.update(own_verdict=lin.verdict, growth_rate=float(lin.growth_rate),
                       frequency=float(lin.frequency))
        except _ERRORS as exc:
            errors[own] = f"{type(exc).__name__}: {exc}"
            row["own_verdict"] = "failed"
        row["status"] = "complete" if not errors else "partial"
        if errors:
            d, e = next(iter(errors.items()))
            row["error"] = _one_line(f"{len(errors)} delays not linearized (first at "
                                     f"{d:g} s: {e})")
    except Exception as exc:     # a refused point or a broken model is a row of this point
        row.update(status="failed", error=_one_line(f"{type(exc).__name__}: {exc}"))
    row["wall_time"] = time.perf_counter() - t0
    return row


def _text(spans: Sequence[tuple[float, float]]) -> str:
    return ";".join(f"{a!r}:{b!r}" for a, b in spans)


def _spans(text: str) -> list[tuple[float, float]]:
    """The intervals of a ``stable_over`` cell."""
    return [tuple(float(x) for x in s.split(":")) for s in (text or "").split(";") if s]


def _one_line(message: str) -> str:
    lines = [x.strip() for x in str(message).splitlines() if x.strip()]
    return " | ".join(lines[:1] + lines[-1:]) if len(lines) > 1 else (lines[0] if lines else "")


def _lost(args: tuple, exc: BaseException) -> dict:
    """The row of a point whose task was lost (its worker died)."""
    row = dict(args[2])
    row.update({c: None for c in COLUMNS})
    row.update(status="failed", error=_one_line(f"{type(exc).__name__}: {exc}"), samples={},
               paths={})
    return row


# -- the atlas --------------------------------------------------------------------------------

def read_atlas(out: str | os.PathLike) -> tuple[list[dict], dict]:
    """The rows of ``out/atlas.csv`` (text) and the summary ``out/atlas.json``."""
    from .sweep import read_rows
    out = Path(out)
    summary = json.loads((out / SUMMARY_NAME).read_text(encoding="utf-8"))
    return read_rows(out / CSV_NAME), summary


def atlas(scenario: str, axes: Sequence[Axis | str], out: str | os.PathLike, *,
          between: tuple[float, float] = (0.0, 0.05), every: int | None = None,
          fixed: Mapping[str, Any] | None = None, workers: int | None = None,
          scheduler: str | None = None, resume: bool = False, quiet: bool = False,
          plots: bool = True, stream=None, on_row: Callable[[dict], None] | None = None) -> dict:
    """Scan ``scenario`` at every point of the grid ``axes``; write ``out/atlas.csv``,
    ``out/atlas.json`` and the maps.

    Parameters
    ----------
    axes : sequence of Axis or str
        The grid (``--grid`` specs or :func:`parse_axis` results); the CSV lists the points in
        their product order, the last axis varying fastest.
    between : (lo, hi)
        The delay range, s (whole samples of ``dt`` in it).
    every : int, optional
        Coarse step of each scan in samples (default: about :data:`COARSE_SAMPLES` samples over
        the range); each change of verdict is then bisected to one sample.
    fixed : mapping, optional
        Overrides of every point (``--set``); a ``T_d`` there is the delay at which the growth
        rate is given (default: the scenario's own).
    workers, scheduler :
        As for :func:`.sweep.sweep` (``workers=0`` serial; neither: the first point here, the
        rest on a local cluster if that pays).
    resume : bool
        Keep the rows of an existing ``atlas.csv`` of the same atlas; scan only the rest.
    on_row : callable, optional
        Called with each new row once written (tests use it to interrupt).

    Returns
    -------
    dict
        The summary also written to ``atlas.json``.

    Raises
    ------
    ValueError, ParameterError, ConfigurationError
        Before anything runs: a bad axis, range, ``--set`` or executor option; an existing
        ``atlas.csv`` without ``resume``, or of another atlas.
    """
    from ..cli.progress import SweepProgress
    from ..system.scenarios import find_scenario
    from .executors import Dask, Serial, executor as make_executor
    t0 = time.perf_counter()
    scen = find_scenario(scenario)
    fixed = dict(fixed or {})
    axes = [a if isinstance(a, Axis) else parse_axis(a) for a in axes]
    base = _check_axes(scen, axes, fixed)
    lo, hi = float(between[0]), float(between[1])
    n_lo, n_hi = sample_range(lo, hi, float(base["dt"]))
    if every is None:
        every = max(1, math.ceil((n_hi - n_lo) / (COARSE_SAMPLES - 1)))
    if int(every) != every or every < 1:
        raise ValueError(f"--every {every}: expected a whole number of samples >= 1")
    every = int(every)
    chosen = make_executor(workers, scheduler)      # bad executor options: before anything runs
    choose = workers is None and scheduler is None
    labels = [a.label for a in axes]
    header = [*labels, *COLUMNS]
    points = grid_points([(a.label, a.values) for a in axes])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, summary_path = out / CSV_NAME, out / SUMMARY_NAME
    settings = {"scenario": scen.name, "fixed": _jsonable(fixed), "between": [lo, hi],
                "every": every, "axes": [{"name": a.label, "parameter": a.parameter,
                                          "mode": a.mode, "index": a.index, "values": a.values}
                                         for a in axes]}
    rows, samples = _previous(csv_path, summary_path, header, resume, settings)
    done = {point_key(r, labels) for r in rows}
    todo = [p for p in points if point_key(p, labels) not in done]
    summary = {**settings, "dt": float(base["dt"]), "own_delay": float(base["T_d"]),
               "points": len(points), "skipped": len(points) - len(todo), "run": 0,
               "csv": str(csv_path), "state": "running", "interrupted": False,
               "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "samples": samples,
               "paths": {}}
    _write_all(csv_path, header, rows)
    _write_summary(summary_path, summary)
    progress = SweepProgress(f"atlas {scen.name}", len(todo), stream,
                             enabled=False if quiet else None)
    task = import_module(f"{__package__}.atlas").atlas_point

    def calls(part):
        return [(point_key(p, labels), (scen.name, _overrides(axes, p, base), p, fixed, lo, hi,
                                        every)) for p in part]

    def took(row: dict, f) -> None:
        samples[_key(row, labels)] = {repr(d): c for d, c in row.pop("samples").items()}
        for path, k in (row.pop("paths", None) or {}).items():
            summary["paths"][path] = summary["paths"].get(path, 0) + k
        f.write(_line(row, header))
        f.flush()
        rows.append(row)
        summary["run"] += 1
        progress.update(summary["run"])
        if on_row is not None:
            on_row(row)

    state = "aborted by an error"
    try:
        with open(csv_path, "a", encoding="utf-8", newline="") as f:
            left, executor = todo, chosen
            if not todo:
                executor = Serial("nothing left to run (every point already in atlas.csv)")
            elif choose:
                executor, left = Serial(), todo[PROBE_POINTS:]
                first = time.perf_counter()
                for _, row in executor.run(task, calls(todo[:PROBE_POINTS]), _lost):
                    took(row, f)
                executor, summary["executor_choice"] = _choice(
                    (time.perf_counter() - first) / PROBE_POINTS, len(left))
            with executor:
                summary["where"], summary["workers"] = executor.where, executor.workers
                for _, row in executor.run(task, calls(left), _lost):
                    took(row, f)
                if isinstance(executor, Dask):
                    summary.update(executor.incidents())
        state = "complete"
    except KeyboardInterrupt:
        state = "interrupted"
        raise
    finally:
        progress.finish()
        order = {point_key(p, labels): i for i, p in enumerate(points)}
        rows.sort(key=lambda r: order.get(point_key(r, labels), len(order)))
        _write_all(csv_path, header, rows)
        summary.update(_counts(rows), state=state, interrupted=state == "interrupted",
                       wall_time=time.perf_counter() - t0)
        if plots and state == "complete" and rows:
            summary["plots"] = [str(p) for p in draw_atlas(rows, summary, out)]
        _write_summary(summary_path, summary)
    return summary


def _choice(point_s: float, left: int):
    """The executor of the points left after the first ran here in ``point_s``, and why."""
    from .executors import Dask, Serial
    from .sweep import DASK_COST_S, DASK_EFFICIENCY
    cores = os.cpu_count() or 1
    here = left * point_s
    there = DASK_COST_S + left * point_s / (cores * DASK_EFFICIENCY)
    why = {"point_s": point_s, "left": left, "cores": cores, "estimate_here_s": here,
           "estimate_dask_s": there}
    if left and cores > 1 and there < here:
        return Dask(workers=cores), {**why, "chosen": "dask"}
    return Serial(f"serial (in this process): a point takes {point_s:.3g} s, the {left} left "
                  f"about {here:.3g} s here, {there:.3g} s on a local Dask cluster of {cores} "
                  f"workers"), {**why, "chosen": "serial"}


def _key(row: Mapping[str, Any], labels: Sequence[str]) -> str:
    return ",".join(f"{n}={v}" for n, v in zip(labels, point_key(row, labels)))


def _jsonable(values: Mapping[str, Any]) -> dict:
    return json.loads(json.dumps(dict(values), default=str))


def _previous(csv_path: Path, summary_path: Path, header: Sequence[str], resume: bool,
              settings: Mapping[str, Any]) -> tuple[list[dict], dict]:
    """The rows (and per-point samples) of an earlier run of this atlas to keep."""
    from .sweep import read_rows
    if not csv_path.exists():
        return [], {}
    if not resume:
        raise ConfigurationError(f"{csv_path} exists: give --resume to continue it, or "
                                 f"another --out")
    samples = {}
    if summary_path.exists():
        before = json.loads(summary_path.read_text(encoding="utf-8"))
        mine = strict_json(dict(settings))
        for k in ("scenario", "fixed", "between", "every"):
            if before.get(k) != mine[k]:
                raise ConfigurationError(
                    f"{summary_path}: that atlas has {k} = {before.get(k)}, this one "
                    f"{mine[k]}; resume with the same settings or use another --out")
        samples = before.get("samples") or {}
    return read_rows(csv_path, header), samples


def _counts(rows: Sequence[Mapping[str, Any]]) -> dict:
    def num(r, k):
        try:
            return float(r.get(k)) if r.get(k) not in (None, "") else None
        except (TypeError, ValueError):
            return None
    crit = [num(r, "critical_delay") for r in rows if r.get("status") != "failed"]
    changes = [int(float(r["changes"])) for r in rows if r.get("changes") not in (None, "")]
    return {"rows": len(rows), "failed": sum(r.get("status") == "failed" for r in rows),
            "stable_throughout": sum(c is None for c in crit),
            "critical_min": min((c for c in crit if c is not None), default=None),
            "critical_max": max((c for c in crit if c is not None), default=None),
            "several_intervals": sum(len(_spans(str(r.get("stable_over") or ""))) > 1
                                     for r in rows),
            "most_changes": max(changes, default=0),
            "own_diverges": sum(r.get("own_verdict") == "diverges" for r in rows)}


# -- maps -------------------------------------------------------------------------------------

def _label(axis: Mapping[str, Any]) -> str:
    """An axis label with its unit from the parameter catalogue."""
    from ..system.scenarios import SCENARIO_PARAMETERS
    try:
        p = SCENARIO_PARAMETERS[axis["parameter"]]
    except KeyError:
        return axis["name"]
    units = [u.strip() for u in (p.unit or "").split(",")]
    if axis["mode"] == "scale":
        return f"{axis['name']}: scale of {axis['parameter']} ({p.doc}) [1]"
    unit = units[axis["index"]] if axis["mode"] == "component" and axis["index"] < len(units) \
        else units[0]
    return f"{axis['name']} ({p.doc}) [{unit}]" if unit else f"{axis['name']} ({p.doc})"


def _logarithmic(values: Sequence[float]) -> bool:
    """An axis drawn on a log scale: positive values spanning at least a factor 20."""
    return len(values) > 2 and min(values) > 0 and max(values) >= 20 * min(values)


def _edges(values: Sequence[float]):
    """The cells' edges about the values (midpoints; in log space for a log axis)."""
    import numpy as np
    log = _logarithmic(values)
    v = np.log10(np.asarray(values, dtype=float)) if log else np.asarray(values, dtype=float)
    if len(v) == 1:
        e = np.array([v[0] - 0.5, v[0] + 0.5])
    else:
        mid = (v[1:] + v[:-1]) / 2
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return 10 ** e if log else e


def _own_value(axis: Mapping[str, Any], own: Mapping[str, Any]):
    """The scenario's own value on an axis (1 for a scale), or None."""
    if axis["mode"] == "scale":
        return 1.0
    v = own.get(axis["parameter"])
    if axis["mode"] == "component" and isinstance(v, (list, tuple)):
        v = v[axis["index"]]
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def draw_atlas(rows: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
               out: str | os.PathLike) -> list[Path]:
    """``out/atlas_critical_delay.png`` (the critical delay in colour, with contours; points
    that converge over the whole range hatched; the scenario's own delay a red contour) and
    ``out/atlas_growth_rate.png`` (the growth rate at the scenario's own delay, 0 contoured),
    over the first two axes (the others at their first value); a line plot for one axis."""
    import numpy as np
    from matplotlib.figure import Figure
    from ..system.scenarios import find_scenario, resolve_parameters

    axes = summary["axes"]
    labels = [a["name"] for a in axes]
    own_ms = summary["own_delay"] * 1e3
    lo_ms, hi_ms = (x * 1e3 for x in summary["between"])
    first = {a["name"]: point_key({a["name"]: a["values"][0]}, [a["name"]])[0]
             for a in axes[2:]}
    index = {}
    for r in rows:
        key = point_key(r, labels)
        if all(key[i] == first[n] for i, n in enumerate(labels) if n in first):
            index[key[:2]] = r
    try:
        own = resolve_parameters(find_scenario(summary["scenario"]), summary.get("fixed") or {})
    except Exception:
        own = {}

    def num(r, k):
        try:
            return float(r[k]) if r and r.get(k) not in (None, "") else math.nan
        except (TypeError, ValueError):
            return math.nan

    xs = [float(v) for v in axes[0]["values"]]
    ys = [float(v) for v in axes[1]["values"]] if len(axes) > 1 else [None]
    shape = (len(ys), len(xs))
    crit, growth = np.full(shape, np.nan), np.full(shape, np.nan)
    whole, failed, several = (np.zeros(shape, bool) for _ in range(3))
    for i, x in enumerate(axes[0]["values"]):
        for j, y in enumerate(axes[1]["values"] if len(axes) > 1 else [None]):
            key = point_key({labels[0]: x} | ({} if y is None else {labels[1]: y}),
                            labels[:2])
            r = index.get(key)
            if r is None or r.get("status") == "failed":
                failed[j, i] = r is not None
                continue
            c = num(r, "critical_delay")
            crit[j, i] = c * 1e3
            whole[j, i] = math.isnan(c) and bool(r.get("stable_over"))
            several[j, i] = len(_spans(str(r.get("stable_over") or ""))) > 1
            growth[j, i] = num(r, "growth_rate")
    sliced = "" if len(axes) <= 2 else " (" + ", ".join(
        f"{a['name']} = {a['values'][0]}" for a in axes[2:]) + ")"
    title = (f"{summary['scenario']}: linearized, delay {lo_ms:g}-{hi_ms:g} ms{sliced}")
    written = []
    for what in ("critical_delay", "growth_rate"):
        fig = Figure(figsize=(7.0, 5.2 if len(axes) > 1 else 3.6), layout="constrained")
        ax = fig.add_subplot()
        if len(axes) == 1:
            _line_atlas(ax, xs, crit, growth, whole, several, what, own_ms, hi_ms, rows, labels)
            ax.set_xlabel(_label(axes[0]))
        else:
            _map_atlas(fig, ax, xs, ys, crit, growth, whole, failed, several, what, own_ms,
                       hi_ms)
            ax.set_xlabel(_label(axes[0]))
            ax.set_ylabel(_label(axes[1]))
            ox, oy = _own_value(axes[0], own), _own_value(axes[1], own)
            if ox is not None and oy is not None and min(xs) <= ox <= max(xs) \
                    and min(ys) <= oy <= max(ys):
                ax.plot([ox], [oy], marker="*", ms=14, mfc="w", mec="k", ls="",
                        label=f"{summary['scenario']}'s own gains")
                ax.legend(loc="upper right", fontsize="small", framealpha=0.8)
        ax.set_title(f"{'critical delay' if what == 'critical_delay' else 'growth rate at '}"
                     f"{'' if what == 'critical_delay' else f'T_d = {own_ms:g} ms'}\n{title}",
                     fontsize="medium")
        path = Path(out) / f"atlas_{what}.png"
        fig.savefig(path, dpi=90)
        written.append(path)
    return written


def _map_atlas(fig, ax, xs, ys, crit, growth, whole, failed, several, what, own_ms, hi_ms):
    import numpy as np
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Patch
    ex, ey = _edges(xs), _edges(ys)
    X, Y = np.meshgrid(xs, ys)
    if _logarithmic(xs):
        ax.set_xscale("log")
    if _logarithmic(ys):
        ax.set_yscale("log")
    handles = []
    if what == "critical_delay":
        mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(crit), cmap="viridis_r",
                             vmin=0.0, vmax=hi_ms, shading="flat")
        fig.colorbar(mesh, ax=ax, label="critical delay: first growing mode [ms]")
        finite = np.isfinite(crit)
        if finite.sum() >= 4 and len(xs) > 1 and len(ys) > 1 and np.ptp(crit[finite]) > 0:
            filled = np.where(finite, crit, hi_ms * 1.05)   # stable throughout: beyond the range
            levels = [v for v in np.linspace(0, hi_ms, 6)[1:-1] if v != own_ms]
            cs = ax.contour(X, Y, filled, levels=levels, colors="k", linewidths=0.7)
            ax.clabel(cs, fmt=lambda v: f"{v:g} ms", fontsize=7)
            if np.nanmin(crit) < own_ms < hi_ms * 1.05:
                ax.contour(X, Y, filled, levels=[own_ms], colors="r", linewidths=2.0)
                handles.append(Patch(facecolor="none", edgecolor="r", lw=2,
                                     label=f"critical delay = the scenario's {own_ms:g} ms"))
        if whole.any():     # white, hatched green: no colour of the scale
            from matplotlib.colors import ListedColormap
            ax.pcolormesh(ex, ey, np.ma.masked_where(~whole, np.ones_like(crit)),
                          cmap=ListedColormap(["#ffffff"]), shading="flat")
            _hatch(ax, ex, ey, whole, "//", colour=_WHOLE)
            handles.append(Patch(facecolor="w", hatch="//", edgecolor=_WHOLE, lw=0.5,
                                 label=f"converges up to {hi_ms:g} ms"))
        # the scenario's delay: below it the point's own loop has a growing mode
        own_bad = np.isfinite(crit) & (crit <= own_ms)
        if own_bad.any():
            handles.append(Patch(facecolor="none", edgecolor="none",
                                 label=f"{int(own_bad.sum())} points grow at {own_ms:g} ms"))
    else:
        g = np.ma.masked_invalid(growth)
        finite = growth[np.isfinite(growth)]
        lo_g, hi_g = (float(finite.min()), float(finite.max())) if finite.size else (-1, 1)
        if lo_g < 0 < hi_g:
            norm = TwoSlopeNorm(vcenter=0.0, vmin=lo_g, vmax=hi_g)
            cmap = "RdBu_r"
        else:
            norm, cmap = None, ("Blues_r" if hi_g <= 0 else "Reds")
        mesh = ax.pcolormesh(ex, ey, g, cmap=cmap, norm=norm, shading="flat")
        fig.colorbar(mesh, ax=ax, label=f"growth rate at T_d = {own_ms:g} ms [1/s] "
                                        f"(< 0 converges)")
        if lo_g < 0 < hi_g and len(xs) > 1 and len(ys) > 1:
            ax.contour(X, Y, growth, levels=[0.0], colors="k", linewidths=2.0)
            handles.append(Patch(facecolor="none", edgecolor="k", lw=2,
                                 label="growth rate 0: the boundary at the scenario's delay"))
    if failed.any():
        _hatch(ax, ex, ey, failed, "..")
        handles.append(Patch(facecolor="#8c8c8c", hatch="..", label="not linearized"))
    if several.any():
        jj, ii = np.nonzero(several)
        ax.plot(np.asarray(xs)[ii], np.asarray(ys)[jj], "wo", ms=4, mec="k", ls="")
        handles.append(Patch(facecolor="w", edgecolor="k",
                             label="several intervals of convergence"))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=min(3, len(handles)),
                   fontsize="small")


#: The hatch of the points that converge over the whole range.
_WHOLE = "#2ca02c"


def _hatch(ax, ex, ey, mask, hatch, colour="k"):
    from matplotlib.patches import Rectangle
    for j, i in zip(*mask.nonzero()):
        ax.add_patch(Rectangle((ex[i], ey[j]), ex[i + 1] - ex[i], ey[j + 1] - ey[j],
                               fill=False, hatch=hatch, edgecolor=colour, lw=0, alpha=0.8))


def _line_atlas(ax, xs, crit, growth, whole, several, what, own_ms, hi_ms, rows, labels):
    """One axis: the stable intervals of each point as bars over the delay, the critical delay
    as a line, the scenario's delay as a red line; or the growth rate at it."""
    import numpy as np
    if what == "growth_rate":
        ax.plot(xs, growth[0], "o-", color="k")
        ax.axhline(0.0, color="r", lw=1)
        ax.set_ylabel(f"growth rate at T_d = {own_ms:g} ms [1/s]")
        return
    by = {point_key(r, labels[:1]): r for r in rows}
    width = (min(np.diff(xs)) if len(xs) > 1 else 1.0) * 0.6
    for x in xs:
        r = by.get(point_key({labels[0]: x}, labels[:1]))
        for a, b in _spans(str((r or {}).get("stable_over") or "")):
            ax.bar(x, (b - a) * 1e3, bottom=a * 1e3, width=width, color="#a1d99b",
                   edgecolor="k", lw=0.5)
    ax.plot(xs, np.where(np.isfinite(crit[0]), crit[0], np.nan), "o-", color="k",
            label="critical delay")
    ax.axhline(own_ms, color="r", lw=1.5, label=f"the scenario's T_d = {own_ms:g} ms")
    ax.set_ylim(0, hi_ms * 1.05)
    ax.set_ylabel("delay [ms] (green: converges)")
    ax.legend(loc="upper right", fontsize="small")

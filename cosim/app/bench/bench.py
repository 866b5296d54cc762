"""Side-by-side benchmark: this master (FMUs and in-process), libcosim, fmpy.ssp and a bare loop
of raw FMI calls, on the same FMUs and the Section VI scenario; each FMU engine twice, on the
Python FMUs and on the compiled ones (``-compiled``: `fmus.cbuild`, no Python at run time);
and the floor of the compiled FMUs, ``c-floor-compiled``: the plain C master c_cosim.c making
the same FMI calls with the same delay lines and nothing else (`bench_floor`); and the spatial
section (`bench_spatial`): the mobile manipulator's Section VI on each flavour's FMUs and the
MuJoCo calls its steps need, alone. Then the sweep of
issue 18's target, the README's ``wavecosim sweep`` command (:data:`SWEEP_GRID`), once on each
flavour of FMUs.

Every (engine, repetition) runs in a fresh subprocess, interleaved, so that each gets its own
peak resident memory and none warms another's caches; the time measured is set-up, run and
tear-down of the simulation, not the interpreter start or the imports. Results are checked to
agree (within the stated tolerance of each engine's stepping scheme) before any time is printed.
The sweeps run the same way (one ``wavecosim sweep`` subprocess each, the two flavours
interleaved); the time the target uses is the sweep's own (``wall_time`` of its summary.json:
cluster start-up, the points, cluster close), and both flavours' rows must agree point by point
(:func:`.bench_sweep.sweep_agreement`) before it is reported.

Run: ``python benchmarks/compare.py`` or ``wavecosim bench`` (``--help`` for the options).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import bench_cli, bench_spatial
from .bench_sweep import SWEEP_FLAVOURS, SWEEP_GRID, SWEEP_SPEEDUP, SWEEP_STOP, sweep_label
from .bench_sweep import sweeps as time_sweeps
from . import bench_atlas
from . import bench_linear
from ..cli.options import add_bench_options

__all__ = ["ENGINES", "TARGETS", "main", "run_benchmark"]

SCENARIO = "wave-no-virtual-inertia"
ENGINES = ("ours-fmu", "ours-inprocess", "libcosim", "fmpy.ssp", "raw-fmi", "ours-compiled",
           "libcosim-compiled", "fmpy.ssp-compiled", "raw-fmi-compiled", "c-floor-compiled")
#: Agreement with ours-fmu required before timing is reported: (q_v [rad], e_x [m]).
#: libcosim and fmpy.ssp step in parallel (Jacobi): one extra step on the local loops, and
#: fmpy.ssp starts its inputs at 0.0 (see tests/cosim/test_ssp.py, which proves both exactly).
TOLERANCE = {"ours-inprocess": (1e-10, 1e-10), "libcosim": (1e-4, 1e-4),
             "fmpy.ssp": (5e-3, 5e-3), "ours-compiled": (1e-10, 1e-10),
             "libcosim-compiled": (1e-4, 1e-4), "fmpy.ssp-compiled": (5e-3, 5e-3)}
TARGETS = (
    ("ours-fmu at least 3x faster than libcosim", "libcosim", 3.0),
    ("ours-fmu at least 1.5x faster than fmpy.ssp", "fmpy.ssp", 1.5),
)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# -- one engine, in a worker process ---------------------------------------------------------

def _worker(engine: str, stop: float, fmu_dir: str, ssp: str, out: str) -> None:
    """One run of an engine; a "-compiled" one is the same engine on the compiled FMUs (the
    caller passes their folder and package)."""
    warnings.simplefilter("ignore")
    n = int(round(stop / 1e-4))
    scenario = SCENARIO
    if engine in ("spatial-compiled", "spatial-python"):     # the spatial section's runs
        scenario, engine = bench_spatial.SCENARIO, "ours-fmu"
        from ....plant import spatial as _spatial  # noqa: F401  (imported before the clock)
    engine = {"ours-compiled": "ours-fmu"}.get(engine, engine.removesuffix("-compiled"))
    loop_s, loop = math.nan, ""
    if engine == "spatial-mujoco":
        wall, last = bench_spatial.floor(stop, fmu_dir)
        loop_s, qv, x = wall, last, last
    elif engine in ("ours-fmu", "ours-inprocess"):
        # imported before the clock, as the other engines' are (fmpy.ssp's imports lxml too)
        import fmpy.fmi2  # noqa: F401
        import fmpy.model_description  # noqa: F401
        import lxml.etree  # noqa: F401

        from ....fmus import build as _fmus_build  # noqa: F401
        from ... import fmu as _fmu  # noqa: F401
        from ..system.scenarios import build
        backend = "fmu" if engine == "ours-fmu" else "inprocess"
        t0 = time.perf_counter()
        execution = build(scenario, {"stop": stop}, backend=backend, fmu_dir=fmu_dir).execution()
        execution.prepare()
        t1 = time.perf_counter()
        execution.advance(execution.n_steps)
        loop_s = time.perf_counter() - t1       # the steps alone (set-up and tear-down not)
        res = execution.finish()
        wall = time.perf_counter() - t0
        loop = execution.loop_used
        qv, x = res.column("qv[1]"), res.column("e_true.x")
        x = x[0] - x          # displacement of the tip in x, from its start
        assert res.status == "complete", res.message
    elif engine == "libcosim":
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        log_output_level(CosimLogLevel.WARNING)
        t0 = time.perf_counter()
        ex = CosimExecution.from_ssp_file(ssp)
        obs = CosimObserver.create_time_series(buffer_size=n + 10)
        ex.add_observer(obs)
        refs = {}
        for info in ex.slave_infos():       # record every output, as the others do
            for v in ex.slave_variables(info.index):
                if v.causality == 2 or getattr(v.causality, "value", None) == 2:   # output
                    obs.start_time_series(info.index, v.reference, CosimVariableType.REAL)
                    refs[(info.name.decode(), v.name.decode())] = (info.index, v.reference)
        assert ex.simulate_until(int(round(stop * 1e9)))
        wall = time.perf_counter() - t0
        c1, ref = refs[("c1", "qv[1]")]
        qv = np.array(obs.time_series_real_samples(c1, ref, from_step=0, sample_count=n + 5)[2])[1:]
        p, ref = refs[("plant", "x")]
        xs = np.array(obs.time_series_real_samples(p, ref, from_step=0, sample_count=n + 5)[2])
        x = xs - xs[0]
    elif engine == "fmpy.ssp":
        from fmpy.ssp.simulation import simulate_ssp
        t0 = time.perf_counter()
        res = simulate_ssp(ssp, stop_time=stop, step_size=1e-4, parameter_set=_fmpy_parameters(ssp))
        wall = time.perf_counter() - t0
        qv = res["c1.qv[1]"]
        x = np.concatenate([[0.0], res["plant.x"] - res["plant.x"][0]])   # row i is t_i+1
    elif engine == "raw-fmi":
        from .bench_raw import raw_loop
        wall, qv, x = raw_loop(stop, fmu_dir)
    elif engine == "c-floor":
        from .bench_floor import c_floor
        from ..system.scenarios import build
        wall, loop_s = c_floor(build(SCENARIO, {"stop": stop}, backend="fmu", fmu_dir=fmu_dir))
        qv = x = np.empty(0)     # prints nothing; tests/compiled/test_compiled_host.py: exact
    else:
        raise SystemExit(f"unknown engine {engine!r}")
    m = min(len(qv), len(x), n - 1)
    np.savez(out, qv=np.asarray(qv[:m]), x=np.asarray(x[:m]), wall=wall, rss=_peak_rss_mb(),
             loop=loop, loop_s=loop_s)


def _fmpy_parameters(ssp: str):
    """The package's inline parameter bindings as an fmpy ParameterSet (fmpy.ssp does not apply
    them itself and cannot set String parameters: 'design' keeps its default)."""
    import xml.etree.ElementTree as ET
    import zipfile

    from fmpy.ssp.ssd import Parameter, ParameterSet

    from ...ssp import NS
    root = ET.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    pset = ParameterSet(name="bindings")
    for comp in root.iter(f"{{{NS['ssd']}}}Component"):
        for par in comp.iter(f"{{{NS['ssv']}}}Parameter"):
            for kind in ("Real", "Integer"):
                el = par.find(f"ssv:{kind}", NS)
                if el is not None:
                    p = Parameter(name=f"{comp.get('name')}.{par.get('name')}")
                    p.type, p.value = kind, el.get("value")
                    pset.parameters.append(p)
    return pset


# -- the benchmark ---------------------------------------------------------------------------

def engines_of(flavour: str | None) -> tuple[str, ...]:
    """The engines a bench runs: every one (``flavour`` None), or those on one flavour's FMUs
    (and the in-process run, the same for both)."""
    if flavour is None:
        return ENGINES
    return tuple(e for e in ENGINES
                 if e == "ours-inprocess" or e.endswith("-compiled") == (flavour == "compiled"))


def run_benchmark(*, stop: float = 2.0, repeat: int = 3, fmu_dir: str | None = None,
                  out: str | None = None, long_run: bool = True, quiet: bool = False,
                  sweep: bool = True, sweep_grid: tuple[Sequence[str], float] | None = None,
                  flavour: str | None = None, spatial: bool = True, atlas: bool = True,
                  linear: bool = True, cli: bool = True) -> dict:
    """Run every engine ``repeat`` times (interleaved, one subprocess each); check agreement;
    return (and optionally write as JSON) the timings, ratios, real-time factors and memory.

    ``sweep``: also time the 100-point sweep on both flavours of FMUs
    (:func:`.bench_sweep.sweeps`, ``repeat`` times each, interleaved); ``sweep_grid``:
    ``(grid strings, stop)`` in place of :data:`SWEEP_GRID` and :data:`SWEEP_STOP` (tests run a
    smaller one). ``flavour``: only the engines on that flavour's FMUs (:func:`engines_of`),
    their ratios to ours on those FMUs and the targets among them; the sweep and the long run,
    which compare or use both flavours, are left out. ``spatial``: also the spatial section
    (`bench_spatial`: the mobile manipulator's Section VI on that flavour's FMUs, or both, and
    with the compiled ones the MuJoCo calls alone), ``repeat`` times each, interleaved.
    ``linear``: also the linearized scan of ``critical-delay fig8`` (`bench_linear`), when the
    compiled run (its yardstick) is among the engines. ``cli``: also the command line's section
    (`bench_cli`: a run's phases on the compiled FMUs; with the long run, reproduce in
    yardstick runs).
    """
    from ....fmus.build import build_fmus

    from ..system.ssp_export import export_ssp

    def compiled(engine):
        return engine.endswith("-compiled")
    engines = engines_of(flavour)
    if flavour is not None:
        sweep = long_run = False        # they compare, or use, both flavours
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, file=sys.stderr))
    with tempfile.TemporaryDirectory(prefix="wavecosim_bench_") as tmp:
        tmp = Path(tmp)
        fmu_dir = fmu_dir or str(tmp / "fmus")
        ssp = native_dir = native_ssp = ""
        if flavour != "compiled":
            if not (Path(fmu_dir) / "c1.fmu").exists():
                build_fmus(fmu_dir)
            ssp = str(export_ssp(SCENARIO, {"stop": stop}, tmp / "system.ssp",
                                 scheme="jacobi", fmu_dir=fmu_dir))
        if flavour != "python":
            native_dir = str(tmp / "compiled")
            build_fmus(native_dir, flavour="compiled")
            native_ssp = str(export_ssp(SCENARIO, {"stop": stop}, tmp / "compiled.ssp",
                                        scheme="jacobi", fmu_dir=native_dir))
        spatial_engines = bench_spatial.engines_of(flavour) if spatial else ()
        spatial_dirs = bench_spatial.prepare(tmp / "spatial", spatial_engines, say)
        runs: dict[str, list] = {e: [] for e in engines}
        loops: dict[str, str] = {}
        steps_s: dict[str, list] = {e: [] for e in engines}     # the step loop alone
        series = {}
        for rep in range(repeat):
            for engine in engines:
                say(f"run {rep + 1}/{repeat}: {engine}")
                npz = tmp / f"{engine}-{rep}.npz"
                cmd = [sys.executable, "-m", "wavecosim.cosim.app.bench.bench", "--worker", engine, "--stop",
                       repr(stop), "--fmus", native_dir if compiled(engine) else fmu_dir,
                       "--ssp", native_ssp if compiled(engine) else ssp, "--result", str(npz)]
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
                if proc.returncode != 0:
                    raise RuntimeError(f"benchmark engine {engine} failed:\n{proc.stderr[-3000:]}")
                data = np.load(npz)
                runs[engine].append((float(data["wall"]), float(data["rss"])))
                loops[engine] = str(data["loop"])
                steps_s[engine].append(float(data["loop_s"]))
                series[engine] = (data["qv"], data["x"])
        reference = "ours-compiled" if flavour == "compiled" else "ours-fmu"
        agreement = _agreement(series, reference)
        spatial_report = (_spatial_runs(spatial_engines, spatial_dirs, repeat, tmp, say)
                          if spatial_engines else None)
        grid, sweep_stop = sweep_grid or (SWEEP_GRID, SWEEP_STOP)
        swept = (time_sweeps({"python": fmu_dir, "compiled": native_dir}, list(grid),
                             sweep_stop, repeat, tmp, say) if sweep else None)
        long = _long_run(fmu_dir, say, native_dir) if long_run else None
        lin = bench_linear.linear_scans(repeat, say) \
            if linear and "ours-compiled" in engines else None
        cli_report = (bench_cli.phases(native_dir, repeat, tmp, say)
                      if cli and flavour != "python" else None)
        # minutes long: part of the long stage (--skip-long skips it too; not on one flavour)
        atlased = bench_atlas.time_atlas(tmp, say) if atlas and long_run else None
    steps = int(round(stop / 1e-4))
    ref = statistics.median(w for w, _ in runs[reference])
    table = {}
    for engine, values in runs.items():
        walls = [w for w, _ in values]
        med = statistics.median(walls)
        table[engine] = {"median_s": med, "min_s": min(walls), "max_s": max(walls),
                         "ratio_to_reference": med / ref, "real_time_factor": stop / med,
                         "peak_rss_mb": max(r for _, r in values)}
        if loops.get(engine):
            table[engine]["loop"] = loops[engine]     # ours: who took the steps
        if not any(math.isnan(x) for x in steps_s[engine]):
            table[engine]["steps_median_s"] = statistics.median(steps_s[engine])
    report = {
        "date": time.strftime("%Y-%m-%d"), "machine": _machine(), "scenario": SCENARIO,
        "simulated_s": stop, "steps": steps, "repeat": repeat, "flavour": flavour or "both",
        "reference": reference, "engines": table,
        "agreement": agreement, "targets": _targets(table, long, swept, spatial_report,
                                                       atlased, lin, cli_report),
        "long_run": long, "sweep": swept, "spatial": spatial_report, "linear": lin,
        "cli": cli_report, "atlas": atlased,
    }
    if out:
        from ...files import atomic_write
        atomic_write(out, lambda f: f.write(json.dumps(report, indent=2) + "\n"))
    return report


def _spatial_runs(engines, folders, repeat: int, tmp: Path, say) -> dict:
    """The spatial section (`bench_spatial`): each engine ``repeat`` times, interleaved, one
    subprocess each; the two flavours' results identical before any time is reported."""
    stop = bench_spatial.STOP
    runs: dict[str, list] = {e: [] for e in engines}
    steps_s: dict[str, list] = {e: [] for e in engines}
    series = {}
    for rep in range(repeat):
        for engine in engines:
            say(f"spatial run {rep + 1}/{repeat}: {engine}")
            npz = tmp / f"{engine}-{rep}.npz"
            cmd = [sys.executable, "-m", "wavecosim.cosim.app.bench.bench", "--worker", engine,
                   "--stop", repr(stop), "--fmus", folders[engine], "--result", str(npz)]
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
            if proc.returncode != 0:
                raise RuntimeError(f"benchmark engine {engine} failed:\n{proc.stderr[-3000:]}")
            data = np.load(npz)
            runs[engine].append((float(data["wall"]), float(data["rss"])))
            steps_s[engine].append(float(data["loop_s"]))
            series[engine] = (data["qv"], data["x"])
    identical = "spatial-compiled" in series and "spatial-python" in series
    if identical:
        (a, x), (b, y) = series["spatial-compiled"], series["spatial-python"]
        if not (np.array_equal(a, b) and np.array_equal(x, y)):
            raise RuntimeError("the mobile manipulator's compiled and Python FMUs disagree "
                               "(q_v, the tip's x): no time reported")
    out = bench_spatial.section(runs, steps_s, stop)
    out["flavours_identical"] = identical
    return out


def _agreement(series, reference: str = "ours-fmu") -> dict:
    qv0, x0 = series[reference]
    out = {}
    for engine, (tol_qv, tol_x) in TOLERANCE.items():
        if engine == reference or engine not in series:
            continue
        qv, x = series[engine]
        m = min(len(qv), len(qv0))
        dq = float(np.max(np.abs(qv[:m] - qv0[:m])))
        dx = float(np.max(np.abs(x[:m] - x0[:m])))
        out[engine] = {"max_abs_diff_qv": dq, "max_abs_diff_x": dx, "tolerance": [tol_qv, tol_x]}
        if not (dq <= tol_qv and dx <= tol_x):
            raise RuntimeError(f"{engine} disagrees with {reference}: |dq_v| = {dq:.3g} rad (tol "
                               f"{tol_qv:g}), |dx| = {dx:.3g} m (tol {tol_x:g}); no time reported")
    return out


def _long_run(fmu_dir, say, reproduce_fmus) -> dict:
    """60 s simulated through FMUs, recording every millisecond: peak resident memory; and the
    wall time of ``wavecosim reproduce`` from built FMUs (``reproduce_fmus``: the compiled
    ones, which reproduce builds for itself on linux64; the spatial robots' built beside them
    first, before any clock): the planar arm's scenarios alone (``--scenarios planar``), the
    spatial robots' alone, and all of them (what ``reproduce`` runs)."""
    from ....fmus.build import robot_fmus
    from ....plant.robots import BUILTIN
    from ..system.robots import ROBOT_SCENARIOS
    say("60 s run (memory)")
    code = ("import warnings, resource, time; warnings.simplefilter('ignore');"
            "from wavecosim.cosim.app.system.scenarios import build;"
            f"b = build({SCENARIO!r}, {{'stop': 60.0, 'record_every': 10}}, backend='fmu', "
            f"fmu_dir={str(fmu_dir)!r});"
            "t = time.perf_counter(); r = b.execution().run(); w = time.perf_counter() - t;"
            "print(r.status, len(r), w, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(f"60 s run failed:\n{proc.stderr[-3000:]}")
    status, rows, wall, rss = proc.stdout.split()
    for robot in ROBOT_SCENARIOS:      # built as reproduce lays them out, before the clocks
        robot_fmus(str(reproduce_fmus), robot=robot, c2_joints=BUILTIN[robot].c2_joints)
    times = {}
    for group in REPRODUCE_GROUPS:
        say(f"wavecosim reproduce --scenarios {group} with built (compiled) FMUs")
        with tempfile.TemporaryDirectory(prefix="wavecosim_bench_reproduce_") as out:
            t0 = time.perf_counter()
            rep = subprocess.run([sys.executable, "-m", "wavecosim", "reproduce", "--out", out,
                                  "--scenarios", group, "--fmus", str(reproduce_fmus),
                                  "--quiet"], capture_output=True, text=True, timeout=3600)
            times[group] = time.perf_counter() - t0
        if rep.returncode != 0:
            raise RuntimeError(f"reproduce --scenarios {group} failed:\n{rep.stderr[-3000:]}")
    return {"status": status, "rows": int(rows), "wall_s": float(wall), "peak_rss_mb": float(rss),
            "reproduce_s": times["planar"], "reproduce_spatial_s": times["spatial"],
            "reproduce_all_s": times["all"]}


#: The ``reproduce --scenarios`` groups the long run times.
REPRODUCE_GROUPS = ("planar", "spatial", "all")
#: ``reproduce`` of every scenario may take this much longer than its planar and spatial
#: parts one after the other (start-up and the report counted twice there: the margin is for
#: the VM's noise).
REPRODUCE_GROWTH = 1.1


def _yardstick(table) -> float | None:
    """The bench's yardstick: the compiled 2 s fig13 run's median (None if it did not run)."""
    return table.get("ours-compiled", {}).get("median_s")


def _targets(table, long, sweep=None, spatial=None, atlas=None, linear=None,
             cli=None) -> list[dict]:
    """The targets whose engines ran (a one-flavour bench: those among its engines)."""
    rows = []

    def add(name, value, limit, better):
        try:
            value = value()
        except KeyError:                 # an engine of the other flavour: not run
            return
        ok = value >= limit if better == "higher" else value <= limit
        rows.append({"target": name, "value": value, "limit": limit, "met": ok,
                     "by": (value / limit if better == "higher" else limit / value)})

    def med(engine):
        return table[engine]["median_s"]

    def steps(engine):
        return table[engine]["steps_median_s"]

    add("ours-fmu at least 3x faster than libcosim", lambda: med("libcosim") / med("ours-fmu"),
        3.0, "higher")
    add("ours-fmu at least 1.5x faster than fmpy.ssp",
        lambda: med("fmpy.ssp") / med("ours-fmu"), 1.5, "higher")
    add("ours-fmu no more than 1.25x the raw-FMI floor", lambda: med("ours-fmu") / med("raw-fmi"),
        1.25, "lower")
    add("FMU run no more than 1.5x the in-process run",
        lambda: med("ours-fmu") / med("ours-inprocess"), 1.5, "lower")
    # the compiled FMUs
    add("ours with compiled FMUs at least 20x faster than with the Python FMUs",
        lambda: med("ours-fmu") / med("ours-compiled"), 20.0, "higher")
    add("the same, the step loops alone (set-up and tear-down, the same for both, left out)",
        lambda: steps("ours-fmu") / steps("ours-compiled"), 20.0, "higher")
    add("ours-compiled at least 3x faster than libcosim on the compiled FMUs",
        lambda: med("libcosim-compiled") / med("ours-compiled"), 3.0, "higher")
    add("ours-compiled at least 3x faster than fmpy.ssp on the compiled FMUs",
        lambda: med("fmpy.ssp-compiled") / med("ours-compiled"), 3.0, "higher")
    add("ours-compiled's step loop (recording every output, derived signals, observers) no "
        "more than 1.5x c_cosim.c's (the same FMI calls and delay lines, nothing else)",
        lambda: steps("ours-compiled") / steps("c-floor-compiled"), 1.5, "lower")
    add("real-time factor of the FMU run at least 2",
        lambda: table["ours-fmu"]["real_time_factor"], 2.0, "higher")
    if long is not None:
        add("60 s run recording every ms under 250 MB peak RSS", lambda: long["peak_rss_mb"],
            250.0, "lower")
        add("wavecosim reproduce --scenarios planar (the paper's, the walls, the networks) "
            "from built FMUs under 30 s", lambda: long["reproduce_s"], 30.0, "lower")
        add("wavecosim reproduce grows only by the spatial robots' scenarios: every scenario "
            f"within {REPRODUCE_GROWTH:g}x the planar and the spatial ones timed apart",
            lambda: long["reproduce_all_s"] / (long["reproduce_s"]
                                                + long["reproduce_spatial_s"]),
            REPRODUCE_GROWTH, "lower")
    if sweep is not None:     # the sweep (its own wall time; the command's is reported)
        walls = {f: sweep["flavours"][f]["sweep_wall_s"]["median"] for f in SWEEP_FLAVOURS}
        add(f"{sweep['points']}-point sweep ({sweep_label(sweep)}) at least "
            f"{SWEEP_SPEEDUP:g}x faster with the compiled FMUs (the sweep's wall time)",
            lambda: walls["python"] / walls["compiled"], SWEEP_SPEEDUP, "higher")
    bench_spatial.targets(spatial, add)
    bench_linear.target(linear, lambda: med("ours-compiled"), add)
    bench_cli.targets(cli, long if "ours-compiled" in table else None, _yardstick(table), add)
    bench_atlas.targets(atlas, table, add)
    return rows


def _machine() -> str:
    cpu = platform.processor() or ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {cpu}, Python {platform.python_version()}"


def format_report(r: dict) -> str:
    lines = [f"# {r['date']}  {r['machine']}",
             f"# {r['scenario']}: {r['simulated_s']:g} s simulated, {r['steps']} steps, every "
             f"output recorded; {r['repeat']} interleaved runs each (median [min-max])",
             f"{'engine':16s} {'time [s]':>22s} {'vs ' + r['reference']:>16s} {'real-time x':>12s} "
             f"{'peak RSS MB':>12s}"]
    for engine, t in r["engines"].items():
        span = f"{t['median_s']:.3f} [{t['min_s']:.3f}-{t['max_s']:.3f}]"
        notes = []
        if t.get("loop"):
            notes.append(f"{t['loop']} loop")
        if "steps_median_s" in t:
            notes.append(f"steps alone {t['steps_median_s']:.4f} s")
        lines.append(f"{engine:16s} {span:>22s} {t['ratio_to_reference']:16.2f} "
                     f"{t['real_time_factor']:12.2f} {t['peak_rss_mb']:12.1f}"
                     + (f"  ({', '.join(notes)})" if notes else ""))
    lines.append(f"agreement with {r['reference']}: " + "; ".join(
        f"{e} |dq_v| {a['max_abs_diff_qv']:.2g}, |dx| {a['max_abs_diff_x']:.2g}"
        for e, a in r["agreement"].items()))
    if r.get("long_run"):
        lg = r["long_run"]
        lines.append(f"60 s run, recording every ms: {lg['status']}, {lg['rows']} rows, "
                     f"{lg['wall_s']:.1f} s wall, peak RSS {lg['peak_rss_mb']:.0f} MB; "
                     f"wavecosim reproduce: {lg['reproduce_all_s']:.1f} s (planar alone "
                     f"{lg['reproduce_s']:.1f} s, spatial alone "
                     f"{lg['reproduce_spatial_s']:.1f} s)")
    if r.get("sweep"):
        sw = r["sweep"]
        lines.append(f"sweep, {sw['points']} points ({sweep_label(sw)}; {sw['repeat']} "
                     f"interleaved runs each, median [min-max]; rows agree, max |diff| "
                     f"{sw['agreement']['max_abs_diff']:.2g}):")
        for f in SWEEP_FLAVOURS:
            t = sw["flavours"][f]
            span = ", ".join(f"{label} {t[k]['median']:.2f} [{t[k]['min']:.2f}-{t[k]['max']:.2f}] s"
                             for label, k in (("sweep", "sweep_wall_s"),
                                              ("command", "command_wall_s"),
                                              ("work", "work_s")))
            lines.append(f"  {f + ' FMUs':14s} {span}; {t['where']}")
    if r.get("spatial"):
        sp = r["spatial"]
        lines.append(f"spatial: {sp['scenario']}, {sp['simulated_s']:g} s simulated, "
                     f"{sp['steps']} steps ({r['repeat']} interleaved runs each, median "
                     f"[min-max])" + ("; the two flavours' results identical"
                                      if sp.get("flavours_identical") else ""))
        labels = {"spatial-compiled": "compiled FMUs", "spatial-mujoco": "MuJoCo calls alone",
                  "spatial-python": "Python FMUs"}
        for engine, t in sp["engines"].items():
            span = f"{t['median_s']:.3f} [{t['min_s']:.3f}-{t['max_s']:.3f}]"
            if engine == "spatial-mujoco":
                extra = f"  ({1e6 * t['median_s'] / sp['steps']:.1f} us a step)"
            else:
                extra = (f"  (steps alone {t['steps_median_s']:.4f} s, "
                         f"{1e6 * t['steps_median_s'] / sp['steps']:.1f} us a step)")
            lines.append(f"  {labels.get(engine, engine):20s} {span:>22s} "
                         f"real-time x {t['real_time_factor']:8.2f}{extra}")
        if "compiled_steps_to_floor" in sp:
            lines.append(f"  compiled step loop / MuJoCo calls alone: "
                         f"{sp['compiled_steps_to_floor']:.2f}")
    if bench_linear.describe(r.get("linear")):
        lines.append(bench_linear.describe(r.get("linear")))
    lines += bench_cli.report_lines(r.get("cli"), r.get("long_run"), _yardstick(r["engines"]))
    lines += bench_atlas.lines(r)
    for t in r["targets"]:
        lines.append(f"{'MET ' if t['met'] else 'MISS'} {t['target']}: {t['value']:.3g} "
                     f"(limit {t['limit']:g}; {'' if t['met'] else 'short by a factor '}"
                     f"{'' if t['met'] else format(t['by'], '.2f')})".replace("; )", ")"))
    return "\n".join(lines)


def run_from_args(args) -> int:
    report = run_benchmark(stop=args.stop, repeat=args.repeat, fmu_dir=args.fmus, out=args.out,
                           long_run=not args.skip_long, quiet=args.quiet,
                           sweep=not args.skip_sweep, flavour=getattr(args, "flavour", None),
                           spatial=not getattr(args, "skip_spatial", False),
                           atlas=not getattr(args, "skip_atlas", False),
                           linear=not getattr(args, "skip_linear", False),
                           cli=not getattr(args, "skip_cli", False))
    print(format_report(report))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wavecosim bench", description=__doc__.split("\n\n")[0],
                                 epilog="example:\n  wavecosim bench --repeat 3 --out bench.json",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    add_bench_options(ap)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--ssp", help=argparse.SUPPRESS)
    ap.add_argument("--result", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        _worker(args.worker, args.stop, args.fmus, args.ssp, args.result)
        return 0
    return run_from_args(args)


if __name__ == "__main__":
    raise SystemExit(main())

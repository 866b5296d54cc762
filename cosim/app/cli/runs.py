"""The sub-commands that run scenarios: ``run`` (a named scenario, a scenario file or an SSP
package) and ``reproduce`` (every paper scenario, the figures, metrics and report).

Each run writes ``DIR/<name>.csv``, ``.json`` (and ``.png``, ``.arm.html``) even when it fails
or is interrupted (marked incomplete); see `cli` for the exit codes.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .options import (add_checkpoint_options, add_command, add_figures_option,
                      add_results_option, add_run_options, parse_overrides, positive)

__all__ = ["add_run", "add_reproduce", "versions", "PHASES"]

#: When a dict (the bench's timing of a run's phases, `cosim.app.bench.bench_cli`): `_execute`
#: puts the wall-clock time (``time.time()``) at the end of each phase in it: ``start``,
#: ``setup``, ``steps``, ``results``, ``figures``.
PHASES: dict | None = None


def _listed(paths) -> str:
    """``a, b and c``."""
    names = [str(p) for p in paths]
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _check_results(args) -> None:
    """Refuse ``--results parquet`` without pyarrow before anything runs (one line, exit 2)."""
    if "parquet" not in (getattr(args, "results", None) or ()):
        return
    import importlib.util
    from ...errors import ConfigurationError
    try:
        found = importlib.util.find_spec("pyarrow") is not None
    except ValueError:              # a module entry without a spec: not usable either
        found = False
    if not found:
        raise ConfigurationError("--results parquet needs pyarrow: pip install "
                                 "'wavecosim[parquet]' (or pyarrow)")


def _mark(phase: str) -> None:
    if PHASES is not None:
        PHASES[phase] = time.time()


def versions() -> dict:
    """Versions of what made a result: this project, fmpy, pythonfmu, Python."""
    import platform
    from importlib.metadata import PackageNotFoundError, version
    out = {}
    for dist in ("wavecosim", "fmpy", "pythonfmu", "numpy"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = None
    out["python"] = platform.python_version()
    return out


def _load(target: str, overrides: dict, backend: str, fmu_dir=None):
    """``(name, built, system)`` for a scenario name or a TOML file; ``built`` is None for a
    system written out component by component (then ``system`` is set)."""
    from ...errors import ConfigurationError
    from ...scenario_file import load_scenario_file
    from ..system.scenarios import build, fmu_component_types, inprocess_component_types
    if not target.endswith(".toml"):
        return target, build(target, overrides, backend, fmu_dir), None
    types = fmu_component_types(fmu_dir) if backend == "fmu" else inprocess_component_types()
    loaded = load_scenario_file(target, types=types, overrides=overrides)
    name = Path(target).stem
    if loaded.system is not None:
        return name, None, loaded
    base = loaded.scenario.get("base")
    if not base:
        raise ConfigurationError(
            f"{target}: give either [scenario] base = \"<scenario name>\" with "
            f"[parameters], or a full system ([system], [components], [[connections]])")
    from ..system.joint_controller import JointController
    user = JointController.of_file(target, loaded)
    return name, build(base, {**loaded.parameters, **overrides}, backend, fmu_dir,
                       joint_controller=user), None


def _run_interruptible(execution, checkpoints=None):
    """``(result, interrupt or None)``: Ctrl-C stops the run between two steps (a second one
    interrupts at once) and the result so far is kept. With `checkpoints`, the run is theirs
    (resumed, checkpointed)."""
    previous = signal.signal(signal.SIGINT, lambda signum, frame: (
        execution.interrupt(), signal.signal(signal.SIGINT, signal.default_int_handler)))
    try:
        return (execution.run() if checkpoints is None else checkpoints.run()), None
    except KeyboardInterrupt as exc:      # keep what was computed, marked incomplete
        result = getattr(exc, "result", None)
        if result is None:
            raise
        return result, exc
    finally:
        signal.signal(signal.SIGINT, previous)


def _loaded_verdict(result, settings, interrupted: bool) -> dict:
    """The verdict of a system written out component by component, from its plant's tip pose
    and joint speeds (``plant.x|y|phi``, ``plant.qd[i]``): the pose varies as the task error
    does. ``verdict`` None when a completed run recorded neither."""
    from ....controllers.metrics import run_verdict
    status = "interrupted" if interrupted else result.status
    pose = [f"plant.{a}" for a in ("x", "y", "phi")]
    speeds = [c for c in result.columns if c.startswith("plant.qd[")]
    if status == "complete" and not (all(c in result.columns for c in pose) and speeds):
        return {"verdict": None, "stable": False, "evidence": None}
    if status != "complete":
        return run_verdict([], {}, [], status=status, **settings)
    return run_verdict(result.column("time"), {c[6:]: result.column(c) for c in pose},
                       [result.column(c) for c in speeds], status=status, **settings)


#: The set-up check is skipped for maps with more state entries than this (long delays): its
#: dense spectrum would take more than about a second.
LINEAR_CHECK_LIMIT = 1500


def _linear_check(name: str, built, args) -> dict | None:
    """The set-up check of ``run`` (`.stability.start_check`), with a warning on stderr when
    the linearization about the start has a growing mode; None when skipped by the user."""
    if getattr(args, "no_linear_check", False):
        return None
    from ..studies.stability import start_check
    check = start_check(built.scenario, built.parameters, limit=LINEAR_CHECK_LIMIT)
    if check["checked"] and check["verdict"] == "diverges":
        details = (f"details: wavecosim stability {built.scenario.name} --at start; "
                   if name == built.scenario.name else "")
        print(f"wavecosim: warning: {name}: linearized about its start, the loop has a growing "
              f"mode ({check['growth_rate']:.3g} 1/s at {check['frequency']:.3g} Hz): do not "
              f"expect the run to converge ({details}--no-linear-check skips this check)",
              file=sys.stderr)
    return check


def _execute(name: str, built, loaded, args, out: Path, figure: bool = True,
             linear_check: bool = True, keep: dict | None = None):
    """Run one system, write CSV (and Parquet), JSON (and PNG); return (result, metrics or
    None). ``linear_check``: the set-up check of ``run`` (`_linear_check`); ``args.figures``
    ``"none"`` draws nothing, ``args.results`` the tables' formats; ``keep``, when a dict,
    gets the ``"motion"`` of the animation drawn (`_motion`; a spatial run's ``(motion,
    walls)``)."""
    _mark("start")
    from ...execution import Execution
    from .progress import Progress
    from ..report.report import describe_verdict
    from ..system.scenarios import verdict_settings
    progress = Progress(name, enabled=None if not args.quiet else False)
    if built is not None:
        execution = built.execution(extra_observers=[progress])
    else:
        settings = verdict_settings(loaded.parameters)    # refused before the run, if bad
        execution = Execution(loaded.system, observers=[progress])
    out.mkdir(parents=True, exist_ok=True)
    checkpoints = None
    if getattr(args, "checkpoint_every", None) is not None or getattr(args, "resume", False):
        from .checkpoints import Checkpoints
        checkpoints = Checkpoints(out / f"{name}.checkpoint", execution, scenario=args.scenario,
                                  backend=args.backend, every=args.checkpoint_every,
                                  resume=args.resume, quiet=args.quiet)
    # after the checkpoint is accepted: a refused resume says only why
    check = _linear_check(name, built, args) if built is not None and linear_check else None
    _mark("setup")
    t0 = time.perf_counter()
    result, interrupted = _run_interruptible(execution, checkpoints)
    wall = time.perf_counter() - t0
    _mark("steps")
    formats = getattr(args, "results", None) or ("csv",)
    tables = [result.to_csv(out / f"{name}.csv")] if "csv" in formats else []
    if "parquet" in formats:
        tables.append(result.to_parquet(out / f"{name}.parquet"))
    extra = {"backend": args.backend, "wall_time": wall, "versions": versions()}
    metrics = None
    if built is not None:
        metrics = built.metrics(result, interrupted=interrupted is not None)
        verdict = metrics
        extra.update(built.summary(), metrics=metrics, linear_check=check)
    else:
        verdict = _loaded_verdict(result, settings, interrupted is not None)
        extra.update(scenario=None, parameters=loaded.parameters)
    extra.update(verdict=verdict["verdict"], stable=verdict["stable"],
                 evidence=verdict["evidence"])
    result.to_json(out / f"{name}.json", extra=extra)
    _mark("results")
    if checkpoints is not None:
        checkpoints.discard()
    written = [*tables, out / f"{name}.json"]
    figure = figure and getattr(args, "figures", "all") != "none"
    if figure and built is not None and len(result) and interrupted is None \
            and built.parameters.get("robot"):
        written += _draw_spatial(name, built, result, out, keep)
    elif figure and built is not None and len(result) and interrupted is None:
        from ..report.contact_report import draw_contact_run, is_contact_run
        from ..report.network_report import draw_network_run, is_network_run
        from ..report.report import draw_run
        draw = (draw_network_run if is_network_run(result) else
                draw_contact_run if is_contact_run(result) else draw_run)
        written.append(draw(result, out / f"{name}.png", f"{name}: {built.scenario.title}"))
        from ..report.animate import write_html
        motion = _motion(name, built.parameters, built.summary().get("environment"), result,
                         verdict["verdict"])
        if keep is not None:
            keep["motion"] = motion
        written.append(write_html([motion], out / f"{name}.arm.html",
                                  title=f"{name}: {built.scenario.title}"))
    _mark("figures")
    if interrupted is not None:
        print(f"wavecosim: interrupted at t = {result.t_end:.6g} s after {result.steps} steps; "
              f"results so far written to {_listed(written)} (complete: "
              f"false)", file=sys.stderr)
        raise interrupted
    if not args.quiet:
        print(f"{name}: {describe_verdict(verdict, result.t_end)}; {result.steps} steps "
              f"({wall:.2f} s wall); wrote {', '.join(map(str, written))}")
    if result.status == "unstable" and not args.quiet:
        print(f"  stopped as unstable: {result.message}")
    return result, metrics


def _draw_spatial(name: str, built, result, out: Path, keep: dict | None = None) -> list[Path]:
    """A spatial robot's run: its figure (`spatial_report`) and its 3-D animation (its motion
    and walls put in ``keep["motion"]``)."""
    from ..report.robot3d import write_robot_motion_html
    from ..report.spatial_report import draw_spatial_run, spatial_motion, spatial_walls
    title = f"{name}: {built.scenario.title}"
    png = draw_spatial_run(result, out / f"{name}.png", title, built.parameters)
    motion = spatial_motion(result, built.parameters, title=name, r_d=built.r_d)
    walls = spatial_walls(built.summary().get("environment"))
    if keep is not None:
        keep["motion"] = (motion, walls)
    page = write_robot_motion_html(out / f"{name}.arm.html", [motion], walls, title=title)
    return [png, Path(page)]


def _motion(name: str, parameters, environment, result, verdict: str | None):
    """The arm's motion in a run of a named scenario, for its animation; ``environment`` as
    its summary declares it (`arm_motion.environment_from_json`), None for none."""
    from ..report.animate import ending_note, result_motion
    from ..report.arm_motion import environment_from_json
    return result_motion(result, parameters, title=name, note=ending_note(verdict, result.t_end),
                         environment=environment_from_json(environment))


def _failed(result) -> int:
    print(f"wavecosim: run failed: {result.message} (results so far written, marked "
          f"incomplete)", file=sys.stderr)
    return 1


#: The model files `run` takes as a robot of the user's, run with Section VI.
MODEL_FILES = (".urdf", ".xml")
#: The scenario a model file runs as.
MODEL_FILE_SCENARIO = "wave-no-virtual-inertia"


def _model_file_overrides(args, overrides: dict) -> dict:
    """The parameters of a run of a model file (or of example-robot-data's ``--robot``): the
    robot, C#2's joints (``--c2-joints``, names or numbers) and the task frame (``--tip``),
    then ``--set``."""
    from ...errors import ConfigurationError
    path = Path(args.scenario)
    if not path.is_file():
        raise ConfigurationError(f"robot model file {args.scenario!r} not found")
    out = {"robot": str(path.resolve())}
    if args.c2_joints:
        items = [j.strip() for j in args.c2_joints.split(",") if j.strip()]
        out["c2_joints"] = [int(j) if j.isdigit() else j for j in items]
    if args.tip:
        out["tip"] = args.tip
    return {**out, **overrides}


def cmd_run(args) -> int:
    from ...errors import ConfigurationError
    _check_results(args)
    if args.scenario.endswith(".ssp"):
        return _run_ssp(args)
    overrides = parse_overrides(args.set)
    if args.robot:
        from ....plant.robots.example import example_robot
        if args.scenario:
            raise ConfigurationError(f"run: give a scenario ({args.scenario!r}) or --robot "
                                     f"{args.robot}, not both")
        args.scenario = str(example_robot(args.robot))
    elif not args.scenario:
        raise ConfigurationError("run: give a scenario, a scenario file, a model file or "
                                 "--robot NAME")
    if args.scenario.lower().endswith(MODEL_FILES):
        name = Path(args.scenario).stem
        built = _load(MODEL_FILE_SCENARIO, _model_file_overrides(args, overrides),
                      args.backend, args.fmus)[1]
        result, _ = _execute(name, built, None, args, Path(args.out))
        return _failed(result) if result.status == "failed" else 0
    if args.c2_joints or args.tip:
        raise ConfigurationError("--c2-joints and --tip apply to a robot model file (.urdf, "
                                 ".xml); a scenario sets them with --set c2_joints=... "
                                 "--set tip=...")
    name, built, loaded = _load(args.scenario, overrides, args.backend, args.fmus)
    result, _ = _execute(name, built, loaded, args, Path(args.out))
    return _failed(result) if result.status == "failed" else 0


def _run_ssp(args) -> int:
    from ...errors import ConfigurationError
    from ...ssp import load_ssp
    if args.set:
        raise ConfigurationError("--set does not apply to an SSP package: edit its parameter "
                                 "bindings, or export it again with other values")
    with load_ssp(args.scenario) as package:
        name = Path(args.scenario).stem

        class Loaded:    # what _execute needs of a loaded system
            system = package.system
            parameters = {"ssp": str(args.scenario), "scheme": package.scheme}

        result, _ = _execute(name, None, Loaded, args, Path(args.out), figure=False)
    return _failed(result) if result.status == "failed" else 0


def add_run(sub) -> None:
    run = add_command(
        sub, "run", help="run one scenario and write DIR/<scenario>.csv and .json",
        description="Run one scenario (a name from `wavecosim scenarios`, or a TOML scenario "
                    "file) and write its result table DIR/<name>.csv (time first), "
                    "DIR/<name>.json (verdict and its evidence, stable, t_end, status, "
                    "parameters, metrics, latencies, versions, wall time, the set-up check), "
                    "DIR/<name>.png (the paper's layout) and DIR/<name>.arm.html (the arm, "
                    "animated). Before the run, the loop is linearized about its start and a "
                    "warning given if a mode grows.",
        examples=["wavecosim run fig13 --out out",
                  "wavecosim run wave-virtual-inertia-1 --set T_d=0.02 --set b=50",
                  "wavecosim run fig13 --set stop=600 --checkpoint-every 60, later: "
                  "wavecosim run fig13 --set stop=600 --resume",
                  "wavecosim run my_robot.urdf --c2-joints base_x,base_y --tip tool0 "
                  "--backend inprocess --set stop=5",
                  "wavecosim run --robot panda --c2-joints panda_joint1,panda_joint2 --tip "
                  "panda_link8 --backend inprocess"])
    run.add_argument("scenario", nargs="?", default="",
                     help="scenario name or alias, a .toml scenario file, an .ssp package, or a "
                          "robot model file (.urdf, .xml MJCF) to run with Section VI's "
                          "wave-variable design")
    run.add_argument("--robot", metavar="NAME", default="",
                     help="a robot of example-robot-data by name (panda, ur5, talos, ... or a "
                          "URDF's stem; the optional extra wavecosim[robots]), run as a model "
                          "file")
    run.add_argument("--c2-joints", metavar="J[,J...]", default="",
                     help="with a robot model file: the joints C#2 drives, by name (or number "
                          "from 1); the others are C#1's")
    run.add_argument("--tip", metavar="FRAME", default="",
                     help="with a robot model file: the task frame (a body, site or link; "
                          "default 'tip')")
    run.add_argument("--out", default="out", help="output folder (default: out)")
    add_run_options(run, "override a parameter, e.g. --set T_d=0.02 --set Kd=500,500,50")
    add_checkpoint_options(run)
    add_results_option(run)
    add_figures_option(run, "no DIR/<name>.png and no .arm.html")
    run.add_argument("--no-linear-check", action="store_true",
                     help="skip the set-up check (the linearization about the start, which "
                          "warns if the loop has a growing mode; skipped anyway for states "
                          f"longer than {LINEAR_CHECK_LIMIT} entries, i.e. long delays)")
    run.set_defaults(func=cmd_run)


@dataclass(frozen=True)
class RunBrief:
    """What ``reproduce`` keeps of a run once its worker has written its files and drawn its
    figures: a few words, not the run's table (which would be pickled back from the worker).
    ``figures``: the paper figures drawn from it, ``(number, path)``; ``cells``: a spatial
    run's row of the report's table (`spatial_report.spatial_cells`)."""
    status: str
    message: str
    rows: int
    figures: tuple = ()
    cells: tuple = ()

    def __len__(self) -> int:
        return self.rows


def _reproduce_one(name: str, overrides: dict, backend: str, fmus, out: str, quiet: bool,
                   figures: str = "all", results=("csv",)):
    """Run one scenario of ``reproduce``, write its files and draw its figures (its own, and
    the paper figures of its scenario); return ``(brief, metrics, parameters, environment,
    motion)`` (small and picklable: it may run in a worker process; ``brief`` a `RunBrief`,
    ``motion`` its animation's for the report: a planar run's `ArmMotion`, a spatial robot's
    3-D motion and walls, None without figures), or None when interrupted (its results so
    far are written)."""
    import argparse
    from ..system.scenarios import build
    args = argparse.Namespace(quiet=quiet, backend=backend, checkpoint_every=None, resume=False,
                              figures=figures, results=results)
    built = build(name, overrides, backend, fmus)
    keep: dict = {}
    try:
        # no set-up check: Figs. 8 and law (3) on C#2 are shown diverging on purpose
        result, m = _execute(name, built, None, args, Path(out), linear_check=False, keep=keep)
    except KeyboardInterrupt:
        return None
    environment = built.summary().get("environment")
    drawn, cells = (), ()
    if figures != "none" and len(result):
        from ..report.report import FIGURES, draw_paper_figure
        drawn = tuple((fig.number, draw_paper_figure(fig, result,
                                                     Path(out) / f"fig{fig.number}.png"))
                      for fig in FIGURES if fig.scenario == name)
    if built.parameters.get("robot"):
        from ..report.spatial_report import spatial_cells
        cells = spatial_cells(result, m or {})
    brief = RunBrief(result.status, result.message, len(result), drawn, cells)
    return brief, m, built.parameters, environment, keep.get("motion")


def _reproduce_all(names, overrides, args, out: Path, jobs: int, fmus: dict) -> list:
    """``_reproduce_one`` of every scenario, in order (``fmus``: each one's FMU source); on
    ``jobs`` worker processes when more than one (the runs are independent; each writes its
    own files)."""
    call = lambda name: (name, overrides, args.backend, fmus[name], str(out), args.quiet,
                         args.figures, args.results)
    if jobs <= 1:
        done = []
        for n in names:                       # Ctrl-C ends the whole command, as in a worker
            done.append(_reproduce_one(*call(n)))
            if done[-1] is None:
                break
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"))
        try:
            done = list(pool.map(_reproduce_one, *zip(*[call(n) for n in names])))
        finally:
            pool.shutdown(cancel_futures=True)
    if any(d is None for d in done):
        raise KeyboardInterrupt
    return done


#: What ``reproduce --scenarios`` runs: every named scenario, the planar arm's or the spatial
#: robots'.
REPRODUCE_GROUPS = ("all", "planar", "spatial")


def _reproduce_fmus(scenarios, overrides: dict, args) -> dict:
    """Each scenario's FMU source for ``reproduce``: the paper's robot's FMUs as the options
    say (``--fmus``, ``--flavour``); each spatial robot's built here, before the runs start (the
    worker processes then only load them), beside ``--fmus DIR`` or in the managed folders
    (`fmus.build.robot_fmus`)."""
    from ....fmus.build import ensure_fmus, robot_fmus
    from ..system.scenarios import resolve_parameters
    sources, folders = {}, {}
    planar = [s for s in scenarios if not resolve_parameters(s, overrides).get("robot")]
    if args.backend == "fmu" and planar:
        paths = ensure_fmus(args.fmus)
        if not args.quiet:
            print(f"FMUs: {Path(paths['plant']).parent}")
    for s in scenarios:
        p = resolve_parameters(s, overrides)
        if not p.get("robot") or args.backend != "fmu":
            sources[s.name] = args.fmus
            continue
        key = (str(p["robot"]), p.get("tip", "tip"), tuple(p["c2_joints"]))
        if key not in folders:
            folders[key] = robot_fmus(args.fmus, robot=key[0], tip=key[1], c2_joints=key[2])
            if not args.quiet:
                print(f"FMUs of {key[0]}: {folders[key]}")
        sources[s.name] = str(folders[key])
    return sources


def cmd_reproduce(args) -> int:
    from ..report.report import write_metrics
    from ..system.scenarios import ALL_SCENARIOS, CATALOGUE, SPATIAL_SCENARIOS
    _check_results(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    overrides = parse_overrides(args.set)
    scenarios = {"all": CATALOGUE, "planar": ALL_SCENARIOS,
                 "spatial": SPATIAL_SCENARIOS}[args.scenarios]
    t0 = time.perf_counter()
    fmus = _reproduce_fmus(scenarios, overrides, args)
    names = [s.name for s in scenarios]
    done = _reproduce_all(names, overrides, args, out, args.jobs, fmus)
    briefs = {n: d[0] for n, d in zip(names, done)}
    metrics = {n: d[1] for n, d in zip(names, done)}
    failed = [b for b in briefs.values() if b.status == "failed"]
    write_metrics(metrics, out)
    if args.figures == "none":
        if not args.quiet:
            print("wrote metrics.csv and metrics.md (--figures none: no figures, no report)")
    else:
        report = _reproduce_report(out, scenarios, done, overrides, args, t0)
        if not args.quiet:
            print(f"wrote {report[0]} figures, metrics.csv, metrics.md and {report[1]}")
    for brief in failed:
        _failed(brief)
    return 1 if failed else 0


def _reproduce_report(out: Path, scenarios, done, overrides: dict, args, t0: float):
    """``report.html`` from what the workers returned (their figures drawn and files
    written); ``(number of paper figures, its path)``."""
    from ..report.animate import report_section
    from ..report.contact_report import contact_section
    from ..report.network_report import network_section
    from ..report.report import FIGURES, write_report
    from ..report.spatial_report import spatial_section
    names = [s.name for s in scenarios]
    metrics = {n: d[1] for n, d in zip(names, done)}
    spatial = {n for n, d in zip(names, done) if d[2].get("robot")}
    drawn = {number: path for d in done for number, path in d[0].figures}
    figures = [(fig, drawn[fig.number]) for fig in FIGURES if fig.number in drawn]
    planar_metrics = {n: m for n, m in metrics.items() if n not in spatial}
    motions = {n: d[4] for n, d in zip(names, done) if n not in spatial and d[4] is not None}
    arms = report_section(motions) if motions else ""
    robots = spatial_section(out, {n: (d[0].cells, *d[1:]) for n, d in zip(names, done)
                                   if n in spatial},
                             {s.name: s.title for s in scenarios})
    meta = {"date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "backend": args.backend,
            "overrides": overrides or "none", "wall time [s]": f"{time.perf_counter() - t0:.1f}",
            **{f"version of {k}": v for k, v in versions().items()}}
    atlases = ""
    if getattr(args, "atlas", False):   # the linearized atlases (into out/atlas/), resumed
        from ..report.atlas_report import atlas_section
        atlases = atlas_section(out, workers=0)     # serial: small grids, quiet
    report = write_report(out, figures, {s.name: s.paper for s in scenarios}, metrics, meta,
                          sections=[contact_section(out, planar_metrics),
                                    network_section(out, planar_metrics), arms, robots,
                                    atlases])
    return len(figures), report


def add_reproduce(sub) -> None:
    rep = add_command(
        sub, "reproduce",
        help="run every scenario through FMUs; figures, metrics, report.html",
        description="Build the FMUs if needed, run every scenario (the paper's, the walls, the "
                    "networks, then the spatial robots') through them, and write the "
                    "paper's Figs. 7-14 (fig7.png ... fig14.png), metrics.csv and metrics.md, "
                    "each run's CSV/JSON/PNG and animation (.arm.html), and a self-contained "
                    "report.html with every figure and an animation of every run. The spatial "
                    "robots' FMUs are built beside --fmus DIR (DIR-<robot>-tip-c2_<joints>), "
                    "or in the managed folders without it.",
        examples=["wavecosim reproduce --out out",
                  "wavecosim reproduce --out short --set stop=0.2",
                  "wavecosim reproduce --out robots --scenarios spatial"])
    rep.add_argument("--out", default="out", help="output folder (default: out)")
    rep.add_argument("--scenarios", choices=REPRODUCE_GROUPS, default="all",
                     help="which scenarios: all (default), the planar arm's only (the paper's, "
                          "the walls, the networks) or the spatial robots' only")
    rep.add_argument("--atlas", action="store_true",
                     help="also the report's stability atlases (linearized, small grids: the "
                          "wave loop's b x K and b x M_v, law (3) on C#1's K_d x D_d; "
                          "their files in OUT/atlas/, resumed when there; about a minute)")
    rep.add_argument("--jobs", type=positive(int, "a number of processes"),
                     default=os.cpu_count() or 1, metavar="N",
                     help="run the scenarios on N worker processes (default: one per core; 1: "
                          "one after the other in this process)")
    add_run_options(rep, "override a parameter in every scenario")
    add_results_option(rep)
    add_figures_option(rep, "no figures, no animations and no report.html (each run's "
                            "CSV and JSON and metrics.csv/.md only)")
    rep.set_defaults(func=cmd_reproduce)

"""``wavecosim`` command line.

Exit codes: 0 the run completed or was stopped as unstable (a result, written); 1 a component
failed during the run (results so far written, marked incomplete); 2 bad input (unknown
scenario or parameter, malformed scenario file, ...): one line on stderr, ``--debug`` for the
traceback.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from .options import parse_overrides

__all__ = ["main"]

EXAMPLES = """examples:
  wavecosim build
  wavecosim scenarios
  wavecosim parameters
  wavecosim run fig13 --out out
  wavecosim run fig8 --set T_d=0.002 --out out
  wavecosim run my-scenario.toml --out out
  wavecosim reproduce --out out
  wavecosim validate
  wavecosim export-ssp fig13 --out fig13.ssp && wavecosim run fig13.ssp
  wavecosim sweep fig13 --grid b=5,10,20 --grid T_d=0.002:0.02:10 --out sweep
  wavecosim critical-delay fig8 --between 0:0.05
  wavecosim bench
"""


_overrides = parse_overrides


def _cmd_scenarios(args) -> int:
    from .scenarios import SCENARIOS
    width = max(len(s.name) for s in SCENARIOS)
    for s in SCENARIOS:
        figs = ", ".join(f"Fig. {f}" for f in s.figures) or "-"
        alias = f" (alias {', '.join(s.aliases)})" if s.aliases else ""
        print(f"{s.name:{width}s}  {figs:16s} {s.title}{alias}")
    return 0


def _cmd_parameters(args) -> int:
    from .scenarios import ARM_PARAMETERS, CONTROL_PARAMETERS, MODEL_PARAMETERS, RUN_PARAMETERS
    for title, group in (("robot", ARM_PARAMETERS), ("controllers' model of the robot",
                                                     MODEL_PARAMETERS),
                         ("controllers", CONTROL_PARAMETERS), ("run", RUN_PARAMETERS)):
        print(f"[{title}]")
        for p in group:
            print("  " + p.describe())
    return 0


def _cmd_build(args) -> int:
    from ...controllers import joint_indices
    from ...fmus.build import build_fmus
    joints = [int(j) for j in args.c2_joints.split(",") if j.strip()]
    joint_indices(joints, args.links)           # refuses an impossible structure by name
    paths = build_fmus(args.out, n_links=args.links, c2_joints=joints, shell=args.shell)
    if not args.quiet:
        for kind, path in paths.items():
            print(f"{kind:10s} {path}")
        print(f"built {len(paths)} FMUs in {Path(args.out).resolve()}")
    return 0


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
    from ..errors import ConfigurationError
    from ..scenario_file import load_scenario_file
    from .scenarios import build, fmu_component_types, inprocess_component_types
    if not target.endswith(".toml"):
        return target, build(target, overrides, backend, fmu_dir), None
    types = fmu_component_types(fmu_dir) if backend == "fmu" else inprocess_component_types()
    loaded = load_scenario_file(target, types=types)
    name = Path(target).stem
    if loaded.system is not None:
        if overrides:
            raise ConfigurationError("--set applies to scenarios with a base; edit the file's "
                                     "component parameters instead")
        return name, None, loaded
    base = loaded.scenario.get("base")
    if not base:
        raise ConfigurationError(
            f"{target}: give either [scenario] base = \"<scenario name>\" with "
            f"[parameters], or a full system ([system], [components], [[connections]])")
    return name, build(base, {**loaded.parameters, **overrides}, backend, fmu_dir), None


def _execute(name: str, built, loaded, args, out: Path, figure: bool = True):
    """Run one system, write CSV, JSON (and PNG); return (result, metrics or None)."""
    from ..execution import Execution
    from .progress import Progress
    progress = Progress(name, enabled=None if not args.quiet else False)
    if built is not None:
        execution = built.execution(extra_observers=[progress])
    else:
        execution = Execution(loaded.system, observers=[progress])
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    interrupted = None
    # Ctrl-C stops the run between two steps (a second one interrupts at once)
    previous = signal.signal(signal.SIGINT, lambda signum, frame: (
        execution.interrupt(), signal.signal(signal.SIGINT, signal.default_int_handler)))
    try:
        result = execution.run()
    except KeyboardInterrupt as exc:      # keep what was computed, marked incomplete
        interrupted = exc
        result = getattr(exc, "result", None)
        if result is None:
            raise
    finally:
        signal.signal(signal.SIGINT, previous)
    wall = time.perf_counter() - t0
    csv = result.to_csv(out / f"{name}.csv")
    extra = {"backend": args.backend, "wall_time": wall, "versions": versions()}
    metrics = None
    if built is not None:
        metrics = built.metrics(result)
        extra.update(built.summary(), metrics=metrics)
    else:
        extra.update(scenario=None, parameters=loaded.parameters)
    result.to_json(out / f"{name}.json", extra=extra)
    written = [csv, csv.with_suffix(".json")]
    if figure and built is not None and len(result) and interrupted is None:
        from .report import draw_run
        written.append(draw_run(result, out / f"{name}.png",
                                f"{name}: {built.scenario.title}"))
    if interrupted is not None:
        print(f"wavecosim: interrupted at t = {result.t_end:.6g} s after {result.steps} steps; "
              f"results so far written to {csv} and {csv.with_suffix('.json')} (complete: "
              f"false)", file=sys.stderr)
        raise interrupted
    if not args.quiet:
        print(f"{name}: {result.status} at t = {result.t_end:.6g} s after {result.steps} steps "
              f"({wall:.2f} s wall); wrote {', '.join(map(str, written))}")
    if result.status == "unstable" and not args.quiet:
        print(f"  stopped as unstable: {result.message}")
    return result, metrics


def _failed(result) -> int:
    print(f"wavecosim: run failed: {result.message} (results so far written, marked "
          f"incomplete)", file=sys.stderr)
    return 1


def _cmd_run(args) -> int:
    if args.scenario.endswith(".ssp"):
        return _run_ssp(args)
    name, built, loaded = _load(args.scenario, _overrides(args.set), args.backend, args.fmus)
    result, _ = _execute(name, built, loaded, args, Path(args.out))
    return _failed(result) if result.status == "failed" else 0


def _run_ssp(args) -> int:
    from ..errors import ConfigurationError
    from ..ssp import load_ssp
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


def _cmd_export_ssp(args) -> int:
    from ..ssp import export_ssp
    out = Path(args.out) if args.out else Path(f"{args.scenario}.ssp")
    path = export_ssp(args.scenario, _overrides(args.set), out, scheme=args.scheme,
                      fmu_dir=args.fmus)
    if not args.quiet:
        print(f"wrote {path} (stepping scheme {args.scheme}; run it with "
              f"`wavecosim run {path}`, libcosim or fmpy.ssp)")
    return 0


def _cmd_reproduce(args) -> int:
    from .report import FIGURES, draw_paper_figure, write_metrics, write_report
    from .scenarios import SCENARIOS, build
    from ...fmus.build import ensure_fmus
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    overrides = _overrides(args.set)
    if args.backend == "fmu":
        paths = ensure_fmus(args.fmus)
        if not args.quiet:
            print(f"FMUs: {Path(paths['plant']).parent}")
    t0 = time.perf_counter()
    results, metrics, failed = {}, {}, []
    for scenario in SCENARIOS:
        built = build(scenario, overrides, args.backend, args.fmus)
        result, m = _execute(scenario.name, built, None, args, out)
        results[scenario.name], metrics[scenario.name] = result, m
        if result.status == "failed":
            failed.append(result)
    figures = []
    for fig in FIGURES:
        if len(results[fig.scenario]):
            figures.append((fig, draw_paper_figure(fig, results[fig.scenario],
                                                   out / f"fig{fig.number}.png")))
    write_metrics(metrics, out)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "backend": args.backend,
            "overrides": overrides or "none", "wall time [s]": f"{time.perf_counter() - t0:.1f}",
            **{f"version of {k}": v for k, v in versions().items()}}
    report = write_report(out, figures, {s.name: s.paper for s in SCENARIOS}, metrics, meta)
    if not args.quiet:
        print(f"wrote {len(figures)} figures, metrics.csv, metrics.md and {report}")
    for result in failed:
        _failed(result)
    return 1 if failed else 0


def _cmd_bench(args) -> int:
    from .bench import run_from_args
    return run_from_args(args)


def _cmd_validate(args) -> int:
    from fmpy.validation import validate_fmu
    from ...fmus.build import fmu_paths
    files = [Path(f) for f in args.fmu] or list(fmu_paths(args.fmus or "build/fmus").values())
    problems = 0
    for f in files:
        if not f.is_file():
            print(f"{f}: not found (build the FMUs with `wavecosim build`)", file=sys.stderr)
            problems += 1
            continue
        found = validate_fmu(str(f))
        problems += len(found)
        for p in found:
            print(f"{f}: {p}", file=sys.stderr)
        if not found and not args.quiet:
            print(f"{f}: valid")
    return min(problems, 100)


def _run_options(p: argparse.ArgumentParser, set_help: str) -> None:
    """The options of every command that runs scenarios: --backend, --fmus, --set, --quiet."""
    p.add_argument("--backend", choices=("fmu", "inprocess"), default="fmu",
                   help="components as FMUs (default) or as the same blocks in-process")
    p.add_argument("--fmus", metavar="DIR", default=None,
                   help="folder of the built FMUs (default: build/fmus, built when missing or "
                        "out of date)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help=set_help)
    p.add_argument("--quiet", action="store_true",
                   help="print nothing but errors (no progress bar)")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="wavecosim", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Co-simulation of a robot controlled by two computers over a delayed link "
                    "(wave variables, Ott/Artigas/Preusche).", epilog=EXAMPLES)
    ap.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    sc = sub.add_parser("scenarios", help="list the named scenarios and the figures they reproduce",
                        description="List every scenario with the paper figure it reproduces.",
                        epilog="example:\n  wavecosim scenarios",
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    sc.set_defaults(func=_cmd_scenarios)
    bu = sub.add_parser("build", help="build the FMUs (plant, C#1, C#2, law (3), delay line)",
                        description="Build every FMU (FMI 2.0 co-simulation) into DIR. On "
                                    "linux64 they run in any FMI host (a Python host's "
                                    "interpreter, else an embedded libpython >= 3.11); on other "
                                    "platforms in a Python host. The core travels inside each FMU.",
                        epilog="examples:\n  wavecosim build --out build/fmus\n"
                               "  wavecosim build --links 4 --c2-joints 1,2 --out fmus4",
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    bu.add_argument("--out", default="build/fmus", help="output folder (default: build/fmus)")
    bu.add_argument("--links", type=int, default=3,
                    help="number of links of the arm, fixed in the FMUs (default 3)")
    bu.add_argument("--c2-joints", default="1", metavar="J[,J...]",
                    help="joints driven by C#2, 1 = base, fixed in the FMUs (default 1)")
    bu.add_argument("--shell", choices=("native", "pythonfmu"), default="native",
                    help="the FMUs' linux64 binary: wavecosim's FMI shell, compiled now (needs "
                         "gcc and the Python headers; failures return fmi2Error), or pythonfmu's "
                         "generic one (failures return fmi2Discard or fmi2Fatal) (default native)")
    bu.add_argument("--quiet", action="store_true", help="print nothing but errors")
    bu.set_defaults(func=_cmd_build)
    pa = sub.add_parser("parameters", help="list every parameter: unit, meaning, default, range",
                        description="List every declared parameter, usable with --set and in "
                                    "scenario files.",
                        epilog="example:\n  wavecosim parameters",
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    pa.set_defaults(func=_cmd_parameters)
    run = sub.add_parser(
        "run", help="run one scenario and write DIR/<scenario>.csv and .json",
        description="Run one scenario (a name from `wavecosim scenarios`, or a TOML scenario "
                    "file) and write its result table DIR/<name>.csv (time first), "
                    "DIR/<name>.json (stable, t_end, status, parameters, metrics, latencies, "
                    "versions, wall time) and DIR/<name>.png (the paper's layout).",
        epilog="examples:\n  wavecosim run fig13 --out out\n"
               "  wavecosim run wave-virtual-inertia-1 --set T_d=0.02 --set b=50",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("scenario", help="scenario name or alias, a .toml scenario file, or an "
                                      ".ssp package")
    run.add_argument("--out", default="out", help="output folder (default: out)")
    _run_options(run, "override a parameter, e.g. --set T_d=0.02 --set Kd=500,500,50")
    run.set_defaults(func=_cmd_run)
    ex = sub.add_parser(
        "export-ssp", help="write a scenario as an SSP 1.0 package (delays through delay-line FMUs)",
        description="Write a scenario as an SSP 1.0 package: SystemStructure.ssd, the FMUs under "
                    "resources/, parameter values bound in the SSD, the OSP fixed-step "
                    "annotation, documentation/index.html. Every delayed connection goes "
                    "through a delay-line FMU, shortened by what the target stepping scheme "
                    "adds (jacobi: libcosim, fmpy.ssp; gauss-seidel: this master).",
        epilog="examples:\n  wavecosim export-ssp fig13 --out fig13.ssp\n"
               "  wavecosim export-ssp fig13 --scheme gauss-seidel --set T_d=0.02",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ex.add_argument("scenario", help="scenario name or alias")
    ex.add_argument("--out", default=None, help="the .ssp file (default: <scenario>.ssp)")
    ex.add_argument("--scheme", choices=("jacobi", "gauss-seidel"), default="jacobi",
                    help="stepping scheme of the engine it is meant for (default: jacobi)")
    ex.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter")
    ex.add_argument("--fmus", metavar="DIR", default=None, help="folder of the built FMUs")
    ex.add_argument("--quiet", action="store_true", help="print nothing but errors")
    ex.set_defaults(func=_cmd_export_ssp)
    rep = sub.add_parser(
        "reproduce", help="run every paper scenario through FMUs; figures, metrics, report.html",
        description="Build the FMUs if needed, run every scenario through them, and write the "
                    "paper's Figs. 7-14 (fig7.png ... fig14.png), metrics.csv and metrics.md, "
                    "each run's CSV/JSON/PNG, and a self-contained report.html.",
        epilog="examples:\n  wavecosim reproduce --out out\n"
               "  wavecosim reproduce --out short --set stop=0.2",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    rep.add_argument("--out", default="out", help="output folder (default: out)")
    _run_options(rep, "override a parameter in every scenario")
    rep.set_defaults(func=_cmd_reproduce)
    val = sub.add_parser(
        "validate", help="validate built FMUs (fmpy); exit status = number of problems",
        description="Validate FMUs with fmpy's validator and list every problem; the exit "
                    "status is the number of problems found (0: all valid).",
        epilog="examples:\n  wavecosim validate\n  wavecosim validate build/fmus/c1.fmu",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    val.add_argument("fmu", nargs="*", help="FMU files (default: every FMU in build/fmus)")
    val.add_argument("--fmus", metavar="DIR", default=None, help="folder of the FMUs")
    val.add_argument("--quiet", action="store_true", help="print only problems")
    val.set_defaults(func=_cmd_validate)
    from .sweep import add_commands
    add_commands(sub)
    be = sub.add_parser(
        "bench", help="benchmark this master against libcosim, fmpy.ssp and the raw FMI floor",
        description="Time the Section VI scenario (2 s simulated, every output recorded) with "
                    "this master (FMUs, in-process), libcosim and fmpy.ssp on the exported SSP, "
                    "and a bare loop of the raw FMI calls, each run in its own process, "
                    "interleaved; check the results agree; print and write the table.",
        epilog="example:\n  wavecosim bench --repeat 3 --out bench.json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    from .options import add_bench_options
    add_bench_options(be)
    be.set_defaults(func=_cmd_bench)
    return ap


def main(argv=None) -> int:
    import warnings

    from ...fmus.build import BuildError
    from ...plant import ParameterError
    from ..errors import CosimError
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.debug:   # one line per warning, e.g. a hidden sample of latency under Jacobi
        warnings.formatwarning = lambda message, *a, **k: f"wavecosim: warning: {message}\n"
    try:
        return args.func(args)
    except (ParameterError, CosimError, BuildError, ValueError, OSError) as exc:
        if args.debug:
            raise
        print(f"wavecosim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        if getattr(exc, "result", None) is None:      # else the message was already printed
            print("wavecosim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())

"""The ``sweep`` and ``critical-delay`` sub-commands of ``wavecosim`` (registered by
:func:`add_commands`); the work is done by :func:`.sweep.sweep` and
:func:`.critical_delay.critical_delay`.

Exit codes as for every command: 0 done, 1 a critical-delay run failed, 2 bad input (raised as
``ValueError`` or a project error before anything runs, printed by the CLI as one line).
"""

from __future__ import annotations

import argparse
import json
import os
import textwrap
import time
from dataclasses import asdict
from pathlib import Path

from ....controllers import LINK_PLACEMENTS as PLACEMENTS
from ...files import atomic_write
from ...result import strict_json
from .options import add_figures_option, add_flavour_option, parse_overrides

__all__ = ["add_commands"]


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
    add_flavour_option(p, "the runs use")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _cmd_sweep(args) -> int:
    from ..studies.grid import parse_grid
    from ..studies.sweep import SUMMARY_NAME, sweep   # the sweep machinery (Dask, plots) only when used
    axes = [parse_grid(g) for g in args.grid]
    summary = sweep(args.scenario, axes, args.out, fixed=parse_overrides(args.set),
                    workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                    fmu_dir=args.fmus, quiet=args.quiet, plots=args.figures != "none")
    if not args.quiet:
        print(f"sweep {summary['scenario']}: {summary['rows']} of {summary['points']} points "
              f"({summary['run']} run now, {summary['skipped']} already done): "
              f"{summary['converged']} converged, {summary['not_converged']} not converged, "
              f"{summary['diverged']} diverged, {summary['failed']} failed; {summary['where']}, {summary['wall_time']:.1f} s; "
              f"wrote {summary['csv']}, {Path(args.out) / SUMMARY_NAME} and "
              f"{len(summary.get('plots', []))} plots")
    return 0


def _cmd_critical_delay_file(args, fixed: dict) -> int:
    """``critical-delay FILE.toml`` for a system written out component by component: the
    linearized scan over its ``--delay-parameter``, no runs."""
    from ..studies.critical_delay import NO_RUNS
    from ..studies.linear_scan import file_linear_scan
    from ..studies.sweep import jsonable
    if args.runs_only:
        raise ValueError(f"{args.scenario}: --runs-only: {NO_RUNS}")
    if args.placement:
        raise ValueError(f"{args.scenario}: --placement applies to the reference law (3) of a "
                         f"named scenario")
    lo, hi = args.between
    t0 = time.perf_counter()
    scan = file_linear_scan(args.scenario, lo, hi, parameter=args.delay_parameter, fixed=fixed,
                            fmu_dir=args.fmus)
    scan_time = time.perf_counter() - t0
    report = {"scenario": Path(args.scenario).stem, "file": str(args.scenario),
              "parameter": args.delay_parameter, "fixed": jsonable(fixed), "between": [lo, hi],
              "linearized": [scan.as_dict()], "linearized_wall_time": scan_time,
              "runs": {"wall_time": 0.0, "searches": [], "skipped": NO_RUNS}}
    if _write_report(args, report):
        print(scan.describe())
        print(f"  ({NO_RUNS})")
    return 0


def _write_report(args, report: dict) -> bool:
    """critical-delay's report into ``--out``/critical_delay.json and, with ``--json``, on
    stdout; whether the text is still to be printed (neither --json nor --quiet)."""
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write(out / "critical_delay.json",
                     lambda f: json.dump(strict_json(report), f, indent=1, default=str))
    if args.json:
        print(json.dumps(strict_json(report), indent=1, default=str))
        return False
    return not args.quiet


def _cmd_critical_delay(args) -> int:
    from ..studies.critical_delay import critical_delay, describe_searches, search_placements
    from ..studies.sweep import jsonable
    from ..studies.linear_scan import linear_scans
    from ..system.scenarios import find_scenario
    fixed = parse_overrides(args.set)
    if args.scenario.endswith(".toml"):    # a scenario file: its system, or its base scenario
        from ..studies.critical_delay import file_target
        base, fixed = file_target(args.scenario, args.delay_parameter, fixed, fmu_dir=args.fmus)
        if base is None:
            return _cmd_critical_delay_file(args, fixed)
        scen = find_scenario(base)
    elif args.delay_parameter != "T_d":
        raise ValueError(f"--delay-parameter {args.delay_parameter}: a named scenario is "
                         f"searched over T_d (the option names the delay of a scenario file)")
    else:
        scen = find_scenario(args.scenario)
    checked = search_placements(scen, args.placement, fixed)     # before anything runs
    placements = None if scen.kind == "wave" else checked
    lo, hi = args.between
    if args.linear_only and args.runs_only:
        raise ValueError("--linear-only and --runs-only exclude each other")
    scans, scan_time, scan_where = [], 0.0, None
    if not args.runs_only:
        from ..studies.linear_scan import default_scan_workers
        workers = args.workers
        if workers is None and args.scheduler is None:
            workers = default_scan_workers(scen.name, checked, lo, hi, fixed)
        t0 = time.perf_counter()
        scans = linear_scans(scen.name, checked, lo, hi, fixed=fixed, workers=workers,
                             scheduler=args.scheduler, every=args.every)
        scan_time = time.perf_counter() - t0
        scan_where = (f"scheduler {args.scheduler}" if args.scheduler else
                      "serial (in this process)" if workers == 0 else
                      f"local Dask cluster ({workers} worker processes)")
    searches, elapsed = [], 0.0
    if not args.linear_only:
        workers = args.workers
        if workers is None and args.scheduler is None:
            workers = min(os.cpu_count() or 1, 1 if scen.kind == "wave" else len(placements))
            workers = 0 if workers == 1 else workers   # one search at a time: no cluster needed
        t0 = time.perf_counter()
        searches = critical_delay(scen.name, placements, args.between, fixed=fixed,
                                  workers=workers, scheduler=args.scheduler, fmu_dir=args.fmus,
                                  linearized={s.placement: s.critical for s in scans})
        elapsed = time.perf_counter() - t0
    report = {"scenario": scen.name, "fixed": jsonable(fixed), "between": [lo, hi],
              "linearized": [s.as_dict() for s in scans], "linearized_wall_time": scan_time,
              "linearized_executor": scan_where, "linearized_kernel": _count_kernel(),
              "runs": {"wall_time": elapsed,
                       "searches": [asdict(s) for s in searches]}}
    if _write_report(args, report):
        print("\n".join(s.describe() for s in scans))
        if scans:
            print(f"  (linearized: {scan_time:.1f} s in all; "
                  + "; ".join(f"{s.placement or 'wave loop'}: {s.describe_paths()}"
                              for s in scans)
                  + f"; growing modes counted in {_count_kernel()}; {scan_where})")
        if searches:
            print(describe_searches(scen.name, searches, fixed, elapsed))
    return 1 if any(s.outcome == "failed" for s in searches) else 0


def _count_kernel() -> str:
    """Where the growing modes are counted: "C" (`cosim.linear_count`) or "numpy"."""
    from ...linear_count import kernel
    return kernel()


def _wrap(text: str) -> str:
    return textwrap.fill(text, 79)


def add_commands(subparsers) -> None:
    """Register the ``sweep`` and ``critical-delay`` sub-commands on an argparse subparsers."""
    raw = argparse.RawDescriptionHelpFormatter
    sw = subparsers.add_parser(
        "sweep", help="run a scenario over a parameter grid (serially or on Dask); CSV, plots",
        description=_wrap("Run one scenario at every point of a grid through the FMUs and write "
                    "DIR/sweep.csv (one row per point: grid values, status, stable, verdict, "
                    "t_end, settling time, overshoot, final errors, minimum channel energy, "
                    "wall time, error), DIR/summary.json, a map of the verdicts and heat maps "
                    "of the metrics over the first two axes. Rows are written as they finish; Ctrl-C keeps them and "
                    "--resume runs only the missing points. A grid value that is no whole "
                    "number of samples (e.g. a T_d not a multiple of dt) is refused before "
                    "anything runs; a point the scenario refuses otherwise (e.g. a K_c too "
                    "weak for q2bar) is a failed row."),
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
    add_figures_option(sw, "no map of the verdicts and no heat maps")
    _executor_options(sw, "the first points run here, the rest on one worker per core if "
                          "that is faster, its start-up included")
    sw.set_defaults(func=_cmd_sweep)

    cd = subparsers.add_parser(
        "critical-delay",
        help="the delays at which the loop converges (linearized), the run stops converging "
             "and diverges",
        description=_wrap("For each placement of law (3) (reference scenarios) or for the "
                    "wave-variable loop: first the linearization about the rest state at the "
                    "target at every whole number of samples of T_d in LO:HI (no monotonicity "
                    "assumed): the intervals where it converges and the first delay with a "
                    "growing mode; then, unless --linear-only, from the verdicts of the "
                    "scenario's own runs (FMUs, its stop time or --set stop=...), the smallest "
                    "T_d at which the run stops converging (its error envelope no longer "
                    "decays) and the smallest at which it diverges (a limit tripped). The "
                    "first is checked by two runs at the linearized critical delay and one "
                    "sample below, and bisected only if they disagree; the second is bisected "
                    "(assuming the verdict changes once). Exit status 1 if a run failed. A "
                    "scenario file (.toml) with [scenario] base is searched as that scenario; "
                    "one written out component by component (any FMUs among its components) "
                    "is scanned by its linearization only, over the [parameters] entry "
                    "--delay-parameter (default T_d), every whole step of the system."),
        epilog="examples:\n"
               "  wavecosim critical-delay fig8 --between 0:0.01\n"
               "  wavecosim critical-delay fig8 --placement law_on_c1 --set stop=16\n"
               "  wavecosim critical-delay fig13 --between 0.001:0.05\n"
               "  wavecosim critical-delay my-loop.toml --delay-parameter T_d --between 0:1",
        formatter_class=raw)
    cd.add_argument("scenario", help="scenario name or alias (see `wavecosim scenarios`), or a "
                                     ".toml scenario file")
    cd.add_argument("--delay-parameter", default="T_d", metavar="NAME",
                    help="a scenario file written out component by component: the [parameters] "
                         "entry that holds the delay searched (default T_d)")
    cd.add_argument("--between", type=_between, default=(0.0, 0.05), metavar="LO:HI",
                    help="delay range in seconds (default: 0:0.05)")
    cd.add_argument("--placement", action="append", choices=PLACEMENTS,
                    help="placement of law (3) to search (repeatable; default: all three)")
    cd.add_argument("--out", default=None, metavar="DIR",
                    help="also write DIR/critical_delay.json")
    cd.add_argument("--json", action="store_true", help="print the numbers as JSON")
    cd.add_argument("--every", type=int, default=1, metavar="K",
                    help="linearize every K-th sample of the range only, then each sample "
                         "between the last converging one and the first with a growing mode "
                         "(default 1: every sample; for costly linearizations, e.g. the "
                         "spatial robots)")
    cd.add_argument("--linear-only", action="store_true",
                    help="only the linearized scan, no runs")
    cd.add_argument("--runs-only", action="store_true",
                    help="only the runs, no linearization (the first threshold is then "
                         "bisected too)")
    _executor_options(cd, "one per core for the linearized scan; for the runs one per "
                          "placement searched, at most the number of cores, serial for a "
                          "single search")
    cd.set_defaults(func=_cmd_critical_delay)

"""The ``atlas`` sub-command of ``wavecosim`` (registered by :func:`add_commands`); the work is
done by :func:`..studies.atlas.atlas`.

Exit codes as for every command: 0 done (points that could not be linearized are rows saying
so), 2 bad input (an unknown parameter, a malformed axis or range, raised before anything runs
and printed by the CLI as one line).
"""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

from .options import parse_overrides
from .sweep_commands import _between

__all__ = ["add_commands"]


def _cmd_atlas(args) -> int:
    from ..studies.atlas import SUMMARY_NAME, atlas
    summary = atlas(args.scenario, args.grid, args.out, between=args.between, every=args.every,
                    fixed=parse_overrides(args.set), workers=args.workers,
                    scheduler=args.scheduler, resume=args.resume, quiet=args.quiet)
    if not args.quiet:
        ms = lambda v: "-" if v is None else f"{v * 1e3:.1f} ms"
        lo, hi = summary["between"]
        print(f"atlas {summary['scenario']}: {summary['rows']} of {summary['points']} points "
              f"({summary['run']} scanned now, {summary['skipped']} already done), delays "
              f"{lo * 1e3:g}-{hi * 1e3:g} ms every {summary['every']} samples then bisected: "
              f"{summary['stable_throughout']} converge over the whole range"
              + (f", critical delay {ms(summary['critical_min'])} to "
                 f"{ms(summary['critical_max'])} elsewhere; "
                 if summary['critical_min'] is not None else "; ")
              + f"{summary['several_intervals']} with several intervals of convergence; "
              f"{summary['own_diverges']} grow at the scenario's T_d = "
              f"{summary['own_delay'] * 1e3:g} ms; {summary['failed']} failed; "
              f"{summary['where']}, {summary['wall_time']:.1f} s; wrote {summary['csv']}, "
              f"{Path(args.out) / SUMMARY_NAME} and {len(summary.get('plots', []))} maps")
    return 0


def add_commands(subparsers) -> None:
    """Register the ``atlas`` sub-command on an argparse subparsers."""
    ap = subparsers.add_parser(
        "atlas", help="the linearized stability over a gain grid and a delay range: "
                      "critical delays, intervals, maps",
        description=textwrap.fill(
            "For every point of a grid of gains: the linearization about the rest state at "
            "the target at every K-th whole number of samples of T_d in LO:HI, each change "
            "of verdict then bisected to one sample (no monotonicity assumed: every interval "
            "where the loop converges is reported), the critical delay (the first delay with "
            "a growing mode), and the growth rate and frequency of the dominant mode at the "
            "scenario's own T_d. Writes DIR/atlas.csv (one row per point, written as points "
            "finish; Ctrl-C keeps them and --resume scans only the missing ones), "
            "DIR/atlas.json and two maps: the critical delay in colour with contours (the "
            "scenario's own delay a red contour) and the growth rate at the scenario's delay. "
            "A vector parameter is gridded as a scale of the scenario's vector (Kd*=0.5:2:4) "
            "or by one component (Kd[2]=20:200:4).", 79),
        epilog="examples:\n"
               "  wavecosim atlas fig13 --grid b=5:50:20 --grid K=300:3000:20\n"
               "  wavecosim atlas fig9 --grid b=5:50:4 --grid M_v=0.001,0.01,0.1,1 "
               "--between 0:0.02\n"
               "  wavecosim atlas fig8 --grid 'Kd*=0.25:2:8' --grid 'Dd*=0.25:2:8' "
               "--between 0:0.01 --every 1\n"
               "  wavecosim atlas fig13 --grid b=5:50:20 --grid K=300:3000:20 --resume\n"
               "  wavecosim atlas fig13 --grid b=5,20,50 --scheduler tcp://127.0.0.1:8786",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario name or alias (see `wavecosim scenarios`)")
    ap.add_argument("--grid", action="append", required=True, metavar="NAME=VALUES",
                    help="a grid axis: a comma list (b=5,10,20) or start:stop:count, "
                         "inclusive (K=300:3000:20); NAME*=... scales a vector parameter of "
                         "the scenario, NAME[i]=... sets its component i; repeat for more "
                         "axes (the maps show the first two)")
    ap.add_argument("--between", type=_between, default=(0.0, 0.05), metavar="LO:HI",
                    help="delay range in seconds (default: 0:0.05)")
    ap.add_argument("--every", type=int, default=None, metavar="K",
                    help="linearize every K-th sample of the range, then bisect each change "
                         "of verdict to one sample (default: about 11 samples over the "
                         "range, every 5 ms of 0-50 ms; 1: every sample)")
    ap.add_argument("--out", default="atlas", metavar="DIR",
                    help="output folder (default: atlas)")
    ap.add_argument("--resume", action="store_true",
                    help="keep the rows of an existing DIR/atlas.csv, scan only missing points")
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--workers", type=int, metavar="N", default=None,
                       help="worker processes of an embedded local Dask cluster (default: the "
                            "first point here, the rest on one worker per core if that is "
                            "faster); 0 runs serially in this process")
    group.add_argument("--scheduler", metavar="ADDR", default=None,
                       help="run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="override a parameter at every point (--set T_d=0.02: the delay the "
                         "growth rate is given at)")
    ap.add_argument("--quiet", action="store_true", help="print nothing but errors")
    ap.set_defaults(func=_cmd_atlas)

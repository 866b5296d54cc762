"""``wavecosim`` command line: the parser, and the exit codes of every sub-command.

Exit codes: 0 the run completed or was stopped as unstable (a result, written); 1 a component
failed during the run (results so far written, marked incomplete); 2 bad input (unknown
scenario or parameter, malformed scenario file, a file that is not an FMU, ...): one line on
stderr, ``--debug`` for the traceback; 130 interrupted. ``validate`` exits with the number of
problems it found.

The sub-commands live in `commands` (scenarios, parameters, build, validate, export-ssp, bench,
animate),
`runs` (run, reproduce), `sweep_commands` (sweep, critical-delay) and `atlas_commands` (atlas).
"""

from __future__ import annotations

import argparse
import os
import sys

__all__ = ["main", "build_parser"]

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
  wavecosim stability fig8
  wavecosim critical-delay fig8 --between 0:0.05
  wavecosim atlas fig13 --grid b=5:50:20 --grid K=300:3000:20
  wavecosim bench
  wavecosim animate out/fig8.csv --speed 0.1
"""


def build_parser() -> argparse.ArgumentParser:
    from . import commands, runs
    from .atlas_commands import add_commands as add_atlas_commands
    from .sweep_commands import add_commands as add_sweep_commands
    ap = argparse.ArgumentParser(
        prog="wavecosim", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Co-simulation of a robot controlled by two computers over a delayed link "
                    "(wave variables, Ott/Artigas/Preusche).", epilog=EXAMPLES)
    ap.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add in (commands.add_scenarios, commands.add_build, commands.add_parameters,
                runs.add_run, commands.add_export_ssp, runs.add_reproduce,
                commands.add_validate, commands.add_stability, add_sweep_commands,
                add_atlas_commands,
                commands.add_bench, commands.add_animate):
        add(sub)
    return ap


def main(argv=None) -> int:
    import warnings

    from ....fmus.build import BuildError
    from ....parameters import ParameterError
    from ...errors import CosimError
    from .options import fmu_source
    parser = build_parser()
    args = parser.parse_args(argv)
    if hasattr(args, "flavour") and hasattr(args, "fmus") and args.func.__name__ != "cmd_bench":
        args.fmus = fmu_source(args)    # --fmus DIR and/or --flavour: where the FMUs come from
    if not args.debug:   # one line per warning, e.g. a hidden sample of latency under Jacobi
        # (a warning class's `label` names it otherwise, e.g. "note": PerSampleLoopNote)
        warnings.formatwarning = lambda message, category, *a, **k: (
            f"wavecosim: {getattr(category, 'label', 'warning')}: {message}\n")
    try:
        return args.func(args)
    except BrokenPipeError:       # the reader went away (`wavecosim scenarios | head`): quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())          # no second error when Python flushes
        return 141                                     # 128 + SIGPIPE, as a shell tool would
    except (ParameterError, CosimError, BuildError, ValueError, OSError) as exc:
        if args.debug:
            raise
        print(f"wavecosim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        if getattr(exc, "result", None) is None:      # else the message was already printed
            print("wavecosim: interrupted", file=sys.stderr)
        return 130

"""What every sub-command shares: parsing of command-line values, the house style of a
sub-command, and the option groups several commands take (their choices derived from the
declarations)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

__all__ = ["parse_value", "parse_overrides", "positive", "add_command", "add_run_options",
           "add_checkpoint_options", "add_bench_options", "add_flavour_option",
           "add_old_flavour_spellings", "fmu_source", "add_figures_option", "add_results_option",
           "FIGURES", "RESULT_FORMATS"]


def parse_value(text: str):
    """One value: an int, a float, or else the text itself (e.g. a placement name)."""
    text = text.strip()
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_overrides(pairs) -> dict:
    """``--set NAME=VALUE`` pairs; a comma list gives a vector (``Kd=500,500,50``)."""
    out = {}
    for pair in pairs or ():
        if "=" not in pair:
            raise ValueError(f"--set expects name=value, got {pair!r}")
        name, value = (s.strip() for s in pair.split("=", 1))
        out[name] = ([parse_value(x) for x in value.split(",") if x.strip()] if "," in value
                     else parse_value(value))
    return out


def add_command(subparsers, name: str, *, help: str, description: str,
                examples: Sequence[str]) -> argparse.ArgumentParser:
    """A sub-command in the house style: a one-line help, a description, and examples."""
    epilog = ("example:\n" if len(examples) == 1 else "examples:\n") + "\n".join(
        f"  {e}" for e in examples)
    return subparsers.add_parser(name, help=help, description=description, epilog=epilog,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)


class _Renamed(argparse.Action):
    """An option that was renamed: refused, with the new spelling in the message."""

    def __init__(self, option_strings, dest, new: str, **kwargs):
        self.new = new
        super().__init__(option_strings, dest, help=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        shown = option_string + (f" {values}" if isinstance(values, str) else "")
        new = self.new(values) if callable(self.new) else self.new
        parser.error(f"{shown} is now spelled {new}")


def add_old_flavour_spellings(p: argparse.ArgumentParser) -> None:
    """``--shell native|pythonfmu|compiled`` and ``--native``, refused with their new names."""
    new = {"native": "--flavour python", "pythonfmu": "--flavour python --pythonfmu-binary",
           "compiled": "--flavour compiled"}
    p.add_argument("--shell", action=_Renamed, dest="old_shell", metavar="SHELL",
                   new=lambda v: new.get(v, "--flavour python|compiled"))
    p.add_argument("--native", action=_Renamed, dest="old_native", nargs=0,
                   new="--flavour compiled")


def add_flavour_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--flavour python|compiled``: which FMUs ``what`` uses (default: the run flavour)."""
    from ....fmus.build import FLAVOURS, RUN_FLAVOUR, managed_root
    p.add_argument("--flavour", choices=FLAVOURS, default=None,
                   help=f"the FMUs {what}: 'compiled' (the equations in C) or 'python' (the "
                        f"Python core behind wavecosim's FMI shell); default {RUN_FLAVOUR} "
                        f"(in {managed_root(RUN_FLAVOUR).as_posix()}, the other in "
                        f"{managed_root(FLAVOURS[FLAVOURS.index(RUN_FLAVOUR) - 1]).as_posix()}"
                        "), built when missing or out of date; with --fmus: FMUs of another "
                        "flavour there are refused")
    add_old_flavour_spellings(p)


def fmu_source(args):
    """Where a command's FMUs come from: ``--fmus DIR`` as given, or the managed folder of
    ``--flavour`` (a `fmus.build.FmuSource`), or None (the run flavour's managed folder)."""
    from ....fmus.build import FmuSource
    if getattr(args, "flavour", None) is None or isinstance(args.fmus, FmuSource):
        return args.fmus        # (`cli.main` has made it the source already)
    return FmuSource(args.fmus, args.flavour)


def add_run_options(p: argparse.ArgumentParser, set_help: str) -> None:
    """The options of every command that runs scenarios: --backend, --fmus, --flavour, --set,
    --quiet."""
    from ....fmus.build import DEFAULT_DIR
    from ..system.scenarios import BACKENDS
    p.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0],
                   help="components as FMUs (default) or as the same blocks in-process")
    p.add_argument("--fmus", metavar="DIR", default=None,
                   help=f"folder of the built FMUs (default: {DEFAULT_DIR.as_posix()}, built "
                        "when missing or out of date)")
    add_flavour_option(p, "the run uses")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help=set_help)
    p.add_argument("--quiet", action="store_true",
                   help="print nothing but errors (no progress bar)")


def _seconds(text: str) -> float:
    value = float(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"expected a number of seconds >= 0, got {text!r}")
    return value


def positive(kind, what: str):
    """An argparse type: a ``kind`` > 0, else an error saying ``what`` was expected."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not value > 0:
            raise argparse.ArgumentTypeError(f"expected {what} > 0, got {text!r}")
        return value
    return parse


def add_checkpoint_options(p: argparse.ArgumentParser) -> None:
    """--checkpoint-every and --resume (see `cosim.app.cli.checkpoints`)."""
    p.add_argument("--checkpoint-every", metavar="SECONDS", type=_seconds, default=None,
                   help="write DIR/<name>.checkpoint every SECONDS of wall-clock time (and on "
                        "Ctrl-C); removed when the run ends")
    p.add_argument("--resume", action="store_true",
                   help="continue from DIR/<name>.checkpoint (refused if it is of another "
                        "scenario, parameters, backend or sources); the results equal the "
                        "uninterrupted run's")


#: ``--figures``: every figure and animation, or none.
FIGURES = ("all", "none")
#: ``--results``: the formats of each run's table.
RESULT_FORMATS = ("csv", "parquet")


def add_figures_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--figures all|none``; ``what`` says what ``none`` leaves out."""
    p.add_argument("--figures", choices=FIGURES, default="all",
                   help=f"all (default) or none: {what}; matplotlib is then not imported")


def _formats(text: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    bad = [n for n in names if n not in RESULT_FORMATS]
    if bad or not names:
        raise argparse.ArgumentTypeError(
            f"expected a comma list of {', '.join(RESULT_FORMATS)}, got {text!r}")
    return names


def add_results_option(p: argparse.ArgumentParser) -> None:
    """``--results csv[,parquet]``: the formats each run's table is written in."""
    p.add_argument("--results", type=_formats, default=("csv",), metavar="FORMAT[,FORMAT]",
                   help="the formats of each run's table: csv (default), parquet "
                        "(DIR/<name>.parquet: the same columns, float64 exact; needs pyarrow, "
                        "the optional extra wavecosim[parquet]) or csv,parquet")


def add_bench_options(ap) -> None:
    """The benchmark's options (``wavecosim bench`` and ``benchmarks/compare.py``)."""
    ap.add_argument("--stop", type=float, default=2.0, help="simulated time (default 2 s)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per engine (default 3)")
    ap.add_argument("--fmus", default=None,
                    help="folder of the Python flavour's built FMUs (default: built afresh)")
    ap.add_argument("--flavour", choices=("python", "compiled"), default=None,
                    help="only the engines on that flavour's FMUs (and the in-process run), "
                         "their ratios to ours on them and the targets among them; no sweep "
                         "and no long run, which compare or use both (default: both flavours)")
    ap.add_argument("--out", default="bench.json", help="JSON file (default bench.json)")
    ap.add_argument("--skip-long", action="store_true", help="skip the 60 s memory run")
    ap.add_argument("--skip-sweep", action="store_true",
                    help="skip the 100-point sweep on both flavours of FMUs")
    ap.add_argument("--skip-linear", action="store_true",
                    help="skip the linearized scan of critical-delay fig8")
    ap.add_argument("--skip-spatial", action="store_true",
                    help="skip the spatial section (the mobile manipulator's Section VI on "
                         "each flavour's FMUs and the MuJoCo calls its steps need, alone)")
    ap.add_argument("--skip-atlas", action="store_true",
                    help="skip the atlas of the Section VI loop (b x K over 0-50 ms; minutes "
                         "long, part of the long stage: --skip-long skips it too)")
    ap.add_argument("--skip-cli", action="store_true",
                    help="skip the command line's timing (a run's phases in a fresh process, "
                         "run --figures none, reproduce --scenarios planar)")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")

"""What every sub-command shares: parsing of command-line values, the house style of a
sub-command, and the option groups several commands take (their choices derived from the
declarations)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

__all__ = ["parse_value", "parse_overrides", "positive", "add_command", "add_run_options",
           "add_checkpoint_options", "add_bench_options"]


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


def add_run_options(p: argparse.ArgumentParser, set_help: str) -> None:
    """The options of every command that runs scenarios: --backend, --fmus, --set, --quiet."""
    from ...fmus.build import DEFAULT_DIR
    from .scenarios import BACKENDS
    p.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0],
                   help="components as FMUs (default) or as the same blocks in-process")
    p.add_argument("--fmus", metavar="DIR", default=None,
                   help=f"folder of the built FMUs (default: {DEFAULT_DIR.as_posix()}, built "
                        "when missing or out of date)")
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
    """--checkpoint-every and --resume (see `cosim.app.checkpoints`)."""
    p.add_argument("--checkpoint-every", metavar="SECONDS", type=_seconds, default=None,
                   help="write DIR/<name>.checkpoint every SECONDS of wall-clock time (and on "
                        "Ctrl-C); removed when the run ends")
    p.add_argument("--resume", action="store_true",
                   help="continue from DIR/<name>.checkpoint (refused if it is of another "
                        "scenario, parameters, backend or sources); the results equal the "
                        "uninterrupted run's")


def add_bench_options(ap) -> None:
    """The benchmark's options (``wavecosim bench`` and ``benchmarks/compare.py``)."""
    ap.add_argument("--stop", type=float, default=2.0, help="simulated time (default 2 s)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per engine (default 3)")
    ap.add_argument("--fmus", default=None, help="folder of built FMUs (default: built afresh)")
    ap.add_argument("--out", default="bench.json", help="JSON file (default bench.json)")
    ap.add_argument("--skip-long", action="store_true", help="skip the 60 s memory run")
    ap.add_argument("--skip-sweep", action="store_true",
                    help="skip the 100-point sweep on both flavours of FMUs")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")

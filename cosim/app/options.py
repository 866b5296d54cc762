"""Parsing of command-line values, shared by every sub-command."""

from __future__ import annotations

__all__ = ["parse_value", "parse_overrides", "add_bench_options"]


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


def add_bench_options(ap) -> None:
    """The benchmark's options (``wavecosim bench`` and ``benchmarks/compare.py``)."""
    ap.add_argument("--stop", type=float, default=2.0, help="simulated time (default 2 s)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per engine (default 3)")
    ap.add_argument("--fmus", default=None, help="folder of built FMUs (default: built afresh)")
    ap.add_argument("--out", default="bench.json", help="JSON file (default bench.json)")
    ap.add_argument("--skip-long", action="store_true", help="skip the 60 s memory run")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")

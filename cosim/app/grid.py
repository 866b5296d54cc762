"""The grid of a sweep: ``--grid NAME=VALUES`` axes, their points, and checks made before any run.

An axis is a comma list (``b=5,10,20``; numbers or words such as placements) or an inclusive
range ``start:stop:count``. The grid is
the product of the axes, the last varying fastest: that is the order of the rows in
``sweep.csv``. Grid values are compared by :func:`point_key` (numbers by value, so ``0``, ``0.0``
and ``0e0`` are one point), which is how a resumed sweep finds the points it already has.

Before anything runs, :func:`check_axes` refuses axes given twice or also ``--set`` and unknown
parameter names.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, Mapping, Sequence

from ...parameters import ParameterSet
from .options import parse_value

__all__ = ["parse_grid", "grid_points", "point_key", "point_key_value", "clean", "check_axes"]

def clean(x: float) -> float:
    """``x`` without the last-digit noise of linspace (0.006000000000000001 -> 0.006)."""
    return float(f"{x:.12g}")


def _linspace(start: float, stop: float, count: int) -> list[float]:
    if count == 1:
        return [clean(start)]
    return [clean(start + (stop - start) * i / (count - 1)) for i in range(count)]


def parse_grid(spec: str) -> tuple[str, list]:
    """One grid axis from ``NAME=VALUES``.

    ``VALUES`` is a comma list (``b=5,10,20``; numbers or words such as placements) or an
    inclusive range ``start:stop:count`` (``T_d=0:0.02:11`` gives 0, 0.002, ..., 0.02). Values
    are passed to the scenario as given (a ``T_d`` that is no whole number of samples becomes a
    failed row, not an error here).

    Raises
    ------
    ValueError
        A malformed spec, naming it: no ``=``, an empty name or value, a range that is not
        ``start:stop:count`` with numbers and ``count >= 2`` (or 1 with ``start == stop``),
        or a value listed twice.
    """
    if "=" not in spec:
        raise ValueError(f"--grid {spec!r}: expected NAME=VALUES, e.g. b=5,10,20 or "
                         f"T_d=0:0.02:11")
    name, values = (s.strip() for s in spec.split("=", 1))
    if not name.isidentifier():
        raise ValueError(f"--grid {spec!r}: {name!r} is not a parameter name")
    if not values:
        raise ValueError(f"--grid {spec!r}: no values after '='")
    if ":" in values:
        out = _parse_range(spec, values)
    else:
        items = [s.strip() for s in values.split(",")]
        if any(not s for s in items):
            raise ValueError(f"--grid {spec!r}: an empty value in the list")
        out = [parse_value(s) for s in items]
    keys = [point_key_value(v) for v in out]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ValueError(f"--grid {spec!r}: value {dup} is listed twice")
    return name, out


def _parse_range(spec: str, values: str) -> list[float]:
    """``start:stop:count`` of ``spec`` (see :func:`parse_grid`)."""
    parts = values.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"--grid {spec!r}: a range is start:stop:count with numbers "
                         f"start, stop and a whole count, e.g. T_d=0:0.02:11") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"--grid {spec!r}: start and stop must be finite")
    if count < 1 or (count == 1 and start != stop):
        raise ValueError(f"--grid {spec!r}: count = {count}; expected at least 2 values "
                         f"from {start:g} to {stop:g} (or 1 with start = stop)")
    return _linspace(start, stop, count)


def point_key_value(value) -> str:
    """How a grid value is compared (numbers by value: ``0``, ``0.0`` and ``0e0`` are one)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return repr(float(value))
    return str(value).strip()


def point_key(point: Mapping[str, Any], names: Sequence[str]) -> tuple[str, ...]:
    """The key of a grid point (CSV text or parsed values alike)."""
    return tuple(point_key_value(parse_value(v) if isinstance(v, str) else v)
                 for v in (point[n] for n in names))


def grid_points(axes: Sequence[tuple[str, Sequence]]) -> list[dict]:
    """Every point of the grid, the last axis varying fastest (the CSV's grid order)."""
    names = [n for n, _ in axes]
    return [dict(zip(names, combo)) for combo in itertools.product(*(v for _, v in axes))]


# -- checks before anything runs --------------------------------------------------------------

def check_axes(axes: Sequence[tuple[str, Sequence]], fixed: Mapping[str, Any],
               catalogue: ParameterSet) -> None:
    """Refuse a grid that cannot be swept as given, before anything runs.

    Parameters
    ----------
    axes : sequence of (name, values)
        The grid.
    fixed : mapping
        The ``--set`` values of every point.
    catalogue : ParameterSet
        The parameters a point may set (unknown names are refused with the closest ones).

    Raises
    ------
    ValueError
        No axis, an axis given twice or also in ``fixed``; :class:`ParameterError` for an
        unknown name.
    """
    if not axes:
        raise ValueError("a sweep needs at least one --grid NAME=VALUES")
    names = [n for n, _ in axes]
    for n in names:
        if names.count(n) > 1:
            raise ValueError(f"--grid {n}: the axis is given twice")
        if n in fixed:
            raise ValueError(f"{n} is both a --grid axis and a --set value")
    catalogue.check_names(dict.fromkeys(names, None))

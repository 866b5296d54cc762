"""The grid of a sweep: ``--grid NAME=VALUES`` axes, their points, and checks made before any run.

An axis is a comma list (``b=5,10,20``; numbers or words such as placements) or an inclusive
range ``start:stop:count`` (:class:`Linspace`, which remembers how it was written). The grid is
the product of the axes, the last varying fastest: that is the order of the rows in
``sweep.csv``. Grid values are compared by :func:`point_key` (numbers by value, so ``0``, ``0.0``
and ``0e0`` are one point), which is how a resumed sweep finds the points it already has.

Before anything runs, :func:`check_axes` refuses axes given twice or also ``--set``, unknown
parameter names, and an axis with values that are no whole number of sample periods ``dt``
(:func:`check_whole_samples`): such a grid would otherwise run as mostly failed rows. Which
parameters must be whole samples is not listed here; the scenario's own validation decides it.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, Callable, Mapping, Sequence

from ....parameters import ParameterError, ParameterSet, whole_multiple
from ..cli.options import parse_value

__all__ = ["sample_range", "Linspace", "parse_grid", "grid_points", "point_key", "point_key_value", "clean",
           "check_axes", "check_whole_samples", "fitting_counts", "SAMPLE_PERIOD"]

#: The declared sample period of every controller (``CONTROL_PARAMETERS``): what a delay must
#: be a whole number of.
SAMPLE_PERIOD = "dt"

_SHOWN = 3   # offending values named in a refusal


def sample_range(lo: float, hi: float, dt: float) -> tuple[int, int]:
    """The whole numbers of samples ``dt`` from ``lo`` to ``hi`` (seconds, both included) as
    ``(first, last)`` counts.

    Raises
    ------
    ValueError
        Naming the range (``--between LO:HI``): not ``0 <= lo <= hi``, or no whole sample in it.
    """
    if not (0.0 <= lo <= hi):
        raise ValueError(f"--between {lo:g}:{hi:g}: expected 0 <= lo <= hi (seconds)")
    n_lo, n_hi = math.ceil(lo / dt - 1e-9), math.floor(hi / dt + 1e-9)
    if n_lo > n_hi:
        raise ValueError(f"--between {lo:g}:{hi:g} holds no whole number of samples of "
                         f"dt = {dt:g} s")
    return n_lo, n_hi


def clean(x: float) -> float:
    """``x`` without the last-digit noise of linspace (0.006000000000000001 -> 0.006)."""
    return float(f"{x:.12g}")


class Linspace(list):
    """The values of a ``start:stop:count`` axis: a list that remembers the range it came from,
    so that a refusal can say which ``count`` would fit."""

    def __init__(self, start: float, stop: float, count: int):
        super().__init__(_linspace(start, stop, count))
        self.start, self.stop, self.count = start, stop, count

    def spec(self) -> str:
        """``start:stop:count`` as given (numbers to 6 digits)."""
        return f"{self.start:g}:{self.stop:g}:{self.count}"


def _linspace(start: float, stop: float, count: int) -> list[float]:
    if count == 1:
        return [clean(start)]
    return [clean(start + (stop - start) * i / (count - 1)) for i in range(count)]


def parse_grid(spec: str) -> tuple[str, list]:
    """One grid axis from ``NAME=VALUES``.

    ``VALUES`` is a comma list (``b=5,10,20``; numbers or words such as placements) or an
    inclusive range ``start:stop:count`` (``T_d=0:0.02:11`` gives 0, 0.002, ..., 0.02, as a
    :class:`Linspace`). Whether the values suit the scenario is checked later
    (:func:`check_axes`).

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


def _parse_range(spec: str, values: str) -> Linspace:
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
    return Linspace(start, stop, count)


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

Resolve = Callable[[Mapping[str, Any]], Mapping[str, Any]]


def check_axes(axes: Sequence[tuple[str, Sequence]], fixed: Mapping[str, Any],
               catalogue: ParameterSet, resolve: Resolve) -> None:
    """Refuse a grid that cannot be swept as given, before anything runs.

    Parameters
    ----------
    axes : sequence of (name, values)
        The grid.
    fixed : mapping
        The ``--set`` values of every point.
    catalogue : ParameterSet
        The parameters a point may set (unknown names are refused with the closest ones).
    resolve : callable
        The scenario's validation of one point's overrides (``fixed`` and the point's values),
        raising :class:`ParameterError`; see :func:`check_whole_samples`.

    Raises
    ------
    ValueError
        No axis, an axis given twice or also in ``fixed``; :class:`ParameterError` for an
        unknown name or values that are no whole number of samples.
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
    check_whole_samples(axes, fixed, resolve)


def check_whole_samples(axes: Sequence[tuple[str, Sequence]], fixed: Mapping[str, Any],
                        resolve: Resolve) -> None:
    """Refuse an axis with values that are no whole number of sample periods.

    A point counts as such when ``resolve`` refuses it naming one of the axes and accepts it
    once that axis's value is rounded to a whole number of the point's ``dt``: the scenario's
    own validation (today the delay ``T_d``) says which parameters are whole samples, not a
    list here. Points refused for any other reason (a value out of range, ...) are left to run
    as failed rows. Costs one ``resolve`` a point (about 30 us), three for an offending one.

    Raises
    ------
    ParameterError
        One line naming the axis, its first offending values and ``dt``, and what would fit:
        for a ``start:stop:count`` axis the nearest counts whose every point is whole, for a
        list the nearest whole values.
    """
    names = [n for n, _ in axes]
    bad: dict[str, dict[str, Any]] = {}     # axis -> {grid key: value} of offending values
    periods: set[float] = set()
    for point in grid_points(axes):
        overrides = {**fixed, **point}
        try:
            periods.add(float(resolve(overrides)[SAMPLE_PERIOD]))
            continue
        except ParameterError as exc:
            name = exc.parameter
        if name not in names:
            continue
        dt = _fractional_sample(overrides, name, resolve)
        if dt is not None:
            periods.add(dt)
            bad.setdefault(name, {})[point_key_value(point[name])] = point[name]
    for name, values in axes:
        if name in bad:
            raise ParameterError(_refusal(name, values, list(bad[name].values()),
                                          sorted(periods)),
                                 parameter=name, value=list(bad[name].values()), owner="sweep")


def _fractional_sample(overrides: Mapping[str, Any], name: str, resolve: Resolve
                       ) -> float | None:
    """``dt`` if ``overrides[name]`` is refused only for being no whole number of samples of
    it (the same point with that value rounded to whole samples is accepted), else None."""
    value = overrides[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    rest = {k: v for k, v in overrides.items() if k != name}
    try:
        dt = float(resolve(rest)[SAMPLE_PERIOD])
        if whole_multiple(value, dt)[0] is not None:
            return None
        resolve({**rest, name: clean(round(value / dt) * dt)})
    except (ParameterError, ZeroDivisionError):
        return None
    return dt


def _refusal(name: str, values: Sequence, bad: Sequence[float], periods: Sequence[float]) -> str:
    """The one-line message of :func:`check_whole_samples`."""
    where = f"--grid {name}={values.spec()}" if isinstance(values, Linspace) else f"--grid {name}"
    dts = ", ".join(f"{dt:g}" for dt in periods)
    shown = ", ".join(f"{v:g}" for v in bad[:_SHOWN]) + (", ..." if len(bad) > _SHOWN else "")
    verb = "is" if len(bad) == 1 else "are"
    return (f"{where}: {name} must be a whole number of sample periods dt = {dts} s, but "
            f"{len(bad)} of its {len(values)} values {verb} not ({shown}); "
            f"{_what_fits(values, bad[0], periods)}")


def _what_fits(values: Sequence, first_bad: float, periods: Sequence[float]) -> str:
    """For a range the nearest counts that fit; else (a list, or a range with an end that is
    not whole) the nearest whole values of the first offender."""
    if not isinstance(values, Linspace):
        return f"whole values nearest to {first_bad:g}: {_nearest_whole(first_bad, periods[0])}"
    counts = fitting_counts(values.start, values.stop, values.count, periods)
    if counts:
        return f"count {' or '.join(map(str, counts))} fits"
    for end, value in (("start", values.start), ("stop", values.stop)):
        if not _whole(value, periods):
            return (f"no count fits while {end} {value:g} is not whole (nearest: "
                    f"{_nearest_whole(value, periods[0])})")
    return "no count fits"


def _nearest_whole(value: float, dt: float) -> str:
    """The whole numbers of samples either side of ``value``, as text."""
    near = sorted({clean(math.floor(value / dt) * dt), clean(math.ceil(value / dt) * dt)})
    return " or ".join(f"{v:g}" for v in near)


def _whole(value: float, periods: Sequence[float]) -> bool:
    """Whether ``value`` is a whole number of samples of every one of ``periods``."""
    return all(whole_multiple(value, dt)[0] is not None for dt in periods)


def fitting_counts(start: float, stop: float, count: int, periods: Sequence[float]
                   ) -> list[int]:
    """The nearest counts below and above ``count`` (one or two) for which every point of
    ``start:stop:count`` is a whole number of each of ``periods``; empty if none.

    With ``start`` and ``stop`` whole, ``N`` samples apart, the points are whole exactly when
    ``count - 1`` divides ``N``: the candidates are the divisors, the nearest ones checked on
    the very values :class:`Linspace` gives (float noise included).
    """
    if start == stop or not (_whole(start, periods) and _whole(stop, periods)):
        return []
    samples = [round(abs(stop - start) / dt) for dt in periods]
    counts = [d + 1 for d in _divisors(samples[0]) if all(n % d == 0 for n in samples)]
    found = []
    for side in ([c for c in reversed(counts) if c < count], [c for c in counts if c > count]):
        fit = next((c for c in side
                    if all(_whole(v, periods) for v in _linspace(start, stop, c))), None)
        if fit is not None:
            found.append(fit)
    return found


def _divisors(n: int) -> list[int]:
    """The divisors of ``n >= 1``, ascending."""
    small = [d for d in range(1, math.isqrt(n) + 1) if n % d == 0]
    return sorted(set(small + [n // d for d in small]))

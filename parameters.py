"""Declared parameters: name, unit, meaning, default and valid range, written once.

Every parameter of the project is a :class:`Parameter`. Model constructors, the
scenario files, the command line and (later) the FMU variables all derive from
these declarations, so a range or a unit is stated in exactly one place and every
validation message is built from it.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

__all__ = ["Parameter", "ParameterError", "ParameterSet", "closest", "whole_multiple",
           "per_joint", "WHOLE_TOLERANCE"]


class ParameterError(ValueError):
    """A parameter value is missing, unknown, of the wrong shape or out of range.

    Attributes
    ----------
    parameter : str
        Name of the offending parameter.
    value : object
        The value that was given.
    owner : str
        What the parameter belongs to ("plant", "C#1", ...), may be empty.
    """

    def __init__(self, message: str, parameter: str = "", value: Any = None, owner: str = ""):
        super().__init__(message)
        self.parameter = parameter
        self.value = value
        self.owner = owner


#: Relative tolerance of "a whole number of steps/samples" everywhere in the project.
WHOLE_TOLERANCE = 1e-9


def whole_multiple(value: float, unit: float) -> tuple[int | None, float]:
    """``(n, value/unit)`` with ``n`` the whole number of ``unit`` in ``value``, or None when
    ``value/unit`` is farther than ``WHOLE_TOLERANCE * max(1, |n|)`` from one."""
    ratio = value / unit
    n = round(ratio)
    return (int(n) if abs(ratio - n) <= WHOLE_TOLERANCE * max(1, abs(n)) else None), ratio


def per_joint(value, count: int) -> list[float]:
    """A "joints" parameter's value (a float, or a tuple of one per joint) as a list of
    ``count`` floats."""
    if isinstance(value, (tuple, list)):
        if len(value) != count:
            raise ValueError(f"{len(value)} values for {count} joints")
        return [float(x) for x in value]
    return [float(value)] * count


def closest(name: str, candidates: Iterable[str], n: int = 3) -> list[str]:
    """Return up to ``n`` candidate names close to ``name`` (for error messages)."""
    candidates = list(candidates)
    found = difflib.get_close_matches(name, candidates, n=n, cutoff=0.5)
    if not found:
        lowered = name.lower()
        found = [c for c in candidates if lowered in c.lower() or c.lower() in lowered][:n]
    return found


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return repr(value)


@dataclass(frozen=True)
class Parameter:
    """One declared parameter.

    Parameters
    ----------
    name : str
        Identifier used everywhere (scenario keys, ``--set``, FMU variable names).
    unit : str
        SI unit, "" for dimensionless, "rad" for angles.
    doc : str
        One line on what it means.
    default : object
        Default value (a float, an int, a tuple of floats, or a string).
    low, high : float or None
        Bounds of every element; ``None`` means unbounded.
    low_open, high_open : bool
        Whether the bound itself is excluded (``low_open=True`` means ``> low``).
    kind : {"real", "int", "vector", "choice", "ints", "text", "joints"}
        "vector" is a tuple of reals, "ints" a tuple of integers, "choice" a string
        from ``choices``, "text" any string (a file name; "" for none), "joints" a real for
        every joint of a set or a tuple of reals, one per joint (validated as a float or as a
        tuple; :func:`per_joint` spreads it).
    size : int or None
        Required length of a vector, when fixed by the declaration itself.
    optional : bool
        ``None`` is a valid value (meaning given in ``doc``, e.g. "same as the plant").
    """

    name: str
    unit: str
    doc: str
    default: Any
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    kind: str = "real"
    choices: tuple[str, ...] = ()
    size: int | None = None
    optional: bool = False

    # -- description ------------------------------------------------------
    def range_text(self) -> str:
        """The valid range in words, e.g. ``b > 0`` or ``one of 'V', 'VI'``."""
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "text":
            return "a file name, or '' for none"
        name = self.name + ("[i]" if self.kind in ("vector", "ints") else "")
        parts = []
        if self.low is not None:
            parts.append(f"{_fmt(float(self.low))} {'<' if self.low_open else '<='} ")
        parts.append(name)
        if self.high is not None:
            parts.append(f" {'<' if self.high_open else '<='} {_fmt(float(self.high))}")
        if self.low is None and self.high is None:
            return f"{name} finite"
        text = "".join(parts)
        if self.low is not None and self.high is None:
            text = f"{name} {'>' if self.low_open else '>='} {_fmt(float(self.low))}"
        return text

    def describe(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        default = "none" if self.default is None else _fmt(self.default)
        return f"{self.name}{unit}: {self.doc} (default {default}; {self.range_text()})"

    def form(self, value: Any) -> str:
        """How a value of this parameter is laid out as variables: its kind, except a
        "joints" parameter, which is a "real" (one value for every joint) or a "vector" (one
        per joint) by the value given."""
        if self.kind != "joints":
            return self.kind
        return "vector" if isinstance(value, (tuple, list)) else "real"

    # -- validation -------------------------------------------------------
    def _error(self, value: Any, owner: str, why: str) -> ParameterError:
        where = f"{owner} " if owner else ""
        unit = f" {self.unit}" if self.unit and self.kind not in ("choice", "text") else ""
        return ParameterError(
            f"{where}parameter '{self.name}' ({self.doc}) = {_fmt(value)}{unit}: {why}",
            parameter=self.name, value=value, owner=owner)

    def _check_real(self, x: Any, value: Any, owner: str) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            try:
                x = float(x)
            except (TypeError, ValueError):
                raise self._error(value, owner, "expected a number") from None
        x = float(x)
        if not math.isfinite(x):
            raise self._error(value, owner, f"expected a finite number ({self.range_text()})")
        if self.low is not None and (x < self.low or (self.low_open and x == self.low)):
            raise self._error(value, owner, f"out of range, expected {self.range_text()}")
        if self.high is not None and (x > self.high or (self.high_open and x == self.high)):
            raise self._error(value, owner, f"out of range, expected {self.range_text()}")
        return x

    def validate(self, value: Any, owner: str = "", size: int | None = None) -> Any:
        """Return ``value`` coerced to its declared kind, or raise :class:`ParameterError`.

        ``size`` overrides the declared vector length (e.g. the number of links).
        """
        if self.optional and value is None:
            return None
        if self.kind == "choice":
            if value not in self.choices:
                near = closest(str(value), self.choices)
                hint = f" (did you mean {', '.join(repr(c) for c in near)}?)" if near else ""
                raise self._error(value, owner, f"expected {self.range_text()}{hint}")
            return value
        if self.kind == "text":
            if not isinstance(value, str):
                raise self._error(value, owner, f"expected {self.range_text()}")
            return value
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise self._error(value, owner, "expected a whole number")
            x = self._check_real(value, value, owner)      # finite and in range first
            if int(x) != x:
                raise self._error(value, owner, "expected a whole number")
            return int(x)
        if self.kind == "joints":
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                return self._check_real(value, value, owner)
            if isinstance(value, str) or not hasattr(value, "__iter__"):
                raise self._error(value, owner, "expected a number or a list of numbers "
                                                "(one per joint)")
            items = tuple(value)
            if size is not None and len(items) != size:
                raise self._error(value, owner, f"expected one number for every joint or "
                                                f"{size} values, got {len(items)}")
            if not items:
                raise self._error(value, owner, "expected at least one value")
            return tuple(self._check_real(x, value, owner) for x in items)
        if self.kind in ("vector", "ints"):
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                value = (value,)
            if isinstance(value, str) or not hasattr(value, "__iter__"):
                raise self._error(value, owner, "expected a list of numbers")
            items = tuple(value)
            need = size if size is not None else self.size
            if need is not None and len(items) != need:
                raise self._error(value, owner, f"expected {need} values, got {len(items)}")
            if not items:
                raise self._error(value, owner, "expected at least one value")
            if self.kind == "ints":
                out = []
                for x in items:
                    if isinstance(x, bool) or not isinstance(x, (int, float)):
                        raise self._error(value, owner, "expected whole numbers")
                    x = self._check_real(x, value, owner)    # finite and in range first
                    if int(x) != x:
                        raise self._error(value, owner, "expected whole numbers")
                    out.append(int(x))
                return tuple(out)
            return tuple(self._check_real(x, value, owner) for x in items)
        return self._check_real(value, value, owner)


class ParameterSet:
    """An ordered collection of declared parameters with defaults and validation."""

    def __init__(self, owner: str, parameters: Iterable[Parameter]):
        self.owner = owner
        self._params: dict[str, Parameter] = {}
        for p in parameters:
            if p.name in self._params:
                raise ValueError(f"parameter {p.name!r} declared twice in {owner}")
            self._params[p.name] = p

    def __iter__(self):
        return iter(self._params.values())

    def __contains__(self, name: str) -> bool:
        return name in self._params

    def __getitem__(self, name: str) -> Parameter:
        return self._params[name]

    def names(self) -> tuple[str, ...]:
        return tuple(self._params)

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self}

    def check_names(self, values: Mapping[str, Any]) -> None:
        """Refuse any name that is not declared, naming the closest valid ones."""
        for name in values:
            if name not in self._params:
                near = closest(name, self._params)
                hint = f"; closest: {', '.join(near)}" if near else ""
                raise ParameterError(
                    f"unknown {self.owner} parameter '{name}'{hint}; valid: {', '.join(self._params)}",
                    parameter=name, value=values[name], owner=self.owner)

    def validate(self, values: Mapping[str, Any] | None = None,
                 sizes: Mapping[str, int] | None = None) -> dict[str, Any]:
        """Return a complete, validated parameter dict: defaults overridden by ``values``."""
        values = dict(values or {})
        self.check_names(values)
        sizes = sizes or {}
        out = {}
        for p in self:
            out[p.name] = p.validate(values.get(p.name, p.default), self.owner, sizes.get(p.name))
        return out

    def merged(self, other: "ParameterSet", owner: str | None = None) -> "ParameterSet":
        """A new set holding this set's parameters followed by ``other``'s."""
        return ParameterSet(owner or self.owner, list(self) + list(other))

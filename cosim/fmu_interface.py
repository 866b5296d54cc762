"""What an FMU exchanges, read from its model description (FMI 2.0 or 3.0): its inputs, outputs
and parameters as scalar ports with their types (`cosim.variable_types`), value references,
start values and declared ranges, and how to set and get them in batches.

An FMI 3.0 array is one port per element, named ``v[1]``, ``v[2]``... (``m[1,2]`` for two
dimensions, row-major, as FMI 3.0 serializes them); a batch sets or gets a whole array with its
one value reference. A value is checked against its variable (`check`): its type, its declared
``min``/``max``, and for an enumeration its declared items (a value may be given by item name).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

from .errors import ConfigurationError, closest_hint
from .variable_types import BINARY, FLOAT64, FMI2_TYPES, TYPES, VarType

__all__ = ["Port", "Interface", "read_interface", "FMI2_SETTERS", "FMI3_SETTERS"]

#: The fmpy method suffix that sets or gets each type (``set<X>`` / ``get<X>``)
FMI2_SETTERS = {"Float64": "Real", "Int32": "Integer", "Enumeration": "Integer",
                "Boolean": "Boolean", "String": "String"}
FMI3_SETTERS = {name: name for name in TYPES if name != "Enumeration"} | {"Enumeration": "Int64"}


@dataclass(frozen=True)
class Port:
    """One scalar of an FMU variable.

    Attributes
    ----------
    name : str
        The variable's name, with ``[i]`` (1-based, ``[i,j]`` for two dimensions) for an
        element of an array.
    type : VarType
    vr : int
        The variable's value reference (shared by an array's elements).
    variable : object
        fmpy's ModelVariable.
    start : object
        Its start value (checked, in the type's Python form), or None.
    low, high : number or None
        The declared ``min`` and ``max`` (numbers only).
    items : dict of str to int
        An enumeration's declared items (name -> value); empty for other types.
    """

    name: str
    type: VarType
    vr: int
    variable: object = field(repr=False, compare=False)
    start: object = None
    low: object = None
    high: object = None
    items: dict = field(default_factory=dict, compare=False)

    def check(self, value: object, who: str) -> object:
        """``value`` as this port's Python value (an enumeration item may be named), or
        ValueError naming ``who``, the value and the expected type or range."""
        if self.items and isinstance(value, str):
            if value not in self.items:
                raise ValueError(f"{who} = {value!r} is no item of its enumeration: expected "
                                 f"one of {', '.join(self.items)}"
                                 + closest_hint(value, list(self.items)))
            value = self.items[value]
        value = self.type.check(value, who)
        low, high = self.low, self.high
        if self.items and value not in self.items.values():
            named = ", ".join(f"{n} = {v}" for n, v in self.items.items())
            raise ValueError(f"{who} = {value} is no item of its enumeration ({named})")
        if (low is not None and value < low) or (high is not None and value > high):
            raise ValueError(f"{who} = {_shown(value)} is outside its declared range: expected "
                             f"{'' if low is None else f'{_shown(low)} <= '}{self.name}"
                             f"{'' if high is None else f' <= {_shown(high)}'}")
        return value


def _shown(x) -> str:
    """A number as a message shows it: a float in its shortest exact form (10, not 10.0)."""
    return f"{x:.17g}" if isinstance(x, float) else str(x)


@dataclass
class Interface:
    """The ports of an FMU (see the module docstring).

    Attributes
    ----------
    version : str
        "2.0" or "3.0".
    inputs, outputs : list of Port
        In model-description order (an array's elements in order).
    parameters : dict of str to Port
        Every settable variable that is no input: causality parameter (and FMI 3.0's
        structural parameters), by port name.
    arrays : dict of str to list of str
        Each array variable's element port names.
    """

    version: str
    inputs: list
    outputs: list
    parameters: dict
    arrays: dict

    @property
    def real_only(self) -> bool:
        """An FMI 2.0 FMU whose every input and output is Real (the fast path, and what the
        compiled loop can step)."""
        return self.version == "2.0" and all(
            p.type is FLOAT64 for p in itertools.chain(self.inputs, self.outputs))

    def setters(self) -> dict:
        return FMI2_SETTERS if self.version == "2.0" else FMI3_SETTERS

    def batches(self, ports: list) -> list[tuple[str, list[int], list[int]]]:
        """``(fmpy suffix, value references, port indices)`` per type: what one call per type
        sets or gets for ``ports`` (an array's value reference once, its elements in order)."""
        by_suffix: dict[str, tuple[list[int], list[int]]] = {}
        suffix = self.setters()
        shared = self.version != "2.0"      # FMI 3.0: one value reference per array
        for i, port in enumerate(ports):
            vrs, indices = by_suffix.setdefault(suffix[port.type.name], ([], []))
            if not (shared and vrs and vrs[-1] == port.vr):
                vrs.append(port.vr)
            indices.append(i)
        return [(s, vrs, indices) for s, (vrs, indices) in by_suffix.items()]


def read_interface(component: str, md) -> Interface:
    """The ports of a parsed model description (ConfigurationError naming the component and
    the variable for a type this master cannot exchange, e.g. an FMI 3.0 Clock input)."""
    version = md.fmiVersion
    types = FMI2_TYPES if version == "2.0" else TYPES
    sizes = {v.valueReference: v for v in md.modelVariables}
    inputs, outputs, parameters, arrays = [], [], {}, {}
    for v in md.modelVariables:
        if v.causality not in ("input", "output", "parameter", "structuralParameter"):
            continue
        vtype = types.get(v.type)
        if vtype is None:
            if v.causality in ("input", "output"):
                raise ConfigurationError(
                    f"component {component!r}: {v.causality} {v.name!r} is a {v.type}: this "
                    f"master exchanges {', '.join(types)}")
            continue                       # e.g. a Clock parameter: not settable here
        ports = _ports(component, v, vtype, md, sizes)
        if getattr(v, "dimensions", None):
            arrays[v.name] = [p.name for p in ports]
        if v.causality == "input":
            inputs += ports
        elif v.causality == "output":
            outputs += ports
        else:
            parameters.update((p.name, p) for p in ports)
    return Interface(version, inputs, outputs, parameters, arrays)


def _ports(component: str, v, vtype: VarType, md, sizes) -> list[Port]:
    """The scalar ports of variable ``v`` (its elements for an array)."""
    shape = [_extent(component, v, d, sizes) for d in getattr(v, "dimensions", None) or []]
    items = _items(v)
    low, high = _bound(v, "min", vtype, items), _bound(v, "max", vtype, items)
    names = ([v.name] if not shape else
             [f"{v.name}[{','.join(str(i + 1) for i in index)}]"
              for index in itertools.product(*(range(n) for n in shape))])
    starts = _starts(component, v, vtype, len(names), bool(shape))
    return [Port(name, vtype, v.valueReference, v, start, low, high, items)
            for name, start in zip(names, starts)]


def _extent(component: str, v, dimension, sizes) -> int:
    if dimension.start is not None:
        return int(dimension.start)
    size = sizes.get(dimension.valueReference)
    if size is None or size.start is None:
        raise ConfigurationError(f"component {component!r}: the size of array {v.name!r} is "
                                 f"not known from its model description")
    return int(str(size.start).split()[0])


def _items(v) -> dict:
    declared = getattr(v, "declaredType", None)
    if v.type != "Enumeration" or declared is None:
        return {}
    return {item.name: int(item.value) for item in getattr(declared, "items", None) or []}


def _bound(v, which: str, vtype: VarType, items: dict):
    raw = getattr(v, which, None)
    if raw is None:
        return None
    try:
        value = float(raw) if vtype.kind == "float" else int(float(raw))
    except (TypeError, ValueError):
        return None
    return value if not (isinstance(value, float) and math.isinf(value)) else None


def _starts(component: str, v, vtype: VarType, n: int, array: bool) -> list:
    """The start value of each of the ``n`` scalars of ``v`` (None without one)."""
    raw = v.start
    if raw is None:
        return [None] * n
    if vtype.kind in ("string",):
        texts = [str(raw)] * n if not array else str(raw).split()
    elif array:
        texts = str(raw).split()
    else:
        texts = [raw]
    if len(texts) == 1 and n > 1:
        texts = texts * n
    if len(texts) != n:
        raise ConfigurationError(f"component {component!r}: variable {v.name!r} has {n} "
                                 f"elements but {len(texts)} start values")
    return [_parse(component, v, vtype, t) for t in texts]


def _parse(component: str, v, vtype: VarType, text):
    """A start value of the model description as the type's Python value."""
    kind = vtype.kind
    try:
        if kind == "float":
            return float(text)
        if kind == "integer":
            return int(text)
        if kind == "boolean":
            if isinstance(text, bool):
                return text
            return {"true": True, "false": False, "1": True, "0": False}[str(text).strip()]
        if kind == "binary":
            return BINARY.check(str(text), "start")
        return str(text)
    except (KeyError, ValueError) as exc:
        raise ConfigurationError(f"component {component!r}: variable {v.name!r} has a start "
                                 f"value {text!r} that is no {vtype.name} ({exc})") from None

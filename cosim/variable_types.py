"""The types of the variables components exchange: FMI 2.0's and FMI 3.0's, one vocabulary.

A component's inputs and outputs are Float64 unless it says otherwise (`Component.types`).
The types are FMI 3.0's (FMI 2.0's map onto them: Real is Float64, Integer is Int32,
Enumeration an Int32-valued enumeration); each has a *kind*, and a connection joins two
variables of the same kind:

========== ======================================================= ===================
kind       types                                                   Python value
========== ======================================================= ===================
float      Float64, Float32                                        float
integer    Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64,       int
           UInt64, Enumeration
boolean    Boolean                                                 bool
string     String                                                  str
binary     Binary                                                  bytes
========== ======================================================= ===================

Within a kind any two types connect (a Float64 into a Float32 input is rounded to Float32; an
integer into a narrower one is checked when it is set: a value outside the input's range is an
error naming it). A value is checked against its variable's type by `VarType.check`; the
master carries values as the Python objects above, records them in their own column form
(`VarType.column`) and writes them to CSV exactly (`VarType.text`).

Standard library only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["VarType", "FLOAT64", "FLOAT32", "INT8", "UINT8", "INT16", "UINT16", "INT32",
           "UINT32", "INT64", "UINT64", "BOOLEAN", "STRING", "BINARY", "ENUMERATION",
           "ENUMERATION32", "TYPES", "FMI2_TYPES", "KINDS", "type_named", "connectable"]

KINDS = ("float", "integer", "boolean", "string", "binary")


@dataclass(frozen=True)
class VarType:
    """A variable type.

    Attributes
    ----------
    name : str
        FMI 3.0's name ("Float64", "Int8", "Enumeration", ...).
    kind : str
        One of `KINDS`.
    bits : int
        Width of a number type (0 for the others).
    signed : bool
        Integers: signed or not.
    dtype : str
        The numpy dtype of a recorded column of it ("float64", "int64", "uint64", "bool",
        "object" for strings and bytes).
    """

    name: str
    kind: str
    bits: int = 0
    signed: bool = True
    dtype: str = "float64"

    @property
    def low(self) -> int | None:
        """The least integer value (None for other kinds)."""
        if self.kind != "integer":
            return None
        return -(1 << (self.bits - 1)) if self.signed else 0

    @property
    def high(self) -> int | None:
        """The largest integer value (None for other kinds)."""
        if self.kind != "integer":
            return None
        return (1 << (self.bits - 1)) - 1 if self.signed else (1 << self.bits) - 1

    @property
    def default(self) -> object:
        """The value of an input without a start value: 0, false, the empty string or bytes."""
        return {"float": 0.0, "integer": 0, "boolean": False, "string": "",
                "binary": b""}[self.kind]

    @property
    def numeric(self) -> bool:
        """Whether observers and derived signals can read it as a number (float, integer and
        boolean kinds; a boolean reads 0.0 or 1.0)."""
        return self.kind in ("float", "integer", "boolean")

    def check(self, value: object, who: str) -> object:
        """``value`` as this type's Python value, or ValueError naming ``who`` (e.g.
        "component 'pd': parameter 'mode'"), the value and what was expected.

        A float type takes ints and floats (not bools); an integer type takes ints (and
        floats with a whole value) within its range; a boolean bools; a string str; a binary
        bytes, bytearray or a hex string."""
        kind = self.kind
        if kind == "float":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{who} is {self.name}: expected a number, got "
                                 f"{_shown(value)}")
            return float(value)
        if kind == "integer":
            if isinstance(value, float) and math.isfinite(value) and value == int(value):
                value = int(value)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{who} is {self.name}: expected a whole number, got "
                                 f"{_shown(value)}")
            if not self.low <= value <= self.high:
                raise ValueError(f"{who} = {value} is outside the range of {self.name} "
                                 f"({self.low} .. {self.high})")
            return value
        if kind == "boolean":
            if not isinstance(value, bool):
                raise ValueError(f"{who} is Boolean: expected true or false, got "
                                 f"{_shown(value)}")
            return value
        if kind == "string":
            if not isinstance(value, str):
                raise ValueError(f"{who} is String: expected a string, got {_shown(value)}")
            return value
        if isinstance(value, (bytes, bytearray)):
            return bytes(value)
        if isinstance(value, str):
            try:
                return bytes.fromhex(value)
            except ValueError:
                pass
        raise ValueError(f"{who} is Binary: expected bytes or a string of hexadecimal digits, "
                         f"got {_shown(value)}")

    def number(self, value: object) -> float:
        """The value as observers read it: floats and integers as float64 (exact up to 2**53),
        booleans 0.0 or 1.0; NaN for strings and bytes (which observers cannot read)."""
        if self.kind in ("string", "binary"):
            return math.nan
        return float(value)

    def text(self, value: object) -> str:
        """The value in a CSV cell, exactly: floats with 17 significant digits, integers in
        full, booleans 0 or 1, strings as they are (the CSV writer quotes them), bytes in
        hexadecimal."""
        kind = self.kind
        if kind == "float":
            return "%.17g" % value
        if kind == "integer":
            return str(int(value))
        if kind == "boolean":
            return "1" if value else "0"
        if kind == "binary":
            return bytes(value).hex()
        return str(value)


def _shown(value: object) -> str:
    return f"{type(value).__name__} {value!r}"[:80]


FLOAT64 = VarType("Float64", "float", 64)
FLOAT32 = VarType("Float32", "float", 32)
INT8 = VarType("Int8", "integer", 8, dtype="int64")
UINT8 = VarType("UInt8", "integer", 8, False, dtype="int64")
INT16 = VarType("Int16", "integer", 16, dtype="int64")
UINT16 = VarType("UInt16", "integer", 16, False, dtype="int64")
INT32 = VarType("Int32", "integer", 32, dtype="int64")
UINT32 = VarType("UInt32", "integer", 32, False, dtype="int64")
INT64 = VarType("Int64", "integer", 64, dtype="int64")
UINT64 = VarType("UInt64", "integer", 64, False, dtype="uint64")
BOOLEAN = VarType("Boolean", "boolean", dtype="bool")
STRING = VarType("String", "string", dtype="object")
BINARY = VarType("Binary", "binary", dtype="object")
#: FMI 3.0's enumerations (Int64-valued), and FMI 2.0's (Int32-valued)
ENUMERATION = VarType("Enumeration", "integer", 64, dtype="int64")
ENUMERATION32 = VarType("Enumeration", "integer", 32, dtype="int64")

#: FMI 3.0's names
TYPES = {t.name: t for t in (FLOAT64, FLOAT32, INT8, UINT8, INT16, UINT16, INT32, UINT32,
                             INT64, UINT64, BOOLEAN, STRING, BINARY, ENUMERATION)}
#: FMI 2.0's names
FMI2_TYPES = {"Real": FLOAT64, "Integer": INT32, "Boolean": BOOLEAN, "String": STRING,
              "Enumeration": ENUMERATION32}


def type_named(name: str) -> VarType:
    """The type of an FMI 3.0 or FMI 2.0 name (KeyError naming the known ones)."""
    found = TYPES.get(name) or FMI2_TYPES.get(name)
    if found is None:
        raise KeyError(f"unknown variable type {name!r}: expected one of "
                       f"{', '.join([*TYPES, *FMI2_TYPES])}")
    return found


def connectable(source: VarType, target: VarType) -> bool:
    """Whether an output of type ``source`` may feed an input of type ``target``: the same
    kind (see the module docstring)."""
    return source.kind == target.kind

"""The variable types (cosim/variable_types.py): what each accepts, the messages naming the
offender and the range, the exact CSV text, and which kinds connect."""

import math

import pytest

from wavecosim.cosim.variable_types import (BINARY, BOOLEAN, ENUMERATION32, FLOAT32, FLOAT64,
                                            INT8, INT64, STRING, UINT64, connectable,
                                            type_named)


@pytest.mark.parametrize("vtype, value, expected", [
    (FLOAT64, 3, 3.0), (FLOAT32, 0.1, 0.1), (INT8, -128, -128), (INT8, 5.0, 5),
    (UINT64, 2 ** 64 - 1, 2 ** 64 - 1), (INT64, 2 ** 62 + 1, 2 ** 62 + 1),
    (BOOLEAN, True, True), (STRING, "a,b", "a,b"), (BINARY, "0aff", b"\x0a\xff"),
    (BINARY, bytearray(b"\x01"), b"\x01"),
])
def test_values_of_their_type_are_taken(vtype, value, expected):
    """Each type takes its own values (an integer type a whole float, a binary hex text), as
    the Python value of its kind, exactly."""
    got = vtype.check(value, "x")
    assert got == expected and type(got) is type(expected)


@pytest.mark.parametrize("vtype, value, words", [
    (FLOAT64, True, "p is Float64: expected a number, got bool True"),
    (FLOAT64, "1", "p is Float64: expected a number, got str '1'"),
    (INT8, 128, "p = 128 is outside the range of Int8 (-128 .. 127)"),
    (UINT64, -1, "p = -1 is outside the range of UInt64 (0 .. 18446744073709551615)"),
    (ENUMERATION32, 2 ** 31, "p = 2147483648 is outside the range of Enumeration"),
    (INT8, 1.5, "p is Int8: expected a whole number, got float 1.5"),
    (BOOLEAN, 1, "p is Boolean: expected true or false, got int 1"),
    (STRING, 3, "p is String: expected a string, got int 3"),
    (BINARY, "xyz", "p is Binary: expected bytes or a string of hexadecimal digits"),
])
def test_other_values_are_refused_naming_the_value_and_the_range(vtype, value, words):
    with pytest.raises(ValueError) as info:
        vtype.check(value, "p")
    assert str(info.value).startswith(words)


def test_the_csv_text_is_exact():
    """17 significant digits read back to the same float; integers in full; 0/1; hex."""
    x = 0.1 + 0.2
    assert float(FLOAT64.text(x)) == x
    assert INT64.text(2 ** 62 + 1) == "4611686018427387905"
    assert (BOOLEAN.text(True), BOOLEAN.text(False)) == ("1", "0")
    assert BINARY.text(b"\x00\xff") == "00ff" and STRING.text("a") == "a"
    assert math.isnan(STRING.number("a")) and BOOLEAN.number(True) == 1.0


def test_kinds_connect_within_themselves_only():
    """Float64 and Float32 connect, an Int8 and an enumeration, but no two kinds."""
    assert connectable(FLOAT64, FLOAT32) and connectable(INT8, ENUMERATION32)
    assert not connectable(BOOLEAN, INT8) and not connectable(STRING, BINARY)
    assert not connectable(FLOAT64, INT64)
    assert type_named("Real") is FLOAT64 and type_named("Int64") is INT64
    with pytest.raises(KeyError, match="unknown variable type 'Real32'"):
        type_named("Real32")

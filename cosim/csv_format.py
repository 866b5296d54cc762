"""Float64 tables as CSV text, fast: ``csv_format.c`` writes each value as ``"%.17g" % value``
does (the same bytes as ``numpy.savetxt(fmt="%.17g")``), about ten times faster than Python.

The library is compiled once per source into the user's cache, as the compiled loop is
(`wavecosim.ccompile`, `cosim.compiled_loop`); without a compiler `format_rows` formats in
Python (the same text, slower).
"""

from __future__ import annotations

import ctypes
from ctypes import c_char_p, c_double, c_int, c_long, c_void_p
from pathlib import Path
from typing import IO

import numpy as np

from .. import ccompile
from .cache import compiled_library

__all__ = ["library", "write_rows", "format_value"]

SOURCE = Path(__file__).with_name("csv_format.c")
CFLAGS = (*ccompile.CFLAGS, *ccompile.LIBRARY_FLAGS)
#: Rows formatted at a time (the buffer: about 25 bytes a value).
CHUNK_ROWS = 4096
_library: list = []      # [ctypes.CDLL or None], once per process


def library():
    """The formatter's library (compiled into the cache when missing), or None when there is
    none (no compiler, the compiler failed: the Python formatter writes the same text)."""
    if _library:
        return _library[0]
    lib = compiled_library(SOURCE, "the CSV formatter", CFLAGS, libs=("-lm",))
    if isinstance(lib, str):          # the Python formatter writes the same text
        lib = None
    else:
        lib.wc_format_rows.restype = c_long
        lib.wc_format_rows.argtypes = [c_void_p, c_long, c_long, c_long, c_long, c_long,
                                       c_void_p, c_long]
        lib.wc_format_value.restype = c_int
        lib.wc_format_value.argtypes = [c_double, c_char_p]
    _library.append(lib)
    return lib


def format_value(x: float) -> str:
    """One value as the C formatter writes it (for the tests); ``"%.17g" % x`` without it."""
    lib = library()
    if lib is None:
        return "%.17g" % x
    buf = ctypes.create_string_buffer(32)
    n = lib.wc_format_value(float(x), buf)
    return buf.raw[:n].decode("ascii")


def write_rows(f: IO[bytes], data: np.ndarray) -> None:
    """Write the rows of a 2-D float64 array to the binary file ``f`` as CSV lines: each value
    as ``"%.17g"`` writes it, separated by commas (exactly ``numpy.savetxt(f, data,
    fmt="%.17g", delimiter=",")``'s text)."""
    rows, cols = data.shape
    if rows == 0 or cols == 0:
        if cols == 0:
            f.write(b"\n" * rows)
        return
    lib = library()
    if lib is None:
        line = ",".join(["%.17g"] * cols) + "\n"
        for r0 in range(0, rows, CHUNK_ROWS):
            block = data[r0:r0 + CHUNK_ROWS]
            f.write(((line * len(block)) % tuple(block.ravel().tolist())).encode("ascii"))
        return
    if data.dtype != np.float64:
        data = data.astype(np.float64)
    item = data.itemsize
    row_stride, col_stride = data.strides
    if row_stride % item or col_stride % item or row_stride < 0 or col_stride < 0:
        data = np.ascontiguousarray(data)
        row_stride, col_stride = data.strides
    chunk = min(rows, CHUNK_ROWS)
    buf = np.empty(chunk * cols * 25, dtype=np.uint8)
    view = memoryview(buf)
    for r0 in range(0, rows, chunk):
        r1 = min(rows, r0 + chunk)
        n = lib.wc_format_rows(data.ctypes.data, row_stride // item, col_stride // item, r0, r1,
                               cols, buf.ctypes.data, buf.size)
        if n < 0:
            raise RuntimeError("the CSV buffer is too small")   # cannot happen: 25 a value
        f.write(view[:n])

"""The determinant of the growing-mode count in C (``linear_count.c``): the lines' Schur
complement along the circle, point by point, for `cosim.linearize.count_unstable`.

Compiled once per source into the user's cache with `wavecosim.ccompile`'s flags, as the
compiled loop is (`cosim.compiled_loop`); without a compiler (or with ``WAVECOSIM_COUNT=numpy``)
the count evaluates the same determinant with NumPy, which gives the same counts
(`kernel` says which runs).
"""

from __future__ import annotations

import os
from ctypes import POINTER, c_double, c_int, c_void_p
from pathlib import Path

import numpy as np

from .. import ccompile
from .cache import compiled_library

__all__ = ["library", "kernel", "det_along", "poly_along", "FirstPass"]

SOURCE = Path(__file__).with_name("linear_count.c")
#: `wavecosim.ccompile`'s flags, and complex products and quotients by their textbook formulas
#: (``-fcx-limited-range``: no C99 Annex G calls for infinities and NaNs, which the finite
#: values of a count never hold; about 5x faster here).
CFLAGS = (*ccompile.CFLAGS, *ccompile.LIBRARY_FLAGS, "-fcx-limited-range")

_library: list = []      # [ctypes.CDLL or the reason there is none], once per process


def library():
    """The library (compiled into the cache when missing), or a str saying why there is none."""
    if _library:
        return _library[0]
    if os.environ.get("WAVECOSIM_COUNT", "") == "numpy":
        _library.append("WAVECOSIM_COUNT=numpy")
        return _library[0]
    lib = compiled_library(SOURCE, "the count", CFLAGS, libs=("-lm",))
    if isinstance(lib, str):
        _library.append(lib)
        return lib
    D, I = POINTER(c_double), POINTER(c_int)
    lib.wc_count_det.restype = c_int
    V = c_void_p          # the hot call's arrays by address (no ctypes casts)
    lib.wc_count_det.argtypes = [c_int, V, c_double, c_int, V, V, c_int, c_int, V, V, V, V, V,
                                 V, V, V]
    lib.wc_count_first.restype = c_double
    lib.wc_count_first.argtypes = [c_int, D, c_int, D, D, c_int, c_double, D, D, c_void_p]
    lib.wc_count_poly.restype = c_int
    lib.wc_count_poly.argtypes = [c_int, D, c_double, c_int, D, D, c_int, c_int, I, I, D, D, D,
                                  D, D]
    _library.append(lib)
    return lib


def kernel() -> str:
    """``"C"`` where the compiled determinant runs, else ``"numpy"``."""
    return "numpy" if isinstance(library(), str) else "C"


class _Prepared:
    """A `LineBlocks`' arrays as the C functions take them (made once per blocks)."""

    def __init__(self, blocks):
        D, I = POINTER(c_double), POINTER(c_int)
        self.keep = []

        def arr(a, dtype):
            a = np.ascontiguousarray(a, dtype=dtype)
            self.keep.append(a)
            return a

        poles = np.asarray(blocks.poles, dtype=complex)
        tg = np.asarray(blocks.Tg, dtype=complex)
        self.n_poles, self.q, self.m = len(poles), len(blocks.pairs), len(blocks.sizes)
        push = np.asarray(blocks.pair_push, dtype=float).ravel()
        arrays = [arr(poles.real, float), arr(poles.imag, float),
                  arr([r for r, _ in blocks.pairs] or [0], np.intc),
                  arr([k for _, k in blocks.pairs] or [0], np.intc),
                  arr(tg.real.ravel() if tg.size else [0.0], float),
                  arr(tg.imag.ravel() if tg.size else [0.0], float),
                  arr(push if push.size else [0.0], float)]
        self.addresses = [a.ctypes.data for a in arrays]
        p_re, p_im, r, k, t_re, t_im, pu = arrays
        self.poles = (p_re.ctypes.data_as(D), p_im.ctypes.data_as(D))
        self.pair_r, self.pair_k = r.ctypes.data_as(I), k.ctypes.data_as(I)
        self.tg = (t_re.ctypes.data_as(D), t_im.ctypes.data_as(D))
        self.push = pu.ctypes.data_as(D)


def _prepared(blocks) -> _Prepared:
    prep = getattr(blocks, "_c_prepared", None)
    if prep is None:
        prep = _Prepared(blocks)
        blocks._c_prepared = prep
    return prep


def poly_along(blocks, angles: np.ndarray, radius: float) -> np.ndarray:
    """``(len(angles), m + 1)``: the coefficients ``c_j`` of ``det(I - w P(z)) = sum_j c_j
    w^j`` at ``z = radius e^(i angle)`` (the Schur complement of lines that all have one
    length S, ``w = z^-S``), in C."""
    lib = library()
    prep = _prepared(blocks)
    angles = np.ascontiguousarray(angles, dtype=float)
    m = prep.m
    re = np.empty((len(angles), m + 1))
    im = np.empty((len(angles), m + 1))
    D = POINTER(c_double)
    status = lib.wc_count_poly(len(angles), angles.ctypes.data_as(D), float(radius),
                               prep.n_poles, *prep.poles, prep.q, prep.m, prep.pair_r,
                               prep.pair_k, *prep.tg, prep.push, re.ctypes.data_as(D),
                               im.ctypes.data_as(D))
    if status != 0:
        raise MemoryError("the count's polynomial could not allocate its buffers")
    return re + 1j * im


class FirstPass:
    """One delay's first pass of the count from `poly_along`'s coefficients at ``angles``
    (made once for a scan's delays): ``pass_(S)`` gives ``(winding, f, todo)`` for lines of
    length ``S``: the determinant ``f`` at every angle, the turn of the phase summed over the
    intervals where it turns by at most pi/4, and ``todo`` (bool, one per interval) where it
    turns by more (to refine)."""

    def __init__(self, angles: np.ndarray, coeffs: np.ndarray, radius: float):
        self.lib = library()
        self.n, m1 = coeffs.shape
        self.m = m1 - 1
        self.radius = float(radius)
        self.angles = np.ascontiguousarray(angles, dtype=float)
        self.c_re = np.ascontiguousarray(coeffs.real)
        self.c_im = np.ascontiguousarray(coeffs.imag)
        self.f_re, self.f_im = np.empty(self.n), np.empty(self.n)
        self.todo = np.zeros(max(self.n - 1, 1), dtype=np.int8)
        D = POINTER(c_double)
        self._args = (self.angles.ctypes.data_as(D), self.c_re.ctypes.data_as(D),
                      self.c_im.ctypes.data_as(D), self.f_re.ctypes.data_as(D),
                      self.f_im.ctypes.data_as(D), self.todo.ctypes.data)

    def __call__(self, S: int):
        a, cr, ci, fr, fi, todo = self._args
        winding = self.lib.wc_count_first(self.n, a, self.m, cr, ci, int(S), self.radius, fr,
                                          fi, todo)
        return winding, self.f_re + 1j * self.f_im, self.todo[:self.n - 1].astype(bool)


def det_along(blocks, angles: np.ndarray, radius: float, size: np.ndarray) -> np.ndarray:
    """The determinant at ``radius e^(i angle)`` for every angle (`count_unstable`'s
    ``det_chunk``), in C."""
    lib = library()
    prep = _prepared(blocks)
    angles = np.ascontiguousarray(angles, dtype=float)
    size = np.ascontiguousarray(size, dtype=np.intc)
    out = np.empty(2 * len(angles))
    p_re, p_im, r, k, t_re, t_im, pu = prep.addresses
    status = lib.wc_count_det(len(angles), angles.ctypes.data, float(radius), prep.n_poles,
                              p_re, p_im, prep.q, prep.m, r, k, t_re, t_im, pu,
                              size.ctypes.data, out.ctypes.data,
                              out.ctypes.data + 8 * len(angles))
    if status != 0:
        raise MemoryError("the count's determinant could not allocate its buffers")
    return out[:len(angles)] + 1j * out[len(angles):]

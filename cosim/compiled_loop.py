"""The hot loop in C: `FixedStepAlgorithm`'s steps for a system of FMUs, made by
``compiled_loop.c`` with the FMUs' own functions, in blocks of steps.

`CompiledLoop.plan` turns a set-up algorithm whose every component offers its FMI functions
(`Component.fmi_functions`, which `FmuComponent` does) into the C plan: per unit its instance,
fmi2SetReal / fmi2DoStep / fmi2GetReal, value references, input and output buffers, feeds,
direct links, pushes and probes, and the delay lines. `CompiledLoop.run` takes the algorithm's
state into the C buffers (last outputs, input vectors, delay lines, probe sample), steps k0 ..
k0+n-1 in C writing each sample into a column of a block (a row per signal), and puts the state back: between two
calls the algorithm's Python objects hold the whole state as always (so `get_state`,
`state_vector` and the Python loop go on from there, bit for bit).

The library is compiled once per source (`wavecosim.ccompile`: gcc or ``$CC``, ``-O2
-ffp-contract=off``, no fast-math, warnings as errors, so ``t_k = start + k h`` rounds as in Python) into the user's cache
(``$XDG_CACHE_HOME/wavecosim``, else ``~/.cache/wavecosim``; ``$WAVECOSIM_CACHE`` overrides);
without a compiler the engine runs its per-sample loop, which gives the same results (and says
so: `cosim.errors.PerSampleLoopNote`).
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, Structure, c_double, c_int, c_long, c_size_t, c_void_p
from pathlib import Path

import numpy as np

from .. import ccompile
from .cache import compiled_library
from .errors import ComponentError

__all__ = ["CompiledLoop", "library", "STAGES"]

SOURCE = Path(__file__).with_name("compiled_loop.c")
CFLAGS = (*ccompile.CFLAGS, *ccompile.LIBRARY_FLAGS)
#: The stage names of a failure, as the Python loop names them.
STAGES = ("set_inputs", "do_step", "get_outputs")
_CALLS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")


class _Unit(Structure):
    _fields_ = [("instance", c_void_p), ("set_real", c_void_p), ("do_step", c_void_p),
                ("get_real", c_void_p), ("n_in", c_size_t), ("n_out", c_size_t),
                ("in_vr", c_void_p), ("out_vr", c_void_p), ("in_", POINTER(c_double)),
                ("out", POINTER(c_double)), ("scratch", POINTER(c_double)),
                ("n_feeds", c_int), ("feeds", POINTER(c_int)),
                ("n_direct", c_int), ("direct", POINTER(c_int)),
                ("n_pushes", c_int), ("pushes", POINTER(c_int)),
                ("n_before", c_int), ("before", POINTER(c_int)),
                ("n_after", c_int), ("after", POINTER(c_int))]


class _Line(Structure):
    _fields_ = [("values", POINTER(c_double)), ("size", c_int), ("back", c_int), ("head", c_int)]


class _Failure(Structure):
    _fields_ = [("step", c_long), ("unit", c_int), ("stage", c_int), ("status", c_int)]


_library: list = []      # [ctypes.CDLL or the reason there is none], once per process


def library():
    """The compiled loop's library (compiled into the cache when missing), or a str saying why
    there is none (no compiler, the compiler failed)."""
    if _library:
        return _library[0]
    lib = compiled_library(SOURCE, "the compiled loop", CFLAGS)
    if isinstance(lib, str):         # say why, run in Python
        _library.append(lib)
        return lib
    lib.wc_advance.restype = c_long
    lib.wc_advance.argtypes = [POINTER(_Unit), c_int, POINTER(_Line), c_int, c_double, c_double,
                               c_long, c_long, POINTER(c_double), c_int, c_void_p, c_long,
                               POINTER(_Failure)]
    _library.append(lib)
    return lib


def _ints(pairs) -> ctypes.Array:
    flat = [int(x) for pair in pairs for x in pair]
    return (c_int * max(1, len(flat)))(*flat)


class CompiledLoop:
    """The C loop of one set-up `FixedStepAlgorithm` (see the module docstring); `plan` makes it."""

    def __init__(self, algorithm, lib, functions):
        self._algorithm = algorithm
        self._lib = lib
        units = algorithm.units
        index = {id(u): i for i, u in enumerate(units)}
        lines = [line for line, *_ in algorithm.delay_lines]
        line_index = {id(line): i for i, line in enumerate(lines)}
        self._keep = []                   # every ctypes object the C structures point into
        self._units = (_Unit * len(units))()
        self._buffers = []                # (unit, in buffer, out buffer)
        for u, c, (instance, set_real, do_step, get_real, in_vr, out_vr) in zip(
                units, self._units, functions):
            comp = u.component
            n_in, n_out = len(comp.inputs), len(comp.outputs)
            inbuf, outbuf = (c_double * max(1, n_in))(), (c_double * max(1, n_out))()
            scratch = (c_double * max(1, n_out))()
            arrays = [_ints((j, line_index[id(line)]) for j, line in u.feeds),
                      _ints((j, index[id(p)], o) for j, p, o in u.direct),
                      _ints((o, line_index[id(line)]) for o, line in u.pushes),
                      _ints(u.probe_before), _ints(u.probe_after)]
            c.instance, c.set_real, c.do_step, c.get_real = instance, set_real, do_step, get_real
            c.n_in, c.n_out = n_in, n_out
            c.in_vr, c.out_vr = ctypes.addressof(in_vr), ctypes.addressof(out_vr)
            c.in_, c.out, c.scratch = inbuf, outbuf, scratch
            c.n_feeds, c.feeds = len(u.feeds), arrays[0]
            c.n_direct, c.direct = len(u.direct), arrays[1]
            c.n_pushes, c.pushes = len(u.pushes), arrays[2]
            c.n_before, c.before = len(u.probe_before), arrays[3]
            c.n_after, c.after = len(u.probe_after), arrays[4]
            self._keep += [in_vr, out_vr, scratch, *arrays]
            self._buffers.append((u, inbuf, outbuf))
        self._lines = (_Line * max(1, len(lines)))()
        self._line_buffers = []
        for line, c in zip(lines, self._lines):
            values = (c_double * line.size)()
            c.values, c.size, c.back = values, line.size, line.back
            self._line_buffers.append((line, c, values))
        self._n_lines = len(lines)
        self._sample = (c_double * max(1, len(algorithm.sample)))()
        self._failure = _Failure()
        self._jacobi = 0 if algorithm.algorithm == "gauss-seidel" else 1

    @classmethod
    def plan(cls, algorithm) -> "CompiledLoop | str":
        """The compiled loop of a set-up algorithm, or a str saying why it cannot have one."""
        functions = []
        for unit in algorithm.units:
            f = unit.component.fmi_functions()
            if f is None:
                refusal = getattr(unit.component, "compiled_loop_refusal", None)
                why = refusal() if refusal is not None else None
                if why:
                    return why
                return (f"component {unit.component.name!r} ({type(unit.component).__name__}) "
                        f"is not an FMU: it has no FMI functions for the compiled loop to call")
            functions.append(f)
        lib = library()
        if isinstance(lib, str):
            return lib
        return cls(algorithm, lib, functions)

    def _take(self) -> None:
        """The algorithm's state into the C buffers."""
        for u, inbuf, outbuf in self._buffers:
            n_in, n_out = len(u.invec), len(u.component.outputs)
            inbuf[:n_in] = u.invec
            outbuf[:n_out] = u.last
        for line, c, values in self._line_buffers:
            values[:] = line.values
            c.head = line.head
        sample = self._algorithm.sample
        self._sample[:len(sample)] = sample

    def _give(self) -> None:
        """The C buffers' state back into the algorithm."""
        for u, inbuf, outbuf in self._buffers:
            u.invec[:] = inbuf[:len(u.invec)]
            u.last = outbuf[:len(u.component.outputs)]
        for line, c, values in self._line_buffers:
            line.values[:] = values
            line.head = c.head
        sample = self._algorithm.sample
        sample[:] = self._sample[:len(sample)]

    def run(self, k0: int, n: int, signals=None) -> tuple[int, ComponentError | None]:
        """Steps k0 .. k0+n-1; probe p of sample k0+i into ``signals[p, i]`` (a C-contiguous
        float64 array, one row per signal of at least n samples, the probes first; None: not
        kept).

        Returns
        -------
        (int, ComponentError or None)
            Steps completed, and the failure that ended the loop early (as the Python loop
            raises it: naming the component, t_k and the call), if one did.
        """
        algorithm = self._algorithm
        self._take()
        if signals is None:
            address, stride = None, 0
        else:
            if not (signals.flags.c_contiguous and signals.dtype == np.float64
                    and signals.shape[0] >= len(algorithm.sample) and signals.shape[1] >= n):
                raise ValueError(f"compiled loop: signals must be a C-contiguous float64 array "
                                 f"of at least ({len(algorithm.sample)}, {n}), not "
                                 f"{signals.dtype} {signals.shape}")
            address, stride = signals.ctypes.data, signals.shape[1]
        done = self._lib.wc_advance(self._units, len(self._buffers), self._lines, self._jacobi,
                                    algorithm.start, algorithm.step_size, k0, n, self._sample,
                                    len(algorithm.sample), address, stride, self._failure)
        self._give()
        f = self._failure
        if not f.status:
            return done, None
        comp = algorithm.units[f.unit].component
        t = algorithm.start + f.step * algorithm.step_size
        exc = comp.call_error(_CALLS[f.stage], f.status, t, algorithm.step_size)
        error = ComponentError(comp.name, t, f"{STAGES[f.stage]} raised {type(exc).__name__}: {exc}")
        error.__cause__ = exc
        return done, error

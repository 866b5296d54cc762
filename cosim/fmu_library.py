"""An FMU's binary, unpacked and loaded for an instance, and given back when the instance is
freed: `take` (a kept one), else `unpack` and `load`; then `unload`. The loaded object is fmpy's
FMU2Slave (`FMU2SlaveTable`).

By default every instance unpacks its FMU into a folder of its own, loads the binary from
there, and at the end frees the library and removes the folder: nothing is left behind. Within
`keeping_loaded` (a sweep: hundreds of runs of the same FMUs in one process) a freed instance's
library stays loaded with its folder, and the next instance of the same FMU file (same path,
inode, size and modification time) takes it: a fresh fmi2Instantiate on the loaded binary, so
no state passes from one run to the next, without unpacking, loading and removing again (about
half of a compiled sweep point). Two live instances never share one: a second instance
while the first runs loads its own, as always. What is kept (at most `KEEP_PER_FILE` per file,
`KEEP_TOTAL` in all) is freed (library unloaded, folder removed) at the end of the outermost
`keeping_loaded`, or at exit for a process that keeps them for its whole life (`keep_loaded`:
a sweep's worker). Safe to use from several threads.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import inspect
import os
import shutil
import sys
import tempfile
import threading
import types
import typing
from collections import OrderedDict
from pathlib import Path

import fmpy
from fmpy.fmi2 import FMU2Slave

from .archive import safe_extract
from .pythonfmu_release import release_pythonfmu_library

__all__ = ["FMU2SlaveTable", "take", "unpack", "load", "unload", "keeping_loaded",
           "keep_loaded", "kept"]

#: At most this many loaded, unused FMUs are kept per FMU file (one per instance a run has),
#: and KEEP_TOTAL in all (a long-lived worker serving sweeps of ever new builds): the files
#: used longest ago go first.
KEEP_PER_FILE = 4
KEEP_TOTAL = 32


def _other_platform(name: str) -> bool:
    """A member of an FMU that this process never loads: a binary for another platform (an
    FMU carries one folder per platform, named as FMI 2.0 names them, e.g. linux64, or as FMI
    3.0 does, x86_64-linux; unpacking them all doubled the set-up of a compiled FMU with its
    win64 DLL)."""
    parts = name.split("/")
    return (len(parts) > 2 and parts[0] == "binaries"
            and parts[1] not in (fmpy.platform, fmpy.platform_tuple))   # FMI 2.0's, 3.0's


class FMU2SlaveTable(FMU2Slave):
    """fmpy's FMU2Slave with the signatures of its FMI functions read once per process.

    fmpy reads them with `inspect` at every instantiation (about 3 ms an FMU: a quarter of a
    sweep point's time); they are facts about fmpy's class, the same for every instance, so
    they are read once (name, argument names and types, result type of each function), from
    the functions' own annotations as fmpy's loader interprets them (`_annotated_table`, a
    tenth of inspect's time: a fresh process's set-up is 20 ms), and later instances only
    look their functions up in their own library. Should fmpy's functions not be annotated
    as expected, fmpy's own loading runs and its table is kept. (The name starts with FMU2:
    fmpy tells the FMI version of its functions from the class name.)
    """

    _table: tuple | None = None

    def _loadFunctions(self) -> None:
        if FMU2SlaveTable._table is None:
            FMU2SlaveTable._table = _annotated_table(FMU2Slave)
        table = FMU2SlaveTable._table
        if table is None or not isinstance(getattr(self, "_functions", None), dict):
            super()._loadFunctions()
            functions = getattr(self, "_functions", None)
            if isinstance(functions, dict) and functions:
                FMU2SlaveTable._table = tuple(
                    (name, tuple(f.argnames), tuple(f.argtypes), f.restype)
                    for name, f in functions.items())
            return
        for name, argnames, argtypes, restype in table:
            c_fun = getattr(self.dll, name)
            c_fun.argnames, c_fun.argtypes, c_fun.restype = list(argnames), list(argtypes), restype
            self._functions[name] = c_fun


def _annotated_table(cls) -> tuple | None:
    """What fmpy's ``_loadFunctions`` makes of each ``fmi2*`` method of ``cls`` (its members
    in name order; the argument types are the annotations, a union's first member; a result
    annotated ``bytes`` is ``c_char_p``, ``int`` is ``c_int``), read from the functions'
    ``__annotations__`` instead of `inspect`; None where that reading would not be fmpy's
    (a method without annotations, string annotations, keyword-only or variable arguments):
    then fmpy's own loading decides (tests/cosim/test_fmu_component.py compares the two)."""
    table = []
    for name in sorted(n for n in dir(cls) if n.startswith("fmi2")):
        fn = getattr(cls, name)
        code = getattr(fn, "__code__", None)
        notes = getattr(fn, "__annotations__", None)
        if code is None or notes is None or code.co_kwonlyargcount or code.co_flags & 0x0C:
            return None                      # 0x0C: *args or **kwargs
        names = code.co_varnames[1:code.co_argcount]      # self first
        if any(n not in notes or isinstance(notes[n], str) for n in names) \
                or isinstance(notes.get("return"), str):
            return None
        argtypes = tuple(typing.get_args(notes[n])[0] if isinstance(notes[n], types.UnionType)
                         else notes[n] for n in names)
        result = notes.get("return", inspect.Signature.empty)
        result = ctypes.c_char_p if result is bytes else ctypes.c_int if result is int else result
        table.append((name, tuple(names), argtypes, result))
    return tuple(table) or None


class _Kept:
    """The loaded FMUs no instance uses, by FMU file version (this process's only)."""

    def __init__(self):
        self.depth = 0             # nesting of keeping_loaded
        self.for_life = False      # keep_loaded: until exit
        self.free: OrderedDict[tuple, list[FMU2SlaveTable]] = OrderedDict()   # oldest first
        self.pid = os.getpid()
        self.lock = threading.Lock()   # a worker with several threads runs several points

    @property
    def on(self) -> bool:
        return self.for_life or self.depth > 0


_kept = _Kept()


def _key(path: Path, guid: str) -> tuple:
    stat = path.stat()
    return (str(path.resolve()), stat.st_ino, stat.st_size, stat.st_mtime_ns, guid)


def take(path: Path, md, instance_name: str) -> FMU2SlaveTable | None:
    """A kept loaded FMU of this file version, named for its next instance, or None (none
    kept, or not `keeping_loaded`)."""
    if not _kept.on:
        return None
    key = _key(path, md.guid)
    with _kept.lock:
        if _kept.pid != os.getpid():   # a forked child: its parent's folders are not its own
            _kept.free = OrderedDict()
            _kept.pid = os.getpid()
        free = _kept.free.get(key)
        if not free:
            return None
        fmu = free.pop()
        if not free:
            del _kept.free[key]
    fmu.instanceName = instance_name
    return fmu


#: The large members unpacked in this process (`archive.safe_extract`'s ``reuse``): the FMUs
#: of a spatial robot each carry libmujoco, linked to the copy of the first rather than
#: inflated three times (about 50 ms each).
_unpacked: dict = {}


def unpack(path: Path, what: str) -> str:
    """The FMU unpacked into a new folder of its own (this platform's binaries only; a large
    member unpacked before by this process, and still there, hard-linked)."""
    folder = tempfile.mkdtemp(prefix="wavecosim_fmu_")
    try:
        return str(safe_extract(path, folder, what, skip=_other_platform, reuse=_unpacked))
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def load(unzipdir: str, path: Path, md, instance_name: str):
    """The binary of the FMU unpacked in ``unzipdir`` loaded (not instantiated): an
    `FMU2SlaveTable`, or fmpy's FMU3Slave for FMI 3.0."""
    if md.fmiVersion == "3.0":
        from fmpy.fmi3 import FMU3Slave
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir,
                        modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=instance_name)
        fmu._wavecosim_key = _key(path, md.guid)
        return fmu
    fmu = FMU2SlaveTable(guid=md.guid, unzipDirectory=unzipdir,
                         modelIdentifier=md.coSimulation.modelIdentifier,
                         instanceName=instance_name)
    fmu._wavecosim_key = _key(path, md.guid)
    return fmu


def unload(fmu: FMU2SlaveTable) -> None:
    """Give back a loaded FMU whose instance has been freed: kept while `keeping_loaded` (up
    to `KEEP_PER_FILE` per file and `KEEP_TOTAL` in all, the file used longest ago giving way),
    else its library freed and its folder removed. Never raises."""
    # pythonfmu put the FMU's resources folder on sys.path at instantiation; take it off
    # again, or a thousand runs leave a thousand dead entries on every import
    resources = str(Path(fmu.unzipDirectory) / "resources")
    sys.path[:] = [p for p in sys.path if p.rstrip("/") != resources]
    fmu.component = None
    key = getattr(fmu, "_wavecosim_key", None)
    evicted = [fmu]
    if key is not None and _kept.on:
        with _kept.lock:
            free = _kept.free.setdefault(key, []) if _kept.pid == os.getpid() else None
            if free is not None and len(free) < KEEP_PER_FILE:
                free.append(fmu)
                _kept.free.move_to_end(key)
                evicted = []
                while sum(len(v) for v in _kept.free.values()) > KEEP_TOTAL:
                    oldest = next(iter(_kept.free))      # never empty: emptied ones go
                    evicted.append(_kept.free[oldest].pop(0))
                    if not _kept.free[oldest]:
                        del _kept.free[oldest]
    for old in evicted:
        _free(old)


def _free(fmu: FMU2SlaveTable) -> None:
    try:
        release_pythonfmu_library(fmu.dll)
        fmu.freeLibrary()
    except Exception:    # a library that will not unload: its folder goes all the same
        pass
    shutil.rmtree(fmu.unzipDirectory, ignore_errors=True)


def kept() -> int:
    """How many loaded FMUs are kept now (unused, ready for the next instance)."""
    return sum(len(v) for v in _kept.free.values())


def _free_kept() -> None:
    with _kept.lock:
        if _kept.pid != os.getpid():
            return
        free, _kept.free = _kept.free, OrderedDict()
    for fmus in free.values():
        for fmu in fmus:
            _free(fmu)


@contextlib.contextmanager
def keeping_loaded():
    """Within: freed instances leave their FMU loaded for the next instance of the same file
    (see the module docstring); at the end of the outermost one, unless `keep_loaded` made it
    the process's way, everything kept is freed."""
    _kept.depth += 1
    try:
        yield
    finally:
        _kept.depth -= 1
        if not _kept.on:
            _free_kept()


def keep_loaded() -> None:
    """Keep loaded FMUs for the rest of this process's life (freed at exit): what a sweep's
    worker process does, whose every task is a run of the same FMUs."""
    if not _kept.for_life:
        _kept.for_life = True
        atexit.register(_free_kept)

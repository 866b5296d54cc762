"""pythonfmu's binaries at process exit: free their interpreter state before it is too late.

Needs nothing but ctypes, so it is apart from `cosim.fmu` (which calls it whenever it frees an
FMU instance); importing it registers the exit hook for the binaries still loaded then.
"""

from __future__ import annotations

import atexit
import ctypes
import os

__all__ = ["release_pythonfmu_library"]


def release_pythonfmu_library(dll) -> None:
    """Drop a pythonfmu binary's process-wide interpreter state while it is safe to.

    pythonfmu 0.7 keeps a static ``std::shared_ptr<PyState>`` and resets it from an
    ``__attribute__((destructor))`` function. Its own std::thread keeps the library loaded, so
    that destructor runs only at process exit, after the static shared_ptr has already been
    destroyed: a double free that aborts the process at exit now and then ("corrupted
    double-linked list"; valgrind shows the invalid access in finalizePythonInterpreter).
    Calling the exported ``finalizePythonInterpreter`` ourselves empties the shared_ptr while
    everything is alive (instances still running keep their own reference; a later instance
    makes a new state), so nothing is left to free twice.
    """
    fin = getattr(dll, "finalizePythonInterpreter", None) if dll is not None else None
    if fin is not None:
        fin.restype = None
        fin.argtypes = []
        fin()


def _release_loaded_pythonfmu_libraries() -> None:
    """At interpreter exit: the same for every pythonfmu binary still loaded in the process
    (FMUs loaded by other engines, e.g. libcosim or fmpy.ssp, in this process)."""
    try:
        with open("/proc/self/maps") as f:
            paths = {line.split()[-1] for line in f if line.rstrip().endswith(".so")}
    except OSError:
        return
    for path in paths:
        if "/binaries/" not in path:
            continue
        try:
            dll = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LOCAL)
        except OSError:
            continue
        try:
            release_pythonfmu_library(dll)
        except Exception:
            pass


atexit.register(_release_loaded_pythonfmu_libraries)

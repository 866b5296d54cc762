"""The user's cache of things this engine derives from files and would otherwise derive again in
every process: ``$WAVECOSIM_CACHE``, else ``$XDG_CACHE_HOME/wavecosim``, else
``~/.cache/wavecosim``. Everything in it is keyed by a digest of what it was made from, so a
stale entry is never found, only left unused; entries are written atomically, and one that
cannot be read is made again. The cache is an optimisation: without one (a read-only home)
everything works, only slower.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import pickle
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

__all__ = ["cache_dir", "load_pickle", "store_pickle", "compiled_library"]

#: At most this many entries are kept in one folder of the cache (the oldest go first).
MAX_ENTRIES = 512


def cache_dir() -> Path:
    """The cache's folder (not created here)."""
    if os.environ.get("WAVECOSIM_CACHE"):
        return Path(os.environ["WAVECOSIM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "wavecosim"


def load_pickle(folder: str, key: str, kind: type):
    """The object stored under ``folder/key``, if there is one of type ``kind``; else None (a
    missing, damaged or foreign entry is the same as none)."""
    path = cache_dir() / folder / f"{key}.pickle"
    try:
        with open(path, "rb") as f:
            value = pickle.load(f)
    except Exception:        # missing, truncated, from another version of a class: make anew
        return None
    return value if isinstance(value, kind) else None


def store_pickle(folder: str, key: str, value) -> None:
    """Store ``value`` under ``folder/key`` (atomically; nothing happens if the cache cannot be
    written), keeping at most `MAX_ENTRIES` entries in the folder."""
    where = cache_dir() / folder
    tmp = None
    try:
        where.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{key}-", suffix=".tmp", dir=where)
        with os.fdopen(fd, "wb") as f:
            pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, where / f"{key}.pickle")
        tmp = None
        _prune(where)
    except (OSError, pickle.PicklingError):
        pass
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _prune(where: Path) -> None:
    entries = list(where.glob("*.pickle"))
    if len(entries) <= MAX_ENTRIES:
        return
    def age(p: Path) -> float:
        try:
            return p.stat().st_mtime
        except OSError:
            return 0.0
    for old in sorted(entries, key=age)[: len(entries) - MAX_ENTRIES // 2]:
        with contextlib.suppress(OSError):
            old.unlink()


def compiled_library(source: Path, what: str, flags: Sequence[str],
                     libs: Sequence[str] = ()) -> ctypes.CDLL | str:
    """The C file ``source`` compiled with ``flags`` into the cache (once: named by its stem
    and a digest of the source and flags, written atomically, as a concurrent build writes the
    same bytes) and loaded; or, when there is none, a str saying why (``what`` names it: "the
    compiled loop"): no source, no C compiler (gcc, cc or $CC), the compiler failed, a
    read-only cache, a file that cannot be loaded."""
    from .. import ccompile
    try:
        text = source.read_bytes()
    except OSError as exc:           # an install without the package data
        return f"{what}'s source {source} cannot be read: {exc}"
    digest = hashlib.sha256(text + " ".join(flags).encode()).hexdigest()[:16]
    path = cache_dir() / f"{source.stem}-{digest}.so"
    if not path.exists():
        cc = ccompile.compiler()
        if not cc:
            return f"no C compiler (gcc, cc or $CC) to build {what}"
        tmp = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=path.stem, suffix=".so", dir=path.parent)
            os.close(fd)
            done = subprocess.run([cc, *flags, "-o", tmp, str(source), *libs],
                                  capture_output=True, text=True)
            if done.returncode != 0:
                return f"compiling {source.name} with {cc} failed: {done.stderr.strip()[:400]}"
            os.replace(tmp, path)
            tmp = None
        except OSError as exc:       # no such compiler, a read-only cache...
            return f"{what} could not be built into {path.parent}: {exc}"
        finally:
            if tmp is not None and os.path.exists(tmp):
                os.unlink(tmp)
    try:
        return ctypes.CDLL(str(path))
    except OSError as exc:           # e.g. a damaged file in the cache
        return f"{what} {path} could not be loaded: {exc}"

"""The user's cache of things this engine derives from files and would otherwise derive again in
every process: ``$WAVECOSIM_CACHE``, else ``$XDG_CACHE_HOME/wavecosim``, else
``~/.cache/wavecosim``. Everything in it is keyed by a digest of what it was made from, so a
stale entry is never found, only left unused; entries are written atomically, and one that
cannot be read is made again. The cache is an optimisation: without one (a read-only home)
everything works, only slower.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import tempfile
from pathlib import Path

__all__ = ["cache_dir", "load_pickle", "store_pickle"]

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

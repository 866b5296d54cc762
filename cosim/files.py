"""Files written atomically, with the permissions of an ordinary file.

Every file wavecosim writes (result tables, JSON, figures, reports, FMUs, SSP packages) goes
through :func:`atomic_path` or :func:`atomic_write`: it is written under a temporary name in the
destination's folder and renamed onto the destination only when complete, so a reader never sees
a half-written file and an interrupted write leaves the previous file (or nothing) in place. The
temporary file is created with mode 0666 less the process umask, as ``open()`` would create it
(``tempfile.mkstemp`` would make it 0600, and the rename would keep that).
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

__all__ = ["atomic_path", "atomic_write"]


def _reserve(path: Path, suffix: str) -> Path:
    """Create an empty temporary file next to ``path`` (O_EXCL, mode 0666 less the umask)."""
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}{suffix}")
        try:
            os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
            return tmp
        except FileExistsError:
            continue


@contextmanager
def atomic_path(path: str | os.PathLike, *, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path to write the file to; renamed onto ``path`` when the block completes,
    removed when it raises (whatever interrupted it). The folder of ``path`` must exist.

    For writers that take a file name (zip archives, builders); :func:`atomic_write` for the
    common case of writing through a file object. ``suffix`` ends the temporary name, for
    writers that look at it (pythonfmu takes a destination ending in ``.fmu`` for a file).
    """
    path = Path(path)
    tmp = _reserve(path, suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write(path: str | os.PathLike, write: Callable[[IO], None], *,
                 binary: bool = False) -> Path:
    """Write a file atomically through ``write(f)``; return ``path``.

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist.
    write : callable
        Called with the open temporary file (text, UTF-8, ``\\n`` line ends; bytes with
        ``binary=True``).
    """
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") if binary else open(tmp, "w", encoding="utf-8", newline="\n") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
    return path

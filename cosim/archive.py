"""Safe handling of zip archives (FMUs, SSP packages) from outside.

Every member name is checked before anything is extracted: no absolute paths, drive letters,
backslashes or ``..`` segments, no links; extraction writes each member itself, inside the
target folder (a fresh one: no link can be there, and no member may be one), after normalising
its path.
"""

from __future__ import annotations

import os
import shutil
import stat
import zipfile
from pathlib import Path, PurePosixPath

from .errors import ConfigurationError

__all__ = ["ArchiveError", "check_archive", "open_checked", "safe_extract"]


class ArchiveError(ConfigurationError):
    """An archive is unreadable or has a member that could land outside its folder."""


def _bad_member(info: zipfile.ZipInfo) -> str | None:
    name = info.filename
    if not name:
        return "an empty member name"
    if name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":"):
        return f"member {name!r} has an absolute path"
    if "\\" in name:
        return f"member {name!r} contains a backslash"
    if ".." in PurePosixPath(name).parts:
        return f"member {name!r} contains '..'"
    mode = info.external_attr >> 16
    if mode and stat.S_ISLNK(mode):
        return f"member {name!r} is a symbolic link"
    return None


def check_archive(path: str | Path, what: str = "archive") -> list[str]:
    """Names of the members of a zip archive; ArchiveError if it is unreadable or unsafe."""
    with open_checked(path, what) as z:
        return [i.filename for i in z.infolist()]


def open_checked(path: str | Path, what: str = "archive") -> zipfile.ZipFile:
    """The archive, open (close it, e.g. ``with``), every member checked (ArchiveError naming
    the first bad one): to check it and read from it with one opening."""
    path = Path(path)
    try:
        z = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise ArchiveError(f"{what} {str(path)!r} does not exist") from None
    except (zipfile.BadZipFile, OSError) as exc:
        raise ArchiveError(f"{what} {str(path)!r} is not a readable zip archive: {exc}") from None
    for info in z.infolist():
        bad = _bad_member(info)
        if bad:
            z.close()
            raise ArchiveError(f"{what} {str(path)!r} refused: {bad}")
    return z


#: Members this large are worth linking to rather than inflating again (`safe_extract`'s
#: ``reuse``): a spatial robot's FMUs each carry the same 7.7 MB libmujoco.
REUSE_BYTES = 1 << 20


def safe_extract(path: str | Path, target: str | Path, what: str = "archive",
                 skip=None, reuse: dict | None = None) -> Path:
    """Extract a checked archive into ``target`` (which must exist); nothing lands outside.
    ``skip(name)`` true leaves that member out (an FMU's binaries for other platforms).
    The archive is opened once and each folder made once (an FMU is unpacked at every run).
    ``reuse``: a memo of large members (at least `REUSE_BYTES`) extracted before, by name,
    CRC-32 and size: such a member found there, its file still present with that size, is
    hard-linked from it instead of inflated again (else extracted, and remembered)."""
    target = Path(target).resolve()
    root = str(target)
    made = {root}
    with open_checked(path, what) as z:
        for info in z.infolist():
            if skip is not None and skip(info.filename):
                continue
            dest = os.path.normpath(os.path.join(root, info.filename))
            if dest != root and not dest.startswith(root + os.sep):    # belt and braces
                raise ArchiveError(f"{what} {str(path)!r} refused: member {info.filename!r} "
                                   f"resolves outside the extraction folder")
            folder = dest if info.is_dir() else os.path.dirname(dest)
            if folder not in made:
                os.makedirs(folder, exist_ok=True)
                made.add(folder)
            if not info.is_dir():
                key = None
                if reuse is not None and info.file_size >= REUSE_BYTES:
                    key = (os.path.basename(info.filename), info.CRC, info.file_size)
                    if _link(reuse.get(key), dest, info.file_size):
                        continue
                with z.open(info) as src, open(dest, "wb") as out:
                    shutil.copyfileobj(src, out, 1 << 20)
                if key is not None:
                    reuse[key] = dest
    return target


def _link(source: str | None, dest: str, size: int) -> bool:
    """Hard-link ``dest`` to ``source`` if that file is there with ``size`` bytes."""
    try:
        if source is None or os.path.getsize(source) != size:
            return False
        os.link(source, dest)
        return True
    except OSError:
        return False

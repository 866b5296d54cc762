"""Robots of example-robot-data (the optional extra ``wavecosim[robots]``: 69 URDF files of
real robots, offline, about 420 MB installed), by name: ``panda``, ``ur5``, ``talos`` ... .

The package installs its files under ``<site-packages>/cmeel.prefix/share/example-robot-data/
robots``; a robot is named by its URDF file's stem (``panda``, ``ur5_robot``,
``talos_reduced``) or by one of the short names of :data:`ALIASES`. Never required: without it
a name is refused with the command that installs it.
"""

from __future__ import annotations

import sys
from functools import lru_cache
from pathlib import Path

from ...parameters import ParameterError, closest

__all__ = ["ALIASES", "example_root", "example_robots", "example_robot"]

#: Short names of some robots (the others by their file's stem).
ALIASES = {"ur3": "ur3_robot", "ur5": "ur5_robot", "ur10": "ur10_robot",
           "talos": "talos_reduced", "iiwa": "iiwa", "kinova": "kinova", "tiago": "tiago"}

_DATA = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


def example_root() -> Path | None:
    """Where example-robot-data's robots are installed, or None."""
    for entry in sys.path:
        folder = Path(entry or ".") / _DATA
        if folder.is_dir():
            return folder
    return None


@lru_cache(maxsize=4)
def _robots(root: Path) -> dict[str, Path]:
    return {f.stem: f for f in sorted(root.rglob("*.urdf"))}


def example_robots() -> dict[str, Path]:
    """Every URDF of example-robot-data by its stem (empty when it is not installed)."""
    root = example_root()
    return {} if root is None else dict(_robots(root))


def example_robot(name: str) -> Path:
    """The URDF of example-robot-data's robot ``name`` (a stem or an alias); a ParameterError
    naming the closest when there is none, or saying how to install the package."""
    robots = example_robots()
    if not robots:
        raise ParameterError(
            f"robot {name!r}: example-robot-data is not installed (pip install "
            f"'wavecosim[robots]', about 420 MB)", parameter="robot", value=name, owner="plant")
    stem = ALIASES.get(name, name)
    if stem not in robots:
        near = closest(name, [*robots, *ALIASES])
        hint = f"; closest: {', '.join(near)}" if near else ""
        raise ParameterError(
            f"robot {name!r} is not in example-robot-data{hint} ({len(robots)} robots: "
            f"{', '.join(robots)})", parameter="robot", value=name, owner="plant")
    return robots[stem]

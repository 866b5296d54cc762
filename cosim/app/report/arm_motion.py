"""What an animation of the arm shows, taken from a run's result table.

Every drawn point comes from the recorded joint angles through the plant's own kinematics
(`plant.PlanarArm.joint_positions`): the real arm from ``q[i]``, the arm C#1 believes in from
``q`` with ``qv[j]`` in place of C#2's joints (wave-variable runs), the target pose from the
recorded error (``r_d = f(q) + e_true``, or ``f(q1, q_v) + e_ctrl`` where only C#1's error was
recorded), the contact force from ``F_ext.x|y``. Columns may carry a component prefix
(``plant.q[1]``, ``c1.qv[1]``: a system written out component by component, an SSP run).

The environment (a wall, an anchor) is not in the table; it is passed in, or read from the
result's JSON under ``"environment"``: a list of ``{"kind": "wall", "point": [x, y], "normal":
[nx, ny]}`` (the normal points into free space) and ``{"kind": "anchor", "point": [x, y]}``.
"""

from __future__ import annotations

import json
import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ....plant import PlanarArm
from ...errors import ConfigurationError

__all__ = ["Wall", "Anchor", "environment_from_json", "ArmMotion", "arm_motion", "View",
           "fit_view", "arms_from_parameters", "read_result", "frame_times", "joint_count",
           "needed_columns", "DEFAULT_FRAMES"]

#: Frames kept for an HTML animation: enough for a 17 Hz oscillation over 0.3 s (Fig. 8) at
#: about 14 frames a period, few enough that seven runs stay a few hundred kB in the report.
DEFAULT_FRAMES = 300

_JOINT = re.compile(r"^(?:(?P<prefix>[^\[\]]+)\.)?(?P<name>q|qv)\[(?P<i>\d+)\]$")
_AXES = ("x", "y", "phi")


@dataclass(frozen=True)
class Wall:
    """A wall: the line through ``point`` [m] with unit ``normal`` pointing into free space."""

    point: tuple[float, float]
    normal: tuple[float, float]


@dataclass(frozen=True)
class Anchor:
    """The anchor of a spring-damper holding the tip (a hand), at ``point`` [m]."""

    point: tuple[float, float]


def environment_from_json(items: Sequence[Mapping] | None) -> tuple:
    """Walls and anchors from their JSON form (see the module's docstring); ``()`` for None."""
    out = []
    for k, item in enumerate(items or ()):
        kind = item.get("kind") if isinstance(item, Mapping) else None
        try:
            if kind == "wall":
                nx, ny = map(float, item["normal"])
                norm = math.hypot(nx, ny)
                if not norm > 0:
                    raise ValueError("normal (0, 0)")
                out.append(Wall(tuple(map(float, item["point"])), (nx / norm, ny / norm)))
            elif kind == "anchor":
                out.append(Anchor(tuple(map(float, item["point"]))))
            else:
                raise ValueError(f"kind {kind!r}, expected 'wall' or 'anchor'")
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigurationError(f"environment entry {k}: {exc}") from None
    return tuple(out)


def arms_from_parameters(parameters: Mapping | None, n: int,
                         source: str = "the result") -> tuple[PlanarArm, PlanarArm]:
    """``(real arm, C#1's model of it)`` from a run's parameters (``l``, ``model_l``); the
    default robot when they name no lengths and it has ``n`` links (``source`` names the
    result in the error otherwise)."""
    p = parameters or {}
    lengths = p.get("l") or PlanarArm().l
    if len(lengths) != n:
        raise ConfigurationError(
            f"{source} has {n} joints but the link lengths are {list(lengths)} "
            f"({len(lengths)} links): give the lengths (--lengths)")
    model = p.get("model_l") or lengths
    return PlanarArm(lengths, [1.0] * n), PlanarArm(model, [1.0] * n)


@dataclass
class ArmMotion:
    """The frames of one run's animation (all arrays have one row per frame).

    Attributes
    ----------
    title : str
    time : ndarray, shape (F,)
    joints : ndarray, shape (F, n + 1, 2)
        Base, joints and tip of the real arm [m].
    virtual : ndarray or None, shape (F, n + 1, 2)
        The arm with ``q_v`` in place of C#2's joints, for wave-variable runs.
    target : ndarray or None, shape (F, 3)
        Target pose ``x, y, phi``.
    error : ndarray or None, shape (F, 3)
        True tip error ``r_d - f(q)``.
    force : ndarray or None, shape (F, 2)
        Force on the tip [N].
    environment : tuple of Wall and Anchor
    t_end : float
        Last recorded time.
    note : str
        How the run ended, shown once the animation reaches ``t_end``.
    """

    title: str
    time: np.ndarray
    joints: np.ndarray
    virtual: np.ndarray | None
    target: np.ndarray | None
    error: np.ndarray | None
    force: np.ndarray | None
    environment: tuple
    t_end: float
    note: str = ""

    @property
    def tip(self) -> np.ndarray:
        """The tip of the real arm, shape (F, 2)."""
        return self.joints[:, -1, :]


def _find(columns: Sequence[str], name: str) -> str | None:
    """The column ``name`` or ``<prefix>.name``, the unprefixed one first."""
    if name in columns:
        return name
    return next((c for c in columns if c.endswith("." + name)), None)


def _joint_columns(columns: Sequence[str], what: str) -> dict[int, str]:
    found = {}
    for c in columns:
        m = _JOINT.match(c)
        if m and m["name"] == what:
            found.setdefault(int(m["i"]), c)
    return found


def _check_columns(names: Sequence[str], source: str) -> dict[int, str]:
    """The joint columns ``{i: name}`` (i = 1..n); ConfigurationError naming what is missing."""
    q_cols = _joint_columns(names, "q")
    if "time" not in names:
        raise ConfigurationError(f"{source} has no column 'time'")
    if not q_cols:
        raise ConfigurationError(f"{source} has no joint columns q[1], q[2], ... (columns: "
                                 f"{', '.join(names[:8])}{', ...' if len(names) > 8 else ''})")
    missing = [f"q[{i}]" for i in range(1, max(q_cols) + 1) if i not in q_cols]
    if missing:
        raise ConfigurationError(f"{source} has no column {', '.join(missing)}")
    return q_cols


def joint_count(columns: Sequence[str]) -> int:
    """The number of joints ``q[i]`` (with or without a component prefix) among ``columns``."""
    return len(_joint_columns(columns, "q"))


def needed_columns(columns: Sequence[str]) -> list[str]:
    """The columns of a result table an animation reads (the rest need not be loaded)."""
    names = ["time", *_joint_columns(columns, "q").values(),
             *_joint_columns(columns, "qv").values()]
    for group in ("e_true", "e_ctrl", "F_ext"):
        names += [c for a in _AXES if (c := _find(columns, f"{group}.{a}"))]
    return [c for c in dict.fromkeys(names) if c in columns]


def frame_times(t0: float, t1: float, every: float) -> np.ndarray:
    """Times ``t0, t0 + every, ...`` before ``t1``, then ``t1``: the frames of a video, which
    has ``ceil((t1 - t0) / every) + 1`` of them (``every``: speed / fps)."""
    count = max(math.ceil((t1 - t0) / every - 1e-9), 0)
    return np.append(t0 + every * np.arange(count), t1)


def _rows(time: np.ndarray, max_frames: int, times: Sequence[float] | None) -> np.ndarray:
    """Row indices of the frames: the last row at or before each of ``times``, else every
    k-th row with the last one, at most ``max_frames``."""
    if times is not None:
        return np.clip(np.searchsorted(time, np.asarray(times) + 1e-12, side="right") - 1, 0,
                       len(time) - 1)
    stride = max(1, math.ceil((len(time) - 1) / max(max_frames - 1, 1)))
    rows = np.arange(0, len(time), stride)
    return rows if rows[-1] == len(time) - 1 else np.append(rows, len(time) - 1)


def arm_motion(columns: Mapping[str, np.ndarray], *, arm: PlanarArm,
               model: PlanarArm | None = None, title: str = "", environment: Sequence = (),
               max_frames: int = DEFAULT_FRAMES, every: float | None = None,
               note: str = "", source: str = "the result") -> ArmMotion:
    """The frames of an animation from a run's columns.

    Parameters
    ----------
    columns : mapping of str to ndarray
        ``time``, ``q[1..n]`` and what else there is (see the module's docstring).
    arm, model : PlanarArm
        The robot, and C#1's model of it (for the virtual arm; default ``arm``).
    every : float, optional
        Frames at `frame_times` ``(t_0, t_end, every)`` [s] (each the last recorded row at or
        before its time); default: at most ``max_frames`` rows evenly spaced, the last one
        included.
    source : str
        Names the table in error messages.

    Raises
    ------
    ConfigurationError
        The columns lack the time or the joint angles, or have no rows.
    """
    names = list(columns)
    q_cols = _check_columns(names, source)
    n = len(q_cols)
    if n != arm.n:
        raise ConfigurationError(f"{source} has {n} joints but the arm has {arm.n} links")
    time = np.asarray(columns["time"], dtype=float)
    if len(time) == 0:
        raise ConfigurationError(f"{source} has no rows")
    rows = _rows(time, max_frames, None if every is None else
                 frame_times(float(time[0]), float(time[-1]), every))
    q = np.column_stack([np.asarray(columns[q_cols[i]], dtype=float)[rows]
                         for i in range(1, n + 1)])
    joints = np.array([arm.joint_positions(qk) for qk in q.tolist()])
    pose = np.array([arm.forward_kinematics(qk) for qk in q.tolist()])
    model = model or arm
    virtual = qv = None
    qv_cols = _joint_columns(names, "qv")
    if qv_cols:
        qv = q.copy()
        for i, c in qv_cols.items():
            qv[:, i - 1] = np.asarray(columns[c], dtype=float)[rows]
        virtual = np.array([model.joint_positions(qk) for qk in qv.tolist()])

    def group(name):
        cols = [_find(names, f"{name}.{a}") for a in _AXES]
        return (np.column_stack([np.asarray(columns[c], dtype=float)[rows] for c in cols])
                if all(cols) else None)

    target = None
    if (e := group("e_true")) is not None:
        target = pose + e
    elif (e := group("e_ctrl")) is not None and qv is not None:
        target = np.array([model.forward_kinematics(qk) for qk in qv.tolist()]) + e
    force = group("F_ext")
    return ArmMotion(title=title, time=time[rows], joints=joints, virtual=virtual,
                     target=target, error=None if target is None else target - pose,
                     force=None if force is None else force[:, :2],
                     environment=tuple(environment), t_end=float(time[-1]), note=note)


@dataclass(frozen=True)
class View:
    """World [m] to pixels of one panel: ``(origin_x + scale x, origin_y - scale y)``."""

    width: int
    height: int
    scale: float               # px per m
    origin: tuple[float, float]

    def pixel(self, x, y):
        """Pixel coordinates (from the panel's top left corner) of world point(s) ``x, y``."""
        return (self.origin[0] + self.scale * np.asarray(x),
                self.origin[1] - self.scale * np.asarray(y))

    def limits(self) -> tuple[float, float, float, float]:
        """``(x_left, x_right, y_bottom, y_top)`` [m] of the whole panel."""
        s, (ox, oy) = self.scale, self.origin
        return -ox / s, (self.width - ox) / s, (oy - self.height) / s, oy / s


#: Pixels kept free at the top of a panel for the title, time and tip error.
TEXT_BAND = 58


def fit_view(motions: Sequence[ArmMotion], width: int = 480, height: int = 420,
             margin: float = 0.06) -> View:
    """One view in which every frame of every motion fits (the same scale for runs shown side
    by side), below the text band, with ``margin`` [m] around."""
    pts = [np.zeros((1, 2))]
    for m in motions:
        pts += [m.joints.reshape(-1, 2)]
        pts += [] if m.virtual is None else [m.virtual.reshape(-1, 2)]
        pts += [] if m.target is None else [m.target[:, :2]]
        pts += [np.array([e.point]) for e in m.environment]
    pts = np.concatenate(pts)
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    span = np.maximum(hi - lo, 0.2)
    centre = (lo + hi) / 2
    usable = height - TEXT_BAND
    scale = float(min(width / span[0], usable / span[1]))
    origin = (width / 2 - scale * centre[0], TEXT_BAND + usable / 2 + scale * centre[1])
    return View(width, height, scale, (float(origin[0]), float(origin[1])))


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text()) if path.is_file() else {}
    except (OSError, ValueError) as exc:
        raise ConfigurationError(f"{path}: not a result's JSON ({exc})") from None


def read_result(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """The columns an animation needs from a result CSV, and the JSON written beside it
    (``{}`` when there is none).

    Raises
    ------
    ConfigurationError
        The file is missing, empty or not a result table (one line naming the file).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError(f"{path}: no such result file")
    with open(path, encoding="utf-8", errors="replace") as f:
        header = [c.strip() for c in f.readline().strip().split(",")]
    if header == [""]:
        raise ConfigurationError(f"{path}: empty file, expected a result table (CSV)")
    _check_columns(header, str(path))
    wanted = needed_columns(header)
    try:
        with warnings.catch_warnings():     # no rows: said below, by arm_motion
            warnings.simplefilter("ignore", UserWarning)
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2,
                              usecols=[header.index(c) for c in wanted])
    except ValueError as exc:
        raise ConfigurationError(f"{path}: not a result table of numbers ({exc})") from None
    return {c: data[:, k] for k, c in enumerate(wanted)}, _read_json(path.with_suffix(".json"))

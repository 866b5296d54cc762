"""A spatial robot (a mobile manipulator, a humanoid upper body: a tree of joints), animated in
3-D as self-contained HTML: a canvas drawn by a small script of this package
(`robot3d_player.js`: perspective camera, orbit by drag, pan by shift- or right-drag, zoom by
wheel or pinch, play/pause, a time slider, speed; no network, no libraries). GIF and MP4 of the
same scene from the page's start view: `robot3d_video`.

The caller gives, per run, the world positions of the robot's points at every sample
(`RobotMotion3D`: its joint origins, then its tip) and how they hang together (``parents``);
this module checks them, keeps at most ``frames`` samples (the first and the last included),
works out the scene (ground grid, world axes, walls sized to the motion, the scale of the
force arrows, a camera that shows the whole motion) and writes the page. Positions are
stored to 0.1 mm as little-endian int16 in base64 (a third of the size of JSON numbers);
:func:`unpack` reads them back.

Several runs of one call are drawn side by side (``layout="side"``, the default: one panel
each, one camera for all, so that orbiting one orbits all) or in one panel in distinct colours
(``layout="overlay"``: for runs of one robot whose difference is small).
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

from ...errors import ConfigurationError
from ...files import atomic_write

__all__ = ["RobotMotion3D", "Plane", "Camera", "Scene", "DEFAULT_FRAMES", "SPEEDS", "MARKERS",
           "PANEL", "ORBIT", "ZOOM", "GHOST", "check_motions", "check_walls", "frame_rows",
           "page_scene", "select_frames", "scene", "fit_camera", "pack", "unpack", "auto_speed",
           "widget_data", "robot_motion_fragment", "robot_player_script",
           "robot_motion_html", "write_robot_motion_html"]

#: At most this many frames of each run in a page (the first and last sample included).
DEFAULT_FRAMES = 300
#: The speed control's choices, simulated seconds per second (as the planar player's).
SPEEDS = (0.02, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0)
#: Flat colours (RGB) of the markers at the tip, a root (the base), the target, and of the
#: force arrow: unique on the canvas and in the video, so that a picture shows where each was
#: drawn (in step with robot3d_player.js).
MARKERS = {"tip": (220, 0, 0), "base": (0, 102, 204), "target": (0, 150, 0),
           "force": (150, 0, 150)}
#: Size [px] of one panel (one run, or all runs overlaid).
PANEL = (520, 460)
#: Bands [px] at the top (title, time, tip error, force) and bottom (scales) of a panel that
#: the start view keeps free, and the padding around the fitted motion.
TOP, BOTTOM, PAD = 46, 20, 10
#: Vertical field of view of the camera [rad] over the panel's free height.
FOV = math.radians(40.0)
#: Elevation of the start view [rad]; its azimuth is the first of `AZIMUTHS` [deg] from which
#: every wall is seen from its free side.
ELEVATION = math.radians(25.0)
AZIMUTHS = (-60, -120, 60, 120, -30, -150, 30, 150, 0, 180)
#: A wall is drawn as a rectangle over the scene's box, neither side shorter than this fraction
#: of the other.
WALL_ASPECT = 0.6
#: Orbit: radians of azimuth (elevation) per pixel dragged right (down).
ORBIT = 0.008
#: Zoom: the camera's distance is multiplied by exp(ZOOM * wheel deltaY [px]).
ZOOM = 0.0015
#: Colours of the robots of an overlay, run by run (side by side: the first for all).
PALETTE = ("#37474f", "#a0522d", "#00796b", "#6a1b9a", "#827717", "#ad1457")
#: The ghost (the virtual configuration) is drawn where it is more than this [m] from the
#: real robot (C#1's own joints coincide with the real ones).
GHOST = 1e-3
#: Nominal resolution of what is stored: positions [m], forces [N], times [s] (decimals).
POSITION_STEP, FORCE_STEP, TIME_DECIMALS = 1e-4, 1e-3, 6


@dataclass(frozen=True)
class RobotMotion3D:
    """One run of a spatial robot.

    Attributes
    ----------
    time : ndarray, shape (T,)
        Sample times [s], non-decreasing.
    points : ndarray, shape (T, K, 3)
        World positions [m] of the real robot's joint origins, then its tip (index K-1).
    parents : tuple of int, length K
        The point each point hangs from (-1: a root, drawn as a base marker on a pedestal);
        segment k joins ``points[parents[k]]`` and ``points[k]``.
    virtual : ndarray or None, shape (T, K, 3)
        The configuration C#1 believes in (its own joints real, C#2's replaced by the virtual
        coordinates q_v), drawn as a dashed ghost; None if the run has none.
    labels : tuple of str, length K
        Joint names, then "tip".
    target : ndarray or None, shape (3,) or (T, 3)
        The target tip position [m].
    force : ndarray or None, shape (T, 3)
        Contact force on the tip [N], world frame.
    title : str
    """

    time: np.ndarray
    points: np.ndarray
    parents: tuple[int, ...]
    virtual: np.ndarray | None
    labels: tuple[str, ...]
    target: np.ndarray | None
    force: np.ndarray | None
    title: str = ""


@dataclass(frozen=True)
class Plane:
    """A wall: the plane through ``point`` [m] with unit ``normal`` pointing into free space."""

    point: tuple[float, float, float]
    normal: tuple[float, float, float]


# ---- checking ------------------------------------------------------------------------------

def _array(value, what: str, name: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{name}: {what} is not an array of numbers ({exc})") from None
    return a


def _finite(a: np.ndarray, what: str, name: str) -> None:
    bad = np.argwhere(~np.isfinite(a))
    if len(bad):
        where = ", ".join(f"{i}" for i in bad[0])
        raise ConfigurationError(f"{name}: {what} (shape {a.shape}) has {len(bad)} non-finite "
                                 f"value(s), the first at index [{where}]")


def _check_tree(parents, count: int, name: str) -> tuple[int, ...]:
    try:
        parents = tuple(parents)
    except TypeError:
        raise ConfigurationError(f"{name}: parents is {parents!r}, expected a sequence of "
                                 f"{count} point indices") from None
    if len(parents) != count:
        raise ConfigurationError(f"{name}: parents has {len(parents)} entries but points has "
                                 f"K = {count} per frame: one parent per point")
    out = []
    for k, p in enumerate(parents):
        if isinstance(p, bool) or not isinstance(p, (int, np.integer)):
            raise ConfigurationError(f"{name}: parents[{k}] = {p!r} is not a point index")
        if not -1 <= p < count:
            raise ConfigurationError(f"{name}: parents[{k}] = {p} is not a point index (-1 for "
                                     f"a root, else 0..{count - 1})")
        if p == k:
            raise ConfigurationError(f"{name}: parents[{k}] = {k}: a point cannot hang from "
                                     f"itself (parents must form a tree)")
        out.append(int(p))
    done = [False] * count
    for k in range(count):
        path, j = [], k
        while j != -1 and not done[j]:
            if j in path:
                cycle = path[path.index(j):] + [j]
                raise ConfigurationError(
                    f"{name}: parents {tuple(out)} do not form a tree: the points "
                    f"{' -> '.join(map(str, cycle))} hang from each other in a cycle (no root)")
            path.append(j)
            j = out[j]
        for j in path:
            done[j] = True
    return tuple(out)


@dataclass(frozen=True)
class _Run:
    """A checked motion: float arrays of the shapes `RobotMotion3D` states."""

    title: str
    time: np.ndarray
    points: np.ndarray
    parents: tuple[int, ...]
    virtual: np.ndarray | None
    labels: tuple[str, ...]
    target: np.ndarray | None      # (1, 3) or (T, 3)
    force: np.ndarray | None

    @property
    def tip(self) -> np.ndarray:
        return self.points[:, -1, :]


def _check_motion(m, k: int) -> _Run:
    title = str(getattr(m, "title", "") or "")
    name = f"motion {k}" + (f" ({title!r})" if title else "")
    try:
        fields = {f: getattr(m, f) for f in ("time", "points", "parents", "virtual", "labels",
                                               "target", "force")}
    except AttributeError as exc:
        raise ConfigurationError(f"{name}: not a RobotMotion3D ({exc})") from None
    time = _array(fields["time"], "time", name)
    if time.ndim != 1:
        raise ConfigurationError(f"{name}: time has shape {time.shape}, expected (T,)")
    count = len(time)
    if count == 0:
        raise ConfigurationError(f"{name}: time has shape (0,): an empty motion, nothing to "
                                 f"animate")
    _finite(time, "time", name)
    if np.any(np.diff(time) < 0):
        i = int(np.argmax(np.diff(time) < 0))
        raise ConfigurationError(f"{name}: time decreases at sample {i + 1} ({time[i]:g} -> "
                                 f"{time[i + 1]:g}); expected non-decreasing times")
    points = _array(fields["points"], "points", name)
    if points.ndim != 3 or points.shape[0] != count or points.shape[2] != 3:
        raise ConfigurationError(f"{name}: points has shape {points.shape}, expected (T, K, 3) "
                                 f"with T = {count} (time has shape {time.shape})")
    n = points.shape[1]
    if n == 0:
        raise ConfigurationError(f"{name}: points has shape {points.shape}: no points (K = 0)")
    _finite(points, "points", name)
    parents = _check_tree(fields["parents"], n, name)
    labels = fields["labels"]
    labels = (labels,) if isinstance(labels, str) else tuple(labels or ())
    if len(labels) != n:
        raise ConfigurationError(f"{name}: labels has {len(labels)} names but points has K = "
                                 f"{n} per frame (shape {points.shape}): joint names, then "
                                 f"'tip'")
    virtual = fields["virtual"]
    if virtual is not None:
        virtual = _array(virtual, "virtual", name)
        if virtual.shape != points.shape:
            raise ConfigurationError(f"{name}: virtual has shape {virtual.shape} but points "
                                     f"has shape {points.shape}: the same structure expected")
        _finite(virtual, "virtual", name)
    target = fields["target"]
    if target is not None:
        target = _array(target, "target", name)
        if target.shape == (3,):
            target = target[None, :]
        elif target.shape != (count, 3):
            raise ConfigurationError(f"{name}: target has shape {target.shape}, expected (3,) "
                                     f"or (T, 3) = ({count}, 3)")
        _finite(target, "target", name)
    force = fields["force"]
    if force is not None:
        force = _array(force, "force", name)
        if force.shape != (count, 3):
            raise ConfigurationError(f"{name}: force has shape {force.shape}, expected (T, 3) "
                                     f"= ({count}, 3)")
        _finite(force, "force", name)
    return _Run(title, time, points, parents, virtual, tuple(map(str, labels)), target, force)


def check_motions(motions: Sequence[RobotMotion3D]) -> tuple[_Run, ...]:
    """The motions, checked (float arrays; a constant target as one row).

    Raises
    ------
    ConfigurationError
        No motion, or one whose fields do not fit together: the message names the motion,
        the field and the shapes found and expected.
    """
    if isinstance(motions, RobotMotion3D):
        motions = (motions,)
    motions = tuple(motions or ())
    if not motions:
        raise ConfigurationError("motions: an empty sequence, nothing to animate (give at "
                                 "least one RobotMotion3D)")
    return tuple(_check_motion(m, k) for k, m in enumerate(motions))


def check_walls(walls: Sequence[Plane]) -> tuple[Plane, ...]:
    """The walls with unit normals; ConfigurationError naming a bad one."""
    out = []
    for k, w in enumerate(walls or ()):
        try:
            point = np.asarray(w.point, dtype=float)
            normal = np.asarray(w.normal, dtype=float)
        except (AttributeError, TypeError, ValueError) as exc:
            raise ConfigurationError(f"walls[{k}]: not a Plane(point, normal) ({exc})") from None
        if point.shape != (3,) or normal.shape != (3,):
            raise ConfigurationError(f"walls[{k}]: point has shape {point.shape} and normal "
                                     f"{normal.shape}, expected (3,) each")
        norm = float(np.linalg.norm(normal))
        if not (np.all(np.isfinite(point)) and math.isfinite(norm) and norm > 0):
            raise ConfigurationError(f"walls[{k}]: point {tuple(point.tolist())} with normal "
                                     f"{tuple(normal.tolist())}: no plane (finite point, "
                                     f"non-zero normal expected)")
        out.append(Plane(tuple(map(float, point)), tuple(float(c) for c in normal / norm)))
    return tuple(out)


# ---- frames ------------------------------------------------------------------------------

def frame_rows(count: int, frames: int = DEFAULT_FRAMES) -> np.ndarray:
    """Indices of the samples kept of ``count``: every k-th one and the last, at most
    ``frames`` (at least 2), the first and last included."""
    if count <= frames:
        return np.arange(count)
    stride = math.ceil((count - 1) / (frames - 1))
    rows = np.arange(0, count, stride)
    return rows if rows[-1] == count - 1 else np.append(rows, count - 1)


def _check_frames(frames) -> int:
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 2:
        raise ConfigurationError(f"frames = {frames!r}: expected a whole number >= 2 (the "
                                 f"first and the last sample are always kept)")
    return int(frames)


def select_frames(run: _Run, frames: int) -> _Run:
    """``run`` at its `frame_rows` only."""
    rows = frame_rows(len(run.time), _check_frames(frames))

    def cut(a):
        return None if a is None else a[rows]
    target = run.target
    if target is not None and len(target) > 1:
        target = target[rows]
    return _Run(run.title, run.time[rows], run.points[rows], run.parents,
                cut(run.virtual), run.labels, target, cut(run.force))


# ---- the scene: camera, grid, walls, scales ----------------------------------------------

@dataclass(frozen=True)
class Camera:
    """A perspective camera orbiting ``target`` (z up): the eye at ``target + distance *
    (cos el cos az, cos el sin az, sin el)``; a point with camera coordinates (x right, y up,
    z depth) is drawn at ``(centre_x + focal x / z, centre_y - focal y / z)`` px of its panel.
    The player (robot3d_player.js) uses the same formulas."""

    target: tuple[float, float, float]
    azimuth: float        # rad
    elevation: float      # rad
    distance: float       # m
    focal: float          # px
    centre: tuple[float, float]

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(eye, right, up, forward)``."""
        ca, sa = math.cos(self.azimuth), math.sin(self.azimuth)
        ce, se = math.cos(self.elevation), math.sin(self.elevation)
        back = np.array([ce * ca, ce * sa, se])
        eye = np.asarray(self.target, float) + self.distance * back
        return eye, np.array([-sa, ca, 0.0]), np.array([-se * ca, -se * sa, ce]), -back

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``(..., 2)`` within the panel and depths ``(...)`` [m] of world points
        ``(..., 3)``."""
        eye, u, v, w = self.basis()
        r = np.asarray(points, float) - eye
        x, y, z = r @ u, r @ v, r @ w
        px = np.stack([self.centre[0] + self.focal * x / z,
                       self.centre[1] - self.focal * y / z], axis=-1)
        return px, z

    def moved(self, **changes) -> Camera:
        """This camera with some fields changed (an orbit, a zoom)."""
        return Camera(**{**self.__dict__, **changes})

    def to_json(self) -> dict:
        return {"target": [float(c) for c in self.target], "azimuth": self.azimuth,
                "elevation": self.elevation, "distance": self.distance, "focal": self.focal,
                "centre": [float(c) for c in self.centre]}


def fit_camera(points: np.ndarray, *, width: int, height: int, azimuth: float,
               elevation: float = ELEVATION, fov: float = FOV, top: int = TOP,
               bottom: int = BOTTOM, pad: int = PAD) -> Camera:
    """The camera looking from ``azimuth``, ``elevation`` [rad] that draws every one of
    ``points`` (N, 3) inside the panel less its text bands and ``pad``, as large as it can,
    their drawing centred."""
    pts = np.asarray(points, float).reshape(-1, 3)
    hw, hh = width / 2 - pad, (height - top - bottom) / 2 - pad
    focal = hh / math.tan(fov / 2)
    centre = (width / 2, top + (height - top - bottom) / 2)
    target = (pts.min(axis=0) + pts.max(axis=0)) / 2
    cam = Camera(tuple(target), azimuth, elevation, 1.0, focal, centre)
    size = float(np.max(pts.max(axis=0) - pts.min(axis=0))) or 1.0
    for _ in range(6):
        _, u, v, w = cam.basis()
        rel = pts - np.asarray(cam.target)
        x, y, z = rel @ u, rel @ v, rel @ w
        distance = float(max(np.max(focal * np.abs(x) / hw - z), np.max(focal * np.abs(y) / hh - z),
                             np.max(-z) + 0.05 * size))
        sx, sy = focal * x / (distance + z), focal * y / (distance + z)
        mid_x, mid_y = (sx.min() + sx.max()) / 2, (sy.min() + sy.max()) / 2
        cam = cam.moved(distance=distance)
        if max(abs(mid_x), abs(mid_y)) < 0.05:
            break
        shift = (u * mid_x + v * mid_y) * distance / focal
        cam = cam.moved(target=tuple(np.asarray(cam.target) + shift))
    _, u, v, w = cam.basis()        # the last shift moved the drawing: fit the distance again
    rel = pts - np.asarray(cam.target)
    x, y, z = rel @ u, rel @ v, rel @ w
    distance = float(max(np.max(focal * np.abs(x) / hw - z), np.max(focal * np.abs(y) / hh - z),
                         np.max(-z) + 0.05 * size))
    return cam.moved(distance=distance, target=tuple(float(c) for c in cam.target))


def _nice(x: float) -> float:
    """The smallest of 1, 2, 2.5, 5 times a power of ten at or above ``x`` > 0."""
    exp = 10.0 ** math.floor(math.log10(x))
    return next(m * exp for m in (1, 2, 2.5, 5, 10) if m * exp >= x * (1 - 1e-9))


def _wall_rectangle(wall: Plane, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The corners (4, 3) of the part of ``wall`` in front of the box ``lo..hi``: the
    rectangle in the plane (one side horizontal where it can) over the box's projection."""
    p, n = np.asarray(wall.point), np.asarray(wall.normal)
    t1 = np.cross(n, [0.0, 0.0, 1.0])
    t1 = t1 / np.linalg.norm(t1) if np.linalg.norm(t1) > 1e-6 else np.array([1.0, 0.0, 0.0])
    t2 = np.cross(n, t1)
    centre = (lo + hi) / 2
    centre = centre - ((centre - p) @ n) * n
    corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])
                        for c in (lo[2], hi[2])]) - centre
    s1, s2 = corners @ t1, corners @ t2
    # neither side shorter than WALL_ASPECT of the other: a robot moving in the plane of the
    # wall's normal (the default robots' walls) would otherwise get a sliver seen edge-on
    (a0, a1), (b0, b1) = (s1.min(), s1.max()), (s2.min(), s2.max())
    half = WALL_ASPECT * max(a1 - a0, b1 - b0) / 2
    if (a1 - a0) / 2 < half:
        a0, a1 = (a0 + a1) / 2 - half, (a0 + a1) / 2 + half
    if (b1 - b0) / 2 < half:
        b0, b1 = (b0 + b1) / 2 - half, (b0 + b1) / 2 + half
    return np.array([centre + a * t1 + b * t2 for a, b in
                     ((a0, b0), (a1, b0), (a1, b1), (a0, b1))])


@dataclass(frozen=True)
class Scene:
    """What a panel shows besides the robots, and how, for every frame of every run.

    Attributes
    ----------
    box : ndarray, shape (2, 3)
        Lowest and highest corner [m] of everything drawn of the motions, the world origin and
        the ground under the roots, with a margin (none below the ground).
    grid_step : float
        Spacing [m] of the ground grid.
    grid : tuple of float
        ``(x0, x1, y0, y1)`` [m] of the ground grid (z = 0).
    axes : float
        Length [m] of the world axes drawn at the origin.
    walls : tuple of ndarray (4, 3)
        The corners of each wall's rectangle, sized to the motion.
    radius : float
        Radius [m] the links and joints are drawn with.
    newtons_per_metre : float
        Scale of the force arrows (0: no force).
    camera : Camera
        The start view of each panel.
    fitted : ndarray, shape (N, 3)
        The points the start view was fitted to (the box's corners, the walls' rectangles,
        the axes' ends, the force arrows' ends; the ground grid may run off the panel).
    """

    box: np.ndarray
    grid_step: float
    grid: tuple[float, float, float, float]
    axes: float
    walls: tuple
    planes: tuple
    radius: float
    newtons_per_metre: float
    camera: Camera
    fitted: np.ndarray


def _motion_points(runs: Sequence[_Run]) -> np.ndarray:
    pts = [np.zeros((1, 3))]
    for r in runs:
        pts.append(r.points.reshape(-1, 3))
        roots = [k for k, p in enumerate(r.parents) if p < 0]
        ground = r.points[:, roots, :].reshape(-1, 3) * [1.0, 1.0, 0.0]
        pts.append(ground)
        if r.virtual is not None:
            pts.append(r.virtual.reshape(-1, 3))
        if r.target is not None:
            pts.append(r.target)
    return np.concatenate(pts)


def scene(runs: Sequence[_Run], walls: Sequence[Plane] = (), *, width: int = PANEL[0],
          height: int = PANEL[1], azimuth: float | None = None,
          elevation: float = ELEVATION) -> Scene:
    """The `Scene` of checked runs (`check_motions`) and walls (`check_walls`): the start
    view looks from ``azimuth`` [rad], default the first of `AZIMUTHS` from which every wall
    is seen from its free side, and fits every frame of every run."""
    pts = _motion_points(runs)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    diag = max(diag, 0.2)
    margin = 0.06 * diag
    box = np.array([lo - margin, hi + margin])
    box[0, 2] = min(lo[2], 0.0) if lo[2] >= -1e-9 else lo[2] - margin
    span = box[1] - box[0]
    step = _nice(max(span[0], span[1], 0.2) / 8)
    grid = (math.floor(box[0, 0] / step) * step, math.ceil(box[1, 0] / step) * step,
            math.floor(box[0, 1] / step) * step, math.ceil(box[1, 1] / step) * step)
    axes = _nice(0.12 * diag)
    radius = float(np.clip(0.009 * diag, 0.004, 0.05))
    forces = [np.linalg.norm(r.force, axis=1).max() for r in runs if r.force is not None]
    peak = max(forces, default=0.0)
    npm = _nice(peak / (0.25 * diag)) if peak > 0 else 0.0
    rects = tuple(_wall_rectangle(w, box[0], box[1]) for w in walls)
    fit = [np.array([[a, b, c] for a in box[:, 0] for b in box[:, 1] for c in box[:, 2]]),
           *rects, np.eye(3) * axes]
    for r in runs:
        if r.force is not None and npm > 0:
            fit.append(r.tip + r.force / npm)
    fit = np.concatenate(fit)
    if azimuth is None:
        azimuth = math.radians(AZIMUTHS[0])
        for deg in AZIMUTHS:
            cam = fit_camera(fit, width=width, height=height, azimuth=math.radians(deg),
                             elevation=elevation)
            eye = cam.basis()[0]
            if all((eye - np.asarray(w.point)) @ np.asarray(w.normal) > 0 for w in walls):
                azimuth = math.radians(deg)
                break
    camera = fit_camera(fit, width=width, height=height, azimuth=azimuth, elevation=elevation)
    return Scene(box, step, grid, axes, rects, tuple(walls), radius, npm, camera, fit)


# ---- encoding ----------------------------------------------------------------------------

def pack(a: np.ndarray, step: float = POSITION_STEP) -> dict:
    """``a`` (..., 3) rounded to multiples of ``step`` (coarser, a multiple of it, where the
    values span more than 65,000 steps) as ``{"o": origin (3,), "s": step, "b": base64 of
    little-endian int16}``: value = o[i % 3] + s * int16[i]."""
    flat = np.asarray(a, float).reshape(-1, 3)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    span = float(np.max(hi - lo))
    step = step * max(1, math.ceil(span / (65000 * step)))
    origin = np.round((lo + hi) / 2 / step) * step
    q = np.round((flat - origin) / step)
    assert np.all(np.abs(q) <= 32767)
    return {"o": [round(float(c), 10) + 0.0 for c in origin], "s": step,
            "b": base64.b64encode(q.astype("<i2").tobytes()).decode("ascii")}


def unpack(packed: dict | None, shape: tuple[int, ...] | None = None) -> np.ndarray | None:
    """The values of a :func:`pack` (N, 3), or reshaped to ``shape``; None for None."""
    if packed is None:
        return None
    q = np.frombuffer(base64.b64decode(packed["b"]), dtype="<i2").reshape(-1, 3)
    out = np.asarray(packed["o"]) + packed["s"] * q
    return out if shape is None else out.reshape(shape)


def auto_speed(duration: float) -> float:
    """The fastest of `SPEEDS` at which ``duration`` [s] plays for at least 6 s (the slowest
    if none)."""
    fits = [s for s in SPEEDS if duration / s >= 6.0]
    return max(fits) if fits else SPEEDS[0]


def page_scene(motions: Sequence[RobotMotion3D], walls: Sequence[Plane] = (), *,
               frames: int = DEFAULT_FRAMES, layout: str = "side",
               panel: tuple[int, int] = PANEL, azimuth: float | None = None):
    """``(runs, walls, Scene)`` of a page: the runs checked and cut to their frames, the walls
    checked, the scene (and its start camera) fitted to what the page holds."""
    if layout not in ("side", "overlay"):
        raise ConfigurationError(f"layout = {layout!r}: expected 'side' or 'overlay'")
    try:
        width, height = (int(c) for c in panel)
    except (TypeError, ValueError):
        raise ConfigurationError(f"panel = {panel!r}: expected (width, height) px") from None
    if width < 200 or height < 200:
        raise ConfigurationError(f"panel = {panel!r}: at least 200 x 200 px expected")
    runs = check_motions(motions)
    walls = check_walls(walls)
    frames = _check_frames(frames)
    runs = tuple(select_frames(r, frames) for r in runs)
    return runs, walls, scene(runs, walls, width=width, height=height, azimuth=azimuth)


def widget_data(motions: Sequence[RobotMotion3D], walls: Sequence[Plane] = (), *,
                frames: int = DEFAULT_FRAMES, speed: float | None = None,
                layout: str = "side", panel: tuple[int, int] = PANEL,
                azimuth: float | None = None) -> dict:
    """The JSON-ready data of one animation (what the player reads)."""
    runs, walls, sc = page_scene(motions, walls, frames=frames, layout=layout, panel=panel,
                                 azimuth=azimuth)
    t0 = float(min(r.time[0] for r in runs))
    t1 = float(max(r.time[-1] for r in runs))
    try:
        speed = auto_speed(t1 - t0) if speed is None else float(speed)
    except (TypeError, ValueError):
        raise ConfigurationError(f"speed = {speed!r}: expected simulated seconds per second "
                                 f"> 0") from None
    if not (speed > 0 and math.isfinite(speed)):
        raise ConfigurationError(f"speed = {speed!r}: expected simulated seconds per second > 0")
    out_runs = []
    for k, r in enumerate(runs):
        colour = PALETTE[k % len(PALETTE)] if layout == "overlay" else PALETTE[0]
        out_runs.append({
            "title": r.title or f"run {k + 1}", "labels": list(r.labels),
            "parents": list(r.parents), "colour": colour,
            "time": [round(float(t), TIME_DECIMALS) + 0.0 for t in r.time],
            "points": pack(r.points),
            "virtual": None if r.virtual is None else pack(r.virtual),
            "target": None if r.target is None else pack(r.target),
            "force": None if r.force is None else pack(r.force, FORCE_STEP)})
    return {"panel": [int(panel[0]), int(panel[1])], "layout": layout, "speed": speed,
            "t0": t0, "t1": t1, "camera": sc.camera.to_json(), "orbit": ORBIT, "zoom": ZOOM,
            "ghost": GHOST,
            "scene": {"grid": {"step": sc.grid_step, "extent": list(sc.grid)},
                      "axes": sc.axes, "radius": sc.radius,
                      "walls": [{"corners": np.round(c, 6).tolist(),
                                 "point": list(w.point), "normal": list(w.normal)}
                                for c, w in zip(sc.walls, sc.planes, strict=True)],
                      "newtons_per_metre": sc.newtons_per_metre},
            "runs": out_runs}


# ---- the page ----------------------------------------------------------------------------

def _fmt(x: float) -> str:
    return f"{x:g}"


def _svg(body: str, width: int = 30) -> str:
    # inline SVG without a namespace attribute: HTML5 needs none (no URL in the page)
    return (f'<svg width="{width}" height="14" viewBox="0 0 {width} 14" '
            f'aria-hidden="true">{body}</svg>')


def _legend(data: dict) -> str:
    runs, sc = data["runs"], data["scene"]
    items = []
    if data["layout"] == "overlay":
        for r in runs:
            items.append((_svg(f'<line x1="2" y1="7" x2="28" y2="7" stroke="{r["colour"]}" '
                               f'stroke-width="5" stroke-linecap="round"/>'), r["title"]))
    else:
        items.append((_svg('<line x1="2" y1="7" x2="22" y2="7" stroke="#37474f" '
                           'stroke-width="5" stroke-linecap="round"/><circle cx="22" cy="7" '
                           'r="4" fill="#f4f6f8" stroke="#37474f" stroke-width="1.5"/>'),
                      "real robot (links, joints)"))
    if any(r["virtual"] for r in runs):
        colour = "#2864f0" if data["layout"] == "side" else "#555"
        items.append((_svg(f'<line x1="1" y1="7" x2="29" y2="7" stroke="{colour}" '
                           f'stroke-opacity="0.7" stroke-width="2.5" stroke-dasharray="6 4"/>'),
                      "virtual configuration C#1 believes in (q_v for C#2's joints), dashed"))
    items.append((_svg('<circle cx="15" cy="7" r="5" fill="rgb(0,102,204)"/>'), "base (root)"))
    items.append((_svg('<circle cx="15" cy="7" r="5" fill="rgb(220,0,0)"/><line x1="0" y1="10" '
                       'x2="10" y2="8" stroke="rgba(255,140,0,0.9)" stroke-width="1.5"/>'),
                  "tip and its path"))
    if any(r["target"] for r in runs):
        items.append((_svg('<path d="M8 7h14M15 0v14" stroke="rgb(0,150,0)" stroke-width="2.5"/>'
                           '<circle cx="15" cy="7" r="4.5" fill="none" stroke="rgb(0,150,0)" '
                           'stroke-width="1.5"/>'), "target"))
    if sc["newtons_per_metre"] > 0:
        items.append((_svg('<line x1="2" y1="7" x2="21" y2="7" stroke="rgb(150,0,150)" '
                           'stroke-width="3"/><path d="M29 7l-9 -5v10z" fill="rgb(150,0,150)"/>'),
                      f"contact force on the tip, {_fmt(sc['newtons_per_metre'])} N per m"))
    if sc["walls"]:
        items.append((_svg('<rect x="3" y="1" width="24" height="12" fill="rgba(120,130,150,0.25)"'
                           ' stroke="rgba(80,90,110,0.8)" stroke-width="1.5"/>'), "wall"))
    axes = (f"world axes x y z ({_fmt(sc['axes'])} m), ground grid "
            f"{_fmt(sc['grid']['step'])} m")
    items.append((_svg('<path d="M2 12L28 12" stroke="#c03030" stroke-width="2"/>'
                       '<path d="M2 12L12 4" stroke="#2e8b2e" stroke-width="2"/>'
                       '<path d="M2 12L2 1" stroke="#3050c8" stroke-width="2"/>'), axes))
    return "".join(f'<span class="item">{svg} {html.escape(text)}</span>' for svg, text in items)


def robot_motion_fragment(motions: Sequence[RobotMotion3D], walls: Sequence[Plane] = (), *,
                          frames: int = DEFAULT_FRAMES, title: str = "",
                          element_id: str | None = None, speed: float | None = None,
                          layout: str = "side", panel: tuple[int, int] = PANEL,
                          azimuth: float | None = None) -> str:
    """One animation as an HTML element (no ids inside, so that a page may hold many; the
    optional ``element_id`` is the element's own). The page must also carry
    :func:`robot_player_script` once.

    Parameters
    ----------
    motions : sequence of RobotMotion3D
        The runs, side by side (``layout="side"``) or in one panel (``"overlay"``), in step.
    walls : sequence of Plane
    frames : int
        At most this many samples of each run are kept (the first and last included).
    title : str
        A caption above the canvas.
    speed : float, optional
        The player's start speed (simulated seconds per second); default `auto_speed`.
    panel : (int, int)
        Size [px] of each panel.
    azimuth : float, optional
        Azimuth [rad] of the start view (default: see `scene`).

    Raises
    ------
    ConfigurationError
        Bad motions or walls (`check_motions`, `check_walls`), frames, layout or panel.
    """
    data = widget_data(motions, walls, frames=frames, speed=speed, layout=layout, panel=panel,
                       azimuth=azimuth)
    count = 1 if layout == "overlay" else len(data["runs"])
    width, height = data["panel"]
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    speeds = sorted(set(SPEEDS) | {data["speed"]})
    options = "".join(f'<option value="{s:g}"{" selected" if s == data["speed"] else ""}>'
                      f"{s:g}&times;</option>" for s in speeds)
    ident = f' id="{html.escape(element_id)}"' if element_id else ""
    caption = f'<div class="caption">{html.escape(title)}</div>' if title else ""
    return (f'<div class="wavecosim-robot3d"{ident}>{caption}'
            f'<canvas width="{width * count}" height="{height}" '
            f'style="width:{width * count}px;height:{height}px" '
            f'aria-label="3-D animation of the robot"></canvas>'
            f'<div class="controls"><button type="button" class="play">Play</button>'
            f'<input type="range" class="time" min="{data["t0"]:g}" max="{data["t1"]:g}" '
            f'step="any" value="{data["t0"]:g}" aria-label="time">'
            f'<label>speed <select class="speed">{options}</select></label>'
            f'<button type="button" class="reset">Reset view</button>'
            f'<label><input type="checkbox" class="names" checked> joint names</label>'
            f'<span class="readout"></span></div>'
            f'<div class="legend">{_legend(data)}</div>'
            f'<div class="hint">drag: orbit &middot; shift- or right-drag: pan &middot; wheel '
            f'or pinch: zoom</div>'
            f'<script type="application/json" class="robot3d-data">{text}</script></div>')


_STYLE = """<style>
.wavecosim-robot3d { font-family: sans-serif; font-size: 13px; margin: 0 0 0.8em 0;
  color: #222; }
.wavecosim-robot3d .caption { font-weight: bold; margin: 0.2em 0; }
.wavecosim-robot3d canvas { display: block; touch-action: none; cursor: grab;
  border: 1px solid #d8dce0; }
.wavecosim-robot3d .controls { margin: 0.35em 0; display: flex; gap: 0.6em;
  align-items: center; flex-wrap: wrap; }
.wavecosim-robot3d input.time { width: 18em; }
.wavecosim-robot3d .readout { font-family: monospace; }
.wavecosim-robot3d .legend { display: flex; flex-wrap: wrap; gap: 0.25em 1.1em;
  max-width: 62em; }
.wavecosim-robot3d .legend .item { white-space: nowrap; }
.wavecosim-robot3d .legend svg { vertical-align: -2px; }
.wavecosim-robot3d .hint { color: #777; font-size: 12px; margin-top: 0.2em; }
</style>"""


def robot_player_script() -> str:
    """The ``<style>`` and ``<script>`` that make every 3-D animation of a page play
    (harmless if a page carries them twice: each animation is set up once)."""
    code = files(__package__).joinpath("robot3d_player.js").read_text(encoding="utf-8")
    return f"{_STYLE}<script>\n{code}</script>"


def robot_motion_html(motions: Sequence[RobotMotion3D], walls: Sequence[Plane] = (), *,
                      frames: int = DEFAULT_FRAMES, title: str = "", **options) -> str:
    """A whole self-contained HTML page with one animation (:func:`robot_motion_fragment`,
    whose keyword ``options`` it takes)."""
    body = robot_motion_fragment(motions, walls, frames=frames, title=title, **options)
    name = title or "robot, animated"
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(name)}</title></head>"
            f"<body style=\"margin:8px\">{body}{robot_player_script()}</body></html>\n")


def write_robot_motion_html(path: str | Path, motions: Sequence[RobotMotion3D],
                            walls: Sequence[Plane] = (), **kw) -> Path:
    """Write :func:`robot_motion_html` to ``path`` (atomically; its folder must exist)."""
    page = robot_motion_html(motions, walls, **kw)
    return atomic_write(path, lambda f: f.write(page))

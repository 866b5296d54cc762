"""What a user sees of a spatial robot's run (SPEC section 11): its figure (the 6-D task error,
position and orientation; ``q_v`` against ``q2`` per C#2 joint; the channel energy; the contact
force) and its 3-D motion (`robot3d`), both from the result table and the robot's own model.

matplotlib is imported inside the function that draws.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ....fmus.signals import SPATIAL_TASK
from ....plant.robot import robot_info, robot_model
from ...result import Result
from .robot3d import Plane, RobotMotion3D

__all__ = ["is_spatial_run", "draw_spatial_run", "spatial_motion", "spatial_walls",
           "MOTION_SAMPLES"]

#: Samples of a run kept for its 3-D motion (the page keeps at most its own frame count).
MOTION_SAMPLES = 600


def is_spatial_run(result: Result) -> bool:
    """Whether a result is a spatial robot's (its task error has a z axis)."""
    return "e_true.z" in result.columns


def _c2(parameters) -> list[int]:
    return [j - 1 for j in parameters["c2_joints"]]


def draw_spatial_run(result: Result, path: str | Path, title: str,
                     parameters: Mapping) -> Path:
    """The figure of one spatial run: position error [mm], orientation error [mrad]; for the
    wave designs ``q_v`` and ``q2`` of each C#2 joint and the channel energy; the contact force
    when an environment acts."""
    from .report import _pyplot, _save, time_axes
    plt = _pyplot()
    info = robot_info(parameters)
    wave = "E_channel" in result.columns
    contact = "F_ext.x" in result.columns
    rows = 2 + (2 if wave else 0) + (1 if contact else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(7.5, 2.3 * rows), squeeze=False, sharex=True)
    axes = [a[0] for a in axes]
    t = result.column("time")
    ax = axes[0]
    for a in SPATIAL_TASK[:3]:
        ax.plot(t, 1e3 * result.column(f"e_true.{a}"), label=f"e_true.{a}")
    time_axes(ax, "position error [mm]")
    ax.set_title(textwrap.fill(title, 90), fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    ax = axes[1]
    for a in SPATIAL_TASK[3:]:
        ax.plot(t, 1e3 * result.column(f"e_true.{a}"), label=f"e_true.{a}")
    time_axes(ax, "orientation error [mrad]")
    ax.legend(fontsize=7, loc="upper right")
    k = 2
    if wave:
        ax = axes[k]
        for j in _c2(parameters):
            name = info.joint_names[j]
            line, = ax.plot(t, result.column(f"q[{j + 1}]"), label=f"q2 {name}")
            ax.plot(t, result.column(f"qv[{j + 1}]"), "--", color=line.get_color(),
                    label=f"q_v {name}")
        time_axes(ax, "C#2's joints [rad, m]")
        ax.legend(fontsize=7, loc="upper right", ncol=2)
        ax = axes[k + 1]
        ax.plot(t, result.column("E_channel"), color="tab:purple", label="E_channel")
        time_axes(ax, "channel energy [J]")
        ax.legend(fontsize=7, loc="upper right")
        k += 2
    if contact:
        ax = axes[k]
        F = np.stack([result.column(f"F_ext.{a}") for a in SPATIAL_TASK[:3]])
        ax.plot(t, np.sqrt((F * F).sum(axis=0)), color="tab:red", label="|F_ext|")
        time_axes(ax, "contact force [N]")
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes[:-1]:
        ax.set_xlabel("")
    fig.tight_layout()
    try:
        return _save(fig, Path(path))
    finally:
        plt.close(fig)


def spatial_walls(environment) -> list[Plane]:
    """The walls of a run's summary (``{"kind": "wall", "point", "normal"}``) as planes."""
    return [Plane(tuple(e["point"]), tuple(e["normal"])) for e in environment or ()
            if e.get("kind") == "wall" and len(e["point"]) == 3]


def spatial_motion(result: Result, parameters: Mapping, *, title: str = "",
                   samples: int = MOTION_SAMPLES, r_d=None) -> RobotMotion3D:
    """The 3-D motion of a spatial run: the robot at every kept sample through its own model
    (`plant.spatial.SpatialRobot.joint_positions`), C#1's belief (``q_v`` in place of C#2's
    joints) where the run recorded it, the target and the contact force."""
    model = robot_model(parameters)
    n = model.n
    t = result.column("time")
    if len(t) == 0:
        raise ValueError("the run has no rows to draw")
    rows = np.unique(np.linspace(0, len(t) - 1, min(samples, len(t))).round().astype(int))
    q = np.stack([result.column(f"q[{j + 1}]")[rows] for j in range(n)], axis=1)
    finite = np.all(np.isfinite(q), axis=1)
    if not finite.all():                   # a diverged run: up to its last finite sample
        rows, q = rows[:np.argmin(finite)], q[:np.argmin(finite)]
    points = np.array([model.joint_positions(list(qk)) for qk in q])
    virtual = None
    c2 = _c2(parameters)
    if all(f"qv[{j + 1}]" in result.columns for j in c2) and "E_channel" in result.columns:
        qv = q.copy()
        for j in c2:
            qv[:, j] = result.column(f"qv[{j + 1}]")[rows]
        virtual = np.array([model.joint_positions(list(qk)) for qk in qv])
    force = None
    if "F_ext.x" in result.columns:
        force = np.stack([result.column(f"F_ext.{a}")[rows] for a in SPATIAL_TASK[:3]], axis=1)
    if r_d is None:                        # the scenario's target: f(q0) + r_step
        from ....controllers.task import target_pose
        r_d = target_pose(model.forward_kinematics(list(parameters["q0"])),
                          parameters["r_step"])
    target = np.asarray(r_d[:3], dtype=float)
    return RobotMotion3D(time=t[rows], points=points, parents=tuple(model.parents),
                         virtual=virtual, labels=tuple(model.joint_names) + ("tip",),
                         target=target, force=force, title=title)


class _Columns:
    """The columns of a result CSV, as `spatial_motion` reads a result."""

    def __init__(self, data: dict):
        self.data = data
        self.columns = tuple(data)

    def column(self, name: str):
        return self.data[name]


def read_spatial(path: str | Path):
    """``(result columns, the JSON beside it)`` of a spatial robot's result CSV, or None when
    the result is not a spatial robot's (its JSON names no ``robot``)."""
    import json
    from ...errors import ConfigurationError
    path = Path(path)
    meta_path = path.with_suffix(".json")
    if not path.is_file() or not meta_path.is_file():
        return None
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except ValueError:
        return None
    parameters = meta.get("parameters") or {}
    if not parameters.get("robot"):
        return None
    with open(path, encoding="utf-8") as f:
        header = [c.strip() for c in f.readline().strip().split(",")]
    wanted = [c for c in header if c == "time" or c.startswith(("q[", "qv[", "F_ext."))
              or c == "E_channel"]
    if "time" not in wanted or not any(c.startswith("q[") for c in wanted):
        raise ConfigurationError(f"{path}: a spatial robot's result needs time and q[i]")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2,
                      usecols=[header.index(c) for c in wanted])
    return _Columns({c: data[:, k] for k, c in enumerate(wanted)}), meta

"""What a user sees of a spatial robot's run (SPEC section 11): its figure (the 6-D task error,
position and orientation; ``q_v`` against ``q2`` per C#2 joint; the channel energy; the contact
force) and its 3-D motion (`robot3d`), both from the result table and the robot's own model.

matplotlib is imported inside the function that draws.
"""

from __future__ import annotations

import html
import textwrap
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ....fmus.signals import SPATIAL_TASK
from ....plant.robot import robot_info, robot_model
from ...result import Result
from .robot3d import Plane, RobotMotion3D

__all__ = ["is_spatial_run", "draw_spatial_run", "spatial_motion", "spatial_walls",
           "spatial_section", "spatial_cells", "final_errors", "MOTION_SAMPLES"]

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


def final_errors(result: Result) -> tuple[float, float] | None:
    """The true tip error at a run's last row: ``(|position error| [m], |orientation error|
    [rad])``, None for a run without rows or whose last row is not finite."""
    if not len(result):
        return None
    pos = np.array([result.column(f"e_true.{a}")[-1] for a in SPATIAL_TASK[:3]])
    rot = np.array([result.column(f"e_true.{a}")[-1] for a in SPATIAL_TASK[3:]])
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rot))):
        return None
    return float(np.sqrt(pos @ pos)), float(np.sqrt(rot @ rot))


def _number(x, scale: float = 1.0, digits: int = 4) -> str:
    return "-" if x is None else f"{x * scale:.{digits}g}"


#: The columns of a spatial robot's table: label, and how a cell is made from
#: ``(result, metrics)``.
SPATIAL_COLUMNS = (
    ("final |position error| [mm]",
     lambda r, m: _number(None if final_errors(r) is None else final_errors(r)[0], 1e3)),
    ("final |orientation error| [mrad]",
     lambda r, m: _number(None if final_errors(r) is None else final_errors(r)[1], 1e3)),
    ("min channel energy [J]", lambda r, m: _number(m.get("min_channel_energy"))),
    ("steady contact force [N]",
     lambda r, m: _number((m.get("contact") or {}).get("steady_force"))),
    ("expected (springs in series) [N]",
     lambda r, m: _number((m.get("contact") or {}).get("expected_force"))),
    ("packets lost", lambda r, m: "-" if "n_lost" not in r.columns or not len(r)
     else str(int(r.column("n_lost")[-1]))),
)


def spatial_cells(result: Result, metrics: Mapping) -> tuple[str, ...]:
    """A spatial run's cells in the report's table (after its name and verdict), one for each
    of `SPATIAL_COLUMNS`: what ``reproduce``'s worker returns instead of the run."""
    return tuple(cell(result, metrics) for _, cell in SPATIAL_COLUMNS)


def spatial_section(out: Path, runs: Mapping[str, tuple], titles: Mapping[str, str]) -> str:
    """The report's section on the spatial robots: per robot, a table of its runs (verdict,
    final true tip error, channel energy, contact force), then each run's figure
    (``out/<name>.png``) beside its 3-D animation. ``runs``: name -> ``(cells, metrics,
    parameters, environment, (motion, walls) or None)`` as ``reproduce`` collects them
    (``cells``: `spatial_cells`, or the run's `Result`); ``titles``: each scenario's title.
    Empty when there is none."""
    from .report import _img, verdict_cell
    from .robot3d import robot_motion_fragment, robot_player_script
    if not runs:
        return ""
    esc = html.escape
    robots: dict[str, list[str]] = {}
    for name, (_, _, parameters, _, _) in runs.items():
        robots.setdefault(str(parameters["robot"]), []).append(name)
    parts = []
    for robot, names in robots.items():
        info = robot_info(runs[names[0]][2])
        c2 = [info.joint_names[j] for j in _c2(runs[names[0]][2])]
        header = "".join(f"<th>{esc(label)}</th>" for label, _ in SPATIAL_COLUMNS)
        cells = {name: (spatial_cells(runs[name][0], runs[name][1] or {})
                        if isinstance(runs[name][0], Result) else runs[name][0])
                 for name in names}
        rows = "".join(
            f"<tr><td>{esc(name)}</td><td>{esc(verdict_cell(runs[name][1] or {}))}</td>"
            + "".join(f"<td>{esc(c)}</td>" for c in cells[name]) + "</tr>" for name in names)
        cards = []
        for name in names:
            png = Path(out) / f"{name}.png"
            figure = _img(png) if png.is_file() else ""
            motion = runs[name][4]
            animation = ("" if motion is None else robot_motion_fragment(
                [motion[0]], motion[1], element_id=f"robot3d-{name}"))
            cards.append(f'<section class="spatial-run"><h4>{esc(name)}</h4>'
                         f'<p class="cap">{esc(titles.get(name, ""))}</p>'
                         f'<div class="spatial-row"><div class="plot">{figure}</div>'
                         f"<div>{animation}</div></div></section>")
        parts.append(
            f'<h3 id="robot-{esc(robot)}">{esc(robot)}</h3>'
            f"<p>{info.n} joints; C#2 drives {esc(', '.join(c2))}, C#1 the others; the task "
            f"frame <code>{esc(str(runs[names[0]][2].get('tip', 'tip')))}</code> (6-D: "
            f"position and orientation).</p>"
            f"<table><tr><th>scenario</th><th>verdict</th>{header}</tr>{rows}</table>"
            + "".join(cards))
    return (
        "<h2>Spatial robots</h2>"
        "<p>The paper's motivating systems (SPEC section 11), each with the designs of the "
        "paper's figures, a wall and an imperfect network. Each figure shows the true tip "
        "error r_d - f(q) in position [mm] and orientation [mrad]; for the wave designs C#1's "
        "virtual joints q_v against the real joints q2 of each C#2 joint (dashed: q_v) and "
        "the channel's stored energy; against a wall, the contact force. Beside it the robot "
        "in 3-D from its recorded joints (drag to orbit, wheel to zoom): the real robot, the "
        "robot C#1 believes in (q_v in place of C#2's joints), the target, the wall and the "
        "force. The final error is the last row's; a converged wave design on the upper body "
        "keeps the steady sag of C#2's series spring, the mobile manipulator none "
        "(g_2 = 0).</p>"
        "<style>.spatial-row { display: flex; gap: 1.2em; align-items: flex-start; "
        "flex-wrap: wrap; } .spatial-row > div { flex: 1 1 480px; min-width: 0; } "
        ".spatial-row .plot img { width: 100%; max-width: 620px; } "
        "section.spatial-run { border-top: 1px solid #ddd; padding: 0.6em 0; }</style>"
        + "".join(parts) + robot_player_script())

"""The arm, animated, as self-contained HTML: a canvas, play/pause, a time slider and a speed
control, drawn by a small script of this package (`arm_player.js`, no network, no libraries).

The frames come from `arm_motion` (joint angles recorded by a run, through the plant's
kinematics); this module only encodes them (positions rounded to 0.1 mm) and writes the page.
One page may hold several animations (the report: one per scenario) and one animation several
runs side by side, in step (``--compare``). GIF and MP4: `animate_video`.
"""

from __future__ import annotations

import html
import json
from collections.abc import Mapping, Sequence
from importlib.resources import files
from pathlib import Path

import numpy as np

from ...files import atomic_write
from .arm_motion import (DEFAULT_FRAMES, Anchor, ArmMotion, View, Wall, arm_motion,
                         arms_from_parameters, fit_view, joint_count, needed_columns,
                         read_result)

__all__ = ["MARKERS", "SPEEDS", "motion_data", "widget", "player_script", "animation_page",
           "write_html", "report_section", "result_motion", "file_motion", "loaded_motion",
           "ending_note"]

#: Colours (RGB) of the markers drawn at the tip, the base joint and the target: unique on
#: the canvas, so that a screenshot shows where each was drawn (as in arm_player.js).
MARKERS = {"tip": (220, 0, 0), "base": (0, 102, 204), "target": (0, 150, 0)}
#: The speed control's choices, simulated seconds per second.
SPEEDS = (0.02, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0)
#: Length [m] of the longest force arrow of a run.
ARROW = 0.15


def _rounded(a: np.ndarray | None, decimals: int, flat: bool = False):
    if a is None:
        return None
    a = np.round(a.reshape(len(a), -1) if flat else a, decimals)
    if len(a) > 1 and np.all(a == a[0]):
        a = a[:1]                  # constant (the target, mostly): one row for all frames
    return (a + 0.0).tolist()      # + 0.0: no "-0.0"


def motion_data(motion: ArmMotion) -> dict:
    """The JSON-ready frames of one panel (positions to 0.1 mm, errors to 1 um, time to
    10 us); a series that does not change is one row."""
    joints = np.round(motion.joints.reshape(len(motion.time), -1), 4) + 0.0
    force_scale = 0.0
    if motion.force is not None:
        peak = float(np.max(np.hypot(motion.force[:, 0], motion.force[:, 1])))
        force_scale = ARROW / peak if peak > 0 else 0.0
    env = [{"kind": "wall", "point": list(e.point), "normal": list(e.normal)}
           if isinstance(e, Wall) else {"kind": "anchor", "point": list(e.point)}
           for e in motion.environment if isinstance(e, (Wall, Anchor))]
    return {"title": motion.title, "note": motion.note, "t_end": motion.t_end,
            "time": np.round(motion.time, 5).tolist(), "joints": joints.tolist(),
            "virtual": _rounded(motion.virtual, 4, flat=True),
            "target": _rounded(motion.target, 4), "error": _rounded(motion.error, 6),
            "force": _rounded(motion.force, 3), "force_scale": force_scale,
            "environment": env}


def _legend(motions: Sequence[ArmMotion]) -> str:
    # swatches in shades of the markers' colours, never the markers' own (see MARKERS)
    items = [("#3a3a3a", "real arm"), ("rgb(0,80,170)", "base"), ("rgb(185,0,0)", "tip"),
             ("rgb(255,140,0)", "tip trace")]
    if any(m.target is not None for m in motions):
        items.append(("rgb(0,120,0)", "target pose"))
    if any(m.virtual is not None for m in motions):
        items.append(("rgb(90,130,230)", "virtual arm C#1 believes in (q_v for q2), dashed"))
    if any(m.force is not None for m in motions):
        items.append(("rgb(150,0,150)", "contact force"))
    if any(m.environment for m in motions):
        items.append(("#8a8a8a", "wall / anchor"))
    return " ".join(f'<span style="color:{c}">&#9632; {html.escape(t)}</span>' for c, t in items)


def widget(motions: Sequence[ArmMotion], *, speed: float = 0.25, view: View | None = None,
           element_id: str | None = None) -> str:
    """One animation (its runs side by side, in step) as an HTML element; the page must also
    carry :func:`player_script` once."""
    view = view or fit_view(motions)
    data = {"view": {"width": view.width, "height": view.height, "scale": view.scale,
                     "origin": list(view.origin)},
            "t0": float(min(m.time[0] for m in motions)),
            "t1": float(max(m.time[-1] for m in motions)), "speed": speed,
            "panels": [motion_data(m) for m in motions]}
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    options = "".join(f'<option value="{s:g}"{" selected" if s == speed else ""}>{s:g}&times;'
                      f"</option>" for s in SPEEDS)
    ident = f' id="{html.escape(element_id)}"' if element_id else ""
    return (f'<div class="wavecosim-arm"{ident}>'
            f'<canvas width="{view.width * len(motions)}" height="{view.height}"></canvas>'
            f'<div class="controls"><button type="button" class="play">Play</button> '
            f'<input type="range" class="time" min="{data["t0"]:g}" max="{data["t1"]:g}" '
            f'step="any" value="{data["t0"]:g}" aria-label="time"> '
            f'<label>speed <select class="speed">{options}</select></label> '
            f'<span class="readout"></span></div>'
            f'<div class="legend">{_legend(motions)}</div>'
            f'<script type="application/json" class="arm-data">{text}</script></div>')


_STYLE = """<style>
.wavecosim-arm { font-family: sans-serif; font-size: 13px; margin: 0 0 0.8em 0; }
.wavecosim-arm canvas { display: block; }
.wavecosim-arm .controls { margin: 0.3em 0; display: flex; gap: 0.6em; align-items: center; }
.wavecosim-arm input.time { width: 20em; }
.wavecosim-arm .readout { font-family: monospace; }
.wavecosim-arm .legend span { margin-right: 0.8em; }
</style>"""


def player_script() -> str:
    """The ``<style>`` and ``<script>`` that make every animation of a page play."""
    code = files(__package__).joinpath("arm_player.js").read_text(encoding="utf-8")
    return f"{_STYLE}<script>\n{code}</script>"


def animation_page(motions: Sequence[ArmMotion], *, title: str, speed: float = 0.25) -> str:
    """A whole HTML page with one animation at its top left corner."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title></head>"
            f"<body style=\"margin:0\">{widget(motions, speed=speed)}{player_script()}"
            "</body></html>\n")


def write_html(motions: Sequence[ArmMotion], path: str | Path, *, title: str,
               speed: float = 0.25) -> Path:
    """Write :func:`animation_page` to ``path`` (atomically)."""
    page = animation_page(motions, title=title, speed=speed)
    return atomic_write(path, lambda f: f.write(page))


def report_section(motions: Mapping[str, ArmMotion], speed: float = 0.25) -> str:
    """The report's section of animations, one per scenario (element id ``arm-<scenario>``,
    so that ``report.html#arm-<scenario>`` shows it), with the player."""
    cards = "".join(f'<section class="arm"><h3>{html.escape(name)}</h3>'
                    f"{widget([m], speed=speed, element_id=f'arm-{name}')}</section>"
                    for name, m in motions.items())
    return ("<h2>The arm, moving</h2><p>Each run drawn from its recorded joint angles: the arm "
            "(dark), its tip's path (orange), the target pose (green cross), and for the "
            "wave-variable runs the arm C#1 believes in, with q_v in place of q2 (faint, "
            "dashed). Play, drag the slider, or change the speed (simulated seconds per "
            f"second).</p>{cards}{player_script()}")


def ending_note(verdict: str | None, t_end: float) -> str:
    """How a run ended, as the animation shows it at its last frame."""
    return f"{(verdict or 'ended').replace('-', ' ')} (the run ends at t = {t_end:.4g} s)"


def result_motion(result, parameters: Mapping, *, title: str, note: str = "",
                  environment: Sequence = (), max_frames: int = DEFAULT_FRAMES,
                  every: float | None = None) -> ArmMotion:
    """The motion of a run's `Result` (its scenario's ``parameters`` give the link lengths)."""
    columns = {c: result.column(c) for c in needed_columns(result.columns)}
    arm, model = arms_from_parameters(parameters, joint_count(list(columns)))
    return arm_motion(columns, arm=arm, model=model, title=title, note=note,
                      environment=environment, max_frames=max_frames, every=every)


def file_motion(path: str | Path, *, lengths: Sequence[float] | None = None,
                environment: Sequence | None = None, max_frames: int = DEFAULT_FRAMES,
                every: float | None = None) -> ArmMotion:
    """The motion of a result CSV; link lengths, verdict and environment from the JSON
    beside it when there is one (``lengths``, ``environment`` override them)."""
    path = Path(path)
    return loaded_motion(path, *read_result(path), lengths=lengths, environment=environment,
                         max_frames=max_frames, every=every)


def loaded_motion(path: Path, columns: Mapping[str, np.ndarray], meta: Mapping, *,
                  lengths: Sequence[float] | None = None, environment: Sequence | None = None,
                  max_frames: int = DEFAULT_FRAMES, every: float | None = None) -> ArmMotion:
    """:func:`file_motion` of what `read_result` read from ``path``."""
    from .arm_motion import environment_from_json
    params = dict(meta.get("parameters") or {})
    if lengths:
        params.update(l=list(lengths), model_l=None)
    arm, model = arms_from_parameters(params, joint_count(list(columns)), str(path))
    env = environment_from_json(meta.get("environment")) if environment is None else environment
    t_end = float(columns["time"][-1]) if len(columns["time"]) else 0.0
    note = ending_note(meta.get("verdict"), t_end) if meta else ""
    return arm_motion(columns, arm=arm, model=model, title=path.stem, note=note,
                      environment=env, max_frames=max_frames, every=every, source=str(path))

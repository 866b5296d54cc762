"""The spatial robot, animated, as a GIF (matplotlib's Pillow writer) or an MP4 (ffmpeg, where
there is one): the scene, start view and colours of the HTML player (`robot3d`), from a fixed
camera that shows the whole motion.

The picture is projected by `robot3d.Camera` (the page's own perspective formulas) and drawn
by matplotlib (Agg) on a 2-D canvas, rather than by mplot3d: mplot3d sorts whole artists by
depth, not each link, so a near link could hide behind a far one; here every link and joint is
drawn in depth order, as on the page, and a pixel of the video lies where the page's camera
puts it. matplotlib is imported inside the functions that draw.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...errors import ConfigurationError
from ...files import atomic_path
from .robot3d import (GHOST, MARKERS, PALETTE, PANEL, Plane, RobotMotion3D, Scene,
                      auto_speed, check_motions, check_walls, scene)

__all__ = ["VIDEO_FORMATS", "LEGEND_BAND", "frame_times", "video_frame_times", "video_scene",
           "write_robot_video"]

VIDEO_FORMATS = (".gif", ".mp4")
#: Height [px] of the legend under the panels.
LEGEND_BAND = 46
_DPI = 100
_PT = 72 / _DPI          # points per pixel


def _rgb(name: str) -> tuple[float, float, float]:
    return tuple(c / 255 for c in MARKERS[name])


def frame_times(t0: float, t1: float, every: float) -> np.ndarray:
    """Times ``t0, t0 + every, ...`` before ``t1``, then ``t1``: ``ceil((t1 - t0) / every) + 1``
    of them (as the planar videos')."""
    count = max(math.ceil((t1 - t0) / every - 1e-9), 0)
    return np.append(t0 + every * np.arange(count), t1)


def video_frame_times(motions: Sequence[RobotMotion3D], every: float) -> np.ndarray:
    """The video's frame times: from the earliest start to the latest end of the runs, every
    ``every`` simulated seconds (speed / fps), the end included; a shorter run holds its last
    sample."""
    runs = check_motions(motions)
    return frame_times(min(float(r.time[0]) for r in runs),
                       max(float(r.time[-1]) for r in runs), every)


def video_scene(motions: Sequence[RobotMotion3D], walls: Sequence[Plane] = (), *,
                panel: tuple[int, int] = PANEL, azimuth: float | None = None):
    """``(runs, walls, Scene)`` of a video: every sample of every run checked, the scene (and
    its camera) fitted to them all."""
    runs, walls = check_motions(motions), check_walls(walls)
    return runs, walls, scene(runs, walls, width=int(panel[0]), height=int(panel[1]),
                              azimuth=azimuth)


def _hex(colour: str, alpha: float = 1.0):
    n = int(colour[1:], 16)
    return ((n >> 16) / 255, ((n >> 8) & 255) / 255, (n & 255) / 255, alpha)


class _Panel:
    """One panel's axes (pixel coordinates, y down) and the artists of its current frame."""

    def __init__(self, fig, k: int, count: int, runs, sc: Scene, width: int, height: int,
                 overlay: bool):
        self.runs, self.sc, self.W, self.H, self.overlay = runs, sc, width, height, overlay
        total_h = height + LEGEND_BAND
        ax = self.ax = fig.add_axes((k / count, LEGEND_BAND / total_h, 1 / count,
                                     height / total_h))
        ax.set_xlim(0, width)
        ax.set_ylim(height, 0)
        ax.set_axis_off()
        self.cam = sc.camera
        self.eye = sc.camera.basis()[0]
        self.dynamic = []
        self._static()

    def _seg(self, a, b, **kw):
        (p, q), depth = self.cam.project(np.array([a, b]))
        if min(depth) <= 0.02 * self.cam.distance:
            return None
        return self.ax.plot([p[0], q[0]], [p[1], q[1]], **kw)[0]

    def _static(self):
        sc, ax = self.sc, self.ax
        x0, x1, y0, y1 = sc.grid
        step = sc.grid_step
        for x in np.arange(round((x1 - x0) / step) + 1) * step + x0:
            self._seg((x, y0, 0), (x, y1, 0), color="#c8cdd3" if abs(x) < step / 2
                      else "#e3e6ea", lw=_PT, zorder=1)
        for y in np.arange(round((y1 - y0) / step) + 1) * step + y0:
            self._seg((x0, y, 0), (x1, y, 0), color="#c8cdd3" if abs(y) < step / 2
                      else "#e3e6ea", lw=_PT, zorder=1)
        colours = ("#c03030", "#2e8b2e", "#3050c8")
        for a in range(3):
            end = np.zeros(3)
            end[a] = sc.axes
            self._seg((0, 0, 0), end, color=colours[a], lw=2 * _PT, zorder=2)
            end[a] = 1.18 * sc.axes
            (p,), _ = self.cam.project(end[None, :])
            ax.text(p[0], p[1], "xyz"[a], color=colours[a], fontsize=9, weight="bold",
                    ha="center", va="center", zorder=2)
        for corners, wall in zip(sc.walls, sc.planes, strict=True):
            front = (self.eye - np.asarray(wall.point)) @ np.asarray(wall.normal) > 0
            px, _ = self.cam.project(corners)
            ax.fill(px[:, 0], px[:, 1], facecolor=(120 / 255, 130 / 255, 150 / 255, 0.2),
                    edgecolor=(80 / 255, 90 / 255, 110 / 255, 0.8), lw=1.5 * _PT,
                    zorder=3 if front else 60)
        text = f"grid {sc.grid_step:g} m"
        if sc.newtons_per_metre > 0:
            text += f"   force arrow {sc.newtons_per_metre:g} N per m"
        ax.text(8, self.H - 7, text, color="#6b7480", fontsize=8, zorder=90)
        titles = " vs ".join(r.title or f"run {k + 1}" for k, r in enumerate(self.runs))
        ax.text(8, 17, titles, fontsize=10, weight="bold", va="baseline", zorder=90)
        self.text = ax.text(8, 35, "", fontsize=8.5, family="monospace", va="baseline",
                            zorder=90)

    def show(self, t: float) -> None:
        for a in self.dynamic:
            a.remove()
        self.dynamic = []
        ax, cam, sc = self.ax, self.cam, self.sc
        near = 0.02 * cam.distance
        add = self.dynamic.append
        prims, lines = [], []
        for k, r in enumerate(self.runs):
            colour = _hex(PALETTE[k % len(PALETTE)] if self.overlay else PALETTE[0])
            i = int(np.clip(np.searchsorted(r.time, t + 1e-9, side="right") - 1, 0,
                            len(r.time) - 1))
            px, depth = cam.project(r.points[i])
            for j, p in enumerate(r.parents):          # pedestals, the tip's path
                if p < 0 and r.points[i, j, 2] > 1e-3:
                    q = r.points[i, j]
                    s = self._seg((q[0], q[1], 0), q, color="#b9c0c8", lw=4 * _PT, zorder=4)
                    if s is not None:
                        add(s)
            trace, _ = cam.project(r.tip[:i + 1])
            path = (_hex(PALETTE[k % len(PALETTE)], 0.6) if self.overlay
                    else (1.0, 0.55, 0.0, 0.85))
            add(ax.plot(trace[:, 0], trace[:, 1], color=path, lw=1.5 * _PT, zorder=5)[0])
            for j, p in enumerate(r.parents):
                if p >= 0 and min(depth[p], depth[j]) > near:
                    z = (depth[p] + depth[j]) / 2
                    w = float(np.clip(2 * cam.focal * sc.radius / z, 2.5, 18))
                    prims.append((z, "seg", (px[p], px[j]), w, colour))
                if p >= 0 and j != len(r.parents) - 1 and depth[j] > near:
                    rad = float(np.clip(1.35 * cam.focal * sc.radius / depth[j], 3, 11))
                    prims.append((depth[j] - 1e-6, "disc", px[j], rad, colour))
            lines.append((k, r, i, px, depth, colour))
        from matplotlib.patches import Circle, FancyArrowPatch
        prims.sort(key=lambda p: -p[0])
        for rank, (_, kind, where, size, colour) in enumerate(prims):
            order = 10 + 40 * rank / max(len(prims), 1)
            if kind == "seg":
                (a, b) = where
                add(ax.plot([a[0], b[0]], [a[1], b[1]], color=colour, lw=size * _PT,
                            solid_capstyle="round", zorder=order)[0])
                add(ax.plot([a[0], b[0]], [a[1], b[1]], color=(1, 1, 1, 0.2),
                            lw=0.3 * size * _PT, solid_capstyle="round", zorder=order)[0])
            else:
                add(ax.add_patch(Circle(where, size, facecolor="#f4f6f8", edgecolor=colour,
                                        lw=1.5 * _PT, zorder=order + 1e-3)))
        texts = []
        for _, r, i, px, depth, colour in lines:
            if r.virtual is not None:                  # the ghost C#1 believes in, dashed
                vp, vd = cam.project(r.virtual[i])
                ghost = (40 / 255, 100 / 255, 240 / 255, 0.7) if not self.overlay else \
                    colour[:3] + (0.55,)
                apart = np.linalg.norm(r.virtual[i] - r.points[i], axis=1) > GHOST
                for j, p in enumerate(r.parents):
                    if p >= 0 and (apart[j] or apart[p]) and min(vd[p], vd[j]) > near:
                        add(ax.plot([vp[p, 0], vp[j, 0]], [vp[p, 1], vp[j, 1]], color=ghost,
                                    lw=2.5 * _PT, dashes=(6 / 2.5, 4 / 2.5), zorder=52)[0])
                if apart.any():
                    add(ax.scatter(vp[apart, 0], vp[apart, 1], s=(6 * _PT) ** 2,
                                   facecolors="none", edgecolors=[ghost], linewidths=1.5 * _PT,
                                   zorder=53))
            parts = []
            tip = r.points[i, -1]
            if r.target is not None:
                g = r.target[0 if len(r.target) == 1 else i]
                (gp,), (gd,) = cam.project(g[None, :])
                if gd > near:
                    add(ax.plot([gp[0] - 9, gp[0] + 9], [gp[1], gp[1]], color=_rgb("target"),
                                lw=2.5 * _PT, zorder=54)[0])
                    add(ax.plot([gp[0], gp[0]], [gp[1] - 9, gp[1] + 9], color=_rgb("target"),
                                lw=2.5 * _PT, zorder=54)[0])
                    add(ax.add_patch(Circle(gp, 5, fill=False, edgecolor=_rgb("target"),
                                            lw=1.5 * _PT, zorder=54)))
                parts.append(f"tip error {1e3 * np.linalg.norm(g - tip):.1f} mm")
            if r.force is not None and sc.newtons_per_metre > 0:
                f = r.force[i]
                (a, b), d = cam.project(np.array([tip, tip + f / sc.newtons_per_metre]))
                if min(d) > near and math.dist(a, b) >= 2:
                    add(ax.add_patch(FancyArrowPatch(tuple(a), tuple(b), arrowstyle="-|>",
                                                     mutation_scale=14, color=_rgb("force"),
                                                     lw=3 * _PT, shrinkA=0, shrinkB=0,
                                                     zorder=55)))
                parts.append(f"|F| {np.linalg.norm(f):.1f} N")
            for j, p in enumerate(r.parents):         # markers on top: roots, then the tip
                if p < 0 and depth[j] > near:
                    add(ax.add_patch(Circle(px[j], 6, facecolor=_rgb("base"), lw=0,
                                            zorder=70)))
            if depth[-1] > near:
                add(ax.add_patch(Circle(px[-1], 5.5, facecolor=_rgb("tip"), zorder=71,
                                        edgecolor=colour if self.overlay else "none",
                                        lw=1.5 * _PT)))
            texts.append(((r.title + ": ") if self.overlay else "") + ", ".join(parts))
        if lines:
            k, r, i, px, depth, colour = lines[0]
            self._labels(r, px, depth)
        self.text.set_text(f"t = {t:.4f} s" + ("   " + texts[0] if not self.overlay and texts[0]
                                               else ""))
        if self.overlay:
            for j, text in enumerate(texts):
                add(ax.text(self.W - 8, 17 + 15 * j, text, ha="right", va="baseline",
                            fontsize=8.5, family="monospace", zorder=90,
                            color=_hex(PALETTE[j % len(PALETTE)])))

    def _labels(self, r, px, depth):
        """Joint names as the player places them (the tip's and the roots' first, each where
        it covers no name placed before; text widths estimated at 6 px a character)."""
        import matplotlib.patheffects as pe
        count = len(r.labels)
        order = [count - 1] + [k for k in range(count - 1) if r.parents[k] < 0] + \
            [k for k in range(count - 1) if r.parents[k] >= 0]
        used, placed = set(), []
        for k in order:
            if k in used or depth[k] <= 0:
                continue
            used.add(k)
            group = [r.labels[k]]
            for j in range(count):
                if j not in used and math.dist(px[j], px[k]) < 6:
                    used.add(j)
                    group.append(r.labels[j])
            text = ", ".join(group)
            w, h = 6.0 * len(text), 12
            for dx, dy in ((8, -6), (8, 15), (-8 - w, -6), (-8 - w, 15), (8, -19),
                           (-8 - w, -19)):
                x, y = px[k, 0] + dx, px[k, 1] + dy
                box = (x - 2, y - h + 2, x + w + 2, y + 3)
                if any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3]
                       for b in placed):
                    continue
                if box[0] < 0 or box[2] > self.W or box[1] < 40 or box[3] > self.H:
                    continue
                placed.append(box)
                self.dynamic.append(self.ax.text(
                    x, y, text, fontsize=8, color="#34404c", zorder=65, va="baseline",
                    path_effects=[pe.withStroke(linewidth=2.5, foreground="white")]))
                break


def _legend(fig, runs, sc: Scene, overlay: bool) -> None:
    from matplotlib.lines import Line2D
    handles = []
    if overlay:
        handles += [Line2D([], [], color=_hex(PALETTE[k % len(PALETTE)]), lw=5 * _PT,
                           solid_capstyle="round", label=r.title or f"run {k + 1}")
                    for k, r in enumerate(runs)]
    else:
        handles.append(Line2D([], [], color=PALETTE[0], lw=5 * _PT, marker="o", ms=6,
                              mfc="#f4f6f8", label="real robot"))
    if any(r.virtual is not None for r in runs):
        handles.append(Line2D([], [], color=(40 / 255, 100 / 255, 240 / 255, 0.7) if not overlay
                              else "#555555", lw=2.5 * _PT, dashes=(2.4, 1.6),
                              label="virtual configuration (C#1's belief)"))
    handles.append(Line2D([], [], ls="none", marker="o", ms=8, mfc=_rgb("base"), mec="none",
                          label="base"))
    handles.append(Line2D([], [], color=(1.0, 0.55, 0.0), marker="o", ms=8, mfc=_rgb("tip"),
                          mec="none", lw=1.5 * _PT, label="tip and its path"))
    if any(r.target is not None for r in runs):
        handles.append(Line2D([], [], ls="none", marker="P", ms=8, color=_rgb("target"),
                              label="target"))
    if sc.newtons_per_metre > 0:
        handles.append(Line2D([], [], color=_rgb("force"), lw=3 * _PT, marker=">", ms=6,
                              markevery=[-1], label=f"contact force, {sc.newtons_per_metre:g} "
                                                    f"N per m"))
    if sc.walls:
        from matplotlib.patches import Patch
        handles.append(Patch(facecolor=(120 / 255, 130 / 255, 150 / 255, 0.25),
                             edgecolor=(80 / 255, 90 / 255, 110 / 255, 0.8), label="wall"))
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 4), fontsize=7.5,
               frameon=False, handlelength=2.4, columnspacing=1.4, borderaxespad=0.3)


def write_robot_video(path: str | Path, motions: Sequence[RobotMotion3D],
                      walls: Sequence[Plane] = (), *, fps: int = 20,
                      speed: float | None = None, layout: str = "side",
                      panel: tuple[int, int] = PANEL,
                      azimuth: float | None = None) -> tuple[Path, int]:
    """Write the runs (side by side, or overlaid) as a GIF or MP4 (by the suffix of ``path``),
    atomically, seen by the page's start camera.

    Parameters
    ----------
    motions : sequence of RobotMotion3D
        The runs; at each of `video_frame_times` each shows its last sample at or before it.
    walls : sequence of Plane
    fps : int
        Frames per second of the video.
    speed : float, optional
        Simulated seconds per second of video (default `robot3d.auto_speed`: the whole run
        in at least 6 s).
    layout, panel, azimuth
        As for `robot3d.robot_motion_fragment`.

    Returns
    -------
    (Path, int)
        The file written and its number of frames.

    Raises
    ------
    ConfigurationError
        Bad motions or walls, an unknown suffix, a bad fps, speed or layout, or an MP4
        without ffmpeg.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise ConfigurationError(f"{path}: unknown video format {suffix!r}, expected "
                                 f"{' or '.join(VIDEO_FORMATS)}")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps < 1:
        raise ConfigurationError(f"fps = {fps!r}: expected a whole number of frames per "
                                 f"second >= 1")
    if layout not in ("side", "overlay"):
        raise ConfigurationError(f"layout = {layout!r}: expected 'side' or 'overlay'")
    runs, walls, sc = video_scene(motions, walls, panel=panel, azimuth=azimuth)
    t0 = min(float(r.time[0]) for r in runs)
    t1 = max(float(r.time[-1]) for r in runs)
    try:
        speed = auto_speed(t1 - t0) if speed is None else float(speed)
    except (TypeError, ValueError):
        raise ConfigurationError(f"speed = {speed!r}: expected simulated seconds per second "
                                 f"> 0") from None
    if not (speed > 0 and math.isfinite(speed)):
        raise ConfigurationError(f"speed = {speed!r}: expected simulated seconds per second > 0")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation
    if suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise ConfigurationError(f"{path}: writing an MP4 needs ffmpeg, which is not on PATH "
                                 f"(install ffmpeg, or write a .gif or .html)")
    times = frame_times(t0, t1, speed / fps)
    width, height = int(panel[0]), int(panel[1])
    groups = [list(runs)] if layout == "overlay" else [[r] for r in runs]
    fig = plt.figure(figsize=(width * len(groups) / _DPI, (height + LEGEND_BAND) / _DPI),
                     dpi=_DPI, facecolor="white")
    try:
        panels = [_Panel(fig, k, len(groups), g, sc, width, height, layout == "overlay")
                  for k, g in enumerate(groups)]
        for k in range(1, len(groups)):
            fig.add_artist(plt.Line2D([k / len(groups)] * 2, [LEGEND_BAND / (height +
                                      LEGEND_BAND), 1], color="#cccccc", lw=1))
        _legend(fig, runs, sc, layout == "overlay")

        def update(t):
            for p in panels:
                p.show(t)

        anim = animation.FuncAnimation(fig, update, frames=list(times), interval=1000 / fps,
                                       repeat=False, cache_frame_data=False)
        writer = (animation.PillowWriter(fps=fps) if suffix == ".gif"
                  else animation.FFMpegWriter(fps=fps, codec="libx264",
                                              extra_args=["-pix_fmt", "yuv420p", "-vf",
                                                          "pad=ceil(iw/2)*2:ceil(ih/2)*2"]))
        with atomic_path(path, suffix=suffix) as tmp:
            anim.save(str(tmp), writer=writer, dpi=_DPI)
    finally:
        plt.close(fig)
    return path, len(times)

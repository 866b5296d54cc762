"""The arm, animated, as a GIF (matplotlib's Pillow writer) or an MP4 (ffmpeg, where there is
one): the same frames, view and marker colours as the HTML player (`animate`), drawn by
matplotlib. matplotlib is imported inside the functions that draw.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...errors import ConfigurationError
from ...files import atomic_path
from .animate import MARKERS
from .arm_motion import ArmMotion, View, Wall, fit_view, frame_times

__all__ = ["VIDEO_FORMATS", "video_frame_times", "write_video"]

VIDEO_FORMATS = (".gif", ".mp4")
_DPI = 100


def _rgb(name: str) -> tuple[float, float, float]:
    return tuple(c / 255 for c in MARKERS[name])


def video_frame_times(motions: Sequence[ArmMotion], every: float) -> np.ndarray:
    """The video's frame times: from the earliest start to the latest end, every ``every``
    simulated seconds (speed / fps), the end included; a shorter run holds its last frame."""
    return frame_times(min(float(m.time[0]) for m in motions),
                       max(float(m.time[-1]) for m in motions), every)


class _Panel:
    """The artists of one run's panel, updated frame by frame."""

    def __init__(self, fig, k: int, count: int, motion: ArmMotion, view: View):
        from matplotlib.patches import FancyArrowPatch
        self.m = motion
        ax = self.ax = fig.add_axes((k / count, 0, 1 / count, 1))
        x0, x1, y0, y1 = view.limits()
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_axis_off()
        for e in motion.environment:
            if isinstance(e, Wall):
                (px, py), (nx, ny) = e.point, e.normal
                ax.plot([px + 4 * ny, px - 4 * ny], [py - 4 * nx, py + 4 * nx], color="#8a8a8a",
                        lw=3)
            else:
                ax.plot(*e.point, "s", color="#8a8a8a", ms=8)
        self.trace, = ax.plot([], [], color=(1.0, 0.55, 0.0), alpha=0.8, lw=1.2)
        if motion.target is not None:
            self.target, = ax.plot([], [], "+", color=_rgb("target"), ms=12, mew=2.5)
        ax.fill([0, -14 / view.scale, 14 / view.scale], [0, -20 / view.scale, -20 / view.scale],
                color="#c8c8c8")
        self.arm, = ax.plot([], [], "-", color="#3a3a3a", lw=4.5, solid_capstyle="round")
        self.joints, = ax.plot([], [], "o", color="white", mec="#3a3a3a", ms=7, mew=1.2)
        self.virtual = None
        if motion.virtual is not None:
            self.virtual, = ax.plot([], [], "--", color=(0.16, 0.4, 0.94), alpha=0.6, lw=2)
        ax.plot([0], [0], "o", color=_rgb("base"), ms=8.5, mew=0)
        self.arrow = None
        if motion.force is not None:
            self.arrow = FancyArrowPatch((0, 0), (0, 0), arrowstyle="-|>", mutation_scale=14,
                                         color=(0.59, 0, 0.59), lw=2.5)
            ax.add_patch(self.arrow)
            peak = float(np.max(np.hypot(*motion.force.T)))
            self.force_scale = 0.15 / peak if peak > 0 else 0.0
        self.tip, = ax.plot([], [], "o", color=_rgb("tip"), ms=7.2, mew=0)
        ax.text(0.015, 0.985, motion.title, transform=ax.transAxes, va="top", fontsize=10,
                weight="bold")
        self.text = ax.text(0.015, 0.94, "", transform=ax.transAxes, va="top", fontsize=8.5,
                            family="monospace", linespacing=1.5)
        self.note = ax.text(0.015, 0.015, "", transform=ax.transAxes, fontsize=8.5,
                            color="#a00000", family="monospace")

    def show(self, t: float) -> None:
        m = self.m
        i = int(np.clip(np.searchsorted(m.time, t + 1e-9, side="right") - 1, 0, len(m.time) - 1))
        pts = m.joints[i]
        self.trace.set_data(m.tip[:i + 1, 0], m.tip[:i + 1, 1])
        self.arm.set_data(pts[:, 0], pts[:, 1])
        self.joints.set_data(pts[1:-1, 0], pts[1:-1, 1])
        self.tip.set_data(pts[-1:, 0], pts[-1:, 1])
        if self.virtual is not None:
            self.virtual.set_data(m.virtual[i][:, 0], m.virtual[i][:, 1])
        if m.target is not None:
            self.target.set_data(m.target[i, :1], m.target[i, 1:2])
        if self.arrow is not None:
            f = m.force[i] * self.force_scale
            self.arrow.set_positions(tuple(pts[-1]), tuple(pts[-1] + f))
        text = f"t = {m.time[i]:.4f} s"
        if m.error is not None:
            e = m.error[i]
            text += (f"\ntip error {1e3 * np.hypot(e[0], e[1]):.2f} mm (x {1e3 * e[0]:.2f}, "
                     f"y {1e3 * e[1]:.2f}), phi {e[2]:.4f} rad")
        self.text.set_text(text)
        self.note.set_text(m.note if t >= m.t_end - 1e-9 else "")


def write_video(motions: Sequence[ArmMotion], path: str | Path, *, fps: int = 20,
                speed: float = 0.25, view: View | None = None) -> tuple[Path, int]:
    """Write the runs side by side as a GIF or MP4 (by the suffix of ``path``), atomically.

    Parameters
    ----------
    motions : sequence of ArmMotion
        Frames of each run; the video shows, at each of `video_frame_times`, the last frame
        at or before it (make them with ``every = speed / fps``).
    fps : int
        Frames per second of the video.
    speed : float
        Simulated seconds per second of video.

    Returns
    -------
    (Path, int)
        The file written and its number of frames.

    Raises
    ------
    ConfigurationError
        An unknown suffix, or an MP4 without ffmpeg.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise ConfigurationError(f"{path}: unknown video format {suffix!r}, expected "
                                 f"{' or '.join(VIDEO_FORMATS)}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation
    if suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise ConfigurationError(f"{path}: writing an MP4 needs ffmpeg, which is not on PATH "
                                 f"(install ffmpeg, or write a .gif or .html)")
    view = view or fit_view(motions)
    times = video_frame_times(motions, speed / fps)
    fig = plt.figure(figsize=(view.width * len(motions) / _DPI, view.height / _DPI), dpi=_DPI)
    try:
        panels = [_Panel(fig, k, len(motions), m, view) for k, m in enumerate(motions)]
        for k in range(1, len(motions)):
            fig.add_artist(plt.Line2D([k / len(motions)] * 2, [0, 1], color="#cccccc", lw=1))

        def update(t):
            for p in panels:
                p.show(t)

        anim = animation.FuncAnimation(fig, update, frames=list(times), interval=1000 / fps,
                                       repeat=False, cache_frame_data=False)
        writer = (animation.PillowWriter(fps=fps) if suffix == ".gif"
                  else animation.FFMpegWriter(fps=fps, codec="libx264",
                                              extra_args=["-pix_fmt", "yuv420p"]))
        with atomic_path(path, suffix=suffix) as tmp:
            anim.save(str(tmp), writer=writer, dpi=_DPI)
    finally:
        plt.close(fig)
    return path, len(times)

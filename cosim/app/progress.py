"""A progress bar for runs longer than a second (an observer: it only reads the step count)."""

from __future__ import annotations

import sys
import time
from typing import Sequence, TextIO

from ..observers import Observer, RunInfo

__all__ = ["Progress", "draw_bar"]


def draw_bar(stream: TextIO, label: str, done: int, total: int, text: str,
             width: int = 24) -> None:
    """Redraw one progress line: ``label [####....] text`` (shared by runs and sweeps)."""
    fill = int(width * done / max(1, total))
    stream.write(f"\r{label} [{'#' * fill}{'.' * (width - fill)}] {text} ")
    stream.flush()


class Progress(Observer):
    """Show simulated time, steps per second and the time left, on one refreshed line.

    Parameters
    ----------
    label : str
        Shown before the bar (the scenario name).
    stream : file, optional
        Default ``sys.stderr``.
    enabled : bool, optional
        Default: only when ``stream`` is a terminal.
    delay : float
        Wall seconds before the bar first appears (short runs stay silent).
    """

    signals: tuple[str, ...] = ()

    def __init__(self, label: str, stream: TextIO | None = None, enabled: bool | None = None,
                 delay: float = 1.0, refresh: float = 0.1, width: int = 24):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = (self.stream.isatty() if enabled is None else enabled)
        self.delay, self.refresh, self.width = delay, refresh, width
        self.shown = False

    def start(self, info: RunInfo) -> None:
        self.info = info
        self.t0 = time.perf_counter()
        self.last = self.t0
        self.shown = False
        # look at the clock only every few steps: the bar must cost nothing per step
        self.every = max(1, min(1000, info.n_steps // 200))

    def observe(self, k: int, t: float, values: Sequence[float]) -> None:
        if not self.enabled or k % self.every:
            return None
        now = time.perf_counter()
        if now - self.t0 < self.delay or now - self.last < self.refresh:
            return None
        self.last = now
        self._draw(k + 1, now)
        return None

    def _draw(self, done: int, now: float) -> None:
        n = max(1, self.info.n_steps)
        rate = done / max(now - self.t0, 1e-9)
        left = (n - done) / rate
        t_sim = self.info.start + done * self.info.step
        draw_bar(self.stream, self.label, done, n,
                 f"t = {t_sim:.3f}/{self.info.stop:.3f} s  {rate:,.0f} steps/s  {left:.1f} s left",
                 self.width)
        self.shown = True

    def finish(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()

"""Progress bars on one refreshed line, all drawn by :func:`draw_bar`.

:class:`Progress` follows one run (an observer: it only reads the step count) and appears only
for runs longer than a second; :class:`SweepProgress` counts the runs of a sweep. Both are
silent unless their stream is a terminal (or they are told otherwise).
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from ...observers import Observer, RunInfo

__all__ = ["Progress", "SweepProgress", "draw_bar"]


def draw_bar(stream: TextIO, label: str, done: int, total: int, text: str,
             width: int = 24) -> None:
    """Redraw one progress line: ``label [####....] text`` (shared by runs and sweeps)."""
    fill = int(width * done / max(1, total))
    stream.write(f"\r{label} [{'#' * fill}{'.' * (width - fill)}] {text} ")
    stream.flush()


class _Line:
    """One progress line on ``stream``: whether it is drawn, and its end (a newline once drawn)."""

    def __init__(self, label: str, stream: TextIO | None, enabled: bool | None, width: int):
        self.label, self.width = label, width
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.shown = False

    def _bar(self, done: int, total: int, text: str) -> None:
        draw_bar(self.stream, self.label, done, total, text, self.width)
        self.shown = True

    def finish(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


class Progress(_Line, Observer):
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
    stops = False

    def __init__(self, label: str, stream: TextIO | None = None, enabled: bool | None = None,
                 delay: float = 1.0, refresh: float = 0.1, width: int = 24):
        super().__init__(label, stream, enabled, width)
        self.delay, self.refresh = delay, refresh

    def start(self, info: RunInfo) -> None:
        self.info = info
        self.t0 = time.perf_counter()
        self.last = self.t0
        self.shown = False
        # look at the clock only every few steps: the bar must cost nothing per step
        self.every = max(1, min(1000, info.n_steps // 200))

    def get_state(self) -> None:
        """Nothing: the bar is drawn from the step index and the wall clock."""
        return None

    def set_state(self, state: None) -> None:
        pass

    def observe_block(self, k0: int, times, rows) -> None:
        """Redraw after the block's last sample when the bar is due: the block ends past a
        multiple of `every` (one sample in the per-sample loop, a few milliseconds of steps
        in the compiled loop), the delay has passed and the last redraw is `refresh` old."""
        done = k0 + len(times)
        if not self.enabled or done // self.every == k0 // self.every:
            return None
        now = time.perf_counter()
        if now - self.t0 >= self.delay and now - self.last >= self.refresh:
            self.last = now
            self._draw(done, now)
        return None

    def _draw(self, done: int, now: float) -> None:
        n = max(1, self.info.n_steps)
        rate = done / max(now - self.t0, 1e-9)
        left = (n - done) / rate
        t_sim = self.info.start + done * self.info.step
        self._bar(done, n,
                  f"t = {t_sim:.3f}/{self.info.stop:.3f} s  {rate:,.0f} steps/s  {left:.1f} s left")


class SweepProgress(_Line):
    """Runs done of the total, runs per second and the time left, on one refreshed line.

    Silent unless ``enabled`` (default: only when ``stream``, default ``sys.stderr``, is a
    terminal).
    """

    def __init__(self, label: str, total: int, stream: TextIO | None = None,
                 enabled: bool | None = None, width: int = 24):
        super().__init__(label, stream, enabled, width)
        self.total = total
        self.t0 = time.perf_counter()
        self.done = 0

    def update(self, done: int) -> None:
        """Redraw with ``done`` runs finished."""
        self.done = done
        if not self.enabled:
            return
        elapsed = max(time.perf_counter() - self.t0, 1e-9)
        rate = done / elapsed
        left = f"{(self.total - done) / rate:.0f} s left" if rate > 0 else "-"
        self._bar(done, self.total, f"{done}/{self.total} runs  {rate:.2f} runs/s  {left}")

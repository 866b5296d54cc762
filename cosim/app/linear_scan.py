"""The linearized critical delay: every one-way delay of a range, sample by sample, linearized
about the rest state at the target, and the intervals over which the loop converges.

Delay systems can switch between stable and unstable more than once as the delay grows, so no
monotonicity is assumed: each whole number of samples in the range is linearized
(`.stability.unstable_mode_count`: the number of growing modes, by the argument principle, a
few tenths of a second for 50 ms of delay). A delay at which the scenario refuses its
parameters (e.g. a `K_c` too weak for q2bar) is reported with the reason, not lost.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ...parameters import ParameterError
from ..errors import CosimError
from ..linearize import LinearizationError
from .grid import clean
from .scenarios import find_scenario, resolve_parameters
from .stability import unstable_mode_count

__all__ = ["LinearScan", "linear_scan"]


@dataclass
class LinearScan:
    """The scan of one placement of law (3) (None: the wave-variable loop).

    ``growing`` holds, per delay of ``delays``, the number of growing modes, or None where the
    delay could not be linearized (``errors`` says why).
    """

    placement: str | None
    dt: float
    delays: list[float] = field(default_factory=list)
    growing: list[int | None] = field(default_factory=list)
    errors: dict = field(default_factory=dict)
    wall_time: float = 0.0

    @property
    def critical(self) -> float | None:
        """The smallest delay with a growing mode (None: none in the range)."""
        return next((d for d, g in zip(self.delays, self.growing) if g), None)

    def intervals(self, stable: bool = True) -> list[tuple[float, float]]:
        """The intervals (first, last delay, both included) where the loop converges (or,
        ``stable=False``, where a mode grows)."""
        out: list[list[float]] = []
        previous = None
        for d, g in zip(self.delays, self.growing):
            here = g is not None and (g == 0) == stable
            if here and previous:
                out[-1][1] = d
            elif here:
                out.append([d, d])
            previous = here
        return [tuple(i) for i in out]

    def describe(self) -> str:
        name = self.placement or "wave loop"
        ms = lambda a, b: f"{a * 1e3:.1f}-{b * 1e3:.1f} ms" if a != b else f"{a * 1e3:.1f} ms"
        converge = ", ".join(ms(a, b) for a, b in self.intervals()) or "nowhere"
        text = (f"{name} (linearized, every sample of {ms(self.delays[0], self.delays[-1])}, "
                f"{self.wall_time:.1f} s): converges over {converge}")
        if self.critical is not None:
            text += f"; first growing mode at T_d = {self.critical * 1e3:.1f} ms"
        if self.errors:
            text += f"; {len(self.errors)} delays not linearized (first: " \
                    f"{next(iter(self.errors.items()))})"
        return text

    def as_dict(self) -> dict:
        return {"placement": self.placement, "dt": self.dt, "critical": self.critical,
                "stable_intervals": self.intervals(), "unstable_intervals":
                self.intervals(stable=False), "delays": self.delays, "growing": self.growing,
                "errors": self.errors, "wall_time": self.wall_time}


def linear_scan(scenario: str, placement: str | None, lo: float, hi: float, *,
                fixed: Mapping[str, Any] | None = None,
                progress: Callable[[int, int], None] | None = None) -> LinearScan:
    """Linearize ``scenario`` at every whole number of samples of delay in ``[lo, hi]``."""
    import time
    t0 = time.perf_counter()
    scen = find_scenario(scenario)
    base = dict(fixed or {})
    if placement is not None:
        base["placement"] = placement
    dt = resolve_parameters(scen, base)["dt"]
    n_lo, n_hi = math.ceil(lo / dt - 1e-9), math.floor(hi / dt + 1e-9)
    scan = LinearScan(placement, dt)
    near = None           # the previous delay's rest state: the next Newton starts there
    for i, n in enumerate(range(n_lo, n_hi + 1)):
        T_d = clean(n * dt)
        scan.delays.append(T_d)
        try:
            count, near = unstable_mode_count(scen, {**base, "T_d": T_d}, near=near)
            scan.growing.append(count)
        except (ParameterError, CosimError, LinearizationError, ValueError) as exc:
            scan.growing.append(None)
            scan.errors[T_d] = f"{type(exc).__name__}: {exc}"
        if progress is not None:
            progress(i + 1, n_hi - n_lo + 1)
    scan.wall_time = time.perf_counter() - t0
    return scan

"""The critical-delay search: the smallest one-way delay at which a scenario diverges.

:func:`critical_delay` bisects, over whole numbers of samples, for the smallest one-way delay
``T_d`` at which a scenario diverges, for each placement of law (3) or for the wave-variable
loop. Each run is a sweep task (:func:`.sweep.run_point`); the searches of several placements
run side by side on one executor (:mod:`.executors`), one bisection step of each at a time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Generator, Mapping, Sequence

from ...controllers import LINK_PLACEMENTS as PLACEMENTS
from .executors import executor as make_executor, fmu_paths
from .grid import clean
from .sweep import run_points

__all__ = ["critical_delay", "describe_searches", "DelaySearch", "PLACEMENTS"]



@dataclass
class DelaySearch:
    """Outcome of the bisection for one placement (None: the wave-variable loop).

    ``outcome`` is "critical" (``critical`` = smallest unstable delay, ``stable_below`` = the
    largest stable one, one sample less), "stable" (stable at the upper bound, hence, assuming
    monotonicity, over the whole range), "lower" (diverges at the lower bound) or "failed"
    (a run neither completed nor diverged; ``error`` says why).
    """

    placement: str | None
    lo: float
    hi: float
    dt: float
    stop: float
    outcome: str = "running"
    critical: float | None = None
    stable_below: float | None = None
    runs: list = field(default_factory=list)   # [T_d, status] in the order run
    run_time: float = 0.0                      # s, wall time of its runs added up
    error: str = ""
    where: str = ""

    def describe(self) -> str:
        name = self.placement or "wave loop"
        n = len(self.runs)
        tail = f"({n} run{'s' if n != 1 else ''}, {self.run_time:.1f} s)"
        if self.outcome == "critical":
            return (f"{name}: diverges from T_d = {self.critical * 1e3:.1f} ms (does not at "
                    f"{self.stable_below * 1e3:.1f} ms) {tail}")
        if self.outcome == "stable":
            return (f"{name}: does not diverge over the whole range {self.lo * 1e3:g}-"
                    f"{self.hi * 1e3:g} ms (not at the upper bound; by monotonicity one run "
                    f"suffices) {tail}")
        if self.outcome == "lower":
            return f"{name}: diverges at the lower bound T_d = {self.lo * 1e3:g} ms {tail}"
        return f"{name}: search failed: {self.error} {tail}"


def _delay(n: int, dt: float) -> float:
    return clean(n * dt)


Bisection = Generator[int, bool, tuple]


def _bisect(n_lo: int, n_hi: int) -> Bisection:
    """Generator of sample counts to try; send back True when the run diverged.

    Stability is assumed monotonic in the delay. Returns (outcome, n_unstable, n_stable).
    """
    if not (yield n_hi):
        return "stable", None, n_hi
    if n_lo == n_hi or (yield n_lo):
        return "lower", n_lo, None
    stable, unstable = n_lo, n_hi
    while unstable - stable > 1:
        mid = (stable + unstable) // 2
        if (yield mid):
            unstable = mid
        else:
            stable = mid
    return "critical", unstable, stable


def critical_delay(scenario: str, placements: Sequence[str] | None = PLACEMENTS,
                   between: tuple[float, float] = (0.0, 0.05), *,
                   fixed: Mapping[str, Any] | None = None, workers: int | None = 0,
                   scheduler: str | None = None, fmu_dir=None) -> list[DelaySearch]:
    """The smallest one-way delay ``T_d`` in ``between`` at which ``scenario`` diverges.

    Bisection over whole numbers of samples (resolution one sample, ``dt``), assuming that the
    run is stable below some delay and unstable from it on. "Diverges" means the run stopped as
    unstable (``|e_true.x|`` or ``|e_true.y|`` beyond ``diverge_limit``) before ``stop``: a
    longer ``stop`` can only find a smaller delay. For a reference scenario the search runs for
    each placement of law (3) (the searches run side by side on the executor); a wave-variable
    scenario has no placement (give ``placements=None``) and is searched on ``T_d`` alone. All
    other parameters (``b``, ``K``, ...) keep the scenario's values or ``fixed``.

    Raises
    ------
    ValueError
        Before anything runs: ``between`` not ``0 <= lo <= hi`` or holding no whole sample,
        ``T_d`` or ``placement`` in ``fixed``, a placement unknown or given for a wave
        scenario, or bad executor options.
    """
    from .scenarios import find_scenario, resolve_parameters
    scen = find_scenario(scenario)
    fixed = dict(fixed or {})
    lo, hi = map(float, between)
    if not (0.0 <= lo <= hi):
        raise ValueError(f"--between {lo:g}:{hi:g}: expected 0 <= lo <= hi (seconds)")
    if "T_d" in fixed:
        raise ValueError("T_d is what critical-delay searches: do not --set it")
    placements = _placements(scen, placements, fixed)
    params = resolve_parameters(scen, fixed)
    dt = float(params["dt"])
    n_lo, n_hi = math.ceil(lo / dt - 1e-9), math.floor(hi / dt + 1e-9)
    if n_lo > n_hi:
        raise ValueError(f"--between {lo:g}:{hi:g} holds no whole number of samples of "
                         f"dt = {dt:g} s")
    executor = make_executor(workers, scheduler)
    paths = fmu_paths(params, fmu_dir)
    searches = [DelaySearch(p, _delay(n_lo, dt), _delay(n_hi, dt), dt, float(params["stop"]))
                for p in placements]
    with executor:
        shared = executor.share(paths)
        for s in searches:
            s.where = executor.where
        _run_searches(executor, scen.name, searches, [_bisect(n_lo, n_hi) for _ in searches],
                      shared, fixed)
    return searches


def _placements(scen, placements: Sequence[str] | None, fixed: Mapping[str, Any]) -> list:
    """The placements to search: ``[None]`` for a wave scenario, else those given (all by
    default), each checked."""
    if scen.kind == "wave":
        if placements and list(placements) != list(PLACEMENTS):
            raise ValueError(f"{scen.name} is a wave-variable scenario: --placement applies to "
                             f"the reference law (3) only")
        return [None]
    placements = list(placements or PLACEMENTS)
    for p in placements:
        if p not in PLACEMENTS:
            raise ValueError(f"--placement {p!r}: expected one of {', '.join(PLACEMENTS)}")
    if "placement" in fixed:
        raise ValueError("give the placement with --placement, not --set")
    return placements


def _run_searches(executor, scenario: str, searches: Sequence[DelaySearch],
                  gens: Sequence[Bisection], shared, fixed: Mapping[str, Any]) -> None:
    """Step every bisection until each has its outcome: one round of runs (one per search
    still going) on the executor at a time, the searches' records updated as runs finish."""
    dt = searches[0].dt
    asks = {i: g.send(None) for i, g in enumerate(gens)}
    while asks:
        calls = []
        for i, n in asks.items():
            point = {"T_d": _delay(n, dt)}
            if searches[i].placement is not None:
                point["placement"] = searches[i].placement
            calls.append((i, (scenario, point, shared, fixed)))
        nxt = {}
        for i, row in run_points(executor, calls):
            s = searches[i]
            s.runs.append([row["T_d"], row["status"]])
            s.run_time += row["wall_time"] or 0.0
            try:
                if row["status"] == "failed":
                    s.outcome, s.error = "failed", f"at T_d = {row['T_d']:g} s: {row['error']}"
                    continue
                nxt[i] = gens[i].send(row["status"] == "unstable")
            except StopIteration as stop:
                s.outcome, unstable, stable = stop.value
                s.critical = None if unstable is None else _delay(unstable, dt)
                s.stable_below = None if stable is None else _delay(stable, dt)
        asks = nxt


def describe_searches(scenario: str, searches: Sequence[DelaySearch], fixed=None,
                      elapsed: float | None = None) -> str:
    """The report printed by ``critical-delay``."""
    s0 = searches[0]
    others = ", ".join(f"{k}={v}" for k, v in (fixed or {}).items()) or "none"
    lines = [f"{scenario}: smallest one-way delay T_d at which the run diverges, searched over "
             f"[{s0.lo * 1e3:g}, {s0.hi * 1e3:g}] ms by bisection in whole samples "
             f"(resolution 1 sample = dt = {s0.dt * 1e3:g} ms)",
             "  assumes stability is monotonic in T_d (stable below the critical delay, unstable "
             "from it on)",
             f"  diverges = stopped as unstable (|e_true.x| or |e_true.y| above diverge_limit) "
             f"before stop = {s0.stop:g} s; a longer stop can only lower the value found",
             f"  other parameters (b, K, B, M_v, ...) stay at the scenario's values; --set: "
             f"{others}"]
    lines += ["  " + s.describe() for s in searches]
    if elapsed is not None:
        lines.append(f"  ran {s0.where}, {elapsed:.1f} s in all")
    return "\n".join(lines)

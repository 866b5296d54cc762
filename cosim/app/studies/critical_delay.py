"""The delays at which a scenario's own run stops converging and at which it diverges.

For each placement of law (3), or for the wave-variable loop, :func:`critical_delay` finds two
thresholds over whole numbers of samples of the one-way delay ``T_d``, from the runs' verdicts
(`controllers.metrics.run_verdict`): each run is *converging* (converged, or not yet at rest
with a decaying error envelope), *not converging* (a growing, sustained or drifting error: the
loop has lost stability, the run is still bounded) or *diverged* (a limit tripped).

* **stops converging**: the smallest delay whose run is not converging. Given the linearized
  critical delay (:mod:`.linear_scan`) it is checked first there and one sample below; only if
  the runs disagree with the linearization is it bisected.
* **diverges**: the smallest delay whose run diverges, bisected from the first threshold on.

Bisection assumes the verdict changes once over the interval searched (the linearized scan,
which assumes nothing, says where that holds). Each run is a sweep task
(:func:`.sweep.run_point`); the searches of several placements run side by side on one
executor (:mod:`.executors`), one run of each at a time.

A scenario file (:func:`file_target`): one with ``[scenario] base`` is searched as that named
scenario, the file's other parameters fixed; one written out component by component has no
verdict of its runs to go by (the verdict reads the robot's tip), and is scanned by its
linearization only, over the ``[parameters]`` entry that holds its delay
(:func:`.linear_scan.file_linear_scan`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Generator, Mapping, Sequence

from ....controllers import LINK_PLACEMENTS as PLACEMENTS
from ...fmu_library import keeping_loaded
from .executors import executor as make_executor, fmu_paths
from .grid import clean, sample_range
from .sweep import run_points

__all__ = ["critical_delay", "search_placements", "describe_searches", "DelaySearch",
           "Threshold", "PLACEMENTS", "run_class", "LONG_STOP", "file_target", "NO_RUNS"]

#: The shortest run, s, unless ``--set stop=`` says otherwise: a run of a few tenths of a
#: second (fig8 stops at 0.5 s) neither tells a slow decay from a limit cycle nor sees a
#: divergence that takes a second to trip a limit.
LONG_STOP = 8.0

#: How a run ends, for the thresholds (see :func:`run_class`).
CLASSES = ("converging", "not-converging", "diverged", "failed")


def run_class(row: Mapping[str, Any]) -> str:
    """``converging`` (converged, or not converged with a decaying error envelope),
    ``not-converging`` (growing, sustained or drifting), ``diverged`` or ``failed``, from a
    sweep row."""
    verdict = row["verdict"]
    if verdict == "converged" or (verdict == "not-converged" and row["trend"] == "decaying"):
        return "converging"
    if verdict == "not-converged":
        return "not-converging"
    return "diverged" if verdict == "diverged" else "failed"


@dataclass
class Threshold:
    """One threshold: ``outcome`` "found" (``first`` = the smallest delay past it, ``before`` =
    one sample less, not past it), "none" (not past it at the upper bound ``before``, hence
    nowhere in the range when the verdict changes once) or "lower" (past it already at the
    lower bound searched, ``first``: the range's, or for divergence the delay where the run
    stops converging)."""

    outcome: str = "searching"
    first: float | None = None
    before: float | None = None
    checked: str = ""          # "linearized": found by the two runs either side of that delay

    def describe(self, what: str, negated: str) -> str:
        if self.outcome == "found":
            how = ", as linearized" if self.checked else ""
            return (f"{what} from {self.first * 1e3:.1f} ms (not at "
                    f"{self.before * 1e3:.1f} ms{how})")
        if self.outcome == "none":
            return f"{negated} up to {self.before * 1e3:.1f} ms"
        if self.outcome == "lower":
            return f"{what} already at {self.first * 1e3:.1f} ms"
        return f"{what}: not searched"


@dataclass
class DelaySearch:
    """The two thresholds of one placement (None: the wave-variable loop) and the runs made.

    ``outcome`` is "done" or "failed" (a run failed; ``error`` says why). ``runs`` lists
    ``[T_d, class, verdict, trend, envelope_rate]`` in the order run.
    """

    placement: str | None
    lo: float
    hi: float
    dt: float
    stop: float
    linearized: float | None = None         # the linearized critical delay given, if any
    outcome: str = "running"
    stops_converging: Threshold = field(default_factory=Threshold)
    diverges: Threshold = field(default_factory=Threshold)
    runs: list = field(default_factory=list)
    run_time: float = 0.0                   # s, wall time of its runs added up
    error: str = ""
    where: str = ""

    def describe(self) -> str:
        name = self.placement or "wave loop"
        n = len(self.runs)
        tail = f"({n} run{'s' if n != 1 else ''}, {self.run_time:.1f} s)"
        if self.outcome == "failed":
            return f"{name}: search failed: {self.error} {tail}"
        converging = self.stops_converging.describe("stops converging", "converges")
        diverging = self.diverges.describe("diverges", "does not diverge")
        return f"{name} (runs): {converging}; {diverging} {tail}"


def _delay(n: int, dt: float) -> float:
    return clean(n * dt)


Search = Generator[int, str, None]


def _first(past, n_lo: int, n_hi: int, hint: int | None, threshold: Threshold):
    """Generator: the smallest ``n`` in ``[n_lo, n_hi]`` with ``past(class of n)``, into
    ``threshold``; yields sample counts to run and is sent back their classes. With ``hint``
    (strictly inside the range) the two runs at ``hint - 1`` and ``hint`` are tried first."""
    if hint is not None and n_lo < hint <= n_hi:
        if not past((yield hint - 1)) and past((yield hint)):
            threshold.outcome, threshold.first, threshold.before = "found", hint, hint - 1
            threshold.checked = "linearized"
            return
    if not past((yield n_hi)):
        threshold.outcome, threshold.before = "none", n_hi
        return
    if n_lo == n_hi or past((yield n_lo)):
        threshold.outcome, threshold.first = "lower", n_lo
        return
    before, first = n_lo, n_hi
    while first - before > 1:
        mid = (before + first) // 2
        if past((yield mid)):
            first = mid
        else:
            before = mid
    threshold.outcome, threshold.first, threshold.before = "found", first, before


def _search(s: DelaySearch, n_lo: int, n_hi: int, hint: int | None) -> Search:
    """Both thresholds of one search, as one generator of sample counts (a count already run is
    answered from its earlier run without yielding)."""
    seen: dict[int, str] = {}

    def asks(gen):
        try:
            n = next(gen)
            while True:
                if n not in seen:
                    seen[n] = yield n
                n = gen.send(seen[n])
        except StopIteration:
            return

    yield from asks(_first(lambda c: c != "converging", n_lo, n_hi, hint, s.stops_converging))
    t = s.stops_converging
    start = t.first if t.first is not None else n_hi   # a run that diverges has stopped converging
    yield from asks(_first(lambda c: c == "diverged", start, n_hi, None, s.diverges))
    _in_seconds(s)
    s.outcome = "done"


def _in_seconds(s: DelaySearch) -> None:
    """The thresholds' sample counts (as the search keeps them) as delays, s."""
    for th in (s.stops_converging, s.diverges):
        th.first = None if th.first is None else _delay(th.first, s.dt)
        th.before = None if th.before is None else _delay(th.before, s.dt)


def critical_delay(scenario: str, placements: Sequence[str] | None = PLACEMENTS,
                   between: tuple[float, float] = (0.0, 0.05), *,
                   fixed: Mapping[str, Any] | None = None, workers: int | None = 0,
                   scheduler: str | None = None, fmu_dir=None,
                   linearized: Mapping[str | None, float | None] | None = None
                   ) -> list[DelaySearch]:
    """From which delay ``T_d`` in ``between`` the scenario's run stops converging, and from
    which it diverges, for each placement of law (3) (or the wave loop: ``placements=None``).

    Resolution one sample (``dt``). The runs last ``fixed["stop"]`` if given, else the
    scenario's ``stop`` or `LONG_STOP`, whichever is longer; a run "stops converging" when its verdict is not converged and its error envelope does not
    decay, and "diverges" when it stops as unstable (a limit tripped) before ``stop``: a
    longer ``stop`` can only find a smaller delay. ``linearized`` maps a placement to its
    linearized critical delay (:func:`.linear_scan.linear_scan`), tried first. All other
    parameters keep the scenario's values or ``fixed``.

    Raises
    ------
    ValueError
        Before anything runs: ``between`` not ``0 <= lo <= hi`` or holding no whole sample,
        ``T_d`` or ``placement`` in ``fixed``, a placement unknown or given for a wave
        scenario, or bad executor options.
    """
    from ..system.scenarios import find_scenario, resolve_parameters
    scen = find_scenario(scenario)
    fixed = dict(fixed or {})
    lo, hi = map(float, between)
    placements = search_placements(scen, placements, fixed)
    if "stop" not in fixed:
        fixed["stop"] = max(float(resolve_parameters(scen, fixed)["stop"]), LONG_STOP)
    params = resolve_parameters(scen, fixed)
    dt = float(params["dt"])
    n_lo, n_hi = sample_range(lo, hi, dt)
    executor = make_executor(workers, scheduler)
    paths = fmu_paths(params, fmu_dir)
    linearized = dict(linearized or {})
    searches = [DelaySearch(p, _delay(n_lo, dt), _delay(n_hi, dt), dt, float(params["stop"]),
                            linearized.get(p)) for p in placements]
    gens = [_search(s, n_lo, n_hi, None if s.linearized is None else round(s.linearized / dt))
            for s in searches]
    with executor, keeping_loaded():     # this process: the FMUs loaded from run to run
        shared = executor.share(paths)
        for s in searches:
            s.where = executor.where
        _run_searches(executor, scen.name, searches, gens, shared, fixed)
    return searches


def search_placements(scen, placements: Sequence[str] | None,
                      fixed: Mapping[str, Any]) -> list:
    """The placements to search: ``[None]`` for a wave scenario, else those given (all by
    default), each checked; ``T_d`` and ``placement`` in ``fixed`` refused (the search sets
    them). Raises ValueError naming the offender."""
    if "T_d" in fixed:
        raise ValueError("T_d is what critical-delay searches: do not --set it")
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
                  gens: Sequence[Search], shared, fixed: Mapping[str, Any]) -> None:
    """Step every search until each is done: one round of runs (one per search still going)
    on the executor at a time, the searches' records updated as runs finish."""
    dt = searches[0].dt
    asks = {}
    for i, g in enumerate(gens):
        try:
            asks[i] = g.send(None)
        except StopIteration:
            pass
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
            kind = run_class(row)
            s.runs.append([row["T_d"], kind, row["verdict"], row["trend"], row["envelope_rate"]])
            s.run_time += row["wall_time"] or 0.0
            if kind == "failed":
                s.outcome, s.error = "failed", f"at T_d = {row['T_d']:g} s: {row['error']}"
                _in_seconds(s)            # what was found before the failure, in seconds
                continue
            try:
                nxt[i] = gens[i].send(kind)
            except StopIteration:
                pass
        asks = nxt


def describe_searches(scenario: str, searches: Sequence[DelaySearch], fixed=None,
                      elapsed: float | None = None) -> str:
    """The report of the runs printed by ``critical-delay``."""
    s0 = searches[0]
    others = ", ".join(f"{k}={v}" for k, v in (fixed or {}).items()) or "none"
    lines = [f"{scenario}: the scenario's own runs (stop = {s0.stop:g} s), over "
             f"[{s0.lo * 1e3:g}, {s0.hi * 1e3:g}] ms in whole samples (dt = {s0.dt * 1e3:g} ms)",
             "  stops converging = the error envelope no longer decays (growing, sustained or "
             "drifting); diverges = a limit tripped (|e_true.x| or |e_true.y| above "
             "diverge_limit) before stop",
             "  each found at the linearized critical delay if the runs either side agree with "
             "it, else by bisection (which assumes the verdict changes once)",
             f"  other parameters (b, K, B, M_v, ...) stay at the scenario's values; --set: "
             f"{others}"]
    lines += ["  " + s.describe() for s in searches]
    if elapsed is not None:
        lines.append(f"  ran {s0.where}, {elapsed:.1f} s in all")
    return "\n".join(lines)


#: Why the runs of ``critical-delay`` are not made for a system written out component by
#: component.
NO_RUNS = ("no runs: a run's verdict reads the robot's tip (a named scenario, or a file with "
           "[scenario] base); a system written out component by component is scanned by its "
           "linearization only")


def file_target(path, parameter: str = "T_d", fixed: Mapping[str, Any] | None = None, *,
                fmu_dir=None) -> tuple[str | None, dict]:
    """What ``critical-delay FILE.toml`` searches: ``(scenario name, fixed)`` for a file with
    ``[scenario] base`` (the named scenario with the file's parameters fixed, all but the
    delay ``T_d``, and ``fixed`` over them), ``(None, fixed)`` for a system written out
    component by component (scanned over its entry ``parameter`` by
    :func:`.linear_scan.file_linear_scan`).

    Raises
    ------
    ValueError
        A base scenario searched over another parameter than ``T_d``, or ``fixed`` setting
        the delay searched.
    """
    from .stability import load_system_file
    fixed = dict(fixed or {})
    if parameter in fixed:
        raise ValueError(f"{parameter} is what critical-delay searches: do not --set it")
    loaded = load_system_file(path, fixed, fmu_dir=fmu_dir)
    if loaded.system is not None:
        return None, fixed
    from ..system.joint_controller import refuse_joint_controller
    from .stability import _base_of
    base = _base_of(path, loaded)
    refuse_joint_controller(path, loaded.scenario, "critical-delay")
    if parameter != "T_d":
        raise ValueError(f"{path}: --delay-parameter {parameter}: the named scenario {base!r} "
                         f"(its [scenario] base) is searched over T_d")
    return base, {k: v for k, v in {**loaded.parameters, **fixed}.items() if k != "T_d"}

"""The linearized critical delay: every one-way delay of a range, sample by sample, linearized
about the rest state at the target, and the intervals over which the loop converges.

Delay systems can switch between stable and unstable more than once as the delay grows, so no
monotonicity is assumed: each whole number of samples in the range is linearized
(`.stability.unstable_mode_count`: the number of growing modes, by the argument principle, a
few tenths of a second for 50 ms of delay). A delay at which the scenario refuses its
parameters (e.g. a `K_c` too weak for q2bar) is reported with the reason, not lost.

Where a linearization costs seconds (a spatial robot: 10 joints, 9 delay lines), ``every = K``
linearizes every K-th sample only and then every sample between the last converging one and
the first with a growing mode: the first growing mode is still found to one sample, provided
the loop does not change its verdict twice within K samples (the coarse samples say where it
holds).

A scenario file written out component by component (`file_linear_scan`) is scanned the same
way over one of its ``[parameters]`` entries (the delay its connections or components use),
every whole number of its step, in this process: each delay linearized about the rest state
nearest the system's start (`.stability.system_unstable_mode_count`, components whose state
cannot be read identified).

Law (3) reuses one delay's linearization at the others (``path`` "blocks"): its wiring uses the
delay only for how long the delay lines are, its rest state is the same at every delay, so the
components' blocks of ``A`` (their Jacobian about that rest, with respect to their states and
the lines' read entries) are the same at every delay, and the growing modes at another delay
are counted from those blocks with the lines' other lengths
(`cosim.linearize.count_unstable_many`), without a macro step. A chunk of delays linearizes its
first two delays as every delay is otherwise (Newton, the Jacobian's macro steps) and reuses
the blocks only if the two agree (to 1e-9: the same blocks, the same rest state, the lines
one entry longer a sample) and, at its last delay, the system's lines have the lengths that
says and the rest state carried there is at rest; else each delay is linearized (``path``
"per delay").

The wave loop (whose C#1 holds the delay's stiffness ``K_c``, so no other delay's blocks
serve) counts each delay of more than `.stability.SHORT_LINES` samples from its own
components linearized with short delay lines (``path`` "short lines",
`.stability.unstable_mode_count_path`): the same blocks, macro steps of a small system, the
next delay's rest found by chord steps with this one's Jacobian. ``reuse=False``: every delay
linearized on its own, as before.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ....parameters import ParameterError
from ...errors import CosimError
from ...linearize import LinearizationError
from .grid import clean, sample_range
from ..system.scenarios import find_scenario, resolve_parameters
from .stability import unstable_mode_count_path

__all__ = ["LinearScan", "linear_scan", "linear_scans", "scan_chunk", "file_linear_scan",
           "REUSE_FROM", "PATHS", "SERIAL_UP_TO", "default_scan_workers"]

#: A scan that reuses blocks (law (3)) up to this many samples of delay runs in this process
#: by default: its counts take milliseconds, and a local cluster's start-up (seconds) would
#: cost more than its second core saves.
SERIAL_UP_TO = 1000

#: How a delay was linearized: its own rest state, Jacobian and count ("per delay"), counted
#: from the blocks of another delay's Jacobian ("blocks", law (3): see the module), or from the
#: blocks of its own components linearized with short delay lines ("short lines", the wave
#: loop: `.stability.unstable_mode_count_path`).
PATHS = ("per delay", "blocks", "short lines")

#: The fewest samples of delay at which a scan reuses blocks: the delayed lines are then at
#: least 3 entries long, their read entries (the two oldest) apart from the newest, which a
#: step pushes; shorter lines are linearized per delay.
REUSE_FROM = 2

#: The agreement (relative) of the blocks and rest states at a chunk's first two delays, and
#: of a macro step from the rest state carried to its last, required to reuse the first's
#: blocks (they agree exactly where they carry).
REUSE_RTOL = 1e-9


def delay_intervals(samples, stable: bool = True) -> list[tuple[float, float]]:
    """The intervals ``(first, last)`` of consecutive ``(delay, growing modes)`` samples (in
    order of delay; None: not linearized) where the loop converges (``stable=False``: where a
    mode grows)."""
    out: list[list[float]] = []
    previous = False
    for d, g in samples:
        here = g is not None and (g == 0) == stable
        if here and previous:
            out[-1][1] = d
        elif here:
            out.append([d, d])
        previous = here
    return [tuple(i) for i in out]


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
    name: str | None = None          # a scenario file's scan: the file's name
    parameter: str = "T_d"           # the delay varied
    every: int = 1                   # samples between two coarse delays (then refined)
    paths: dict = field(default_factory=dict)   # PATHS entry -> number of delays so linearized

    @property
    def critical(self) -> float | None:
        """The smallest delay with a growing mode (None: none in the range)."""
        return next((d for d, g in zip(self.delays, self.growing) if g), None)

    def intervals(self, stable: bool = True) -> list[tuple[float, float]]:
        """The intervals (first, last delay, both included) where the loop converges (or,
        ``stable=False``, where a mode grows)."""
        return delay_intervals(zip(self.delays, self.growing), stable)

    def describe(self) -> str:
        name = self.name or self.placement or "wave loop"
        ms = lambda a, b: f"{a * 1e3:.1f}-{b * 1e3:.1f} ms" if a != b else f"{a * 1e3:.1f} ms"
        converge = ", ".join(ms(a, b) for a, b in self.intervals()) or "nowhere"
        sampled = "every sample" if self.every == 1 else \
            f"every {self.every} samples, then each sample of the bracket,"
        text = (f"{name} (linearized, {sampled} of {ms(self.delays[0], self.delays[-1])}, "
                f"{self.wall_time:.1f} s): converges over {converge}")
        if self.critical is not None:
            text += f"; first growing mode at {self.parameter} = {self.critical * 1e3:.1f} ms"
        if self.errors:
            text += f"; {len(self.errors)} delays not linearized (first: " \
                    f"{next(iter(self.errors.items()))})"
        return text

    def describe_paths(self) -> str:
        """How the delays were linearized: "every delay linearized", or how many were counted
        from another delay's blocks."""
        k = self.paths.get("blocks", 0)
        short = self.paths.get("short lines", 0)
        if short:
            return (f"{short} of {len(self.delays)} delays counted from their components "
                    f"linearized with short delay lines")
        if not k:
            return "every delay linearized"
        return f"{k} of {len(self.delays)} delays counted from another delay's blocks of A"

    def as_dict(self) -> dict:
        out = {"placement": self.placement, "dt": self.dt, "critical": self.critical,
               "stable_intervals": self.intervals(), "unstable_intervals":
               self.intervals(stable=False), "delays": self.delays, "growing": self.growing,
               "errors": self.errors, "wall_time": self.wall_time, "every": self.every,
               "paths": dict(self.paths)}
        if self.name is not None:
            out.update(name=self.name, parameter=self.parameter)
        return out


def _range(scenario: str, placement: str | None, lo: float, hi: float, fixed) -> tuple:
    """(scenario, overrides but T_d, dt, first and last sample count) of a scan."""
    scen = find_scenario(scenario)
    base = dict(fixed or {})
    if placement is not None:
        base["placement"] = placement
    dt = resolve_parameters(scen, base)["dt"]
    return (scen, base, dt, *sample_range(lo, hi, dt))


def scan_chunk(scenario: str, placement: str | None, n_from: int, n_to: int,
               fixed: Mapping[str, Any] | None = None, ns: Sequence[int] | None = None,
               reuse: bool = True) -> dict:
    """The counts of growing modes at ``n_from..n_to`` samples of delay (or at the sample
    counts ``ns``): a task of :func:`linear_scans` (plain arguments, a dict back: ``delays``,
    ``growing``, ``errors``, ``wall_time``, ``paths``); each Newton starts at the previous
    delay's rest state. Law (3) counts the chunk's delays of at least `REUSE_FROM` samples
    but its first two from the blocks of the first's Jacobian when the checks agree (the
    module says which and why; the wave loop counts each delay from short lines; ``reuse=False``:
    every delay linearized). Never raises: a delay that
    cannot be linearized is recorded in ``errors``."""
    import time
    t0 = time.perf_counter()
    scen, base, dt, _, _ = _range(scenario, placement, 0.0, 0.0, fixed)
    ns = list(range(n_from, n_to + 1) if ns is None else ns)
    found: dict[int, Any] = {}
    ns_long = [n for n in ns if n >= REUSE_FROM]
    if reuse and _reusable(scen, base):
        found = _blocks_scan(scen, base, dt, ns_long)
    out: dict[str, Any] = {"delays": [], "growing": [], "errors": {},
                           "paths": {"per delay": 0, "blocks": 0}}
    near = None           # the previous delay's rest state: the next Newton starts there
    for n in ns:
        T_d = clean(n * dt)
        out["delays"].append(T_d)
        if n in found:
            count = found[n]
            if isinstance(count, str):
                out["growing"].append(None)
                out["errors"][T_d] = count
            else:
                out["growing"].append(count)
            out["paths"]["per delay" if n in ns_long[:2] else "blocks"] += 1
            continue
        try:
            count, near, path = unstable_mode_count_path(scen, {**base, "T_d": T_d}, near=near,
                                                         short=reuse)
            out["growing"].append(count)
            out["paths"][path] = out["paths"].get(path, 0) + 1
        except (ParameterError, CosimError, LinearizationError, ValueError) as exc:
            out["paths"]["per delay"] += 1
            out["growing"].append(None)
            out["errors"][T_d] = f"{type(exc).__name__}: {exc}"
    out["wall_time"] = time.perf_counter() - t0
    return out


def default_scan_workers(scenario: str, placements: Sequence[str | None], lo: float, hi: float,
                         fixed: Mapping[str, Any] | None = None) -> int:
    """The workers of ``critical-delay``'s scan when none are given: 0 (this process) for a
    scan that reuses blocks up to `SERIAL_UP_TO` samples or on one core, else one per core."""
    import os
    cores = os.cpu_count() or 1
    if cores == 1:
        return 0
    for placement in placements:
        scen, base, _, _, n_hi = _range(scenario, placement, lo, hi, fixed)
        if not _reusable(scen, base) or n_hi > SERIAL_UP_TO:
            return cores
    return 0


def _reusable(scen, base) -> bool:
    """Whether the scenario's components are the same at every delay: law (3), whose wiring
    uses T_d only for the delay lines (the wave loop's C#1 holds ``K_c``, which depends on
    it)."""
    return scen.kind == "reference"


def _blocks_scan(scen, base, dt, ns: Sequence[int]) -> dict:
    """``{n: count}`` for the sample counts ``ns``, counted from the blocks of the first's
    Jacobian with the lines' lengths at ``n``, when the linearizations of the first and the
    next agree (`_carries`) and, at the last, the system's delay lines have the lengths the
    two say and the first's rest state is a rest state (`_rest_at`); the first two are
    linearized here. Empty if they do not agree, or cannot be linearized (every delay is
    then linearized on its own, with its errors). A delay whose T_d the scenario's
    parameters refuse is its error message (the other parameters are those of the first
    delay, which it accepted)."""
    from ....parameters import ParameterError as _ParameterError
    from ...linearize import count_unstable_many
    from ..system.scenarios import SCENARIO_PARAMETERS
    from .stability import unstable_mode_blocks
    if len(ns) < 3:
        return {}
    first, second, last = ns[0], ns[1], ns[-1]
    try:
        c_first, near, b_first = unstable_mode_blocks(scen, {**base, "T_d": clean(first * dt)})
        c_second, far, b_second = unstable_mode_blocks(
            scen, {**base, "T_d": clean(second * dt)}, near=near)
    except (ParameterError, CosimError, LinearizationError, ValueError):
        return {}
    growth = _carries(near, far, b_first, b_second, second - first)
    if growth is None or not _rest_at(scen, base, clean(last * dt), near,
                                      b_first.sizes + growth * (last - first)):
        return {}
    found: dict[int, Any] = {first: c_first, second: c_second}
    between = []
    check = SCENARIO_PARAMETERS["T_d"]
    for n in ns[2:]:
        try:
            check.validate(clean(n * dt), "scenario")
            between.append(n)
        except (_ParameterError, ValueError) as exc:
            found[n] = f"{type(exc).__name__}: {exc}"
    counts = count_unstable_many(b_first, [b_first.sizes + growth * (n - first)
                                           for n in between])
    found.update(zip(between, counts))
    return found


def _rest_at(scen, base, T_d: float, near, sizes) -> bool:
    """Whether the scenario at ``T_d`` has delay lines of ``sizes`` (in the layout's order)
    and the rest state ``near = (x, layout)`` carried to it is at rest there (one macro step
    moves it by at most `REUSE_RTOL`, relative)."""
    import numpy as np
    from ...linearize import ExecutionMap, carry_rest
    from ..system.scenarios import build
    try:
        phi = ExecutionMap(build(scen, {**base, "T_d": T_d}, "inprocess", None).execution())
    except (ParameterError, CosimError, ValueError):
        return False
    try:
        lines = [seg.length for seg in phi.layout if seg.shift]
        if lines != [int(k) for k in sizes]:
            return False
        x = carry_rest(near[0], near[1], phi.layout)
        if x is None:
            return False
        moved = np.max(np.abs(phi.advance(x) - x), initial=0.0)
        return bool(moved <= REUSE_RTOL * max(1.0, float(np.max(np.abs(x), initial=0.0))))
    except (CosimError, LinearizationError, ValueError):
        return False
    finally:
        phi.finish()


def _carries(near, far, b_first, b_last, samples: int):
    """The lines' growth per sample of delay (0 or 1 each) if the linearizations at two delays
    ``samples`` apart (``(rest, layout)`` and blocks of each) have the same blocks and rest
    state (`REUSE_RTOL`), else None."""
    import numpy as np
    from ...linearize import carry_rest
    (x0, lay0), (x1, lay1) = near, far
    if samples <= 0 or not b_first.same(b_last, REUSE_RTOL):
        return None
    growth = (b_last.sizes - b_first.sizes) / samples
    if not np.all((growth == 0) | (growth == 1)):
        return None
    carried = carry_rest(x0, lay0, lay1)
    if carried is None or not np.allclose(carried, x1, rtol=REUSE_RTOL, atol=REUSE_RTOL):
        return None
    return growth.astype(int)


def _lost_chunk(args: tuple, exc: BaseException) -> dict:
    """The result standing for a chunk whose worker was lost: every delay an error."""
    scenario, placement, n_from, n_to, fixed, *ns = args
    _, _, dt, _, _ = _range(scenario, placement, 0.0, 0.0, fixed)
    delays = [clean(n * dt) for n in (ns[0] if ns and ns[0] is not None
                                      else range(n_from, n_to + 1))]
    return {"delays": delays, "growing": [None] * len(delays), "wall_time": 0.0,
            "errors": {d: f"{type(exc).__name__}: {exc}" for d in delays}, "paths": {}}


def linear_scan(scenario: str, placement: str | None, lo: float, hi: float, *,
                fixed: Mapping[str, Any] | None = None, every: int = 1) -> LinearScan:
    """Linearize ``scenario`` at every whole number of samples of delay in ``[lo, hi]`` (or
    every ``every``-th, the bracket of the first growing mode then sample by sample), in this
    process."""
    (scan,) = linear_scans(scenario, [placement], lo, hi, fixed=fixed, workers=0, every=every)
    return scan


def linear_scans(scenario: str, placements: Sequence[str | None], lo: float, hi: float, *,
                 fixed: Mapping[str, Any] | None = None, workers: int | None = 0,
                 scheduler: str | None = None, chunks: int = 8,
                 every: int = 1, reuse: bool = True) -> list[LinearScan]:
    """The scans of several placements, each range cut into ``chunks`` runs of consecutive
    delays, run on an executor (:mod:`.executors`: ``workers=0`` in this process). With
    ``every`` > 1: every ``every``-th sample count from the range's first (and its last), then
    a second pass over each sample between the last converging one and the first with a
    growing mode. ``reuse``: law (3)'s delays counted from the blocks of a chunk's first delay
    (`scan_chunk`; False: every delay linearized on its own)."""
    from importlib import import_module
    from .executors import executor as make_executor
    if int(every) != every or every < 1:
        raise ValueError(f"every = {every}: expected a whole number of samples >= 1")
    every = int(every)
    task = import_module(f"{__package__}.linear_scan").scan_chunk
    scans, counts = [], []
    for placement in placements:
        _, _, dt, n_lo, n_hi = _range(scenario, placement, lo, hi, fixed)
        scans.append(LinearScan(placement, dt, every=every))
        counts.append(sorted(set(range(n_lo, n_hi + 1, every)) | {n_hi}))
    serial = workers == 0 and not scheduler
    if reuse and all(_reusable(*_range(scenario, p, lo, hi, fixed)[:2]) for p in placements):
        chunks = min(chunks, 2)      # each chunk linearizes its first two delays itself
    with make_executor(workers, scheduler) as ex:
        _scan_pass(ex, task, scenario, placements, scans, counts, fixed,
                   1 if serial else chunks, reuse)
        if every > 1:
            _scan_pass(ex, task, scenario, placements, scans,
                       [_bracket(scan) for scan in scans], fixed, 1 if serial else chunks,
                       reuse)
    return scans


def _bracket(scan: LinearScan) -> list[int]:
    """The sample counts strictly between the last converging delay before the first growing
    mode of a coarse scan and that delay (none if the first delay already grows)."""
    c = scan.critical
    if c is None:
        return []
    k = scan.delays.index(c)
    before = next((d for d, g in zip(scan.delays[k - 1::-1], scan.growing[k - 1::-1])
                   if g == 0), None) if k else None
    if before is None:
        return []
    return list(range(round(before / scan.dt) + 1, round(c / scan.dt)))


def _scan_pass(ex, task, scenario, placements, scans, counts, fixed, chunks,
               reuse: bool = True) -> None:
    """Linearize each scan's sample ``counts`` (cut into ``chunks`` runs) and merge them into
    the scans in order of delay."""
    calls = []
    for i, (placement, ns) in enumerate(zip(placements, counts)):
        k = max(1, min(chunks, len(ns)))
        edges = [round(j * len(ns) / k) for j in range(k + 1)]
        calls += [((i, j), (scenario, placement, ns[edges[j]], ns[edges[j + 1] - 1],
                            dict(fixed or {}), ns[edges[j]:edges[j + 1]], reuse))
                  for j in range(k) if edges[j + 1] > edges[j]]
    parts: dict = {}
    for tag, part in ex.run(task, calls, _lost_chunk):
        parts[tag] = part
    for (i, _), part in sorted(parts.items()):
        scan = scans[i]
        merged = dict(zip(scan.delays, scan.growing))
        merged.update(zip(part["delays"], part["growing"]))
        scan.delays, scan.growing = map(list, zip(*sorted(merged.items()))) if merged else \
            ([], [])
        scan.errors.update(part["errors"])
        scan.wall_time += part["wall_time"]
        for path, k in part.get("paths", {}).items():
            scan.paths[path] = scan.paths.get(path, 0) + k


def file_linear_scan(path, lo: float, hi: float, *, parameter: str = "T_d",
                     fixed: Mapping[str, Any] | None = None, backend: str = "inprocess",
                     fmu_dir=None) -> LinearScan:
    """Linearize a scenario file written out component by component at every whole number of
    its step ``h`` of the ``[parameters]`` entry ``parameter`` in ``[lo, hi]`` (the other
    entries and settings as in the file, or ``fixed``), in this process.

    Raises
    ------
    ValueError
        Before anything is linearized: the file has no such entry, ``fixed`` sets it, the range
        holds no whole step, or a component cannot save its state (StateError).
    """
    import time
    import warnings
    from pathlib import Path
    from ...errors import ConfigurationError, closest_hint
    from ...linearize import check_state_access
    from .stability import load_system_file, system_unstable_mode_count
    t0 = time.perf_counter()
    fixed = dict(fixed or {})
    if parameter in fixed:
        raise ValueError(f"{parameter} is what critical-delay searches: do not --set it")
    loaded = load_system_file(path, fixed, backend=backend, fmu_dir=fmu_dir)
    if loaded.system is None:
        raise ConfigurationError(f"{path}: no [components]: a file with [scenario] base is "
                                 f"scanned as its named scenario")
    if parameter not in loaded.parameters:
        raise ConfigurationError(
            f"{path}: critical-delay varies the [parameters] entry {parameter!r} "
            f"(--delay-parameter), which the file does not have"
            + closest_hint(parameter, list(loaded.parameters)))
    check_state_access(loaded.system.components.values())
    dt = float(loaded.system.step)
    n_lo, n_hi = sample_range(lo, hi, dt)
    scan = LinearScan(None, dt, name=Path(path).stem, parameter=parameter)
    for n in range(n_lo, n_hi + 1):
        value = clean(n * dt)
        scan.delays.append(value)
        try:
            with warnings.catch_warnings():       # hidden latencies: said by `run`, not 50 times
                warnings.simplefilter("ignore", UserWarning)
                system = load_system_file(path, {**fixed, parameter: value}, backend=backend,
                                          fmu_dir=fmu_dir).system
                scan.growing.append(system_unstable_mode_count(system))
        except (ParameterError, CosimError, LinearizationError, ValueError) as exc:
            scan.growing.append(None)
            scan.errors[value] = f"{type(exc).__name__}: {exc}"
    scan.wall_time = time.perf_counter() - t0
    return scan

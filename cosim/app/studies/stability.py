"""The linearized stability of a scenario (SPEC section 10): its rest state at the target (or at
the start), the spectral radius of one macro step about it, the growth rate and frequency of the
dominant mode.

The rest state at the target is found by Newton (`cosim.linearize`) from a guess built by the
same wiring: the scenario started at rest at the target's joint angles (`q0` = the inverse
kinematics of the target, or in contact of where law (3) would rest against the environment;
no step), whose consistent start puts every controller and delay line at that equilibrium. In
contact that guess is not at rest (the wall pushes): the scenario's own state after `SETTLE`
s is taken instead when it is at rest there. "At the start" is the scenario without its step,
whose start is a rest state. Either backend: the FMU and in-process state vectors have the same layout.

A scenario file (`file_linearization`) is either a named scenario with other parameters
(``[scenario] base``: as above) or a system written out component by component, any FMUs
among them: linearized about the rest state nearest its start (or its state after ``settle``
s), by `cosim.linearize.system_linearization` (components whose state cannot be read are
identified there; one that cannot save its state is refused).
"""

from __future__ import annotations

from collections.abc import Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np

from ....controllers.task import inverse_kinematics, target_pose
from ....plant.robot import robot_model
from ...linearize import (ExecutionMap, Linearization, carry_rest, count_unstable, jacobian,
                         line_blocks, linearization_of, linearize, rest_state, stretch_lines,
                         unstable_modes)
from ..system.contact import has_environment, rest_pose
from ..system.network import refuse_linearization
from ..system.scenarios import Scenario, build, find_scenario, resolve_parameters
from .grid import clean

__all__ = ["AT", "scenario_linearization", "start_check", "unstable_mode_count",
           "unstable_mode_blocks", "unstable_mode_count_path", "COUNT_PATHS", "SHORT_LINES",
           "load_system_file", "file_linearization", "system_unstable_mode_count"]

#: Where the linearization is taken: the rest state at the target, or at the start.
AT = ("target", "start")


def _guess_overrides(scenario: Scenario, overrides: Mapping[str, Any]) -> dict:
    """Overrides that start the scenario at rest at its target: q0 reaching the target."""
    p = resolve_parameters(scenario, overrides)
    arm = robot_model(p)
    r_d = target_pose(arm.forward_kinematics(p["q0"]), p["r_step"])
    return {**overrides, "q0": inverse_kinematics(arm, rest_pose(p, r_d), p["q0"]),
            "r_step": [0.0] * len(p["r_step"])}


def _map_overrides(scenario: Scenario, overrides: dict, at: str) -> dict:
    """The overrides of the map linearized ``at``: "start" is the scenario without its step."""
    if at not in AT:
        raise ValueError(f"at = {at!r}: expected one of {', '.join(AT)}")
    if at == "start":
        p = resolve_parameters(scenario, overrides)
        return {**overrides, "r_step": [0.0] * len(p["r_step"])}
    return overrides


def _guess_state(scenario: Scenario, overrides: dict, at: str, backend: str, fmu_dir):
    """The guess of the rest state of the map linearized ``at``: the consistent start of the
    scenario started at rest there."""
    guess_overrides = overrides if at == "start" else _guess_overrides(scenario, overrides)
    guess = ExecutionMap(build(scenario, guess_overrides, backend, fmu_dir).execution())
    try:
        return guess.state()
    finally:
        guess.finish()


#: In contact the guess is the scenario's own state after this long (s) when it is at rest
#: there: Newton from a guess that is not at rest fails on the wave loop's neutral mode.
SETTLE = 2.0

#: Where Newton from the guess fails (a wave loop whose rest is not at the target: the upper
#: body's channel bends under gravity, its rest sits 0.09 rad below the guess, and the wave
#: channel's neutral modes leave Newton's steps unbounded from that far), it starts again
#: from the scenario's own state after this long (s): near the rest, so that the steps along
#: the neutral directions stay small (measured on the upper body's wave loop at 6 ms: from
#: 4 s the rest is found in a few steps; from 2 s it is found too, moved far along a neutral
#: direction, an integral of the channel's waves).
RETRY_SETTLE = 4.0


def _settled_state(scenario: Scenario, overrides: dict, backend: str, fmu_dir, phi):
    """The state of the scenario's run after :data:`SETTLE` s if one macro step leaves it
    unchanged to 1e-9 (relative), else None."""
    ex = build(scenario, {**overrides, "stop": SETTLE + 1.0}, backend, fmu_dir).execution()
    ex.prepare()
    try:
        status = ex.advance(round(SETTLE / phi.step))
        x = np.array(ex.algorithm.state_vector(), dtype=float)
    finally:
        ex.finish()
    if status is not None or not np.all(np.isfinite(x)):
        return None
    residual = np.max(np.abs(phi.advance(x) - x))
    return x if residual <= 1e-9 * max(1.0, float(np.max(np.abs(x)))) else None


def _run_state(scenario: Scenario, overrides: dict, backend: str, fmu_dir, phi,
               seconds: float):
    """The state of the scenario's own run after ``seconds`` (None if the run stopped or is
    not finite there)."""
    ex = build(scenario, {**overrides, "stop": seconds + 1.0}, backend, fmu_dir).execution()
    ex.prepare()
    try:
        status = ex.advance(round(seconds / phi.step))
        x = np.array(ex.algorithm.state_vector(), dtype=float)
    finally:
        ex.finish()
    return x if status is None and np.all(np.isfinite(x)) else None


def _rest(phi, x0, retry) -> np.ndarray:
    """The rest state by Newton from ``x0``; if that fails, from ``retry()`` (the scenario's
    state after `RETRY_SETTLE` s) when it is a state."""
    from ...linearize import LinearizationError
    try:
        return rest_state(phi, x0)
    except LinearizationError:
        x1 = retry()
        if x1 is None:
            raise
        return rest_state(phi, x1)


@contextmanager
def _at_rest(scenario: Scenario | str, overrides, at: str, backend: str, fmu_dir, near=None):
    """``(map, guess of its rest state)`` for a linearization ``at``; the map's execution is
    finished on leaving. ``near`` = ``(rest state, layout)`` of a linearization of the same
    scenario with other delays: its rest state carried over is the guess (`carry_rest`: law
    (3)'s rest state does not depend on the delays, the wave loop's moves slightly), when the
    layouts allow. The map carries ``retry``: a callable giving the guess to start Newton
    again from where it fails from this one (`_rest`)."""
    scenario = find_scenario(scenario) if isinstance(scenario, str) else scenario
    overrides = _map_overrides(scenario, dict(overrides or {}), at)
    refuse_linearization(resolve_parameters(scenario, overrides))
    phi = ExecutionMap(build(scenario, overrides, backend, fmu_dir).execution())
    try:
        x0 = None if near is None else carry_rest(near[0], near[1], phi.layout)
        if x0 is None and at == "target" and has_environment(
                resolve_parameters(scenario, overrides)):
            x0 = _settled_state(scenario, overrides, backend, fmu_dir, phi)
        if x0 is None:
            x0 = _guess_state(scenario, overrides, at, backend, fmu_dir)
        phi.retry = lambda: _run_state(scenario, overrides, backend, fmu_dir, phi,
                                       RETRY_SETTLE)
        yield phi, x0
    finally:
        phi.finish()


def scenario_linearization(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
                           *, at: str = "target", backend: str = "inprocess",
                           fmu_dir=None, near=None) -> Linearization:
    """The linearization of ``scenario`` (with ``overrides``) about its rest state ``at``.

    ``near``: the rest of a scan's nearby delay as `unstable_mode_count` returns it. Where it
    carries the Jacobian of the wave loop's short system (`ShortRest`, the short path of
    `unstable_mode_count_path`), the rest state is found on the short system from there and
    ``A`` is its Jacobian with the lines stretched to the system's lengths
    (`cosim.linearize.stretch_lines`: the same entries as the system's own Jacobian at that
    rest state); else, and without ``near``, the system itself is linearized from its guess.

    Raises
    ------
    ValueError
        For ``at`` not in :data:`AT`.
    cosim.linearize.LinearizationError
        If no rest state is found (the message says the residual).
    """
    from ...linearize import LinearizationError
    scenario = find_scenario(scenario) if isinstance(scenario, str) else scenario
    if getattr(near, "short_jacobian", None) is not None:
        try:
            found = _short_count(scenario, overrides, at, backend, fmu_dir, near,
                                 spectrum=True)
        except LinearizationError:
            found = None
        if found is not None:
            return found
    with _at_rest(scenario, overrides, at, backend, fmu_dir) as (phi, x0):
        return linearize(phi, _rest(phi, x0, phi.retry))


def unstable_mode_count(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
                        *, at: str = "target", backend: str = "inprocess", fmu_dir=None,
                        near=None) -> tuple[int, tuple]:
    """How many modes of the linearized scenario grow (`cosim.linearize.unstable_modes`):
    0 where it converges. Cheaper than the spectrum for long delays.

    Returns the count and ``(rest state, layout)``, which a scan passes on as ``near`` to the
    next delay (Newton then starts at it, see `_at_rest`).
    """
    count, rest, _ = unstable_mode_count_path(scenario, overrides, at=at, backend=backend,
                                              fmu_dir=fmu_dir, near=near)
    return count, rest


#: The short path's delayed lines (`unstable_mode_count_path`): this many samples of delay (the
#: wave loop's lines are then 4 and 3 entries long: their read entries, the two oldest, apart
#: from the newest, which a step pushes).
SHORT_LINES = 3

#: A macro step of the full system from the short system's rest state (carried) must move it
#: by at most this (relative) for the short path's count to stand.
SHORT_RTOL = 1e-9

#: How `unstable_mode_count_path` linearized: the system itself ("per delay"), or the same
#: components with short delayed lines, counted with the system's lengths ("short lines").
COUNT_PATHS = ("per delay", "short lines")


def unstable_mode_count_path(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
                             *, at: str = "target", backend: str = "inprocess", fmu_dir=None,
                             near=None, short: bool = True) -> tuple[int, tuple, str]:
    """`unstable_mode_count` and the path it took (`COUNT_PATHS`).

    The wave loop (``short``, a delay of more than `SHORT_LINES` samples, no environment):
    a delay line only shifts, so the components' blocks of ``A`` (their Jacobian with respect
    to their own states and the lines' read entries, and the lines' push rows) do not depend
    on how long the lines are, and at rest a line holds one constant. So the system is built
    a second time with its components as at ``T_d`` (``K_c`` of ``T_d``) and the ``T_d``
    lines `SHORT_LINES` samples long; its rest state (Newton) and Jacobian cost macro steps of
    that small system, and the modes are counted from its blocks with the system's own line
    lengths (`cosim.linearize.count_unstable`). With ``near`` from the short path (a
    `ShortRest`), the rest state is found by chord steps with that delay's Jacobian of the
    short system (`_chord_rest`), Newton proper only where they do not get there. The rest
    state carried to the system must be at rest there (one macro step, `SHORT_RTOL`) and the
    layouts must differ only in the ``T_d`` lines' lengths; else the system is linearized
    itself ("per delay", as ``short=False`` always does)."""
    from ...linearize import LinearizationError
    scenario = find_scenario(scenario) if isinstance(scenario, str) else scenario
    if short:
        try:
            found = _short_count(scenario, overrides, at, backend, fmu_dir, near)
        except LinearizationError:
            found = None
        if found is not None:
            return (*found, "short lines")
    with _at_rest(scenario, overrides, at, backend, fmu_dir, near) as (phi, x0):
        x = _rest(phi, x0, phi.retry)
        return unstable_modes(jacobian(phi, x), phi.layout), (x, list(phi.layout)), "per delay"


class ShortRest(tuple):
    """``(rest state, layout)`` as `unstable_mode_count` returns it, which the short path
    (`unstable_mode_count_path`) also gives the Jacobian of its short system at that rest
    (``short_jacobian``, laid out as ``short_layout``): the next delay's Newton iterates with
    it (`_chord_rest`) instead of differencing a Jacobian each iteration."""

    def __new__(cls, x, layout, jacobian=None, short_layout=None):
        out = super().__new__(cls, (x, layout))
        out.short_jacobian, out.short_layout = jacobian, short_layout
        return out

    def __reduce__(self):
        return (ShortRest, (self[0], self[1], self.short_jacobian, self.short_layout))


#: The chord iterations (`_chord_rest`) allowed before Newton proper takes over.
CHORD_ITER = 12

#: The chord method's stop (`_chord_rest`): ``max|Phi(x) - x| <= CHORD_TOL max(1, max|x|)``.
#: Looser than Newton's 1e-11: the wave loop's neutral modes make ``J - I`` nearly singular,
#: so steps with another delay's Jacobian stall at about 1e-10 along them; the rest so found
#: is then checked on the system itself to `SHORT_RTOL`, the same bound.
CHORD_TOL = 1e-9


def _chord_rest(phi, x0, J_near):
    """``(x, converged)``: the rest state by the chord method, Newton's steps with one
    Jacobian ``J_near`` (the short system's at a nearby delay's rest), its LU factored once,
    until ``max|Phi(x) - x| <= CHORD_TOL max(1, max|x|)``; else the iterate of smallest
    residual, not converged (Newton proper goes on from there), or ``(x0, False)``."""
    from scipy import sparse
    from scipy.sparse.linalg import splu
    x = np.asarray(x0, dtype=float).copy()
    n = len(x)
    if J_near.shape != (n, n):
        return x, False
    try:
        lu = splu((J_near - sparse.identity(n, format="csr")).tocsc())
    except RuntimeError:          # singular
        return x, False
    best, best_residual = x, np.inf
    for _ in range(CHORD_ITER):
        r = phi.advance(x) - x
        residual = float(np.max(np.abs(r), initial=0.0))
        if not np.isfinite(residual):
            break
        if residual <= CHORD_TOL * max(1.0, float(np.max(np.abs(x), initial=0.0))):
            return x, True
        if residual < best_residual:
            best, best_residual = x, residual
        elif residual > 10 * best_residual:
            break
        step = lu.solve(r)
        if not np.all(np.isfinite(step)):
            break
        x = x - step
    return best, False


def _short_count(scenario: Scenario, overrides, at, backend, fmu_dir, near,
                 spectrum: bool = False):
    """``(count, (rest state, layout))`` by the short path of `unstable_mode_count_path`, or
    None where it does not apply or its checks fail; ``spectrum``: the `Linearization` of the
    system instead (its ``A`` the short system's with the lines stretched,
    `cosim.linearize.stretch_lines`)."""
    from ...connection import Connection
    overrides = _map_overrides(scenario, dict(overrides or {}), at)
    p = resolve_parameters(scenario, overrides)
    refuse_linearization(p)
    if scenario.kind != "wave" or has_environment(p):
        return None
    dt, T_d = float(p["dt"]), float(p["T_d"])
    n = round(T_d / dt)
    if n <= SHORT_LINES or T_d <= 0:
        return None
    short_built = build(scenario, overrides, backend, fmu_dir)
    delay = clean(SHORT_LINES * dt)
    conns = short_built.system.connections
    if not any(c.delay == T_d for c in conns):
        return None
    short_built.system.connections = [Connection(c.source, c.target, delay)
                                      if c.delay == T_d else c for c in conns]
    phi_s = ExecutionMap(short_built.execution())
    phi = ExecutionMap(build(scenario, overrides, backend, fmu_dir).execution())
    try:
        # the layouts: the same segments, the T_d lines longer by n - SHORT_LINES each
        if len(phi.layout) != len(phi_s.layout):
            return None
        growth = []
        for a, b in zip(phi_s.layout, phi.layout):
            if (a.owner, a.name, a.shift) != (b.owner, b.name, b.shift):
                return None
            if a.shift:
                growth.append(b.length - a.length)
            elif a.length != b.length:
                return None
        if any(g not in (0, n - SHORT_LINES) for g in growth):
            return None
        x0 = None if near is None else carry_rest(near[0], near[1], phi_s.layout)
        if x0 is None:
            guess = _guess_state(scenario, overrides, at, backend, fmu_dir)
            x0 = carry_rest(guess, phi.layout, phi_s.layout)
        if x0 is None:
            return None

        def retry():
            x1 = _run_state(scenario, overrides, backend, fmu_dir, phi, RETRY_SETTLE)
            return None if x1 is None else carry_rest(x1, phi.layout, phi_s.layout)

        J_near = getattr(near, "short_jacobian", None)
        if J_near is None or getattr(near, "short_layout", None) != list(phi_s.layout):
            J_near = jacobian(phi_s, x0)       # no nearby delay's: the guess's own
        x1, done = _chord_rest(phi_s, x0, J_near)
        x_s = x1 if done else _rest(phi_s, x1, retry)
        x = carry_rest(x_s, phi_s.layout, phi.layout)
        if x is None:
            return None
        moved = float(np.max(np.abs(phi.advance(x) - x), initial=0.0))
        if not moved <= SHORT_RTOL * max(1.0, float(np.max(np.abs(x), initial=0.0))):
            return None
        J = jacobian(phi_s, x_s)
        if spectrum:
            return linearization_of(stretch_lines(J, phi_s.layout, phi.layout), x, phi.step)
        blocks = line_blocks(J, phi_s.layout)
        sizes = [seg.length for seg in phi.layout if seg.shift]
        return count_unstable(blocks, sizes), ShortRest(x, list(phi.layout), J,
                                                         list(phi_s.layout))
    finally:
        phi_s.finish()
        phi.finish()


def unstable_mode_blocks(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
                         *, at: str = "target", backend: str = "inprocess", fmu_dir=None,
                         near=None) -> tuple[int, tuple, Any]:
    """`unstable_mode_count`, and the blocks of ``A`` it counted from
    (`cosim.linearize.line_blocks`): ``(count, (rest state, layout), blocks)``, the count the
    same number. With the blocks, `cosim.linearize.count_unstable` counts the modes of the
    same components with other delay-line lengths (a scan over the delay of law (3))."""
    with _at_rest(scenario, overrides, at, backend, fmu_dir, near) as (phi, x0):
        x = _rest(phi, x0, phi.retry)
        blocks = line_blocks(jacobian(phi, x), phi.layout)
        return count_unstable(blocks), (x, list(phi.layout)), blocks


def start_check(scenario: Scenario | str, parameters: Mapping[str, Any], *, limit: int) -> dict:
    """The linearization about the start (the scenario without its step), in process, for the
    warning ``run`` gives at set-up: ``checked`` True with ``verdict`` ("converges" or
    "diverges"), ``growth_rate`` (1/s), ``frequency`` (Hz) and ``state_size``; or ``checked``
    False with ``skipped`` saying why (a state longer than ``limit``, or no rest state)."""
    from ...errors import CosimError
    from ...linearize import LinearizationError
    scenario = find_scenario(scenario) if isinstance(scenario, str) else scenario
    try:
        with _at_rest(scenario, parameters, "start", "inprocess", None) as (phi, x0):
            size = len(x0)
            if size > limit:
                return {"checked": False, "state_size": size,
                        "skipped": f"state of {size} entries > {limit} (long delays)"}
            lin = linearize(phi, x0)
    except (LinearizationError, CosimError) as exc:     # the run itself will say more
        return {"checked": False, "skipped": f"{type(exc).__name__}: {exc}"}
    return {"checked": True, "state_size": size, "verdict": lin.verdict,
            "growth_rate": lin.growth_rate, "frequency": lin.frequency, "rho": lin.rho_modes}


# -- scenario files ----------------------------------------------------------------------------

def load_system_file(path, overrides: Mapping[str, Any] | None = None, *,
                     backend: str = "inprocess", fmu_dir=None):
    """The `cosim.scenario_file.LoadedFile` of a TOML scenario file, its wavecosim component
    types (``type = "plant"``...) as FMUs (``backend="fmu"``) or in-process blocks, as ``run``
    loads it; ``overrides`` replace its settings and ``[parameters]`` entries."""
    from ...scenario_file import load_scenario_file
    from ..system.scenarios import fmu_component_types, inprocess_component_types
    types = fmu_component_types(fmu_dir) if backend == "fmu" else inprocess_component_types()
    return load_scenario_file(path, types=types, overrides=dict(overrides or {}))


def _base_of(path, loaded) -> str:
    """The ``[scenario] base`` of a file without components (ConfigurationError if none)."""
    from ...errors import ConfigurationError
    base = loaded.scenario.get("base")
    if not base:
        raise ConfigurationError(
            f"{path}: give either [scenario] base = \"<scenario name>\" with [parameters], or "
            f"a full system ([system], [components], [[connections]])")
    return base


def file_linearization(path, overrides: Mapping[str, Any] | None = None, *,
                       at: str | None = None, settle: float = 0.0, backend: str = "inprocess",
                       fmu_dir=None) -> Linearization:
    """The linearization of a TOML scenario file.

    With ``[scenario] base`` it is that named scenario with the file's parameters (and
    ``overrides``), linearized ``at`` its target (default) or start: `scenario_linearization`.
    A system written out component by component (any FMI 2.0 or 3.0 co-simulation FMUs among
    its components) is linearized about the rest state nearest its start, or nearest its state
    after ``settle`` s of its own run (`cosim.linearize.system_linearization`): components
    whose state can be saved but not read (a serialized FMU state that is not JSON) are
    identified (`Linearization.identified` says how).

    Raises
    ------
    cosim.errors.StateError
        A component that cannot save and restore its state (named, with its FMU file and the
        flag of its model description).
    cosim.errors.ConfigurationError
        ``at="target"`` or ``settle`` where they do not apply.
    cosim.linearize.LinearizationError
        No rest state found (the message says why).
    """
    from ...errors import ConfigurationError
    from ...linearize import system_linearization
    loaded = load_system_file(path, overrides, backend=backend, fmu_dir=fmu_dir)
    if loaded.system is None:
        base = _base_of(path, loaded)
        if "joint_controller" in loaded.scenario:
            return _joint_controller_linearization(path, loaded, base, overrides, at, settle,
                                                   backend, fmu_dir)
        if settle:
            raise ConfigurationError(f"{path}: --settle applies to a system written out "
                                     f"component by component; the named scenario {base!r} "
                                     f"finds its rest state itself (--at target or start)")
        return scenario_linearization(base, {**loaded.parameters, **dict(overrides or {})},
                                      at=at or AT[0], backend=backend, fmu_dir=fmu_dir)
    if at not in (None, "start"):
        raise ConfigurationError(f"{path}: --at {at}: a system written out component by "
                                 f"component is linearized about the rest state nearest its "
                                 f"start (--at start, or after --settle SECONDS); --at target "
                                 f"is for a named scenario")
    return system_linearization(loaded.system, settle=settle)


def _joint_controller_linearization(path, loaded, base, overrides, at, settle, backend,
                                    fmu_dir) -> Linearization:
    """A named scenario with a joint controller of the user's own in C#2's place
    (`cosim.app.system.joint_controller`): its system linearized about the rest state it
    reaches at the target, after ``settle`` s of its own run (default: its stop time), the
    controller identified when its state cannot be read."""
    from ...errors import ConfigurationError
    from ...linearize import system_linearization
    from ..system.joint_controller import JointController
    if at not in (None, "target"):
        raise ConfigurationError(f"{path}: --at {at}: a scenario with a joint controller of "
                                 f"your own is linearized at the rest state its run reaches "
                                 f"(--settle SECONDS, default its stop time)")
    user = JointController.of_file(path, loaded)
    parameters = {**loaded.parameters, **dict(overrides or {})}
    built = build(base, parameters, backend, fmu_dir, joint_controller=user)
    return system_linearization(built.system, settle=settle or float(built.parameters["stop"]))


def system_unstable_mode_count(system) -> int:
    """How many modes of a `System` linearized about the rest state nearest its start grow
    (`cosim.linearize.unstable_modes`; identified components as in `file_linearization`)."""
    from ...execution import Execution
    from ...linearize import execution_map
    phi, x0 = execution_map(Execution(system, loop="python"))
    try:
        x = rest_state(phi, x0)
        return unstable_modes(jacobian(phi, x), phi.layout)
    finally:
        phi.finish()

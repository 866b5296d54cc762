"""Property-based tests of the central promise (SPEC sections 1, 7 and 10): the wave-variable
loop is passive for any constant delay and wave impedance, so the channel energy E never goes
negative; and wherever the linearization of the sampled loop about the target converges, the
designs of Sections V and VI converge (the verdict, not only "no limit tripped"). Where it does
not (sampled-data limits: see docs/reliability.md), only passivity is promised and the draw is
counted. Law (3) "law on C#1" goes unstable with delay (reported here, not asserted). Also:
every out-of-range parameter is refused by name.

Ranges drawn (each documented in docs/reliability.md with the runs behind it):

* delay ``T_d = N dt``, N = 1 .. 100 samples (0.1 .. 10 ms; the paper uses 6 ms);
* wave impedance ``b`` 0.5 .. 200 Nms/rad, log-uniform (the paper uses 10);
* C#2 stiffness ``K`` 1e2 .. 1e8 Nm/rad (the declared maximum), log-uniform;
* C#2 damping ``B >= K dt``, twice ``K dt / 2``: the controllers are sampled (0.1 ms, torque
  held over the sample). A spring sampled that way injects about ``K dt / 2`` of negative damping (the
  sampled-data passivity condition of haptics), so the continuous-time passivity argument only
  carries over when C#2's own damping covers it. Below that bound the loop does diverge for small
  ``b`` (``test_channel_stays_passive_below_the_sampling_limit`` runs there and checks that the
  channel itself still never goes negative). At exactly ``B = K dt / 2`` the net damping is
  zero and the loop is marginal: it diverged at K = 1e8 (see the doc), hence the factor 2.
  ``B`` is drawn as ``K dt / 2`` times 2 .. 2e4, log-uniform, capped at the declared 1e6;
* virtual inertia ``M_v >= 0.1 kg m^2 + 4 b dt`` (Section V) up to the declared 1e4 kg m^2:
  ``q_v`` is integrated explicitly and the wave port adds the damping ``b`` to it, so a small
  ``M_v`` is a sampling limit of the same kind (it diverged at 0.0316 kg m^2 with 1 kg links,
  ever more slowly as dt shrinks; 0.1 is the paper's value);
* link masses 0.1 .. 3 kg each, log-uniform (defaults 0.3, 0.3, 0.15; "heavy" preset 2, 2, 1):
  C#1's fixed Cartesian gains ``Kd``, ``Dd`` sampled at 0.1 ms make even law (3) without any
  delay diverge once the links weigh about a quarter of the defaults, which says nothing about
  the wave channel;
* target step ``|x|, |y| <= 0.1 m`` (so the position step is at most 0.141 m) and
  ``|phi| <= 0.3 rad`` from ``q0``: the wrist target then stays 0.48 .. 0.93 m from the base, inside
  the 0 .. 1 m the first two links reach.

Parameter sets whose effective stiffness ``K_c = (T_d/b + 1/K)^-1`` does not exceed the gravity
Hessian bound are refused at set-up (Remark 1); such draws are discarded with ``assume`` after
checking that the refusal is exactly that one, and counted as a hypothesis event.

The Section V soak's old counterexample (``T_d = 0.1 ms, b = 100, K = 1e6, B = 5e4,
m = (1, 1, 1), M_v = 1``) is a linearized instability (a too large ``B`` for that ``M_v`` at a
stiff one-sample wave coupling), now tested as such.

Run ``pytest tests/core/test_passivity_properties.py --hypothesis-show-statistics`` to see the
events (refusals, the outcome of law (3) per example); ``pytest -m soak`` runs the long versions.
"""

import math
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, example, given, note, settings
from hypothesis import strategies as st

from wavecosim.controllers import QbarConvergenceError, effective_stiffness
from wavecosim.controllers.task import target_pose
from wavecosim.cosim.app.system.scenarios import (SCENARIO_PARAMETERS, build, find_scenario,
                                           resolve_parameters, run_scenario)
from wavecosim.cosim.app.studies.stability import scenario_linearization
from wavecosim.cosim.linearize import LinearizationError
from wavecosim.plant import ARM_PARAMETERS, ParameterError, PlanarArm

DT = 1e-4                       # s, the sample period of every controller (default, not drawn)
STOP = 2.0                      # s, the "never diverge" horizon of the CI and soak properties
STOP_BELOW_LIMIT = 0.5          # s, enough for the sampled-data divergence (it grows in ms)
Q0 = tuple(ARM_PARAMETERS["q0"].default)
#: 1/s: an envelope whose rate is within this of zero is "sustained" to the run's verdict
SUSTAINED_RATE = SCENARIO_PARAMETERS["verdict_sustained_rate"].default
#: s, the final window the verdict judges (default 0.2 s): the last half of the 2 s runs, so
#: that the envelope of a slow mode (periods up to about 1 s are drawn) is fitted over a period
VERDICT_WINDOW = 1.0
#: the linear decay rate (1/s) the verdict resolves within the 2 s runs: four times its sustained
#: band (the soak found a non-oscillating mode decaying at 1.25 1/s whose run, started without a
#: step, the last second's fit called sustained, +0.13 1/s)
RESOLVED_RATE = 4.0 * SUSTAINED_RATE
L = tuple(ARM_PARAMETERS["l"].default)

#: Tolerance on E >= 0. E is a running sum E0 + sum dt (P_in - P_out) over up to 20000 samples;
#: each term is bounded by the energy in the lines (a sample's wave energy dt |u|^2 / 2 is part
#: of it), so rounding stays below ~ n eps max E = 20000 * 2.2e-16 = 4.4e-12 max E. We allow
#: 1e-9 times the largest E seen so far, plus 1e-12 J: more than 200 times that bound, and still
#: 100 times below the smallest true minimum seen in any run (~ 2e-7 J, at b = 200 and N = 1).
E_REL_TOL = 1e-9
E_ABS_TOL = 1e-12           # J

CI = settings(max_examples=20, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])
CI_SHORT = settings(CI, max_examples=15)
CI_PARAMETERS = settings(CI, max_examples=150)
#: selected with ``pytest -m soak`` only; draws anew at every run (a soak explores: a failure
#: prints the seed that reproduces it), where the CI properties draw the same examples each time
SOAK = settings(CI, max_examples=300, derandomize=False, print_blob=True)

SECTION_V, SECTION_VI, LAW_3 = "wave-virtual-inertia-0.1", "wave-no-virtual-inertia", "reference-law-on-c1"


# -- strategies -----------------------------------------------------------------------------

def log_uniform(lo, hi):
    """Floats spread evenly in log10 between lo and hi (both included)."""
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: min(max(10.0 ** e, lo), hi))


def sampling_damping_bound(K):
    """``K dt / 2`` [Nms/rad]: the negative damping a spring sampled with a zero-order hold adds."""
    return K * DT / 2.0


def virtual_inertia_bound(b):
    """Smallest ``M_v`` drawn [kg m^2]: ``0.1 + 4 b dt`` (sampling limit of q_v, see the doc)."""
    return 0.1 + 4.0 * b * DT


def wrist_distance(r_step):
    """Distance from the base to the wrist (end of link 2) at the target ``f(q0) + r_step``."""
    x, y, phi = target_pose(PlanarArm().forward_kinematics(Q0), r_step)
    return math.hypot(x - L[2] * math.cos(phi), y - L[2] * math.sin(phi))


@st.composite
def wave_cases(draw, design="VI", below_sampling_limit=False):
    """One draw of delay, impedance, C#2 gains, masses and target step (and M_v for "V")."""
    n = draw(st.integers(1, 100))
    b = draw(log_uniform(0.5, 200.0))
    K = draw(log_uniform(1e2, 1e8))
    if below_sampling_limit:
        B = draw(st.floats(0.0, sampling_damping_bound(K), exclude_max=True))
    else:
        B = min(draw(log_uniform(2.0, 2e4)) * sampling_damping_bound(K), 1e6)
    m = tuple(draw(log_uniform(0.1, 3.0)) for _ in range(3))
    r_step = (draw(st.floats(-0.1, 0.1)), draw(st.floats(-0.1, 0.1)), draw(st.floats(-0.3, 0.3)))
    case = {"T_d": n / 10000, "b": b, "K": K, "B": B, "m": m, "r_step": r_step}
    if design == "V":
        case["M_v"] = draw(log_uniform(virtual_inertia_bound(b), 1e4))
    return case


# -- helpers --------------------------------------------------------------------------------

def describe(case):
    return ", ".join(f"{k}={v!r}" for k, v in case.items())


def run_wave(scenario, case, stop):
    """Run a wave scenario in-process; discard (assume) draws refused by Remark 1, after
    checking that the refusal is exactly that one and that nothing else is refused."""
    Kc = effective_stiffness(case["T_d"], case["b"], case["K"])
    bound = PlanarArm(L, case["m"]).gravity_hessian_bound((0,))   # C#2 drives the base joint
    try:
        built = build(scenario, {**case, "stop": stop, "verdict_window": VERDICT_WINDOW},
                      "inprocess")
        res = built.execution().run()
        res.verdict = built.metrics(res)
    except QbarConvergenceError as exc:
        assert Kc <= bound and "Remark 1" in str(exc), (
            f"refused although K_c = {Kc:.6g} > gravity Hessian bound {bound:.6g}: {exc}")
        event("refused at set-up: K_c <= gravity Hessian bound (Remark 1)")
        assume(False)
    assert Kc > bound, f"K_c = {Kc:.6g} <= bound {bound:.6g} should have been refused (Remark 1)"
    note(f"{scenario}: {res.status} at t = {res.t_end:.4f} s {res.message}")
    return res


def energy_violation(E):
    """Largest amount by which E[k] falls below -(1e-12 J + 1e-9 max_{j<=k} E[j]), over the
    finite samples (a diverged run may end in inf/NaN); 0 when E never does; inf when not even
    the first sample is finite (E starts as the finite energy E0 of the lines' initial waves,
    so there is nothing to judge passivity on: a failure, not a pass)."""
    E = np.asarray(E, dtype=float)
    finite = np.isfinite(E)
    if not len(E) or not finite[0]:
        return math.inf
    # a run stops at its first non-finite value, so the finite samples are a prefix
    E = E[: int(np.argmin(finite)) if not finite.all() else len(E)]
    floor = -(E_ABS_TOL + E_REL_TOL * np.maximum.accumulate(np.abs(E)))
    return float(max(0.0, np.max(floor - E)))


def assert_channel_passive(res, case):
    E = res.column("E_channel")
    assert len(E) > 0, f"no sample recorded ({res.status}: {res.message})"
    assert "passivity violated" not in res.message, f"{describe(case)}: {res.message}"
    excess = energy_violation(E)
    k = int(np.argmin(E))
    assert excess == 0.0, (
        f"channel energy went negative beyond rounding: min E = {E[k]:.6g} J at t = "
        f"{res.column('time')[k]:.4f} s (by {excess:.3g} J) for {describe(case)}")


def assert_never_diverges(res, case, stop):
    assert res.status == "complete", (
        f"expected a complete {stop:g} s run, got {res.status} at t = {res.t_end:.4f} s: "
        f"{res.message} for {describe(case)}")
    assert np.all(np.isfinite(res.column("E_channel")))


def linearized(scenario, case):
    """The linearization about the draw's rest state at its target (SPEC 10); None when
    Newton does not find that rest state from the target's rest pose (seen for a very soft
    C#2, K = 100, with a large step: the sag puts the rest far from the guess)."""
    try:
        return scenario_linearization(scenario, {**case, "stop": STOP})
    except LinearizationError as exc:
        note(f"no linearization: {exc}")
        return None


def assert_converges_where_linearly_stable(scenario, res, case):
    """Where the linearization about the target converges with a decay the run's verdict can
    resolve (growth rate below -RESOLVED_RATE = -2 1/s, four times the verdict's sustained band),
    the run must converge: verdict "converged" (at rest over the last second), or not yet at
    rest with a decaying error envelope; a run that is neither at 2 s (a large nonlinear
    transient still far from the rest state the linearization describes) is run on for 12 time
    constants of the linear mode (at most 10 s) and judged there. Where it decays more slowly,
    the 2 s run cannot tell the decay from a sustained oscillation (a fit of an envelope
    decaying at 0.6 1/s with a 1 s period gave -0.40 1/s; one of -0.008 1/s was even fitted as
    growing): the run must
    complete (no limit tripped, nothing non-finite), as everywhere the linearization
    converges. Where it does not, or no rest state is found, only passivity is promised.
    Every draw is counted (event)."""
    lin = linearized(scenario, case)
    v = res.verdict
    trend = (v["evidence"] or {}).get("trend")
    run = f"run {v['verdict']} {trend or ''}".rstrip()
    if lin is None:
        event(f"{scenario}: no rest state found for the linearization, {run}")
        return
    note(f"linearized: {lin.verdict}, growth rate {lin.growth_rate:.4g} 1/s at "
         f"{lin.frequency:.4g} Hz; {run}")
    if lin.verdict == "diverges":
        event(f"{scenario}: linearized unstable, {run}")
        return
    assert_never_diverges(res, case, STOP)
    if lin.growth_rate >= -RESOLVED_RATE:
        # too slow for 2 s: a window of 1 s sees a fraction of a slow swing, which its fit
        # may even call growing (M_v = 1000: -0.008 1/s linearized, +0.53 1/s fitted)
        event(f"{scenario}: linearized stable but slower than {RESOLVED_RATE:g} 1/s, {run}")
        return
    if not converging(v):
        # a large transient (a soft C#2, a big step, heavy links) may still be far from the
        # rest state at 2 s, where the linearization says nothing: judge the run once it has
        # had time to reach its neighbourhood, 12 time constants of the slowest linear mode
        # (10 s at most: the resolved rates are faster than 2 1/s)
        stop = min(STOP + 12.0 / -lin.growth_rate, 10.0)
        v = run_wave(scenario, case, stop).verdict
        trend = (v["evidence"] or {}).get("trend")
        run = f"run {v['verdict']} {trend or ''}".rstrip()
        event(f"{scenario}: linearized stable, not converging at {STOP:g} s, "
              f"{run} at {stop:.3g} s")
    else:
        event(f"{scenario}: linearized stable, {run}")
    assert converging(v), (
        f"linearized stable (growth rate {lin.growth_rate:.4g} 1/s) but the run is "
        f"{v['verdict']} ({trend}, evidence {v['evidence']}) for {describe(case)}")


def converging(verdict):
    """Converged, or not yet at rest with a decaying error (the verdict's trend)."""
    return verdict["verdict"] == "converged" or (
        verdict["verdict"] == "not-converged" and verdict["evidence"]["trend"] == "decaying")


def run_law3(case, stop):
    """Law (3) with C#1 evaluating it (Fig. 8 placement), same delay, masses and step."""
    law = run_scenario(LAW_3, {"T_d": case["T_d"], "m": case["m"], "r_step": case["r_step"],
                               "stop": stop}, backend="inprocess")
    assert law.status in ("complete", "unstable"), (
        f"law (3) on C#1 neither completed nor diverged cleanly: {law.status}: {law.message} "
        f"for T_d={case['T_d']!r}, m={case['m']!r}, r_step={case['r_step']!r}")
    return law


# -- the promise: Section VI (and law (3) on the same draws) --------------------------------

def check_section_vi(case):
    assert 0.3 < wrist_distance(case["r_step"]) < 0.97, "target out of the drawn reach"
    res = run_wave(SECTION_VI, case, STOP)
    assert_channel_passive(res, case)
    assert_converges_where_linearly_stable(SECTION_VI, res, case)
    law = run_law3(case, STOP)
    event(f"law (3) on C#1 over {STOP:g} s: {law.status}")
    note(f"law (3) on C#1: {law.status} at t = {law.t_end:.4f} s {law.message}")


@CI
@given(wave_cases("VI"))
def test_section_vi_is_passive_and_never_diverges(case):
    """Section VI: for random delay (1..100 samples), b, K, B >= K dt, masses and target step,
    the channel energy never goes below -(1e-12 J + 1e-9 max E) (rounding of a 20000-term sum
    of terms bounded by E, with a factor > 200 of margin); where the linearization about the
    target converges, the 2 s run completes and converges (or decays; see
    assert_converges_where_linearly_stable). For the same draw, law (3) on C#1 must complete
    or diverge cleanly (status never "failed"); whether it diverged is reported as an event."""
    check_section_vi(case)


@pytest.mark.soak
@SOAK
@given(wave_cases("VI"))
def test_section_vi_is_passive_and_never_diverges_soak(case):
    """The Section VI property over 300 draws (same ranges, tolerances and law (3) report)."""
    check_section_vi(case)


# -- the promise: Section V with a random virtual inertia -----------------------------------

def check_section_v(case):
    res = run_wave(SECTION_V, case, STOP)
    assert_channel_passive(res, case)
    assert_converges_where_linearly_stable(SECTION_V, res, case)


#: The Section V soak's draw of 2026-12-19: a soft C#2 (K = 100) and heavy links with a large
#: step. Linearized rate -2.89 1/s with no oscillation; at 2 s the error still creeps (its
#: speed falling at -2.9 1/s), once called "sustained" by a spurious slow root (-0.21 1/s).
SOFT_C2_LARGE_STEP = {"T_d": 0.0001, "b": 1.0, "K": 100.0, "B": 32.05507818140559,
                      "m": (1.0, 2.7892634001331365, 0.1835194319854191),
                      "r_step": (-0.09548864191815634, -0.086401909198162, 0.25), "M_v": 1.0}


@CI_SHORT
@given(wave_cases("V"))
@example(SOFT_C2_LARGE_STEP)
def test_section_v_is_passive_and_never_diverges(case):
    """Section V with M_v from 0.1 + 4 b dt to 1e4 kg m^2 (log-uniform), other ranges as for
    Section VI: E never below -(1e-12 J + 1e-9 max E); where the linearization about the
    target converges, the 2 s run completes and converges (or decays)."""
    check_section_v(case)


@pytest.mark.soak
@SOAK
@given(wave_cases("V"))
@example(SOFT_C2_LARGE_STEP)
def test_section_v_is_passive_and_never_diverges_soak(case):
    """The Section V property over 300 draws."""
    check_section_v(case)


def test_section_v_one_sample_delay_large_damping_limit_is_the_linearized_one():
    """The counterexample the Section V soak found, now derived: T_d = 0.1 ms, b = 100,
    K = 1e6, m = (1, 1, 1), M_v = 1, no step. The linearization has a growing mode for a large
    C#2 damping (B = 5e4: 100..200 1/s) and none for B = 5000 (the limit lies between, at
    about 6200 Nms/rad, see docs/reliability.md); the runs agree: B = 5e4 trips the divergence
    limit within 0.5 s, B = 5000 converges over 2 s. The channel stays passive in both."""
    values = {"T_d": 0.0001, "b": 100.0, "K": 1e6, "m": [1.0, 1.0, 1.0], "M_v": 1.0,
              "r_step": [0.0, 0.0, 0.0]}
    large = scenario_linearization(SECTION_V, {**values, "B": 5e4}, at="start")
    small = scenario_linearization(SECTION_V, {**values, "B": 5000.0}, at="start")
    assert large.verdict == "diverges" and 100.0 < large.growth_rate < 200.0
    assert small.verdict == "converges" and small.growth_rate < -RESOLVED_RATE
    res = run_scenario(SECTION_V, {**values, "B": 5e4, "stop": 0.5}, backend="inprocess")
    assert res.status == "unstable" and res.column("E_channel").min() >= 0.0
    built = build(SECTION_V, {**values, "B": 5000.0, "stop": 2.0}, "inprocess")
    res = built.execution().run()
    assert built.metrics(res)["verdict"] == "converged"
    assert res.column("E_channel").min() >= 0.0


# -- the channel alone, beyond the sampled-data limit ---------------------------------------

def check_below_limit(design, case):
    res = run_wave(design, case, STOP_BELOW_LIMIT)
    assert_channel_passive(res, case)
    # the loop itself may diverge here (that is the documented limit); record how it ended
    event(f"B < K dt/2, {design}: {res.status}")
    if res.status == "failed":
        event("diverged but ended 'failed' (non-finite input) instead of 'unstable'")


@CI_SHORT
@given(st.sampled_from([SECTION_VI, SECTION_V]).flatmap(
    lambda d: st.tuples(st.just(d), wave_cases("V" if d == SECTION_V else "VI",
                                               below_sampling_limit=True))))
def test_channel_stays_passive_below_the_sampling_limit(design_case):
    """With C#2's damping below K dt/2 (including B = 0), where the sampled loop can diverge,
    the wave channel itself is still passive: its energy (exactly the energy of the waves in
    the two delay lines, in discrete time too) never goes below -(1e-12 J + 1e-9 x the largest
    E so far), over 0.5 s or until the run stops. Only the finite prefix is checked."""
    check_below_limit(*design_case)


@pytest.mark.soak
@SOAK
@given(st.sampled_from([SECTION_VI, SECTION_V]).flatmap(
    lambda d: st.tuples(st.just(d), wave_cases("V" if d == SECTION_V else "VI",
                                               below_sampling_limit=True))))
def test_channel_stays_passive_below_the_sampling_limit_soak(design_case):
    """The below-the-limit channel property over 300 draws."""
    check_below_limit(*design_case)


# -- law (3) over a fixed grid: the divergence statistics -----------------------------------

def law3_grid(delays, presets, stop):
    """Law (3) on C#1 at each delay (samples) and robot preset, over ``stop`` s: each run
    completes or stops cleanly as unstable (never "failed"), and wherever the linearization
    about the target converges the run completes (no limit trips). Returns
    ``{(preset, T_d in ms): status}``; prints the table."""
    statuses = {}
    for preset in presets:
        for n in delays:
            values = {"T_d": n / 10000, "preset": preset}
            law = run_scenario(LAW_3, {**values, "stop": stop}, backend="inprocess")
            lin = scenario_linearization(LAW_3, {**values, "stop": stop})
            where = f"law (3) on C#1, T_d = {n / 10:g} ms, preset {preset}"
            assert law.status in ("complete", "unstable"), f"{where}: {law.status}: {law.message}"
            if lin.verdict == "converges":
                assert law.status == "complete", (
                    f"{where}: linearized stable (growth rate {lin.growth_rate:.4g} 1/s) but "
                    f"{law.status} at t = {law.t_end:.4f} s: {law.message}")
            statuses[(preset, n / 10)] = law.status
            print(f"  {where}: linearized {lin.verdict} ({lin.growth_rate:+.3g} 1/s), run "
                  f"{law.status:8s} t_end = {law.t_end:.4f} s", file=sys.stderr)
    return statuses


def test_law3_on_c1_divergence_over_a_grid():
    """Law (3) on C#1 (Fig. 8 placement), default robot, paper step, delays 0.5 .. 10 ms over
    1 s: every run completes or stops cleanly as unstable; wherever the linearization converges
    (below its 3.6 ms threshold) the run completes; at the paper's 6 ms (Fig. 8) and at 10 ms it
    trips the divergence limit within the second."""
    statuses = law3_grid((5, 10, 20, 40, 60, 100), ("default",), 1.0)
    assert statuses[("default", 0.5)] == statuses[("default", 2.0)] == "complete"
    assert statuses[("default", 6.0)] == statuses[("default", 10.0)] == "unstable"


@pytest.mark.soak
def test_law3_on_c1_divergence_over_a_grid_soak():
    """The law (3) grid over 1 .. 100 samples of delay, both robot presets, 2 s: the same
    promises (linearized stable -> the run completes), and the default robot diverges at 6 and
    10 ms as in the 1 s grid."""
    statuses = law3_grid((1, 2, 5, 10, 20, 30, 40, 60, 80, 100), ("default", "heavy"), STOP)
    assert statuses[("default", 6.0)] == statuses[("default", 10.0)] == "unstable"


# -- every out-of-range value is refused by name, never simulated --------------------------

# the planar scenario's numeric parameters ("joints": b, K, B, M_v given as one number); D_q is a
# spatial robot's, as is armature (tests/robots)
NUMERIC = tuple(p for p in SCENARIO_PARAMETERS
                if p.kind in ("real", "int", "vector", "ints", "joints")
                and p.name not in ("D_q", "armature"))
INTEGER_KINDS = ("int", "ints")


def valid_vector(p):
    """A valid value of the vector parameter ``p`` (3 links, one C#2 joint)."""
    if p.default is not None:
        return list(p.default)
    return list(ARM_PARAMETERS[p.name.removeprefix("model_")].default)   # model_l, model_m


def outside(p):
    """Scalars just and far outside the declared range of ``p``, and the non-finite ones."""
    options = []
    if p.low is not None:
        lo = float(p.low)
        edge = lo if p.low_open else math.nextafter(lo, -math.inf)
        options += [st.just(edge), st.floats(max_value=lo, exclude_max=not p.low_open,
                                             allow_nan=False, allow_infinity=False)]
        if p.kind in INTEGER_KINDS:
            options.append(st.integers(max_value=int(lo) - 1))
    if p.high is not None:
        hi = float(p.high)
        edge = hi if p.high_open else math.nextafter(hi, math.inf)
        options += [st.just(edge), st.floats(min_value=hi, exclude_min=not p.high_open,
                                             allow_nan=False, allow_infinity=False)]
        if p.kind in INTEGER_KINDS:
            options.append(st.integers(min_value=int(hi) + 1))
    options.append(st.sampled_from([math.nan, math.inf, -math.inf]))
    return st.one_of(options)


@st.composite
def out_of_range_values(draw):
    p = draw(st.sampled_from(NUMERIC))
    bad = draw(outside(p))
    if p.kind in ("vector", "ints"):
        value = valid_vector(p)
        value[draw(st.integers(0, len(value) - 1))] = bad
        return p, tuple(value)
    return p, bad


def assert_refused_by_name(name, value):
    scenario = find_scenario("fig13")
    with pytest.raises(ParameterError) as info:
        resolve_parameters(scenario, {name: value})
    assert f"'{name}'" in str(info.value) and info.value.parameter == name, (
        f"{name} = {value!r} refused, but the error names {info.value.parameter!r}: {info.value}")
    with pytest.raises(ParameterError, match=f"'{name}'"):          # never simulated
        run_scenario(scenario, {name: value}, backend="inprocess")


@CI_PARAMETERS
@given(out_of_range_values())
def test_out_of_range_parameters_are_refused_by_name(p_value):
    """For every declared numeric parameter (reals, integers, vectors with one bad element),
    a value just outside [low, high] (respecting open bounds: the bound itself for an open
    one, the next float for a closed one), far outside, NaN or +-inf, is refused
    by ParameterError naming 'name' both by resolve_parameters and by run_scenario (so it is
    never simulated). Exact: no tolerance."""
    p, value = p_value
    event(f"parameter {p.name}")
    assert_refused_by_name(p.name, value)

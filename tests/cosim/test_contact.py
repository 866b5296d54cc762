"""The robot against a wall (SPEC 8, issue 16): the steady force and penetration of every design
against static equilibria computed here independently, the two couplings (inside the plant,
and the environment as a component whose wrench the plant holds) against each other, the energy
the held coupling makes against k_w h/2 of negative damping, the FMUs, the linearization in
contact, a small sweep over k_w and T_d, and the SSP package in libcosim."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy.optimize import fsolve

from wavecosim.controllers.contact import wave_rest_state
from wavecosim.cosim.app.system.contact import WALL_X
from wavecosim.cosim.app.system.scenarios import build, find_scenario
from wavecosim.cosim.app.studies.stability import scenario_linearization
from wavecosim.plant import ARM_PARAMETERS, PlanarArm, Wall

Q0 = list(ARM_PARAMETERS["q0"].default)


def run(name, overrides=None, backend="inprocess", fmu_dir=None):
    built = build(name, overrides or {}, backend, fmu_dir)
    result = built.execution().run()
    return built, result


def tip_x(built, result):
    return built.facts.r_d[0] - result.column("e_true.x")


def test_wall_scenarios_are_named_listed_and_carry_the_default_wall():
    """16 scenarios with 'wall' in their name; the wall is x(q0) + 0.08 m (normal -x), so the
    0.10 m step commands 2 cm into it."""
    from wavecosim.cosim.app.system.scenarios import ALL_SCENARIOS
    walls = [s for s in ALL_SCENARIOS if "wall" in s.name]
    assert len(walls) == 16 and find_scenario("stiff-wall-wave-no-virtual-inertia-held")
    x0 = PlanarArm().forward_kinematics(Q0)[0]
    assert WALL_X == pytest.approx(x0 + 0.08, abs=1e-15)
    for s in walls:
        assert s.values["wall_point"][0] == WALL_X and s.values["wall_normal"] == (-1.0, 0.0)
        assert s.values["k_w"] == (1e6 if s.name.startswith("stiff") else 1e4)


@pytest.mark.parametrize("name", ["wall-reference-no-delay", "wall-reference-law-on-c1"])
def test_law_3_pushes_18_18_N_1_818_mm_inside(name):
    """Law (3) (no delay, and on C#1 at 2 ms) comes to rest 1.818 mm inside the 1e4 N/m wall
    pushing 18.18 N: K_d (r_d - r) + F_ext = 0 in closed form, K_d k_w 0.02/(K_d + k_w), to
    1e-6 relative after 2 s; y and phi reach their targets (no friction, no force there)."""
    built, result = run(name, {"stop": 2.0})
    d_expected = 1000.0 * 0.02 / (1000.0 + 1e4)
    d = tip_x(built, result)[-1] - WALL_X
    assert d == pytest.approx(d_expected, rel=1e-6)
    assert -result.column("F_ext.x")[-1] == pytest.approx(1e4 * d_expected, rel=1e-6)
    assert abs(result.column("e_true.y")[-1]) < 1e-9 and abs(result.column("e_true.phi")[-1]) < 1e-8
    c = built.metrics(result)["contact"]
    assert abs(c["force_error"]) < 1e-6 and abs(c["penetration_error"]) < 1e-6
    assert (round(c["steady_penetration"] * 1e3, 3), round(c["steady_force"], 2)) == (1.818, 18.18)


def independent_wave_rest(k_w=1e4, T_d=0.006, b=10.0, K=1000.0):
    """The wave loop at rest against the wall, solved here with scipy from the statics: plant
    g(q) = tau + J^T F; C#1 tau = g(q1, q2bar) + Jbar^T K_d (r_d - f(q1, q_v)); q2bar =
    q_v - K_c^-1 g_2(q1, q2bar); series spring q_v - q2 = K_c^-1 tau_2 (eq. 21)."""
    arm = PlanarArm()
    Kd = np.array([1000.0, 1000.0, 100.0])
    r_d = np.array(arm.forward_kinematics(Q0)) + [0.1, 0.0, 0.0]
    Kc = 1.0 / (T_d / b + 1.0 / K)

    def wall_force(x):
        return k_w * max(0.0, x - WALL_X)          # on the tip, along -x

    def equations(z):
        q, qv, q2bar = z[:3], z[3], z[4]
        qbar = [q2bar, q[1], q[2]]
        qvir = [qv, q[1], q[2]]
        J = np.array(arm.jacobian(list(q)))
        Jbar = np.array(arm.jacobian(qvir))
        tau = np.array(arm.gravity(qbar)) + Jbar.T @ (Kd * (r_d - arm.forward_kinematics(qvir)))
        F = np.array([-wall_force(arm.forward_kinematics(list(q))[0]), 0.0, 0.0])
        plant = np.array(arm.gravity(list(q))) - J.T @ F - tau
        return [*plant, qv - q[0] - tau[0] / Kc, q2bar - qv + arm.gravity(qbar)[0] / Kc]

    # start at the joint angles of a tip just inside the wall (its normal force's slope matters)
    pose = [WALL_X + 1e-3, r_d[1], r_d[2]]
    q = fsolve(lambda q: np.array(arm.forward_kinematics(list(q))) - pose, Q0, xtol=1e-13)
    z = fsolve(equations, [*q, q[0] + arm.gravity(list(q))[0] / Kc, q[0]], xtol=1e-13)
    assert np.max(np.abs(equations(z))) < 1e-11
    x = arm.forward_kinematics(list(z[:3]))[0]
    return z, x - WALL_X, wall_force(x)


@pytest.mark.parametrize("name", ["wall-wave-no-virtual-inertia", "wall-wave-virtual-inertia-0.1"])
def test_wave_designs_rest_at_the_equilibrium_with_the_series_spring(name):
    """Sections VI and V at 6 ms come to rest where the statics with the series spring of (21)
    put them (solved independently above: 1.8313 mm, 18.313 N, not law (3)'s 1.818 mm): to
    1e-6 relative after 2 s; the report's solver (controllers.contact) agrees with it to 1e-9."""
    z, d_expected, F_expected = independent_wave_rest()
    assert d_expected == pytest.approx(1.8313e-3, abs=1e-7)
    built, result = run(name, {"stop": 2.0})
    d = tip_x(built, result)[-1] - WALL_X
    assert d == pytest.approx(d_expected, rel=1e-6)
    assert -result.column("F_ext.x")[-1] == pytest.approx(F_expected, rel=1e-6)
    assert result.column("qv[1]")[-1] == pytest.approx(z[3], rel=1e-6)
    f = built.facts
    wall = Wall((WALL_X, 0.0), (-1.0, 0.0), 1e4)
    rest = wave_rest_state(f.model, f.model, f.c1, f.c2, Kc=f.start.Kc, Kd=built.parameters["Kd"],
                           r_d=f.r_d, env=wall.wrench, q_guess=Q0)
    assert np.max(np.abs(np.array(rest.q) - z[:3])) < 1e-9 and abs(rest.qv[0] - z[3]) < 1e-9
    c = built.metrics(result)["contact"]
    assert abs(c["force_error"]) < 1e-6 and abs(c["penetration_error"]) < 1e-6


@pytest.fixture(scope="module")
def couplings():
    """Law (3) without delay against the soft and the stiff wall, both couplings (0.6 s)."""
    return {(wall, held): run(f"{wall}-reference-no-delay{held}", {"stop": 0.6})
            for wall in ("wall", "stiff-wall") for held in ("", "-held")}


def test_held_coupling_agrees_with_the_plant_for_a_soft_wall(couplings):
    """1e4 N/m: the wall as a component (wrench held over each 0.1 ms step) and inside the plant
    (every RK4 stage) differ by less than 0.1 N in the contact force (peak 20.4 N; measured
    0.043 N) and 1e-5 m in the tip (measured 4.3e-6 m) over the whole run with the impact."""
    (bi, ri), (bh, rh) = couplings[("wall", "")], couplings[("wall", "-held")]
    assert ri.columns == rh.columns and len(ri) == len(rh) == 6001     # and the stop row
    assert np.max(np.abs(ri.column("F_ext.x"))) == pytest.approx(20.45, abs=0.05)
    assert np.max(np.abs(ri.column("F_ext.x") - rh.column("F_ext.x"))) < 0.1
    assert np.max(np.abs(ri.column("e_true.x") - rh.column("e_true.x"))) < 1e-5


@pytest.mark.parametrize("wall, k_w", [("wall", 1e4), ("stiff-wall", 1e6)])
def test_held_coupling_makes_about_k_w_h_over_2_of_negative_damping(couplings, wall, k_w):
    """Energy the coupling made, E_env + k_w d^2/2 at the end (zero for an exact lossless
    wall): the held wrench makes what a damper of -k_w h/2 would, (k_w h/2) integral of d_dot^2
    over the contact, within 20 % (measured 0.5 % at 1e4, 10 % at 1e6 N/m); inside the plant
    nothing is made (a small loss of the port energy's quadrature at the impact, under 15 %
    of the held coupling's gain)."""
    h = 1e-4
    gained = {}
    for held in ("", "-held"):
        built, result = couplings[(wall, held)]
        c = built.metrics(result)["contact"]
        gained[held] = c["E_generated"]
        if held:
            d = tip_x(built, result) - WALL_X
            d_dot = np.gradient(d, result.column("time"))
            theory = k_w * h / 2 * np.sum(np.where(d > 0, d_dot ** 2, 0.0)) * h
    assert 0.8 < gained["-held"] / theory < 1.2, (gained, theory)
    assert gained[""] <= 0.0 and abs(gained[""]) < 0.15 * gained["-held"]


@pytest.mark.parametrize("name", ["stiff-wall-wave-no-virtual-inertia-held",
                                  "wall-reference-law-on-c1"])
def test_through_fmus_equals_inprocess(fmu_dir, name):
    """Through the FMUs (plant.fmu with its wall, or environment.fmu holding its wrench) the
    run equals the in-process one to 1e-10 on every column, F_ext and E_env included."""
    _, f = run(name, {"stop": 0.3}, backend="fmu", fmu_dir=fmu_dir)
    _, i = run(name, {"stop": 0.3})
    assert f.columns == i.columns and "E_env" in f.columns and f.status == i.status
    assert np.max(np.abs(f.data - i.data)) <= 1e-10


def test_linearization_treats_the_environment_as_state(fmu_dir):
    """The linearized loop in contact: its rest state is the static equilibrium (1.818 mm
    inside for law (3), to 1e-9); with the environment as a component its held pose and twist
    are state; both backends give the same rate (to 1e-6), both couplings the same dominant
    (slow, not contact) mode to 1e-4 (measured 1.0e-6 relative). Law (3) on C#1 at 2 ms
    against the stiff wall has a growing mode (the run bounces)."""
    plant = scenario_linearization("wall-reference-no-delay")
    held = scenario_linearization("wall-reference-no-delay-held")
    fmu = scenario_linearization("wall-reference-no-delay-held", backend="fmu", fmu_dir=fmu_dir)
    assert plant.verdict == held.verdict == fmu.verdict == "converges"
    assert held.size > plant.size and fmu.size == held.size
    assert abs(held.growth_rate - fmu.growth_rate) <= 1e-6 * abs(held.growth_rate)
    assert abs(plant.growth_rate - held.growth_rate) <= 1e-4 * abs(plant.growth_rate)
    ex = build("wall-reference-no-delay", {}, "inprocess").execution()
    ex.prepare()
    layout = ex.algorithm.state_layout()          # the plant's state begins with q
    ex.finish()
    start = sum(n for _, _, n in layout[:[owner for owner, *_ in layout].index("plant")])
    q = list(plant.rest[start:start + 3])
    d = PlanarArm().forward_kinematics(q)[0] - WALL_X
    assert d == pytest.approx(1000.0 * 0.02 / 11000.0, rel=1e-9)
    stiff = scenario_linearization("stiff-wall-reference-law-on-c1")
    assert stiff.verdict == "diverges" and stiff.growth_rate > 10.0


def test_small_sweep_over_stiffness_and_delay(tmp_path, fmu_dir):
    """`sweep` over k_w and T_d with the verdicts: law (3) on C#1 converges against the soft
    wall at 2 ms and does not against the stiff one (it bounces: a sustained oscillation)."""
    from wavecosim.cosim.app.studies import sweep as sw
    from wavecosim.cosim.app.studies.sweep import read_rows
    summary = sw.sweep("wall-reference-law-on-c1", [("k_w", [1e4, 1e6]), ("T_d", [0.002])],
                       tmp_path / "out", fixed={"stop": 1.0}, workers=0, fmu_dir=fmu_dir,
                       quiet=True, plots=False)
    rows = {float(r["k_w"]): r for r in read_rows(tmp_path / "out" / "sweep.csv")}
    assert rows[1e4]["verdict"] == "converged" and rows[1e6]["verdict"] == "not-converged"
    assert (summary["rows"], summary["converged"], summary["not_converged"]) == (2, 1, 1)


def test_ssp_package_with_the_environment_runs_in_libcosim(fmu_dir, tmp_path):
    """The stiff wall as environment.fmu in an SSP package: re-imported into this master
    (Gauss-Seidel export) it equals the direct run bit for bit; libcosim runs the Jacobi export
    as this master's Jacobi run to 1e-12 on the tip and the contact force."""
    from wavecosim.cosim.app.system.ssp_export import export_ssp
    from test_ssp import STOP, libcosim_run, run_package
    name, o = "stiff-wall-reference-no-delay-held", {"stop": STOP}
    gs = export_ssp(name, o, tmp_path / "gs.ssp", scheme="gauss-seidel", fmu_dir=fmu_dir)
    res = run_package(gs)
    _, ref = run(name, o)
    assert res.status == "complete" and len(res) == len(ref)
    assert np.array_equal(res.column("env.F_ext.x"), ref.column("F_ext.x"))
    assert np.max(np.abs(ref.column("F_ext.x"))) > 50.0        # the impact is in the run
    jac = export_ssp(name, o, tmp_path / "jacobi.ssp", scheme="jacobi", fmu_dir=fmu_dir)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        built, ours = run(name, {**o, "algorithm": "jacobi"})
    lib = libcosim_run(jac, [("plant", "x"), ("env", "F_ext.x")])
    n = len(lib["plant.x"]) - 1
    x = tip_x(built, ours)
    assert np.max(np.abs(lib["plant.x"][:n] - x[:n])) < 1e-12
    # a sampled output of libcosim's step s is the one of our sample s-1
    assert np.max(np.abs(lib["env.F_ext.x"][1:n + 1] - ours.column("F_ext.x")[:n])) < 1e-9
    assert math.isfinite(lib["env.F_ext.x"][-1])


#: The hand of SPEC 8 (a spring to an anchor, no damping) holding the tool 1 cm above where
#: the tip starts, per axis k_h = (4000 N/m, 2000 N/m, 50 Nm/rad).
HAND_K = (4000.0, 2000.0, 50.0)
HAND_LIFT = 0.01


@pytest.mark.parametrize("coupling", ["plant", "component"])
def test_law_3_held_by_a_hand_rests_at_the_static_force_balance(tmp_path, fmu_dir, coupling):
    """A scenario file (base reference-no-delay, law (3) without delay) with the hand of
    `HAND_K` anchored at r_h = r0 + (0, 1 cm, 0), run by ``wavecosim run FILE`` through the
    FMUs for 1 s: inside plant.fmu (``coupling = "plant"``) and as environment.fmu whose wrench
    the plant holds over each step (``"component"``).

    At rest law (3) balances the hand per axis, K_d (r_d - r) = k_h (r - r_h) (SPEC 8's check,
    gravity compensated), so r = (K_d r_d + k_h r_h)/(K_d + k_h): the 10 cm step in x ends
    2 cm out (e_true.x = 8 cm), y rises 2/3 of the lift (e_true.y = -6.667 mm), phi stays; the
    wrench is k_h (r_h - r) = (-80 N, +6.667 N, 0). Both to 1e-6 relative (the run's rest:
    the verdict's 1e-4 window is met by far; measured 1e-10). The JSON's contact metrics say
    the same force (80.28 N) and the stored energy V = sum k_h (r - r_h)^2/2 = 0.8111 J.

    The energy balance is exact in discrete form (c_h = 0): inside the plant the port energy
    takes each step's mean wrench, which for a spring telescopes, E_env = V_0 - V_end, so
    E_env + V_end is the preload V_0 = 2000 * 0.01^2/2 = 0.1 J; the held wrench F(r_k-1) adds
    exactly sum_k sum_axes k_h (r_k - r_k-1)^2/2 on top (computed here from the recorded tip
    path). Both to 1e-9 J, against 0.1 J: rounding only."""
    from wavecosim.cosim.app.cli.cli import main
    r0 = PlanarArm().forward_kinematics(Q0)
    r_h = [r0[0], r0[1] + HAND_LIFT, r0[2]]
    scenario = tmp_path / "hand.toml"
    scenario.write_text(
        '[scenario]\nbase = "reference-no-delay"\n[parameters]\n'
        f"k_h = {list(HAND_K)}\nr_h = [{r_h[0]!r}, {r_h[1]!r}, {r_h[2]!r}]\n"
        f'coupling = "{coupling}"\nstop = 1.0\n')
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--fmus", str(fmu_dir), "--out", str(out), "--quiet",
                 "--no-linear-check"]) == 0
    meta = json.loads((out / "hand.json").read_text())
    assert meta["verdict"] == "converged" and meta["backend"] == "fmu"
    assert meta["environment"] == [{"kind": "anchor", "point": r_h[:2]}]
    header = (out / "hand.csv").read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(out / "hand.csv", delimiter=",", skiprows=1)
    col = {c: data[:, i] for i, c in enumerate(header)}
    Kd = (1000.0, 1000.0, 100.0)
    r_d = [r0[0] + 0.1, r0[1], r0[2]]
    rest = [(Kd[i] * r_d[i] + HAND_K[i] * r_h[i]) / (Kd[i] + HAND_K[i]) for i in range(3)]
    F = [HAND_K[i] * (r_h[i] - rest[i]) for i in range(3)]
    assert rest[0] - r0[0] == pytest.approx(0.02, rel=1e-12) and F[0] == pytest.approx(-80.0)
    for i, a in enumerate(("x", "y", "phi")):
        assert col[f"e_true.{a}"][-1] == pytest.approx(r_d[i] - rest[i], rel=1e-6, abs=1e-9)
        assert col[f"F_ext.{a}"][-1] == pytest.approx(F[i], rel=1e-6, abs=1e-6)
    contact = meta["metrics"]["contact"]
    assert contact["steady_force"] == pytest.approx(math.hypot(F[0], F[1]), rel=1e-6)
    assert contact["expected_force"] == pytest.approx(math.hypot(F[0], F[1]), rel=1e-9)
    V = lambda r: sum(k * (ri - hi) ** 2 / 2 for k, ri, hi in zip(HAND_K, r, r_h))
    assert contact["V_env_final"] == pytest.approx(V(rest), rel=1e-6)
    assert V(rest) == pytest.approx(0.81111, abs=1e-5)
    path = np.array([r_d[i] - col[f"e_true.{a}"] for i, a in enumerate(("x", "y", "phi"))])
    held = sum(k / 2 * np.sum(np.diff(p) ** 2) for k, p in zip(HAND_K, path))
    preload = V(r0)
    assert preload == pytest.approx(0.1, rel=1e-12)
    made = contact["E_env_final"] + contact["V_env_final"]
    expected = preload + (held if coupling == "component" else 0.0)
    assert abs(made - expected) < 1e-9, (made, expected, held)
    assert held > 1e-3                 # what the held coupling adds is no rounding error

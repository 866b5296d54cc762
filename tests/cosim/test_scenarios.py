"""The paper's scenarios through the master with in-process components: exact agreement with
straight-line loops, the qualitative behaviour of SPEC section 7 with numbers, determinism."""


import numpy as np
import pytest

from wavecosim.controllers import (CONTROL_PARAMETERS, ChannelEnergy, ComplianceController, DelayedReference,
                         WaveJointController, consistent_start, effective_stiffness, joint_indices)
from wavecosim.controllers.metrics import settling_time
from wavecosim.controllers.task import target_pose
from wavecosim.cosim.errors import ConfigurationError
from wavecosim.cosim.app.system.scenarios import SCENARIOS, build, find_scenario, resolve_parameters, run_scenario
from wavecosim.plant import ARM_PARAMETERS, ParameterError, PlanarArm

Q0 = list(ARM_PARAMETERS["q0"].default)
P = CONTROL_PARAMETERS.defaults()


@pytest.fixture(scope="module")
def results():
    """Every paper scenario once, at its default stop time (shared by the tests below)."""
    return {s.name: run_scenario(s.name) for s in SCENARIOS}


def straight_wave_loop(design, M_v, steps, T_d=0.006):
    """Plant + C#1 + C#2 in a plain Python loop with two ring buffers as the link."""
    arm = PlanarArm()
    dt, b, K, B = 1e-4, P["b"], P["K"], P["B"]
    N = round(T_d / dt)
    c1, c2 = joint_indices((1,), 3)
    cs = consistent_start(arm, Q0, c1, c2, b=b, K=K, T_d=T_d, dt=dt)
    r_d = target_pose(arm.forward_kinematics(Q0), P["r_step"])
    C1 = ComplianceController(arm, c1, c2, design=design, Kd=P["Kd"], Dd=P["Dd"], r_d=r_d, b=b,
                              T_d=T_d, K=K, M_v=M_v, dt=dt, qv0=cs.qv, tau0=cs.tau1, u0=cs.u_v)
    C2 = WaveJointController(b, K, B, dt, cs.q2d, cs.tau2, cs.v_2)
    fw, bw = [cs.u_v] * N, [cs.v_2] * N
    q, qd = list(Q0), [0.0] * 3
    E = ChannelEnergy(dt, cs.E0)
    rows = []
    for k in range(steps):
        tau1, u = C1.step([q[j] for j in c1], [qd[j] for j in c1], bw[k % N])
        tau2, v = C2.step([q[j] for j in c2], [qd[j] for j in c2], fw[k % N])
        fw[k % N], bw[k % N] = u, v
        pose = arm.forward_kinematics(q)
        rows.append([k * dt, *q, *[r_d[i] - pose[i] for i in range(3)], C1.qv_used[0],
                     *C1.e_fig, *C1.e_ctrl, E.update(C1.power, C2.power)])
        q, qd = arm.rk4_step(q, qd, [tau2[0], tau1[0], tau1[1]], dt)
    # the row at t = stop: the plant after the last step; the controllers' last samples, held
    pose = arm.forward_kinematics(q)
    rows.append([steps * dt, *q, *[r_d[i] - pose[i] for i in range(3)], C1.qv_used[0],
                 *C1.e_fig, *C1.e_ctrl, E.E])
    return np.array(rows)


COLUMNS = ["time", "q[1]", "q[2]", "q[3]", "e_true.x", "e_true.y", "e_true.phi", "qv[1]",
           "e_fig.x", "e_fig.y", "e_fig.phi", "e_ctrl.x", "e_ctrl.y", "e_ctrl.phi", "E_channel"]


@pytest.mark.parametrize("design, M_v", [("V", 0.1), ("VI", 0.1)])
def test_master_equals_straight_line_loop(design, M_v):
    """Section V (and VI) at 6 ms through the master equals an independent plain loop over the
    same core objects to 1e-12 on every compared column, over 3000 samples (0.3 s) and the
    row at t = stop (the plant's state after the last step, the controllers' last samples and
    the channel energy held)."""
    name = "wave-virtual-inertia-0.1" if design == "V" else "wave-no-virtual-inertia"
    res = run_scenario(name, {"stop": 0.3})
    ref = straight_wave_loop(design, M_v, 3000)
    got = np.column_stack([res.column(c) for c in COLUMNS])
    assert got.shape == ref.shape == (3001, len(COLUMNS))
    assert np.max(np.abs(got - ref)) < 1e-12


@pytest.mark.parametrize("placement", ["none", "law_on_c1", "cross", "law_on_c2"])
def test_reference_wiring_equals_delayed_reference_object(placement):
    """Each placement of law (3), wired with delayed connections, equals the single-object
    DelayedReference loop to 1e-12 in q over 0.2 s (0.03 s for the fast-diverging law_on_c2)."""
    stop = 0.03 if placement == "law_on_c2" else 0.2
    name = {"none": "reference-no-delay", "law_on_c1": "reference-law-on-c1",
            "cross": "reference-cross", "law_on_c2": "reference-law-on-c2"}[placement]
    # the fast-diverging placement spins past the joint-rate stop: compare the whole window
    res = run_scenario(name, {"stop": stop, "diverge_rate": 1e9})
    arm = PlanarArm()
    c1, c2 = joint_indices((1,), 3)
    N = 0 if placement == "none" else 60
    r_d = target_pose(arm.forward_kinematics(Q0), P["r_step"])
    ctrl = DelayedReference(arm, c1, c2, placement, N, P["Kd"], P["Dd"], r_d, Q0,
                            tau0=arm.gravity(Q0))
    q, qd = list(Q0), [0.0] * 3
    qs = []
    for _ in range(round(stop / 1e-4)):
        qs.append(q)
        q, qd = arm.rk4_step(q, qd, ctrl.step(q, qd), 1e-4)
    qs.append(q)                      # the row at t = stop
    got = np.column_stack([res.column(f"q[{i}]") for i in (1, 2, 3)])
    assert np.max(np.abs(got - np.array(qs))) < 1e-12


def test_fig7_reference_without_delay_settles(results):
    """Fig. 7: |e_true.x| stays within 2 % of the 0.1 m step after 0.5 s, ends below 1e-4 m;
    y and phi errors are transient only (end below 1e-4)."""
    r = results["reference-no-delay"]
    assert r.status == "complete" and r.t_end == pytest.approx(1.0, abs=1e-12)
    t = r.column("time")
    assert settling_time(t, r.column("e_true.x"), 0.002) < 0.5
    for c in ("e_true.x", "e_true.y", "e_true.phi"):
        assert abs(r.column(c)[-1]) < 1e-4
    assert np.abs(r.column("e_true.y")).max() > 1e-4  # the transient y error the paper shows


def test_fig8_law_on_c1_diverges_before_half_a_second(results):
    """Fig. 8: law (3) with 6 ms 'law on C#1' is stopped as unstable before 0.5 s, with the
    divergence reason in the message and the rows up to then kept."""
    r = results["reference-law-on-c1"]
    assert r.status == "unstable" and not r.stable
    assert r.t_end < 0.5
    assert "e_true" in r.message and "exceeds the limit 1" in r.message
    assert len(r) == r.steps and r.column("time")[-1] == pytest.approx(r.t_end - 1e-4, abs=1e-12)


def test_cross_placement_stays_stable(results):
    """'cross' placement of (3) at 6 ms: stable over 1 s, settles within 2 % before 0.6 s."""
    r = results["reference-cross"]
    assert r.status == "complete"
    assert settling_time(r.column("time"), r.column("e_true.x"), 0.002) < 0.6


@pytest.mark.parametrize("name", ["wave-virtual-inertia-0.1", "wave-no-virtual-inertia"])
def test_wave_designs_settle_with_the_series_spring_offset(results, name):
    """Figs. 9/13: stable; e_fig.x within 2 % of the step before 0.5 s; q_v - q2 ends at
    K_c^-1 g_2 within 1 %; the true tip sags a few mm in y (2 to 6 mm); channel energy > 0."""
    r = results[name]
    assert r.status == "complete"
    t = r.column("time")
    assert settling_time(t, r.column("e_fig.x"), 0.002) < 0.5
    arm = PlanarArm()
    q = [r.column(f"q[{i}]")[-1] for i in (1, 2, 3)]
    sag = arm.gravity(q)[0] / effective_stiffness(0.006, 10.0, 1000.0)
    assert abs((r.column("qv[1]")[-1] - q[0]) / sag - 1) < 0.01
    assert 0.002 < r.column("e_true.y")[-1] < 0.006
    assert r.column("E_channel").min() > 0.0
    if name == "wave-no-virtual-inertia":
        assert np.max(np.abs([r.column(f"e_ctrl.{a}")[-1] for a in "x y phi".split()])) < 1e-6


#: The verdict of each paper scenario at its default stop time.
PAPER_VERDICTS = {"reference-no-delay": "converged", "reference-law-on-c1": "diverged",
                  "reference-cross": "converged", "reference-law-on-c2": "diverged",
                  "wave-virtual-inertia-0.1": "converged", "wave-virtual-inertia-1": "converged",
                  "wave-no-virtual-inertia": "converged"}


def test_verdict_of_every_paper_scenario(results):
    """Figs. 7, 9-14 and 'cross' converge, Fig. 8 and 'law on C#2' diverge. The converged ones
    are at rest over the final 0.2 s with a margin of 5 on the default tolerances (errors
    within 2e-5 of a constant, tolerance 1e-4 m and rad; joints below 2e-3 rad/s, tolerance
    0.01) and have their step-response metrics; the diverged ones have none, nor evidence."""
    assert set(PAPER_VERDICTS) == {s.name for s in SCENARIOS}
    for name, expected in PAPER_VERDICTS.items():
        m = build(name, backend="inprocess").metrics(results[name])
        assert (m["verdict"], m["stable"]) == (expected, expected == "converged"), name
        if expected == "converged":
            ev = m["evidence"]
            assert ev["full_window"] and ev["window"][1] - ev["window"][0] == pytest.approx(
                0.2, abs=2e-4)
            assert max(ev["error_spread"].values()) < 2e-5 and ev["max_speed"] < 2e-3, name
            assert m["settling_time_x"] is not None and m["steady_state"] is not None
        else:
            assert m["evidence"] is None and m["diverged_at"] == results[name].t_end
            assert m["settling_time_x"] is m["peak_abs_y"] is m["steady_state"] is None


def test_fig13_converges_to_its_sag_and_fig8_diverges(results):
    """Fig. 13 converges although its true tip error does not go to zero: it settles on the
    4 mm sag in y (rest is a constant error), moving less than 1e-6 m and rad and 1e-5 rad/s
    over the last 0.2 s; Fig. 8 is diverged, not merely unconverged."""
    m = build("fig13", backend="inprocess").metrics(results["wave-no-virtual-inertia"])
    assert m["verdict"] == "converged"
    assert max(m["evidence"]["error_spread"].values()) < 1e-6
    assert m["evidence"]["max_speed"] < 1e-5
    assert 0.0035 < m["steady_state"]["y"] < 0.0045
    assert m["qv_minus_q2_ratio"] == pytest.approx(1, abs=0.01)
    m = build("fig8", backend="inprocess").metrics(results["reference-law-on-c1"])
    assert (m["verdict"], m["stable"], m["diverged_at"]) == ("diverged", False,
                                                              results["reference-law-on-c1"].t_end)


def test_interrupted_and_failed_runs_have_their_verdict(results):
    """A run stopped by the user is interrupted, whatever its status; one whose component
    failed is failed (no evidence, no metrics, not stable)."""
    built = build("fig13", {"stop": 0.05}, backend="inprocess")
    result = built.execution().run()
    assert built.metrics(result)["verdict"] == "not-converged"    # 0.05 s: still moving
    m = built.metrics(result, interrupted=True)
    assert (m["verdict"], m["stable"], m["evidence"], m["settling_time_x"]) == (
        "interrupted", False, None, None)
    result.status = "failed"
    assert built.metrics(result)["verdict"] == "failed"


def test_verdict_tolerances_are_declared_parameters():
    """The verdict's tolerances are run parameters: --set checks them by range, and a
    tolerance tighter than the run can meet turns a converged run into a not converged one
    (fig7 at 1 s still moves about 1e-5 m over its final 0.2 s)."""
    from wavecosim.cosim.app.system.scenarios import RUN_PARAMETERS
    names = [p.name for p in RUN_PARAMETERS if p.name.startswith("verdict_")]
    assert names == ["verdict_window", "verdict_error_tol", "verdict_angle_tol",
                     "verdict_speed_tol", "verdict_sustained_rate", "verdict_fit_periods"]
    with pytest.raises(ParameterError, match="verdict_error_tol"):
        resolve_parameters(find_scenario("fig7"), {"verdict_error_tol": 0})
    tight = build("fig7", {"verdict_error_tol": 1e-6}, backend="inprocess")
    m = tight.metrics(tight.execution().run())
    assert m["verdict"] == "not-converged" and m["evidence"]["trend"] == "decaying"
    assert m["evidence"]["envelope_rate"] < -5


def test_large_virtual_inertia_slows_and_overshoots(results):
    """Fig. 10 vs 9: M_v = 1 settles later (by > 0.1 s) and overshoots in x more than 5x."""
    small, large = results["wave-virtual-inertia-0.1"], results["wave-virtual-inertia-1"]
    assert large.status == "complete"
    ts = [settling_time(r.column("time"), r.column("e_fig.x"), 0.002) for r in (small, large)]
    assert ts[1] > ts[0] + 0.1
    over = [-r.column("e_fig.x").min() for r in (small, large)]
    assert over[1] > 5 * over[0] and over[1] > 0.003
    assert large.column("E_channel").min() > 0.0


def test_no_hidden_delay_in_any_paper_scenario(results):
    """Every connection's effective latency equals its delay (0 or 60 steps) in every paper
    scenario; the wave channel connections are exactly 60."""
    for name, r in results.items():
        for conn, lat in r.latencies.items():
            expected = 60 if ("u_v" in conn or "v_2" in conn) else None
            if expected is not None:
                assert lat == expected, (name, conn)
        built = build(name)
        for conn in built.system.connections:
            assert r.latencies[str(conn)] == round(conn.delay / 1e-4), (name, str(conn))


def test_jacobi_adds_one_step_to_the_local_loops_and_says_so():
    """Under Jacobi the controller -> plant connections get latency 1 (a hidden sample, warned
    about); the 60-step wave channel stays exact."""
    built = build("fig13", {"algorithm": "jacobi", "stop": 0.01})
    with pytest.warns(UserWarning, match="latency"):
        ex = built.execution()
    lat = {str(c): v for c, v in ex.latencies().items()}
    assert lat["c1.tau[2] -> plant.tau[2]"] == 1 and lat["c2.tau[1] -> plant.tau[1]"] == 1
    assert lat["c1.u_v[1] -> c2.u_2[1]"] == 60 and lat["plant.q[1] -> c2.q[1]"] == 0


def test_runs_are_deterministic():
    """The same scenario twice gives bit-identical tables."""
    a = run_scenario("fig9", {"stop": 0.05})
    b = run_scenario("fig9", {"stop": 0.05})
    assert a.columns == b.columns and np.array_equal(a.data, b.data)


def test_required_columns_are_present(results):
    """Result tables carry the column names the CLI promises."""
    base = ["time", "q[1]", "q[2]", "q[3]", "e_true.x", "e_true.y", "e_true.phi"]
    wave = ["qv[1]", "e_fig.x", "e_fig.y", "e_fig.phi", "e_ctrl.x", "e_ctrl.y", "e_ctrl.phi",
            "E_channel"]
    for name, r in results.items():
        assert r.columns[0] == "time"
        need = base + (wave if find_scenario(name).kind == "wave" else [])
        assert set(need) <= set(r.columns), name


def test_aliases_resolve_and_unknown_names_are_refused():
    assert find_scenario("fig8").name == "reference-law-on-c1"
    assert find_scenario("fig13").name == "wave-no-virtual-inertia"
    with pytest.raises(ConfigurationError, match=r"unknown scenario 'fig31'.*did you mean"):
        find_scenario("fig31")


def test_parameter_overrides_are_validated_by_name():
    """Unknown names get the closest valid ones; out-of-range values name the parameter; a
    T_d that is not a whole number of samples is refused with both numbers."""
    s = find_scenario("fig13")
    with pytest.raises(ParameterError, match=r"unknown scenario parameter 'T_D'.*closest: T_d"):
        resolve_parameters(s, {"T_D": 0.01})
    with pytest.raises(ParameterError, match=r"'b'.*expected 0 < b"):
        resolve_parameters(s, {"b": -1})
    with pytest.raises(ParameterError, match=r"T_d' = 0.00625 s is not a whole number"):
        resolve_parameters(s, {"T_d": 0.00625})
    assert resolve_parameters(s, {"T_d": 0.02, "b": 50})["T_d"] == 0.02


def test_other_delay_changes_the_run_and_heavy_preset_works():
    """T_d = 20 ms, b = 50 still stabilises Section VI (channel energy > 0), with a different
    trajectory than 6 ms; the heavy preset runs too."""
    a = run_scenario("fig13", {"stop": 0.2})
    b = run_scenario("fig13", {"stop": 0.2, "T_d": 0.02, "b": 50})
    assert b.status == "complete" and b.column("E_channel").min() > 0
    assert np.max(np.abs(a.column("q[1]") - b.column("q[1]"))) > 1e-4
    h = run_scenario("fig13", {"stop": 0.1, "preset": "heavy"})
    assert h.status == "complete"


def test_energy_monitor_reports_the_minimum_and_guards_passivity():
    """The monitor's minimum equals the minimum of the recorded E_channel column exactly; with a
    floor above that minimum, the same run stops as unstable naming the passivity violation."""
    built = build("fig9", {"stop": 0.1})
    res = built.execution().run()
    assert built.energy.minimum == res.column("E_channel").min()
    assert built.summary()["E_channel_min"] == built.energy.minimum
    built = build("fig9", {"stop": 0.1})
    built.energy.floor = 0.0015   # above the run's minimum of 1.466e-3 J
    res = built.execution().run()
    assert res.status == "unstable" and "passivity violated" in res.message
    assert res.column("E_channel")[-1] < 0.0015 <= res.column("E_channel")[:-1].min()


def test_controller_model_error_is_a_parameter():
    """model_m = 1.2 x the plant's masses: Section VI stays stable (channel energy > 0) but the
    true tip settles elsewhere than with the exact model (gravity compensation is off)."""
    exact = run_scenario("fig13", {"stop": 1.0})
    wrong = run_scenario("fig13", {"stop": 1.0, "model_m": [0.36, 0.36, 0.18]})
    assert wrong.status == "complete" and wrong.column("E_channel").min() > 0
    assert abs(wrong.column("e_true.y")[-1] - exact.column("e_true.y")[-1]) > 1e-4
    with pytest.raises(ParameterError, match=r"'model_m'.*expected 3 values, got 2"):
        resolve_parameters(find_scenario("fig13"), {"model_m": [0.3, 0.3]})


def test_violent_divergence_ends_unstable_not_failed():
    """Found by the property tests: with very light links the arm spins up within a millisecond
    while the tip error stays bounded; the joint-rate limit (diverge_rate, 1000 rad/s) stops it
    as unstable, naming the joint, before the state turns NaN and a controller refuses it."""
    res = run_scenario("fig13", {"m": [0.03, 0.03, 0.015], "stop": 0.1})
    assert res.status == "unstable"
    assert "plant.qd[" in res.message and "exceeds the limit 1000" in res.message
    assert res.t_end < 0.01

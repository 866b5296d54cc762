"""The spatial robots in the loop (SPEC section 11): their scenarios converge where the wave
designs promise it, at the rest SPEC 11's statics give, and bad input names the offender."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wavecosim.cosim.app.system.robots import START_TIP
from wavecosim.cosim.app.system.scenarios import build, find_scenario, resolve_parameters
from wavecosim.parameters import ParameterError, per_joint
from wavecosim.plant.robots import BUILTIN
from wavecosim.plant.spatial import SpatialRobot


def test_the_start_tips_the_scenarios_place_their_walls_by_are_the_models():
    """The wall of each ``<robot>-wall`` scenario is placed from ``START_TIP``: it must be the
    model's tip position at the robot's start, exactly (the same float)."""
    for robot, tip in START_TIP.items():
        pose = SpatialRobot(robot).forward_kinematics(list(BUILTIN[robot].q0))
        assert tuple(pose[:3]) == tip


def _run(robot_fmus, name, **overrides):
    """A scenario's whole run through the robot's compiled FMUs (the same CSV as in-process,
    byte for byte: tests/fmus/test_spatial_fmus.py; about 3x faster)."""
    robot = find_scenario(name).values["robot"]
    built = build(name, overrides, backend="fmu", fmu_dir=robot_fmus(robot, "compiled"))
    result = built.execution().run()
    return built, result, built.metrics(result)


@pytest.fixture(scope="module")
def section_vi(robot_fmus):
    """Section VI of both robots at 6 ms (their scenarios' own stop: 12 s and 8 s)."""
    return {robot: _run(robot_fmus, f"{robot}-wave-no-virtual-inertia") for robot in START_TIP}


@pytest.mark.parametrize("robot", list(START_TIP))
def test_section_vi_converges_at_6_ms_and_its_channel_stays_passive(section_vi, robot):
    """The wave design's promise on both robots: converged (task error within 1e-4 m / 1e-4 rad
    of constant and every joint slower than 0.01 rad/s, m/s over the final 0.2 s) and the
    channel's energy never negative (the run would have stopped below -1e-9 J)."""
    built, result, metrics = section_vi[robot]
    assert result.status == "complete", result.message
    assert metrics["verdict"] == "converged", metrics["evidence"]
    assert metrics["min_channel_energy"] >= -1e-9


def test_the_mobile_manipulators_tip_reaches_the_target(section_vi):
    """g_2 = 0 for the base joints (SPEC 11): no series-spring sag, so the real tip rests at the
    target. At the end of the run the arm's self-motion (the null space, damped by D_q alone)
    still drifts below the verdict's 0.01 rad/s, and the local damping of that motion holds the
    tip a little off (D_q qd / K: ~1e-4 rad): the position within 5e-5 m of the target, the
    orientation within 2e-4 rad (the upper body sags by millimetres, the next test)."""
    _, result, metrics = section_vi["mobile-manipulator"]
    final = metrics["steady_state"]
    assert max(abs(final[a]) for a in ("x", "y", "z")) < 5e-5, final
    assert max(abs(final[a]) for a in ("rx", "ry", "rz")) < 2e-4, final


def test_the_upper_bodys_tip_sags_as_its_spine_statics_say(section_vi):
    """Upper body: at rest C#1's own error r_d - f(q1, q_v) goes to zero while the spine sits
    K_c^-1 g_2(q) below q_v (SPEC 11), so the true tip sags. Computed independently from the
    run's final joint angles with Pinocchio (tests/robots/spec11.py, its own model of the same
    numbers): q2 = q_v - K_c^-1 g_2(q), then e_true = r_d - f(q1, q2) with r_d = f(q1, q_v)
    + e_ctrl; the run's final e_true equals it to 2e-6 m / rad (the run's residual motion)."""
    from tests.robots.spec11 import Oracle, build as pin_build
    built, result, metrics = section_vi["upper-body"]
    p = built.parameters
    oracle = Oracle(pin_build("upper-body"))
    n = len(p["q0"])
    c2 = [j - 1 for j in p["c2_joints"]]
    q = np.array([result.column(f"q[{j + 1}]")[-1] for j in range(n)])
    qv = np.array([result.column(f"qv[{j + 1}]")[-1] for j in c2])
    Kc = [1.0 / (p["T_d"] / b + 1.0 / K)
          for b, K in zip(per_joint(p["b"], len(c2)), per_joint(p["K"], len(c2)))]
    g = oracle.g(q)
    sag = np.array([g[j] / k for j, k in zip(c2, Kc)])
    q_belief = q.copy()
    q_belief[c2] = qv
    q_real = q_belief.copy()
    q_real[c2] = qv - sag
    def pose(x):
        P, R = oracle.pose(x)
        return np.asarray(P), np.asarray(R)
    p_b, R_b = pose(q_belief)
    p_r, R_r = pose(q_real)
    assert abs(metrics["steady_state"]["x"]) > 1e-3           # a real sag, millimetres
    e_expected = p_b - p_r
    e_run = np.array([metrics["steady_state"][a] for a in ("x", "y", "z")])
    assert np.max(np.abs(e_run - e_expected)) < 2e-6, (e_run, e_expected)


def test_refusals_name_the_offender():
    """A spatial robot's bad input is refused naming the parameter, its value and what was
    expected; the planar arm refuses a spatial robot's parameters."""
    scen = find_scenario("mobile-manipulator-wave-no-virtual-inertia")
    cases = [({"c2_joints": ("base_x", "base_z")}, "no joint 'base_z'; closest: base_y"),
             ({"Kd": (1000.0, 1000.0, 100.0)}, "expected 6 values, got 3"),
             ({"b": (200.0, 200.0)}, "expected one number for every joint or 3 values, got 2"),
             ({"D_q": (1.0,) * 3}, "expected 10 values, got 3"),
             ({"k_h": (1.0, 1.0, 1.0)}, "the hand holds the planar arm's tip only"),
             ({"model_l": (0.5, 0.5, 0.3)}, "the controllers of a spatial robot use its model"),
             ({"wall_normal": (-1.0, 0.0)}, "expected 3 values, got 2")]
    for values, needle in cases:
        with pytest.raises(ParameterError) as refused:
            resolve_parameters(scen, values)
        assert needle in str(refused.value), (values, str(refused.value))
    planar = find_scenario("fig13")
    for name, value in (("D_q", (1.0, 1.0, 1.0)), ("armature", (0.1, 0.1, 0.1))):
        with pytest.raises(ParameterError) as refused:
            resolve_parameters(planar, {name: value})
        assert refused.value.parameter == name and "spatial" in str(refused.value)


def test_a_user_file_without_c2_joints_is_asked_for_them(tmp_path):
    """A model file of the user's names its joints; without c2_joints the error lists them."""
    with pytest.raises(ParameterError) as refused:
        resolve_parameters(find_scenario("fig13"), {"robot": str(BUILTIN["arm7"].urdf)})
    assert "give c2_joints" in str(refused.value) and "arm_1, arm_2" in str(refused.value)


def test_the_mobile_manipulator_pushes_the_wall_with_three_springs_in_series(robot_fmus):
    """Against the 1e4 N/m wall 2 cm inside the target, Section VI rests (converged) pushing
    with the force of three springs in series along x: the wall, C#1's K_t = 1000 N/m and the
    channel's K_c = (T_d/b + 1/K)^-1 = 12500 N/m of the base_x joint (which moves the tip
    along x one for one): 0.02 / (1e-4 + 1e-3 + 8e-5) = 16.949 N. The run's steady force
    equals it to 0.5 % (measured 0.09 %: the channel's deflection tilts the arm a little, which
    the series picture leaves out), and the wall did no net work beyond what it stores."""
    built, result, metrics = _run(robot_fmus, "mobile-manipulator-wall")
    assert metrics["verdict"] == "converged", metrics["evidence"]
    p = built.parameters
    Kc = 1.0 / (p["T_d"] / p["b"][0] + 1.0 / p["K"][0])
    expected = 0.02 / (1.0 / p["k_w"] + 1.0 / p["Kd"][0] + 1.0 / Kc)
    contact = metrics["contact"]
    assert abs(contact["steady_force"] / expected - 1.0) < 5e-3, (contact, expected)
    assert abs(contact["expected_force"] / expected - 1.0) < 1e-12     # the same formula
    assert contact["E_generated"] < 1e-6

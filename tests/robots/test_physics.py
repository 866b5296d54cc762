"""Physics of ``SpatialRobot`` on the default robots (SPEC 11 "Checks"): energy conservation,
holding still at ``tau = g``, the statics SPEC 11 states, the arm's conditioning at its start,
and what the plant keeps from a model file (joint damping, armature) and what it ignores
(contacts, limits, springs, friction loss, actuators, equality constraints, the file's gravity,
gravity compensation, fluid, tendon damping and armature). Each test states its tolerance.
"""

from __future__ import annotations

import math
import pickle
import re

import numpy as np
import pytest
from wavecosim.plant.arm import rk4
from wavecosim.plant.robots import BUILTIN
from wavecosim.plant.spatial import SpatialRobot

from tests.robots.spec11 import (
    ARM_M,
    ARM_R,
    ARM_Z,
    G0,
    NAMES,
    Q0,
    Q0_ARM,
    TIP_Z,
    close,
    random_states,
)

ROBOTS = {name: SpatialRobot(name) for name in NAMES}


def _drift(robot: SpatialRobot, dt: float, seconds: float = 1.0) -> tuple[float, float]:
    """``(max |E(t) - E(0)|, max T(t))`` over ``seconds`` of RK4 at ``dt`` with ``tau = 0``
    from ``q0`` with a seeded start velocity."""
    q = list(Q0[robot.name])
    qd = np.random.default_rng(5).uniform(-1, 1, robot.n).tolist()
    tau = [0.0] * robot.n
    e0 = robot.energy(q, qd)
    drift = peak = 0.0
    for _ in range(round(seconds / dt)):
        q, qd = robot.rk4_step(q, qd, tau, dt)
        drift = max(drift, abs(robot.energy(q, qd) - e0))
        peak = max(peak, robot.kinetic_energy(q, qd))
    return drift, peak


@pytest.mark.parametrize("name", NAMES)
def test_energy_is_conserved_without_torque_and_damping(name):
    """With ``tau = 0`` and no damping (the default files have none: checked), RK4 at
    dt = 1e-4 over 1 s drifts by less than 1e-8 of the peak kinetic energy, and the drift is
    RK4's truncation: halving dt from 2e-4 divides it by 2^4 = 16 (accepted: 8 to 32), as the
    global error of a 4th-order method does. A non-conservative modelling error (a wrong
    Coriolis term, a stray damping) would drift by far more and would not shrink with dt.
    (Measured: 2e-11 arm7, 2e-10 mobile-manipulator, 5e-9 upper-body, which falls over and
    reaches ~280 J.)"""
    robot = ROBOTS[name]
    assert robot.joint_damping == (0.0,) * robot.n and robot.armature == (0.0,) * robot.n
    fine, peak = _drift(robot, 1e-4)
    coarse, _ = _drift(robot, 2e-4)
    assert peak > 10.0                                  # it moved: the bound means something
    assert fine < 1e-8 * peak
    assert 8.0 < coarse / fine < 32.0


@pytest.mark.parametrize("name", NAMES)
def test_tau_equal_to_g_holds_the_robot_still(name):
    """At rest, ``tau = g(q)`` gives ``qdd = 0`` to 1e-12 (rad/s^2, m/s^2) at 20 random
    configurations: MuJoCo's bias force at zero velocity is the same RNE as ``gravity`` (it is
    exactly zero here, measured), so only rounding could remain."""
    robot = ROBOTS[name]
    zero = [0.0] * robot.n
    for q, _, _ in random_states(robot.joint_types, 20, seed=21):
        qdd = robot.forward_dynamics(q, zero, robot.gravity(q))
        assert max(abs(x) for x in qdd) <= 1e-12
        q1, qd1 = robot.rk4_step(q, zero, robot.gravity(q), 1e-3)
        assert max(abs(a - b) for a, b in zip(q1, q)) <= 1e-15
        assert max(abs(x) for x in qd1) <= 1e-12


def test_gravity_does_not_load_the_mobile_base():
    """SPEC 11: ``g_2 = 0`` for the base joints, EXACTLY (== 0.0, not to a tolerance) at 200
    random configurations, from the MJCF and from the URDF: gravity is vertical and the base
    joints move horizontally or turn about the vertical, so every product MuJoCo forms for them
    has a zero factor."""
    for kind in ("mjcf", "urdf"):
        robot = SpatialRobot(str(BUILTIN["mobile-manipulator"].path(kind)))
        base = [robot.joint_names.index(j) for j in ("base_x", "base_y", "base_yaw")]
        for q, _, _ in random_states(robot.joint_types, 200, seed=22):
            g = robot.gravity(q)
            assert [g[k] for k in base] == [0.0, 0.0, 0.0]
            assert [robot.gravity_and_pose(q)[0][k] for k in base] == [0.0, 0.0, 0.0]


def _rot_y(v):
    """Direction (x, z) of a body axis pitched by ``v`` about world y (z -> (sin v, cos v))."""
    return math.sin(v), math.cos(v)


def test_upper_body_spine_carries_about_114_Nm_at_the_start():
    """SPEC 11: at the start q0 the spine's ``spine_pitch1`` carries ~114 Nm of gravity. By
    hand: with ``spine_yaw = 0`` every pitch axis is world y, so the robot is a planar chain in
    x-z (the arm's z joints are at 0); a body pitched by ``beta`` has its axis along
    ``(sin beta, cos beta)``; ``g_pitch1 = dV/dq = -g0 sum_i m_i x_i`` over the bodies beyond
    the joint (its axis passes through x = 0). Compared with ``gravity`` to 1e-9 relative
    (double rounding of both is ~1e-15); |g| rounds to SPEC's 114 Nm."""
    q0 = Q0["upper-body"]
    t1, t2 = q0[1], q0[2]
    o = (0.0, 0.9)                                          # (x, z) of spine_pitch1
    s1, c1 = _rot_y(t1)
    moment = 6.0 * (o[0] + 0.125 * s1)                      # spine cylinder, centre 0.125 up
    p2 = (o[0] + 0.25 * s1, o[1] + 0.25 * c1)               # spine_pitch2
    s2, _ = _rot_y(t1 + t2)
    moment += 8.0 * (p2[0] + 0.175 * s2)                    # chest box, centre 0.175 up
    x = p2[0] + 0.25 * s2                                   # arm mount (y offset: no lever)
    beta = t1 + t2 + math.pi / 2                            # arm z turned +90 deg about y
    points = ARM_Z + (TIP_Z,)
    for i in range(7):
        if i % 2 == 1:                                      # arm_2, arm_4, arm_6: about y
            beta += Q0_ARM[i]
        length = points[i + 1] - points[i]
        moment += ARM_M[i] * (x + 0.5 * length * math.sin(beta))
        x += length * math.sin(beta)
    by_hand = -G0 * moment
    g = ROBOTS["upper-body"].gravity(list(q0))
    assert abs(g[1] - by_hand) <= 1e-9 * abs(by_hand)
    assert round(abs(g[1])) == 114


def test_arm_is_well_conditioned_at_its_start():
    """SPEC 11: the smallest singular value of the arm's 6 x 7 Jacobian at ``q0_arm`` is 0.215
    (to the 3 digits given: |s - 0.215| < 5e-4); the same for the arm inside the mobile
    manipulator (its columns 3..9: the base at 0 only translates the arm's frame)."""
    _, J = ROBOTS["arm7"].kinematics(list(Q0_ARM))
    s = np.linalg.svd(np.array(J), compute_uv=False)
    assert abs(s[-1] - 0.215) < 5e-4
    _, J = ROBOTS["mobile-manipulator"].kinematics(list(Q0["mobile-manipulator"]))
    s_mm = np.linalg.svd(np.array(J)[:, 3:], compute_uv=False)
    assert abs(s_mm[-1] - s[-1]) < 1e-12


def test_the_start_pose_of_every_robot():
    """The tip at ``q = 0``: arm7 upright at 1.386 m, the mobile manipulator's 0.3 m higher
    and 0.1 m forward, the upper body's arm pointing forward (+x) from (0, -0.2, 1.4); to
    1e-12 m (the files' numbers are exact; MuJoCo's quaternion of the 90 deg turn rounds at
    ~1e-16)."""
    expect = {"arm7": ((0, 0, 1.386), np.eye(3)),
              "mobile-manipulator": ((0.1, 0, 1.686), np.eye(3)),
              "upper-body": ((1.386, -0.2, 1.4), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]])}
    for name, (p, R) in expect.items():
        pose = ROBOTS[name].forward_kinematics([0.0] * ROBOTS[name].n)
        assert close(pose[:3], p, 1e-12) <= 1
        assert close(np.reshape(pose[3:], (3, 3)), R, 1e-12) <= 1


def test_joint_positions_and_parents_draw_the_stick_figure():
    """``joint_positions`` has every joint's origin then the tip; the last point is the tip of
    ``forward_kinematics`` (bit for bit); each robot is a chain (point i hangs from i - 1); at
    ``q = 0`` arm7's joints sit at SPEC 11's heights (to 1e-12 m)."""
    for robot in ROBOTS.values():
        q = random_states(robot.joint_types, 1, seed=23)[0][0]
        points = robot.joint_positions(q)
        assert len(points) == len(robot.parents) == robot.n + 1
        assert list(points[-1]) == robot.forward_kinematics(q)[:3]
        assert robot.parents == tuple(range(-1, robot.n))
    points = ROBOTS["arm7"].joint_positions([0.0] * 7)
    assert close([p[2] for p in points], ARM_Z + (TIP_Z,), 1e-12) <= 1


def test_rk4_step_is_plant_arm_rk4_of_forward_dynamics():
    """``rk4_step`` is ``plant.arm.rk4`` with ``accel = forward_dynamics(., ., tau)``: bit for
    bit the same step (the same stages in the same order)."""
    robot = ROBOTS["mobile-manipulator"]
    for q, qd, tau in random_states(robot.joint_types, 5, seed=24):
        expect = rk4(lambda a, b, t=tau: robot.forward_dynamics(a, b, t), q, qd, 1e-4)
        assert robot.rk4_step(q, qd, tau, 1e-4) == expect


def test_a_robot_survives_pickling():
    """A pickled robot (for worker processes) is rebuilt from its source and gives bit for bit
    the same forward dynamics."""
    robot = ROBOTS["upper-body"]
    copy = pickle.loads(pickle.dumps(robot))
    q, qd, tau = random_states(robot.joint_types, 1, seed=25)[0]
    assert copy.forward_dynamics(q, qd, tau) == robot.forward_dynamics(q, qd, tau)
    assert (copy.n, copy.tip, copy.source, copy.g0) == (robot.n, robot.tip, robot.source,
                                                        robot.g0)


def test_attributes():
    """The interface's constants and names: task "spatial", m = task_size = 6, pose_size = 12,
    the source is the resolved built-in file, g0 the given one (g scales with it, to 1e-14)."""
    robot = ROBOTS["arm7"]
    assert (robot.task, robot.m, robot.task_size, robot.pose_size, robot.n, robot.tip) == \
        ("spatial", 6, 6, 12, 7, "tip")
    assert robot.source == str(BUILTIN["arm7"].mjcf)
    assert robot.joint_names == BUILTIN["arm7"].joint_names
    assert "tip" in robot.frames() and "arm_link1" in robot.frames()
    moon = SpatialRobot("arm7", g0=1.62)
    q = list(Q0_ARM)
    assert close(moon.gravity(q), np.array(robot.gravity(q)) * 1.62 / 9.81, 1e-14) <= 1


# -- what the plant keeps from a file, and what it ignores ----------------------------------
def _arm7_text() -> str:
    return BUILTIN["arm7"].mjcf.read_text(encoding="utf-8")


def test_joint_damping_and_armature_of_the_file_are_part_of_the_plant(tmp_path):
    """A copy of arm7 with ``damping="0.7" armature="0.05"`` on every joint: ``damping(qd) =
    -0.7 qd`` (to 1e-15), ``M`` = arm7's ``M + 0.05 I`` (1e-12), ``M qdd + h + g = tau +
    damping(qd)`` holds for ``forward_dynamics`` (residual 1e-10 of the largest term), and the
    kinetic energy is ``qd^T M qd / 2`` with the armature (1e-12)."""
    text = _arm7_text().replace('type="hinge"', 'type="hinge" damping="0.7" armature="0.05"')
    path = tmp_path / "damped.xml"
    path.write_text(text, encoding="utf-8")
    robot, plain = SpatialRobot(str(path)), ROBOTS["arm7"]
    assert robot.joint_damping == (0.7,) * 7 and robot.armature == (0.05,) * 7
    for q, qd, tau in random_states(robot.joint_types, 10, seed=26):
        assert close(robot.damping(qd), [-0.7 * v for v in qd], 1e-15) <= 1
        M = np.array(robot.mass_matrix(q))
        assert close(M, np.array(plain.mass_matrix(q)) + 0.05 * np.eye(7), 1e-12) <= 1
        qdd = np.array(robot.forward_dynamics(q, qd, tau))
        lhs = M @ qdd + np.array(robot.coriolis(q, qd)) + np.array(robot.gravity(q))
        rhs = np.array(tau) + np.array(robot.damping(qd))
        assert close(lhs, rhs) <= 1
        assert close(robot.kinetic_energy(q, qd), 0.5 * np.array(qd) @ M @ np.array(qd),
                     1e-12) <= 1
    assert plain.damping([1.0] * 7) == [0.0] * 7


def test_the_files_contacts_limits_springs_actuators_and_gravity_play_no_part(tmp_path):
    """A copy of arm7 loaded with everything SPEC 11 excludes: a gravity of -3 m/s^2 (and
    gravity disabled by a flag), air
    (density, viscosity, wind), joint limits of +-0.2 rad (the random states lie far outside),
    springs, friction loss, a colliding floor through the arm, gravity compensation, a position
    actuator (a spring even at ctrl = 0) and a motor, an equality constraint, and a tendon with
    damping and armature. Its ``M, h, g``, forward dynamics, damping and potential energy equal
    the clean arm7's to 1e-12 (in fact bit for bit: the same arithmetic)."""
    text = _arm7_text()
    text = text.replace('<option gravity="0 0 -9.81"/>',
                        '<option gravity="0 0 -3" density="1.2" viscosity="0.5" wind="1 2 0">'
                        '<flag gravity="disable" energy="enable"/></option>')
    text = text.replace('<geom contype="0" conaffinity="0" group="1"/>',
                        '<geom contype="1" conaffinity="1" group="1"/>')
    text = text.replace('type="hinge"', 'type="hinge" range="-0.2 0.2" stiffness="40" '
                        'springref="0.3" frictionloss="2"')
    text = re.sub(r'<body name="(arm_link\d)"', r'<body name="\1" gravcomp="0.5"', text)
    text = text.replace("<worldbody>", '<worldbody>\n    <geom type="plane" size="5 5 0.1" '
                        'pos="0 0 0.5"/>')
    text = text.replace("</worldbody>", """</worldbody>
  <actuator><position joint="arm_2" kp="100"/><motor joint="arm_4" gear="3"/></actuator>
  <equality><joint joint1="arm_1" joint2="arm_3"/></equality>
  <tendon><fixed name="t" damping="5" armature="0.2"><joint joint="arm_2" coef="1"/>
    <joint joint="arm_4" coef="1"/></fixed></tendon>""")
    path = tmp_path / "loaded.xml"
    path.write_text(text, encoding="utf-8")
    loaded, plain = SpatialRobot(str(path)), ROBOTS["arm7"]
    for q, qd, tau in random_states(loaded.joint_types, 10, seed=27):
        assert close(loaded.mass_matrix(q), plain.mass_matrix(q), 1e-12) <= 1
        assert close(loaded.coriolis(q, qd), plain.coriolis(q, qd), 1e-12) <= 1
        assert close(loaded.gravity(q), plain.gravity(q), 1e-12) <= 1
        assert close(loaded.forward_dynamics(q, qd, tau), plain.forward_dynamics(q, qd, tau),
                     1e-12) <= 1
        assert loaded.damping(qd) == [0.0] * 7
        assert close(loaded.potential_energy(q), plain.potential_energy(q), 1e-12) <= 1


def test_a_massless_carriage_is_merged_exactly():
    """The URDF mobile base needs two massless carriage links (one joint per link); MuJoCo
    refuses a moving body without mass, so ``SpatialRobot`` folds them into the base (their
    joints first, in order). The result is the MJCF model (all three joints in one body): the
    same joints, and ``M``, ``g``, forward dynamics and pose equal to 1e-12; the carriages are
    no longer offered as tips."""
    mjcf = ROBOTS["mobile-manipulator"]
    urdf = SpatialRobot(str(BUILTIN["mobile-manipulator"].urdf))
    assert urdf.joint_names == mjcf.joint_names
    assert "base_x_link" not in urdf.frames() and "base" in urdf.frames()
    for q, qd, tau in random_states(urdf.joint_types, 10, seed=28):
        assert close(urdf.mass_matrix(q), mjcf.mass_matrix(q), 1e-12) <= 1
        assert close(urdf.gravity(q), mjcf.gravity(q), 1e-12) <= 1
        assert close(urdf.forward_dynamics(q, qd, tau), mjcf.forward_dynamics(q, qd, tau),
                     1e-12) <= 1
        assert close(urdf.forward_kinematics(q), mjcf.forward_kinematics(q), 1e-12) <= 1


def test_builtin_table_matches_spec_11():
    """``BUILTIN``: per robot the joint order of its model, q0 (SPEC: arm (0, 0.6, 0, -1.4, 0,
    0.9, 0), base (0, 0, 0), spine (0, 0.1, 0.1)), ``D_q`` (1 per arm joint, 0 per base or
    spine joint), C#2's joints (the base, the spine; arm_1 for arm7 alone) and both files."""
    for name, info in BUILTIN.items():
        robot = ROBOTS[name]
        assert info.joint_names == robot.joint_names and info.tip == "tip"
        assert info.q0 == Q0[name]
        assert info.D_q == tuple(1.0 if j.startswith("arm_") else 0.0 for j in info.joint_names)
        assert set(info.c2_joints) <= set(info.joint_names)
        assert info.mjcf.is_file() and info.urdf.is_file()
    assert BUILTIN["mobile-manipulator"].c2_joints == ("base_x", "base_y", "base_yaw")
    assert BUILTIN["upper-body"].c2_joints == ("spine_yaw", "spine_pitch1", "spine_pitch2")
    assert BUILTIN["arm7"].c2_joints == ("arm_1",)
    # the arm's uniform cylinders (SPEC): radius 0.05 m in the files' geometry
    assert f'size="{ARM_R} ' in BUILTIN["arm7"].mjcf.read_text(encoding="utf-8")

"""``SpatialRobot`` (MuJoCo) against an independent rigid-body library (SPEC 11 "Checks").

The oracle is Pinocchio, built joint by joint from SPEC 11's numbers in ``spec11.py`` (not from
the project's files, not from their writer). Every default robot is loaded from its MJCF file
AND from its URDF file, and ``M, h, g, f`` (position and rotation), ``J`` and the forward
dynamics are compared at 20 random states (seeded).

Tolerance: 1e-10, absolute where the quantity is below one and relative to its largest element
where it is larger (``spec11.close``; ``g`` reaches ~200 Nm, ``M`` ~50 kg). Both libraries are
exact rigid-body algorithms in double precision: they agree to ~1e-14 relative (rounding), while
any modelling difference (a wrong inertia, centre of mass, offset, axis or joint order, a
dropped massless carriage) shows at 1e-6 or far above. So 1e-10 separates the two by four orders
of magnitude either way.

A second, file-level check loads the URDF files into Pinocchio (``buildModelFromUrdf``): the
files themselves carry SPEC 11 (against the oracle) and MuJoCo reads them as Pinocchio does.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from wavecosim.plant.robots import BUILTIN
from wavecosim.plant.spatial import SpatialRobot

from tests.robots.spec11 import NAMES, Oracle, build, close, joint_names, random_states

FORMATS = ("mjcf", "urdf")
STATES = 20


@pytest.fixture(scope="module", params=[(n, f) for n in NAMES for f in FORMATS],
                ids=lambda p: f"{p[0]}-{p[1]}")
def robot_and_oracle(request):
    name, kind = request.param
    return SpatialRobot(str(BUILTIN[name].path(kind))), Oracle(build(name))


def test_joint_order_and_names_are_spec_11s(robot_and_oracle):
    """The model's joints are SPEC 11's, in its order (the oracle's), all 1-DOF of the right
    type: the per-joint comparisons below compare the same joints."""
    robot, oracle = robot_and_oracle
    assert robot.joint_names == joint_names(oracle.model)
    slides = {"base_x", "base_y"}
    assert robot.joint_types == tuple("slide" if j in slides else "hinge"
                                      for j in robot.joint_names)


def test_dynamics_terms_equal_pinocchio(robot_and_oracle):
    """``M`` (n x n), ``h`` (Coriolis/centrifugal only), ``g`` and the forward dynamics
    (against Pinocchio's ABA) agree to 1e-10 (see the module's docstring) at 20 random states."""
    robot, oracle = robot_and_oracle
    for q, qd, tau in random_states(robot.joint_types, STATES, seed=11):
        assert close(robot.mass_matrix(q), oracle.M(q)) <= 1
        assert close(robot.coriolis(q, qd), oracle.h(q, qd)) <= 1
        assert close(robot.gravity(q), oracle.g(q)) <= 1
        assert close(robot.forward_dynamics(q, qd, tau), oracle.qdd(q, qd, tau)) <= 1


def test_kinematics_equal_pinocchio(robot_and_oracle):
    """The tip's position, rotation matrix (row-major in the pose) and world-aligned geometric
    Jacobian (rows v, omega) agree to 1e-10 at 20 random states; forward_kinematics,
    gravity_and_pose and kinematics give the same pose."""
    robot, oracle = robot_and_oracle
    for q, _, _ in random_states(robot.joint_types, STATES, seed=12):
        pose, J = robot.kinematics(q)
        p, R = oracle.pose(q)
        assert len(pose) == robot.pose_size == 12
        assert close(pose[:3], p) <= 1
        assert close(np.reshape(pose[3:], (3, 3)), R) <= 1
        assert close(J, oracle.J(q)) <= 1
        assert robot.forward_kinematics(q) == pose
        g, pose_g = robot.gravity_and_pose(q)
        assert pose_g == pose and g == robot.gravity(q)


def test_energies_equal_pinocchio(robot_and_oracle):
    """Kinetic and potential energy (gravity only, zero with every centre of mass at z = 0)
    agree with Pinocchio's to 1e-10 (relative above 1 J)."""
    robot, oracle = robot_and_oracle
    for q, qd, _ in random_states(robot.joint_types, STATES, seed=13):
        kinetic, potential = oracle.energy(q, qd)
        assert close(robot.kinetic_energy(q, qd), kinetic) <= 1
        assert close(robot.potential_energy(q), potential) <= 1
        assert robot.energy(q, qd) == robot.kinetic_energy(q, qd) + robot.potential_energy(q)


def test_gravity_jacobian_equals_pinocchios_analytic_derivative(robot_and_oracle):
    """``gravity_jacobian`` (central differences, h = 1e-5) against Pinocchio's analytic
    ``dg/dq``, for all joints and for the C#2 set: to 1e-8 of the largest element. Central
    differences err by ~h^2/6 |g'''| + eps |g|/h ~ 1e-9 of |g| here (measured ~2e-10), while the
    q2bar contraction check needs ~1e-6 only."""
    robot, oracle = robot_and_oracle
    c2 = [robot.joint_names.index(j) for j in BUILTIN[robot.name].c2_joints]
    for q, _, _ in random_states(robot.joint_types, 5, seed=14):
        exact = oracle.dg(q)
        assert close(robot.gravity_jacobian(q, range(robot.n)), exact, 1e-8) <= 1
        assert close(robot.gravity_jacobian(q, c2), exact[np.ix_(c2, c2)], 1e-8) <= 1


def test_twist_is_J_times_qd(robot_and_oracle):
    """``pose_and_twist`` (MuJoCo's object velocity) equals ``J qd`` of Pinocchio's Jacobian to
    1e-10 and its pose is bit for bit ``forward_kinematics``'s."""
    robot, oracle = robot_and_oracle
    for q, qd, _ in random_states(robot.joint_types, STATES, seed=15):
        pose, twist = robot.pose_and_twist(q, qd)
        assert pose == robot.forward_kinematics(q)
        assert close(twist, oracle.J(q) @ np.array(qd)) <= 1


@pytest.mark.parametrize("name", NAMES)
def test_urdf_read_by_pinocchio_is_spec_11(name):
    """File-level check: Pinocchio's own URDF reader gives a model whose joints, ``M``, ``g``,
    tip pose and Jacobian equal the oracle's (1e-10), and equal ``SpatialRobot``'s from the
    same file (MuJoCo's reading, with the massless carriages merged)."""
    path = str(BUILTIN[name].urdf)
    from_file = pin.buildModelFromUrdf(path)
    assert list(from_file.gravity.linear) == [0.0, 0.0, -9.81]
    file_oracle, oracle = Oracle(from_file), Oracle(build(name))
    robot = SpatialRobot(path)
    assert joint_names(from_file) == joint_names(oracle.model) == robot.joint_names
    for q, qd, _ in random_states(robot.joint_types, STATES, seed=16):
        assert close(file_oracle.M(q), oracle.M(q)) <= 1
        assert close(robot.mass_matrix(q), file_oracle.M(q)) <= 1
        assert close(file_oracle.g(q), oracle.g(q)) <= 1
        assert close(robot.gravity(q), file_oracle.g(q)) <= 1
        assert close(file_oracle.h(q, qd), oracle.h(q, qd)) <= 1
        p, R = file_oracle.pose(q)
        p0, R0 = oracle.pose(q)
        assert close(p, p0) <= 1 and close(R, R0) <= 1
        assert close(file_oracle.J(q), oracle.J(q)) <= 1


def test_a_body_as_the_tip():
    """``tip`` may name a body: ``arm_link7``'s frame is joint 7's frame, whose pose, Jacobian
    and twist equal Pinocchio's frame on joint 7 (1e-10); a tip site of the same robot sits
    0.126 m further along the frame's z axis."""
    model = build("arm7")
    model.addFrame(pin.Frame("link7", model.getJointId("arm_7"), pin.SE3.Identity(),
                             pin.FrameType.OP_FRAME))
    oracle = Oracle(model, "link7")
    robot = SpatialRobot("arm7", tip="arm_link7")
    at_tip = SpatialRobot("arm7")
    for q, qd, _ in random_states(robot.joint_types, STATES, seed=17):
        pose, J = robot.kinematics(q)
        p, R = oracle.pose(q)
        assert close(pose[:3], p) <= 1 and close(np.reshape(pose[3:], (3, 3)), R) <= 1
        assert close(J, oracle.J(q)) <= 1
        assert close(robot.pose_and_twist(q, qd)[1], oracle.J(q) @ np.array(qd)) <= 1
        tip = at_tip.forward_kinematics(q)
        assert close(tip[:3], p + 0.126 * R[:, 2]) <= 1
        assert close(tip[3:], pose[3:]) <= 1

"""A robot of example-robot-data (the optional extra ``wavecosim[robots]``) by name: used when
installed, and required when CI is set (.ci/run installs it)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from wavecosim.plant.robots.example import example_robot, example_robots
from wavecosim.plant.spatial import SpatialRobot

if not example_robots():
    if os.environ.get("CI"):
        raise RuntimeError("example-robot-data is not installed, and CI is set: .ci/run "
                           "installs it (pip install 'wavecosim[robots]')")
    pytest.skip("example-robot-data is not installed (optional: wavecosim[robots])",
                allow_module_level=True)


def test_panda_from_its_urdf_agrees_with_pinocchio():
    """Franka's Panda from example-robot-data's URDF (its meshes left out: only joints and
    inertials count): M, g and the Jacobian of panda_link8 equal Pinocchio's model of the same
    file to 1e-10 (absolute below one, relative above) at 10 seeded random states."""
    import pinocchio as pin
    path = example_robot("panda")
    robot = SpatialRobot(str(path), tip="panda_link8")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    fid = model.getFrameId("panda_link8")
    assert tuple(model.names)[1:] == robot.joint_names
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = rng.uniform(-2.0, 2.0, robot.n)
        M = np.array(robot.mass_matrix(list(q)))
        Mp = pin.crba(model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        g = np.array(robot.gravity(list(q)))
        gp = pin.computeGeneralizedGravity(model, data, q)
        _, J = robot.kinematics(list(q))
        Jp = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        for ours, theirs in ((M, Mp), (g, gp), (np.array(J), Jp)):
            scale = max(1.0, float(np.max(np.abs(theirs))))
            assert np.max(np.abs(ours - theirs)) <= 1e-10 * scale


def test_a_robot_by_name_runs_with_section_vi(tmp_path):
    """`run --robot panda` with two joints on C#2: the run completes and the step is taken:
    after 0.5 s the x error is below a fifth of the 0.10 m step and the channel's energy was
    never negative (the run would have stopped)."""
    from wavecosim.cosim.app.system.scenarios import build
    built = build("wave-no-virtual-inertia", {
        "robot": str(example_robot("panda")), "tip": "panda_link8",
        "c2_joints": ("panda_joint1", "panda_joint2"), "stop": 0.5, "record_every": 10},
        backend="inprocess")
    result = built.execution().run()
    assert result.status == "complete", result.message
    assert abs(result.column("e_true.x")[-1]) < 0.02
    assert result.column("E_channel").min() >= -1e-9


def test_an_unknown_name_offers_the_closest():
    from wavecosim.parameters import ParameterError
    with pytest.raises(ParameterError, match="closest: panda"):
        example_robot("pandaa")

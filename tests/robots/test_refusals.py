"""What ``SpatialRobot`` refuses, each with a ``ParameterError`` whose message names the offender
(asserted on the text): a free or a ball joint (MJCF and URDF), an unknown tip (the closest
frame names offered), a missing file, a file that is neither MJCF nor URDF, an unknown built-in
name, an out-of-range g0, vectors of the wrong length, bad joint index sets."""

from __future__ import annotations

import pytest
from wavecosim.parameters import ParameterError
from wavecosim.plant.robots import BUILTIN
from wavecosim.plant.spatial import SpatialRobot

_INERTIAL = '<inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>'


def _mjcf(tmp_path, body: str, name: str = "model.xml"):
    path = tmp_path / name
    path.write_text(f'<mujoco><worldbody>{body}</worldbody></mujoco>', encoding="utf-8")
    return str(path)


def test_free_joint_is_refused_naming_it(tmp_path):
    """A floating body (``freejoint``, 6 DOF): refused, naming the joint and 'free'."""
    path = _mjcf(tmp_path, f'<body name="hull"><freejoint name="float"/>{_INERTIAL}'
                           f'<site name="tip"/></body>')
    with pytest.raises(ParameterError, match=r"joint 'float' of body 'hull' is a free joint"):
        SpatialRobot(path)


def test_unnamed_free_joint_is_refused_naming_its_body(tmp_path):
    """An unnamed free joint is named by its index and its body."""
    path = _mjcf(tmp_path, f'<body name="hull"><freejoint/>{_INERTIAL}<site name="tip"/></body>')
    with pytest.raises(ParameterError, match=r"joint #0 \(unnamed\) of body 'hull' is a free"):
        SpatialRobot(path)


def test_ball_joint_is_refused_naming_it(tmp_path):
    """A ball joint (3 DOF) after a hinge: refused, naming the ball joint and 'ball'."""
    path = _mjcf(tmp_path, f'<body name="a"><joint name="elbow" type="hinge"/>{_INERTIAL}'
                           f'<body name="b"><joint name="shoulder" type="ball"/>{_INERTIAL}'
                           f'<site name="tip"/></body></body>')
    with pytest.raises(ParameterError) as info:
        SpatialRobot(path)
    assert "joint 'shoulder'" in str(info.value) and "ball joint" in str(info.value)
    assert "hinge, slide" in str(info.value)


def test_urdf_floating_joint_is_refused_naming_it(tmp_path):
    """URDF's "floating" joint (MuJoCo's free joint) is refused by name too."""
    path = tmp_path / "floater.urdf"
    path.write_text("""<?xml version="1.0"?>
<robot name="floater">
  <link name="anchor"/>
  <link name="hull"><inertial><origin xyz="0 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="float" type="floating"><parent link="anchor"/><child link="hull"/></joint>
</robot>
""", encoding="utf-8")
    with pytest.raises(ParameterError, match=r"joint 'float' of body 'hull' is a free joint"):
        SpatialRobot(str(path), tip="hull")


def test_unknown_tip_offers_the_closest_frames():
    """An unknown tip names itself, the file and the closest frame names."""
    with pytest.raises(ParameterError) as info:
        SpatialRobot("arm7", tip="tipp")
    text = str(info.value)
    assert "tip frame 'tipp' not found in arm7.xml" in text
    assert "closest: tip" in text and "arm_link7" in text
    assert info.value.parameter == "tip"
    with pytest.raises(ParameterError, match=r"closest: arm_link7"):
        SpatialRobot(str(BUILTIN["arm7"].urdf), tip="arm_link_7")


def test_missing_file_is_refused(tmp_path):
    """A model file that does not exist: refused, naming the path."""
    missing = str(tmp_path / "nowhere" / "robot.urdf")
    with pytest.raises(ParameterError, match=r"robot model file '.*robot\.urdf' not found"):
        SpatialRobot(missing)


def test_a_file_neither_mjcf_nor_urdf_is_refused(tmp_path):
    """A file with another suffix (it exists): refused, naming it, its suffix and the two
    accepted formats."""
    path = tmp_path / "robot.sdf"
    path.write_text("<sdf/>", encoding="utf-8")
    with pytest.raises(ParameterError) as info:
        SpatialRobot(str(path))
    text = str(info.value)
    assert "robot.sdf" in text and "'.sdf'" in text and "(.xml)" in text and "(.urdf)" in text


def test_unknown_builtin_name_offers_the_builtin_names():
    """A name that is neither a built-in robot nor a file: the built-in names and the closest
    one are offered."""
    with pytest.raises(ParameterError) as info:
        SpatialRobot("arm8")
    text = str(info.value)
    assert "'arm8'" in text and "did you mean 'arm7'" in text
    assert "mobile-manipulator" in text and "upper-body" in text
    with pytest.raises(ParameterError, match=r"built-in robot name"):
        SpatialRobot(42)


def test_unreadable_file_is_refused_with_mujocos_message(tmp_path):
    """A broken MJCF file: refused, naming the file and passing on MuJoCo's parser message."""
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco><worldbody><body></mujoco>", encoding="utf-8")
    with pytest.raises(ParameterError, match=r"broken\.xml' could not be read"):
        SpatialRobot(str(path))


def test_g0_out_of_range_is_refused():
    """g0 is a declared parameter (0 <= g0 <= 100 m/s2): a negative value is refused naming
    it and the range."""
    with pytest.raises(ParameterError, match=r"parameter 'g0'.*0 <= g0 <= 100"):
        SpatialRobot("arm7", g0=-1.0)


@pytest.mark.parametrize("call, name", [
    (lambda r, v, w: r.forward_dynamics(w, v, v), "q"),
    (lambda r, v, w: r.forward_dynamics(v, w, v), "qd"),
    (lambda r, v, w: r.forward_dynamics(v, v, w), "tau"),
    (lambda r, v, w: r.kinematics(w), "q"),
    (lambda r, v, w: r.forward_kinematics(w), "q"),
    (lambda r, v, w: r.pose_and_twist(v, w), "qd"),
    (lambda r, v, w: r.gravity(w), "q"),
    (lambda r, v, w: r.gravity_and_pose(w), "q"),
    (lambda r, v, w: r.mass_matrix(w), "q"),
    (lambda r, v, w: r.coriolis(v, w), "qd"),
    (lambda r, v, w: r.damping(w), "qd"),
    (lambda r, v, w: r.rk4_step(v, w, v, 1e-4), "qd"),
    (lambda r, v, w: r.energy(w, v), "q"),
    (lambda r, v, w: r.joint_positions(w), "q"),
    (lambda r, v, w: r.gravity_jacobian(w, [0]), "q"),
    (lambda r, v, w: r.check_vector("pose", v, 12), "pose"),
])
def test_wrong_vector_lengths_are_refused_naming_the_vector(call, name):
    """A vector of the wrong length (6 or 7 entries where the 7-joint arm needs 7, 12): a
    ParameterError naming the vector, the given and the needed length; one entry is refused
    too (numpy would broadcast it silently)."""
    robot = SpatialRobot("arm7")
    right, wrong = [0.1] * 7, [0.1] * 6
    with pytest.raises(ParameterError) as info:
        call(robot, right, wrong)
    need = 12 if name == "pose" else 7
    have = 7 if name == "pose" else 6
    assert str(info.value) == f"{name} has {have} values but the robot 'arm7' needs {need}"
    assert info.value.parameter == name
    with pytest.raises(ParameterError, match="has 1 values"):
        robot.gravity([0.1])


@pytest.mark.parametrize("joints", [[], [7], [-1], [0, 0], [0.5], ["a"], None])
def test_bad_joint_sets_of_the_gravity_jacobian_are_refused(joints):
    """Joint index sets must be distinct integers 0 <= k < n: anything else is refused naming
    the set, the range and the joints."""
    robot = SpatialRobot("arm7")
    with pytest.raises(ParameterError, match=r"expected distinct joint indices 0 <= k < 7 "
                                             r"\(joints of 'arm7': arm_1, arm_2"):
        robot.gravity_jacobian([0.0] * 7, joints)

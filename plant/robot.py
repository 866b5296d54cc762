"""The robot model every part of the loop uses (the plant, C#1, C#2, law (3), the studies), and
the parameters that choose it.

Two implementations share one interface:

* :class:`plant.arm.PlanarArm`: the paper's planar arm (``robot = ""``; its links ``l``, masses
  ``m`` and ``g0``), task space ``(x, y, phi)``;
* :class:`plant.spatial.SpatialRobot`: any tree of 1-DOF joints from a model file (MJCF or
  URDF) through MuJoCo (``robot`` = a built-in robot's name or a file), task space the pose of
  the frame ``tip`` in SE(3) (SPEC section 11).

The interface: ``n``, ``joint_names``, ``task`` ("planar" or "spatial"), ``task_size`` (3 or 6,
the rows of ``J``), ``pose_size`` (3, or 12: position and rotation matrix row by row),
``check_vector``, ``forward_kinematics``, ``kinematics`` (pose and ``J``), ``pose_and_twist``,
``gravity``, ``gravity_and_pose``, ``gravity_jacobian``, ``mass_matrix``, ``coriolis``,
``forward_dynamics``, ``rk4_step``, ``kinetic_energy``, ``potential_energy``, ``energy``,
``joint_positions``. Task errors and targets are `controllers.task`'s.

MuJoCo is imported only when a spatial robot is built: the planar arm needs the standard library
only (this module travels inside every FMU).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Mapping

from ..parameters import Parameter, ParameterError, ParameterSet, closest

__all__ = ["ROBOT_PARAMETERS", "RobotInfo", "robot_info", "robot_model", "is_spatial",
           "joint_numbers", "spatial_defaults", "JOINT_GAINS", "SPATIAL_TASK"]

ROBOT_PARAMETERS = ParameterSet("plant", [
    Parameter("robot", "", "the robot: '' for the planar arm of l, m, g0; or a built-in spatial "
              "robot ('mobile-manipulator', 'upper-body', 'arm7') or a model file (.xml MJCF, "
              ".urdf URDF)", "", kind="text"),
    Parameter("tip", "", "the task frame of a spatial robot (a body, site or link of its model "
              "file)", "tip", kind="text"),
    Parameter("armature", "kg m2", "a spatial robot's joint armature (reflected rotor inertia; "
              "kg for a prismatic joint), one per joint, in place of its model file's (none: the "
              "file's)", None, low=0.0, high=1e3, kind="vector", optional=True),
])

#: The armature [kg m^2] of each arm joint of the built-in robots: a geared motor's reflected
#: rotor inertia. SPEC section 11's bodies alone give the wrist roll (arm_7) 3.75e-4 kg m^2,
#: which the sampled damping d_r + D_q = 11 Nms/rad at dt = 0.1 ms drives unstable
#: (D dt / I = 2.9 > 2; law (3) without delay diverges in 3 ms): with 0.01 it is 0.11.
ARM_ARMATURE = 0.01


@dataclass(frozen=True)
class RobotInfo:
    """What the parameters need to know of a robot before anything is built: its joints, its
    task space, and (a built-in robot) its defaults."""
    source: str                          #: '' (planar) or the model file's path
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]         #: "hinge" or "slide" per joint
    task_size: int                       #: 3 (x, y, phi) or 6 (v; omega)
    pose_size: int                       #: 3 or 12
    defaults: tuple = ()                 #: (name, value) pairs: a built-in robot's own

    @property
    def n(self) -> int:
        return len(self.joint_names)


def is_spatial(p: Mapping[str, Any]) -> bool:
    """Whether parameters ``p`` choose a spatial robot."""
    return bool(p.get("robot", ""))


#: The wave channel's gains per kind of C#2 joint (SPEC section 11): stiffness K, damping B of
#: C#2's PD and wave impedance b, for a revolute joint (Nm/rad, Nms/rad, Nms/rad) and a prismatic
#: one (N/m, Ns/m, Ns/m).
JOINT_GAINS = {"hinge": (2000.0, 200.0, 20.0), "slide": (20000.0, 2000.0, 200.0)}
#: Local joint damping D_q [Nms/rad or Ns/m] of a C#1 joint of a robot from a model file
#: (SPEC section 11: 1 per arm joint); C#2's joints get none.
C1_JOINT_DAMPING = 1.0
#: The task-space gains and step of a spatial robot (SPEC section 11): K_t, k_r; D_t, d_r; the
#: target 0.10 m along world x.
SPATIAL_TASK = {"Kd": (1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0),
                "Dd": (100.0, 100.0, 100.0, 10.0, 10.0, 10.0),
                "r_step": (0.10, 0.0, 0.0, 0.0, 0.0, 0.0)}


def spatial_defaults(info: RobotInfo, c2: tuple[int, ...]) -> dict:
    """The defaults of a spatial robot's parameters once C#2's joints ``c2`` (0-based) are
    known: the task gains, C#2's K, B, b per joint by its kind, D_q (C#1's joints only), and
    a built-in robot's own start ``q0`` (a model file's: its zero configuration)."""
    kinds = [info.joint_types[j] for j in c2]
    out = dict(SPATIAL_TASK)
    out["K"] = tuple(JOINT_GAINS[k][0] for k in kinds)
    out["B"] = tuple(JOINT_GAINS[k][1] for k in kinds)
    out["b"] = tuple(JOINT_GAINS[k][2] for k in kinds)
    out["D_q"] = tuple(0.0 if j in c2 else C1_JOINT_DAMPING for j in range(info.n))
    out["q0"] = tuple([0.0] * info.n)
    out.update(dict(info.defaults))
    return out


@lru_cache(maxsize=64)
def _spatial_info(robot: str, tip: str) -> RobotInfo:
    from .spatial import SpatialRobot
    from .robots import BUILTIN
    model = SpatialRobot(robot, tip=tip)     # its joints and task space (not its armature)
    defaults: tuple = ()
    if robot in BUILTIN:
        b = BUILTIN[robot]
        defaults = (("q0", tuple(b.q0)), ("c2_joints", tuple(b.c2_joints)),
                    ("D_q", tuple(b.D_q)),
                    ("armature", tuple(ARM_ARMATURE if j.startswith("arm_") else 0.0
                                       for j in b.joint_names)))
    return RobotInfo(model.source, tuple(model.joint_names), tuple(model.joint_types),
                     model.task_size, model.pose_size, defaults)


def robot_info(p: Mapping[str, Any]) -> RobotInfo:
    """The :class:`RobotInfo` of parameters ``p`` (``robot``, ``tip``; for the planar arm the
    number of links ``l``)."""
    robot = ROBOT_PARAMETERS["robot"].validate(p.get("robot", ""), "plant")
    if not robot:
        n = len(p["l"])
        return RobotInfo("", tuple(f"joint {i + 1}" for i in range(n)), ("hinge",) * n, 3, 3)
    tip = ROBOT_PARAMETERS["tip"].validate(p.get("tip", "tip"), "plant")
    return _spatial_info(robot, tip)


def robot_model(p: Mapping[str, Any], l=None, m=None):
    """The robot model of parameters ``p``: a planar arm of links ``l`` and masses ``m``
    (default ``p["l"]``, ``p["m"]``: the controllers pass their own model's) and ``p["g0"]``,
    or the spatial robot ``p["robot"]`` with frame ``p["tip"]``."""
    if not is_spatial(p):
        from .arm import PlanarArm
        return PlanarArm(p["l"] if l is None else l, p["m"] if m is None else m, p["g0"])
    from .spatial import SpatialRobot
    return SpatialRobot(p["robot"], tip=p.get("tip", "tip"), g0=p["g0"],
                        armature=p.get("armature"))


def joint_numbers(joints, names: tuple[str, ...], parameter: str = "c2_joints") -> tuple:
    """``joints`` (numbers from 1, or joint names of the robot) as joint numbers from 1; a
    name the robot does not have is refused naming the closest."""
    out = []
    for j in (joints if isinstance(joints, (tuple, list)) else (joints,)):
        if isinstance(j, str):
            if j not in names:
                near = closest(j, names)
                hint = f"; closest: {', '.join(near)}" if near else ""
                raise ParameterError(
                    f"controller parameter '{parameter}': the robot has no joint {j!r}{hint}; "
                    f"its joints: {', '.join(names)}", parameter=parameter, value=joints,
                    owner="controller")
            out.append(names.index(j) + 1)
        else:
            out.append(j)
    return tuple(out)

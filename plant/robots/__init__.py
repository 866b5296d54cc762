"""The default spatial robots of SPEC section 11, shipped as model files (MJCF and URDF).

``BUILTIN[name]`` describes each of them: the paths of its two model files (written by
:mod:`wavecosim.plant.robots.write` from SPEC 11's numbers, committed, shipped as package data: no
download at run time), the task frame, C#2's joints, the start configuration and the controllers'
local joint damping, all in the model's joint order.

- ``arm7``: the 7-DOF arm alone on a fixed base. SPEC 11 names no C#2 joints for it; this package
  picks ``c2_joints = ("arm_1",)`` (the vertical first joint: gravity never loads it, so
  ``g_2 = 0`` as for the mobile base). ``D_q = 1 Nms/rad`` on every joint (all are arm joints,
  arm_1 included).
- ``mobile-manipulator``: C#2 = ``base_x, base_y, base_yaw`` (start 0, 0, 0; ``D_q = 0``), C#1 =
  the arm (``D_q = 1 Nms/rad``).
- ``upper-body``: C#2 = ``spine_yaw, spine_pitch1, spine_pitch2`` (start 0, 0.1, 0.1 rad;
  ``D_q = 0``), C#1 = the arm (``D_q = 1 Nms/rad``).

The arm starts at ``q0_arm = (0, 0.6, 0, -1.4, 0, 0.9, 0) rad`` in every robot. Nothing here is
about controller gains.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["ARM_JOINTS", "BUILTIN", "FOLDER", "Q0_ARM", "RobotInfo"]

FOLDER = Path(__file__).resolve().parent

#: SPEC 11: the arm's start configuration and its joint names
Q0_ARM = (0.0, 0.6, 0.0, -1.4, 0.0, 0.9, 0.0)
ARM_JOINTS = tuple(f"arm_{i}" for i in range(1, 8))
_D_ARM = (1.0,) * 7


@dataclass(frozen=True)
class RobotInfo:
    """One built-in robot.

    Attributes
    ----------
    name : str
        Its name (the key of :data:`BUILTIN`).
    mjcf, urdf : pathlib.Path
        The MJCF (``.xml``) and URDF (``.urdf``) model files (the same robot).
    tip : str
        The task frame (an MJCF site, a URDF link).
    joint_names : tuple of str
        Every joint in the model's order.
    c2_joints : tuple of str
        The joints C#2 measures and drives (SPEC 1, 11); the others are C#1's.
    q0 : tuple of float
        The start configuration [rad, m], one value per joint in the model's order.
    D_q : tuple of float
        The controllers' local joint damping [Nms/rad, Ns/m] per joint (SPEC 11 "Redundancy"):
        a controller property, NOT in the model files.
    doc : str
        One line on what it is.
    """

    name: str
    mjcf: Path
    urdf: Path
    tip: str
    joint_names: tuple[str, ...]
    c2_joints: tuple[str, ...]
    q0: tuple[float, ...]
    D_q: tuple[float, ...]
    doc: str

    def path(self, kind: str = "mjcf") -> Path:
        """The model file of ``kind`` "mjcf" or "urdf"."""
        return {"mjcf": self.mjcf, "urdf": self.urdf}[kind]


def _info(name: str, extra: tuple[str, ...], q_extra: tuple[float, ...],
          d_extra: tuple[float, ...], c2: tuple[str, ...], doc: str) -> RobotInfo:
    return RobotInfo(name=name, mjcf=FOLDER / f"{name}.xml", urdf=FOLDER / f"{name}.urdf",
                     tip="tip", joint_names=extra + ARM_JOINTS, c2_joints=c2,
                     q0=q_extra + Q0_ARM, D_q=d_extra + _D_ARM, doc=doc)


_BASE = ("base_x", "base_y", "base_yaw")
_SPINE = ("spine_yaw", "spine_pitch1", "spine_pitch2")

#: the default robots of SPEC 11, by name
BUILTIN: dict[str, RobotInfo] = {
    "arm7": _info("arm7", (), (), (), ("arm_1",),
                  "7-DOF arm (axes z y z y z y z) on a fixed base; C#2 = arm_1 (this package's "
                  "choice)"),
    "mobile-manipulator": _info("mobile-manipulator", _BASE, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                _BASE, "arm7 on a 30 kg mobile base (x, y, yaw); C#2 = the base"),
    "upper-body": _info("upper-body", _SPINE, (0.0, 0.1, 0.1), (0.0, 0.0, 0.0), _SPINE,
                        "humanoid upper body: 3-joint spine, arm7 on the chest; C#2 = the spine"),
}

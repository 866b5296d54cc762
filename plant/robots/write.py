"""Write the default spatial robots of SPEC section 11 as model files: MJCF (``.xml``) and URDF
(``.urdf``), from SPEC 11's numbers and nothing else.

Run ``python -m wavecosim.plant.robots.write`` to (re)write the six files next to this module;
``python -m wavecosim.plant.robots.write --check`` only compares them with what would be written
(exit status 1 on a difference). The files are committed and shipped as package data, and a test
(``tests/robots/test_model_files.py``) checks that they equal what this module writes now.

The robots
----------
- ``arm7``: the 7-DOF arm alone on a fixed base; joints ``arm_1`` ... ``arm_7`` with axes
  ``z y z y z y z``; in the zero configuration the joint origins lie on the arm's +z axis at
  ``0, 0.36, 0.57, 0.78, 0.98, 1.18, 1.26 m`` and the task frame ``tip`` (same orientation as
  joint 7's frame) at ``1.386 m``. Link i is a uniform solid cylinder of radius 0.05 m from joint
  i's origin to the next origin (link 7: to the tip).
- ``mobile-manipulator``: joints ``base_x``, ``base_y`` (slide along world x, y) and ``base_yaw``
  (hinge about world z), in that order, on a 30 kg box base 0.6 x 0.5 x 0.3 m centred 0.15 m
  above the joints' origin; arm7 mounted upright at (0.1, 0, 0.3) m in the base frame.
- ``upper-body``: fixed pelvis; ``spine_yaw`` (z) at 0.9 m height with a 1 kg box
  0.1 x 0.1 x 0.05 m centred on it; ``spine_pitch1`` (y) at the same point with a 6 kg solid
  cylinder of radius 0.1 m up to ``spine_pitch2`` (y) 0.25 m higher; on it an 8 kg chest box
  0.25 x 0.4 x 0.35 m (x, y, z) centred 0.175 m above it; arm7 mounted on the chest at
  (0, -0.2, 0.25) m from ``spine_pitch2``, turned +90 deg about y (its zero configuration points
  along +x).

What the files contain
----------------------
Every body has an EXPLICIT inertial (mass, centre of mass, diagonal inertia about the centre of
mass, principal axes along the body frame): solid cylinder along z ``Ixx = Iyy = m (3 r^2 +
L^2)/12, Izz = m r^2/2``; box of sides a, b, c ``Ixx = m (b^2 + c^2)/12`` and so on. MJCF sets
``inertiafromgeom="false"`` so that MuJoCo never infers an inertia from geometry; the geoms
(cylinders, boxes) are visual only (``contype = conaffinity = 0``) and URDF has ``<visual>``
elements only (no ``<collision>``). Gravity is -9.81 m/s^2 along world z (MJCF ``<option>``; URDF
has no gravity: the loader supplies it). No joint damping, armature, friction, springs, limits or
actuators are written: the arm's ``D_q = 1 Nms/rad`` is the CONTROLLERS' local damping
(SPEC 11 "Redundancy"), not a plant property, and lives in ``BUILTIN[...].D_q``.

Joint limits: URDF requires a ``<limit>`` on revolute and prismatic joints (``continuous`` would
make Pinocchio use a (cos, sin) joint with nq = 2), so the URDF files carry +-pi rad for hinges and
+-10 m for slides, with effort and velocity limits that nothing uses; the MJCF files have no
limits. ``SpatialRobot`` disables limits in any case (SPEC 11: plain rigid-body dynamics).

Bodies with several joints (the mobile base)
--------------------------------------------
MJCF puts the three base joints in the one base body: MuJoCo applies the joints of a body in
order, each about the body frame as moved by the joints before it, which is exactly the chain
world -> slide x -> slide y -> hinge z, with no intermediate body at all. URDF allows one joint
per link, so the URDF has two intermediate links ``base_x_link`` and ``base_y_link`` with an
explicit ZERO inertial (mass 0, inertia 0): a massless link adds nothing to any term of the
dynamics. Pinocchio reads them as they are. MuJoCo refuses a moving body without mass ("mass and
inertia of moving bodies must be larger than mjMINVAL"); ``SpatialRobot`` therefore folds each
massless moving link with a single child into that child before compiling (its joints first, in
order, re-expressed in the child's frame): the MJCF model exactly. No mass is invented anywhere
(a small mass on the x carriage would pass MuJoCo's check, but it moves along x only: it would add
to the inertia along x and not along y, which no other mass can cancel), so the URDF and the
MJCF are the same dynamical system; the tests compare both with an independent Pinocchio model
to 1e-10, and the URDF read by Pinocchio too.

Fixed frames in URDF
--------------------
The task frame ``tip`` is an MJCF site on link 7 and, in URDF, a link ``tip`` attached to
``arm_link7`` by the fixed joint ``tip_mount`` (no inertial). MuJoCo fuses static bodies with
their parent when it imports URDF (``fusestatic`` defaults to true there), which would make the
``tip`` body disappear; ``SpatialRobot`` turns that off on the spec before compiling. The URDF
root links (``arm_base``, ``ground``, ``pelvis``) are massless and fixed to the world.

Numbers are written rounded to 15 significant digits (the formulas' last-bit noise dropped:
``30 (0.6^2 + 0.3^2)/12`` is written ``1.125``, not ``1.1249999999999998``), whole numbers without a
decimal point; differences of the SPEC's heights are rounded to 12 decimals first (``0.57 - 0.36``
is written ``0.21``, not ``0.20999999999999996``). The rounding changes no value by more than
5e-15 relative.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "FOLDER",
    "ROBOTS",
    "ROBOT_NAMES",
    "Body",
    "Joint",
    "arm7_chain",
    "main",
    "mjcf",
    "urdf",
    "write",
]

FOLDER = Path(__file__).resolve().parent

#: SPEC 11: the 7-DOF arm
ARM_HEIGHTS = (0.0, 0.36, 0.57, 0.78, 0.98, 1.18, 1.26)
ARM_TIP = 1.386
ARM_AXES = ("z", "y", "z", "y", "z", "y", "z")
ARM_MASSES = (4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3)
ARM_RADIUS = 0.05
GRAVITY = (0.0, 0.0, -9.81)

_AXIS = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_ARM_RGBA = "0.85 0.55 0.2 1"
_BODY_RGBA = "0.4 0.45 0.55 1"


@dataclass(frozen=True)
class Joint:
    """A 1-DOF joint: ``kind`` "hinge" (URDF revolute) or "slide" (URDF prismatic), unit axis in
    the body frame."""
    name: str
    kind: str
    axis: tuple[float, float, float]


@dataclass
class Body:
    """A rigid body of the tree.

    ``pos`` and ``rot_y`` (a rotation about the parent's y axis, radians) place the body frame in
    its parent's frame in the zero configuration; the joints sit at the body frame's origin.
    ``inertia`` is the diagonal inertia about the centre of mass ``com`` (body frame axes).
    ``shapes`` are visual: ``("cylinder", radius, length, centre)`` (axis along z) or
    ``("box", (a, b, c), centre)`` (full side lengths).
    """
    name: str
    pos: tuple[float, float, float]
    joints: list[Joint]
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]
    shapes: list[tuple] = field(default_factory=list)
    rgba: str = _BODY_RGBA
    rot_y: float = 0.0
    sites: list[tuple[str, tuple[float, float, float]]] = field(default_factory=list)
    children: list[Body] = field(default_factory=list)


@dataclass(frozen=True)
class Robot:
    """A robot: its name, the URDF root link's name (fixed to the world) and the root bodies."""
    name: str
    urdf_root: str
    bodies: tuple[Body, ...]
    doc: str


def _r(x: float) -> float:
    return round(x, 12) + 0.0          # + 0.0: never write "-0.0"


def cylinder_inertia(m: float, r: float, length: float) -> tuple[float, float, float]:
    """Solid cylinder along z about its centre of mass: ``(Ixx, Iyy, Izz)``."""
    side = m * (3.0 * r * r + length * length) / 12.0
    return (side, side, m * r * r / 2.0)


def box_inertia(m: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    """Solid box of sides a (x), b (y), c (z) about its centre of mass: ``(Ixx, Iyy, Izz)``."""
    return (m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0)


def arm7_chain(pos=(0.0, 0.0, 0.0), rot_y: float = 0.0) -> Body:
    """The 7-DOF arm of SPEC 11 as a chain of bodies ``arm_link1`` ... ``arm_link7`` (with the
    site ``tip`` on link 7), its base frame at ``pos`` turned ``rot_y`` about y in the parent."""
    points = ARM_HEIGHTS + (ARM_TIP,)
    root = None
    parent = None
    for i in range(7):
        length = _r(points[i + 1] - points[i])
        offset = pos if i == 0 else (0.0, 0.0, _r(points[i] - points[i - 1]))
        centre = (0.0, 0.0, _r(length / 2.0))
        body = Body(name=f"arm_link{i + 1}", pos=tuple(offset),
                    joints=[Joint(f"arm_{i + 1}", "hinge", _AXIS[ARM_AXES[i]])],
                    mass=ARM_MASSES[i], com=centre,
                    inertia=cylinder_inertia(ARM_MASSES[i], ARM_RADIUS, length),
                    shapes=[("cylinder", ARM_RADIUS, length, centre)], rgba=_ARM_RGBA,
                    rot_y=rot_y if i == 0 else 0.0)
        if i == 6:
            body.sites.append(("tip", (0.0, 0.0, length)))
        if parent is None:
            root = body
        else:
            parent.children.append(body)
        parent = body
    return root


def _arm7() -> Robot:
    return Robot("arm7", "arm_base", (arm7_chain(),),
                 "SPEC 11 7-DOF arm 'arm7' on a fixed base")


def _mobile_manipulator() -> Robot:
    base = Body(name="base", pos=(0.0, 0.0, 0.0),
                joints=[Joint("base_x", "slide", _AXIS["x"]), Joint("base_y", "slide", _AXIS["y"]),
                        Joint("base_yaw", "hinge", _AXIS["z"])],
                mass=30.0, com=(0.0, 0.0, 0.15), inertia=box_inertia(30.0, 0.6, 0.5, 0.3),
                shapes=[("box", (0.6, 0.5, 0.3), (0.0, 0.0, 0.15))])
    base.children.append(arm7_chain(pos=(0.1, 0.0, 0.3)))
    return Robot("mobile-manipulator", "ground", (base,),
                 "SPEC 11 'mobile-manipulator': base_x, base_y, base_yaw, then arm7 on the base")


def _upper_body() -> Robot:
    yaw = Body(name="spine_yaw_link", pos=(0.0, 0.0, 0.9),
               joints=[Joint("spine_yaw", "hinge", _AXIS["z"])],
               mass=1.0, com=(0.0, 0.0, 0.0), inertia=box_inertia(1.0, 0.1, 0.1, 0.05),
               shapes=[("box", (0.1, 0.1, 0.05), (0.0, 0.0, 0.0))])
    spine = Body(name="spine_link", pos=(0.0, 0.0, 0.0),
                 joints=[Joint("spine_pitch1", "hinge", _AXIS["y"])],
                 mass=6.0, com=(0.0, 0.0, 0.125), inertia=cylinder_inertia(6.0, 0.1, 0.25),
                 shapes=[("cylinder", 0.1, 0.25, (0.0, 0.0, 0.125))])
    chest = Body(name="chest", pos=(0.0, 0.0, 0.25),
                 joints=[Joint("spine_pitch2", "hinge", _AXIS["y"])],
                 mass=8.0, com=(0.0, 0.0, 0.175), inertia=box_inertia(8.0, 0.25, 0.4, 0.35),
                 shapes=[("box", (0.25, 0.4, 0.35), (0.0, 0.0, 0.175))])
    chest.children.append(arm7_chain(pos=(0.0, -0.2, 0.25), rot_y=math.pi / 2.0))
    spine.children.append(chest)
    yaw.children.append(spine)
    return Robot("upper-body", "pelvis", (yaw,),
                 "SPEC 11 'upper-body': spine_yaw, spine_pitch1, spine_pitch2, then arm7 on the "
                 "chest turned +90 deg about y")


#: every default robot of SPEC 11, by name
ROBOTS: dict[str, Robot] = {r.name: r for r in (_arm7(), _mobile_manipulator(), _upper_body())}
ROBOT_NAMES = tuple(ROBOTS)


# -- formatting -------------------------------------------------------------------------------
def _f(x: float) -> str:
    """``x`` to 15 significant digits (the formulas' last-bit noise dropped: 1.1249999999999998
    is written 1.125), whole numbers without a decimal point."""
    x = float(f"{float(x):.15g}") + 0.0
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def _v(v) -> str:
    return " ".join(_f(x) for x in v)


def _quat_y(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2.0), 0.0, math.sin(angle / 2.0), 0.0)


_HEADER = ("generated by wavecosim.plant.robots.write from the numbers of SPEC section 11; "
           "do not edit (run python -m wavecosim.plant.robots.write)")


# -- MJCF -------------------------------------------------------------------------------------
def _mjcf_body(b: Body, depth: int, out: list[str]) -> None:
    pad = "  " * depth
    rot = f' quat="{_v(_quat_y(b.rot_y))}"' if b.rot_y else ""
    out.append(f'{pad}<body name="{b.name}" pos="{_v(b.pos)}"{rot}>')
    for j in b.joints:
        out.append(f'{pad}  <joint name="{j.name}" type="{j.kind}" axis="{_v(j.axis)}"/>')
    out.append(f'{pad}  <inertial pos="{_v(b.com)}" mass="{_f(b.mass)}" '
               f'diaginertia="{_v(b.inertia)}"/>')
    for s in b.shapes:
        if s[0] == "cylinder":
            _, radius, length, centre = s
            out.append(f'{pad}  <geom type="cylinder" size="{_f(radius)} {_f(length / 2.0)}" '
                       f'pos="{_v(centre)}" rgba="{b.rgba}"/>')
        else:
            _, sides, centre = s
            out.append(f'{pad}  <geom type="box" size="{_v(x / 2.0 for x in sides)}" '
                       f'pos="{_v(centre)}" rgba="{b.rgba}"/>')
    for name, pos in b.sites:
        out.append(f'{pad}  <site name="{name}" pos="{_v(pos)}" size="0.02"/>')
    for c in b.children:
        _mjcf_body(c, depth + 1, out)
    out.append(f"{pad}</body>")


def mjcf(robot: Robot) -> str:
    """The MJCF text of ``robot``."""
    out = [f"<!-- {_HEADER} -->",
           f"<!-- {robot.doc} -->",
           f'<mujoco model="{robot.name}">',
           '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
           f'  <option gravity="{_v(GRAVITY)}"/>',
           "  <default>",
           '    <geom contype="0" conaffinity="0" group="1"/>',
           "  </default>",
           "  <worldbody>"]
    for b in robot.bodies:
        _mjcf_body(b, 2, out)
    out += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(out)


# -- URDF -------------------------------------------------------------------------------------
def _urdf_link(name: str, out: list[str], mass=None, com=None, inertia=None, shapes=(),
               rgba=None) -> None:
    out.append(f'  <link name="{name}">')
    if mass is not None:
        ixx, iyy, izz = inertia
        out += ["    <inertial>",
                f'      <origin xyz="{_v(com)}" rpy="0 0 0"/>',
                f'      <mass value="{_f(mass)}"/>',
                (f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" '
                 f'izz="{_f(izz)}"/>'),
                "    </inertial>"]
    for s in shapes:
        if s[0] == "cylinder":
            _, radius, length, centre = s
            geom = f'<cylinder radius="{_f(radius)}" length="{_f(length)}"/>'
        else:
            _, sides, centre = s
            geom = f'<box size="{_v(sides)}"/>'
        out += ["    <visual>",
                f'      <origin xyz="{_v(centre)}" rpy="0 0 0"/>',
                f"      <geometry>{geom}</geometry>",
                f'      <material name="{name}_colour"><color rgba="{rgba}"/></material>',
                "    </visual>"]
    out.append("  </link>")


def _urdf_joint(j: Joint | None, name: str, parent: str, child: str, pos, rot_y: float,
                out: list[str]) -> None:
    kind = "fixed" if j is None else {"hinge": "revolute", "slide": "prismatic"}[j.kind]
    out.append(f'  <joint name="{name}" type="{kind}">')
    out.append(f'    <parent link="{parent}"/>')
    out.append(f'    <child link="{child}"/>')
    out.append(f'    <origin xyz="{_v(pos)}" rpy="0 {_f(rot_y)} 0"/>')
    if j is not None:
        out.append(f'    <axis xyz="{_v(j.axis)}"/>')
        if j.kind == "hinge":
            out.append(f'    <limit lower="{_f(-math.pi)}" upper="{_f(math.pi)}" effort="1000" '
                       f'velocity="10"/>')
        else:
            out.append('    <limit lower="-10" upper="10" effort="100000" velocity="10"/>')
    out.append("  </joint>")


def _urdf_body(b: Body, parent: str, out: list[str]) -> None:
    # one link per joint: the body's frame and inertia go on the link of its LAST joint; the
    # links before it are massless carriages at the body's origin
    links = [f"{j.name}_link" for j in b.joints[:-1]] + [b.name]
    prev = parent
    for i, j in enumerate(b.joints):
        if i < len(b.joints) - 1:
            _urdf_link(links[i], out, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        else:
            _urdf_link(b.name, out, b.mass, b.com, b.inertia, b.shapes, b.rgba)
        first = i == 0
        _urdf_joint(j, j.name, prev, links[i], b.pos if first else (0.0, 0.0, 0.0),
                    b.rot_y if first else 0.0, out)
        prev = links[i]
    for name, pos in b.sites:
        _urdf_link(name, out)
        _urdf_joint(None, f"{name}_mount", b.name, name, pos, 0.0, out)
    for c in b.children:
        _urdf_body(c, b.name, out)


def urdf(robot: Robot) -> str:
    """The URDF text of ``robot``."""
    out = ['<?xml version="1.0"?>',
           f"<!-- {_HEADER} -->",
           (f"<!-- {robot.doc}; gravity {_v(GRAVITY)} m/s^2 (world z up), supplied by the "
            f"loader -->"),
           f'<robot name="{robot.name}">']
    _urdf_link(robot.urdf_root, out)
    for b in robot.bodies:
        _urdf_body(b, robot.urdf_root, out)
    out += ["</robot>", ""]
    return "\n".join(out)


# -- files ------------------------------------------------------------------------------------
def texts() -> dict[str, str]:
    """Every model file's name and text: ``{"arm7.xml": ..., "arm7.urdf": ..., ...}``."""
    out = {}
    for name, robot in ROBOTS.items():
        out[f"{name}.xml"] = mjcf(robot)
        out[f"{name}.urdf"] = urdf(robot)
    return out


def write(folder: str | Path | None = None) -> list[Path]:
    """Write every model file into ``folder`` (default: this package's folder); their paths."""
    folder = FOLDER if folder is None else Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in texts().items():
        path = folder / name
        path.write_text(text, encoding="utf-8", newline="\n")
        paths.append(path)
    return paths


def differences(folder: str | Path | None = None) -> list[str]:
    """Names of the model files in ``folder`` that are missing or differ from what is written
    now."""
    folder = FOLDER if folder is None else Path(folder)
    bad = []
    for name, text in texts().items():
        path = folder / name
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            bad.append(name)
    return bad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m wavecosim.plant.robots.write",
                                     description="write the default robots of SPEC 11")
    parser.add_argument("--folder", default=None, help="where to write (default: the package)")
    parser.add_argument("--check", action="store_true",
                        help="only compare the files with what would be written")
    args = parser.parse_args(argv)
    if args.check:
        bad = differences(args.folder)
        for name in bad:
            print(f"differs: {name}")
        return 1 if bad else 0
    for path in write(args.folder):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

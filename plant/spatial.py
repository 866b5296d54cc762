"""A spatial robot from a model file (MJCF or URDF), backed by MuJoCo (SPEC section 11).

``SpatialRobot(source, tip="tip", g0=9.81)`` loads a built-in robot (``"arm7"``,
``"mobile-manipulator"``, ``"upper-body"``: :data:`wavecosim.plant.robots.BUILTIN`, their MJCF
file) or any ``.xml`` (MJCF) / ``.urdf`` (URDF) file, and offers the interface of
:class:`wavecosim.plant.arm.PlanarArm` for a task in SE(3): every vector argument and result is a
plain Python ``list`` of floats, every matrix a list of row lists.

The plant
---------
Plain rigid-body dynamics ``M(q) qdd + h(q, qd) + g(q) = tau + damping(qd)`` (SPEC 11). What the
file says about anything else plays no part: when the model is loaded (through
``mujoco.MjSpec``, before compiling) contacts, constraints, joint limits, equality constraints,
friction loss, joint springs, actuators and sensors are switched off (``mjDSBL_CONTACT,
CONSTRAINT, LIMIT, EQUALITY, FRICTIONLOSS, SPRING, ACTUATION, SENSOR``; the file's own disable
flags are replaced by these, so gravity and joint damping are never off), every enable flag is
cleared, gravity is set to ``(0, 0, -g0)`` whatever the file says, the medium's density,
viscosity and wind are set to zero (no fluid forces), every body's ``gravcomp`` is set to zero,
and tendons get zero damping and armature. Passive JOINT damping (MuJoCo's linear coefficient and,
if the file has them, its polynomial terms) and joint armature stay part of the plant: ``M``
includes the armature, ``damping(qd)`` is MuJoCo's ``qfrc_damper``.

Only 1-DOF joints (hinge, slide) are taken; a free or ball joint is refused with a
:class:`ParameterError` naming it. ``q`` is MuJoCo's ``qpos`` itself and ``qd`` its ``qvel``
(``nq = nv = n``, joint i at ``qpos[i]`` and ``qvel[i]``: checked, anything else refused).

Loading
-------
- Static bodies are never fused (``spec.compiler.fusestatic = False``; MuJoCo's default is true
  for URDF, where it would make a ``tip`` link attached by a fixed joint disappear).
- Massless moving bodies: MuJoCo refuses a moving body of zero mass ("mass and inertia of moving
  bodies must be larger than mjMINVAL"), which URDF needs for a body with several joints (the
  mobile base's x and y carriages). A moving body with zero mass and zero inertia, exactly one
  child body and nothing else (no geom, site, frame, camera or light; not the tip) is merged into
  its child before compiling: its joints move, in order and before the child's own, into the
  child, with their anchor and axis expressed in the child's frame (``pos' = R_c^T (pos -
  p_c)``, ``axis' = R_c^T axis``, ``(p_c, R_c)`` the child's placement), every other joint
  attribute copied. MuJoCo applies the joints of a body in order, each about the body frame as
  moved by the joints before it, so the chain is exactly the same (and the joint order too); the
  massless body stays as a static frame and is no longer offered as a tip. Applied top-down, this
  folds a chain of carriages (x, then y) into the first body with mass.
- ``tip`` names a site or a body (MJCF) / a link (URDF); a site wins over a body of the same
  name. The task frame of a body is its frame (``xpos``, ``xmat``), not its centre of mass.

The MuJoCo calls of each method (the contract of a C implementation)
-------------------------------------------------------------------
Three ``mjData`` are kept: ``d`` (model ``m``), ``dg`` (model ``m``, its ``qvel`` zero for ever)
and ``d0`` (model ``m0``: a copy of ``m`` with ``opt.gravity = 0``). "set qpos = q" copies the n
floats into ``qpos[0..n)``; nothing else is written to mjData. ``site`` is the tip (``mj_jacSite``,
``site_xpos``, ``site_xmat``); for a body tip read ``mj_jacBody``, ``xpos``, ``xmat`` and
``mjOBJ_XBODY``. Results are MuJoCo's arrays copied out, except where an operation is named.

- construction: ``mj_kinematics(m, dg); mj_comPos(m, dg); mj_comVel(m, dg)`` once, with
  ``dg.qvel = 0``: this makes ``dg.cvel = dg.cdof_dot = 0``, which no later call changes
  (``mj_comVel`` is never called on ``dg`` again).
- ``forward_dynamics(q, qd, tau)``: set ``d.qpos = q, d.qvel = qd, d.qfrc_applied = tau``;
  ``mj_fwdPosition(m, d); mj_fwdVelocity(m, d); mj_fwdAcceleration(m, d)``; result
  ``d.qacc_smooth`` (MuJoCo's own ``M^-1 (qfrc_passive - qfrc_bias + qfrc_applied)``, solved
  with its ``L^T D L`` factor; no arithmetic of ours).
- ``rk4_step(q, qd, tau, dt)``: :func:`wavecosim.plant.arm.rk4` (its stages, its arithmetic) with
  ``accel(q, qd) = forward_dynamics(q, qd, tau)``: four ``forward_dynamics`` in a row.
- ``forward_kinematics(q)``: set ``d.qpos``; ``mj_kinematics(m, d)``; result
  ``site_xpos[site] (3) + site_xmat[site] (9, row-major)``.
- ``kinematics(q)``: set ``d.qpos``; ``mj_kinematics(m, d); mj_comPos(m, d);
  mj_jacSite(m, d, jacp, jacr, site)``; pose as above, ``J = [jacp; jacr]`` (6 x n).
- ``jacobian(q)``: ``kinematics(q)[1]``.
- ``pose_and_twist(q, qd)``: set ``d.qpos, d.qvel``; ``mj_kinematics(m, d); mj_comPos(m, d);
  mj_comVel(m, d); mj_objectVelocity(m, d, mjOBJ_SITE, site, res, 0)``; pose as above, twist
  ``res[3:6] + res[0:3]`` (MuJoCo gives rotation first; ``= J qd`` to rounding).
- ``gravity(q)``: set ``dg.qpos``; ``mj_kinematics(m, dg); mj_comPos(m, dg);
  mj_rne(m, dg, 0, g)``; result ``g``.
- ``gravity_and_pose(q)``: ``gravity(q)``'s calls; ``(g, pose of dg)``.
- ``gravity_jacobian(q, joints)``: for each k in ``joints`` in the order given, ``gravity(q+)``
  then ``gravity(q-)`` with ``q+ = q`` except ``q+[k] = q[k] + h``, ``q-[k] = q[k] - h``,
  ``h = 1e-5``; element (j, k) = ``(g+[j] - g-[j]) / (2 h)`` (Python floats, that order).
- ``mass_matrix(q)``: set ``d.qpos``; ``mj_kinematics(m, d); mj_comPos(m, d); mj_makeM(m, d);
  mj_fullM(m, d, dst)``; result ``dst`` (n x n, armature included).
- ``coriolis(q, qd)``: set ``d0.qpos, d0.qvel``; ``mj_kinematics(m0, d0); mj_comPos(m0, d0);
  mj_comVel(m0, d0); mj_rne(m0, d0, 0, h)``; result ``h`` (no gravity: ``m0`` has none; no
  damping: RNE has none).
- ``damping(qd)``: set ``d.qvel = qd``; ``mj_passive(m, d)``; result ``d.qfrc_damper`` (of
  ``mj_passive``'s terms only the joint damping is left, and it reads ``qvel`` alone).
- ``kinetic_energy(q, qd)``: set ``d.qpos, d.qvel``; ``mj_kinematics(m, d); mj_comPos(m, d);
  mj_makeM(m, d); mj_energyVel(m, d)``; result ``d.energy[1]`` (= ``qd^T M qd / 2``, armature
  included).
- ``potential_energy(q)``: set ``d.qpos``; ``mj_kinematics(m, d); mj_energyPos(m, d)``; result
  ``d.energy[0]`` (= ``sum_i m_i g0 z_i`` over the centres of mass: springs are off, so gravity
  only; zero with every centre of mass at z = 0).
- ``energy(q, qd)``: ``kinetic_energy(q, qd) + potential_energy(q)`` (one float addition).
- ``joint_positions(q)``: set ``d.qpos``; ``mj_kinematics(m, d)``; result ``xanchor[j]`` for every
  joint, then ``site_xpos[site]``.

A C implementation may skip a call whose inputs in that ``mjData`` are unchanged since it last
ran (the same bits of ``qpos``, ``qvel``), use ``dg`` for a position-only result at the
configuration ``dg`` holds, and make of ``mj_fwdPosition``, ``mj_fwdVelocity`` the calls that
reach ``qacc_smooth`` here (``mj_kinematics, mj_comPos, mj_makeM, mj_factorM; mj_comVel,
mj_passive, mj_rne(m, d, 0, qfrc_bias)``; no tendon, no flex): the results are the same bits
(``fmus/compiled/spatial.c`` does; tests/compiled/test_native_spatial.py compares them).

The compiled model itself (every edit above applied) is written by :meth:`SpatialRobot.save_model`
as an MJB file: a C implementation loads it with ``mj_loadModel``, makes ``m0`` with
``mj_copyModel`` and ``opt.gravity = 0``, and follows the calls above (the tests replay them from
the MJB file through MuJoCo's Python bindings and get every result bit for bit).

Cost per call (timeit, best of 5 x 20000 calls; one core of a shared AMD EPYC machine, Python
3.11, MuJoCo 4.2; the 10-DOF ``mobile-manipulator``; run-to-run spread ~20 %):
``forward_dynamics`` 3.8 us, ``rk4_step`` 23 us, ``kinematics`` 2.9 us, ``pose_and_twist``
3.1 us, ``gravity_and_pose`` 2.3 us, ``gravity`` 2.1 us, ``forward_kinematics`` 1.3 us,
``mass_matrix`` 3.2 us, ``coriolis`` 2.7 us, ``damping`` 0.8 us, ``energy`` 3.6 us,
``gravity_jacobian`` of 3 joints 18 us, ``joint_positions`` 2.4 us. Of ``forward_dynamics``'
3.8 us, ~1.1 us is the three copies of Python lists into mjData and ~2.8 us MuJoCo's three
stages (``mj_fwdPosition`` ~1.8 us); a bare ``mj_forward`` takes ~2.4 us. The same forward
dynamics as eight single calls (``mj_kinematics``, ``mj_comPos``, ``mj_makeM``, ``mj_factorM``,
``mj_comVel``, ``mj_rne``, the right-hand side in Python, ``mj_solveM``) took ~5-6.6 us: each
Python -> MuJoCo call costs ~0.3 us of its own, so the fewest calls win.
"""

from __future__ import annotations

import copy
import math
import os
import re
import warnings
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from ..parameters import Parameter, ParameterError, closest
from .arm import rk4


class MujocoWarning(RuntimeWarning):
    """A warning of MuJoCo's (e.g. a singular inertia matrix at a diverged state)."""


def _mujoco_warning(message: str) -> None:
    warnings.warn(f"MuJoCo: {message}", MujocoWarning, stacklevel=2)


# MuJoCo's own handler prints and appends to MUJOCO_LOG.TXT in the working directory: its
# warnings become Python warnings instead. One handler for the process, the first installed: a
# private copy of this module that a Python FMU carries, loaded later in the same process, leaves
# the host's in place (so that its warnings are the host's MujocoWarning, which a filter by class
# catches), and so does a handler of the user's own set before.
if mujoco.get_mju_user_warning() is None:
    mujoco.set_mju_user_warning(_mujoco_warning)

__all__ = ["GRAVITY_JACOBIAN_STEP", "SPATIAL_PARAMETERS", "SpatialRobot"]

_G0 = Parameter("g0", "m/s2", "gravitational acceleration (along -z)", 9.81, low=0.0, high=100.0)
#: the declared parameters of :class:`SpatialRobot` (the model file and the tip are names)
SPATIAL_PARAMETERS = (_G0,)

#: the step of the central differences of :meth:`SpatialRobot.gravity_jacobian` [rad or m]:
#: truncation ~h^2/6 |g'''| and rounding ~eps |g| / h both ~1e-9 |g| there
GRAVITY_JACOBIAN_STEP = 1e-5

_D = mujoco.mjtDisableBit
_DISABLED = (_D.mjDSBL_CONTACT | _D.mjDSBL_CONSTRAINT | _D.mjDSBL_LIMIT | _D.mjDSBL_EQUALITY
             | _D.mjDSBL_FRICTIONLOSS | _D.mjDSBL_SPRING | _D.mjDSBL_ACTUATION
             | _D.mjDSBL_SENSOR)
_J = mujoco.mjtJoint
_TYPE_NAMES = {int(_J.mjJNT_FREE): "free", int(_J.mjJNT_BALL): "ball",
               int(_J.mjJNT_SLIDE): "slide", int(_J.mjJNT_HINGE): "hinge"}
_JOINT_ATTRS = ("type", "name", "pos", "axis", "ref", "align", "stiffness", "springref",
                "springdamper", "springyield", "limited", "solref_limit", "solimp_limit", "range",
                "margin", "frictionloss", "solref_friction", "solimp_friction", "armature",
                "damping", "actfrclimited", "actfrcrange", "actgravcomp", "group", "info")
_SUFFIXES = (".xml", ".urdf", ".mjb")

# MuJoCo's functions, looked up once
_kinematics, _comPos, _comVel, _rne = (mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_comVel,
                                       mujoco.mj_rne)
_makeM, _fullM, _passive, _objectVelocity = (mujoco.mj_makeM, mujoco.mj_fullM, mujoco.mj_passive,
                                             mujoco.mj_objectVelocity)
_fwdPosition, _fwdVelocity, _fwdAcceleration = (mujoco.mj_fwdPosition, mujoco.mj_fwdVelocity,
                                                mujoco.mj_fwdAcceleration)
_energyPos, _energyVel = mujoco.mj_energyPos, mujoco.mj_energyVel


def _builtin():
    from .robots import BUILTIN
    return BUILTIN


def _error(message: str, parameter: str, value) -> ParameterError:
    return ParameterError(message, parameter=parameter, value=value, owner="plant")


def _resolve(source) -> tuple[Path, str]:
    """``(the model file, a short name)`` of a built-in name or a path."""
    builtin = _builtin()
    if isinstance(source, str) and source in builtin:
        return builtin[source].mjcf, source
    if not isinstance(source, (str, os.PathLike)):
        raise _error(f"robot model {source!r}: expected a built-in robot name "
                     f"({', '.join(builtin)}) or the path of an MJCF (.xml) or URDF (.urdf) "
                     f"file", "robot", source)
    path = Path(source)
    if path.suffix.lower() not in _SUFFIXES:
        near = closest(str(source), builtin)
        hint = f" (did you mean {', '.join(repr(c) for c in near)}?)" if near else ""
        raise _error(f"robot model {str(source)!r} is neither a built-in robot "
                     f"({', '.join(builtin)}){hint} nor a model file: the file must be MJCF "
                     f"(.xml), URDF (.urdf) or MuJoCo's compiled model (.mjb, as "
                     f"SpatialRobot.save_model writes it), not "
                     f"{path.suffix or 'without a suffix'!r}",
                     "robot", source)
    if not path.is_file():
        raise _error(f"robot model file {str(path)!r} not found", "robot", source)
    return path.resolve(), path.stem


def _joint_attrs(joint) -> dict:
    out = {}
    for name in _JOINT_ATTRS:
        value = getattr(joint, name)
        out[name] = value.copy() if isinstance(value, np.ndarray) else value
    return out


def _merge_massless(spec, keep: str) -> list[str]:
    """Merge every massless moving body with a single child into that child (see the module's
    docstring); the names of the bodies merged."""
    merged = []
    for body in list(spec.bodies):                 # depth-first preorder: parents first
        if body.name in ("world", keep) or not body.joints:
            continue
        if body.mass != 0.0 or np.any(np.asarray(body.inertia) != 0.0):
            continue
        if len(body.bodies) != 1 or body.geoms or body.sites or body.frames or body.cameras \
                or body.lights:
            continue
        if any(j.type in (_J.mjJNT_FREE, _J.mjJNT_BALL) for j in body.joints):
            continue
        child = body.bodies[0]
        quat = np.array(child.quat, dtype=float)
        quat /= math.sqrt(float(quat @ quat))
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        rot = rot.reshape(3, 3)
        offset = np.array(child.pos, dtype=float)
        moved = []
        for joint in list(body.joints):
            attrs = _joint_attrs(joint)
            attrs["pos"] = rot.T @ (np.asarray(attrs["pos"], dtype=float) - offset)
            attrs["axis"] = rot.T @ np.asarray(attrs["axis"], dtype=float)
            moved.append(attrs)
            spec.delete(joint)
        own = []
        for joint in list(child.joints):
            own.append(_joint_attrs(joint))
            spec.delete(joint)
        for attrs in moved + own:
            child.add_joint(**attrs)
        merged.append(body.name)
    return merged


def _joint_error(name: str, index: int, kind: int, body: str) -> ParameterError:
    label = repr(name) if name else f"#{index} (unnamed)"
    where = f" of body {body!r}" if body else ""
    return _error(f"joint {label}{where} is a {_TYPE_NAMES.get(kind, kind)} joint: SpatialRobot "
                  f"takes 1-DOF joints only (hinge, slide)", "robot", name)


_VISUAL = re.compile(r"<visual\b.*?</visual>", re.S)
_MESH_COLLISION = re.compile(r"<collision\b(?:(?!</collision>).)*?<mesh\b.*?</collision>", re.S)


def _urdf_without_meshes(path: Path) -> str:
    """A URDF's text without its visual elements and its mesh collision geometry: only the
    joints and inertials play a part here, and MuJoCo cannot resolve ``package://`` mesh
    paths (example-robot-data's URDFs use them)."""
    text = path.read_text(encoding="utf-8")
    return _MESH_COLLISION.sub("", _VISUAL.sub("", text))


def _load(path: Path, tip: str, g0: float):
    """The compiled model of ``path`` with everything but rigid-body dynamics switched off.

    An MJB file (:meth:`SpatialRobot.save_model`: the FMUs carry one) is that compiled model
    already, every edit below applied (and the carriages merged: none is named again): it is
    loaded as it is, only its gravity set to ``(0, 0, -g0)`` (a C implementation does the same
    after ``mj_loadModel``)."""
    if path.suffix.lower() == ".mjb":
        try:
            model = mujoco.MjModel.from_binary_path(str(path))
        except (ValueError, RuntimeError) as exc:
            raise _error(f"robot model file {str(path)!r} could not be read: {exc}", "robot",
                         str(path)) from None
        model.opt.gravity[:] = [0.0, 0.0, -g0]
        return model, []
    try:
        spec = (mujoco.MjSpec.from_string(_urdf_without_meshes(path))
                if path.suffix.lower() == ".urdf" else mujoco.MjSpec.from_file(str(path)))
    except ValueError as exc:                                 # MuJoCo's parser
        raise _error(f"robot model file {str(path)!r} could not be read: {exc}", "robot",
                     str(path)) from None
    for index, joint in enumerate(spec.joints):
        if joint.type not in (_J.mjJNT_HINGE, _J.mjJNT_SLIDE):
            raise _joint_error(joint.name, index, int(joint.type), joint.parent.name)
    spec.compiler.fusestatic = False
    opt = spec.option
    opt.disableflags = int(_DISABLED)          # the file's own flags replaced (gravity, damper on)
    opt.enableflags = 0
    opt.gravity = [0.0, 0.0, -g0]
    opt.density = 0.0
    opt.viscosity = 0.0
    opt.wind = [0.0, 0.0, 0.0]
    for body in spec.bodies:
        body.gravcomp = 0.0
    for tendon in spec.tendons:
        tendon.damping = [0.0] * len(tendon.damping)
        tendon.armature = 0.0
    merged = _merge_massless(spec, tip)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise _error(f"robot model file {str(path)!r} could not be compiled by MuJoCo: {exc}",
                     "robot", str(path)) from None
    return model, merged


class SpatialRobot:
    """A robot of 1-DOF joints from a model file; task = the pose of the frame ``tip`` in SE(3).

    Parameters
    ----------
    source : str or path
        A built-in robot name (``wavecosim.plant.robots.BUILTIN``: its MJCF file) or the path of
        an MJCF (``.xml``) or URDF (``.urdf``) file.
    tip : str
        The task frame: a site or a body (MJCF), a link (URDF).
    g0 : float
        Gravitational acceleration [m/s^2], along world -z, whatever the file says.
    armature : sequence of float, optional
        The joints' armature (reflected rotor inertia) [kg m^2, kg], one per joint, in place of
        the file's (a URDF has none); None: the file's.

    Attributes
    ----------
    n, joint_names, joint_types
        The number of joints, their names and types ("hinge" / "slide") in the model's order.
    tip, source, name
        The task frame, the resolved model file (a string) and a short name (the built-in name
        or the file's stem).
    task, m, task_size, pose_size
        ``"spatial"``, 6 (``m`` and ``task_size`` alike: the task dimension, the rows of ``J``,
        of a twist and of a wrench), 12 (pose: position and row-major rotation matrix).
    parents
        For each point of :meth:`joint_positions`, the index of the point it hangs from (-1: a
        root).
    joint_damping, armature
        The file's linear joint damping [Nms/rad, Ns/m] and armature per joint.

    See the module's docstring for the MuJoCo calls each method makes and their cost.
    """

    task = "spatial"
    m = 6
    task_size = 6
    pose_size = 12

    def __init__(self, source, tip: str = "tip", g0: float = _G0.default, armature=None):
        self.g0 = _G0.validate(g0, "plant")
        if not isinstance(tip, str) or not tip:
            raise _error(f"tip frame {tip!r}: expected the name of a site or body", "tip", tip)
        path, name = _resolve(source)
        self._args = (source, tip, g0, None if armature is None else tuple(armature))
        self.source = str(path)
        self.name = name
        model, merged = _load(path, tip, self.g0)
        self._model = model
        self._check_joints(model)
        n = self.n = model.njnt
        if armature is not None:
            if len(armature) != n:
                raise _error(f"armature has {len(armature)} values but the robot "
                             f"{self.name!r} has {n} joints", "armature", armature)
            model.dof_armature[:] = [float(x) for x in armature]
        self.joint_names = tuple(model.joint(j).name for j in range(n))
        self.joint_types = tuple(_TYPE_NAMES[int(t)] for t in model.jnt_type)
        self.joint_damping = tuple(float(x) for x in model.dof_damping)
        self.armature = tuple(float(x) for x in model.dof_armature)
        bodies = [model.body(b).name for b in range(1, model.nbody)]
        sites = [model.site(s).name for s in range(model.nsite)]
        self._frames = tuple(x for x in bodies if x and x not in merged) + \
            tuple(x for x in sites if x)
        self.tip = tip
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tip)
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip)
        if sid < 0 and (bid <= 0 or tip in merged):
            near = closest(tip, self._frames)
            hint = f"; closest: {', '.join(near)}" if near else ""
            raise _error(f"tip frame {tip!r} not found in {Path(self.source).name}{hint} "
                         f"(frames: {', '.join(self._frames)})", "tip", tip)
        self._site = sid >= 0
        self._tip_id = sid if sid >= 0 else bid
        tip_body = int(model.site_bodyid[sid]) if sid >= 0 else bid

        # the gravity-free copy (Coriolis and centrifugal torques)
        m0 = copy.deepcopy(model)
        m0.opt.gravity[:] = 0.0
        self._m0 = m0
        d, dg, d0 = mujoco.MjData(model), mujoco.MjData(model), mujoco.MjData(m0)
        self._d, self._dg, self._d0 = d, dg, d0
        mujoco.mj_kinematics(model, dg)
        mujoco.mj_comPos(model, dg)
        mujoco.mj_comVel(model, dg)            # dg.qvel = 0: cvel = cdof_dot = 0 for ever
        # cached views of the arrays each method reads or writes (attribute look-ups cost)
        def pose_views(data):
            if self._site:
                return data.site_xpos[sid], data.site_xmat[sid]
            return data.xpos[bid], data.xmat[bid]

        self._M = np.zeros((n, n))
        jac = np.zeros((6, n))
        self._vd = (model, d, d.qpos, d.qvel) + pose_views(d)
        self._vf = (model, d, d.qpos, d.qvel, d.qfrc_applied, d.qacc_smooth)
        self._vj = (jac, jac[:3], jac[3:], mujoco.mj_jacSite if self._site else mujoco.mj_jacBody,
                    self._tip_id)
        self._vv = (np.zeros(6), mujoco.mjtObj.mjOBJ_SITE if self._site
                    else mujoco.mjtObj.mjOBJ_XBODY, self._tip_id)
        self._vg = (model, dg, dg.qpos, np.zeros(n)) + pose_views(dg)
        self._v0 = (m0, d0, d0.qpos, d0.qvel, np.zeros(n))
        self._damper = d.qfrc_damper
        self._energy = d.energy
        self.parents = self._parents(model, tip_body)

    # -- set-up helpers -------------------------------------------------------------------
    @staticmethod
    def _check_joints(model) -> None:
        if model.njnt == 0:
            raise _error("the robot model has no joints", "robot", None)
        for j in range(model.njnt):
            kind = int(model.jnt_type[j])
            if kind not in (int(_J.mjJNT_HINGE), int(_J.mjJNT_SLIDE)):
                raise _joint_error(model.joint(j).name, j, kind,
                                   model.body(int(model.jnt_bodyid[j])).name)
        if model.nq != model.njnt or model.nv != model.njnt:
            raise _error(f"the robot model has nq = {model.nq}, nv = {model.nv} for "
                         f"{model.njnt} joints: expected one position and one velocity per "
                         f"joint", "robot", None)
        for j in range(model.njnt):
            if model.jnt_qposadr[j] != j or model.jnt_dofadr[j] != j or model.dof_jntid[j] != j:
                raise _error(f"joint {model.joint(j).name!r} is not at position and velocity "
                             f"index {j}", "robot", model.joint(j).name)

    @staticmethod
    def _parents(model, tip_body: int) -> tuple[int, ...]:
        def last_joint_at_or_above(body: int) -> int:
            while body > 0:
                if model.body_jntnum[body] > 0:
                    return int(model.body_jntadr[body] + model.body_jntnum[body] - 1)
                body = int(model.body_parentid[body])
            return -1

        out = []
        for j in range(model.njnt):
            body = int(model.jnt_bodyid[j])
            if j > model.body_jntadr[body]:
                out.append(j - 1)
            else:
                out.append(last_joint_at_or_above(int(model.body_parentid[body])))
        out.append(last_joint_at_or_above(tip_body))
        return tuple(out)

    def __repr__(self) -> str:
        return f"SpatialRobot({self.name!r}, tip={self.tip!r}, g0={self.g0!r})"

    def __reduce__(self):
        return (SpatialRobot, self._args)

    def save_model(self, path) -> None:
        """Write the compiled model (the file with every edit of loading applied: the
        disabled features, the gravity, the merged carriages) as a MuJoCo MJB file, for a C
        implementation to load with ``mj_loadModel``."""
        mujoco.mj_saveModel(self._model, str(path), None)

    def frames(self) -> tuple[str, ...]:
        """Every frame name usable as a tip: the bodies (model order, without the world), then the
        sites."""
        return self._frames

    def check_vector(self, name: str, v: Sequence[float], size: int | None = None) -> None:
        """Raise :class:`ParameterError` if ``v`` does not have ``size`` (default n) entries."""
        need = self.n if size is None else size
        try:
            have = len(v)
        except TypeError:
            raise _error(f"{name} = {v!r} is not a list of numbers; the robot {self.name!r} "
                         f"needs {need} values", name, v) from None
        if have != need:
            raise _error(f"{name} has {have} values but the robot {self.name!r} needs {need}",
                         name, v)

    def _bad(self, *named) -> None:
        """Raise the ParameterError of the first of ``(name, vector)`` of the wrong length."""
        for name, v in named:
            self.check_vector(name, v)

    # -- kinematics -----------------------------------------------------------------------
    def forward_kinematics(self, q: Sequence[float]) -> list[float]:
        """Tip pose ``[px, py, pz, R11, R12, R13, R21, R22, R23, R31, R32, R33]`` (world frame)."""
        m, d, qpos, _, pos, rot = self._vd
        if len(q) != self.n:
            self._bad(("q", q))
        qpos[:] = q
        _kinematics(m, d)
        return pos.tolist() + rot.tolist()

    def kinematics(self, q: Sequence[float]) -> tuple[list[float], list[list[float]]]:
        """``(pose, J)``: the tip pose and its geometric Jacobian, world-aligned, 6 rows
        ``(vx, vy, vz, wx, wy, wz)`` of n entries."""
        m, d, qpos, _, pos, rot = self._vd
        jac, jacp, jacr, jacfun, tip = self._vj
        if len(q) != self.n:
            self._bad(("q", q))
        qpos[:] = q
        _kinematics(m, d)
        _comPos(m, d)
        jacfun(m, d, jacp, jacr, tip)
        return pos.tolist() + rot.tolist(), jac.tolist()

    def jacobian(self, q: Sequence[float]) -> list[list[float]]:
        """The tip's geometric Jacobian (6 x n), as in :meth:`kinematics`."""
        return self.kinematics(q)[1]

    def pose_and_twist(self, q: Sequence[float],
                       qd: Sequence[float]) -> tuple[list[float], list[float]]:
        """``(pose, twist)`` with ``twist = J(q) qd = (v; omega)`` of the tip (world-aligned)."""
        m, d, qpos, qvel, pos, rot = self._vd
        vel, kind, tip = self._vv
        n = self.n
        if len(q) != n or len(qd) != n:
            self._bad(("q", q), ("qd", qd))
        qpos[:] = q
        qvel[:] = qd
        _kinematics(m, d)
        _comPos(m, d)
        _comVel(m, d)
        _objectVelocity(m, d, kind, tip, vel, 0)
        w = vel.tolist()
        return pos.tolist() + rot.tolist(), w[3:] + w[:3]

    def joint_positions(self, q: Sequence[float]) -> list[tuple[float, float, float]]:
        """World positions of every joint's origin (model order), then of the tip; see
        ``parents`` for the stick figure's segments."""
        m, d, qpos, _, pos, _ = self._vd
        if len(q) != self.n:
            self._bad(("q", q))
        qpos[:] = q
        _kinematics(m, d)
        points = [tuple(p) for p in d.xanchor.tolist()]
        points.append(tuple(pos.tolist()))
        return points

    # -- dynamics -------------------------------------------------------------------------
    def gravity(self, q: Sequence[float]) -> list[float]:
        """Gravity torques ``g(q) = dV/dq`` (n)."""
        m, dg, qpos, g, _, _ = self._vg
        if len(q) != self.n:
            self._bad(("q", q))
        qpos[:] = q
        _kinematics(m, dg)
        _comPos(m, dg)
        _rne(m, dg, 0, g)
        return g.tolist()

    def gravity_and_pose(self, q: Sequence[float]) -> tuple[list[float], list[float]]:
        """``(g(q), pose(q))`` from one kinematics pass (the hot path of C#1's q2bar)."""
        m, dg, qpos, g, pos, rot = self._vg
        if len(q) != self.n:
            self._bad(("q", q))
        qpos[:] = q
        _kinematics(m, dg)
        _comPos(m, dg)
        _rne(m, dg, 0, g)
        return g.tolist(), pos.tolist() + rot.tolist()

    def gravity_jacobian(self, q: Sequence[float], joints: Sequence[int]) -> list[list[float]]:
        """``d g_j / d q_k`` for j, k in ``joints`` (0-based indices; rows j, columns k), by
        central differences of step :data:`GRAVITY_JACOBIAN_STEP` (accurate to ~1e-9 of the
        largest gravity torque; the tests compare with Pinocchio's analytic derivative)."""
        self.check_vector("q", q)
        joints = self._joint_indices(joints)
        h = GRAVITY_JACOBIAN_STEP
        cols = []
        for k in joints:
            qp = [float(x) for x in q]
            qm = list(qp)
            qp[k] = qp[k] + h
            qm[k] = qm[k] - h
            gp = self.gravity(qp)
            gm = self.gravity(qm)
            cols.append([(gp[j] - gm[j]) / (2.0 * h) for j in joints])
        return [[cols[c][r] for c in range(len(joints))] for r in range(len(joints))]

    def _joint_indices(self, joints) -> list[int]:
        try:
            items = list(joints)
            ok = all(not isinstance(k, bool) and float(k) == int(k) for k in items)
            out = [int(k) for k in items]
        except (TypeError, ValueError):
            ok, out = False, []
        if not ok or not out or any(k < 0 or k >= self.n for k in out) \
                or len(set(out)) != len(out):
            raise _error(f"joints = {joints!r}: expected distinct joint indices 0 <= k < {self.n} "
                         f"(joints of {self.name!r}: {', '.join(self.joint_names)})",
                         "joints", joints)
        return out

    def mass_matrix(self, q: Sequence[float]) -> list[list[float]]:
        """Joint-space inertia matrix ``M(q)`` (n x n), armature included."""
        m, d, qpos, _, _, _ = self._vd
        if len(q) != self.n:
            self._bad(("q", q))
        M = self._M
        qpos[:] = q
        _kinematics(m, d)
        _comPos(m, d)
        _makeM(m, d)
        _fullM(m, d, M)
        return M.tolist()

    def coriolis(self, q: Sequence[float], qd: Sequence[float]) -> list[float]:
        """Coriolis and centrifugal torques ``h(q, qd)`` (no gravity, no damping)."""
        m0, d0, qpos, qvel, h = self._v0
        n = self.n
        if len(q) != n or len(qd) != n:
            self._bad(("q", q), ("qd", qd))
        qpos[:] = q
        qvel[:] = qd
        _kinematics(m0, d0)
        _comPos(m0, d0)
        _comVel(m0, d0)
        _rne(m0, d0, 0, h)
        return h.tolist()

    def damping(self, qd: Sequence[float]) -> list[float]:
        """The passive joint damping torque of the file (``-d_i qd_i``; zeros if none)."""
        m, d, _, qvel, _, _ = self._vd
        if len(qd) != self.n:
            self._bad(("qd", qd))
        qvel[:] = qd
        _passive(m, d)
        return self._damper.tolist()

    def forward_dynamics(self, q: Sequence[float], qd: Sequence[float],
                         tau: Sequence[float]) -> list[float]:
        """Joint accelerations from ``M qdd + h + g = tau + damping(qd)``."""
        m, d, qpos, qvel, applied, qacc = self._vf
        n = self.n
        if len(q) != n or len(qd) != n or len(tau) != n:
            self._bad(("q", q), ("qd", qd), ("tau", tau))
        qpos[:] = q
        qvel[:] = qd
        applied[:] = tau
        _fwdPosition(m, d)
        _fwdVelocity(m, d)
        _fwdAcceleration(m, d)
        return qacc.tolist()

    def rk4_step(self, q: Sequence[float], qd: Sequence[float], tau: Sequence[float],
                 dt: float) -> tuple[list[float], list[float]]:
        """One classic RK4 step of length ``dt`` with ``tau`` held (zero-order hold)."""
        fd = self.forward_dynamics
        return rk4(lambda qs, vs: fd(qs, vs, tau), q, qd, dt)

    # -- energy ---------------------------------------------------------------------------
    def kinetic_energy(self, q: Sequence[float], qd: Sequence[float]) -> float:
        """``qd^T M(q) qd / 2`` (armature included) [J]."""
        m, d, qpos, qvel, _, _ = self._vd
        n = self.n
        if len(q) != n or len(qd) != n:
            self._bad(("q", q), ("qd", qd))
        qpos[:] = q
        qvel[:] = qd
        _kinematics(m, d)
        _comPos(m, d)
        _makeM(m, d)
        _energyVel(m, d)
        return float(self._energy[1])

    def potential_energy(self, q: Sequence[float]) -> float:
        """Gravity potential ``sum_i m_i g0 z_i`` of the centres of mass [J] (zero at z = 0)."""
        m, d, qpos, _, _, _ = self._vd
        if len(q) != self.n:
            self._bad(("q", q))
        qpos[:] = q
        _kinematics(m, d)
        _energyPos(m, d)
        return float(self._energy[0])

    def energy(self, q: Sequence[float], qd: Sequence[float]) -> float:
        """Kinetic plus potential energy [J]."""
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

"""The MuJoCo call sequence that ``plant/spatial.py``'s docstring states for each method is the
contract of a later C implementation: the same libmujoco functions in the same order must give
bit-identical results. Here the sequences are replayed through MuJoCo's Python bindings, from
the MJB file ``SpatialRobot.save_model`` writes (``m0`` = a copy with ``opt.gravity = 0``, three
fresh ``mjData``), and every result must equal ``SpatialRobot``'s EXACTLY (``==``): no
tolerance, since the same double arithmetic in the same order gives the same bits.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest
from wavecosim.plant.robots import BUILTIN
from wavecosim.plant.spatial import GRAVITY_JACOBIAN_STEP, SpatialRobot

from tests.robots.spec11 import random_states


class Replay:
    """The documented calls, from the MJB file, with nothing of ``SpatialRobot``."""

    def __init__(self, mjb: str, tip: str):
        m = self.m = mujoco.MjModel.from_binary_path(mjb)
        m0 = self.m0 = copy.deepcopy(m)
        m0.opt.gravity[:] = 0.0
        self.d, self.dg, self.d0 = mujoco.MjData(m), mujoco.MjData(m), mujoco.MjData(m0)
        mujoco.mj_kinematics(m, self.dg)
        mujoco.mj_comPos(m, self.dg)
        mujoco.mj_comVel(m, self.dg)
        self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, tip)
        self.body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, tip)
        self.n = m.nv

    def pose(self, d):
        if self.site >= 0:
            return d.site_xpos[self.site].tolist() + d.site_xmat[self.site].tolist()
        return d.xpos[self.body].tolist() + d.xmat[self.body].tolist()

    def forward_dynamics(self, q, qd, tau):
        m, d = self.m, self.d
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, qd, tau
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        mujoco.mj_fwdAcceleration(m, d)
        return d.qacc_smooth.tolist()

    def kinematics(self, q):
        m, d = self.m, self.d
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jacp, jacr = np.zeros((3, self.n)), np.zeros((3, self.n))
        if self.site >= 0:
            mujoco.mj_jacSite(m, d, jacp, jacr, self.site)
        else:
            mujoco.mj_jacBody(m, d, jacp, jacr, self.body)
        return self.pose(d), jacp.tolist() + jacr.tolist()

    def pose_and_twist(self, q, qd):
        m, d = self.m, self.d
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        res = np.zeros(6)
        if self.site >= 0:
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self.site, res, 0)
        else:
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, self.body, res, 0)
        return self.pose(d), res[3:].tolist() + res[:3].tolist()

    def gravity_and_pose(self, q):
        m, dg = self.m, self.dg
        dg.qpos[:] = q
        mujoco.mj_kinematics(m, dg)
        mujoco.mj_comPos(m, dg)
        g = np.zeros(self.n)
        mujoco.mj_rne(m, dg, 0, g)
        return g.tolist(), self.pose(dg)

    def mass_matrix(self, q):
        m, d = self.m, self.d
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_makeM(m, d)
        M = np.zeros((self.n, self.n))
        mujoco.mj_fullM(m, d, M)
        return M.tolist()

    def coriolis(self, q, qd):
        m0, d0 = self.m0, self.d0
        d0.qpos[:], d0.qvel[:] = q, qd
        mujoco.mj_kinematics(m0, d0)
        mujoco.mj_comPos(m0, d0)
        mujoco.mj_comVel(m0, d0)
        h = np.zeros(self.n)
        mujoco.mj_rne(m0, d0, 0, h)
        return h.tolist()

    def damping(self, qd):
        self.d.qvel[:] = qd
        mujoco.mj_passive(self.m, self.d)
        return self.d.qfrc_damper.tolist()

    def energies(self, q, qd):
        m, d = self.m, self.d
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_makeM(m, d)
        mujoco.mj_energyVel(m, d)
        kinetic = float(d.energy[1])
        mujoco.mj_kinematics(m, d)
        mujoco.mj_energyPos(m, d)
        return kinetic, float(d.energy[0])

    def joint_positions(self, q):
        m, d = self.m, self.d
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        tip = d.site_xpos[self.site] if self.site >= 0 else d.xpos[self.body]
        return [tuple(p) for p in d.xanchor.tolist()] + [tuple(tip.tolist())]


def _damped_arm(folder) -> str:
    text = BUILTIN["arm7"].mjcf.read_text(encoding="utf-8")
    path = folder / "damped.xml"
    path.write_text(text.replace('type="hinge"', 'type="hinge" damping="0.7" armature="0.05"'),
                    encoding="utf-8")
    return str(path)


CASES = {"upper-body MJCF (site tip)": lambda tmp: str(BUILTIN["upper-body"].mjcf),
         "mobile-manipulator URDF (link tip, carriages merged)":
             lambda tmp: str(BUILTIN["mobile-manipulator"].urdf),
         "arm7 with damping and armature": _damped_arm}


@pytest.mark.parametrize("case", list(CASES))
def test_every_method_is_its_documented_call_sequence(case, tmp_path):
    """At 10 random states each method's result equals the replay of its documented calls
    exactly; so does one RK4 step (``plant.arm.rk4`` over the replayed forward dynamics is what
    ``rk4_step`` is documented to be) and the gravity Jacobian (the stated differences)."""
    from wavecosim.plant.arm import rk4
    robot = SpatialRobot(CASES[case](tmp_path))
    mjb = tmp_path / "model.mjb"
    robot.save_model(mjb)
    replay = Replay(str(mjb), robot.tip)
    for q, qd, tau in random_states(robot.joint_types, 10, seed=31):
        assert robot.forward_dynamics(q, qd, tau) == replay.forward_dynamics(q, qd, tau)
        assert robot.kinematics(q) == replay.kinematics(q)
        assert robot.forward_kinematics(q) == replay.kinematics(q)[0]
        assert robot.pose_and_twist(q, qd) == replay.pose_and_twist(q, qd)
        assert robot.gravity_and_pose(q) == replay.gravity_and_pose(q)
        assert robot.gravity(q) == replay.gravity_and_pose(q)[0]
        assert robot.mass_matrix(q) == replay.mass_matrix(q)
        assert robot.coriolis(q, qd) == replay.coriolis(q, qd)
        assert robot.damping(qd) == replay.damping(qd)
        assert (robot.kinetic_energy(q, qd), robot.potential_energy(q)) == \
            replay.energies(q, qd)
        assert robot.joint_positions(q) == replay.joint_positions(q)
        assert robot.rk4_step(q, qd, tau, 1e-4) == \
            rk4(lambda a, b, t=tau: replay.forward_dynamics(a, b, t), q, qd, 1e-4)
    q = random_states(robot.joint_types, 1, seed=32)[0][0]
    h = GRAVITY_JACOBIAN_STEP
    joints = [0, 2]
    cols = []
    for k in joints:
        qp, qm = list(q), list(q)
        qp[k], qm[k] = q[k] + h, q[k] - h
        gp, gm = replay.gravity_and_pose(qp)[0], replay.gravity_and_pose(qm)[0]
        cols.append([(gp[j] - gm[j]) / (2.0 * h) for j in joints])
    assert robot.gravity_jacobian(q, joints) == [[cols[c][r] for c in range(2)] for r in range(2)]

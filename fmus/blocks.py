"""Blocks: the core objects of `plant` and `controllers` behind flat, named, scalar inputs,
outputs and parameters.

This is the one mapping from the core to co-simulation variables. The master's in-process
components (`cosim.inprocess`) and the FMUs (`fmus.python_fmu`) both wrap these blocks, so a
variable means the same thing, is sliced the same way and starts from the same value in both.
No mathematics here: every formula is in `plant` or `controllers`.

Each block declares the parameters it takes (:attr:`Block.parameters`, names of
:data:`BLOCK_PARAMETERS`); the FMU variables, the values an importer is given and the checks all
derive from that one list. Signal names and units are in `fmus.signals`.

Only the standard library and the core packages are imported: this module travels inside
every FMU.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ..controllers import (ComplianceController, ReferenceController, WaveJointController,
                           WavePort, consistent_start, delay_samples, joint_indices)
from ..controllers.task import target_pose
from ..parameters import per_joint
from ..plant import environment_from, rk4_step_with_wrench
from ..plant.robot import is_spatial, robot_model
from ..plant.tip_wrench import pose_and_twist
from ..plant.environment import PHYSICAL
from .block import (BLOCK_PARAMETERS, MODEL_PARAMETERS, ROBOT, Block, SampledBlock, StepError,
                    block_parameters, resolve, samples_per_step)
from .layout import Group as G, Layout, Shape
from .network_block import NetworkBlock

__all__ = ["MODEL_PARAMETERS", "BLOCK_PARAMETERS", "resolve", "Block", "PlantBlock",
           "ComplianceBlock", "WaveJointBlock", "WavePortBlock", "ReferenceBlock", "DelayBlock",
           "EnvironmentBlock",
           "NetworkBlock",
           "BLOCKS",
           "samples_per_step", "StepError", "fmu_parameter_values"]


def _controllers_model(p):
    """The controllers' model: the plant's parameters unless model_l/model_m say otherwise (the
    planar arm; a spatial robot's controllers use its model file)."""
    return robot_model(p, p["model_l"] or p["l"], p["model_m"] or p["m"])


def _local_damping(p, joints) -> list[float] | None:
    """The local joint damping ``D_q`` of ``joints`` (0-based), None when there is none."""
    Dq = p.get("D_q")
    if Dq is None or not any(Dq[j] for j in joints):
        return None
    return [Dq[j] for j in joints]


class PlantBlock(Block):
    """The robot arm: inputs ``tau[i]`` and the external tip wrench ``F_ext.x|y|phi`` (world
    frame, held over the step); outputs ``q[i]``, ``qd[i]``, the tip pose ``x, y, phi``, its
    twist ``xd, yd, phid`` and the wrench ``F_env.x|y|phi`` of the environment evaluated
    inside the plant (its parameters; none by default). Continuous; a step of h is
    ``ceil(h/dt)`` RK4 steps with the torque and the external wrench held."""

    kind = "plant"
    timing = "continuous"
    parameters = ROBOT + PHYSICAL
    LAYOUT = Layout(
        inputs=(G("tau", "n"), G("F_ext", "wrench")),
        outputs=(G("q", "n"), G("qd", "n"), G("", "pose", c="pose"), G("", "twist", c="twist"),
                 G("F_env", "wrench")),
        state=(G("q", "n"), G("qd", "n"), G("tau", "n"), G("F_ext", "wrench")))
    description = ("Planar serial robot arm in a vertical plane (rigid, uniform slender links), "
                   "integrated with classic RK4 and the joint torques held over each step; an "
                   "external tip wrench (input, held) and an environment evaluated at every RK4 "
                   "stage (parameters) act on the tip.")

    def __init__(self, p):
        super().__init__(p)
        self.arm = robot_model(p)
        self.env = environment_from(p)
        self._declare(Shape(tuple(range(self.arm.n)), m=self.arm.task_size))
        self.reset()

    def reset(self) -> None:
        self.q = list(self.p["q0"])
        self.qd = [0.0] * self.arm.n
        self.u = [self.input_start[name] for name in self.inputs]

    def step(self, h: float) -> None:
        self.check_inputs()
        n = max(1, math.ceil(h / self.p["dt"] - 1e-9))
        dt = h / n
        q, qd, u, nj = self.q, self.qd, self.u, self.arm.n
        held = u[nj:]
        if self.env is None and not any(held):
            rk4 = self.arm.rk4_step        # free space: the plain arm
            tau = u[:nj]
            for _ in range(n):
                q, qd = rk4(q, qd, tau, dt)
        else:
            tau, env, arm = u[:nj], self.env and self.env.wrench, self.arm
            for _ in range(n):
                q, qd = rk4_step_with_wrench(arm, q, qd, tau, held, env, dt)
        self.q, self.qd = q, qd

    def get_outputs(self) -> list[float]:
        pose, twist = pose_and_twist(self.arm, self.q, self.qd)
        wrench = [0.0] * self.arm.task_size if self.env is None else self.env.wrench(pose, twist)
        return self.q + self.qd + pose + twist + wrench

    def get_state(self):
        return (tuple(self.q), tuple(self.qd), tuple(self.u))

    def set_state(self, state) -> None:
        q, qd, u = state
        self.q, self.qd, self.u = list(q), list(qd), list(u)


class EnvironmentBlock(Block):
    """The environment as a component of its own: inputs the tip pose ``x, y, phi`` and twist
    ``xd, yd, phid``; outputs the wrench ``F_ext.x|y|phi`` it exerts on the tip, computed from
    the inputs at the start of each step (sampled: the plant holds it over the step). No state
    but its inputs."""

    kind = "environment"
    parameters = PHYSICAL
    LAYOUT = Layout(inputs=(G("", "pose", c="pose"), G("", "twist", c="twist")),
                    outputs=(G("F_ext", "wrench"),),
                    state=(G("", "pose", c="pose"), G("", "twist", c="twist")))
    description = ("Passive environment at the robot's tip: a wall (normal "
                   "spring-damper that never pulls, viscous tangential friction) and a "
                   "spring-damper to an anchor pose; the wrench from the tip pose and twist.")

    def __init__(self, p):
        super().__init__(p)
        self.env = environment_from(p)
        self.m = 6 if is_spatial(p) else 3
        self._declare(Shape((), m=self.m))
        self.reset()

    def reset(self) -> None:
        self.u = [self.input_start[name] for name in self.inputs]
        self._compute()

    def _compute(self) -> None:
        u, at = self.u, self.at["inputs"]
        self.F = ([0.0] * self.m if self.env is None
                  else self.env.wrench(u[at["pose"]], u[at["twist"]]))

    def initialize(self) -> None:
        self._compute()

    def step(self, h: float) -> None:
        self.check_inputs()
        self._compute()

    def get_outputs(self) -> list[float]:
        return list(self.F)

    def get_state(self):
        return (tuple(self.u),)

    def set_state(self, state) -> None:
        self.u = list(state[0])
        self._compute()


class ComplianceBlock(SampledBlock):
    """C#1 (Section V or VI, parameter ``design``): inputs ``q[j], qd[j]`` of its joints and the
    received wave ``v_v[i]``; outputs ``tau[j]``, the wave ``u_v[i]`` and the diagnostics
    ``qv[i], qv_dot[i], q2bar[i], tau_v2[i]``, ``e_fig.*``, ``e_ctrl.*`` and ``P_port`` (power
    into the channel, ``tau_v2 . qv_dot``). Starts at the consistent equilibrium of ``q0``."""

    kind = "c1"
    parameters = ROBOT + ("T_d", "Kd", "Dd", "r_step", "b", "K", "M_v", "design", "qbar_tol",
                           "qbar_max_iter")
    LAYOUT = Layout(
        inputs=(G("q", "n1"), G("qd", "n1"), G("v_v", "n2")),
        outputs=(G("tau", "n1"), G("u_v", "n2"), G("qv", "n2"), G("qv_dot", "n2"),
                 G("q2bar", "n2"), G("tau_v2", "n2"), G("e_fig", "wrench"), G("e_ctrl", "wrench"),
                 G("P_port")),
        # ComplianceController.get_state
        state=(G("qv", "n2"), G("qv_dot", "n2"), G("q2bar", "n2"), G("tau", "n1"),
               G("u_v", "n2"), G("qv_used", "n2"), G("qv_dot_used", "n2"), G("tau_v2", "n2"),
               G("e_fig", "wrench"), G("e_ctrl", "wrench"), G("power")))
    description = ("C#1: Cartesian compliance controller through virtual coordinates q_v coupled "
                   "to C#2's joints by wave variables (Section V with virtual inertia M_v, or "
                   "Section VI without).")

    def __init__(self, p):
        super().__init__(p)
        self.model = _controllers_model(p)
        self.c1, self.c2 = joint_indices(p["c2_joints"], self.model.n)
        self.start = consistent_start(self.model, p["q0"], self.c1, self.c2, b=p["b"], K=p["K"],
                                      T_d=p["T_d"], dt=p["dt"])
        self.r_d = target_pose(self.model.forward_kinematics(p["q0"]), p["r_step"])
        c1, c2, q0 = self.c1, self.c2, p["q0"]
        self._declare(Shape(tuple(range(self.model.n)), tuple(c1), tuple(c2),
                            m=self.model.task_size),
                      start=[q0[j] for j in c1] + [0.0] * len(c1) + list(self.start.v_2))
        at = self.at["inputs"]
        self._q, self._qd, self._v = at["q"], at["qd"], at["v_v"]
        self.reset()

    def reset(self) -> None:
        p, cs = self.p, self.start
        self.core = ComplianceController(
            self.model, self.c1, self.c2, design=p["design"], Kd=p["Kd"], Dd=p["Dd"], r_d=self.r_d,
            b=p["b"], T_d=p["T_d"], K=p["K"], M_v=p["M_v"], dt=p["dt"], qv0=cs.qv, tau0=cs.tau1,
            u0=cs.u_v, qbar_tol=p["qbar_tol"], qbar_max_iter=p["qbar_max_iter"],
            Dq1=_local_damping(p, self.c1), q_check=p["q0"])
        self.u = [self.input_start[name] for name in self.inputs]

    def _sample(self) -> None:
        u = self.u
        self.core.step(u[self._q], u[self._qd], u[self._v])

    def get_outputs(self) -> list[float]:
        c = self.core
        return (c.tau + c.u + c.qv_used + c.qv_dot_used + c.q2bar + c.tau_v2 + c.e_fig + c.e_ctrl
                + [c.power])


def _c2_side(block, p) -> Shape:
    """What a block on C#2's side of the channel (C#2, the wave port) knows at construction:
    its joints ``block.c2`` and the consistent start ``block.start`` (a PD of stiffness K);
    returns its shape."""
    model = _controllers_model(p)
    c1, block.c2 = joint_indices(p["c2_joints"], model.n)
    block.start = consistent_start(model, p["q0"], c1, block.c2, b=p["b"], K=p["K"],
                                   T_d=p["T_d"], dt=p["dt"])
    return Shape(tuple(range(model.n)), tuple(c1), tuple(block.c2), m=model.task_size)


class WaveJointBlock(SampledBlock):
    """C#2: inputs ``q[i], qd[i]`` of its joints and the received wave ``u_2[i]``; outputs
    ``tau[i]``, the wave ``v_2[i]``, ``q2d[i]``, ``q2d_dot[i]`` and ``P_port`` (power out of the
    channel, ``tau_2 . q2d_dot``). Starts at the consistent equilibrium of ``q0``."""

    kind = "c2"
    parameters = ROBOT + ("T_d", "b", "K", "B")
    LAYOUT = Layout(
        inputs=(G("q", "n2"), G("qd", "n2"), G("u_2", "n2")),
        outputs=(G("tau", "n2"), G("v_2", "n2"), G("q2d", "n2"), G("q2d_dot", "n2"),
                 G("P_port")),
        # WaveJointController.get_state
        state=(G("q2d", "n2"), G("q2d_used", "n2"), G("q2d_dot", "n2"), G("tau", "n2"),
               G("v_2", "n2"), G("power")))
    description = ("C#2: PD coupling of its joints to the wave channel (basic wave teleoperator, "
                   "eqs. 9, 10 and corrected 13).")

    def __init__(self, p):
        super().__init__(p)
        shape = _c2_side(self, p)
        c2, q0 = self.c2, p["q0"]
        self._declare(shape, start=[q0[j] for j in c2] + [0.0] * len(c2) + list(self.start.u_v))
        at = self.at["inputs"]
        self._q, self._qd, self._u = at["q"], at["qd"], at["u_2"]
        self.reset()

    def reset(self) -> None:
        p, cs = self.p, self.start
        self.core = WaveJointController(p["b"], p["K"], p["B"], p["dt"], cs.q2d, cs.tau2, cs.v_2,
                                        _local_damping(p, self.c2))
        self.u = [self.input_start[name] for name in self.inputs]

    def _sample(self) -> None:
        u = self.u
        self.core.step(u[self._q], u[self._qd], u[self._u])

    def get_outputs(self) -> list[float]:
        c = self.core
        return c.tau + c.v + c.q2d_used + c.q2d_dot + [c.power]


class WavePortBlock(SampledBlock):
    """The wave port (`controllers.wave_port`): C#2's side of the channel for a joint controller
    of the user's own (in place of C#2), which steps after it. Inputs ``u_2[i]`` (the received
    wave) and ``tau[i]`` (the controller's torque of the previous sample); outputs the wave
    ``v_2[i]``, the controller's reference for this sample ``q_ref[i]``, ``qd_ref[i]``, and
    ``P_port`` (power out of the channel). ``B`` is the slope of the controller's torque in its
    reference velocity (0 if it takes none). Starts at the consistent equilibrium of ``q0`` for
    a PD of stiffness ``K``."""

    kind = "wave_port"
    parameters = ROBOT + ("T_d", "b", "K", "B")
    LAYOUT = Layout(
        inputs=(G("u_2", "n2"), G("tau", "n2")),
        outputs=(G("v_2", "n2"), G("q_ref", "n2"), G("qd_ref", "n2"), G("P_port")),
        # WavePort.get_state
        state=(G("q2d", "n2"), G("q_ref", "n2"), G("qd_ref", "n2"), G("v_2", "n2"),
               G("power")))
    description = ("Wave port: C#2's side of the wave channel for a joint controller of the "
                   "user's own (its torque in, its reference and the returned wave out).")

    def __init__(self, p):
        super().__init__(p)
        self._declare(_c2_side(self, p), start=list(self.start.u_v) + list(self.start.tau2))
        at = self.at["inputs"]
        self._u, self._tau = at["u_2"], at["tau"]
        self.reset()

    def reset(self) -> None:
        p, cs = self.p, self.start
        self.core = WavePort(p["b"], per_joint(p["B"], len(self.c2)), p["dt"], cs.q2d, cs.v_2)
        self.u = [self.input_start[name] for name in self.inputs]

    def _sample(self) -> None:
        u = self.u
        self.core.step(u[self._u], u[self._tau])

    def get_outputs(self) -> list[float]:
        c = self.core
        return c.v + c.q2d_used + c.q2d_dot + [c.power]


class ReferenceBlock(SampledBlock):
    """Law (3) on one computer: inputs ``q[i], qd[i]`` of every joint, outputs ``tau[i]``. Its
    output before the first sample is ``g(q0)`` (equilibrium). Which inputs arrive delayed and
    where the outputs go is the wiring's business."""

    kind = "reference"
    parameters = ROBOT + ("Kd", "Dd", "r_step")
    LAYOUT = Layout(inputs=(G("q", "n"), G("qd", "n")), outputs=(G("tau", "n"),),
                    state=(G("tau", "n"),))     # ReferenceController.get_state
    description = "Reference Cartesian compliance law (3): gravity compensation, stiffness, damping."

    def __init__(self, p):
        super().__init__(p)
        self.model = _controllers_model(p)
        n = self.n = self.model.n
        self.r_d = target_pose(self.model.forward_kinematics(p["q0"]), p["r_step"])
        self.tau0 = self.model.gravity(p["q0"])
        self._declare(Shape(tuple(range(n)), m=self.model.task_size),
                      start=list(p["q0"]) + [0.0] * n)
        at = self.at["inputs"]
        self._q, self._qd = at["q"], at["qd"]
        self.reset()

    def reset(self) -> None:
        p = self.p
        Dq = p.get("D_q")
        self.core = ReferenceController(self.model, p["Kd"], p["Dd"], self.r_d, self.tau0,
                                        None if Dq is None else list(Dq))
        self.u = [self.input_start[name] for name in self.inputs]

    def _sample(self) -> None:
        self.core.step(self.u[self._q], self.u[self._qd])

    def get_outputs(self) -> list[float]:
        return list(self.core.tau)


class DelayBlock(Block):
    """A delay line of ``size`` signals (sampled): after its step k, output ``y[i]`` is the input
    ``u[i]`` it received at its step ``k - N``, ``N = T_d/dt``. At reset the line is filled
    with the current inputs (their start values, or what the importer set during
    initialization), which are also the outputs before the first step."""

    kind = "delay"
    parameters = ("dt", "T_d")
    LAYOUT = Layout(inputs=(G("u", "w"),), outputs=(G("y", "w"),),
                    # the line oldest first (N = T_d/dt rows), the outputs and the inputs
                    state=(G("line", "w", times="N"), G("y", "w"), G("u", "w")))
    description = ("Delay line: each output is its input delayed by T_d (a whole number of sample "
                   "periods dt), filled at start with the input's initial value.")

    def __init__(self, p, size: int = 1):
        super().__init__(p)
        self.size = int(size)
        self.N = delay_samples(p["T_d"], p["dt"])
        self._declare(Shape((), w=self.size, N=self.N))
        self.reset()

    def reset(self, fill: Sequence[float] | None = None) -> None:
        fill = list(self.u if fill is None else fill)
        self.line = [list(fill) for _ in range(self.N)]
        self.head = 0
        self.y = list(fill)

    def initialize(self) -> None:
        self.reset(fill=self.u)    # the line starts filled with the input's initial value

    def step(self, h: float) -> None:
        self.check_inputs()
        for _ in range(samples_per_step(h, self.p["dt"], self.kind)):
            if self.N == 0:
                self.y = list(self.u)
                continue
            self.y = self.line[self.head]
            self.line[self.head] = list(self.u)
            self.head = (self.head + 1) % self.N

    def get_outputs(self) -> list[float]:
        return list(self.y)

    def get_state(self):
        """The line oldest first (no ring index: every entry is a plain signal value, which
        the linearization may perturb), the outputs and the inputs."""
        line = self.line[self.head:] + self.line[:self.head]
        return (tuple(tuple(v) for v in line), tuple(self.y), tuple(self.u))

    def set_state(self, state) -> None:
        line, y, u = state
        self.line, self.head, self.y, self.u = [list(v) for v in line], 0, list(y), list(u)


#: Block classes by kind.
BLOCKS = {cls.kind: cls for cls in (PlantBlock, ComplianceBlock, WaveJointBlock, WavePortBlock,
                                     ReferenceBlock, DelayBlock, EnvironmentBlock, NetworkBlock)}


def fmu_parameter_values(kind: str, p: Mapping[str, Any]) -> dict[str, object]:
    """FMU parameter values (``Kd[1]``...) of a block kind for a resolved parameter dict.

    For the controllers, ``l`` and ``m`` are their model of the robot: ``model_l``/``model_m``
    when given.
    """
    p = dict(p)
    if kind in ("c1", "c2", "reference"):
        p["l"] = p.get("model_l") or p["l"]
        p["m"] = p.get("model_m") or p["m"]
    if kind == "plant" and is_spatial(p) and p.get("armature") is None:
        # none: the model file's, which the FMU's armature parameter then states (its MJB
        # carries the file's armature: setting the same values changes no bit)
        p["armature"] = tuple(robot_model(p).armature)
    out: dict[str, object] = {}
    for name in block_parameters(BLOCKS[kind], p):
        spec, value = BLOCK_PARAMETERS[name], p[name]
        form = spec.form(value)
        if form == "vector":
            for i, x in enumerate(value):
                out[f"{name}[{i + 1}]"] = float(x)
        elif form == "int":
            out[name] = int(value)
        elif form in ("choice", "text"):
            out[name] = str(value)
        else:
            out[name] = float(value)
    return out

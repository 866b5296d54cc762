"""Blocks: the core objects of `plant` and `controllers` behind flat, named, scalar inputs,
outputs and parameters.

This is the one mapping from the core to co-simulation variables. The master's in-process
components (`cosim.inprocess`) and the FMUs (`fmus.shell`) both wrap these blocks, so a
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

from ..controllers import (CONTROL_PARAMETERS, ComplianceController, ReferenceController,
                         WaveJointController, consistent_start, delay_samples, joint_indices)
from ..controllers.task import target_pose
from ..plant import ARM_PARAMETERS, PRESETS, Parameter, ParameterError, ParameterSet, PlanarArm
from ..parameters import whole_multiple
from .signals import TASK, joint_names

__all__ = ["MODEL_PARAMETERS", "BLOCK_PARAMETERS", "resolve", "Block", "PlantBlock",
           "ComplianceBlock", "WaveJointBlock", "ReferenceBlock", "DelayBlock", "BLOCKS",
           "samples_per_step", "StepError", "fmu_parameter_values"]

#: The controllers' own model of the robot; none means "the same as the plant" (model error).
MODEL_PARAMETERS = ParameterSet("model", [
    Parameter("model_l", "m", "link lengths the controllers assume (none: the plant's l)", None,
              low=0.0, low_open=True, high=100.0, kind="vector", optional=True),
    Parameter("model_m", "kg", "link masses the controllers assume (none: the plant's m)", None,
              low=0.0, low_open=True, high=1e5, kind="vector", optional=True),
])

#: Every parameter a block can take: robot, controllers' model, controllers.
BLOCK_PARAMETERS = ParameterSet(
    "block", list(ARM_PARAMETERS) + list(MODEL_PARAMETERS) + list(CONTROL_PARAMETERS))


class StepError(ValueError):
    """A step cannot be taken: a non-finite input, or a step that is no whole number of samples."""


def resolve(values: Mapping[str, Any], extra: ParameterSet | None = None) -> dict:
    """A complete parameter dict: defaults, then the robot ``preset`` (if ``extra`` declares
    it), then ``values``; validated, with the cross-checks (joint sets, whole delay).

    ``extra`` adds further declared parameters (the master's run parameters).
    """
    catalogue = BLOCK_PARAMETERS if extra is None else BLOCK_PARAMETERS.merged(extra, "scenario")
    values = dict(values)
    catalogue.check_names(values)
    merged = dict(values)
    if "preset" in catalogue:
        preset = catalogue["preset"].validate(values.get("preset", catalogue["preset"].default),
                                              catalogue.owner)
        merged = {**PRESETS[preset], **values}
    n = len(ARM_PARAMETERS["l"].validate(merged.get("l", ARM_PARAMETERS["l"].default), "plant"))
    if "q0" not in merged and n != 3:
        raise ParameterError(f"the arm has {n} links: give q0 with {n} values",
                             parameter="q0", value=None, owner=catalogue.owner)
    sizes = {"l": n, "m": n, "q0": n, "model_l": n, "model_m": n}
    out = catalogue.validate(merged, sizes)
    joint_indices(out["c2_joints"], n)
    delay_samples(out["T_d"], out["dt"])
    return out


def samples_per_step(h: float, dt: float, who: str) -> int:
    """How many samples of period ``dt`` a communication step ``h`` holds; refuse a fraction."""
    n, ratio = whole_multiple(h, dt)
    if n is None or n < 1:
        raise StepError(f"{who} is sampled every dt = {dt:g} s: a communication step of {h:g} s "
                        f"is not a whole number of samples ({ratio:.6g})")
    return n


def _controllers_model(p) -> PlanarArm:
    """The controllers' model: the plant's parameters unless model_l/model_m say otherwise."""
    return PlanarArm(p["model_l"] or p["l"], p["model_m"] or p["m"], p["g0"])


#: The robot's parameters, which every block but the delay line takes (the controllers' l and m
#: are their model of the robot: see :func:`fmu_parameter_values`).
_ROBOT = ("l", "m", "g0", "q0", "dt")


class Block:
    """A core object with named scalar inputs and outputs.

    Attributes
    ----------
    kind : str
        Block type (also the FMU's name stem).
    timing : {"sampled", "continuous"}
        "sampled": outputs after a step were computed from the inputs at its start and are held
        over it; "continuous": outputs after a step are the values at its end.
    parameters : tuple of str
        Names of the parameters the block takes.
    inputs, outputs : tuple of str
    input_start : dict
        Start value of every input.
    """

    kind = ""
    timing = "sampled"
    description = ""
    #: The parameters of :data:`BLOCK_PARAMETERS` the block takes (the others keep their
    #: defaults inside it): its FMU parameters, in this order.
    parameters: tuple[str, ...] = ()

    def __init__(self, p: Mapping[str, Any]):
        self.p = dict(p)
        self.inputs: tuple[str, ...] = ()
        self.outputs: tuple[str, ...] = ()
        self.input_start: dict[str, float] = {}
        self.u: list[float] = []

    def _declare(self, inputs, outputs, start: Sequence[float] | None = None):
        self.inputs, self.outputs = tuple(inputs), tuple(outputs)
        start = list(start) if start is not None else [0.0] * len(self.inputs)
        self.input_start = dict(zip(self.inputs, start))
        self.u = list(start)

    def set_inputs(self, values: Sequence[float]) -> None:
        self.u = list(values)

    def initialize(self) -> None:
        """End of initialization: the inputs now hold their initial values. Default: nothing."""

    def check_inputs(self) -> None:
        """Raise StepError naming the first non-finite input."""
        total = sum(self.u)
        if total - total != 0.0:     # NaN or an infinity somewhere (or an overflowing sum)
            for name, v in zip(self.inputs, self.u):
                if not math.isfinite(v):
                    raise StepError(f"{self.kind}: input {name} = {v} is not finite")

    # subclasses: reset(), step(h), get_outputs(), get_state(), set_state()


class PlantBlock(Block):
    """The robot arm: inputs ``tau[i]``; outputs ``q[i]``, ``qd[i]`` and the tip pose ``x, y,
    phi``. Continuous; a step of h is ``ceil(h/dt)`` RK4 steps with the torque held."""

    kind = "plant"
    timing = "continuous"
    parameters = _ROBOT
    description = ("Planar serial robot arm in a vertical plane (rigid, uniform slender links), "
                   "integrated with classic RK4 and the joint torques held over each step.")

    def __init__(self, p):
        super().__init__(p)
        self.arm = PlanarArm(p["l"], p["m"], p["g0"])
        n = self.arm.n
        self._declare(joint_names("tau", range(n)),
                      joint_names("q", range(n)) + joint_names("qd", range(n)) + list(TASK))
        self.reset()

    def reset(self) -> None:
        self.q = list(self.p["q0"])
        self.qd = [0.0] * self.arm.n
        self.u = [self.input_start[name] for name in self.inputs]

    def step(self, h: float) -> None:
        self.check_inputs()
        n = max(1, math.ceil(h / self.p["dt"] - 1e-9))
        dt = h / n
        q, qd, tau, rk4 = self.q, self.qd, self.u, self.arm.rk4_step
        for _ in range(n):
            q, qd = rk4(q, qd, tau, dt)
        self.q, self.qd = q, qd

    def get_outputs(self) -> list[float]:
        return self.q + self.qd + self.arm.forward_kinematics(self.q)

    def get_state(self):
        return (tuple(self.q), tuple(self.qd), tuple(self.u))

    def set_state(self, state) -> None:
        q, qd, u = state
        self.q, self.qd, self.u = list(q), list(qd), list(u)


class _SampledBlock(Block):
    """A discrete controller: a step of h = n dt runs n samples with the inputs held."""

    _h = None
    _n = 1

    def step(self, h: float) -> None:
        self.check_inputs()
        if h != self._h:          # the step rarely changes: check it once
            self._n = samples_per_step(h, self.p["dt"], self.kind)
            self._h = h
        if self._n == 1:
            self._sample()
        else:
            for _ in range(self._n):
                self._sample()

    def get_state(self):
        return self.core.get_state()

    def set_state(self, state) -> None:
        self.core.set_state(state)


class ComplianceBlock(_SampledBlock):
    """C#1 (Section V or VI, parameter ``design``): inputs ``q[j], qd[j]`` of its joints and the
    received wave ``v_v[i]``; outputs ``tau[j]``, the wave ``u_v[i]`` and the diagnostics
    ``qv[i], qv_dot[i], q2bar[i], tau_v2[i]``, ``e_fig.*``, ``e_ctrl.*`` and ``P_port`` (power
    into the channel, ``tau_v2 . qv_dot``). Starts at the consistent equilibrium of ``q0``."""

    kind = "c1"
    parameters = _ROBOT + ("T_d", "Kd", "Dd", "r_step", "b", "K", "M_v", "design", "qbar_tol",
                           "qbar_max_iter")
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
        self.n1 = len(c1)
        self._declare(
            joint_names("q", c1) + joint_names("qd", c1) + joint_names("v_v", c2),
            joint_names("tau", c1) + joint_names("u_v", c2) + joint_names("qv", c2)
            + joint_names("qv_dot", c2) + joint_names("q2bar", c2) + joint_names("tau_v2", c2)
            + [f"e_fig.{a}" for a in TASK] + [f"e_ctrl.{a}" for a in TASK] + ["P_port"],
            start=[q0[j] for j in c1] + [0.0] * len(c1) + list(self.start.v_2))
        self.reset()

    def reset(self) -> None:
        p, cs = self.p, self.start
        self.core = ComplianceController(
            self.model, self.c1, self.c2, design=p["design"], Kd=p["Kd"], Dd=p["Dd"], r_d=self.r_d,
            b=p["b"], T_d=p["T_d"], K=p["K"], M_v=p["M_v"], dt=p["dt"], qv0=cs.qv, tau0=cs.tau1,
            u0=cs.u_v, qbar_tol=p["qbar_tol"], qbar_max_iter=p["qbar_max_iter"])
        self.u = [self.input_start[name] for name in self.inputs]

    def _sample(self) -> None:
        u, n1 = self.u, self.n1
        self.core.step(u[:n1], u[n1:2 * n1], u[2 * n1:])

    def get_outputs(self) -> list[float]:
        c = self.core
        return (c.tau + c.u + c.qv_used + c.qv_dot_used + c.q2bar + c.tau_v2 + c.e_fig + c.e_ctrl
                + [c.power])


class WaveJointBlock(_SampledBlock):
    """C#2: inputs ``q[i], qd[i]`` of its joints and the received wave ``u_2[i]``; outputs
    ``tau[i]``, the wave ``v_2[i]``, ``q2d[i]``, ``q2d_dot[i]`` and ``P_port`` (power out of the
    channel, ``tau_2 . q2d_dot``). Starts at the consistent equilibrium of ``q0``."""

    kind = "c2"
    parameters = _ROBOT + ("T_d", "b", "K", "B")
    description = ("C#2: PD coupling of its joints to the wave channel (basic wave teleoperator, "
                   "eqs. 9, 10 and corrected 13).")

    def __init__(self, p):
        super().__init__(p)
        model = _controllers_model(p)
        c1, self.c2 = joint_indices(p["c2_joints"], model.n)
        self.start = consistent_start(model, p["q0"], c1, self.c2, b=p["b"], K=p["K"],
                                      T_d=p["T_d"], dt=p["dt"])
        c2, q0 = self.c2, p["q0"]
        self.n2 = len(c2)
        self._declare(
            joint_names("q", c2) + joint_names("qd", c2) + joint_names("u_2", c2),
            joint_names("tau", c2) + joint_names("v_2", c2) + joint_names("q2d", c2)
            + joint_names("q2d_dot", c2) + ["P_port"],
            start=[q0[j] for j in c2] + [0.0] * len(c2) + list(self.start.u_v))
        self.reset()

    def reset(self) -> None:
        p, cs = self.p, self.start
        self.core = WaveJointController(p["b"], p["K"], p["B"], p["dt"], cs.q2d, cs.tau2, cs.v_2)
        self.u = [self.input_start[name] for name in self.inputs]

    def _sample(self) -> None:
        u, n = self.u, self.n2
        self.core.step(u[:n], u[n:2 * n], u[2 * n:])

    def get_outputs(self) -> list[float]:
        c = self.core
        return c.tau + c.v + c.q2d_used + c.q2d_dot + [c.power]


class ReferenceBlock(_SampledBlock):
    """Law (3) on one computer: inputs ``q[i], qd[i]`` of every joint, outputs ``tau[i]``. Its
    output before the first sample is ``g(q0)`` (equilibrium). Which inputs arrive delayed and
    where the outputs go is the wiring's business."""

    kind = "reference"
    parameters = _ROBOT + ("Kd", "Dd", "r_step")
    description = "Reference Cartesian compliance law (3): gravity compensation, stiffness, damping."

    def __init__(self, p):
        super().__init__(p)
        self.model = _controllers_model(p)
        n = self.n = self.model.n
        self.r_d = target_pose(self.model.forward_kinematics(p["q0"]), p["r_step"])
        self.tau0 = self.model.gravity(p["q0"])
        self._declare(joint_names("q", range(n)) + joint_names("qd", range(n)),
                      joint_names("tau", range(n)), start=list(p["q0"]) + [0.0] * n)
        self.reset()

    def reset(self) -> None:
        p = self.p
        self.core = ReferenceController(self.model, p["Kd"], p["Dd"], self.r_d, self.tau0)
        self.u = [self.input_start[name] for name in self.inputs]

    def _sample(self) -> None:
        n = self.n
        self.core.step(self.u[:n], self.u[n:])

    def get_outputs(self) -> list[float]:
        return list(self.core.tau)


class DelayBlock(Block):
    """A delay line of ``size`` signals (sampled): after its step k, output ``y[i]`` is the input
    ``u[i]`` it received at its step ``k - N``, ``N = T_d/dt``. At reset the line is filled
    with the current inputs (their start values, or what the importer set during
    initialization), which are also the outputs before the first step."""

    kind = "delay"
    parameters = ("dt", "T_d")
    description = ("Delay line: each output is its input delayed by T_d (a whole number of sample "
                   "periods dt), filled at start with the input's initial value.")

    def __init__(self, p, size: int = 1):
        super().__init__(p)
        self.size = int(size)
        self.N = delay_samples(p["T_d"], p["dt"])
        self._declare([f"u[{i + 1}]" for i in range(self.size)],
                      [f"y[{i + 1}]" for i in range(self.size)])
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
        return (tuple(tuple(v) for v in self.line), self.head, tuple(self.y), tuple(self.u))

    def set_state(self, state) -> None:
        line, head, y, u = state
        self.line, self.head, self.y, self.u = [list(v) for v in line], head, list(y), list(u)


#: Block classes by kind.
BLOCKS = {cls.kind: cls for cls in (PlantBlock, ComplianceBlock, WaveJointBlock, ReferenceBlock,
                                     DelayBlock)}


def fmu_parameter_values(kind: str, p: Mapping[str, Any]) -> dict[str, object]:
    """FMU parameter values (``Kd[1]``...) of a block kind for a resolved parameter dict.

    For the controllers, ``l`` and ``m`` are their model of the robot: ``model_l``/``model_m``
    when given.
    """
    p = dict(p)
    if kind in ("c1", "c2", "reference"):
        p["l"] = p.get("model_l") or p["l"]
        p["m"] = p.get("model_m") or p["m"]
    out: dict[str, object] = {}
    for name in BLOCKS[kind].parameters:
        spec, value = BLOCK_PARAMETERS[name], p[name]
        if spec.kind == "vector":
            for i, x in enumerate(value):
                out[f"{name}[{i + 1}]"] = float(x)
        elif spec.kind == "int":
            out[name] = int(value)
        elif spec.kind == "choice":
            out[name] = str(value)
        else:
            out[name] = float(value)
    return out

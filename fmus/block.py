"""The base of every block: the parameters a block can take, their resolution, and the
``Block`` interface (named scalar inputs and outputs) that `fmus.blocks` implements.

Standard library and the core packages only: this module travels inside every FMU.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ..controllers import CONTROL_PARAMETERS, NETWORK_PARAMETERS, delay_samples, joint_indices
from ..plant import ARM_PARAMETERS, ENVIRONMENT_PARAMETERS, PRESETS, Parameter, ParameterSet
from ..plant.environment import environment_from, unit_length
from ..plant.robot import (ROBOT_PARAMETERS, is_spatial, joint_numbers, robot_info,
                           spatial_defaults)
from ..parameters import ParameterError, whole_multiple
from .layout import Layout, Shape

__all__ = ["MODEL_PARAMETERS", "LINK_PARAMETERS", "BLOCK_PARAMETERS", "ROBOT", "resolve", "Block", "SampledBlock",
           "samples_per_step", "StepError", "block_parameters"]

#: The controllers' own model of the robot; none means "the same as the plant" (model error).
MODEL_PARAMETERS = ParameterSet("model", [
    Parameter("model_l", "m", "link lengths the controllers assume (none: the plant's l)", None,
              low=0.0, low_open=True, high=100.0, kind="vector", optional=True),
    Parameter("model_m", "kg", "link masses the controllers assume (none: the plant's m)", None,
              low=0.0, low_open=True, high=1e5, kind="vector", optional=True),
])

#: What the wiring (not the user) sets on a network block, and the trace file.
LINK_PARAMETERS = ParameterSet("network", [
    Parameter("latency_added", "", "steps of delay the stepping scheme adds on the connections "
              "into and out of the network block (set by the wiring: the link keeps T_d)", 0,
              low=0, high=10**6, kind="int"),
    Parameter("delay_trace", "", "file of per-packet delays in s (one per line, '#' comments), "
              "used in turn instead of the jitter; '' for none", "", kind="text"),
])

#: Every parameter a block can take: robot, controllers' model, controllers, environment,
#: network.
BLOCK_PARAMETERS = ParameterSet(
    "block", list(ARM_PARAMETERS) + list(ROBOT_PARAMETERS) + list(MODEL_PARAMETERS)
    + list(CONTROL_PARAMETERS) + list(ENVIRONMENT_PARAMETERS) + list(NETWORK_PARAMETERS)
    + list(LINK_PARAMETERS))

#: A spatial robot's wall defaults (SPEC section 11: the section 8 formulas in 3-D): a plane
#: through the world origin with normal -x until a scenario places it.
_SPATIAL_WALL = {"wall_point": (0.0, 0.0, 0.0), "wall_normal": (-1.0, 0.0, 0.0)}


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
    links = len(ARM_PARAMETERS["l"].validate(merged.get("l", ARM_PARAMETERS["l"].default),
                                             "plant"))
    if is_spatial(merged):
        info = robot_info(merged)
        n, m, wall = info.n, info.task_size, 3
        for name in ("model_l", "model_m"):
            if merged.get(name) is not None:
                raise ParameterError(
                    f"model parameter '{name}' describes the planar arm; the controllers of a "
                    f"spatial robot use its model file", parameter=name, value=merged[name],
                    owner="model")
        given = merged.get("c2_joints", dict(info.defaults).get("c2_joints"))
        if given is None:
            raise ParameterError(
                f"the robot {merged['robot']!r} has the joints {', '.join(info.joint_names)}: "
                f"give c2_joints, the joints C#2 drives (names or numbers from 1)",
                parameter="c2_joints", value=None, owner="controller")
        numbers = joint_numbers(given, info.joint_names)
        c1, c2 = joint_indices(numbers, n)
        merged = {**spatial_defaults(info, c2), **_SPATIAL_WALL, **merged, "c2_joints": numbers}
    else:
        n, m, wall = links, 3, 2
        if "q0" not in merged and n != 3:
            raise ParameterError(f"the arm has {n} links: give q0 with {n} values",
                                 parameter="q0", value=None, owner=catalogue.owner)
        if merged.get("D_q") is not None:
            raise ParameterError(
                "controller parameter 'D_q' (local joint damping) is for spatial robots, whose "
                "null space needs it (SPEC section 11); the planar arm has none",
                parameter="D_q", value=merged["D_q"], owner="controller")
    c2_count = len(CONTROL_PARAMETERS["c2_joints"].validate(
        merged.get("c2_joints", CONTROL_PARAMETERS["c2_joints"].default), "controller"))
    if not is_spatial(merged) and merged.get("armature") is not None:
        raise ParameterError(
            "plant parameter 'armature' is a spatial robot's (the planar arm's links are its "
            "whole inertia)", parameter="armature", value=merged["armature"], owner="plant")
    sizes = {"l": links, "m": links, "q0": n, "model_l": links, "model_m": links, "D_q": n,
             "armature": n,
             "Kd": m, "Dd": m, "r_step": m, "wall_point": wall, "wall_normal": wall,
             "b": c2_count, "K": c2_count, "B": c2_count, "M_v": c2_count}
    out = catalogue.validate(merged, sizes)
    if is_spatial(out):
        # one value a joint, however given: a spatial robot's FMUs lay every "joints"
        # parameter out per joint, so that a scenario may give it per joint (Section V's M_v)
        for spec in catalogue:
            if spec.kind == "joints" and isinstance(out.get(spec.name), float):
                out[spec.name] = (out[spec.name],) * sizes[spec.name]
        environment_from(out)           # a spatial robot's environment is a wall: say so now
    joint_indices(out["c2_joints"], n)
    delay_samples(out["T_d"], out["dt"])
    unit_length(out["wall_normal"])
    return out


def block_parameters(cls, p: Mapping[str, Any]) -> tuple[str, ...]:
    """The parameters a block of class ``cls`` takes for the robot of ``p``: ``cls.parameters``
    for the planar arm; for a spatial robot, without the planar arm's ``l`` and ``m`` (its
    model file, ``robot`` and ``tip`` are the FMU's structure, like ``c2_joints``) and with the
    controllers' local joint damping ``D_q``."""
    if not is_spatial(p):
        return cls.parameters
    out = tuple(name for name in cls.parameters if name not in ("l", "m"))
    if cls.kind == "plant":
        out += ("armature",)
    if cls.kind in ("c1", "c2", "reference"):
        out += ("D_q",)
    return out


def samples_per_step(h: float, dt: float, who: str) -> int:
    """How many samples of period ``dt`` a communication step ``h`` holds; refuse a fraction."""
    n, ratio = whole_multiple(h, dt)
    if n is None or n < 1:
        raise StepError(f"{who} is sampled every dt = {dt:g} s: a communication step of {h:g} s "
                        f"is not a whole number of samples ({ratio:.6g})")
    return n


#: The robot's parameters, which every block but the delay line takes (the controllers' l and m
#: are their model of the robot: see `fmus.blocks.fmu_parameter_values`).
ROBOT = ("l", "m", "g0", "q0", "dt")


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
    #: The block's inputs, outputs and state, declared once (`fmus.layout`): the variable
    #: names, the slices below and the compiled blocks' offsets (wc_layout.h) derive from it.
    LAYOUT: Layout
    #: The parameters of :data:`BLOCK_PARAMETERS` the block takes (the others keep their
    #: defaults inside it): its FMU parameters, in this order.
    parameters: tuple[str, ...] = ()

    def __init__(self, p: Mapping[str, Any]):
        self.p = dict(p)
        self.inputs: tuple[str, ...] = ()
        self.outputs: tuple[str, ...] = ()
        self.input_start: dict[str, float] = {}
        self.u: list[float] = []

    def _declare(self, shape: Shape, start: Sequence[float] | None = None):
        """Take the structure: the variable names from :attr:`LAYOUT`, the slices of its
        groups (``self.at[part][key]``), the inputs' start values (default 0)."""
        self.shape = shape
        self.inputs = tuple(self.LAYOUT.names("inputs", shape))
        self.outputs = tuple(self.LAYOUT.names("outputs", shape))
        self.at = {part: {key: slice(a, a + size) for key, (a, size)
                          in self.LAYOUT.offsets(part, shape).items()}
                   for part in ("inputs", "outputs", "state")}
        start = list(start) if start is not None else [0.0] * len(self.inputs)
        if len(start) != len(self.inputs):
            raise ValueError(f"{self.kind}: {len(start)} start values for "
                             f"{len(self.inputs)} inputs")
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


class SampledBlock(Block):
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

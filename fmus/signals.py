"""Names, units and meanings of the blocks' signals (the FMU variables' units and descriptions).

Variable names follow the physical joint numbers (1 = base): ``q[1]``, ``tau[2]``; the wave
variables and virtual coordinates carry the number of the C#2 joint they belong to
(``u_v[1]``, ``qv[1]``); task-space signals are ``x``, ``y``, ``phi``, ``e_fig.x``, ...

Standard library only: this module travels inside every FMU.
"""

from __future__ import annotations

from typing import Sequence

__all__ = ["TASK", "TWIST", "SPATIAL_TASK", "SIGNALS", "signal_info", "joint_names",
           "wrench_names", "task_axes", "pose_names", "twist_names"]

from .layout import SPATIAL_POSE, SPATIAL_TWIST

#: The task-space coordinates of the tip.
TASK = ("x", "y", "phi")
#: The tip's twist (world frame), ``J(q) qd``.
TWIST = ("xd", "yd", "phid")
#: The axes of a spatial robot's task error and wrench (SPEC section 11): position or force
#: x, y, z; orientation or moment about x, y, z.
SPATIAL_TASK = ("x", "y", "z", "rx", "ry", "rz")
_ANGULAR = ("phi", "rx", "ry", "rz")


def task_axes(m: int = 3) -> tuple[str, ...]:
    """The axes of a task error or wrench (``e_true.x`` ...) of a task space of dimension m."""
    return TASK if m == 3 else SPATIAL_TASK


def pose_names(m: int = 3) -> tuple[str, ...]:
    """The tip pose outputs of the plant: ``x, y, phi``; a spatial robot's position and rotation
    matrix ``x, y, z, R11 ... R33``."""
    return TASK if m == 3 else SPATIAL_POSE


def twist_names(m: int = 3) -> tuple[str, ...]:
    """The tip twist outputs of the plant."""
    return TWIST if m == 3 else SPATIAL_TWIST

#: Meaning and unit of every signal, by name stem (``q[2]`` -> ``q``, ``e_fig.x`` -> ``e_fig``).
SIGNALS = {
    "q": ("rad", "joint angle (relative to the previous link)"),
    "qd": ("rad/s", "joint velocity"),
    "tau": ("Nm", "joint torque"),
    "x": ("m", "tip position x"), "y": ("m", "tip position y"),
    "phi": ("rad", "tip orientation (absolute angle of the last link)"),
    "xd": ("m/s", "tip velocity x"), "yd": ("m/s", "tip velocity y"),
    "phid": ("rad/s", "tip angular velocity"),
    "z": ("m", "tip position z"), "zd": ("m/s", "tip velocity z"),
    "wx": ("rad/s", "tip angular velocity about x"), "wy": ("rad/s", "tip angular velocity about y"),
    "wz": ("rad/s", "tip angular velocity about z"),
    **{f"R{i}{j}": ("1", f"tip orientation: rotation matrix element ({i}, {j}), world frame")
       for i in (1, 2, 3) for j in (1, 2, 3)},
    "u_v": ("sqrt(W)", "forward wave sent by C#1, eq. (12)"),
    "v_v": ("sqrt(W)", "return wave received by C#1 (C#2's v_2, delayed T_d)"),
    "u_2": ("sqrt(W)", "forward wave received by C#2 (C#1's u_v, delayed T_d)"),
    "v_2": ("sqrt(W)", "return wave sent by C#2, corrected eq. (13)"),
    "qv": ("rad", "virtual coordinate of a C#2 joint, kept by C#1"),
    "qv_dot": ("rad/s", "virtual velocity"),
    "q2bar": ("rad", "quasi-static estimate of the C#2 joint, eq. (17)"),
    "tau_v2": ("Nm", "wave port torque on the virtual coordinate, eq. (11)/(24)"),
    "e_fig": ("", "error r_d - f(q1, q2bar) of Figs. 9, 10"),
    "e_ctrl": ("", "controller's own error r_d - f(q1, q_v) of Fig. 13"),
    "P_port": ("W", "power into the wave channel at this port (out of it for C#2)"),
    "q2d": ("rad", "C#2's integrator state q2d, eq. (10)"),
    "q2d_dot": ("rad/s", "C#2's wave-side velocity, eq. (10)"),
    "q_ref": ("rad", "reference position the wave port gives a joint controller for its next "
                     "sample"),
    "qd_ref": ("rad/s", "reference velocity the wave port gives a joint controller (the port's "
                        "velocity at this sample)"),
    "E_sent": ("J", "wave energy sent into this direction of the network since the start"),
    "E_received": ("J", "wave energy delivered by this direction of the network"),
    "E_removed": ("J", "wave energy the passivity controller removed"),
    "E_generated": ("J", "energy the network alone delivered beyond what was sent"),
    "n_lost": ("", "packets lost so far"),
}
#: Wrenches on the tip (world frame), by name stem: force x, y [N] and moment phi [Nm].
_WRENCHES = {"F_ext": "external wrench on the tip (world frame), held over the step",
             "F_env": "wrench of the environment evaluated inside the plant, on the tip"}
_DELAY_SIGNALS = {"u": ("", "delay-line or network input"),
                  "y": ("", "delay-line or network output: the input T_d earlier")}


#: The signals indexed by a joint number (``q[3]``, ``qv[1]``...), and the unit each takes for a
#: prismatic ("slide") joint: the table's units are a revolute joint's.
_SLIDE_UNITS = {"rad": "m", "rad/s": "m/s", "Nm": "N"}
_JOINT_SIGNALS = ("q", "qd", "tau", "u_v", "v_v", "u_2", "v_2", "qv", "qv_dot", "q2bar",
                  "tau_v2", "q2d", "q2d_dot", "q_ref", "qd_ref")


def signal_info(name: str, joints: Sequence[tuple[str, str]] | None = None) -> tuple[str, str]:
    """``(unit, meaning)`` of a signal name such as ``q[2]``, ``e_fig.phi`` or ``y[1]``.

    ``joints``: the robot's joints as ``(name, type)`` pairs in joint order ("hinge" or
    "slide"; a spatial robot's); then a joint signal's meaning names its joint (``q[1]``:
    "joint angle (relative to the previous link), base_x") and a slide joint's units are
    m, m/s, N."""
    stem, bracket, index = name.partition("[")
    if joints is not None and bracket and stem in _JOINT_SIGNALS:
        unit, doc = SIGNALS[stem]
        joint, kind = joints[int(index.rstrip("]")) - 1]
        return (_SLIDE_UNITS.get(unit, unit) if kind == "slide" else unit), f"{doc}, {joint}"
    if "." in stem:
        stem, axis = stem.split(".", 1)
        if stem in _WRENCHES:
            return ("Nm" if axis in _ANGULAR else "N"), f"{_WRENCHES[stem]}, {axis}"
        return ("rad" if axis in _ANGULAR else "m"), f"{SIGNALS[stem][1]}, {axis}"
    table = _DELAY_SIGNALS if bracket and stem in _DELAY_SIGNALS else SIGNALS
    unit, doc = table[stem]
    return unit, (f"{doc}, {index.rstrip(']')}" if bracket else doc)


def wrench_names(prefix: str, m: int = 3) -> list[str]:
    """``prefix.x``, ``prefix.y``, ``prefix.phi``: a wrench's force x, y and moment (a spatial
    robot's: force x, y, z and moment about x, y, z)."""
    return [f"{prefix}.{a}" for a in task_axes(m)]


def joint_names(prefix: str, joints: Sequence[int]) -> list[str]:
    """``prefix[j+1]`` for 0-based joint indices ``joints``."""
    return [f"{prefix}[{j + 1}]" for j in joints]

"""Declared controller parameters (SPEC section 3), each once with unit, meaning and range."""

from __future__ import annotations

from ..parameters import Parameter, ParameterError, ParameterSet, whole_multiple

__all__ = ["CONTROL_PARAMETERS", "DESIGNS", "PLACEMENTS", "LINK_PLACEMENTS", "delay_samples",
           "joint_indices"]

#: C#1 designs: Section V (virtual inertia) and Section VI (no virtual inertia).
DESIGNS = ("V", "VI")
#: Where the reference law (3) is evaluated when the link has a delay (SPEC section 4).
PLACEMENTS = ("none", "law_on_c1", "cross", "law_on_c2")
#: The placements of law (3) whose signals cross the link ("none" is the undelayed law).
LINK_PLACEMENTS = PLACEMENTS[1:]

CONTROL_PARAMETERS = ParameterSet("controller", [
    Parameter("dt", "s", "sample period of every controller", 1e-4, low=0.0, low_open=True,
              high=1.0),
    Parameter("T_d", "s", "one-way communication delay between C#1 and C#2", 0.006, low=0.0,
              high=10.0),
    # Kd, Dd, r_step of a spatial robot: 6 values, (x, y, z) then the rotation (a rotation
    # vector in the world frame for r_step)
    Parameter("Kd", "N/m, N/m, Nm/rad", "Cartesian stiffness diag(x, y, phi)",
              (1000.0, 1000.0, 100.0), low=0.0, low_open=True, high=1e7, kind="vector"),
    Parameter("Dd", "Ns/m, Ns/m, Nms/rad", "Cartesian damping diag(x, y, phi)",
              (100.0, 100.0, 10.0), low=0.0, low_open=True, high=1e6, kind="vector"),
    Parameter("r_step", "m, m, rad", "step of the target r_d - f(q0) applied at t = 0",
              (0.10, 0.0, 0.0), low=-10.0, high=10.0, kind="vector"),
    # b, K, B, M_v: one value for every C#2 joint, or one per joint (for a prismatic joint in
    # N s/m, N/m, N s/m, kg)
    Parameter("b", "Nms/rad", "wave impedance", 10.0, low=0.0, low_open=True, high=1e6,
              kind="joints"),
    Parameter("K", "Nm/rad", "C#2 PD stiffness of the wave teleoperator", 1000.0, low=0.0,
              low_open=True, high=1e8, kind="joints"),
    Parameter("B", "Nms/rad", "C#2 PD damping of the wave teleoperator", 40.0, low=0.0,
              high=1e6, kind="joints"),
    Parameter("M_v", "kg m2", "virtual inertia of q_v (Section V)", 0.1, low=0.0, low_open=True,
              high=1e4, kind="joints"),
    # D_q: tau_i -= D_q,i qdot_i on each computer's own joints (N s/m for a prismatic joint)
    Parameter("D_q", "Nms/rad", "local joint damping of each joint, added by the computer that "
              "measures it (none: 0)", None, low=0.0, high=1e6, kind="vector", optional=True),
    Parameter("c2_joints", "", "joints driven by C#2 (1 = base); the rest belong to C#1", (1,),
              low=1, kind="ints"),
    Parameter("design", "", "C#1 design: 'V' (virtual inertia, Sec. V) or 'VI' (none, Sec. VI)",
              "VI", kind="choice", choices=DESIGNS),
    Parameter("placement", "", "where the reference law (3) runs when the link has a delay",
              "law_on_c1", kind="choice", choices=PLACEMENTS),
    Parameter("qbar_tol", "rad", "tolerance of the fixed-point iteration for q2bar", 1e-12,
              low=0.0, low_open=True, high=1e-3),
    Parameter("qbar_max_iter", "", "iteration limit of the q2bar fixed point", 100, low=1,
              high=10000, kind="int"),
])


def joint_indices(c2_joints, n: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """0-based index tuples ``(c1, c2)`` of C#1's and C#2's joints for an n-link arm.

    ``c2_joints`` are 1-based joint numbers. C#2 must own at least one joint and at most
    n - 1 (C#1 needs at least one of its own).
    """
    spec = CONTROL_PARAMETERS["c2_joints"]
    joints = spec.validate(c2_joints, "controller")
    bad = [j for j in joints if not 1 <= j <= n]
    if bad or len(set(joints)) != len(joints) or len(joints) >= n:
        raise ParameterError(
            f"controller parameter 'c2_joints' = {list(joints)}: expected distinct joint numbers "
            f"from 1 to {n}, at most {n - 1} of them (C#1 keeps at least one joint)",
            parameter="c2_joints", value=c2_joints, owner="controller")
    c2 = tuple(sorted(j - 1 for j in joints))
    c1 = tuple(i for i in range(n) if i not in c2)
    return c1, c2


def delay_samples(T_d: float, dt: float) -> int:
    """Number of samples N = T_d / dt; refuse a delay that is not a whole number of them."""
    T_d = CONTROL_PARAMETERS["T_d"].validate(T_d, "controller")
    dt = CONTROL_PARAMETERS["dt"].validate(dt, "controller")
    n, ratio = whole_multiple(T_d, dt)
    if n is None:
        raise ParameterError(
            f"controller parameter 'T_d' = {T_d:g} s is not a whole number of sample periods "
            f"dt = {dt:g} s (T_d/dt = {ratio:.6g})", parameter="T_d", value=T_d, owner="controller")
    return n

"""Contact with the world (SPEC 8): the wall scenarios, the environment in a scenario's system,
its port energy ``E_env`` and the contact metrics of a run.

The environment is coupled one of two ways (parameter ``coupling``):

* ``plant``: the plant evaluates it at every RK4 stage (its environment parameters); the
  wrench recorded as ``F_ext.*`` is the plant's ``F_env.*``, at the state of each sample;
* ``component``: an environment component (``environment.fmu``) steps before the plant, reads
  the tip pose and twist at t_k and outputs the wrench, which the plant holds over the step
  (what a user gets when the environment comes from another tool). The plant's own environment
  is then off.

Either way the result has ``F_ext.x|y|phi`` and ``E_env`` (:class:`plant.PortEnergy`: the work
the environment did on the robot).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ....controllers.contact import compliance_rest_pose, spatial_wall_force, wave_rest_state
from ....controllers.contact_metrics import contact_metrics
from ....controllers.running_sums import port_energy_block
from ....parameters import per_joint
from ....controllers.task import inverse_kinematics
from ....fmus.signals import TASK, pose_names, twist_names, wrench_names
from ....plant import ARM_PARAMETERS, PlanarArm, PortEnergy, Wall, environment_from, without_environment
from ...connection import Connection
from ...observers import DerivedSignal

__all__ = ["wall_scenarios", "WALL_X", "has_environment", "drawn_environment", "plant_parameters",
           "wire_environment", "run_contact_metrics", "expected_rest", "rest_pose"]

_START = tuple(PlanarArm().forward_kinematics(ARM_PARAMETERS["q0"].default))
#: The default wall: normal -x through x(q0) + 0.08 m, so the 0.10 m step commands 2 cm into it.
WALL_X = _START[0] + 0.08

#: (name stem, kind, title, values as pairs) of the controllers pushed against the walls.
_DESIGNS = (
    ("reference-no-delay", "reference", "law (3) on one computer, no delay",
     (("placement", "none"), ("T_d", 0.0))),
    ("reference-law-on-c1", "reference", "law (3) on C#1, T_d = 2 ms (converges in free space)",
     (("placement", "law_on_c1"), ("T_d", 0.002))),
    ("wave-virtual-inertia-0.1", "wave", "wave variables, Section V, M_v = 0.1, T_d = 6 ms",
     (("design", "V"), ("M_v", 0.1))),
    ("wave-no-virtual-inertia", "wave", "wave variables, Section VI, T_d = 6 ms",
     (("design", "VI"),)),
)
_WALLS = (("wall", 1e4, "1e4"), ("stiff-wall", 1e6, "1e6"))
_COUPLINGS = (("", "plant", "in the plant"),
              ("-held", "component", "a component: its wrench held over the step"))
_PAPER = ("Sec. VIII: the wave-variable designs are passive, hence robust in interaction with "
          "unknown but passive environments (not shown in the paper).")


def wall_scenarios() -> list[dict]:
    """The wall scenarios, as keyword arguments of `scenarios.Scenario` (fresh dicts)."""
    wall = {"wall_point": (WALL_X, _START[1]), "wall_normal": (-1.0, 0.0), "stop": 1.5}
    return [{"name": f"{name}-{stem}{suffix}", "kind": kind, "figures": (),
             "title": f"{title}; target 2 cm inside a wall of {text} N/m ({how})",
             "values": {**dict(values), **wall, "k_w": k_w, "coupling": coupling},
             "paper": _PAPER}
            for name, k_w, text in _WALLS for suffix, coupling, how in _COUPLINGS
            for stem, kind, title, values in _DESIGNS]


def has_environment(p: Mapping[str, Any]) -> bool:
    """Whether the parameters describe an environment that exerts anything."""
    return environment_from(p) is not None


def drawn_environment(p: Mapping[str, Any]) -> list[dict]:
    """The environment as the animation draws it (`arm_motion.environment_from_json`): each
    wall as ``{"kind": "wall", "point", "normal"}``, a hand as ``{"kind": "anchor", "point"}``;
    empty when nothing acts."""
    env = environment_from(p)
    out = []
    for e in env.elements if env is not None else ():
        if isinstance(e, Wall):
            out.append({"kind": "wall", "point": list(e.p), "normal": list(e.n)})
        else:
            out.append({"kind": "anchor", "point": [float(v) for v in e.r[:2]]})
    return out


def plant_parameters(p: Mapping[str, Any]) -> Mapping[str, Any]:
    """The plant's parameters: without its own environment when that is a component."""
    return without_environment(p) if p["coupling"] == "component" else p


def _port_energy(held: bool, source: str, axes=TASK) -> DerivedSignal:
    acc = PortEnergy(held)
    n = len(axes)
    return DerivedSignal.from_function(
        ["E_env"], [f"{source}.{a}" for a in axes] + [f"plant.{a}" for a in axes],
        reset=acc.reset,
        get_state=acc.get_state, set_state=acc.set_state,
        block=lambda columns: (port_energy_block(acc, columns[:, :n], columns[:, n:]),))


def wire_environment(wiring, make, p: Mapping[str, Any], comps: list) -> list:
    """Add the environment to a scenario's system (``comps`` ends with the plant), its result
    columns ``F_ext.*`` and ``E_env``; return the derived signals it needs (none without an
    environment)."""
    if not has_environment(p):
        return []
    held = p["coupling"] == "component"
    m = wiring.m
    if held:
        # before the plant: it reads the tip at t_k, the plant holds its wrench over the step
        comps.insert(len(comps) - 1, make["environment"]("env", p))
        wiring.connections += [Connection(f"plant.{v}", f"env.{v}")
                               for v in pose_names(m) + twist_names(m)]
        wiring.connections += [Connection(f"env.{v}", f"plant.{v}")
                               for v in wrench_names("F_ext", m)]
    source = "env.F_ext" if held else "plant.F_env"
    for a in wiring.axes:
        wiring.columns[f"F_ext.{a}"] = f"{source}.{a}"
    wiring.columns["E_env"] = "E_env"
    # the work of the wrench: a spatial wall's is a force at the tip (no moment): F . p_dot
    return [_port_energy(held, source, TASK if m == 3 else ("x", "y", "z"))]


def rest_pose(p: Mapping[str, Any], r_d) -> list[float]:
    """Where law (3) would rest with target ``r_d``: ``r_d`` itself in free space, else against
    the environment (the guess of a linearization's rest state in contact)."""
    env = environment_from(p)
    if env is None:
        return list(r_d)
    if len(r_d) == 12:          # a spatial robot: its wall pushes the position only
        R = list(r_d[3:])
        position = compliance_rest_pose(p["Kd"][:3], r_d[:3],
                                        lambda r, twist: env.wrench(list(r) + R, twist))
        return list(position) + R
    return compliance_rest_pose(p["Kd"], r_d, env.wrench)


def _walls(p):
    return [e for e in environment_from(p).elements if isinstance(e, Wall)]


def expected_rest(p: Mapping[str, Any], facts, kind: str) -> tuple[list[float], list[float]]:
    """``(pose, wrench)`` of the static equilibrium of a scenario's loop in contact
    (`controllers.contact`), with the controllers' model the robot."""
    env = environment_from(p)
    model = facts.model
    pose = compliance_rest_pose(p["Kd"], facts.r_d, env.wrench)
    if kind == "reference":
        return pose, list(env.wrench(pose, (0.0, 0.0, 0.0)))
    plant = PlanarArm(p["l"], p["m"], p["g0"])
    guess = inverse_kinematics(plant, pose, p["q0"])
    rest = wave_rest_state(plant, model, facts.c1, facts.c2, Kc=facts.start.Kc, Kd=p["Kd"],
                           r_d=facts.r_d, env=env.wrench, q_guess=guess)
    return list(rest.pose), list(rest.wrench)


def expected_spatial_force(p: Mapping[str, Any], facts, kind: str, q_end) -> float | None:
    """The normal force of a spatial robot's rest against its wall (`controllers.contact.
    spatial_wall_force`, at the run's final joint angles ``q_end``); law (3) has no channel.
    None without a wall or with a rotational K_d other than isotropic translation."""
    walls = _walls(p)
    Kd = p["Kd"]
    if not walls or not Kd[0] == Kd[1] == Kd[2]:
        return None
    wall = walls[0]
    d0 = wall.penetration(facts.r_d[:3])
    if kind == "reference":
        return d0 / (1.0 / wall.k + 1.0 / Kd[0])
    # the series picture is the channel's springs in the small: not stated where gravity bends
    # C#2's joints by more than SMALL_DEFLECTION (the upper body's spine: 0.09 rad)
    g = facts.model.gravity(list(q_end))
    if max(abs(g[j] / k) for j, k in zip(facts.c2, per_joint(facts.start.Kc, len(facts.c2)))) \
            > SMALL_DEFLECTION:
        return None
    return spatial_wall_force(facts.model, q_end, facts.c2, facts.start.Kc, Kd[0], wall.k,
                              wall.n, d0)


#: The largest static deflection K_c^-1 g_2 of C#2's joints [rad, m] for which the series
#: formula of the wall force (`controllers.contact.spatial_wall_force`) is stated.
SMALL_DEFLECTION = 0.01


def run_contact_metrics(result, p: Mapping[str, Any], facts, kind: str, window: float) -> dict:
    """`controllers.contact_metrics.contact_metrics` of a run, with its expected rest (a
    spatial robot's: the tip position and the force, its wall exerting no moment)."""
    spatial = bool(p.get("robot"))
    axes = ("x", "y", "z") if spatial else TASK
    cols = {c: result.column(c) for c in ("time", "E_env", *(f"F_ext.{a}" for a in axes),
                                            *(f"e_true.{a}" for a in axes))}
    poses = [[facts.r_d[i] - cols[f"e_true.{a}"][k] for i, a in enumerate(axes)]
             for k in range(len(cols["time"]))]
    walls = _walls(p)
    penetration = [walls[0].penetration(r) if walls else math.nan for r in poses]
    if spatial:
        n = len(p["q0"])
        q_end = ([float(result.column(f"q[{j + 1}]")[-1]) for j in range(n)] if len(result)
                 else list(p["q0"]))
        force = expected_spatial_force(p, facts, kind, q_end)
        expected = {"force": force, "penetration": force / walls[0].k
                    if walls and force is not None else None}
        wrench = [cols[f"F_ext.{a}"] for a in axes]
        wrench = [np.sqrt(wrench[0] ** 2 + wrench[1] ** 2), wrench[2], 0.0 * wrench[2]]
    else:
        pose, w = expected_rest(p, facts, kind)
        expected = {"force": math.hypot(w[0], w[1]),
                    "penetration": walls[0].penetration(pose) if walls else None}
        wrench = [cols[f"F_ext.{a}"] for a in TASK]
    V_end = environment_from(p).potential(poses[-1]) if poses else math.nan
    return contact_metrics(cols["time"], wrench, penetration,
                           cols["E_env"], V_end=V_end, window=window,
                           complete=result.status == "complete", expected=expected)

"""The paper's scenarios (Figs. 7-14) as named systems, and the parameter catalogue they share.

A scenario is a topology (reference law (3) in one of its delay placements, or the wave-variable
loop with C#1 of Section V or VI) plus parameter values. Every value is a declared parameter of
:data:`SCENARIO_PARAMETERS` (robot, controllers, run), so a scenario file, ``--set name=value``
and the defaults all go through the same validation. The one-way delay ``T_d`` is both a
controller parameter (C#1's model of the channel, via ``K_c``) and the delay of the connections
that cross the link: it is given once.

Wiring (Gauss-Seidel, order controllers then plant, so that no loop gets a hidden sample):

* wave loop: ``plant.q/qd[j] -> c1`` (C#1's joints), ``plant.q/qd[i] -> c2`` (C#2's joints),
  ``c1.tau[j]``, ``c2.tau[i] -> plant``, ``c1.u_v[i] -> c2.u_2[i]`` and
  ``c2.v_2[i] -> c1.v_v[i]`` with delay ``T_d``;
* law (3): each computer that evaluates it is a ``ReferenceComponent`` reading its own joints
  live and the other computer's delayed by ``T_d``; a torque computed on one computer for the
  other's joints reaches the plant ``T_d`` later (the receiving computer just applies it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from controllers import (CONTROL_PARAMETERS, ChannelEnergy, ComplianceController,
                         ReferenceController, WaveJointController, consistent_start,
                         delay_samples, joint_indices)
from controllers.metrics import target_pose, task_error
from plant import ARM_PARAMETERS, PRESETS, Parameter, ParameterError, ParameterSet, PlanarArm

from .connection import Connection
from .errors import ConfigurationError
from .execution import Execution
from .inprocess import (TASK, ComplianceComponent, PlantComponent, ReferenceComponent,
                        WaveJointComponent, joint_names)
from .observers import ChannelEnergyMonitor, DerivedSignal, DivergenceStop, Recorder
from .result import Result
from .scenario_file import register_component_type
from .system import System

__all__ = ["ARM_PARAMETERS", "CONTROL_PARAMETERS", "MODEL_PARAMETERS", "RUN_PARAMETERS", "SCENARIO_PARAMETERS", "Scenario", "SCENARIOS", "find_scenario",
           "scenario_names", "resolve_parameters", "resolve_values", "build", "run_scenario",
           "Built", "COMPONENT_TYPES"]

#: The controllers' own model of the robot; none means "the same as the plant" (model error study).
MODEL_PARAMETERS = ParameterSet("model", [
    Parameter("model_l", "m", "link lengths the controllers assume (none: the plant's l)", None,
              low=0.0, low_open=True, kind="vector", optional=True),
    Parameter("model_m", "kg", "link masses the controllers assume (none: the plant's m)", None,
              low=0.0, low_open=True, kind="vector", optional=True),
])

RUN_PARAMETERS = ParameterSet("run", [
    Parameter("preset", "", "robot preset whose masses and lengths are the defaults",
              "default", kind="choice", choices=tuple(PRESETS)),
    Parameter("stop", "s", "simulated time", 1.5, low=0.0, low_open=True, high=1e6),
    Parameter("algorithm", "", "stepping scheme of the master", "gauss-seidel", kind="choice",
              choices=("gauss-seidel", "jacobi")),
    Parameter("record_every", "", "record every k-th sample", 1, low=1, high=10**9, kind="int"),
    Parameter("diverge_limit", "m", "stop as unstable once |e_true.x| or |e_true.y| exceeds this",
              1.0, low=0.0, low_open=True, high=100.0),
])

#: Every parameter a scenario can set: robot, controllers, run.
SCENARIO_PARAMETERS = ParameterSet(
    "scenario", list(ARM_PARAMETERS) + list(MODEL_PARAMETERS) + list(CONTROL_PARAMETERS)
    + list(RUN_PARAMETERS))


@dataclass(frozen=True)
class Scenario:
    """One named scenario: a topology and the parameter values that differ from the defaults."""

    name: str
    kind: str                      # "reference" or "wave"
    title: str
    figures: tuple[str, ...]       # paper figures it reproduces
    aliases: tuple[str, ...] = ()
    values: Mapping[str, Any] = field(default_factory=dict)
    paper: str = ""                # what the paper says about it


SCENARIOS: tuple[Scenario, ...] = (
    Scenario("reference-no-delay", "reference", "law (3) on one computer, no delay",
             ("7",), ("fig7",), {"placement": "none", "T_d": 0.0, "stop": 1.0},
             "Step response of the reference controller (3) without delay: settles, with some "
             "transient error in y and phi since (3) has no inertia decoupling."),
    Scenario("reference-law-on-c1", "reference",
             "law (3) on C#1 with q2 delayed 6 ms, C#2 applies tau2 6 ms later",
             ("8",), ("fig8",), {"placement": "law_on_c1", "stop": 0.5},
             "With T_d = 6 ms the original control law (3) is unstable; the simulation was "
             "stopped after 0.5 s."),
    Scenario("reference-cross", "reference",
             "law (3) on both computers, each with its own joints live and the other's delayed",
             (), (), {"placement": "cross", "stop": 1.0},
             "Not in the paper: the other delay placement of SPEC section 4."),
    Scenario("reference-law-on-c2", "reference", "law (3) on C#2 with q1 delayed 6 ms",
             (), (), {"placement": "law_on_c2", "stop": 1.0},
             "Not in the paper: mirror image of Fig. 8's placement."),
    Scenario("wave-virtual-inertia-0.1", "wave",
             "wave variables, C#1 of Section V with M_v = 0.1 kg m^2",
             ("9", "11"), ("fig9", "fig11"), {"design": "V", "M_v": 0.1},
             "The system with wave communication converges and does not become unstable; the "
             "response differs from Fig. 7 because of the delay. q_v and q2 differ in steady "
             "state by K_c^-1 g_2."),
    Scenario("wave-virtual-inertia-1", "wave",
             "wave variables, C#1 of Section V with M_v = 1 kg m^2",
             ("10", "12"), ("fig10", "fig12"), {"design": "V", "M_v": 1.0},
             "A large virtual inertia considerably influences the closed-loop dynamics (slower, "
             "overshoot), even if no instability occurs."),
    Scenario("wave-no-virtual-inertia", "wave",
             "wave variables, C#1 of Section VI (no virtual inertia)",
             ("13", "14"), ("fig13", "fig14"), {"design": "VI"},
             "Performance similar to Section V with small virtual inertia (Fig. 9); the "
             "controller's own error r_d - f(q1, q_v) goes to zero."),
)


def scenario_names() -> list[str]:
    return [s.name for s in SCENARIOS]


def find_scenario(name: str) -> Scenario:
    """The scenario called ``name`` (or with that alias); ConfigurationError with the closest."""
    for s in SCENARIOS:
        if name == s.name or name in s.aliases:
            return s
    from plant.parameters import closest
    every = [n for s in SCENARIOS for n in (s.name, *s.aliases)]
    near = closest(name, every)
    hint = f"; did you mean {', '.join(near)}?" if near else ""
    raise ConfigurationError(f"unknown scenario {name!r}{hint} (valid: {', '.join(every)})")


def resolve_values(values: Mapping[str, Any]) -> dict:
    """A complete parameter dict: defaults, then the robot preset, then ``values``; validated
    against :data:`SCENARIO_PARAMETERS`, with the cross-checks (joint sets, whole delay)."""
    values = dict(values)
    SCENARIO_PARAMETERS.check_names(values)
    preset = RUN_PARAMETERS["preset"].validate(values.get("preset", "default"), "scenario")
    merged = {**PRESETS[preset], **values}
    n = len(ARM_PARAMETERS["l"].validate(merged.get("l", ARM_PARAMETERS["l"].default), "plant"))
    sizes = {"l": n, "m": n, "q0": n, "model_l": n, "model_m": n}
    if "q0" not in merged and n != 3:
        raise ParameterError(f"the arm has {n} links: give q0 with {n} values",
                             parameter="q0", value=None, owner="scenario")
    out = SCENARIO_PARAMETERS.validate(merged, sizes)
    joint_indices(out["c2_joints"], n)
    delay_samples(out["T_d"], out["dt"])
    return out


def resolve_parameters(scenario: Scenario, overrides: Mapping[str, Any] | None = None) -> dict:
    """The scenario's values overridden by ``overrides`` (unknown names refused with the
    closest valid ones), resolved by :func:`resolve_values`."""
    overrides = dict(overrides or {})
    SCENARIO_PARAMETERS.check_names(overrides)
    return resolve_values({**scenario.values, **overrides})


# -- components from a resolved parameter dict (also the scenario-file component types) ------

def _model(p) -> PlanarArm:
    """The controllers' own model of the robot: the plant's parameters unless ``model_l`` or
    ``model_m`` say otherwise."""
    return PlanarArm(p["model_l"] or p["l"], p["model_m"] or p["m"], p["g0"])


def _target(model: PlanarArm, p) -> list[float]:
    return target_pose(model.forward_kinematics(p["q0"]), p["r_step"])


def _wave_start(model: PlanarArm, p):
    c1, c2 = joint_indices(p["c2_joints"], model.n)
    cs = consistent_start(model, p["q0"], c1, c2, b=p["b"], K=p["K"], T_d=p["T_d"], dt=p["dt"])
    return c1, c2, cs


def make_plant(name: str, p) -> PlantComponent:
    return PlantComponent(name, PlanarArm(p["l"], p["m"], p["g0"]), p["q0"])


def make_compliance(name: str, p) -> ComplianceComponent:
    """C#1 of Section V or VI (``design``), started consistently at ``q0``."""
    model = _model(p)
    c1, c2, cs = _wave_start(model, p)
    r_d = _target(model, p)
    return ComplianceComponent(name, lambda: ComplianceController(
        model, c1, c2, design=p["design"], Kd=p["Kd"], Dd=p["Dd"], r_d=r_d, b=p["b"],
        T_d=p["T_d"], K=p["K"], M_v=p["M_v"], dt=p["dt"], qv0=cs.qv, tau0=cs.tau1, u0=cs.u_v,
        qbar_tol=p["qbar_tol"], qbar_max_iter=p["qbar_max_iter"]))


def make_wave_joint(name: str, p) -> WaveJointComponent:
    """C#2, started consistently at ``q0``."""
    model = _model(p)
    _, c2, cs = _wave_start(model, p)
    return WaveJointComponent(name, lambda: WaveJointController(
        p["b"], p["K"], p["B"], p["dt"], cs.q2d, cs.tau2, cs.v_2), c2)


def make_reference(name: str, p) -> ReferenceComponent:
    """Law (3) over every joint; its output before the first sample is g(q0)."""
    model = _model(p)
    r_d, tau0 = _target(model, p), model.gravity(p["q0"])
    return ReferenceComponent(
        name, lambda: ReferenceController(model, p["Kd"], p["Dd"], r_d, tau0), p["dt"])


#: Component types of scenario files: ``type = "plant"`` etc., parameters by their names in
#: :data:`SCENARIO_PARAMETERS` (defaults for the rest).
COMPONENT_TYPES = {"plant": make_plant, "compliance": make_compliance,
                   "wave_joint": make_wave_joint, "reference": make_reference}
for _type, _make in COMPONENT_TYPES.items():
    register_component_type(_type, lambda name, values, _make=_make: _make(name, resolve_values(values)))


@dataclass
class Built:
    """A scenario made ready to run: the system, its derived signals and observers."""

    scenario: Scenario
    parameters: dict
    system: System
    derived: list
    observers: list
    r_d: list
    energy: ChannelEnergyMonitor | None = None

    def summary(self) -> dict:
        """Run facts beyond the result table, for the JSON next to it."""
        out = {"scenario": self.scenario.name, "parameters": self.parameters}
        if self.energy is not None:
            out["E_channel_min"] = self.energy.minimum
            out["t_E_channel_min"] = self.energy.t_minimum
        return out

    def execution(self) -> Execution:
        return Execution(self.system, observers=self.observers, derived=self.derived)


def _e_true(r_d) -> DerivedSignal:
    return DerivedSignal.from_function(
        [f"e_true.{a}" for a in TASK], [f"plant.{a}" for a in TASK],
        lambda v: task_error(r_d, v))


def _energy(dt: float, E0: float) -> DerivedSignal:
    acc = ChannelEnergy(dt, E0)
    return DerivedSignal.from_function(
        ["E_channel"], ["c1.P_port", "c2.P_port"], lambda v: (acc.update(v[0], v[1]),), acc.reset)


def build(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
          backend: str = "inprocess") -> Built:
    """Build the system of a scenario with the given parameter overrides."""
    if isinstance(scenario, str):
        scenario = find_scenario(scenario)
    if backend != "inprocess":
        if backend == "fmu":
            raise ConfigurationError(
                "backend 'fmu' is not available yet: the FMUs of the plant and controllers are "
                "not built by this version; use --backend inprocess")
        raise ConfigurationError(f"unknown backend {backend!r}; valid: inprocess, fmu")
    p = resolve_parameters(scenario, overrides)
    model = _model(p)
    n = model.n
    c1, c2 = joint_indices(p["c2_joints"], n)
    T_d = p["T_d"]
    r_d = _target(model, p)
    plant = make_plant("plant", p)
    connections: list[Connection] = []

    def link(src_comp, dst_comp, prefix_src, prefix_dst, joints, delay=0.0):
        for j in joints:
            connections.append(Connection(f"{src_comp}.{prefix_src}[{j + 1}]",
                                          f"{dst_comp}.{prefix_dst}[{j + 1}]", delay))

    columns: dict[str, str] = {}
    for prefix in ("q", "qd"):
        for j in range(n):
            columns[f"{prefix}[{j + 1}]"] = f"plant.{prefix}[{j + 1}]"
    for a in TASK:
        columns[f"e_true.{a}"] = f"e_true.{a}"
    derived = [_e_true(r_d)]
    watch = [f"plant.{v}" for v in plant.outputs]

    if scenario.kind == "wave":
        comps = [make_compliance("c1", p), make_wave_joint("c2", p), plant]
        for prefix in ("q", "qd"):
            link("plant", "c1", prefix, prefix, c1)
            link("plant", "c2", prefix, prefix, c2)
        link("c1", "plant", "tau", "tau", c1)
        link("c2", "plant", "tau", "tau", c2)
        link("c1", "c2", "u_v", "u_2", c2, T_d)
        link("c2", "c1", "v_2", "v_v", c2, T_d)
        for j in range(n):
            columns[f"tau[{j + 1}]"] = f"{'c2' if j in c2 else 'c1'}.tau[{j + 1}]"
        for prefix, comp in (("qv", "c1"), ("qv_dot", "c1"), ("q2bar", "c1"), ("q2d", "c2"),
                             ("u_v", "c1"), ("v_2", "c2")):
            for j in c2:
                columns[f"{prefix}[{j + 1}]"] = f"{comp}.{prefix}[{j + 1}]"
        for err in ("e_fig", "e_ctrl"):
            for a in TASK:
                columns[f"{err}.{a}"] = f"c1.{err}.{a}"
        columns["E_channel"] = "E_channel"
        derived.append(_energy(p["dt"], _wave_start(model, p)[2].E0))
        watch += [f"c1.{v}" for v in comps[0].outputs]
    elif scenario.kind == "reference":
        placement = p["placement"] if T_d > 0 else "none"
        if placement == "none":
            comps = [make_reference("c1", p), plant]
            everything = range(n)
            link("plant", "c1", "q", "q", everything)
            link("plant", "c1", "qd", "qd", everything)
            link("c1", "plant", "tau", "tau", everything)
        else:
            # who evaluates (3): (computer, its own joints, the other's joints)
            sides = {"law_on_c1": [("c1", c1, c2)], "law_on_c2": [("c2", c2, c1)],
                     "cross": [("c1", c1, c2), ("c2", c2, c1)]}[placement]
            comps = [make_reference(name, p) for name, _, _ in sides] + [plant]
            for name, own, other in sides:
                for prefix in ("q", "qd"):
                    link("plant", name, prefix, prefix, own)
                    link("plant", name, prefix, prefix, other, T_d)
                link(name, "plant", "tau", "tau", own)
                if placement != "cross":
                    link(name, "plant", "tau", "tau", other, T_d)
    else:  # pragma: no cover - guarded by the SCENARIOS table
        raise ConfigurationError(f"scenario {scenario.name!r} has unknown kind {scenario.kind!r}")

    system = System(comps, connections, step=p["dt"], stop=p["stop"], start=0.0,
                    order=[c.name for c in comps], algorithm=p["algorithm"],
                    parameters={"scenario": scenario.name, **p})
    observers = [Recorder(columns, every=p["record_every"]),
                 DivergenceStop({"e_true.x": p["diverge_limit"], "e_true.y": p["diverge_limit"]},
                                check_finite=watch)]
    energy = None
    if scenario.kind == "wave":
        energy = ChannelEnergyMonitor("E_channel")
        observers.append(energy)
    return Built(scenario, p, system, derived, observers, r_d, energy)


def run_scenario(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
                 backend: str = "inprocess") -> Result:
    """Build and run a scenario; the result keeps what was computed even if the run failed."""
    built = build(scenario, overrides, backend)
    return built.execution().run()

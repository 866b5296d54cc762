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
* law (3): each computer that evaluates it is a reference block reading its own joints
  live and the other computer's delayed by ``T_d``; a torque computed on one computer for the
  other's joints reaches the plant ``T_d`` later (the receiving computer just applies it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from ....controllers import CONTROL_PARAMETERS, ChannelEnergy, joint_indices, series_spring_offset
from ....controllers.running_sums import channel_energy_block
from ....controllers.task import task_error
from ....fmus.blocks import BLOCK_PARAMETERS, BLOCKS, MODEL_PARAMETERS, fmu_parameter_values, resolve
from ....fmus.signals import pose_names, task_axes
from ....plant import ARM_PARAMETERS, PRESETS, Parameter, ParameterSet
from ....plant.robot import robot_info

from ...connection import Connection
from ...errors import ConfigurationError
from ...execution import Execution
from ...inprocess import BlockComponent
from ...observers import ChannelEnergyMonitor, DerivedSignal, DivergenceStop, Recorder
from ...result import Result
from ...system import System
from .contact import (drawn_environment, has_environment, plant_parameters, run_contact_metrics,
                      wall_scenarios)
from .contact import wire_environment
from .network import check_network_parameters, network_requested, network_scenarios, wire_network
from .robots import robot_scenarios

__all__ = ["ARM_PARAMETERS", "CONTROL_PARAMETERS", "MODEL_PARAMETERS", "RUN_PARAMETERS",
           "SCENARIO_PARAMETERS", "Scenario", "SCENARIOS", "ALL_SCENARIOS", "SPATIAL_SCENARIOS",
           "CATALOGUE", "find_scenario",
           "scenario_names",
           "resolve_parameters", "resolve_values", "build", "run_scenario", "Built",
           "COMPONENT_TYPES", "BACKENDS", "fmu_component_types",
           "inprocess_component_types", "verdict_settings"]

RUN_PARAMETERS = ParameterSet("run", [
    Parameter("preset", "", "robot preset whose masses and lengths are the defaults",
              "default", kind="choice", choices=tuple(PRESETS)),
    Parameter("stop", "s", "simulated time", 1.5, low=0.0, low_open=True, high=1e6),
    Parameter("algorithm", "", "stepping scheme of the master", "gauss-seidel", kind="choice",
              choices=("gauss-seidel", "jacobi")),
    Parameter("record_every", "", "record every k-th sample", 1, low=1, high=10**9, kind="int"),
    Parameter("diverge_limit", "m", "stop as unstable once |e_true.x| or |e_true.y| exceeds this",
              1.0, low=0.0, low_open=True, high=100.0),
    Parameter("diverge_rate", "rad/s", "stop as unstable once a joint spins faster than this",
              1000.0, low=0.0, low_open=True, high=1e9),
    # the verdict of a completed run (controllers.metrics.run_verdict)
    Parameter("verdict_window", "s", "converged: at rest over this final window (the run must "
              "last it); also where a run that did not converge is analysed", 0.2, low=0.0,
              low_open=True, high=1e6),
    Parameter("verdict_error_tol", "m", "converged: e_true.x and e_true.y stay within this of a "
              "constant over the final window", 1e-4, low=0.0, low_open=True, high=1.0),
    Parameter("verdict_angle_tol", "rad", "converged: e_true.phi stays within this of a "
              "constant over the final window", 1e-4, low=0.0, low_open=True, high=10.0),
    Parameter("verdict_speed_tol", "rad/s", "converged: every joint slower than this over the "
              "final window", 0.01, low=0.0, low_open=True, high=1e6),
    Parameter("verdict_sustained_rate", "1/s", "not converged: an error envelope whose fitted "
              "rate is within +-this (or within twice its standard error) is sustained (a limit "
              "cycle), else decaying or growing", 0.5, low=0.0, high=1e6),
    Parameter("verdict_fit_periods", "", "not converged: the envelope of an oscillating error "
              "is fitted over this many periods (one peak each; at least the final window)", 8,
              low=2, high=10**6, kind="int"),
])

#: Every parameter a scenario can set: robot, controllers' model, controllers, run.
SCENARIO_PARAMETERS = BLOCK_PARAMETERS.merged(RUN_PARAMETERS, "scenario")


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


#: Every named scenario of the planar arm: the paper's, then the robot against walls
#: (`cosim.app.system.contact`), then imperfect networks on the link (`cosim.app.system.network`).
ALL_SCENARIOS: tuple[Scenario, ...] = (SCENARIOS + tuple(Scenario(**s) for s in wall_scenarios())
                                       + tuple(Scenario(**s) for s in network_scenarios()))
#: The spatial robots' scenarios (`cosim.app.system.robots`).
SPATIAL_SCENARIOS: tuple[Scenario, ...] = tuple(Scenario(**s) for s in robot_scenarios())
#: Every named scenario (what `reproduce` runs, through FMUs): the planar arm's, then the
#: spatial robots'.
CATALOGUE: tuple[Scenario, ...] = ALL_SCENARIOS + SPATIAL_SCENARIOS


def scenario_names() -> list[str]:
    return [s.name for s in CATALOGUE]


def find_scenario(name: str) -> Scenario:
    """The scenario called ``name`` (or with that alias); ConfigurationError with the closest."""
    for s in CATALOGUE:
        if name == s.name or name in s.aliases:
            return s
    from ....parameters import closest
    every = [n for s in CATALOGUE for n in (s.name, *s.aliases)]
    near = closest(name, every)
    hint = f"; did you mean {', '.join(near)}?" if near else ""
    raise ConfigurationError(f"unknown scenario {name!r}{hint} (valid: {', '.join(every)})")


def resolve_values(values: Mapping[str, Any]) -> dict:
    """A complete scenario parameter dict (see `fmus.blocks.resolve`), run parameters included."""
    return resolve(values, RUN_PARAMETERS)


def resolve_parameters(scenario: Scenario, overrides: Mapping[str, Any] | None = None) -> dict:
    """The scenario's values overridden by ``overrides`` (unknown names refused with the
    closest valid ones), resolved by :func:`resolve_values`."""
    overrides = dict(overrides or {})
    SCENARIO_PARAMETERS.check_names(overrides)
    check_network_parameters(overrides)
    return resolve_values({**scenario.values, **overrides})


# -- components from a resolved parameter dict (also the scenario-file component types) ------

def _component(kind: str) -> Callable[..., BlockComponent]:
    """``(name, p, *structure) -> component`` (the network's width is its structure)."""
    return lambda name, p, *structure: BlockComponent(name, BLOCKS[kind](p, *structure))


#: Component types of scenario files (``type = "plant"`` etc.) -> block kinds; their parameters
#: are those of :data:`SCENARIO_PARAMETERS` (defaults for the rest).
COMPONENT_TYPES = {"plant": "plant", "compliance": "c1", "wave_joint": "c2",
                   "wave_port": "wave_port", "reference": "reference", "delay": "delay",
                   "environment": "environment"}


def inprocess_component_types() -> dict:
    """Scenario-file component types (as :data:`COMPONENT_TYPES`) of in-process blocks."""
    return {t: (lambda name, values, kind=kind: _component(kind)(name, resolve_values(values)))
            for t, kind in COMPONENT_TYPES.items()}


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
    facts: Any = None      # the block the wiring's facts came from (r_d, consistent start)

    def summary(self) -> dict:
        """Run facts beyond the result table, for the JSON next to it."""
        out = {"scenario": self.scenario.name, "parameters": self.parameters}
        if self.energy is not None:
            out["E_channel_min"] = self.energy.minimum
            out["t_E_channel_min"] = self.energy.t_minimum
        if has_environment(self.parameters):
            out["environment"] = drawn_environment(self.parameters)
        return out

    def metrics(self, result: Result, interrupted: bool = False) -> dict:
        """:func:`controllers.metrics.run_metrics` of this run's result, with its
        :func:`~controllers.metrics.run_verdict` (``interrupted``: the run was stopped by the
        user, whatever its status says)."""
        from ....controllers.metrics import run_metrics, run_verdict
        info = robot_info(self.parameters)
        axes = task_axes(info.task_size)
        signals = {c: result.column(c) for c in ("time", *(f"e_true.{a}" for a in axes))}
        n = info.n
        speeds = [result.column(f"qd[{i + 1}]") for i in range(n)]
        verdict = run_verdict(signals["time"], {a: signals[f"e_true.{a}"] for a in axes},
                              speeds, status="interrupted" if interrupted else result.status,
                              **verdict_settings(self.parameters, axes))
        sag = None
        if self.scenario.kind == "wave" and len(result):
            facts = self.facts
            j = facts.c2[0]
            signals["E_channel"] = result.column("E_channel")
            signals["qv_minus_q2"] = result.column(f"qv[{j + 1}]") - result.column(f"q[{j + 1}]")
            q_end = [float(result.column(f"q[{i + 1}]")[-1]) for i in range(n)]
            sag = series_spring_offset(facts.model, q_end, facts.c2, facts.start.Kc)[0]
        out = run_metrics(signals, r_step=self.parameters["r_step"], verdict=verdict,
                          t_end=result.t_end, sag_expected=sag, axes=axes)
        if network_requested(self.parameters) and len(result):
            from ..report.network_report import network_facts
            out["network"] = network_facts(result)
        if has_environment(self.parameters) and len(result):
            out["contact"] = run_contact_metrics(result, self.parameters, self.facts,
                                                 self.scenario.kind, verdict_settings(
                                                     self.parameters)["window"])
        return out

    def execution(self, extra_observers=()) -> Execution:
        return Execution(self.system, observers=[*self.observers, *extra_observers],
                         derived=self.derived)


def verdict_settings(parameters: Mapping[str, Any], axes=("x", "y", "phi")) -> dict:
    """The tolerances of :func:`controllers.metrics.run_verdict` (its keyword arguments but
    ``status``) from the ``verdict_*`` run parameters in ``parameters`` (validated; defaults for
    those missing). The errors are keyed by ``axes`` (task error or tip pose): x, y, phi, or a
    spatial robot's x, y, z, rx, ry, rz (an angle tolerance for phi and r*)."""
    p = {q.name: q.validate(parameters[q.name], "run") if q.name in parameters else q.default
         for q in RUN_PARAMETERS if q.name.startswith("verdict_")}
    position, angle = p["verdict_error_tol"], p["verdict_angle_tol"]
    return {"window": p["verdict_window"],
            "error_tol": {a: angle if a == "phi" or a.startswith("r") else position
                          for a in axes},
            "speed_tol": p["verdict_speed_tol"], "sustained_rate": p["verdict_sustained_rate"],
            "fit_periods": p["verdict_fit_periods"]}


def _e_true(r_d, m: int = 3) -> DerivedSignal:
    # the core's formula on the columns of a block (elementwise arithmetic only)
    return DerivedSignal.from_function(
        [f"e_true.{a}" for a in task_axes(m)], [f"plant.{a}" for a in pose_names(m)],
        block=lambda columns: task_error(r_d, columns.T))


def _energy(dt: float, E0: float, port: str = "c2") -> DerivedSignal:
    acc = ChannelEnergy(dt, E0)
    return DerivedSignal.from_function(
        ["E_channel"], ["c1.P_port", f"{port}.P_port"], reset=acc.reset,
        get_state=acc.get_state, set_state=acc.set_state,
        block=lambda columns: (channel_energy_block(acc, columns[:, 0], columns[:, 1]),))


BACKENDS = ("fmu", "inprocess")


def _fmu(kind: str, name: str, p: Mapping[str, Any], fmu_dir):
    """The FMU of a block kind with the parameters ``p`` (FMUs built first if needed)."""
    from ....fmus.build import ensure_fmus

    from ...fmu import FmuComponent
    if p.get("robot"):       # the structure: the robot's model file, its tip, C#2's joints
        paths = ensure_fmus(fmu_dir, robot=p["robot"], tip=p.get("tip", "tip"),
                            c2_joints=p["c2_joints"], kinds=(kind,))
    else:
        paths = ensure_fmus(fmu_dir, n_links=len(p["l"]), c2_joints=p["c2_joints"],
                            kinds=(kind,))
    return FmuComponent(name, paths[kind], parameters=fmu_parameter_values(kind, p),
                        timing=BLOCKS[kind].timing)


def fmu_component_types(fmu_dir=None) -> dict:
    """Scenario-file component types (as :data:`COMPONENT_TYPES`) that load FMUs."""
    return {t: (lambda name, values, kind=kind: _fmu(kind, name, resolve_values(values), fmu_dir))
            for t, kind in COMPONENT_TYPES.items()}


class _Wiring:
    """The connections and recorded columns of a scenario, as they are laid."""

    def __init__(self, p: Mapping[str, Any]):
        info = robot_info(p)
        self.n, self.m = info.n, info.task_size
        self.axes = task_axes(self.m)
        self.c1, self.c2 = joint_indices(p["c2_joints"], self.n)
        self.T_d = p["T_d"]
        self.connections: list[Connection] = []
        self.local: set[Connection] = set()   # delayed, but within one computer: no link
        self.columns: dict[str, str] = {}
        for prefix in ("q", "qd"):
            for j in range(self.n):
                self.columns[f"{prefix}[{j + 1}]"] = f"plant.{prefix}[{j + 1}]"
        for a in self.axes:
            self.columns[f"e_true.{a}"] = f"e_true.{a}"

    def link(self, src_comp, dst_comp, prefix_src, prefix_dst, joints, delay=0.0) -> None:
        for j in joints:
            self.connections.append(Connection(f"{src_comp}.{prefix_src}[{j + 1}]",
                                               f"{dst_comp}.{prefix_dst}[{j + 1}]", delay))


def _wire_wave(w: _Wiring, make, p, plant, user=None) -> list:
    """The wave loop: each computer its own joints, the two waves over the delayed link. With
    ``user`` (a `JointController`), C#2 is the user's controller and the wave port."""
    if user is not None:
        return _wire_user(w, make, p, plant, user)
    comps = [make["c1"]("c1", p), make["c2"]("c2", p), plant]
    c1, c2 = w.c1, w.c2
    for prefix in ("q", "qd"):
        w.link("plant", "c1", prefix, prefix, c1)
        w.link("plant", "c2", prefix, prefix, c2)
    w.link("c1", "plant", "tau", "tau", c1)
    w.link("c2", "plant", "tau", "tau", c2)
    w.link("c1", "c2", "u_v", "u_2", c2, w.T_d)
    w.link("c2", "c1", "v_2", "v_v", c2, w.T_d)
    for j in range(w.n):
        w.columns[f"tau[{j + 1}]"] = f"{'c2' if j in c2 else 'c1'}.tau[{j + 1}]"
    _wave_columns(w, "c2", {"q2d": "q2d", "v_2": "v_2"})
    return comps


def _wire_user(w: _Wiring, make, p, plant, user) -> list:
    """C#2 replaced by the wave port ``c2_port`` and the user's controller ``c2`` stepped after
    it (`joint_controller`): the controller reads the joint and the port's reference at t_k,
    the port its torque of the previous sample (a declared delay of one step, which the
    scheme has anyway) and accounts for its slope B in the reference velocity."""
    port = {**p, "B": p["B"] if user.roles["qd_ref"] else 0.0}
    comps = [make["c1"]("c1", p), make["wave_port"]("c2_port", port), user.component("c2", p),
             plant]
    c1, c2 = w.c1, w.c2
    for prefix in ("q", "qd"):
        w.link("plant", "c1", prefix, prefix, c1)
    w.link("c1", "plant", "tau", "tau", c1)
    n2 = len(c2)
    for j in c2:
        var = lambda role, j=j: f"c2.{user.variable(role, j + 1, n2)}"   # noqa: E731
        w.connections += [Connection(f"plant.q[{j + 1}]", var("q")),
                          Connection(f"plant.qd[{j + 1}]", var("qd")),
                          Connection(var("tau"), f"plant.tau[{j + 1}]"),
                          Connection(f"c2_port.q_ref[{j + 1}]", var("q_ref"))]
        if user.roles["qd_ref"]:
            w.connections.append(Connection(f"c2_port.qd_ref[{j + 1}]", var("qd_ref")))
        local = Connection(var("tau"), f"c2_port.tau[{j + 1}]", p["dt"])
        w.connections.append(local)
        w.local.add(local)
    w.link("c1", "c2_port", "u_v", "u_2", c2, w.T_d)
    w.link("c2_port", "c1", "v_2", "v_v", c2, w.T_d)
    for j in range(w.n):
        w.columns[f"tau[{j + 1}]"] = (f"c2.{user.variable('tau', j + 1, n2)}" if j in c2
                                      else f"c1.tau[{j + 1}]")
    _wave_columns(w, "c2_port", {"q2d": "q_ref", "v_2": "v_2"})
    return comps


def _wave_columns(w: _Wiring, port: str, names: Mapping[str, str]) -> None:
    """The recorded columns of the wave loop; C#2's side from component ``port``, whose
    outputs ``names`` gives for q2d and v_2."""
    c2 = w.c2
    for prefix, comp, out in (("qv", "c1", "qv"), ("qv_dot", "c1", "qv_dot"),
                              ("q2bar", "c1", "q2bar"), ("q2d", port, names["q2d"]),
                              ("u_v", "c1", "u_v"), ("v_2", port, names["v_2"])):
        for j in c2:
            w.columns[f"{prefix}[{j + 1}]"] = f"{comp}.{out}[{j + 1}]"
    for err in ("e_fig", "e_ctrl"):
        for a in w.axes:
            w.columns[f"{err}.{a}"] = f"c1.{err}.{a}"
    w.columns["E_channel"] = "E_channel"


def _wire_reference(w: _Wiring, make, p, plant) -> list:
    """Law (3): each computer that evaluates it reads its own joints live and the other's
    delayed; a torque for the other computer's joints reaches the plant T_d later."""
    placement = p["placement"] if w.T_d > 0 else "none"
    if placement == "none":
        everything = range(w.n)
        w.link("plant", "c1", "q", "q", everything)
        w.link("plant", "c1", "qd", "qd", everything)
        w.link("c1", "plant", "tau", "tau", everything)
        return [make["reference"]("c1", p), plant]
    # who evaluates (3): (computer, its own joints, the other's joints)
    sides = {"law_on_c1": [("c1", w.c1, w.c2)], "law_on_c2": [("c2", w.c2, w.c1)],
             "cross": [("c1", w.c1, w.c2), ("c2", w.c2, w.c1)]}[placement]
    for name, own, other in sides:
        for prefix in ("q", "qd"):
            w.link("plant", name, prefix, prefix, own)
            w.link("plant", name, prefix, prefix, other, w.T_d)
        w.link(name, "plant", "tau", "tau", own)
        if placement != "cross":
            w.link(name, "plant", "tau", "tau", other, w.T_d)
    return [make["reference"](name, _local_damping_of(p, own)) for name, own, _ in sides] + [plant]


def _local_damping_of(p, own) -> Mapping[str, Any]:
    """``p`` with the local joint damping ``D_q`` (a spatial robot's) kept on the ``own``
    joints only: each computer damps the joints it measures live (SPEC section 11), never a
    joint it sees delayed."""
    if p.get("D_q") is None:
        return p
    return {**p, "D_q": tuple(x if j in own else 0.0 for j, x in enumerate(p["D_q"]))}


def _observers(p, columns, watch, wiring) -> list:
    positions = [a for a in wiring.axes if a in ("x", "y", "z")]
    return [Recorder(columns, every=p["record_every"]),
            # the tip error stays bounded while an arm spins: watch the joint rates too, so a
            # violent divergence ends as unstable before the state becomes NaN
            DivergenceStop({**{f"e_true.{a}": p["diverge_limit"] for a in positions},
                            **{f"plant.qd[{j + 1}]": p["diverge_rate"]
                               for j in range(wiring.n)}},
                           check_finite=watch)]


def build(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
          backend: str = "fmu", fmu_dir=None, joint_controller=None) -> Built:
    """Build the system of a scenario with the given parameter overrides.

    ``backend`` "fmu" loads the FMUs from ``fmu_dir`` (default: the structure's folder under
    ``build/``, built when missing or stale); "inprocess" uses the same blocks directly.
    ``joint_controller`` (a `joint_controller.JointController`, wave designs only) puts the
    user's controller FMU and the wave port in place of C#2.
    """
    if isinstance(scenario, str):
        scenario = find_scenario(scenario)
    if backend not in BACKENDS:
        raise ConfigurationError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if scenario.kind not in ("wave", "reference"):  # pragma: no cover - guarded by SCENARIOS
        raise ConfigurationError(f"scenario {scenario.name!r} has unknown kind {scenario.kind!r}")
    p = resolve_parameters(scenario, overrides)
    if backend == "fmu":
        # an FMU's structure is fixed when it is built (the network FMU is wide enough)
        make = {kind: (lambda name, p, *structure, kind=kind: _fmu(kind, name, p, fmu_dir))
                for kind in BLOCKS}
    else:
        make = {kind: _component(kind) for kind in BLOCKS}
    wave = scenario.kind == "wave"
    # what the wiring and the derived signals need to know, from the same blocks
    facts = BLOCKS["c1"](p) if wave else BLOCKS["reference"](p)
    plant = make["plant"]("plant", plant_parameters(p))
    wiring = _Wiring(p)
    watch = [f"plant.{v}" for v in plant.outputs]
    if joint_controller is not None and not wave:
        raise ConfigurationError(f"scenario {scenario.name!r}: a joint controller takes C#2's "
                                 f"place in the wave designs; this scenario runs law (3)")
    comps = (_wire_wave(wiring, make, p, plant, joint_controller) if wave
             else _wire_reference(wiring, make, p, plant))
    derived = [_e_true(facts.r_d, wiring.m), *wire_environment(wiring, make, p, comps),
               *wire_network(wiring, make, p, comps, scenario.kind)]
    if wave:
        derived.append(_energy(p["dt"], facts.start.E0,
                               "c2" if joint_controller is None else "c2_port"))
        c1 = next(c for c in comps if c.name == "c1")
        watch += [f"c1.{v}" for v in c1.outputs]
    system = System(comps, wiring.connections, step=p["dt"], stop=p["stop"], start=0.0,
                    order=[c.name for c in comps], algorithm=p["algorithm"],
                    parameters={"scenario": scenario.name, **p})
    observers = _observers(p, wiring.columns, watch, wiring)
    energy = None
    if wave:
        # a passive channel never goes below zero: stop there, unless a network is on the
        # link, whose energy may (that is what it is run for): then report, and run on
        energy = ChannelEnergyMonitor("E_channel", floor=None if network_requested(p) else -1e-9)
        observers.append(energy)
    return Built(scenario, p, system, derived, observers, facts.r_d, energy, facts)


def run_scenario(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
                 backend: str = "inprocess", fmu_dir=None) -> Result:
    """Build and run a scenario; the result keeps what was computed even if the run failed."""
    built = build(scenario, overrides, backend, fmu_dir)
    return built.execution().run()

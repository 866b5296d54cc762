"""A joint controller of the user's own in place of C#2: an FMU (from any tool) on the C#2 side of
the wave channel, through the wave port (`fmus.blocks.WavePortBlock`, `controllers.wave_port`).

In a scenario file with a base scenario of the wave designs::

    [scenario]
    base = "wave-no-virtual-inertia"
    [scenario.joint_controller]
    fmu = "pd_controller.fmu"         # relative to the scenario file
    timing = "sampled"                # its outputs after a step (default: sampled)
    [scenario.joint_controller.parameters]
    mode = 1                          # its own parameters, by name
    [scenario.joint_controller.roles] # which of its variables is what (these are the defaults)
    q = "q"                           # measured joint position (input)
    qd = "qd"                         # measured joint velocity (input)
    q_ref = "q_ref"                   # reference position (input, from the wave port)
    qd_ref = "qd_ref"                 # reference velocity (input, from the wave port)
    tau = "tau"                       # joint torque (output, to the joint and the port)
    K = "K"                           # its stiffness parameter: given the scenario's K
    B = "B"                           # its damping parameter: given the scenario's B

A role's variable name may hold ``{j}``, the number of the C#2 joint (for a controller of
several joints: ``q = "q[{j}]"``); without it the controller serves one joint. ``K`` and ``B``
name parameters that take the scenario's ``K`` and ``B`` (the consistent start of the wave
port assumes a PD of stiffness K); give ``K = ""`` when the controller has none (then make
its stiffness equal the scenario's K yourself).

The system is the base scenario's with C#2 replaced by the wave port (``c2_port``) and the
controller (component ``c2``), stepped after it at each sample: the port turns the received
wave and the controller's previous torque into this sample's reference (``q_ref``,
``qd_ref``) and the returned wave; the controller computes its torque from the joint at t_k
and that reference. The port accounts for the controller's damping ``B`` on the reference
velocity (its torque's slope in ``qd_ref``): with a PD it is C#2 with the joint seen one sample
(0.1 ms) late in eq. (10). The channel, its energy (``E_channel``, from ``c2_port.P_port``),
networks and the passivity controller, the verdicts and the studies are those of the base.
A controller without a reference velocity: ``qd_ref = ""`` (the port then takes its torque as it
is, B = 0; for the paper's gains such a design oscillates, see docs/guide/own-fmus.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ...errors import ConfigurationError, closest_hint

__all__ = ["JointController", "ROLES", "refuse_joint_controller"]

#: The roles and their default variable names.
ROLES = {"q": "q", "qd": "qd", "q_ref": "q_ref", "qd_ref": "qd_ref", "tau": "tau", "K": "K",
         "B": "B"}
_KEYS = ("fmu", "timing", "parameters", "start", "roles")


@dataclass(frozen=True)
class JointController:
    """A user's joint controller FMU and how it plays C#2's part (see the module docstring)."""

    path: Path
    parameters: dict = field(default_factory=dict)
    start: dict = field(default_factory=dict)
    timing: str = "sampled"
    roles: dict = field(default_factory=lambda: dict(ROLES))

    @classmethod
    def from_table(cls, table: Mapping[str, Any], base: Path, where: str) -> "JointController":
        """From a scenario file's ``[scenario.joint_controller]`` (``base``: the file's folder;
        ``where``: the file, for messages). ConfigurationError naming the key at fault."""
        if not isinstance(table, Mapping):
            raise ConfigurationError(f"{where}: [scenario.joint_controller] must be a table")
        for key in table:
            if key not in _KEYS:
                raise ConfigurationError(f"{where}: scenario.joint_controller.{key}: unknown key"
                                         + closest_hint(key, _KEYS))
        if "fmu" not in table:
            raise ConfigurationError(f"{where}: scenario.joint_controller.fmu: missing (the "
                                     f"controller's FMU file)")
        path = Path(str(table["fmu"]))
        path = path if path.is_absolute() else base / path
        if not path.is_file():
            raise ConfigurationError(f"{where}: scenario.joint_controller.fmu: the FMU file "
                                     f"{str(path)!r} does not exist")
        roles = dict(ROLES)
        for role, name in dict(table.get("roles", {})).items():
            if role not in ROLES:
                raise ConfigurationError(f"{where}: scenario.joint_controller.roles.{role}: "
                                         f"no such role" + closest_hint(role, list(ROLES)))
            roles[role] = str(name)
        timing = str(table.get("timing", "sampled"))
        return cls(path, dict(table.get("parameters", {})), dict(table.get("start", {})),
                   timing, roles)

    @classmethod
    def of_file(cls, path, loaded) -> "JointController | None":
        """The ``[scenario.joint_controller]`` of a loaded scenario file (None without one)."""
        table = loaded.scenario.get("joint_controller")
        return None if table is None else cls.from_table(table, Path(path).parent, str(path))

    def variable(self, role: str, joint: int, n_joints: int) -> str:
        """The controller's variable of ``role`` for C#2 joint ``joint`` (1-based)."""
        name = self.roles[role]
        if "{j}" in name:
            return name.replace("{j}", str(joint))
        if n_joints > 1:
            raise ConfigurationError(
                f"joint controller {self.path.name}: role {role!r} = {name!r} names one "
                f"variable, but C#2 has {n_joints} joints: write it with {{j}} (e.g. "
                f"\"{name}[{{j}}]\")")
        return name

    def component(self, name: str, p: Mapping[str, Any]):
        """The controller as component ``name``, its K and B roles given the scenario's."""
        from ...fmu import FmuComponent
        values = dict(self.parameters)
        for role in ("K", "B"):
            own = self.roles[role]
            if not own:
                continue
            if own in values and values[own] != p[role]:
                raise ConfigurationError(
                    f"joint controller {self.path.name}: parameter {own!r} = {values[own]!r} "
                    f"is its {role} and takes the scenario's {role} = {p[role]!r} (the wave "
                    f"port's start assumes it): set the scenario's (--set {role}=...), not the "
                    f"controller's")
            values[own] = float(p[role])
        return FmuComponent(name, self.path, parameters=values, start=self.start,
                            timing=self.timing)


def refuse_joint_controller(path, scenario_table: Mapping[str, Any], what: str) -> None:
    """ConfigurationError when a scenario file puts a joint controller of its own in C#2's
    place for a command that does not take one yet (``what``: e.g. "critical-delay"), rather
    than running the base scenario without it."""
    if "joint_controller" in scenario_table:
        raise ConfigurationError(
            f"{path}: {what} does not take [scenario.joint_controller] yet (it would study the "
            f"base scenario without your controller); run and stability do")

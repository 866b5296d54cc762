"""In-process components: the core objects of `plant` and `controllers` behind the
component interface, so the master runs them exactly as it runs FMUs.

Variable names follow the physical joint numbers (1 = base): ``q[1]``, ``tau[2]``; the wave
variables and virtual coordinates carry the number of the C#2 joint they belong to
(``u_v[1]``, ``qv[1]``). Task-space signals are ``x``, ``y``, ``phi`` or ``e_fig.x`` etc.
Each component rebuilds its core object in ``setup``, so a system can be run repeatedly
with identical results.
"""

from __future__ import annotations

from typing import Callable, Sequence

from controllers import (ComplianceController, ReferenceController, WaveJointController)
from plant import PlanarArm

from .component import CONTINUOUS, SAMPLED, Component
from .errors import ConfigurationError

__all__ = ["PlantComponent", "ComplianceComponent", "WaveJointComponent", "ReferenceComponent",
           "TASK", "joint_names"]

TASK = ("x", "y", "phi")


def joint_names(prefix: str, joints: Sequence[int]) -> list[str]:
    """``prefix[j+1]`` for 0-based joint indices ``joints``."""
    return [f"{prefix}[{j + 1}]" for j in joints]


def _check_sample_step(name: str, h: float, dt: float) -> None:
    if abs(h - dt) > 1e-12 * dt:
        raise ConfigurationError(
            f"component {name!r} is a controller sampled every dt = {dt:g} s; the communication "
            f"step must equal it, got {h:g} s")


class PlantComponent(Component):
    """The robot arm: inputs ``tau[i]``, outputs ``q[i]``, ``qd[i]`` and the tip pose.

    Continuous: its outputs after step k are the state at t_{k+1}. Each step is ``substeps``
    RK4 steps with the torque held (zero-order hold).
    """

    def __init__(self, name: str, arm: PlanarArm, q0: Sequence[float],
                 qd0: Sequence[float] | None = None, substeps: int = 1):
        n = arm.n
        arm.check_vector("q0", q0)
        qd0 = [0.0] * n if qd0 is None else list(qd0)
        arm.check_vector("qd0", qd0)
        rng = range(n)
        super().__init__(name, inputs=joint_names("tau", rng),
                         outputs=joint_names("q", rng) + joint_names("qd", rng) + list(TASK),
                         timing=CONTINUOUS, input_start={f"tau[{j + 1}]": 0.0 for j in rng})
        self.arm = arm
        self.q0, self.qd0 = [float(x) for x in q0], [float(x) for x in qd0]
        self.substeps = int(substeps)
        self.q, self.qd = list(self.q0), list(self.qd0)
        self.tau = [0.0] * n

    def setup(self, start_time: float, step: float) -> None:
        self.q, self.qd = list(self.q0), list(self.qd0)
        self.tau = [0.0] * self.arm.n

    def set_inputs(self, values: list[float]) -> None:
        self.tau = list(values)

    def do_step(self, t: float, h: float) -> None:
        dt = h / self.substeps
        q, qd, tau, step = self.q, self.qd, self.tau, self.arm.rk4_step
        for _ in range(self.substeps):
            q, qd = step(q, qd, tau, dt)
        self.q, self.qd = q, qd

    def get_outputs(self) -> list[float]:
        return self.q + self.qd + self.arm.forward_kinematics(self.q)

    def get_state(self):
        return (tuple(self.q), tuple(self.qd), tuple(self.tau))

    def set_state(self, state) -> None:
        q, qd, tau = state
        self.q, self.qd, self.tau = list(q), list(qd), list(tau)

    def terminate(self) -> None:
        pass


class _Sampled(Component):
    """Shared shell of the sampled controllers: build in setup, one sample per step."""

    def __init__(self, name: str, make: Callable[[], object], dt: float, inputs, outputs,
                 input_start=None):
        super().__init__(name, inputs=inputs, outputs=outputs, timing=SAMPLED,
                         input_start=input_start)
        self._make = make
        self.dt = float(dt)
        self.core = make()
        self._u = [0.0] * len(self.inputs)

    def setup(self, start_time: float, step: float) -> None:
        _check_sample_step(self.name, step, self.dt)
        self.core = self._make()

    def set_inputs(self, values: list[float]) -> None:
        self._u = list(values)

    def get_state(self):
        return self.core.get_state()

    def set_state(self, state) -> None:
        self.core.set_state(state)

    def terminate(self) -> None:
        pass


class ComplianceComponent(_Sampled):
    """C#1 (Section V or VI): inputs ``q[j], qd[j]`` of its joints and ``v_v[i]``; outputs
    ``tau[j]``, ``u_v[i]`` and the diagnostics ``qv[i], qv_dot[i], q2bar[i], tau_v2[i]``,
    ``e_fig.*``, ``e_ctrl.*`` and ``P_port`` (power into the channel, ``tau_v2 . qv_dot``)."""

    def __init__(self, name: str, make: Callable[[], ComplianceController]):
        core = make()
        c1, c2 = core.c1, core.c2
        self.n1, self.n2 = len(c1), len(c2)
        super().__init__(
            name, make, core.dt,
            inputs=joint_names("q", c1) + joint_names("qd", c1) + joint_names("v_v", c2),
            outputs=(joint_names("tau", c1) + joint_names("u_v", c2) + joint_names("qv", c2)
                     + joint_names("qv_dot", c2) + joint_names("q2bar", c2)
                     + joint_names("tau_v2", c2) + [f"e_fig.{a}" for a in TASK]
                     + [f"e_ctrl.{a}" for a in TASK] + ["P_port"]))

    def do_step(self, t: float, h: float) -> None:
        u, n1 = self._u, self.n1
        self.core.step(u[:n1], u[n1:2 * n1], u[2 * n1:])

    def get_outputs(self) -> list[float]:
        c = self.core
        return (c.tau + c.u + c.qv_used + c.qv_dot_used + c.q2bar + c.tau_v2 + c.e_fig + c.e_ctrl
                + [c.power])


class WaveJointComponent(_Sampled):
    """C#2: inputs ``q[i], qd[i], u_2[i]`` of its joints; outputs ``tau[i]``, ``v_2[i]``,
    ``q2d[i]``, ``q2d_dot[i]`` and ``P_port`` (power out of the channel, ``tau_2 . q2d_dot``)."""

    def __init__(self, name: str, make: Callable[[], WaveJointController], joints: Sequence[int]):
        core = make()
        self.n2 = len(joints)
        super().__init__(
            name, make, core.dt,
            inputs=joint_names("q", joints) + joint_names("qd", joints) + joint_names("u_2", joints),
            outputs=(joint_names("tau", joints) + joint_names("v_2", joints)
                     + joint_names("q2d", joints) + joint_names("q2d_dot", joints) + ["P_port"]))

    def do_step(self, t: float, h: float) -> None:
        u, n = self._u, self.n2
        self.core.step(u[:n], u[n:2 * n], u[2 * n:])

    def get_outputs(self) -> list[float]:
        c = self.core
        return c.tau + c.v + c.q2d_used + c.q2d_dot + [c.power]


class ReferenceComponent(_Sampled):
    """Law (3) on one computer: inputs ``q[i], qd[i]`` of every joint, outputs ``tau[i]``.

    Which inputs arrive delayed, and which outputs are applied where, is the wiring's business
    (see `cosim.scenarios`).
    """

    def __init__(self, name: str, make: Callable[[], ReferenceController], dt: float):
        core = make()
        n = core.model.n
        super().__init__(name, make, dt, inputs=joint_names("q", range(n)) + joint_names("qd", range(n)),
                         outputs=joint_names("tau", range(n)))
        self.n = n

    def do_step(self, t: float, h: float) -> None:
        u, n = self._u, self.n
        self.core.step(u[:n], u[n:])

    def get_outputs(self) -> list[float]:
        return list(self.core.tau)

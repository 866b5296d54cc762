"""Passive environments the tip of the arm touches (SPEC section 8): a wall and a hand.

An environment maps the tip pose ``r = (x, y, phi)`` and twist ``rdot`` (world frame) to the
wrench ``F_ext = (F_x, F_y, M_z)`` it exerts on the tip. The plant adds ``J(q)^T F_ext`` to its
joint torques (`plant.tip_wrench`), either evaluating the environment at every RK4 stage (the
exact coupling) or holding a wrench computed elsewhere over each step.

* :class:`Wall`: a line through ``p_w`` with unit normal ``n`` into free space. Penetration
  ``d = -n.(p - p_w)``; in contact (``d > 0``) the normal force ``F_n = max(0, k_w d + c_w
  d_dot)`` (it never pulls) and the viscous tangential friction ``F_t = -c_t v_t``.
* :class:`Hand`: a spring-damper to an anchor pose, ``F = -k_h (r - r_h) - c_h rdot`` per axis.
* :class:`Environment`: the sum of any number of them.

Plain Python floats, standard library only: this module travels inside every FMU.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from ..parameters import Parameter, ParameterError, ParameterSet

__all__ = ["ENVIRONMENT_PARAMETERS", "PHYSICAL", "COUPLINGS", "Wall", "Hand", "Environment",
           "unit_length",
           "environment_from", "without_environment", "PortEnergy"]

#: Where the environment is evaluated (SPEC section 8): inside the plant at every RK4 stage, or
#: as a component of its own whose wrench the plant holds over the step.
COUPLINGS = ("plant", "component")

ENVIRONMENT_PARAMETERS = ParameterSet("environment", [
    Parameter("k_w", "N/m", "wall stiffness along its normal (0 and c_w = c_t = 0: no wall)",
              0.0, low=0.0, high=1e9),
    Parameter("c_w", "Ns/m", "wall damping along its normal", 0.0, low=0.0, high=1e7),
    Parameter("c_t", "Ns/m", "viscous friction along the wall (tangential), in contact only",
              0.0, low=0.0, high=1e7),
    # wall_point, wall_normal of a spatial robot: x, y, z (a plane)
    Parameter("wall_point", "m", "a point of the wall line (world frame x, y)", (0.0, 0.0),
              low=-100.0, high=100.0, kind="vector"),
    Parameter("wall_normal", "1", "normal of the wall pointing into free space (x, y; "
              "normalized)", (-1.0, 0.0), low=-1e3, high=1e3, kind="vector"),
    Parameter("k_h", "N/m, N/m, Nm/rad", "hand: stiffness to the anchor pose per axis "
              "(all 0 with c_h: no hand)", (0.0, 0.0, 0.0), low=0.0, high=1e9, kind="vector",
              size=3),
    Parameter("c_h", "Ns/m, Ns/m, Nms/rad", "hand: damping of the tip twist per axis",
              (0.0, 0.0, 0.0), low=0.0, high=1e7, kind="vector", size=3),
    Parameter("r_h", "m, m, rad", "hand: anchor pose (world frame x, y, phi)",
              (0.0, 0.0, 0.0), low=-100.0, high=100.0, kind="vector", size=3),
    Parameter("coupling", "", "where the environment is evaluated: 'plant' (inside the plant "
              "at every RK4 stage, exact) or 'component' (its own component or FMU; the plant "
              "holds its wrench over each step)", "plant", kind="choice", choices=COUPLINGS),
])

#: The parameters that describe the environment itself (the plant and the environment block).
PHYSICAL = ("k_w", "c_w", "c_t", "wall_point", "wall_normal", "k_h", "c_h", "r_h")


def unit_length(normal: Sequence[float]) -> float:
    """The length of a wall normal; :class:`ParameterError` naming ``wall_normal`` when it is
    (nearly) zero."""
    norm = math.hypot(*normal)
    if not norm > 1e-12:
        raise ParameterError(
            f"environment parameter 'wall_normal' = ({', '.join(f'{x:g}' for x in normal)}): "
            f"expected a nonzero vector (the direction into free space)", parameter="wall_normal",
            value=tuple(normal), owner="environment")
    return norm


class Wall:
    """A unilateral wall: see the module docstring. In the plane (a line; the planar arm's
    wrench ``(F_x, F_y, 0)``) or in space (a plane; the wrench ``(F, 0, 0, 0)``: a force at the
    tip frame's origin, no moment).

    Parameters
    ----------
    point : sequence of 2 or 3 floats
        A point of the wall [m].
    normal : sequence of as many floats
        Its normal into free space; normalized here (a zero vector is refused).
    k_w, c_w, c_t : float
        Normal stiffness [N/m], normal damping [Ns/m], tangential viscous friction [Ns/m].
    """

    __slots__ = ("p", "n", "k", "c", "ct", "dim", "_pad")

    def __init__(self, point: Sequence[float], normal: Sequence[float], k_w: float,
                 c_w: float = 0.0, c_t: float = 0.0):
        norm = unit_length(normal)
        self.dim = len(point)
        if len(normal) != self.dim or self.dim not in (2, 3):
            raise ParameterError(
                f"environment parameters 'wall_point' and 'wall_normal' have {len(point)} and "
                f"{len(normal)} values: expected 2 each (the planar arm) or 3 each (a spatial "
                f"robot)", parameter="wall_normal", value=tuple(normal), owner="environment")
        self.p = [float(x) for x in point]
        self.n = [x / norm for x in normal]
        self.k, self.c, self.ct = float(k_w), float(c_w), float(c_t)
        self._pad = [0.0] * (1 if self.dim == 2 else 3)     # the moment: none

    def penetration(self, pose: Sequence[float]) -> float:
        """``d = -n.(p - p_w)``: positive inside the wall [m]."""
        n, p = self.n, self.p
        s = n[0] * (pose[0] - p[0])
        for i in range(1, self.dim):
            s += n[i] * (pose[i] - p[i])
        return -s

    def wrench(self, pose: Sequence[float], twist: Sequence[float]) -> list[float]:
        """The wrench ``F_n n + F_t`` on the tip (no moment)."""
        d = self.penetration(pose)
        if not d > 0.0:
            return [0.0] * (self.dim + len(self._pad))
        n, dim = self.n, self.dim
        vn = n[0] * twist[0]
        for i in range(1, dim):
            vn += n[i] * twist[i]
        fn = self.k * d - self.c * vn          # d_dot = -n.v
        if fn < 0.0:
            fn = 0.0                           # a wall never pulls
        ct = self.ct
        return [fn * n[i] - ct * (twist[i] - vn * n[i]) for i in range(dim)] + self._pad

    def potential(self, pose: Sequence[float]) -> float:
        """Elastic energy ``k_w d^2 / 2`` stored in the wall (zero out of contact) [J]."""
        d = self.penetration(pose)
        return 0.5 * self.k * d * d if d > 0.0 else 0.0


class Hand:
    """A spring-damper from the tip to an anchor pose, per axis: ``-k_h (r - r_h) - c_h rdot``."""

    __slots__ = ("k", "c", "r")

    def __init__(self, k_h: Sequence[float], c_h: Sequence[float], r_h: Sequence[float]):
        self.k, self.c, self.r = [float(v) for v in k_h], [float(v) for v in c_h], list(r_h)

    def wrench(self, pose: Sequence[float], twist: Sequence[float]) -> list[float]:
        k, c, r = self.k, self.c, self.r
        return [-k[i] * (pose[i] - r[i]) - c[i] * twist[i] for i in range(3)]

    def potential(self, pose: Sequence[float]) -> float:
        """Energy ``sum k_h (r - r_h)^2 / 2`` stored in the spring [J]."""
        return 0.5 * sum(k * (p - r) ** 2 for k, p, r in zip(self.k, pose, self.r))


class Environment:
    """The sum of environment elements (walls, hands): one wrench on the tip, of ``size``
    entries (3: the planar ``(F_x, F_y, M_z)``; 6: force and moment in space)."""

    __slots__ = ("elements", "size")

    def __init__(self, elements: Sequence[Wall | Hand], size: int = 3):
        self.elements = tuple(elements)
        self.size = int(size)

    def wrench(self, pose: Sequence[float], twist: Sequence[float]) -> list[float]:
        """``F_ext`` on the tip at ``pose``, ``twist`` (world frame)."""
        out = [0.0] * self.size
        for e in self.elements:
            w = e.wrench(pose, twist)
            for i in range(self.size):
                out[i] += w[i]
        return out

    def potential(self, pose: Sequence[float]) -> float:
        """Energy stored in the elastic elements at ``pose`` [J]."""
        return sum(e.potential(pose) for e in self.elements)


def environment_from(p: Mapping) -> Environment | None:
    """The environment the parameters ``p`` describe (names of :data:`PHYSICAL`, validated:
    errors name the parameter, its value and the range), or None when it exerts nothing."""
    spatial = bool(p.get("robot", ""))
    p = {name: ENVIRONMENT_PARAMETERS[name].validate(p[name], "environment")
         for name in PHYSICAL}
    unit_length(p["wall_normal"])          # refused even while no wall acts
    elements: list[Wall | Hand] = []
    if p["k_w"] or p["c_w"] or p["c_t"]:
        elements.append(Wall(p["wall_point"], p["wall_normal"], p["k_w"], p["c_w"], p["c_t"]))
    if any(p["k_h"]) or any(p["c_h"]):
        if spatial:
            raise ParameterError(
                f"environment parameters 'k_h' = {p['k_h']}, 'c_h' = {p['c_h']}: the hand holds "
                f"the planar arm's tip only; a spatial robot's environment is a wall",
                parameter="k_h", value=p["k_h"], owner="environment")
        elements.append(Hand(p["k_h"], p["c_h"], p["r_h"]))
    return Environment(elements, 6 if spatial else 3) if elements else None


def without_environment(p: Mapping) -> dict:
    """``p`` with an environment that exerts nothing (what the plant gets when the environment
    is a component of its own)."""
    out = dict(p)
    out.update(k_w=0.0, c_w=0.0, c_t=0.0, k_h=(0.0, 0.0, 0.0), c_h=(0.0, 0.0, 0.0))
    return out


class PortEnergy:
    """The work the environment did on the robot, ``E_env = sum dt F_ext . rdot``, per sample.

    Over the step from sample k-1 to k the tip moves by ``r_k - r_{k-1}``. A wrench held over
    the step (``held=True``: the environment as a component) did exactly
    ``F_{k-1} . (r_k - r_{k-1})``; a wrench evaluated with the state (inside the plant) is
    taken at the step's mean, ``(F_{k-1} + F_k)/2``, which is exact for a spring while the
    contact lasts. Positive: energy into the robot. A passive environment that starts at rest
    and unloaded keeps ``E_env + its stored energy <= 0``; the held coupling breaks this by
    about ``k_w h / 2`` of negative damping.
    """

    __slots__ = ("held", "E", "_F", "_r")

    def __init__(self, held: bool):
        self.held = bool(held)
        self.reset()

    def reset(self) -> None:
        self.E = 0.0
        self._F: tuple | None = None
        self._r: tuple | None = None

    def update(self, F: Sequence[float], r: Sequence[float]) -> float:
        """Take sample k (the wrench and the tip pose at t_k); return ``E_env`` after it."""
        if self._F is not None:
            Fp, rp = self._F, self._r
            w = Fp if self.held else [(a + b) * 0.5 for a, b in zip(Fp, F)]
            self.E += sum(wi * (ri - rpi) for wi, ri, rpi in zip(w, r, rp))
        self._F, self._r = tuple(F), tuple(r)
        return self.E

    def get_state(self) -> tuple:
        return (self.E, self._F, self._r)

    def set_state(self, state) -> None:
        self.E, self._F, self._r = state

"""Static equilibria of the controlled arm in contact with a passive environment (SPEC 8).

At rest every velocity is zero, so dampers, friction and the wave channel's dynamics drop out:

* law (3) (any placement: a delay changes nothing at rest): ``tau = g(q) + J^T K_d (r_d - f)``
  and the plant's ``g(q) = tau + J^T F_ext`` give ``K_d (r_d - r) + F_ext(r) = 0`` in task
  space (J of full row rank), whatever the robot: :func:`compliance_rest_pose`;
* the wave-variable designs (Sections V and VI alike): C#1's torques at rest are
  ``gbar + Jbar^T K_d (r_d - f(q1, q_v))`` with ``gbar = g(q1, q2bar(q1, q_v))``, the wave
  channel and C#2 pass ``tau_v2`` on to C#2's joints, and the channel with C#2's PD is the
  series spring of (21): ``q_v - q2 = K_c^-1 tau_v2``. With the plant's ``g(q) = tau + J(q)^T
  F_ext(f(q))`` these are n + n2 equations in ``q`` and ``q_v``: :func:`wave_rest_state`.

Newton's method with difference Jacobians (the equations are smooth while the contact lasts),
plain Python floats.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from ..parameters import per_joint
from ..plant import PlanarArm

from .compliance import solve_small
from .qbar import QuasiStaticEstimate

__all__ = ["spatial_wall_force", "compliance_rest_pose", "WaveRest", "wave_rest_state", "newton", "EquilibriumError"]

Wrench = Callable[[Sequence[float], Sequence[float]], Sequence[float]]
_AT_REST = (0.0, 0.0, 0.0)


class EquilibriumError(ArithmeticError):
    """Newton's method found no rest state (the message says the residual)."""


def newton(residual: Callable[[list[float]], list[float]], x0: Sequence[float], *,
           tol: float = 1e-13, max_iter: int = 50, eps: float = 1e-7) -> list[float]:
    """A zero of ``residual`` near ``x0`` (central-difference Jacobian, step ``eps``)."""
    x = [float(v) for v in x0]
    r = residual(x)
    for _ in range(max_iter):
        if max(abs(v) for v in r) <= tol:
            return x
        cols = []
        for j in range(len(x)):
            xp, xm = list(x), list(x)
            xp[j] += eps
            xm[j] -= eps
            rp, rm = residual(xp), residual(xm)
            cols.append([(a - b) / (2 * eps) for a, b in zip(rp, rm)])
        J = [[cols[j][i] for j in range(len(x))] for i in range(len(r))]
        dx = solve_small(J, [-v for v in r])
        x = [a + b for a, b in zip(x, dx)]
        r = residual(x)
    if max(abs(v) for v in r) <= 1e3 * tol:
        return x
    raise EquilibriumError(f"no rest state: residual {max(abs(v) for v in r):.3g} after "
                           f"{max_iter} Newton iterations from {list(x0)}")


def compliance_rest_pose(Kd: Sequence[float], r_d: Sequence[float], env: Wrench) -> list[float]:
    """The tip pose ``r`` where law (3) rests against ``env``: ``K_d (r_d - r) + F_ext(r) = 0``
    (gravity compensated, no velocity)."""
    def residual(r):
        F = env(r, _AT_REST)
        return [Kd[i] * (r_d[i] - r[i]) + F[i] for i in range(3)]
    return newton(residual, r_d)


@dataclass(frozen=True)
class WaveRest:
    """The rest state of the wave-variable loop in contact.

    Attributes
    ----------
    q : tuple of float
        Joint angles of the plant.
    qv : tuple of float
        C#1's virtual coordinates (C#2's joints).
    tau_v2 : tuple of float
        The torque the channel carries to C#2's joints.
    pose : tuple of float
        The tip pose ``f(q)``.
    wrench : tuple of float
        ``F_ext`` there.
    """

    q: tuple[float, ...]
    qv: tuple[float, ...]
    tau_v2: tuple[float, ...]
    pose: tuple[float, ...]
    wrench: tuple[float, ...]


def wave_rest_state(plant: PlanarArm, model: PlanarArm, c1: Sequence[int], c2: Sequence[int], *,
                    Kc, Kd: Sequence[float], r_d: Sequence[float], env: Wrench,
                    q_guess: Sequence[float]) -> WaveRest:
    """The rest state of Sections V and VI against ``env`` (module docstring), from the joint
    angles ``q_guess``; ``model`` is C#1's model of the robot, ``plant`` the robot."""
    n, n2 = plant.n, len(c2)
    Kc = per_joint(Kc, n2)
    qbar = QuasiStaticEstimate(model, c1, c2, Kc, tol=1e-15, max_iter=1000, q_check=q_guess)

    def torques(z):
        q, qv = z[:n], z[n:]
        q1 = [q[j] for j in c1]
        q2bar, gbar, _ = qbar.solve_with_gravity(q1, qv, [q[j] for j in c2])
        qfull = list(q)
        for i, j in enumerate(c2):
            qfull[j] = qv[i]
        fbar, Jbar = model.kinematics(qfull)
        e = [Kd[a] * (r_d[a] - fbar[a]) for a in range(3)]
        return [gbar[k] + sum(Jbar[a][k] * e[a] for a in range(3)) for k in range(n)]

    def residual(z):
        q, qv = z[:n], z[n:]
        tau = torques(z)
        pose, J = plant.kinematics(q)
        F = env(plant.forward_kinematics(q), _AT_REST)
        g = plant.gravity(q)
        out = [g[k] - sum(J[a][k] * F[a] for a in range(3)) - tau[k] for k in range(n)]
        return out + [qv[i] - q[j] - tau[j] / Kc[i] for i, j in enumerate(c2)]

    g0 = plant.gravity(q_guess)
    z = newton(residual, list(q_guess) + [q_guess[j] + g0[j] / Kc[i] for i, j in enumerate(c2)])
    q, qv = z[:n], z[n:]
    tau = torques(z)
    pose = plant.forward_kinematics(q)
    return WaveRest(tuple(q), tuple(qv), tuple(tau[j] for j in c2), tuple(pose),
                    tuple(env(pose, _AT_REST)))


def spatial_wall_force(model, q: Sequence[float], c2: Sequence[int], Kc, K_t: float,
                       k_w: float, normal: Sequence[float], d0: float) -> float:
    """The normal force of a spatial robot's wave loop at rest against a wall (SPEC sections 8,
    11), linearized at the rest configuration ``q``: three springs in series along the wall's
    unit normal ``n`` (into free space), the wall ``k_w``, C#1's ``K_t`` and the channel, whose
    joint springs ``K_c`` (per C#2 joint) give the tip the compliance ``n^T J_2 K_c^-1 J_2^T n``
    (``J_2``: the position rows of the tip's Jacobian, C#2's columns), and the channel's static
    sag ``s = J_2 K_c^-1 g_2(q)`` moving the tip by ``-s``; ``d0`` is how deep the target lies
    inside the wall::

        F_n = (d0 + n . s) / (1/k_w + 1/K_t + n^T J_2 K_c^-1 J_2^T n)

    Exact for the channel's springs in the small (the Jacobian taken at the rest); with
    ``K_c`` infinite it is law (3)'s ``d0 / (1/k_w + 1/K_t)``."""
    Kc = per_joint(Kc, len(c2))
    _, J = model.kinematics(list(q))
    g = model.gravity(list(q))
    Jn = [sum(normal[a] * J[a][j] for a in range(3)) for j in c2]       # n^T J_2
    compliance = sum(Jn[i] * Jn[i] / Kc[i] for i in range(len(c2)))
    sag = sum(Jn[i] * g[j] / Kc[i] for i, j in enumerate(c2))           # n . s
    return (d0 + sag) / (1.0 / k_w + 1.0 / K_t + compliance)

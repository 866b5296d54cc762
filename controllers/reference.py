"""The reference compliance law (3), undelayed and in the three delay placements of SPEC section 4."""

from __future__ import annotations

from typing import Sequence

from .task import compliance_torques, task_error

from .parameters import CONTROL_PARAMETERS

__all__ = ["reference_law", "ReferenceController", "DelayedReference"]


def reference_law(model, q: Sequence[float], qd: Sequence[float],
                  r_d: Sequence[float], Kd: Sequence[float], Dd: Sequence[float],
                  Dq: Sequence[float] | None = None) -> list[float]:
    """(3): ``tau = g(q) - J^T D_d J qd + J^T K_d (r_d - f(q))`` with diagonal ``K_d, D_d``, in
    the model's task space (the spatial error of `controllers.task.task_error`); ``Dq``: the
    local joint damping ``- D_q qd`` added (SPEC section 11; None: none)."""
    g = model.gravity(q)
    f, J = model.kinematics(q)
    out = compliance_torques(J, qd, task_error(r_d, f), Kd, Dd, g)
    n = model.n
    if Dq is not None:
        out = [out[j] - Dq[j] * qd[j] for j in range(n)]
    return out


class ReferenceController:
    """Law (3) as a sampled controller of the whole arm: inputs ``q, qd``, output ``tau``.

    In a co-simulation, the delay placements are made by wiring: each computer runs one of
    these on its own joints live and the other's through a delayed connection.

    Parameters
    ----------
    model : robot model (`plant.robot`)
        The controller's model of the robot.
    Kd, Dd : sequence of task_size floats
        Stiffness and damping.
    r_d : sequence of float
        Target pose (3, or 12 for a spatial robot).
    tau0 : sequence of float, optional
        Output before the first sample (``g(q0)`` at equilibrium; fills delayed histories).
    Dq : sequence of float, optional
        Local joint damping per joint (SPEC section 11), ``- D_q qd``; None: none.
    """

    def __init__(self, model, Kd: Sequence[float], Dd: Sequence[float],
                 r_d: Sequence[float], tau0: Sequence[float] | None = None,
                 Dq: Sequence[float] | None = None):
        self.model = model
        m = model.task_size
        self.Kd = list(CONTROL_PARAMETERS["Kd"].validate(Kd, "reference law", m))
        self.Dd = list(CONTROL_PARAMETERS["Dd"].validate(Dd, "reference law", m))
        self.r_d = [float(x) for x in r_d]
        model.check_vector("r_d", self.r_d, model.pose_size)
        self.Dq = [float(x) for x in Dq] if Dq is not None and any(Dq) else None
        self.tau = [float(x) for x in tau0] if tau0 is not None else [0.0] * model.n
        model.check_vector("tau0", self.tau)

    def step(self, q: Sequence[float], qd: Sequence[float]) -> list[float]:
        self.tau = reference_law(self.model, q, qd, self.r_d, self.Kd, self.Dd, self.Dq)
        return self.tau

    def get_state(self):
        return tuple(self.tau)

    def set_state(self, state) -> None:
        self.tau = list(state)


class _Ring:
    """Fixed-length history: ``exchange(x)`` returns the value pushed ``N`` calls earlier."""

    __slots__ = ("buf", "i")

    def __init__(self, n: int, fill):
        self.buf = [fill] * n
        self.i = 0

    def exchange(self, x):
        if not self.buf:
            return x
        old = self.buf[self.i]
        self.buf[self.i] = x
        self.i = (self.i + 1) % len(self.buf)
        return old


class DelayedReference:
    """Both computers running law (3) across a link with a delay of ``N`` samples.

    A straight-line, single-object version of the placements of SPEC section 4 (the
    co-simulation builds the same thing from :class:`ReferenceController` components and
    delayed connections). Per sample, with ``q, qd`` measured at ``t_k``, returns the torque
    the plant holds over the sample:

    * ``"none"``: (3) on the whole arm, no delay.
    * ``"law_on_c1"``: C#1 evaluates (3) with its joints live and C#2's ``N`` samples old,
      applies its part, and sends C#2's part, which C#2 applies ``N`` samples later.
    * ``"cross"``: each computer evaluates (3) with its own joints live and the other's
      ``N`` samples old, and applies its own part.
    * ``"law_on_c2"``: mirror image of ``"law_on_c1"``.

    Delayed histories start filled with ``q0``, ``qd0`` and ``tau0`` (SPEC section 5).
    """

    def __init__(self, model, c1: Sequence[int], c2: Sequence[int], placement: str,
                 N: int, Kd, Dd, r_d, q0: Sequence[float], qd0: Sequence[float] | None = None,
                 tau0: Sequence[float] | None = None):
        self.placement = CONTROL_PARAMETERS["placement"].validate(placement, "reference law")
        self.law = ReferenceController(model, Kd, Dd, r_d, tau0)
        self.c1, self.c2 = tuple(c1), tuple(c2)
        self.N = int(N)
        qd0 = [0.0] * model.n if qd0 is None else list(qd0)
        tau0 = list(self.law.tau)
        self._q = _Ring(self.N, (tuple(q0), tuple(qd0)))
        self._tau = _Ring(self.N, tuple(tau0))
        self.tau = tau0

    def _view(self, live, old, own):
        """Joint vector with the ``own`` joints from ``live`` and the others from ``old``."""
        out = list(old)
        for j in own:
            out[j] = live[j]
        return out

    def step(self, q: Sequence[float], qd: Sequence[float]) -> list[float]:
        law, c1, c2 = self.law, self.c1, self.c2
        oq, oqd = self._q.exchange((tuple(q), tuple(qd)))
        p = self.placement
        if p == "none" or self.N == 0:
            tau = law.step(q, qd)
        elif p == "law_on_c1":
            ta = law.step(self._view(q, oq, c1), self._view(qd, oqd, c1))
            sent = self._tau.exchange(tuple(ta))
            tau = self._view(ta, sent, c1)
        elif p == "law_on_c2":
            tb = law.step(self._view(q, oq, c2), self._view(qd, oqd, c2))
            sent = self._tau.exchange(tuple(tb))
            tau = self._view(tb, sent, c2)
        else:  # cross
            ta = law.step(self._view(q, oq, c1), self._view(qd, oqd, c1))
            tb = law.step(self._view(q, oq, c2), self._view(qd, oqd, c2))
            tau = self._view(ta, tb, c1)
        self.tau = tau
        return tau

    def get_state(self):
        """The whole state (histories included), as an immutable tuple."""
        return (tuple(self._q.buf), self._q.i, tuple(self._tau.buf), self._tau.i,
                tuple(self.tau), self.law.get_state())

    def set_state(self, state) -> None:
        qbuf, qi, tbuf, ti, tau, law = state
        self._q.buf, self._q.i = list(qbuf), qi
        self._tau.buf, self._tau.i = list(tbuf), ti
        self.tau = list(tau)
        self.law.set_state(law)

"""Linearization of a co-simulation about a rest state (the map of one macro step).

The state ``x`` of one communication point is every component's state plus the contents of the
master's delay lines; one macro step is a map ``x -> Phi(x)``. About a rest state ``x* = Phi(x*)``
the co-simulation behaves like ``dx' = A dx`` with ``A = dPhi/dx``: it converges if every
eigenvalue of ``A`` lies inside the unit circle. Reported: the spectral radius ``rho``, the
growth rate ``ln(rho)/h`` (1/s) and the dominant mode's frequency ``|arg lambda|/(2 pi h)`` (Hz).

A delay line of ``D`` steps holds ``D`` or so values and only shifts them: its entries are
state, but all but one column of ``A`` per line are known without computing anything (an entry
moves one place older; the oldest falls out). So ``A`` is built sparse: central differences
only for the components' own entries and, per line, the entries the consumer may read during
the step; the shift for the rest. The spectrum is a dense eigenvalue solve up to `DENSE_LIMIT`
entries (ARPACK's largest-magnitude eigenvalues beyond). Cost per linearization: about
``2 (n_components + n_lines)`` macro steps, whatever the delays.

This module is generic: it knows a map through :class:`MacroStepMap` (what to perturb and how
the state is laid out) and nothing of what the components are.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

__all__ = ["Segment", "MacroStepMap", "ExecutionMap", "Linearization", "LinearizationError",
           "jacobian", "rest_state", "carry_rest", "spectrum", "linearize", "unstable_modes", "NEUTRAL_TOL",
           "DENSE_LIMIT"]


class LinearizationError(RuntimeError):
    """The rest state cannot be found, or the map fails, naming what happened."""


@dataclass(frozen=True)
class Segment:
    """A stretch of the state vector.

    Attributes
    ----------
    owner, name : str
        Whose state it is (a component, or a connection for a delay line) and what.
    length : int
    shift : bool
        A delay line in chronological order (oldest first): one step moves every entry one
        place older and appends the newest.
    reads : tuple of int
        For a delay line, the entries that may be read during a step (differenced); the others
        only shift.
    """

    owner: str
    name: str
    length: int
    shift: bool = False
    reads: tuple[int, ...] = ()


class MacroStepMap(Protocol):
    """One macro step of a co-simulation as a map of state vectors."""

    step: float          #: the communication step h, s
    layout: Sequence[Segment]

    def state(self) -> np.ndarray:
        """The current state vector."""

    def advance(self, x: np.ndarray) -> np.ndarray:
        """``Phi(x)``: the state after one macro step from ``x`` (the map is time-invariant)."""


def _perturbed(layout: Sequence[Segment]) -> tuple[list[int], list[tuple[int, int]]]:
    """Entries to perturb (component entries and read line entries), and the pure-shift
    columns as (column, row) pairs (row -1: the entry falls out)."""
    perturb, shifts, start = [], [], 0
    for seg in layout:
        if not seg.shift:
            perturb += range(start, start + seg.length)
        else:
            for i in range(seg.length):
                if i in seg.reads:
                    perturb.append(start + i)
                else:
                    shifts.append((start + i, start + i - 1 if i else -1))
        start += seg.length
    return perturb, shifts


def jacobian(phi: MacroStepMap, x: np.ndarray, eps: float = 1e-6):
    """``A = dPhi/dx`` at ``x`` as a sparse matrix (central differences of relative size
    ``eps`` for the entries that act, the known shift for the others)."""
    from scipy import sparse
    x = np.asarray(x, dtype=float)
    n = len(x)
    perturb, shifts = _perturbed(phi.layout)
    rows, cols, vals = [], [], []
    for j in perturb:
        d = eps * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += d
        xm[j] -= d
        col = (phi.advance(xp) - phi.advance(xm)) / (2 * d)
        nz = np.flatnonzero(col)
        rows += nz.tolist()
        cols += [j] * len(nz)
        vals += col[nz].tolist()
    for j, i in shifts:
        if i >= 0:
            rows.append(i)
            cols.append(j)
            vals.append(1.0)
    return sparse.csr_matrix((vals, (rows, cols)), shape=(n, n))


def rest_state(phi: MacroStepMap, x0: np.ndarray, *, tol: float = 1e-11, max_iter: int = 20,
               eps: float = 1e-6) -> np.ndarray:
    """The fixed point ``x* = Phi(x*)`` nearest ``x0``, by Newton's method (sparse solves).

    Raises
    ------
    LinearizationError
        No convergence within ``max_iter`` iterations (the residual is named).
    """
    from scipy import sparse
    from scipy.sparse.linalg import spsolve
    x = np.asarray(x0, dtype=float).copy()
    n = len(x)
    residual = math.inf
    for _ in range(max_iter):
        r = phi.advance(x) - x
        residual = float(np.max(np.abs(r))) if n else 0.0
        if residual <= tol * max(1.0, float(np.max(np.abs(x))) if n else 1.0):
            return x
        J = jacobian(phi, x, eps) - sparse.identity(n, format="csr")
        x = x - np.atleast_1d(spsolve(J.tocsc(), r))
    raise LinearizationError(f"no rest state: Newton's residual max|Phi(x) - x| = {residual:.3g} "
                             f"after {max_iter} iterations")


def carry_rest(x: np.ndarray, layout: Sequence[Segment],
               to: Sequence[Segment]) -> np.ndarray | None:
    """A rest state ``x`` (laid out as ``layout``) carried to the layout ``to`` of the same
    system with other delay-line lengths: at rest a line holds one constant value, so a line
    of another length is that value repeated. None if the layouts differ otherwise (other
    segments, or a component state whose length changed).
    """
    if len(layout) != len(to):
        return None
    parts, start = [], 0
    for a, b in zip(layout, to):
        if (a.owner, a.name, a.shift) != (b.owner, b.name, b.shift) or \
                (not a.shift and a.length != b.length):
            return None
        seg = np.asarray(x[start:start + a.length], dtype=float)
        start += a.length
        if a.shift and a.length != b.length:
            if not a.length:
                return None                  # an empty line: no value to carry
            seg = np.full(b.length, seg[-1])
        parts.append(seg)
    return np.concatenate(parts) if parts else np.zeros(0)


#: Up to this size the spectrum is a dense solve (about 2 s for 2,000 entries here): ARPACK does
#: not converge on the clustered spectra of long delay lines (hundreds of eigenvalues just
#: inside the unit circle), so it is used only beyond.
DENSE_LIMIT = 3000


def spectrum(A, k: int = 8) -> np.ndarray:
    """The ``k`` eigenvalues of largest magnitude, largest first."""
    n = A.shape[0]
    if n <= DENSE_LIMIT:
        ev = np.linalg.eigvals(A.toarray() if hasattr(A, "toarray") else np.asarray(A))
    else:
        from scipy.sparse.linalg import eigs
        ev = eigs(A.tocsr(), k=min(k, n - 2), which="LM", return_eigenvectors=False,
                  ncv=min(n - 1, max(4 * k, 40)), maxiter=20 * n, tol=1e-10)
    return ev[np.argsort(-np.abs(ev))][:k]


#: An eigenvalue within this distance of the unit circle counts as a neutral mode (per step; a
#: growth rate of at most 1e-7/h = 1e-3 1/s at h = 0.1 ms): a family of rest states, such as
#: the position drift a wave channel leaves free, not a mode that grows or decays.
NEUTRAL_TOL = 1e-7


@dataclass
class Linearization:
    """The linearization of a co-simulation about its rest state.

    Attributes
    ----------
    rho : float
        Spectral radius of ``A`` (neutral modes included).
    rho_modes : float
        The largest eigenvalue magnitude once the neutral modes are set aside: what decides
        the verdict.
    growth_rate : float
        ``ln(rho_modes)/h``, 1/s: the envelope of the dominant mode grows (> 0) or decays (< 0)
        as ``exp(growth_rate t)``.
    frequency : float
        ``|arg lambda|/(2 pi h)`` of that mode, Hz.
    neutral_modes : int
        Eigenvalues within `NEUTRAL_TOL` of the unit circle.
    eigenvalues : ndarray
        The largest ones, largest magnitude first.
    size : int
        Length of the state vector.
    step : float
    rest : ndarray
        The rest state.
    """

    rho: float
    rho_modes: float
    growth_rate: float
    frequency: float
    neutral_modes: int
    eigenvalues: np.ndarray
    size: int
    step: float
    rest: np.ndarray = field(repr=False)

    @property
    def verdict(self) -> str:
        """``"converges"`` (every mode but the neutral ones inside the unit circle) or
        ``"diverges"``."""
        return "converges" if self.rho_modes < 1.0 else "diverges"

    def as_dict(self, eigenvalues: bool = False) -> dict:
        out = {"rho": self.rho, "rho_modes": self.rho_modes, "growth_rate": self.growth_rate,
               "frequency": self.frequency, "neutral_modes": self.neutral_modes,
               "verdict": self.verdict, "state_size": self.size, "step": self.step}
        if eigenvalues:
            out["eigenvalues"] = [[float(z.real), float(z.imag)] for z in self.eigenvalues]
        return out


def linearize(phi: MacroStepMap, x0: np.ndarray | None = None, *, k: int = 24,
              eps: float = 1e-6, tol: float = 1e-11) -> Linearization:
    """Rest state (Newton from ``x0``, default the map's current state), ``A`` and its
    spectrum."""
    x0 = phi.state() if x0 is None else x0
    x = rest_state(phi, x0, tol=tol, eps=eps)
    ev = spectrum(jacobian(phi, x, eps), k)
    neutral = np.abs(np.abs(ev) - 1.0) <= NEUTRAL_TOL
    modes = ev[~neutral]
    lam = complex(modes[0]) if len(modes) else 0j
    h = phi.step
    rho_modes = abs(lam)
    return Linearization(
        rho=float(abs(ev[0])) if len(ev) else 0.0, rho_modes=rho_modes,
        growth_rate=math.log(rho_modes) / h if rho_modes > 0 else -math.inf,
        frequency=abs(cmath.phase(lam)) / (2 * math.pi * h), neutral_modes=int(neutral.sum()),
        eigenvalues=ev[:8], size=len(x), step=h, rest=x)


class ExecutionMap:
    """An execution's macro step as a :class:`MacroStepMap`.

    The execution (not yet run) is prepared and its state saved; ``advance(x)`` restores that
    state, sets the state vector ``x`` (`FixedStepAlgorithm.set_state_vector`) and takes one
    step, so every call starts from the same communication point: the map is the same each
    time. A delay line's first two entries (oldest first) are the ones a consumer may read.
    """

    def __init__(self, execution):
        execution.prepare()
        self.execution = execution
        self._base = execution.save()
        self._finished = None
        self._algorithm = execution.algorithm
        self.step = execution.system.step
        self.layout = [Segment(owner, name, length, shift=name == "delay line",
                               reads=(0, 1) if name == "delay line" else ())
                       for owner, name, length in self._algorithm.state_layout()]

    def state(self) -> np.ndarray:
        return np.array(self._algorithm.state_vector(), dtype=float)

    def finish(self):
        """Finish the execution (terminate its components); the first call returns its
        `Result`, later ones None."""
        if self._finished is None:
            self._finished = self.execution.finish()
            return self._finished
        return None

    def advance(self, x: np.ndarray) -> np.ndarray:
        self.execution.restore(self._base)
        self._algorithm.set_state_vector(x)
        status = self.execution.advance(1)
        if status == "failed":
            raise LinearizationError(f"the macro step failed: {self.finish().message}")
        return np.array(self._algorithm.state_vector(), dtype=float)


def _blocks(A, layout: Sequence[Segment]):
    """``A`` split into the core (every non-line entry) and, per delay line, its read entries
    and its newest entry (the one a step pushes): the pieces of the reduced eigenproblem."""
    A = A.tocsr()
    core, lines, start = [], [], 0
    for seg in layout:
        idx = list(range(start, start + seg.length))
        if seg.shift:
            lines.append((idx, seg.reads))
        else:
            core += idx
        start += seg.length
    return A, core, lines


def unstable_modes(A, layout: Sequence[Segment], *, radius: float = 1.0 + 1e-5,
                   samples: int | None = None) -> int:
    """The number of eigenvalues of ``A`` of magnitude above ``radius``, without forming the
    spectrum: the argument principle on the circle ``|z| = radius`` applied to the eigenproblem
    reduced to the core and one unknown per delay line.

    A delay line of S entries (oldest first) only shifts, so an eigenvector's line entries are
    ``e_i = z^i e_0``, the read entries are ``z^r e_0`` and the push is ``z^S e_0``: the
    eigenvalues are the zeros of ``det M(z)``, ``M`` of size (core + lines), polynomial in z of
    total degree ``n`` (the size of ``A``). With the core's own eigen-decomposition the
    determinant reduces further to the lines' Schur complement, so each point of the circle
    costs a few small products. Zeros inside the circle = winding number of ``det M``; the
    circle is sampled adaptively wherever the phase turns fast (a zero or a core eigenvalue
    near it). The default radius counts modes growing faster than ``ln(1 + 1e-5)/h`` (0.1
    1/s at h = 0.1 ms) as unstable.
    """
    A, core, lines = _blocks(A, layout)
    n = A.shape[0]
    Acc = A[core][:, core].toarray()
    mu, V = np.linalg.eig(Acc)
    Vinv = np.linalg.inv(V)
    m = len(lines)
    # the lines' columns by read offset r: core rows (as seen by the core's eigenbasis) and push
    # rows of the column of read entry r of line k; absent reads stay zero
    push = [idx[-1] for idx, _ in lines]
    size = np.array([len(idx) for idx, _ in lines])
    A_pc = A[push][:, core].toarray()                                  # m x nc
    VtApc = V.T @ A_pc.T                                                 # nc x m
    offsets = sorted({r for idx, rd in lines for r in rd if r < len(idx)})
    c_core = np.zeros((len(offsets), m, len(core)), dtype=complex)     # [r, k, core]
    c_push = np.zeros((len(offsets), m, m))                             # [r, push row i, k]
    for k, (idx, rd) in enumerate(lines):
        for r in rd:
            if r < len(idx):
                i = offsets.index(r)
                c_core[i, k] = A[core, idx[r]].toarray().ravel() @ Vinv.T
                c_push[i, :, k] = A[push, idx[r]].toarray().ravel()

    def det_s(z: np.ndarray) -> np.ndarray:
        """det of the lines' Schur complement S(z) = diag(z^S) - A_pp(z) - A_pc (zI - A_cc)^-1
        A_cp(z), at every z of a vector."""
        if not m:
            return np.ones(len(z), dtype=complex)
        inv = 1.0 / (z[:, None] - mu[None, :])                          # N x nc
        W = np.zeros((len(z), m, len(core)), dtype=complex)             # A_cp(z) by column k
        S = np.zeros((len(z), m, m), dtype=complex)
        for i, r in enumerate(offsets):
            zr = (z ** r)[:, None, None]
            W += zr * c_core[i][None]
            S -= zr * c_push[i][None]
        # one product for every z and column: (A_cp(z) column k) (zI - A_cc)^-1 A_pc^T
        X = ((W * inv[:, None, :]).reshape(-1, len(core)) @ VtApc).reshape(len(z), m, m)
        S -= X.transpose(0, 2, 1)
        S[:, np.arange(m), np.arange(m)] += z[:, None] ** size[None, :]
        # column k divided by z^S_k: the determinant loses the known winding sum(S) of the
        # diagonal (added back below), so its phase turns only where the loop acts
        return np.linalg.det(S * (z[:, None] ** -size[None, :])[:, None, :])

    N = samples or max(256, 4 * n)
    a = np.linspace(0.0, 2 * np.pi, N + 1)
    fa = det_s(radius * np.exp(1j * a))
    lo, hi, flo, fhi = a[:-1], a[1:], fa[:-1], fa[1:]
    winding = 0.0
    # refine, level by level, every interval whose phase turns by more than pi/4 (a zero or a
    # pole of the complement nearby)
    while len(lo):
        step = np.angle(fhi / flo)
        done = (np.abs(step) <= np.pi / 4) | (hi - lo < 1e-13)
        winding += float(np.sum(step[done]))
        lo, hi, flo, fhi = lo[~done], hi[~done], flo[~done], fhi[~done]
        mid = 0.5 * (lo + hi)
        fmid = det_s(radius * np.exp(1j * mid))
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        flo, fhi = np.concatenate([flo, fmid]), np.concatenate([fmid, fhi])
    winding += 2 * np.pi * float(np.sum(size))
    inside = int(np.sum(np.abs(mu) < radius)) + int(round(winding / (2 * np.pi)))
    return n - inside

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

A component whose state can be saved and restored but not read as floats (an FMU whose
serialized state is not JSON) cannot be perturbed entry by entry: `execution_map` then
identifies it from its impulse responses about the rest state (`identify`: Markov parameters by
central differences, a minimal realization by the eigensystem realization algorithm, `era`) and
puts the model in its place (`IdentifiedMap`); the rest of the system is differenced as above,
and the rest state is found with the models, the components steered to it and identified there
(`identified_rest`). A component that cannot save its state is refused (`check_state_access`).
Entries of other types than floats (integers, booleans, strings) are never part of the state
vector: they are held at their values.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from .component import Component
from .errors import CosimError, StateError

__all__ = ["Segment", "MacroStepMap", "ExecutionMap", "Linearization", "LinearizationError",
           "jacobian", "rest_state", "carry_rest", "stretch_lines", "spectrum", "linearize", "linearization_of",
           "unstable_modes",
           "LineBlocks", "line_blocks", "count_unstable", "count_unstable_many", "BAND",
           "NEUTRAL_TOL",
           "DENSE_LIMIT", "check_state_access", "IdentifiedModel", "era", "identify",
           "LinearSurrogate", "IdentifiedMap", "identified_rest", "execution_map",
           "execution_linearization", "system_linearization"]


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


def stretch_lines(A, layout: Sequence[Segment], to: Sequence[Segment]):
    """``A`` (laid out as ``layout``) with the delay lines as long as in ``to`` (the same
    segments otherwise): the Jacobian of the same components with other delay-line lengths.

    A line only shifts: its differenced columns are those of its read entries (kept, their
    line rows other than the push row are the shift into the entry before), its push row (the
    newest entry) goes to the newest entry of the longer line, and every other column of a
    line is the known shift. Each line must keep its read entries apart from its newest in
    both layouts (ValueError otherwise, or if the segments differ)."""
    from scipy import sparse
    if len(layout) != len(to):
        raise ValueError("the layouts have different segments")
    A = sparse.coo_matrix(A)
    index = np.zeros(sum(seg.length for seg in layout), dtype=int)
    keep = np.zeros(len(index), dtype=bool)           # the columns taken from A
    rows_shift, cols_shift = [], []
    a = b = 0
    for s, t in zip(layout, to):
        if (s.owner, s.name, s.shift) != (t.owner, t.name, t.shift) or \
                (not s.shift and s.length != t.length) or (s.shift and s.reads != t.reads):
            raise ValueError(f"segment {s.owner} {s.name} differs")
        if not s.shift:
            index[a:a + s.length] = np.arange(b, b + s.length)
            keep[a:a + s.length] = True
        else:
            reads = [r for r in s.reads if r < s.length]
            if any(r >= min(s.length, t.length) - 1 for r in reads):
                raise ValueError(f"line {s.owner}: read entries not apart from the newest")
            index[a:a + s.length - 1] = np.arange(b, b + s.length - 1)
            index[a + s.length - 1] = b + t.length - 1
            keep[[a + r for r in reads]] = True
            for i in range(1, t.length):
                if i not in reads:
                    rows_shift.append(b + i - 1)
                    cols_shift.append(b + i)
        a += s.length
        b += t.length
    take = keep[A.col]
    rows = np.concatenate([index[A.row[take]], rows_shift]).astype(int)
    cols = np.concatenate([index[A.col[take]], cols_shift]).astype(int)
    vals = np.concatenate([A.data[take], np.ones(len(rows_shift))])
    return sparse.csr_matrix((vals, (rows, cols)), shape=(b, b))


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
    #: The components whose state the master could not read (its serialized FMU state is not
    #: JSON), each linearized by identification (`IdentifiedModel.as_dict`); empty when every
    #: state entry was differenced, as for wavecosim's own components.
    identified: list = field(default_factory=list)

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
        if self.identified:
            out["identified"] = [dict(m) for m in self.identified]
        return out


def linearize(phi: MacroStepMap, x0: np.ndarray | None = None, *, k: int = 24,
              eps: float = 1e-6, tol: float = 1e-11) -> Linearization:
    """Rest state (Newton from ``x0``, default the map's current state), ``A`` and its
    spectrum."""
    x0 = phi.state() if x0 is None else x0
    x = rest_state(phi, x0, tol=tol, eps=eps)
    return linearization_of(jacobian(phi, x, eps), x, phi.step, k)


def linearization_of(A, x: np.ndarray, h: float, k: int = 24) -> Linearization:
    """The `Linearization` of the map whose Jacobian at its rest state ``x`` is ``A`` (step
    ``h``): the spectrum's ``k`` largest eigenvalues and what they say."""
    ev = spectrum(A, k)
    neutral = np.abs(np.abs(ev) - 1.0) <= NEUTRAL_TOL
    modes = ev[~neutral]
    lam = complex(modes[0]) if len(modes) else 0j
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


#: The graded sampling of the contour about a point close to it (`_contour_angles`): angles
#: offset by ``d/4, q d/4, q^2 d/4, ...`` (``d`` the point's distance to the contour) up to the
#: uniform spacing. Seen from a zero or pole at distance ``d`` or more, the phase turns by at
#: most 0.07 rad between two such samples, so only about 90 of them together could hide a turn.
GRADING = 1.15


def _graded(center: float, d: float, spacing: float) -> np.ndarray:
    """Angles about ``center``, geometrically graded from ``d/4`` to ``spacing`` on each
    side (not ``center`` itself: a pole on the circle would be sampled)."""
    first = max(d, 1e-12) / 4
    if first >= spacing:
        return np.zeros(0)
    steps = int(math.ceil(math.log(spacing / first) / math.log(GRADING))) + 1
    offsets = first * GRADING ** np.arange(steps)
    return center + np.concatenate([-offsets[::-1], offsets])


def _contour_angles(N: int, radius: float, mu: np.ndarray) -> np.ndarray:
    """The first samples of the circle ``|z| = radius``: ``N`` uniform intervals, and graded
    ones wherever a known point lies closer to the circle than the uniform spacing: ``z = 1``
    (where a sampled-data loop at a small step keeps its slow modes: the neutral ones, a
    redundant robot's self-motion, the slow decays, at distances down to ``radius - 1``) and
    each eigenvalue of the core (a pole of the lines' Schur complement)."""
    spacing = 2 * np.pi / N
    parts = [np.linspace(0.0, 2 * np.pi, N + 1), _graded(0.0, abs(radius - 1.0), spacing)]
    near = np.abs(np.abs(mu) - radius) < spacing
    for m in mu[near]:
        parts.append(_graded(float(np.angle(m)), abs(abs(m) - radius), spacing))
    a = np.mod(np.concatenate(parts), 2 * np.pi)
    a = np.unique(np.concatenate([a, [0.0, 2 * np.pi]]))
    return a[(a >= 0.0) & (a <= 2 * np.pi)]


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

    The first samples are graded about ``z = 1`` and about each core eigenvalue near the
    circle (`_contour_angles`): a redundant robot puts its neutral modes (exactly at 1, inside
    the circle: not counted), its slow self-motion and several core eigenvalues within 1e-5 to
    1e-3 of ``z = 1``, and uniform samples 2 pi / 4n apart let their turns of the phase add up
    to a whole turn within one interval, which looks like none (2 growing modes counted where
    there are none).
    """
    return count_unstable(line_blocks(A, layout), radius=radius, samples=samples)


@dataclass
class LineBlocks:
    """The pieces of ``A`` the growing-mode count reads (`unstable_modes`): the core (every
    entry that is no delay line) and, per delay line, the columns of its read entries and its
    push row (the newest entry). The rest of ``A`` is the lines' shift, known. None of it
    depends on the lines' lengths where the components do not (law (3): the delay only sets
    how long the lines are), so one set of blocks counts the modes at every delay
    (`count_unstable` with other ``sizes``).

    Attributes
    ----------
    mu, V, Vinv : ndarray
        The core's eigenvalues and eigenvectors (``A_cc = V diag(mu) V^-1``).
    offsets : tuple of int
        The read offsets present (oldest entry 0).
    T : ndarray
        ``(nc, R m m)``: per read offset r, the product of the core's part of read column
        (r, k) in the eigenbasis and the push rows ``V^T A_pc^T`` (row i): the Schur
        complement's core term is ``sum_r z^r (1/(z - mu)) T_r``.
    c_push : ndarray
        ``(R, m, m)``: the push rows (i) of read column (r, k).
    sizes : ndarray
        The lines' lengths of the layout the blocks were taken from.
    n : int
        The size of that ``A``.
    """

    mu: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray
    offsets: tuple
    T: np.ndarray
    c_push: np.ndarray
    sizes: np.ndarray
    n: int
    reads: tuple = ()        #: per line, its read entries (as the layout says)
    arrays: tuple = ()       #: (A_cc, A_pc, core rows of the read columns, c_push), real
    #: What `count_unstable` evaluates: the core's distinct eigenvalues that act, the pairs
    #: (offset r, line k) whose read column is not zero, ``Tg`` (poles x pairs m: the rows of
    #: ``T`` of each pole added, the pairs' columns) and each pair's push rows.
    poles: np.ndarray = field(default=None, repr=False)
    Tg: np.ndarray = field(default=None, repr=False)
    pairs: tuple = ()
    pair_push: np.ndarray = field(default=None, repr=False)

    def same(self, other: "LineBlocks", rtol: float = 1e-9) -> bool:
        """The same blocks (to ``rtol`` of the largest entry of each), whatever the lines'
        lengths."""
        if self.reads != other.reads or len(self.arrays) != len(other.arrays):
            return False
        for a, b in zip(self.arrays, other.arrays):
            if a.shape != b.shape:
                return False
            scale = max(float(np.max(np.abs(a))) if a.size else 0.0, 1e-300)
            if a.size and float(np.max(np.abs(a - b))) > rtol * scale:
                return False
        return True


def line_blocks(A, layout: Sequence[Segment]) -> LineBlocks:
    """The blocks of ``A`` (laid out as ``layout``) that `count_unstable` reads."""
    A, core, lines = _blocks(A, layout)
    n = A.shape[0]
    Acc = A[core][:, core].toarray()
    mu, V = np.linalg.eig(Acc)
    Vinv = np.linalg.inv(V)
    m = len(lines)
    # the lines' columns by read offset r: core rows (as seen by the core's eigenbasis) and push
    # rows of the column of read entry r of line k; absent reads stay zero
    push = [idx[-1] for idx, _ in lines]
    size = np.array([len(idx) for idx, _ in lines], dtype=int)
    A_pc = A[push][:, core].toarray()                                  # m x nc
    VtApc = V.T @ A_pc.T                                                 # nc x m
    offsets = sorted({r for idx, rd in lines for r in rd if r < len(idx)})
    raw_core = np.zeros((len(offsets), m, len(core)))                   # [r, k, core]
    c_core = np.zeros((len(offsets), m, len(core)), dtype=complex)     # [r, k, core]
    c_push = np.zeros((len(offsets), m, m))                             # [r, push row i, k]
    for k, (idx, rd) in enumerate(lines):
        for r in rd:
            if r < len(idx):
                i = offsets.index(r)
                raw_core[i, k] = A[core, idx[r]].toarray().ravel()
                c_core[i, k] = raw_core[i, k] @ Vinv.T
                c_push[i, :, k] = A[push, idx[r]].toarray().ravel()
    # T[c, (r, k, i)] = c_core[r, k, c] VtApc[c, i]
    T = np.einsum("rkc,ci->crki", c_core, VtApc).reshape(len(core), -1) if m and len(core) \
        else np.zeros((len(core), len(offsets) * m * m), dtype=complex)
    reads = tuple(tuple(r for r in rd if r < len(idx)) for idx, rd in lines)
    # what acts: the (offset, line) pairs whose read column is not zero, and the core's
    # distinct eigenvalues (the core term is a sum over them: T's rows of one eigenvalue added)
    Tr = T.reshape(len(core), len(offsets), m, m)
    pairs = [(i, k) for i in range(len(offsets)) for k in range(m)
             if np.any(Tr[:, i, k]) or np.any(c_push[i, :, k])]
    Tp = np.stack([Tr[:, i, k] for i, k in pairs], axis=1).reshape(len(core), -1) if pairs \
        else np.zeros((len(core), 0), dtype=complex)
    poles, group = np.unique(mu, return_inverse=True)
    Tg = np.zeros((len(poles), Tp.shape[1]), dtype=complex)
    np.add.at(Tg, group.ravel(), Tp)
    keep = np.any(Tg != 0, axis=1)
    return LineBlocks(mu=mu, V=V, Vinv=Vinv, offsets=tuple(offsets), T=T, c_push=c_push,
                      sizes=size, n=n, reads=reads, arrays=(Acc, A_pc, raw_core, c_push),
                      poles=poles[keep], Tg=np.ascontiguousarray(Tg[keep]),
                      pairs=tuple((offsets[i], k) for i, k in pairs),
                      pair_push=np.array([c_push[i, :, k] for i, k in pairs]).reshape(
                          len(pairs), m))


def _compiled_count():
    """`cosim.linear_count.det_along` where its C library is built, else None (NumPy)."""
    from . import linear_count
    return None if isinstance(linear_count.library(), str) else linear_count.det_along


def count_unstable(blocks: LineBlocks, sizes: Sequence[int] | None = None, *,
                   radius: float = 1.0 + 1e-5, samples: int | None = None) -> int:
    """`unstable_modes` from the blocks of ``A`` (`line_blocks`), with the delay lines
    ``sizes`` long (default: as in the ``A`` they were taken from): the count for the same
    components with other delay-line lengths, without forming ``A``."""
    mu, poles, Tg, pairs, pair_push = (blocks.mu, blocks.poles, blocks.Tg, blocks.pairs,
                                       blocks.pair_push)
    size = blocks.sizes if sizes is None else np.asarray(sizes, dtype=int)
    if len(size) != len(blocks.sizes):
        raise ValueError(f"{len(size)} delay-line lengths for {len(blocks.sizes)} lines")
    m = len(size)
    n = len(mu) + int(np.sum(size))
    q = len(pairs)

    compiled = _compiled_count() if m else None

    def det_s(angles: np.ndarray) -> np.ndarray:
        """`det_chunk` a chunk of points at a time (about 2^14 numbers of each array), or
        the same determinant in C (`cosim.linear_count`)."""
        if compiled is not None:
            return compiled(blocks, angles, radius, size)
        chunk = max(64, 2 ** 14 // max(1, q * m + len(poles), m * m))
        return np.concatenate([det_chunk(angles[i:i + chunk])
                               for i in range(0, len(angles), chunk)]) \
            if len(angles) else np.zeros(0, dtype=complex)

    def det_chunk(angles: np.ndarray) -> np.ndarray:
        """det of the lines' Schur complement S(z) = diag(z^S) - A_pp(z) - A_pc (zI - A_cc)^-1
        A_cp(z) at ``z = radius e^(i angle)`` for every angle of a vector, each column k
        divided by z^S_k: the determinant loses the known winding sum(S) of the diagonal
        (added back below), so its phase turns only where the loop acts."""
        if not m:
            return np.ones(len(angles), dtype=complex)
        z = radius * np.exp(1j * angles)
        inv = 1.0 / (z[:, None] - poles[None, :])                       # N x poles
        # per pair (r, k): z^r times its push rows, direct and through the core
        Y = (inv @ Tg).reshape(len(z), q, m) + pair_push[None]         # [z, pair, i]
        P = np.zeros((len(z), m, m), dtype=complex)                     # [z, i, k]
        for j, (r, k) in enumerate(pairs):
            P[:, :, k] += Y[:, j] if r == 0 else (z if r == 1 else z ** r)[:, None] * Y[:, j]
        # z^-S_k, from the angle (no complex power)
        scale = np.exp(-1j * angles[:, None] * size[None, :]) * (radius ** -size)[None, :]
        M = -P * scale[:, None, :]
        M[:, np.arange(m), np.arange(m)] += 1.0
        if m == 1:
            return M[:, 0, 0]
        if m == 2:
            return M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
        if m == 3:
            return (M[:, 0, 0] * (M[:, 1, 1] * M[:, 2, 2] - M[:, 1, 2] * M[:, 2, 1])
                    - M[:, 0, 1] * (M[:, 1, 0] * M[:, 2, 2] - M[:, 1, 2] * M[:, 2, 0])
                    + M[:, 0, 2] * (M[:, 1, 0] * M[:, 2, 1] - M[:, 1, 1] * M[:, 2, 0]))
        return np.linalg.det(M)

    N = samples or max(256, 4 * n)
    a = _contour_angles(N, radius, mu)
    return _count_from(a, det_s(a), det_s, mu, size, n, radius)


def _count_from(a: np.ndarray, fa, det_s, mu, size, n: int, radius: float, *,
                start=None) -> int:
    """The count from the determinant ``fa`` at the first samples ``a`` of the circle: the
    winding number, each interval whose phase turns by more than pi/4 refined by ``det_s``.
    ``start = (winding, lo, hi, flo, fhi)``: a first pass made already (the turn of the
    intervals done, and those left)."""
    if start is None:
        lo, hi, flo, fhi = a[:-1], a[1:], fa[:-1], fa[1:]
        winding = 0.0
    else:
        winding, lo, hi, flo, fhi = start
    # refine, level by level, every interval whose phase turns by more than pi/4 (a zero or a
    # pole of the complement nearby)
    while len(lo):
        step = np.angle(fhi / flo)
        done = (np.abs(step) <= np.pi / 4) | (hi - lo < 1e-13)
        winding += float(np.sum(step[done]))
        lo, hi, flo, fhi = lo[~done], hi[~done], flo[~done], fhi[~done]
        mid = 0.5 * (lo + hi)
        fmid = det_s(mid)
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        flo, fhi = np.concatenate([flo, fmid]), np.concatenate([fmid, fhi])
    winding += 2 * np.pi * float(np.sum(size))
    inside = int(np.sum(np.abs(mu) < radius)) + int(round(winding / (2 * np.pi)))
    return n - inside


#: `count_unstable_many` shares one set of first samples among delays whose states are within
#: this factor of each other in size.
BAND = 1.25


def count_unstable_many(blocks: LineBlocks, sizes: Sequence[Sequence[int]], *,
                        radius: float = 1.0 + 1e-5) -> list[int]:
    """`count_unstable` for each delay-line lengths of ``sizes``: the counts of one set of
    blocks at many delays (a scan of law (3)).

    Where every line has one length S at each delay (the delay lines of one delay) and the C
    determinant is built, the lines' Schur complement is ``det(I - w P(z))``, ``w = z^-S``, a
    polynomial of degree m (the lines) in ``w`` whose coefficients depend on z only: they are
    computed once on the first samples of the longest lines' count (`cosim.linear_count.
    poly_along`), and each delay's determinant there is that polynomial at its own ``w``;
    the intervals to refine are evaluated directly, as `count_unstable` does. These first
    samples (``4 n`` uniform for the longest lines, and the graded ones) are at least as
    dense as each delay's own: the same counts (tested against `count_unstable` at every
    delay of the planar scans). Otherwise each is `count_unstable`.
    """
    sizes = [np.asarray(s, dtype=int) for s in sizes]
    compiled = _compiled_count()
    m = len(blocks.sizes)
    if compiled is None or not m or not sizes or \
            any(len(s) != m or np.any(s != s[0]) for s in sizes):
        return [count_unstable(blocks, s, radius=radius) for s in sizes]
    from .linear_count import FirstPass, poly_along
    mu = blocks.mu
    order = sorted(range(len(sizes)), key=lambda i: int(sizes[i][0]))
    counts: list = [None] * len(sizes)
    # the delays in bands of lengths within BAND of each other, each band's first samples
    # those of its longest lines (at most BAND times as many as a delay's own)
    i = 0
    while i < len(order):
        n_lo = len(mu) + int(np.sum(sizes[order[i]]))
        j = i
        while j + 1 < len(order) and \
                len(mu) + int(np.sum(sizes[order[j + 1]])) <= BAND * n_lo:
            j += 1
        band = order[i:j + 1]
        n_max = len(mu) + int(np.sum(sizes[band[-1]]))
        a = _contour_angles(max(256, 4 * n_max), radius, mu)
        first_pass = FirstPass(a, poly_along(blocks, a, radius), radius)
        for k in band:
            s = sizes[k]
            winding, fa, todo = first_pass(int(s[0]))
            idx = np.flatnonzero(todo)
            n = len(mu) + int(np.sum(s))
            counts[k] = _count_from(None, None, lambda x, s=s: compiled(blocks, x, radius, s),
                                    mu, s, n, radius, start=(winding, a[idx], a[idx + 1],
                                                             fa[idx], fa[idx + 1]))
        i = j + 1
    return counts


# ==== components whose state the master cannot read: identified ===============================
#
# A component whose state can be saved and restored but not read as floats (an FMU whose
# serialized state is not JSON: a third party's binary blob) cannot be perturbed entry by entry.
# Its part of the macro step is identified instead, about the rest state, from what the master
# can do with it: restore its saved state, set its inputs, step it and read its outputs. The
# responses to a one-step perturbation of each Float input (central differences) are its
# Markov parameters (the first is the feedthrough D, the others C A^(i-1) B); the eigensystem
# realization algorithm (ERA: an SVD of their Hankel matrix, the order from its singular
# values) makes a minimal state-space model of them, and that model (`LinearSurrogate`), put
# in the component's place, closes the loop with the rest of the system, whose state entries
# are differenced exactly as before (`IdentifiedMap`). The rest state is found by Newton on
# that map; where the component itself is not at rest there, it is steered to the rest found
# (inputs that its model says take it there, `IdentifiedModel.steering`) and identified again,
# until it is at rest (`identified_rest`).

def _fmi_flag(component, flag: str) -> str:
    """A flag as the component's FMI version spells it (FMI 3.0: "FMUState")."""
    return flag if getattr(component, "fmi_version", "2.0") == "2.0" else \
        flag.replace("FMUstate", "FMUState")


def _source(component) -> str:
    """The component's FMU file name, or its class for one that is no FMU."""
    path = getattr(component, "path", None)
    return Path(path).name if path else type(component).__name__


def _what(component) -> str:
    """``'name' (file.fmu)``."""
    return f"{component.name!r} ({_source(component)})"


def check_state_access(components) -> None:
    """Refuse a component that says it cannot save and restore its state.

    A linearization starts every macro step it evaluates from one saved state of the whole
    system, and identifies a component whose state it cannot read from responses that each
    start from that component's saved state: every component must get and set its state.

    Raises
    ------
    StateError
        Naming the first such component, its FMU file and the flag of its model description
        (canGetAndSetFMUstate, or canSerializeFMUstate: the master keeps saved states
        serialized).
    """
    for comp in components:
        for attr, flag, extra in (
                ("can_get_set_state", "canGetAndSetFMUstate", ""),
                ("can_serialize_state", "canSerializeFMUstate",
                 " (the master keeps every saved state serialized)")):
            if getattr(comp, attr, True) is False:
                raise StateError(
                    f"cannot linearize: component {_what(comp)} cannot save and restore its "
                    f"state: its model description says {_fmi_flag(comp, flag)} = false"
                    f"{extra}. A linearization starts every macro step it evaluates from one "
                    f"saved state of the whole system, so every component must get and set "
                    f"its state")


def _opaque_units(algorithm) -> list[int]:
    """The units (stepping order) whose state can be saved but not read as floats; a
    component that cannot save its state is refused (StateError, after set-up)."""
    opaque = []
    for i, unit in enumerate(algorithm.units):
        comp = unit.component
        try:
            comp.get_state()
        except StateError as exc:
            raise StateError(f"cannot linearize: {exc}") from None
        try:
            comp.state_vector()
        except StateError:
            opaque.append(i)
    return opaque


@dataclass
class IdentifiedModel:
    """The linear map of one component's Float inputs to its Float outputs over macro steps,
    about an operating point (its saved state and the inputs it is given there)::

        z' = A z + B (u - u0) + w        y = y0 + C z + D (u - u0)

    ``z`` is the model's own state (0 at the operating point), ``w`` the drift of the
    component's outputs with its inputs held (0 at rest). Inputs and outputs of other types
    are held at their values there.

    Attributes
    ----------
    component, source : str
        The component's name, and its FMU file (or class).
    inputs, outputs : tuple of int
        Indices of the Float inputs and outputs (into the component's inputs, outputs).
    input_names, output_names, fixed : tuple of str
        Their names; ``fixed``: the inputs and outputs of other types (held).
    u0 : ndarray
        The Float inputs at the operating point.
    y0 : list
        Every output after one step from it with ``u0`` (the typed ones as they are).
    A, B, C, D, w : ndarray
    hsv : ndarray
        The Hankel singular values (of the Markov parameters scaled per input and output),
        largest first: the order is the number above ``hsv_tol`` times the largest.
    steps : int
        Markov parameters recorded (macro steps per response).
    residual : float
        The largest misfit of the model's Markov parameters C A^(i-1) B to the recorded ones,
        relative to the largest recorded (per input and output).
    eps : float
        The relative size of the input perturbations.
    iterations : int
        Identifications made until the component was at rest (1: it was at the start).
    """

    component: str
    source: str
    inputs: tuple
    outputs: tuple
    input_names: tuple
    output_names: tuple
    fixed: tuple
    u0: np.ndarray
    y0: list
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    w: np.ndarray
    hsv: np.ndarray
    steps: int
    residual: float
    eps: float
    iterations: int = 1

    @property
    def order(self) -> int:
        return self.A.shape[0]

    @property
    def y0f(self) -> np.ndarray:
        """The Float outputs of `y0`."""
        return np.array([float(self.y0[o]) for o in self.outputs], dtype=float)

    def observability(self) -> np.ndarray:
        """``[C; C A; ...; C A^(n-1)]``: the outputs a model state shows over n steps."""
        blocks, CA = [], self.C
        for _ in range(max(self.order, 1)):
            blocks.append(CA)
            CA = CA @ self.A
        return np.vstack(blocks) if blocks else np.zeros((0, self.order))

    def steering(self, target: np.ndarray, steps: int) -> list[np.ndarray]:
        """The Float inputs of ``steps`` macro steps that take the model from 0 to ``target``
        (the least-norm ones, with its drift): what brings the component to a rest state."""
        n, q = self.order, len(self.inputs)
        if n == 0 or q == 0:
            return [self.u0.copy() for _ in range(steps)]
        powers = [np.eye(n)]
        for _ in range(steps - 1):
            powers.append(self.A @ powers[-1])
        R = np.hstack([powers[steps - 1 - j] @ self.B for j in range(steps)])
        drift = sum(powers[steps - 1 - j] @ self.w for j in range(steps))
        dv = np.linalg.lstsq(R, np.asarray(target, dtype=float) - drift, rcond=None)[0]
        return [self.u0 + dv[j * q:(j + 1) * q] for j in range(steps)]

    def as_dict(self) -> dict:
        ev = np.linalg.eigvals(self.A) if self.order else np.zeros(0)
        ev = ev[np.argsort(-np.abs(ev))][:8]
        return {"component": self.component, "source": self.source, "order": self.order,
                "inputs": list(self.input_names), "outputs": list(self.output_names),
                "held_fixed": list(self.fixed), "markov_steps": self.steps,
                "markov_residual": self.residual, "perturbation": self.eps,
                "hankel_singular_values": [float(s) for s in self.hsv[:max(self.order + 2, 4)]],
                "eigenvalues": [[float(z.real), float(z.imag)] for z in ev],
                "iterations": self.iterations}


def era(markov: np.ndarray, hsv_tol: float = 1e-8):
    """A minimal realization ``(A, B, C, D, hsv)`` of Markov parameters ``markov`` (shape
    ``(L, p, m)``: ``markov[0] = D``, ``markov[i] = C A^(i-1) B``) by the eigensystem
    realization algorithm: the Hankel matrices of ``r = (L - 1) // 2`` block rows and columns,
    each output and input scaled to its largest entry, the order the number of singular values
    above ``hsv_tol`` times the largest."""
    L, p, m = markov.shape
    D = np.array(markov[0], dtype=float)
    r = (L - 1) // 2
    empty = (np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D, np.zeros(0))
    if p == 0 or m == 0 or r == 0:
        return empty
    h = np.asarray(markov[1:2 * r + 1], dtype=float)
    sy = np.max(np.abs(h), axis=(0, 2))
    su = np.max(np.abs(h), axis=(0, 1))
    sy[sy == 0] = 1.0
    su[su == 0] = 1.0
    hs = h / sy[None, :, None] / su[None, None, :]
    H0 = np.block([[hs[i + j] for j in range(r)] for i in range(r)])
    H1 = np.block([[hs[i + j + 1] for j in range(r)] for i in range(r)])
    U, S, Vt = np.linalg.svd(H0)
    n = int(np.sum(S > hsv_tol * S[0])) if S[0] > 0 else 0
    if n == 0:
        return (*empty[:4], S)
    root = np.sqrt(S[:n])
    Un, Vn = U[:, :n], Vt[:n].T
    A = (Un.T @ H1 @ Vn) / root[:, None] / root[None, :]
    B = (root[:, None] * Vn.T)[:, :m] * su[None, :]
    C = (Un * root[None, :])[:p, :] * sy[:, None]
    return A, B, C, D, S


def _markov_residual(markov, A, B, C) -> float:
    """max |recorded - C A^(i-1) B| over i >= 1, per input and output relative to its
    largest recorded entry."""
    h = markov[1:]
    if not h.size:
        return 0.0
    sy = np.max(np.abs(h), axis=(0, 2))
    su = np.max(np.abs(h), axis=(0, 1))
    sy[sy == 0] = 1.0
    su[su == 0] = 1.0
    model, AB = [], B
    for _ in range(len(h)):
        model.append(C @ AB)
        AB = A @ AB
    return float(np.max(np.abs(h - np.array(model).reshape(h.shape))
                        / sy[None, :, None] / su[None, None, :]))


def identify(component, state, inputs: Sequence, time, h: float, *, eps: float | None = None,
             hsv_tol: float | None = None, min_rows: int = 16,
             max_rows: int = 128) -> IdentifiedModel:
    """Identify ``component`` about its saved ``state`` with ``inputs`` (all of them, typed,
    as the master sets them there): `IdentifiedModel`.

    From the saved state, with the inputs held (the free response), and with one Float input
    at a time perturbed by ``+-eps max(1, |u|)`` over the first macro step only (the impulse
    responses, by central differences: the Markov parameters), ``2 r + 1`` macro steps each
    (``time(i)`` is the start of the i-th); `era` realizes them. ``r`` starts at ``min_rows``
    and doubles while the Hankel matrix has full rank (the order may be larger), up to
    ``max_rows``. The component's state is restored afterwards.

    The perturbations are 1e-5 relative (the rounding of a double then costs the Markov
    parameters about 1e-10 of their size), the Hankel threshold 1e-7; a component with Float32
    variables carries 7 digits: 1e-3 and 1e-3 (unless ``eps``, ``hsv_tol`` are given).

    Raises
    ------
    LinearizationError
        If a step fails (naming the component), or the order exceeds ``max_rows`` times the
        number of inputs or outputs (the Hankel matrix of every response has full rank).
    """
    kind = component.variable_type
    fin = tuple(j for j, name in enumerate(component.inputs) if kind(name).kind == "float")
    fout = tuple(o for o, name in enumerate(component.outputs) if kind(name).kind == "float")
    single = any(kind(n).kind == "float" and kind(n).bits == 32
                 for n in (*component.inputs, *component.outputs))
    eps = eps if eps is not None else (1e-3 if single else 1e-5)
    hsv_tol = hsv_tol if hsv_tol is not None else (1e-3 if single else 1e-7)
    nominal = list(inputs)
    u0 = np.array([float(nominal[j]) for j in fin], dtype=float)

    def as_input(j: int, value: float) -> float:
        """The value the component will hold: Float32 rounded."""
        return float(np.float32(value)) if kind(component.inputs[j]).bits == 32 else value

    def run(first: list, L: int):
        component.set_state(state)
        rows, y0 = [], None
        for i in range(L):
            component.set_inputs(list(first if i == 0 else nominal))
            component.do_step(time(i), h)
            y = component.get_outputs()
            if i == 0:
                y0 = list(y)
            rows.append([float(y[o]) for o in fout])
        return np.array(rows, dtype=float).reshape(L, len(fout)), y0

    rows = min_rows
    try:
        while True:
            L = 2 * rows + 1
            free, y0 = run(nominal, L)
            markov = np.zeros((L, len(fout), len(fin)))
            for c, j in enumerate(fin):
                d = eps * max(1.0, abs(nominal[j]))
                up, down = list(nominal), list(nominal)
                up[j], down[j] = as_input(j, nominal[j] + d), as_input(j, nominal[j] - d)
                markov[:, :, c] = (run(up, L)[0] - run(down, L)[0]) / (up[j] - down[j])
            A, B, C, D, hsv = era(markov, hsv_tol)
            full = rows * min(len(fin), len(fout))
            if A.shape[0] < full or not full:
                break
            if rows >= max_rows:
                raise LinearizationError(
                    f"component {_what(component)}: its response to its inputs needs more than "
                    f"{full} states (the Hankel matrix of {L} impulse responses has full rank): "
                    f"too large, or too noisy, to identify")
            rows *= 2
    except (CosimError, RuntimeError, ValueError) as exc:
        if isinstance(exc, LinearizationError):
            raise
        raise LinearizationError(f"identifying component {_what(component)}: a step failed: "
                                 f"{exc}") from exc
    finally:
        try:
            component.set_state(state)
        except CosimError:
            pass
    n = A.shape[0]
    drift = free[1:] - free[0]
    if n:
        blocks, S = [], np.eye(n)
        for _ in range(L - 1):
            blocks.append(C @ S)
            S = np.eye(n) + A @ S
        w = np.linalg.lstsq(np.vstack(blocks), drift.ravel(), rcond=None)[0]
    else:
        w = np.zeros(0)
    names = component.inputs, component.outputs
    return IdentifiedModel(
        component=component.name, source=_source(component),
        inputs=fin, outputs=fout, input_names=tuple(names[0][j] for j in fin),
        output_names=tuple(names[1][o] for o in fout),
        fixed=tuple(v for v in (*names[0], *names[1]) if kind(v).kind != "float"),
        u0=u0, y0=y0, A=A, B=B, C=C, D=D, w=w, hsv=hsv, steps=L,
        residual=_markov_residual(markov, A, B, C), eps=eps)


class LinearSurrogate(Component):
    """An `IdentifiedModel` in its component's place: the same name, variables, types and
    timing; its state is the model's ``z`` (floats, so the linearization differences it like
    any other entry). Outputs of other types keep their values of the operating point."""

    def __init__(self, original: Component, model: IdentifiedModel):
        super().__init__(original.name, original.inputs, original.outputs,
                         timing=original.timing, input_start=original.input_start,
                         types=original.types)
        self.model = model
        self.z = np.zeros(model.order)
        self.du = np.zeros(len(model.inputs))
        self._y0f = model.y0f
        self._out = list(model.y0)

    def setup(self, start_time: float, step: float) -> None:
        pass

    def set_inputs(self, values: list) -> None:
        m = self.model
        self.du = np.array([float(values[j]) for j in m.inputs], dtype=float) - m.u0

    def do_step(self, t: float, h: float) -> None:
        m = self.model
        y = self._y0f + m.C @ self.z + m.D @ self.du
        self.z = m.A @ self.z + m.B @ self.du + m.w
        out = list(m.y0)
        for o, value in zip(m.outputs, y):
            out[o] = float(value)
        self._out = out

    def get_outputs(self) -> list:
        return self._out

    def get_state(self) -> tuple:
        return tuple(float(v) for v in self.z)

    def set_state(self, state) -> None:
        self.z = np.array(state, dtype=float).reshape(self.model.order)

    def terminate(self) -> None:
        pass


class _Steered(Component):
    """A component whose Float inputs are given, step by step, by a sequence (then by the
    master again): how `identified_rest` drives a component to a rest state."""

    def __init__(self, inner: Component, indices, sequence):
        super().__init__(inner.name, inner.inputs, inner.outputs, timing=inner.timing,
                         input_start=inner.input_start, types=inner.types)
        self.inner, self.indices, self.sequence, self.k = inner, indices, list(sequence), 0

    def setup(self, start_time: float, step: float) -> None:
        pass

    def set_inputs(self, values: list) -> None:
        values = list(values)
        if self.k < len(self.sequence):
            for j, value in zip(self.indices, self.sequence[self.k]):
                values[j] = float(value)
        self.inner.set_inputs(values)

    def do_step(self, t: float, h: float) -> None:
        self.inner.do_step(t, h)
        self.k += 1

    def get_outputs(self) -> list:
        return self.inner.get_outputs()

    def get_state(self):
        return self.inner.get_state()

    def set_state(self, state) -> None:
        self.inner.set_state(state)

    def terminate(self) -> None:
        pass


class IdentifiedMap:
    """An execution's macro step as a :class:`MacroStepMap` with the components whose state
    cannot be read replaced by their identified models (`LinearSurrogate`).

    ``base`` is a state of the execution's algorithm (`FixedStepAlgorithm.get_state`) at step
    ``k``, where ``models`` (unit index -> `IdentifiedModel`) were identified. The map steps a
    copy of the algorithm whose other components are the execution's own (their state restored
    from ``base`` at every call), as `ExecutionMap` does; its layout is the same but for the
    models' states (segments named "identified state").
    """

    def __init__(self, execution, base: dict, k: int, models: dict):
        from .algorithm import FixedStepAlgorithm
        real = execution.algorithm
        self.execution = execution
        self.models = dict(models)
        self.step = execution.system.step
        self._k = k
        self._finished = None
        comps = [LinearSurrogate(u.component, self.models[i]) if i in self.models
                 else u.component for i, u in enumerate(real.units)]
        self.surrogates = {i: comps[i] for i in self.models}
        self._algorithm = FixedStepAlgorithm(comps, execution.system.connections,
                                             start=real.start, step=real.step_size,
                                             algorithm=real.algorithm)
        self._base = {**base, "sample": (), "components": tuple(
            comps[i].get_state() if i in self.models else s
            for i, s in enumerate(base["components"]))}
        self._algorithm.set_state(self._base)
        names = {comps[i].name for i in self.models}
        self.layout = [Segment(owner, "identified state" if owner in names and name == "state"
                               else name, length, shift=name == "delay line",
                               reads=(0, 1) if name == "delay line" else ())
                       for owner, name, length in self._algorithm.state_layout()]

    def state(self) -> np.ndarray:
        self._algorithm.set_state(self._base)
        return np.array(self._algorithm.state_vector(), dtype=float)

    def advance(self, x: np.ndarray) -> np.ndarray:
        from .errors import ComponentError
        alg = self._algorithm
        alg.set_state(self._base)
        alg.set_state_vector(x)
        try:
            alg.step(self._k)
        except ComponentError as exc:
            raise LinearizationError(f"the macro step failed: {exc}") from exc
        return np.array(alg.state_vector(), dtype=float)

    def model_states(self, x: np.ndarray) -> dict:
        """unit index -> the model's state in ``x``."""
        out, start, index = {}, 0, {s.name: i for i, s in self.surrogates.items()}
        for seg in self.layout:
            if seg.name == "identified state" and seg.owner in index:
                out[index[seg.owner]] = np.asarray(x[start:start + seg.length], dtype=float)
            start += seg.length
        return out

    def offsets(self, x: np.ndarray) -> dict:
        """unit index -> ``(state offset, input offset)`` of each model at ``x``: the
        largest output its state shows over n steps, relative to max(1, |y0|), and the largest
        change of its Float inputs, relative to max(1, |u0|). Both 0 where the component is
        at its operating point."""
        self.advance(x)
        out = {}
        for i, z in self.model_states(x).items():
            m = self.models[i]
            shown = m.observability() @ z if m.order else np.zeros(0)
            du = self.surrogates[i].du
            out[i] = (float(np.max(np.abs(shown), initial=0.0))
                      / max(1.0, float(np.max(np.abs(m.y0f), initial=0.0))),
                      float(np.max(np.abs(du), initial=0.0))
                      / max(1.0, float(np.max(np.abs(m.u0), initial=0.0))))
        return out

    def finish(self):
        """Finish the execution; the first call returns its `Result`, later ones None."""
        if self._finished is None:
            self._finished = self.execution.finish()
            return self._finished
        return None


def _real_step(algorithm, state: dict, k: int, units) -> dict:
    """The inputs ``units`` are given in step ``k`` from ``state`` (one step of the real
    algorithm)."""
    from .errors import ComponentError
    algorithm.set_state(state)
    try:
        algorithm.step(k)
    except ComponentError as exc:
        raise LinearizationError(f"the macro step failed: {exc}") from exc
    return {i: list(algorithm.units[i].invec) for i in units}


def _steer(phi: IdentifiedMap, base: dict, k: int, x: np.ndarray) -> tuple[dict, int]:
    """The execution's state moved to the rest state ``x`` of ``phi``: each identified
    component driven there by the inputs its model says (`IdentifiedModel.steering`, over
    twice the largest order of steps, the rest of the system stepping along), then every
    readable entry set to its value in ``x``. Returns the state and its step index."""
    from .algorithm import FixedStepAlgorithm
    from .errors import ComponentError
    execution = phi.execution
    real = execution.algorithm
    steps = max(1, 2 * max(m.order for m in phi.models.values()))
    targets = phi.model_states(x)
    comps = [_Steered(u.component, phi.models[i].inputs,
                      phi.models[i].steering(targets[i], steps)) if i in phi.models
             else u.component for i, u in enumerate(real.units)]
    alg = FixedStepAlgorithm(comps, execution.system.connections, start=real.start,
                             step=real.step_size, algorithm=real.algorithm)
    alg.set_state({**base, "sample": ()})
    try:
        for j in range(steps):
            alg.step(k + j)
    except ComponentError as exc:
        raise LinearizationError(f"steering the components to the rest state: {exc}") from exc
    steered = alg.get_state()
    hybrid = phi._algorithm
    hybrid.set_state({**steered, "sample": (), "components": tuple(
        phi._base["components"][i] if i in phi.models else s
        for i, s in enumerate(steered["components"]))})
    hybrid.set_state_vector(x)
    written = hybrid.get_state()
    return {**written, "sample": base["sample"], "components": tuple(
        steered["components"][i] if i in phi.models else s
        for i, s in enumerate(written["components"]))}, k + steps


def identified_rest(execution, *, eps: float = 1e-6, tol: float = 1e-11,
                    rest_tol: float = 1e-9, max_iterations: int = 8,
                    **identify_options) -> tuple[IdentifiedMap, np.ndarray]:
    """``(map, rest state)`` of a prepared execution with components whose state cannot be
    read, from its current state: identify them there (`identify`), find the rest state of
    the map with their models (`rest_state`), and, while a component is not at its operating
    point there (its model's state or inputs moved by more than ``rest_tol``, relative),
    steer it to the rest found and identify it again. The models of the map returned are
    those at the rest state.

    Raises
    ------
    LinearizationError
        If a component is still not at rest after ``max_iterations`` identifications (naming
        it and how far), or as `identify` and `rest_state` do.
    """
    real = execution.algorithm
    units = _opaque_units(real)
    base, k = real.get_state(), execution.step_index
    start, h = real.start, real.step_size
    offsets: dict = {}
    for iteration in range(1, max_iterations + 1):
        given = _real_step(real, base, k, units)
        models = {i: identify(real.units[i].component, base["components"][i], given[i],
                              lambda j, k=k: start + (k + j) * h, h, **identify_options)
                  for i in units}
        phi = IdentifiedMap(execution, base, k, models)
        x = rest_state(phi, phi.state(), tol=tol, eps=eps)
        offsets = phi.offsets(x)
        if all(a <= rest_tol and b <= rest_tol for a, b in offsets.values()):
            for m in models.values():
                m.iterations = iteration
            return phi, x
        base, k = _steer(phi, base, k, x)
    far = max(offsets, key=lambda i: max(offsets[i]))
    raise LinearizationError(
        f"component {_what(real.units[far].component)} is not at rest after "
        f"{max_iterations} identifications (its state and inputs still move by "
        f"{offsets[far][0]:.3g} and {offsets[far][1]:.3g}, relative): start the system nearer "
        f"its rest state, or let it settle first")


def execution_map(execution, *, settle_steps: int = 0, eps: float = 1e-6,
                  tol: float = 1e-11, **identify_options):
    """``(map, x0)`` of an execution (not yet prepared): an `ExecutionMap` and the guess of its
    rest state (the start, or the state after ``settle_steps`` macro steps) when every
    component's state can be read; else an `IdentifiedMap` and its rest state
    (`identified_rest`, from the state after ``settle_steps``). The map's ``finish`` finishes
    the execution.

    Raises
    ------
    StateError
        A component that cannot save and restore its state (`check_state_access`).
    """
    from .errors import ConfigurationError
    check_state_access(execution.system.components.values())
    if not 0 <= settle_steps <= execution.n_steps:
        raise ConfigurationError(f"settling {settle_steps} steps: expected 0 to the system's "
                                 f"run of {execution.n_steps} steps (raise its stop time)")
    try:
        phi = ExecutionMap(execution)
    except StateError:
        phi = None        # a state that cannot be read (or saved: refused below)
    if phi is not None:
        if settle_steps:
            try:
                _settle(execution, settle_steps)
            except BaseException:
                phi.finish()
                raise
        return phi, phi.state()
    try:
        _opaque_units(execution.algorithm)      # refuses a state that cannot be saved
        if settle_steps:
            _settle(execution, settle_steps)
        return identified_rest(execution, eps=eps, tol=tol, **identify_options)
    except BaseException:
        try:
            execution.finish()
        except Exception:
            pass
        raise


def _settle(execution, steps: int) -> None:
    status = execution.advance(steps)
    if status not in (None, "complete"):
        raise LinearizationError(f"the run to settle stopped: {status}")


def execution_linearization(execution, *, settle_steps: int = 0, k: int = 24,
                            eps: float = 1e-6, tol: float = 1e-11,
                            **identify_options) -> Linearization:
    """The linearization of an execution (not yet prepared; finished on return) about the rest
    state nearest its start (or its state after ``settle_steps`` macro steps): exactly as
    `linearize` on its `ExecutionMap` when every component's state can be read, else with the
    components whose state cannot be read identified (`execution_map`; `Linearization.
    identified` describes their models)."""
    phi, x0 = execution_map(execution, settle_steps=settle_steps, eps=eps, tol=tol,
                            **identify_options)
    try:
        lin = linearize(phi, x0, k=k, eps=eps, tol=tol)
        lin.identified = [m.as_dict() for m in getattr(phi, "models", {}).values()]
        return lin
    finally:
        phi.finish()


def system_linearization(system, *, settle: float = 0.0, k: int = 24, eps: float = 1e-6,
                         tol: float = 1e-11, **identify_options) -> Linearization:
    """The linearization of a `System` about the rest state nearest its start (or its state
    after ``settle`` seconds of its own run): see `execution_linearization`. Its components
    may be any (FMI 2.0 or 3.0 FMUs, in-process blocks), provided each can save and restore
    its state."""
    from .execution import Execution
    steps = round(settle / system.step)
    return execution_linearization(Execution(system, loop="python"), settle_steps=steps, k=k,
                                   eps=eps, tol=tol, **identify_options)

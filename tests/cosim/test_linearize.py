"""The linearization of a macro-step map (cosim/linearize.py) against systems whose spectrum is
known in closed form: a scalar loop closed through a delay line of D steps,
``x_k+1 = a x_k - g x_k-D``, whose characteristic polynomial is ``z^(D+1) - a z^D + g``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wavecosim.cosim.linearize import (LinearizationError, Segment, jacobian, linearize,
                                       rest_state)


class DelayedLoop:
    """``x' = f(x) - g (x_delayed - r)`` with a line of the last D values of x (oldest first);
    ``f(x) = a x + c sin(x - r) + (1 - a) r`` is nonlinear but has the rest state x = r."""

    def __init__(self, a, g, D, r=0.3, c=0.0, h=1e-3):
        self.a, self.g, self.D, self.r, self.c, self.step = a, g, D, r, c, h
        self.layout = [Segment("plant", "x", 1)] + (
            [Segment("x -> u", "line", D, shift=True, reads=(0,))] if D else [])
        self.calls = 0

    def state(self):
        return np.full(1 + self.D, 0.0)

    def advance(self, x):
        self.calls += 1
        a, g, r, c = self.a, self.g, self.r, self.c
        now = x[0]
        delayed = x[1] if self.D else now
        new = a * now + c * math.sin(now - r) + (1 - a) * r - g * (delayed - r)
        return np.concatenate([[new], x[2:], [now]]) if self.D else np.array([new])

    def roots(self):
        a = self.a + self.c            # d/dx of f at the rest state
        return np.roots([1.0, -a] + [0.0] * (self.D - 1) + [self.g]) if self.D else \
            np.array([a - self.g])


@pytest.mark.parametrize("a, g, D", [(0.9, 0.05, 1), (0.99, 0.02, 30), (0.99, 0.2, 30),
                                     (0.5, 0.6, 0), (0.999, 0.01, 500)])
def test_spectral_radius_equals_the_characteristic_roots(a, g, D):
    """rho of the sparse, structured Jacobian equals the largest root magnitude of the characteristic polynomial to 1e-8, and the
    dominant frequency its argument / (2 pi h) to 1e-6 Hz."""
    loop = DelayedLoop(a, g, D, c=0.02)
    lin = linearize(loop)
    roots = loop.roots()
    top = roots[np.argmax(np.abs(roots))]
    assert abs(lin.rho - abs(top)) < 1e-8
    assert abs(lin.frequency - abs(np.angle(top)) / (2 * math.pi * loop.step)) < 1e-6
    assert lin.growth_rate == pytest.approx(math.log(abs(top)) / loop.step, abs=1e-5)
    assert lin.size == 1 + D
    assert lin.verdict == ("converges" if abs(top) < 1 else "diverges")


def test_the_jacobian_needs_two_steps_per_acting_entry_whatever_the_delay():
    """Only the component's entry and the one read entry of the line are differenced: 4 calls
    of the map for D = 200 (a full Jacobian would take 402)."""
    loop = DelayedLoop(0.99, 0.02, 200)
    A = jacobian(loop, np.full(201, 0.3))
    assert loop.calls == 4
    dense = A.toarray()
    assert dense[0, 0] == pytest.approx(0.99, abs=1e-9) and dense[0, 1] == pytest.approx(-0.02)
    assert dense[200, 0] == pytest.approx(1.0, abs=1e-9) and all(dense[i, i + 1] == 1.0 for i in range(1, 200))
    assert np.count_nonzero(dense) == 2 + 199 + 1     # the loop, the shift, the push


def test_rest_state_found_by_newton_from_afar():
    """The nonlinear loop's rest state x = r = 0.3, from every entry at 0: to 1e-11."""
    loop = DelayedLoop(0.9, 0.05, 10, c=0.05)
    x = rest_state(loop, np.zeros(11))
    assert np.max(np.abs(x - 0.3)) < 1e-11


def test_no_rest_state_is_a_clear_error():
    """A map without a fixed point (x' = x + 1) is refused naming the residual."""
    class Drift(DelayedLoop):
        def advance(self, x):
            return x + 1.0
    with pytest.raises(LinearizationError, match=r"no rest state: Newton's residual"):
        rest_state(Drift(0.9, 0.0, 0), np.zeros(1), max_iter=3)


@pytest.mark.parametrize("a, g, D", [(0.9, 0.05, 1), (0.99, 0.02, 30), (0.99, 0.2, 30),
                                     (0.999, 0.01, 500), (0.999, 0.05, 400)])
def test_unstable_modes_counts_the_roots_outside_the_circle(a, g, D):
    """The argument-principle count of eigenvalues outside |z| = 1 + 1e-5 equals the count of
    characteristic roots outside it (numpy.roots), for stable and unstable loops up to 500
    steps of delay."""
    from wavecosim.cosim.linearize import unstable_modes
    loop = DelayedLoop(a, g, D, c=0.02)
    x = rest_state(loop, np.zeros(1 + D))
    expected = int(np.sum(np.abs(loop.roots()) > 1 + 1e-5))
    assert unstable_modes(jacobian(loop, x), loop.layout) == expected


def test_a_system_with_delay_components_linearizes_like_one_with_delay_lines(tmp_path):
    """examples/wave-explicit.toml (Section VI, 6 ms on the master's delay lines) and the same
    system with the two delays as delay components, each direction 60 samples as on the lines:
    C#1 -> C#2 5.9 ms plus the step the component takes; C#2 -> C#1 5.8 ms plus that step plus
    the one sample C#1 waits, as it steps before the component (Gauss-Seidel order c1, d1, c2,
    d2, plant). A delay component's state is its line oldest first (no ring index for the
    differences to perturb, which made its Jacobian garbage: rho 0 with 24 "neutral" modes).
    Both spectral radii agree to 1e-6 (measured: 6e-8; with 5.9 ms back, 61 samples, they
    differ by 3e-6) and do not depend on the difference step (1e-6 vs 1e-7) to 1e-7."""
    import warnings
    from pathlib import Path
    from wavecosim.cosim.app.system.scenarios import inprocess_component_types
    from wavecosim.cosim.execution import Execution
    from wavecosim.cosim.linearize import ExecutionMap, linearize
    from wavecosim.cosim.scenario_file import load_scenario_file
    example = Path(__file__).parents[2] / "examples" / "wave-explicit.toml"
    text = example.read_text()
    head = text[:text.index("# the delayed link, wave variables only")]
    head = head.replace('T_d = 0.006\n', 'T_d = 0.006\nT_dout = 0.0059\nT_dback = 0.0058\n'
                        ).replace('order = ["c1", "c2", "plant"]',
                                  'order = ["c1", "d1", "c2", "d2", "plant"]')
    blocks = "".join(f'[components.{d}]\ntype = "delay"\n[components.{d}.parameters]\n'
                     f'T_d = {{ param = "{p}" }}\n' for d, p in (("d1", "T_dout"),
                                                               ("d2", "T_dback")))
    links = "".join(f'[[connections]]\nfrom = "{a}"\nto = "{b}"\n' for a, b in (
        ("c1.u_v[1]", "d1.u[1]"), ("d1.y[1]", "c2.u_2[1]"),
        ("c2.v_2[1]", "d2.u[1]"), ("d2.y[1]", "c1.v_v[1]")))
    (tmp_path / "blocks.toml").write_text(head + blocks + links)
    rho = {}
    for name, path in (("lines", example), ("blocks", tmp_path / "blocks.toml")):
        loaded = load_scenario_file(path, types=inprocess_component_types())
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")        # d2 -> c1 is read before d2 steps: known
            phi = ExecutionMap(Execution(loaded.system))
        rho[name] = [linearize(phi, eps=eps).rho_modes for eps in (1e-6, 1e-7)]
        phi.execution.finish()
    assert rho["blocks"][0] == pytest.approx(rho["lines"][0], rel=1e-6)
    assert rho["blocks"][0] == pytest.approx(0.999, abs=1e-4)       # -10 1/s at h = 0.1 ms
    for name in rho:
        assert rho[name][0] == pytest.approx(rho[name][1], rel=1e-7)


def _rotation(r, theta):
    c, s = math.cos(theta), math.sin(theta)
    return r * np.array([[c, -s], [s, c]])


class ModesAndDelayedLoop:
    """A map of ``5 + D`` entries whose spectrum is known in closed form, to put the state past
    `DENSE_LIMIT` with a real delay loop in it.

    * ``modes`` (24 entries): twelve decoupled 2 x 2 blocks ``r_j R(theta_j)`` about the rest
      value ``m*``, eigenvalues ``r_j exp(+-i theta_j)``, ``r_j = 1.30 + 0.02 j``,
      ``theta_j = 2 pi (10 + 7 j) h`` rad (j = 0..11: 10 to 87 Hz at ``h``);
    * ``y`` (1 entry) closed through a delay line of D entries (oldest first, its oldest read):
      ``y' - y* = 0.5 (y - y*) - 0.3 (y_(k-D) - y*) + 0.1 (m_0 - m*_0)``. The modes do not
      read ``y`` or the line, so ``A`` is block triangular: its eigenvalues are those of the
      modes and the roots of ``z^D (z - 0.5) + 0.3``, all inside the unit circle by Rouche
      (on ``|z| = 1``, ``|z^D (z - 0.5)| >= 0.5 > 0.3``), hugging it for long lines.

    The rest state ``(m*, y*, y* ...)`` is not zero, so Newton has one step to take (the map is
    affine: its difference Jacobian is exact to rounding).
    """

    R = [1.30 + 0.02 * j for j in range(12)]

    def __init__(self, D, h=1e-4):
        self.D, self.step = D, h
        self.theta = [2 * math.pi * (10 + 7 * j) * h for j in range(12)]
        self.C = np.zeros((24, 24))
        for j, (r, th) in enumerate(zip(self.R, self.theta)):
            self.C[2 * j:2 * j + 2, 2 * j:2 * j + 2] = _rotation(r, th)
        self.m_rest = np.linspace(-1.0, 1.0, 24)
        self.y_rest = 0.25
        self.layout = [Segment("modes", "m", 24), Segment("loop", "y", 1),
                       Segment("loop.y -> loop.u", "delay line", D, shift=True, reads=(0,))]

    def state(self):
        return np.zeros(25 + self.D)

    def rest(self):
        return np.concatenate([self.m_rest, np.full(1 + self.D, self.y_rest)])

    def advance(self, x):
        m, y, line = x[:24] - self.m_rest, x[24] - self.y_rest, x[25:] - self.y_rest
        y_new = 0.5 * y - 0.3 * line[0] + 0.1 * m[0]
        return np.concatenate([self.C @ m + self.m_rest, [y_new + self.y_rest],
                               x[26:], [x[24]]])

    def largest(self, k):
        """The k eigenvalues of largest magnitude, in closed form (conjugate pairs)."""
        ev = [r * np.exp(s * 1j * th) for r, th in zip(self.R, self.theta) for s in (1, -1)]
        return sorted(ev, key=lambda z: (-abs(z), -z.imag))[:k]


def _by_magnitude_then_sign(ev):
    return sorted(ev, key=lambda z: (-round(abs(z), 9), -z.imag))


def test_past_the_dense_limit_the_sparse_spectrum_equals_the_closed_form_and_the_dense_twin():
    """A state of DENSE_LIMIT + 125 entries (a delay line of DENSE_LIMIT + 100) takes the
    sparse eigenvalue path (ARPACK), a twin with a 100-entry line the dense one; both give the
    closed-form spectrum of `ModesAndDelayedLoop`: the rest state to 1e-11, the 8 largest
    eigenvalues to 1e-8 (ARPACK's tolerance is 1e-10 relative), hence rho = 1.52 and the growth
    rate ln(1.52)/h and frequency 87 Hz of the dominant pair to the same digits; and the
    argument-principle count of growing modes (`unstable_modes`) is exactly the 24 of the modes
    block, none from the delay loop (Rouche), on the long line as on the short one.

    The modes are placed well outside the loop's roots (0.9996 for the long line against 1.30)
    because ARPACK converges only on a separated spectrum: a long delay loop's roots crowd just
    inside the unit circle."""
    from wavecosim.cosim.linearize import DENSE_LIMIT, unstable_modes
    results = {}
    for D in (100, DENSE_LIMIT + 100):
        loop = ModesAndDelayedLoop(D)
        lin = linearize(loop)
        assert lin.size == 25 + D
        assert np.max(np.abs(lin.rest - loop.rest())) < 1e-11
        got = _by_magnitude_then_sign(lin.eigenvalues)
        want = loop.largest(8)
        assert np.max(np.abs(np.array(got) - np.array(want))) < 1e-8, (D, got, want)
        assert lin.rho == pytest.approx(1.52, abs=1e-8) and lin.neutral_modes == 0
        assert lin.growth_rate == pytest.approx(math.log(1.52) / loop.step, rel=1e-8)
        assert lin.frequency == pytest.approx(87.0, rel=1e-8)
        assert lin.verdict == "diverges"
        assert unstable_modes(jacobian(loop, lin.rest), loop.layout) == 24
        results[D] = got
    assert lin.size > DENSE_LIMIT
    assert np.max(np.abs(np.array(results[100]) - np.array(results[DENSE_LIMIT + 100]))) < 1e-8


def _slow_cluster(seed: int, eps: float = 1e-2, S: int = 40, lines: int = 3):
    """A core of 28 entries with the spectrum of a redundant robot's loop at a small step: 4
    eigenvalues exactly at 1 (neutral: a family of rest states), two growing slowly (1 + 3e-5,
    1 + 2e-4), 12 slow decays from 1 - 1e-5 to 1 - 3e-3, 10 fast ones; in a random basis, and
    closed through three delay lines of S steps (each pushes a random row of the core, scaled
    by ``eps``, and feeds back only the non-neutral eigen-directions, so the 4 stay at 1)."""
    from scipy import sparse
    from wavecosim.cosim.linearize import Segment
    rng = np.random.default_rng(seed)
    lam = np.concatenate([np.ones(4), [1 + 3e-5, 1 + 2e-4], 1 - np.geomspace(1e-5, 3e-3, 12),
                          rng.uniform(0.3, 0.9, 10)])
    nc = len(lam)
    V = rng.normal(size=(nc, nc))
    A = np.zeros((nc + lines * S, nc + lines * S))
    A[:nc, :nc] = V @ np.diag(lam) @ np.linalg.inv(V)
    layout = [Segment("core", "state", nc)]
    for k in range(lines):
        start = nc + k * S
        for i in range(1, S):
            A[start + i - 1, start + i] = 1.0                # one place older
        A[start + S - 1, :nc] = eps * rng.normal(size=nc)     # the push
        A[:nc, start] = eps * (V[:, 4:] @ rng.normal(size=nc - 4))   # the oldest read back
        layout.append(Segment(f"line {k}", "delay line", S, shift=True, reads=(0,)))
    return sparse.csr_matrix(A), layout


@pytest.mark.parametrize("seed", range(8))
def test_unstable_modes_with_neutral_and_slow_modes_crowding_z_1(seed):
    """A loop whose spectrum crowds z = 1 (4 neutral modes exactly there, slow growing and
    decaying modes within 1e-5 to 3e-3 of it, as a redundant robot's null space and
    self-motion give): the argument-principle count equals the count of the dense spectrum's
    eigenvalues outside |z| = 1 + 1e-5 (1 to 4 of them, the seeds' couplings moving the two
    slow growing modes), the 4 neutral ones not counted. The contour's uniform samples alone
    (about 6e-3 rad apart, against distances of 1e-5) missed two of seed 0's four growing
    modes, taking the turns of the phase near z = 1 for none: the samples are now graded about
    z = 1 and about the core's eigenvalues near the circle."""
    from wavecosim.cosim.linearize import unstable_modes
    A, layout = _slow_cluster(seed)
    ev = np.linalg.eigvals(A.toarray())
    assert np.sum(np.abs(ev - 1) < 1e-9) == 4                   # the neutral modes stay
    assert np.min(np.abs(np.abs(ev) - (1 + 1e-5))) > 1e-7       # the count is well defined
    expected = int(np.sum(np.abs(ev) > 1 + 1e-5))
    assert 1 <= expected <= 4
    assert unstable_modes(A, layout) == expected

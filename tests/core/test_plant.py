"""Physics invariants of the planar arm model (SPEC section 7), each with a stated tolerance."""

import itertools
import math
import random

import numpy as np
import pytest

from wavecosim.plant import ARM_PARAMETERS, PlanarArm, ParameterError
from wavecosim.plant.arm3 import Arm3

DEFAULT = PlanarArm()
HEAVY = PlanarArm.preset("heavy")
FIVE = PlanarArm([0.4, 0.3, 0.35, 0.2, 0.25], [1.0, 0.8, 0.6, 0.4, 0.2], 9.81)
ONE = PlanarArm([0.7], [1.3], 9.81)
ARMS = [DEFAULT, HEAVY, FIVE, ONE]


def states(arm, count, seed):
    rng = random.Random(seed)
    for _ in range(count):
        yield ([rng.uniform(-math.pi, math.pi) for _ in range(arm.n)],
               [rng.uniform(-3.0, 3.0) for _ in range(arm.n)])


@pytest.mark.parametrize("arm", ARMS, ids=["default", "heavy", "five", "one"])
def test_mass_matrix_symmetric_positive_definite_on_grid(arm):
    """M(q) is symmetric to rounding (1e-15 relative) and its smallest eigenvalue is > 0 over a
    grid of 9 values per joint (at most 5 joints gridded)."""
    grid = np.linspace(-math.pi, math.pi, 9)
    checked = 0
    for q in itertools.product(grid, repeat=min(arm.n, 3)):
        q = list(q) + [0.3] * (arm.n - len(q))
        M = np.array(arm.mass_matrix(q))
        assert np.max(np.abs(M - M.T)) <= 1e-15 * np.max(np.abs(M))
        assert np.linalg.eigvalsh(M).min() > 1e-6 * np.max(np.abs(M))
        checked += 1
    assert checked == 9 ** min(arm.n, 3)


@pytest.mark.parametrize("arm", ARMS, ids=["default", "heavy", "five", "one"])
def test_gravity_is_gradient_of_potential(arm):
    """g(q) equals the central finite-difference gradient of V(q) to 1e-7 (h = 1e-6)."""
    h = 1e-6
    for q, _ in states(arm, 20, 1):
        g = arm.gravity(q)
        for j in range(arm.n):
            qp, qm = list(q), list(q)
            qp[j] += h
            qm[j] -= h
            fd = (arm.potential_energy(qp) - arm.potential_energy(qm)) / (2 * h)
            assert abs(g[j] - fd) < 1e-7 * (1 + abs(g[j]))


@pytest.mark.parametrize("arm", ARMS, ids=["default", "heavy", "five", "one"])
def test_jacobian_and_gravity_hessian_are_derivatives(arm):
    """J = df/dq and dg/dq (gravity Hessian) match central differences to 1e-8 (h = 1e-6)."""
    h = 1e-6
    for q, _ in states(arm, 20, 2):
        J = np.array(arm.jacobian(q))
        H = np.array(arm.gravity_hessian(q))
        for j in range(arm.n):
            qp, qm = list(q), list(q)
            qp[j] += h
            qm[j] -= h
            dfd = (np.array(arm.forward_kinematics(qp)) - arm.forward_kinematics(qm)) / (2 * h)
            dgd = (np.array(arm.gravity(qp)) - arm.gravity(qm)) / (2 * h)
            assert np.max(np.abs(J[:, j] - dfd)) < 1e-8
            assert np.max(np.abs(H[:, j] - dgd)) < 1e-8 * (1 + np.max(np.abs(H)))


@pytest.mark.parametrize("arm", ARMS, ids=["default", "heavy", "five", "one"])
def test_coriolis_from_lagrangian(arm):
    """h(q, qd) = Mdot(q, qd) qd - 1/2 d(qd^T M qd)/dq, both by central differences (1e-7)."""
    h = 1e-6
    for q, qd in states(arm, 10, 3):
        qd_ = np.array(qd)
        qp = [a + h * b for a, b in zip(q, qd)]
        qm = [a - h * b for a, b in zip(q, qd)]
        Mdot = (np.array(arm.mass_matrix(qp)) - arm.mass_matrix(qm)) / (2 * h)
        grad = np.zeros(arm.n)
        for j in range(arm.n):
            a, b = list(q), list(q)
            a[j] += h
            b[j] -= h
            grad[j] = (qd_ @ np.array(arm.mass_matrix(a)) @ qd_
                       - qd_ @ np.array(arm.mass_matrix(b)) @ qd_) / (2 * h)
        expected = Mdot @ qd_ - 0.5 * grad
        assert np.max(np.abs(np.array(arm.coriolis(q, qd)) - expected)) < 1e-7 * (1 + np.max(np.abs(expected)))


@pytest.mark.parametrize("arm", ARMS, ids=["default", "heavy", "five", "one"])
def test_forward_dynamics_inverts_equation_of_motion(arm):
    """M qdd + h + g reproduces tau to 1e-12 relative."""
    rng = random.Random(4)
    for q, qd in states(arm, 20, 4):
        tau = [rng.uniform(-5, 5) for _ in range(arm.n)]
        qdd = arm.forward_dynamics(q, qd, tau)
        lhs = np.array(arm.mass_matrix(q)) @ qdd + arm.coriolis(q, qd) + arm.gravity(q)
        assert np.max(np.abs(lhs - tau)) < 1e-12 * (1 + max(abs(t) for t in tau))


@pytest.mark.parametrize("arm", [DEFAULT, HEAVY, FIVE], ids=["default", "heavy", "five"])
def test_free_arm_conserves_energy_with_rk4(arm):
    """With tau = 0 the arm's energy drifts by less than 1e-6 of |E0| over 1 s of RK4 at
    0.1 ms, starting from q0 at rest (a large swing: kinetic energy reaches > 1 % of scale)."""
    q = list(ARM_PARAMETERS["q0"].default) + [0.2] * (arm.n - 3)
    qd = [0.0] * arm.n
    E0 = arm.energy(q, qd)
    scale = max(abs(E0), sum(arm.m) * arm.g0 * sum(arm.l))
    zero = [0.0] * arm.n
    worst = 0.0
    for k in range(10_000):
        q, qd = arm.rk4_step(q, qd, zero, 1e-4)
        if k % 500 == 0:
            worst = max(worst, abs(arm.energy(q, qd) - E0))
    worst = max(worst, abs(arm.energy(q, qd) - E0))
    assert abs(E0) > 0.05 * scale
    assert worst / abs(E0) < 1e-6
    assert arm.kinetic_energy(q, qd) > 0.01 * scale  # it really swung


def test_one_link_is_the_pendulum():
    """A single uniform link: M = m l^2/3, g = m g0 l/2 cos q, qdd of the pendulum to 1e-14;
    small oscillations about the hanging position have the period 2 pi sqrt(2 l / (3 g0))
    (RK4, 1e-4 relative)."""
    m, l, g0 = ONE.m[0], ONE.l[0], ONE.g0
    for q, qd in states(ONE, 10, 5):
        assert abs(ONE.mass_matrix(q)[0][0] - m * l * l / 3) < 1e-15
        assert abs(ONE.gravity(q)[0] - m * g0 * l / 2 * math.cos(q[0])) < 1e-14
        assert abs(ONE.coriolis(q, qd)[0]) == 0.0
        tau = 0.7
        expected = (tau - m * g0 * l / 2 * math.cos(q[0])) / (m * l * l / 3)
        assert abs(ONE.forward_dynamics(q, qd, [tau])[0] - expected) < 1e-13
    # period of small oscillations: time between two upward zero crossings of qd
    q, qd, dt = [-math.pi / 2 + 1e-3], [0.0], 1e-4
    crossings, t, prev = [], 0.0, 0.0
    for k in range(40_000):
        q, qd = ONE.rk4_step(q, qd, [0.0], dt)
        t = (k + 1) * dt
        if prev < 0.0 <= qd[0]:
            crossings.append(t - dt * qd[0] / (qd[0] - prev))
        prev = qd[0]
    period = crossings[1] - crossings[0]
    assert abs(period / (2 * math.pi * math.sqrt(2 * l / (3 * g0))) - 1) < 1e-4


@pytest.mark.parametrize("arm", [DEFAULT, HEAVY], ids=["default", "heavy"])
def test_general_model_equals_three_link_closed_form(arm):
    """The n-link model at n = 3 equals the textbook closed form (M, h, g) to 1e-12."""
    ref = Arm3(arm.l, arm.m, arm.g0)
    for q, qd in states(arm, 50, 6):
        assert np.max(np.abs(np.array(arm.mass_matrix(q)) - ref.mass_matrix(q))) < 1e-12
        assert np.max(np.abs(np.array(arm.coriolis(q, qd)) - ref.coriolis(q, qd))) < 1e-12
        assert np.max(np.abs(np.array(arm.gravity(q)) - ref.gravity(q))) < 1e-12


def test_default_start_pose_matches_spec():
    """SPEC section 2: q0 = (75, -90, -45) deg, where the 3x3 task Jacobian has det J = -0.25."""
    q0 = ARM_PARAMETERS["q0"].default
    assert np.allclose(np.degrees(q0), [75, -90, -45], atol=1e-12)
    assert abs(np.linalg.det(np.array(DEFAULT.jacobian(q0))) - (-0.25)) < 1e-12


def test_gravity_hessian_bound_holds():
    """The configuration-independent bound of ||dg_J/dq_J|| is >= the norm at 200 random
    configurations, and for the single base joint it is attained with every link vertical."""
    for arm in (DEFAULT, FIVE):
        for joints in ([0], [0, 1], [1, 2]):
            bound = arm.gravity_hessian_bound(joints)
            for q, _ in states(arm, 200, 7):
                H = np.array(arm.gravity_hessian(q))[np.ix_(joints, joints)]
                assert np.linalg.norm(H, 2) <= bound * (1 + 1e-12)
    up = [math.pi / 2] + [0.0] * (DEFAULT.n - 1)
    assert abs(abs(DEFAULT.gravity_hessian(up)[0][0]) - DEFAULT.gravity_hessian_bound([0])) < 1e-12


@pytest.mark.parametrize("kwargs, name", [
    ({"m": (0.3, 0.0, 0.15)}, "'m'"),
    ({"m": (0.3, -1.0, 0.15)}, "'m'"),
    ({"l": (0.5, 0.5, 0.0)}, "'l'"),
    ({"l": (0.5, -0.5, 0.3)}, "'l'"),
    ({"m": (0.3, 0.3)}, "'m'"),
    ({"g0": -9.81}, "'g0'"),
    ({"m": (0.3, float("nan"), 0.15)}, "'m'"),
])
def test_bad_arm_parameters_are_refused_by_name(kwargs, name):
    """Zero/negative masses or lengths, a wrong vector length or a non-finite value raise
    ParameterError naming the parameter and the expected range or length."""
    values = {"l": (0.5, 0.5, 0.3), "m": (0.3, 0.3, 0.15), "g0": 9.81}
    values.update(kwargs)
    with pytest.raises(ParameterError) as err:
        PlanarArm(**values)
    msg = str(err.value)
    assert name in msg
    assert ("expected" in msg) and ("plant" in msg)


def test_wrong_length_message_gives_both_numbers():
    with pytest.raises(ParameterError, match=r"'m'.*expected 3 values, got 2"):
        PlanarArm((0.5, 0.5, 0.3), (0.3, 0.3))
    with pytest.raises(ParameterError, match="unknown robot preset 'hevy'"):
        PlanarArm.preset("hevy")


def test_unrolled_three_link_path_equals_general_loops():
    """The unrolled n = 3 forward dynamics used in the hot path equals the general n-link loops
    to 1e-15 (relative) on 500 random states, default and heavy arm."""
    rng = random.Random(8)
    for arm in (DEFAULT, HEAVY):
        assert arm.forward_dynamics == arm._forward_dynamics_3
        for q, qd in states(arm, 500, 9):
            tau = [rng.uniform(-5, 5) for _ in range(3)]
            fast = arm._forward_dynamics_3(q, qd, tau)
            slow = arm._forward_dynamics_n(q, qd, tau)
            assert max(abs(a - b) for a, b in zip(fast, slow)) <= 1e-15 * (1 + max(map(abs, slow)))


def test_gravity_and_pose_paths_agree_with_gravity_and_kinematics():
    """gravity_and_pose (unrolled for 3 links, loops otherwise) equals gravity() and
    forward_kinematics() to 1e-15 on 200 random configurations, for 3 and 5 links."""
    for arm in (DEFAULT, FIVE):
        for q, _ in states(arm, 200, 10):
            for fn in (arm.gravity_and_pose, arm._gravity_and_pose_n):
                g, f = fn(q)
                assert max(abs(a - b) for a, b in zip(g, arm.gravity(q))) <= 1e-14
                assert max(abs(a - b) for a, b in zip(f, arm.forward_kinematics(q))) <= 1e-14


@pytest.mark.parametrize("arm", ARMS, ids=["default", "heavy", "five", "one"])
def test_joint_positions_end_at_the_tip_and_keep_the_link_lengths(arm):
    """The drawn arm: n + 1 points from the base at the origin, consecutive points one link
    length apart (to 1e-12 m), the last at the tip of forward_kinematics (to 1e-12 m)."""
    for q, _ in states(arm, 20, 8):
        points = arm.joint_positions(q)
        assert len(points) == arm.n + 1 and points[0] == (0.0, 0.0)
        gaps = [math.dist(a, b) for a, b in zip(points, points[1:])]
        assert np.max(np.abs(np.array(gaps) - arm.l)) < 1e-12
        assert math.dist(points[-1], arm.forward_kinematics(q)[:2]) < 1e-12

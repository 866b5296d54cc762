"""The environments of SPEC 8 and the arm under a tip wrench: forces with numbers, the
unilateral wall, energy conservation of the arm in contact with a lossless wall, the held
wrench's statics, the port energy, and the law (3) equilibrium against its closed form."""

from __future__ import annotations

import math

import pytest

from wavecosim.controllers.contact import compliance_rest_pose
from wavecosim.fmus.blocks import BLOCKS, resolve
from wavecosim.plant import (Environment, Hand, ParameterError, PlanarArm, PortEnergy, Wall,
                             environment_from, rk4_step_with_wrench)
from wavecosim.plant.tip_wrench import pose_and_twist, tip_twist


def test_wall_pushes_along_its_normal_only_inside_and_never_pulls():
    """k_w = 1e4 N/m, 1 mm inside: 10 N along n; outside nothing; a tip leaving fast enough
    (c_w d_dot < -k_w d) feels no pull; friction opposes the tangential velocity only."""
    w = Wall((1.0, 0.0), (-2.0, 0.0), 1e4, c_w=50.0, c_t=3.0)     # normal normalized to -x
    assert w.wrench((1.001, 0.3, 0.0), (0.0, 0.0, 0.0)) == pytest.approx([-10.0, 0.0, 0.0],
                                                                        rel=1e-12)
    assert w.wrench((0.999, 0.3, 0.0), (5.0, 5.0, 0.0)) == [0.0, 0.0, 0.0]
    # moving out at 1 m/s: k d + c_w d_dot = 10 - 50 < 0: no force along n, only friction
    assert w.wrench((1.001, 0.3, 0.0), (-1.0, 2.0, 0.0)) == pytest.approx([0.0, -6.0, 0.0])
    # moving in at 0.1 m/s: 10 + 5 N along n
    assert w.wrench((1.001, 0.0, 0.0), (0.1, 0.0, 0.0))[0] == pytest.approx(-15.0)
    assert w.potential((1.002, 0.0, 0.0)) == pytest.approx(0.5 * 1e4 * 0.002 ** 2)
    assert w.potential((0.9, 0.0, 0.0)) == 0.0


def test_hand_and_sum():
    """The hand is a spring-damper per axis; an environment sums its elements."""
    h = Hand((100.0, 200.0, 10.0), (1.0, 2.0, 0.5), (0.5, 0.1, 0.2))
    assert h.wrench((0.6, 0.0, 0.0), (1.0, 1.0, 2.0)) == pytest.approx([-11.0, 18.0, 1.0])
    env = Environment([h, Wall((0.55, 0.0), (-1.0, 0.0), 1000.0)])
    assert env.wrench((0.6, 0.0, 0.0), (0.0, 0.0, 0.0)) == pytest.approx([-60.0, 20.0, 2.0])
    assert env.potential((0.6, 0.0, 0.0)) == pytest.approx(
        0.5 * (100 * 0.01 + 200 * 0.01 + 10 * 0.04) + 0.5 * 1000 * 0.05 ** 2)


@pytest.mark.parametrize("name, value, expected", [
    ("k_w", -5.0, "k_w"), ("wall_normal", (0.0, 0.0), "nonzero"), ("c_h", (1.0, -1.0, 0.0), "c_h")])
def test_bad_environment_parameters_name_the_offender(name, value, expected):
    """Out of range or degenerate values are refused naming the parameter and what it must be."""
    with pytest.raises(ParameterError) as err:
        environment_from({**resolve({}), name: value})
    with pytest.raises(ParameterError, match=name):
        resolve({name: value})          # also when the scenario is resolved
    assert err.value.parameter == name and expected in str(err.value)
    if name == "k_w":
        assert "0 <= k_w <= 1e+09" in str(err.value) and "-5" in str(err.value)


def test_pose_and_twist_are_those_of_the_kinematics():
    """The plant's pose output is forward_kinematics bit for bit, its twist J(q) qd."""
    arm = PlanarArm()
    q, qd = [0.3, -1.1, 0.7], [0.5, -2.0, 1.5]
    pose, twist = pose_and_twist(arm, q, qd)
    assert pose == arm.forward_kinematics(q)
    assert twist == pytest.approx(tip_twist(arm.jacobian(q), qd), abs=1e-15)


def test_held_wrench_statics_virtual_work():
    """With tau = g(q) - J(q)^T F the arm held at q stays at rest under the held tip wrench F
    (an independent check of the sign and frame of J^T F_ext)."""
    arm = PlanarArm()
    q = [1.2, -1.4, -0.6]
    F = [12.0, -7.0, 1.5]
    J = arm.jacobian(q)
    tau = [g - sum(J[a][k] * F[a] for a in range(3)) for k, g in enumerate(arm.gravity(q))]
    qn, vn = rk4_step_with_wrench(arm, q, [0.0] * 3, tau, F, None, 1e-3)
    assert max(abs(a - b) for a, b in zip(qn, q)) < 1e-14 and max(map(abs, vn)) < 1e-11


def test_arm_bouncing_on_a_lossless_wall_conserves_energy():
    """No torque, no damping: arm energy + wall energy is conserved through the contacts
    (RK4 at 0.1 ms, the wall evaluated at every stage): relative drift below 1e-6 over 0.5 s
    while the tip goes in and out of a 1e4 N/m wall."""
    arm = PlanarArm()
    q, qd = [1.3089969389957472, -1.5707963267948966, -0.7853981633974483], [0.0, 0.0, 0.0]
    x0 = arm.forward_kinematics(q)[0]
    env = Environment([Wall((x0 - 0.05, 0.0), (1.0, 0.0), 1e4)])   # the arm falls into it

    def total(q, qd):
        pose, twist = pose_and_twist(arm, q, qd)
        return arm.energy(q, qd) + env.potential(pose)

    E0, worst, contacts, inside = total(q, qd), 0.0, 0, False
    for _ in range(5000):
        q, qd = rk4_step_with_wrench(arm, q, qd, [0.0] * 3, [0.0] * 3, env.wrench, 1e-4)
        now = env.elements[0].penetration(arm.forward_kinematics(q)) > 0
        contacts += now and not inside
        inside = now
        worst = max(worst, abs(total(q, qd) - E0))
    assert contacts >= 1
    assert worst / abs(E0) < 1e-6, worst


def test_plant_block_free_space_is_the_plain_arm_bit_for_bit():
    """With no environment and a zero external wrench the plant block steps the plain RK4."""
    block = BLOCKS["plant"](resolve({}))
    arm = PlanarArm()
    block.u = [0.4, -0.2, 0.1, 0.0, 0.0, 0.0]
    q, qd = list(block.q), list(block.qd)
    for _ in range(50):
        block.step(1e-4)
        q, qd = arm.rk4_step(q, qd, [0.4, -0.2, 0.1], 1e-4)
    assert block.q == q and block.qd == qd


def test_port_energy_of_a_held_and_of_a_sampled_wrench():
    """Held: sum F_{k-1} . (r_k - r_{k-1}); in the plant: the mean of the two samples (exact
    for a spring in contact: E_env = -k d^2/2)."""
    held, mean = PortEnergy(True), PortEnergy(False)
    k = 1e4
    for d in (0.0, 0.001, 0.003, 0.002):
        F, r = (-k * d, 0.0, 0.0), (d, 0.0, 0.0)
        held.update(F, r)
        mean.update(F, r)
    assert held.E == pytest.approx(-k * (0.0 * 0.001 + 0.001 * 0.002 - 0.003 * 0.001))
    assert mean.E == pytest.approx(-0.5 * k * 0.002 ** 2, rel=1e-12)


def test_law_3_rests_at_the_closed_form_of_spec_8():
    """K_d,x = 1000 N/m against k_w = 1e4 N/m, target 2 cm inside: the tip stops
    K_d 0.02/(K_d + k_w) = 1.818 mm inside and pushes 18.18 N (to 1e-12 relative)."""
    env = Environment([Wall((0.8, 0.1), (-1.0, 0.0), 1e4)])
    r = compliance_rest_pose((1000.0, 1000.0, 100.0), (0.82, 0.1, -1.0), env.wrench)
    d = r[0] - 0.8
    assert d == pytest.approx(1000 * 0.02 / 11000, rel=1e-12)
    assert math.isclose(-env.wrench(r, (0, 0, 0))[0], 1e4 * 1000 * 0.02 / 11000, rel_tol=1e-12)
    assert round(d * 1e3, 3) == 1.818 and round(1e4 * d, 2) == 18.18
    assert r[1:] == pytest.approx([0.1, -1.0], abs=1e-15)


def test_no_reachable_rest_state_is_an_equilibrium_error_naming_the_residual():
    """Newton's method on ``u^3 - 2u + 2`` from 0 is the textbook 2-cycle 0 -> 1 -> 0 (a
    superattracting one: N'(0) = f f''/f'^2 = 0, so the difference Jacobian's rounding cannot
    shake it off): it never converges, and after the 50 iterations (an even number) it sits at
    u = 0, where the residual is 2. `newton` then raises `EquilibriumError` (an
    ArithmeticError) saying the residual, the iterations and where it started; through
    `compliance_rest_pose` the same happens when the environment's wrench makes the x-axis
    balance that cubic (the y and phi axes are plain springs), starting from the target."""
    from wavecosim.controllers.contact import EquilibriumError, newton
    with pytest.raises(EquilibriumError) as err:
        newton(lambda x: [x[0] ** 3 - 2 * x[0] + 2], [0.0])
    assert isinstance(err.value, ArithmeticError)
    assert str(err.value) == "no rest state: residual 2 after 50 Newton iterations from [0.0]"
    Kd, r_d = (1000.0, 1000.0, 100.0), [0.8, 0.1, -1.0]

    def wrench(r, rdot):
        u = r[0] - r_d[0]
        return [u ** 3 - 2 * u + 2 - Kd[0] * (r_d[0] - r[0]), 0.0, 0.0]
    with pytest.raises(EquilibriumError, match=r"^no rest state: residual 2 after 50 Newton "
                                               r"iterations from \[0\.8, 0\.1, -1\.0\]$"):
        compliance_rest_pose(Kd, r_d, wrench)


@pytest.mark.xfail(strict=True, reason="controllers.contact.newton's absolute tolerance (1e-13 N, "
                   "1e-10 N at worst) is below the rounding of k_w d from k_w = 1e7 N/m on (2.7e-10 "
                   "N there, 1.2e-7 N at 1e9), so the equilibrium against a wall in k_w's declared "
                   "range (up to 1e9) is refused with EquilibriumError, and `wavecosim run "
                   "wall-reference-no-delay --set k_w=1e9` ends in a traceback after its run")
@pytest.mark.parametrize("k_w", [1e7, 1e9])
def test_law_3_rests_at_the_closed_form_against_the_stiffest_walls_allowed(k_w):
    """k_w = 1e7 and 1e9 N/m (the top of its declared range): the closed form of SPEC 8 still
    holds, d = K_d 0.02/(K_d + k_w) inside (2e-6 and 2e-8 m), to 1e-6 relative (far above
    what the rounding of r, 1e-16 m, can move)."""
    env = Environment([Wall((0.8, 0.1), (-1.0, 0.0), k_w)])
    r = compliance_rest_pose((1000.0, 1000.0, 100.0), (0.82, 0.1, -1.0), env.wrench)
    assert r[0] - 0.8 == pytest.approx(1000 * 0.02 / (1000 + k_w), rel=1e-6)

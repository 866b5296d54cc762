"""The paper's controllers: wave identities, teleoperator statics, passivity, q2bar, (24)/(25),
state replay and parameter errors. Each test names its tolerance."""

import math
import random

import numpy as np
import pytest

from wavecosim.controllers import (CONTROL_PARAMETERS, ChannelEnergy, ComplianceController, DelayedReference,
                         QbarConvergenceError, QuasiStaticEstimate, ReferenceController,
                         WaveJointController, consistent_start, delay_samples, effective_stiffness,
                         from_waves, joint_indices, reference_law, stored_energy, to_waves,
                         wave_power)
from wavecosim.plant import ARM_PARAMETERS, ParameterError, PlanarArm

P = CONTROL_PARAMETERS.defaults()
Q0 = list(ARM_PARAMETERS["q0"].default)


def test_wave_power_identity_and_round_trip():
    """F.xd = |u|^2/2 - |v|^2/2 and from_waves(to_waves(xd, F)) = (xd, F), to 1e-12 relative,
    for 1000 random impedances and 3-vectors."""
    rng = random.Random(10)
    for _ in range(1000):
        b = 10 ** rng.uniform(-1, 3)
        xd = [rng.uniform(-10, 10) for _ in range(3)]
        F = [rng.uniform(-100, 100) for _ in range(3)]
        u, v = to_waves(b, xd, F)
        power = sum(f * x for f, x in zip(F, xd))
        scale = sum(abs(f * x) for f, x in zip(F, xd)) + 1e-300
        assert abs(wave_power(u, v) - power) <= 1e-12 * max(scale, 0.5 * sum(a * a for a in u + v))
        xd2, F2 = from_waves(b, u, v)
        assert np.allclose(xd2, xd, rtol=1e-12, atol=1e-12)
        assert np.allclose(F2, F, rtol=1e-12, atol=1e-10)


def run_teleoperator(T_d, b, K=1000.0, B=40.0, F=2.0, dt=1e-4, seconds=6.0):
    """1-DOF basic wave teleoperator: C#1's side is a virtual mass held near 0 by a PD, C#2's
    side a unit-inertia joint carrying the constant load F (m q2dd = tau_2 - F)."""
    N = delay_samples(T_d, dt)
    c2 = WaveJointController(b, K, B, dt, [0.0])
    r = math.sqrt(2 * b)
    fw, bw = [[0.0]] * N, [[0.0]] * N
    qv, qvd, Mv, Kp, Dp = 0.0, 0.0, 0.1, 200.0, 30.0
    q2, q2d_, m = 0.0, 0.0, 1.0
    energy = ChannelEnergy(dt, 0.0)
    e_min = 0.0
    for k in range(int(round(seconds / dt))):
        v_v = bw[k % N][0] if N else c2.v[0]
        tau_v2 = b * qvd - r * v_v                            # (11)
        u_v = to_waves(b, [qvd], [tau_v2])[0][0]              # (12)
        u_2 = fw[k % N][0] if N else u_v
        tau2, v2 = c2.step([q2], [q2d_], [u_2])
        if N:
            fw[k % N], bw[k % N] = [u_v], list(v2)
        e_min = min(e_min, energy.update(tau_v2 * qvd, c2.power))
        tau_v1 = -Kp * qv - Dp * qvd
        qvd += dt * (tau_v1 - tau_v2) / Mv
        qv += dt * qvd
        q2d_ += dt * (tau2[0] - F) / m
        q2 += dt * q2d_
    return qv - q2, e_min


@pytest.mark.parametrize("T_d, b", [(0.001, 10.0), (0.006, 10.0), (0.02, 50.0), (0.01, 2.0)])
def test_wave_teleoperator_static_offset(T_d, b):
    """Under a constant load F, q_v - q2 settles to (T_d/b + 1/K) F within 1e-6 rad, and the
    channel energy (starting empty) never goes below -1e-12 J."""
    F, K = 2.0, 1000.0
    offset, e_min = run_teleoperator(T_d, b, K=K, F=F)
    assert abs(offset - (T_d / b + 1 / K) * F) < 1e-6
    assert e_min > -1e-12


def wave_loop(design, seconds=0.4, T_d=0.006, b=10.0, K=1000.0, B=40.0, M_v=0.1, arm=None,
              c2_joints=(1,), r_step=(0.1, 0.0, 0.0)):
    """Straight-line loop of plant + C#1 + C#2 with the delay in two ring buffers."""
    arm = arm or PlanarArm()
    dt = 1e-4
    c1, c2 = joint_indices(c2_joints, arm.n)
    q0 = Q0 + [0.1] * (arm.n - 3)
    N = delay_samples(T_d, dt)
    cs = consistent_start(arm, q0, c1, c2, b=b, K=K, T_d=T_d, dt=dt)
    f0 = arm.forward_kinematics(q0)
    r_d = [f0[i] + r_step[i] for i in range(3)]
    C1 = ComplianceController(arm, c1, c2, design=design, Kd=P["Kd"], Dd=P["Dd"], r_d=r_d, b=b,
                              T_d=T_d, K=K, M_v=M_v, dt=dt, qv0=cs.qv, tau0=cs.tau1, u0=cs.u_v)
    C2 = WaveJointController(b, K, B, dt, cs.q2d, cs.tau2, cs.v_2)
    fw, bw = [cs.u_v] * N, [cs.v_2] * N
    q, qd = list(q0), [0.0] * arm.n
    energy = ChannelEnergy(dt, cs.E0)
    log = []
    for k in range(int(round(seconds / dt))):
        tau1, u = C1.step([q[j] for j in c1], [qd[j] for j in c1], bw[k % N])
        tau2, v = C2.step([q[j] for j in c2], [qd[j] for j in c2], fw[k % N])
        fw[k % N], bw[k % N] = u, v
        E = energy.update(C1.power, C2.power)
        log.append((E, stored_energy(dt, fw, bw)))
        tau = [0.0] * arm.n
        for i, j in enumerate(c1):
            tau[j] = tau1[i]
        for i, j in enumerate(c2):
            tau[j] = tau2[i]
        q, qd = arm.rk4_step(q, qd, tau, dt)
    return arm, C1, C2, q, qd, cs, np.array(log)


@pytest.mark.parametrize("design, T_d, b", [("V", 0.006, 10.0), ("VI", 0.006, 10.0),
                                            ("VI", 0.001, 100.0), ("V", 0.02, 3.0)])
def test_channel_energy_equals_stored_energy_and_stays_positive(design, T_d, b):
    """E = E0 + sum dt (tau_v2.qv_dot - tau_2.q2d_dot) equals the energy held in the two delay
    lines to 1e-12 J at every sample, and is > 0 throughout."""
    *_, log = wave_loop(design, seconds=0.3, T_d=T_d, b=b)
    assert np.max(np.abs(log[:, 0] - log[:, 1])) < 1e-12
    assert log[:, 0].min() > 0.0


@pytest.mark.parametrize("design", ["V", "VI"])
def test_consistent_start_holds_still(design):
    """With no target step, the loop started by consistent_start stays at q0: max |q - q0|
    below 1e-12 rad after 0.1 s (the target is f(q1, q_v0), the controller's own pose)."""
    arm = PlanarArm()
    c1, c2 = joint_indices((1,), 3)
    cs = consistent_start(arm, Q0, c1, c2, b=10.0, K=1000.0, T_d=0.006, dt=1e-4)
    qc = list(Q0)
    qc[0] = cs.qv[0]
    f_ctrl = arm.forward_kinematics(qc)
    f0 = arm.forward_kinematics(Q0)
    step = [f_ctrl[i] - f0[i] for i in range(3)]
    _, _, _, q, qd, _, _ = wave_loop(design, seconds=0.1, r_step=step)
    assert max(abs(a - b) for a, b in zip(q, Q0)) < 1e-12


def test_qbar_converges_and_satisfies_19():
    """q2bar solves (19), g_2(q1, q2bar) = K_c (q_v - q2bar), to 1e-9 Nm at random points, for
    the default and the heavy arm, with one and with two C#2 joints."""
    rng = random.Random(11)
    for arm in (PlanarArm(), PlanarArm.preset("heavy")):
        for joints in ((1,), (1, 2)):
            c1, c2 = joint_indices(joints, 3)
            Kc = effective_stiffness(0.006, 10.0, 1000.0)
            est = QuasiStaticEstimate(arm, c1, c2, Kc, tol=1e-13)
            for _ in range(50):
                q1 = [rng.uniform(-3, 3) for _ in c1]
                qv = [rng.uniform(-3, 3) for _ in c2]
                x = est.solve(q1, qv, qv)
                q = [0.0] * 3
                for i, j in enumerate(c1):
                    q[j] = q1[i]
                for i, j in enumerate(c2):
                    q[j] = x[i]
                g = arm.gravity(q)
                for i, j in enumerate(c2):
                    assert abs(g[j] - Kc * (qv[i] - x[i])) < 1e-9
                assert est.iterations < 20


def test_qbar_refuses_weak_stiffness_with_numbers():
    """Heavy arm, K = 20, b = 0.5, T_d = 6 ms: K_c = 16.1 < bound 30.9 Nm/rad: refused at set-up with
    a message naming K_c and the Hessian bound."""
    arm = PlanarArm.preset("heavy")
    c1, c2 = joint_indices((1,), 3)
    Kc = effective_stiffness(0.006, 0.5, 20.0)
    bound = arm.gravity_hessian_bound(c2)
    assert Kc < bound
    with pytest.raises(QbarConvergenceError) as err:
        QuasiStaticEstimate(arm, c1, c2, Kc)
    assert f"{Kc:.6g}" in str(err.value) and f"{bound:.6g}" in str(err.value)
    with pytest.raises(ParameterError, match="K_c"):
        ComplianceController(arm, c1, c2, design="VI", Kd=P["Kd"], Dd=P["Dd"], r_d=[0, 0, 0],
                             b=0.5, T_d=0.006, K=20.0, M_v=0.1, dt=1e-4, qv0=[1.0])


def test_section_vi_outputs_satisfy_24_and_25():
    """After each of 200 samples of the Section VI loop, (22)/(25) b qv_dot = sqrt(2b) v_v + tau_v2
    and (24) tau_v2 = gbar_2 + s_2 - Dbar_21 q1dot - Dbar_22 qv_dot hold to 1e-12 (recomputed with
    numpy from Jbar, gbar)."""
    arm = PlanarArm()
    c1, c2 = joint_indices((1,), 3)
    cs = consistent_start(arm, Q0, c1, c2, b=10.0, K=1000.0, T_d=0.006, dt=1e-4)
    f0 = arm.forward_kinematics(Q0)
    r_d = [f0[0] + 0.1, f0[1], f0[2]]
    C1 = ComplianceController(arm, c1, c2, design="VI", Kd=P["Kd"], Dd=P["Dd"], r_d=r_d, b=10.0,
                              T_d=0.006, K=1000.0, M_v=0.1, dt=1e-4, qv0=cs.qv)
    rng = random.Random(12)
    Kd, Dd = np.diag(P["Kd"]), np.diag(P["Dd"])
    for _ in range(200):
        q1 = [Q0[j] + rng.uniform(-0.1, 0.1) for j in c1]
        q1dot = [rng.uniform(-1, 1) for _ in c1]
        v_v = [rng.uniform(-2, 2)]
        qv = list(C1.qv)
        C1.step(q1, q1dot, v_v)
        qvd, tv2 = C1.qv_dot_used[0], C1.tau_v2[0]
        assert abs(10.0 * qvd - (math.sqrt(20.0) * v_v[0] + tv2)) < 1e-12
        q = [0.0] * 3
        qb = [0.0] * 3
        for i, j in enumerate(c1):
            q[j] = qb[j] = q1[i]
        q[0], qb[0] = qv[0], C1.q2bar[0]
        J = np.array(arm.jacobian(q))
        gbar = np.array(arm.gravity(qb))
        s = J.T @ Kd @ (np.array(r_d) - arm.forward_kinematics(q))
        J1, J2 = J[:, list(c1)], J[:, list(c2)]
        expected = gbar[0] + s[0] - (J2.T @ Dd @ J1 @ q1dot)[0] - (J2.T @ Dd @ J2)[0, 0] * qvd
        assert abs(tv2 - expected) < 1e-12 * (1 + abs(expected))
        tau1 = gbar[list(c1)] + s[list(c1)] - J1.T @ Dd @ J1 @ q1dot - J1.T @ Dd @ J2 @ [qvd]
        assert np.max(np.abs(np.array(C1.tau) - tau1)) < 1e-12 * (1 + np.max(np.abs(tau1)))


def test_reference_law_matches_numpy():
    """(3) equals g - J^T Dd J qd + J^T Kd (r_d - f) computed with numpy, to 1e-12."""
    arm = PlanarArm()
    rng = random.Random(13)
    r_d = [0.3, 0.4, -0.5]
    for _ in range(50):
        q = [rng.uniform(-3, 3) for _ in range(3)]
        qd = [rng.uniform(-3, 3) for _ in range(3)]
        J = np.array(arm.jacobian(q))
        expected = (np.array(arm.gravity(q)) - J.T @ np.diag(P["Dd"]) @ J @ qd
                    + J.T @ np.diag(P["Kd"]) @ (np.array(r_d) - arm.forward_kinematics(q)))
        got = reference_law(arm, q, qd, r_d, P["Kd"], P["Dd"])
        assert np.max(np.abs(np.array(got) - expected)) < 1e-12 * (1 + np.max(np.abs(expected)))


def test_delayed_reference_placements_use_the_right_history():
    """With N = 3 samples and histories filled with q0: 'law_on_c1' applies to C#2's joint the
    torque computed 3 samples earlier from q2 another 3 samples older; 'cross' and 'law_on_c2'
    likewise; N = 0 equals 'none'. Checked exactly against hand-built views."""
    arm = PlanarArm()
    c1, c2 = joint_indices((1,), 3)
    r_d = [0.3, 0.4, -0.5]
    tau0 = arm.gravity(Q0)
    rng = random.Random(14)
    traj = [([rng.uniform(-1, 1) for _ in range(3)], [rng.uniform(-1, 1) for _ in range(3)])
            for _ in range(12)]
    law = lambda q, qd: reference_law(arm, q, qd, r_d, P["Kd"], P["Dd"])
    hist = lambda k: traj[k] if k >= 0 else (Q0, [0.0] * 3)
    mix = lambda live, old, own: [live[j] if j in own else old[j] for j in range(3)]
    ctrl = {p: DelayedReference(arm, c1, c2, p, 3, P["Kd"], P["Dd"], r_d, Q0, tau0=tau0)
            for p in ("none", "law_on_c1", "cross", "law_on_c2")}
    for k, (q, qd) in enumerate(traj):
        oq, oqd = hist(k - 3)
        a = law(mix(q, oq, c1), mix(qd, oqd, c1))
        b = law(mix(q, oq, c2), mix(qd, oqd, c2))
        if k >= 3:
            pq, pqd = traj[k - 3]
            ooq, ooqd = hist(k - 6)
            a_old = law(mix(pq, ooq, c1), mix(pqd, ooqd, c1))
            b_old = law(mix(pq, ooq, c2), mix(pqd, ooqd, c2))
        else:
            a_old = b_old = tau0
        assert ctrl["none"].step(q, qd) == law(q, qd)
        assert ctrl["law_on_c1"].step(q, qd) == mix(a, a_old, c1)
        assert ctrl["cross"].step(q, qd) == mix(a, b, c1)
        assert ctrl["law_on_c2"].step(q, qd) == mix(b, b_old, c2)
    zero = DelayedReference(arm, c1, c2, "law_on_c1", 0, P["Kd"], P["Dd"], r_d, Q0)
    assert zero.step(*traj[0]) == law(*traj[0])


def _replay(ctrl, inputs, split):
    first = [ctrl.step(*x) for x in inputs[:split]]
    saved = ctrl.get_state()
    a = [ctrl.step(*x) for x in inputs[split:]]
    ctrl.set_state(saved)
    b = [ctrl.step(*x) for x in inputs[split:]]
    return first, a, b


@pytest.mark.parametrize("which", ["V", "VI", "C2", "ref", "delayed"])
def test_state_save_restore_replays_bit_for_bit(which):
    """Save after 50 samples, run 50 more, restore, run the same 50 again: identical outputs
    (==, bit for bit), diagnostics included."""
    arm = PlanarArm()
    c1, c2 = joint_indices((1,), 3)
    cs = consistent_start(arm, Q0, c1, c2, b=10.0, K=1000.0, T_d=0.006, dt=1e-4)
    rng = random.Random(15)
    if which in ("V", "VI"):
        ctrl = ComplianceController(arm, c1, c2, design=which, Kd=P["Kd"], Dd=P["Dd"],
                                    r_d=[0.2, 0.5, -1.0], b=10.0, T_d=0.006, K=1000.0, M_v=0.1,
                                    dt=1e-4, qv0=cs.qv)
        inputs = [([Q0[1] + rng.uniform(-.1, .1), Q0[2]], [rng.uniform(-1, 1), 0.3],
                   [rng.uniform(-1, 1)]) for _ in range(100)]
    elif which == "C2":
        ctrl = WaveJointController(10.0, 1000.0, 40.0, 1e-4, cs.q2d)
        inputs = [([Q0[0] + rng.uniform(-.1, .1)], [rng.uniform(-1, 1)], [rng.uniform(-1, 1)])
                  for _ in range(100)]
    else:
        ctrl = (ReferenceController(arm, P["Kd"], P["Dd"], [0.2, 0.5, -1.0]) if which == "ref"
                else DelayedReference(arm, c1, c2, "law_on_c1", 7, P["Kd"], P["Dd"],
                                      [0.2, 0.5, -1.0], Q0))
        inputs = [([rng.uniform(-1, 1) for _ in range(3)], [rng.uniform(-1, 1) for _ in range(3)])
                  for _ in range(100)]
    _, a, b = _replay(ctrl, inputs, 50)
    assert a == b
    if which in ("V", "VI"):
        state_a = ctrl.get_state()
        ctrl.set_state(state_a)
        assert ctrl.get_state() == state_a


@pytest.mark.parametrize("kwargs, name", [
    ({"b": 0.0}, "'b'"), ({"b": -10.0}, "'b'"), ({"K": 0.0}, "'K'"), ({"K": -1.0}, "'K'"),
    ({"Kd": (1000.0, 1000.0)}, "'Kd'"), ({"Dd": (100.0, -1.0, 10.0)}, "'Dd'"),
    ({"M_v": 0.0}, "'M_v'"), ({"dt": 0.0}, "'dt'"), ({"design": "VII"}, "'design'"),
])
def test_bad_controller_parameters_are_refused_by_name(kwargs, name):
    """Zero or negative b, K, M_v, dt, wrong-length gains and unknown designs raise
    ParameterError naming the parameter."""
    arm = PlanarArm()
    c1, c2 = joint_indices((1,), 3)
    args = dict(design="VI", Kd=P["Kd"], Dd=P["Dd"], r_d=[0, 0, 0], b=10.0, T_d=0.006, K=1000.0,
                M_v=0.1, dt=1e-4, qv0=[1.0])
    args.update(kwargs)
    with pytest.raises(ParameterError) as err:
        ComplianceController(arm, c1, c2, **args)
    assert name in str(err.value)
    assert "C#1" in str(err.value)


def test_vectors_of_wrong_length_and_joint_sets_are_refused():
    arm = PlanarArm()
    c1, c2 = joint_indices((1,), 3)
    with pytest.raises(ParameterError, match=r"qv0 has 2 values but the arm needs 1"):
        ComplianceController(arm, c1, c2, design="V", Kd=P["Kd"], Dd=P["Dd"], r_d=[0, 0, 0],
                             b=10.0, T_d=0.006, K=1000.0, M_v=0.1, dt=1e-4, qv0=[1.0, 2.0])
    with pytest.raises(ParameterError, match=r"q0 has 2 values but the arm needs 3"):
        consistent_start(arm, [0.1, 0.2], c1, c2, b=10.0, K=1000.0, T_d=0.006, dt=1e-4)
    with pytest.raises(ParameterError, match="c2_joints"):
        joint_indices((1, 2, 3), 3)
    with pytest.raises(ParameterError, match="c2_joints"):
        joint_indices((4,), 3)


def test_delay_must_be_whole_number_of_samples():
    """T_d = 6.25 ms at dt = 0.1 ms is refused with both numbers; 6 ms gives N = 60."""
    assert delay_samples(0.006, 1e-4) == 60
    with pytest.raises(ParameterError, match=r"T_d' = 0.00625 s .* dt = 0.0001 s .*62.5"):
        delay_samples(0.00625, 1e-4)


def test_inverse_kinematics_reaches_the_stepped_target():
    """The joint angles of the paper's target (0.1 m step in x from q0) give f(q) = r_d to
    1e-13 and stay on the same elbow branch as q0; an unreachable pose (3 m away, the arm is
    1 m long) is refused naming the pose."""
    from wavecosim.controllers.task import inverse_kinematics, target_pose
    arm = PlanarArm.preset()
    q0 = [75 * math.pi / 180, -math.pi / 2, -math.pi / 4]
    r_d = target_pose(arm.forward_kinematics(q0), [0.1, 0.0, 0.0])
    q = inverse_kinematics(arm, r_d, q0)
    assert max(abs(a - b) for a, b in zip(arm.forward_kinematics(q), r_d)) < 1e-13
    assert q[1] < 0 and max(abs(a - b) for a, b in zip(q, q0)) < 0.6
    with pytest.raises(ValueError, match=r"no joint angles reach the pose \[3.0, 0.0, 0.0\]"):
        inverse_kinematics(arm, [3.0, 0.0, 0.0], q0)

"""Micro-benchmark of the core hot paths: microseconds per plant step and per controller sample.

Run: ``python benchmarks/micro.py [--repeat 7] [--number 2000]`` with wavecosim installed. Prints the median and the
spread (min-max) over the repetitions of ``number`` calls each, on the default 3-link arm.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

from wavecosim.controllers import (CONTROL_PARAMETERS, ComplianceController, ReferenceController,
                                   WaveJointController, consistent_start, joint_indices)
from wavecosim.plant import ARM_PARAMETERS, PlanarArm


def _time(fn, number: int, repeat: int) -> tuple[float, float, float]:
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(runs), min(runs), max(runs)


def cases():
    arm = PlanarArm()
    P = CONTROL_PARAMETERS.defaults()
    q0 = list(ARM_PARAMETERS["q0"].default)
    qd = [0.1, -0.2, 0.3]
    tau = arm.gravity(q0)
    c1, c2 = joint_indices((1,), 3)
    cs = consistent_start(arm, q0, c1, c2, b=P["b"], K=P["K"], T_d=P["T_d"], dt=P["dt"])
    f0 = arm.forward_kinematics(q0)
    r_d = [f0[0] + 0.1, f0[1], f0[2]]
    common = dict(Kd=P["Kd"], Dd=P["Dd"], r_d=r_d, b=P["b"], T_d=P["T_d"], K=P["K"],
                  M_v=P["M_v"], dt=P["dt"], qv0=cs.qv)
    c1v = ComplianceController(arm, c1, c2, design="V", **common)
    c1vi = ComplianceController(arm, c1, c2, design="VI", **common)
    c2w = WaveJointController(P["b"], P["K"], P["B"], P["dt"], cs.q2d)
    ref = ReferenceController(arm, P["Kd"], P["Dd"], r_d)
    q1, q1d, q2, q2d = [q0[1], q0[2]], [0.1, 0.2], [q0[0]], [0.05]
    # inputs change a little every call, as in a run, so the q2bar warm start does real work
    state = {"k": 0}

    def wobble():
        state["k"] += 1
        return 1e-5 * (state["k"] % 17)

    yield "plant RK4 step (3 links)", lambda: arm.rk4_step(q0, qd, tau, 1e-4)
    yield "plant forward dynamics", lambda: arm.forward_dynamics(q0, qd, tau)
    yield "C#1 sample, Section V", lambda: c1v.step([q1[0] + wobble(), q1[1]], q1d, [-0.3])
    yield "C#1 sample, Section VI", lambda: c1vi.step([q1[0] + wobble(), q1[1]], q1d, [-0.3])
    yield "C#2 sample", lambda: c2w.step(q2, q2d, [0.3])
    yield "reference law (3) sample", lambda: ref.step(q0, qd)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--number", type=int, default=2000)
    args = ap.parse_args(argv)
    print(f"# {time.strftime('%Y-%m-%d')}  Python {platform.python_version()}  "
          f"{platform.machine()}  {platform.processor() or platform.platform()}")
    print(f"{'case':32s} {'median us':>10s} {'min':>8s} {'max':>8s}")
    for name, fn in cases():
        med, lo, hi = _time(fn, args.number, args.repeat)
        print(f"{name:32s} {med:10.2f} {lo:8.2f} {hi:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

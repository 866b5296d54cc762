"""The spatial robots' scenarios (SPEC section 11): the paper's motivating systems, each with
the designs of the paper's figures, a wall and an imperfect network.

For each default robot (`plant.robots`: ``mobile-manipulator``, the arm on C#1 and the mobile
base on C#2; ``upper-body``, the arm on C#1 and the spine on C#2), named with the robot's name:

* ``<robot>-reference-no-delay``: law (3) on one computer, no delay;
* ``<robot>-reference-law-on-c1``: law (3) on C#1 with C#2's joints 6 ms old, C#2 applying its
  torques 6 ms later (Fig. 8's placement);
* ``<robot>-reference-law-on-c2``: law (3) on C#2, the mirror image;
* ``<robot>-wave-virtual-inertia``: wave variables, C#1 of Section V, with the virtual inertia
  of :data:`VIRTUAL_INERTIA` (stated in the title);
* ``<robot>-wave-no-virtual-inertia``: wave variables, C#1 of Section VI;
* ``<robot>-wall``: Section VI with the target 2 cm inside a wall of 1e4 N/m (SPEC sections 8
  and 11: the plane through ``p(q0) + (0.08 m, 0, 0)`` with normal ``-x``);
* ``<robot>-network``: Section VI over a network with jitter (3-9 ms per packet) and 5 % loss,
  the last wave held on a loss, the passivity controller on.

Every value is a declared parameter; the robots' own defaults (start, C#2's joints, the gains
per joint, the local joint damping, the armature) come with ``robot`` (`plant.robot`).
"""

from __future__ import annotations

__all__ = ["ROBOT_SCENARIOS", "VIRTUAL_INERTIA", "START_TIP", "RECORD_EVERY", "robot_scenarios"]

#: The default robots that have scenarios, and how long each runs: the null space of a
#: redundant arm is damped by its local joint damping only (D_q = 1 Nms/rad, SPEC section 11), so
#: its joints come to rest slowly (the mobile manipulator's base-and-arm self-motion decays at
#: about 0.11 1/s): long enough for the verdict's joint speed tolerance.
ROBOT_SCENARIOS = {"mobile-manipulator": 12.0, "upper-body": 8.0}
#: ... and against the wall, where the contact slows the self-motion further.
WALL_STOP = 12.0
#: Every how many steps a spatial run records its row (10: every millisecond at dt = 0.1 ms).
#: A 12 s run of the ten-joint robot has about 130 columns: 18 MB of CSV each millisecond,
#: 180 MB each step. A millisecond still resolves the fastest motion of these runs (law (3) on
#: C#2's 204 Hz growing mode: five rows a period); the divergence and energy observers still
#: see every step.
RECORD_EVERY = 10

#: Section V's virtual inertia M_v of C#2's joints and how the title states it: the mobile
#: base's x and y 1 kg, its yaw 0.1 kg m^2 (against the base's 48.5 kg and the paper's 0.1 kg m^2
#: on the planar base); the spine's 0.1 kg m^2 per joint.
VIRTUAL_INERTIA = {"mobile-manipulator": ((1.0, 1.0, 0.1), "1 kg (base x, y), 0.1 kg m^2 (yaw)"),
                   "upper-body": (0.1, "0.1 kg m^2 per spine joint")}

#: The tip position p(q0) of each robot at its start (world frame, m): where the wall goes
#: (tests/robots/test_robot_scenarios.py checks these against the model).
START_TIP = {"mobile-manipulator": (0.07077308629535237, 0.0, 1.4902945000482044),
             "upper-body": (1.2470000355328754, -0.2, 1.1859369953015746)}

_WALL = 0.08           # the wall this far beyond the start in x: the 0.10 m step pushes 2 cm in
_NETWORK = {"jitter": 0.003, "loss": 0.05, "loss_policy": "hold", "passivity": "on"}


def robot_scenarios() -> list[dict]:
    """The spatial robots' scenarios, as keyword arguments of `scenarios.Scenario`."""
    out = []
    for robot, stop in ROBOT_SCENARIOS.items():
        base = {"robot": robot, "stop": stop, "record_every": RECORD_EVERY}
        M_v, M_v_text = VIRTUAL_INERTIA[robot]
        x, y, z = START_TIP[robot]
        wall = {"wall_point": (x + _WALL, y, z), "wall_normal": (-1.0, 0.0, 0.0), "k_w": 1e4}
        designs = (
            ("reference-no-delay", "reference", "law (3) on one computer, no delay",
             {"placement": "none", "T_d": 0.0}),
            ("reference-law-on-c1", "reference",
             "law (3) on C#1 with C#2's joints 6 ms old, C#2 applies its torques 6 ms later",
             {"placement": "law_on_c1"}),
            ("reference-law-on-c2", "reference", "law (3) on C#2 with C#1's joints 6 ms old",
             {"placement": "law_on_c2"}),
            ("wave-virtual-inertia", "wave",
             f"wave variables, C#1 of Section V with M_v = {M_v_text}",
             {"design": "V", "M_v": M_v}),
            ("wave-no-virtual-inertia", "wave", "wave variables, C#1 of Section VI",
             {"design": "VI"}),
            ("wall", "wave", "wave variables, Section VI; target 2 cm inside a wall of 1e4 N/m",
             {"design": "VI", **wall, "stop": WALL_STOP}),
            ("network", "wave", "wave variables, Section VI over a network: per-packet delay "
             "3-9 ms, 5 % lost, hold on loss, passivity controller on", {"design": "VI",
                                                                        **_NETWORK}),
        )
        for stem, kind, title, values in designs:
            out.append({"name": f"{robot}-{stem}", "kind": kind,
                        "title": f"{robot}: {title}", "figures": (),
                        "values": {**base, **values},
                        "paper": "Not in the paper's figures: its motivating system (Sec. I), "
                                 "SPEC section 11."})
    return out

"""The compiled flavour of the spatial robots (fmus/compiled: robot.c, spatial.c over libmujoco,
and the generalised controllers and blocks) against the Python core, step by step.

The C files and harness.c are compiled once per session (test_native_core.py's build(), with
MuJoCo: ``-DWC_MUJOCO``, the headers and the very libmujoco the Python package carries) into a
test library driven through ctypes. The built-in robots mobile-manipulator and upper-body are
written as MJB files (``SpatialRobot(name).save_model``: the model the C loads); every C block
(plant, C#1 in designs V and VI, C#2, the wave port, law (3) with the local joint damping D_q,
the environment with a 3-D wall) runs beside its Python block (`fmus.blocks.BLOCKS`) in a closed
loop with the Python plant, the C plant beside it fed the same inputs; every output of every
step and the final states must agree to TOL = 1e-12, and the session ends with a table of the
largest differences found (0 means bit for bit: the aim). The robot model's functions (robot.h)
are compared with SpatialRobot's at random states, and the planar blocks the core's test does
not drive (plant, wave port, environment; per-joint gains) get a closed loop of their own.
Refusals (an unknown tip, a missing or unreadable file, a wrong armature, q2bar's checks) are
the Python's words and values (`assert_same_refusal`; the file's name differs: the C names the
MJB file, the Python the model file). A MuJoCo warning fails the C step with its message and
writes no MUJOCO_LOG.TXT.
"""

from __future__ import annotations

import ctypes
import math
import random
import struct
import warnings
from collections import deque
from pathlib import Path

import mujoco
import pytest

from tests.compiled.test_native_core import (TOL, NativeBlock, NativeError, assert_same_refusal,
                                             build, difference, doubles, flatten)
from wavecosim.controllers.qbar import _spectral_norm
from wavecosim.controllers.task import target_pose, task_error
from wavecosim.fmus.blocks import BLOCKS, fmu_parameter_values, resolve
from wavecosim.parameters import ParameterError
from wavecosim.plant import PlanarArm
from wavecosim.plant.environment import without_environment
from wavecosim.plant.robots import BUILTIN
from wavecosim.plant.spatial import MujocoWarning, SpatialRobot

MUJOCO_DIR = Path(mujoco.__file__).resolve().parent
LIBMUJOCO = sorted(MUJOCO_DIR.glob("libmujoco.so.*"))[0]
#: What the spatial robot adds to the build: MuJoCo's headers and library (found at run time
#: beside the Python package: rpath).
MUJOCO_FLAGS = ("-DWC_MUJOCO", f"-I{MUJOCO_DIR / 'include'}")
MUJOCO_LIBS = (f"-L{MUJOCO_DIR}", f"-l:{LIBMUJOCO.name}", f"-Wl,-rpath,{MUJOCO_DIR}")

ROBOTS = ("mobile-manipulator", "upper-body")
D, P, I = ctypes.c_double, ctypes.c_void_p, ctypes.c_int
DP = ctypes.POINTER(D)

#: Largest |Python - C| per check, for the closing table: name -> (difference, values).
RESULTS: dict[str, tuple[float, int]] = {}


def record(name: str, d: float, count: int) -> None:
    old = RESULTS.get(name, (0.0, 0))
    RESULTS[name] = (max(old[0], d), old[1] + count)
    assert d <= TOL, f"{name}: the C differs from the Python by {d:.3g} > {TOL:g}"


def _robot_signatures(lib):
    sig = {
        "h_robot_spatial": (P, [ctypes.c_char_p, ctypes.c_char_p, D, DP, I, ctypes.c_char_p, I]),
        "h_robot_planar": (P, [I, DP, DP, D, ctypes.c_char_p, I]),
        "h_robot_free": (None, [P]), "h_robot_n": (I, [P]), "h_robot_m": (I, [P]),
        "h_robot_p": (I, [P]), "h_robot_problem": (ctypes.c_char_p, [P]),
        "wc_robot_forward_kinematics": (None, [P, DP, DP]),
        "wc_robot_kinematics": (None, [P, DP, DP, DP]),
        "wc_robot_pose_and_twist": (None, [P, DP, DP, DP, DP]),
        "wc_robot_gravity": (None, [P, DP, DP]),
        "wc_robot_gravity_and_pose": (None, [P, DP, DP, DP]),
        "wc_robot_gravity_jacobian": (None, [P, DP, ctypes.POINTER(I), I, DP]),
        "wc_robot_forward_dynamics": (None, [P, DP, DP, DP, DP]),
        "wc_robot_rk4_step": (None, [P, DP, DP, DP, D, DP, DP]),
        "wc_py_hypot": (D, [I, DP]),
        "wc_spectral_norm": (D, [I, DP]),
        "wc_task_error": (None, [I, DP, DP, DP]),
        "wc_target_pose": (None, [I, DP, DP, DP]),
    }
    for name, (res, args) in sig.items():
        f = getattr(lib, name)
        f.restype, f.argtypes = res, args
    return lib


@pytest.fixture(scope="module")
def lib(tmp_path_factory, request):
    built = _robot_signatures(build(tmp_path_factory.mktemp("native_spatial"), MUJOCO_FLAGS,
                                    MUJOCO_LIBS))
    yield built
    report = request.config.pluginmanager.getplugin("terminalreporter")
    capture = request.config.pluginmanager.getplugin("capturemanager")
    if RESULTS and report is not None and capture is not None:
        with capture.global_and_fixture_disabled():
            exact = sum(1 for d, _ in RESULTS.values() if d == 0.0)
            report.write_line("")
            report.write_line(f"native spatial robots vs Python: {len(RESULTS)} checks, {exact} "
                              f"bit for bit, largest |difference| "
                              f"{max(d for d, _ in RESULTS.values()):.3g}")
            for name, (d, count) in RESULTS.items():
                tag = "bit for bit" if d == 0.0 else f"max |diff| {d:.3g}"
                report.write_line(f"  {name:<52} {count:>9} values  {tag}")


@pytest.fixture(scope="module")
def mjb(tmp_path_factory) -> dict[str, str]:
    """The built-in robots' MJB files (named after the robot: a refusal naming the file reads
    as the Python's but for the suffix)."""
    folder = tmp_path_factory.mktemp("mjb")
    out = {}
    for name in ROBOTS + ("arm7",):
        out[name] = str(folder / f"{name}.mjb")
        SpatialRobot(name).save_model(out[name])
    out[URDF] = str(folder / "mobile-manipulator-urdf.mjb")      # its carriages merged
    SpatialRobot(URDF).save_model(out[URDF])
    return out


def native_parameters(kind: str, p: dict, mjb: dict | None = None) -> dict:
    """The FMU parameter values the shell gives the block (fmu_parameter_values) plus the
    structure: c2_joints[k], and a spatial robot's MJB file and tip (strings robot, tip), or
    the planar arm's n_links."""
    values = fmu_parameter_values(kind, p)
    for i, j in enumerate(p["c2_joints"]):
        values[f"c2_joints[{i + 1}]"] = int(j)
    if p.get("robot"):
        values["robot"] = mjb[p["robot"]]
        values["tip"] = p["tip"]
    else:
        values["n_links"] = len(p["l"])
    return values


# ---- the closed loop ----------------------------------------------------------------------

def _pd(p, named, signals, c2):
    """The user's PD behind the wave port: tau = K (q_ref - q) + B (qd_ref - qd), C#2's
    joints."""
    n2 = len(c2)
    K = p["K"] if isinstance(p["K"], tuple) else (p["K"],) * n2
    B = p["B"] if isinstance(p["B"], tuple) else (p["B"],) * n2
    out = {}
    for i, j in enumerate(c2):
        e = named[f"q_ref[{j + 1}]"] - signals[f"q[{j + 1}]"]
        ed = named[f"qd_ref[{j + 1}]"] - signals[f"qd[{j + 1}]"]
        out[f"tau[{j + 1}]"] = K[i] * e + B[i] * ed
    return out


def run_loop(lib, mjb, name: str, values: dict, kinds, steps: int, noise: float = 0.0,
             seed: int = 0, environment: bool = False, contact: bool = False) -> int:
    """The Python loop (the Python plant, the `kinds` controllers, the wave lines; with
    `environment` the environment as a block of its own whose wrench the plant holds, the
    plant's own then none), each C block fed the inputs of its Python twin (the controllers'
    with seeded noise), the C plant the Python plant's; every output of every step compared,
    and the states at the end. A step the Python refuses must be refused alike (the run ends
    there). `contact`: the tip must meet the environment (some wrench not zero). The steps
    taken."""
    p = resolve(values)
    h = p["dt"]
    rng = random.Random(seed)
    p_plant = without_environment(p) if environment else p
    plant = BLOCKS["plant"](p_plant)
    c_plant = NativeBlock(lib, "plant", native_parameters("plant", p_plant, mjb))
    touched = False
    blocks = [(BLOCKS[k](p), NativeBlock(lib, k, native_parameters(k, p, mjb))) for k in kinds]
    env = None
    if environment:
        env = (BLOCKS["environment"](p),
               NativeBlock(lib, "environment", native_parameters("environment", p, mjb)))
    every = blocks + [(plant, c_plant)] + ([env] if env else [])
    for py, nat in every:
        assert len(nat.outputs()) == len(py.outputs)
        assert nat.inputs() == py.u, f"{py.kind}: start values of the inputs differ"
        record(name, difference(py.get_outputs(), nat.outputs()), len(py.outputs))
    c2 = next((py.c2 for py, _ in blocks if hasattr(py, "c2")), ())
    lag = max(1, round(p["T_d"] / h))
    lines = {}
    held_pd = {}
    for py, _ in blocks:
        out = dict(zip(py.outputs, py.get_outputs()))
        for src, dst in (("u_v", "u_2"), ("v_2", "v_v")):
            sent = {k.replace(src, dst): v for k, v in out.items() if k.startswith(src + "[")}
            if sent:
                lines[dst] = deque([sent] * lag)
        if py.kind == "wave_port":       # the PD's torque before the first sample: g_2
            held_pd = {f"tau[{j + 1}]": x for j, x in zip(py.c2, py.start.tau2)}
    d = {"blocks": 0.0, "plant": 0.0}
    count = {"blocks": 0, "plant": 0}
    wrench = {}
    for k in range(steps):
        signals = dict(zip(plant.outputs, plant.get_outputs()))
        for line in lines.values():
            signals.update(line.popleft())
        signals.update(held_pd)
        taus = {}
        for py, nat in blocks:
            u = [signals[i] for i in py.inputs]
            if noise:
                u = [v + rng.gauss(0.0, noise) * (1.0 + abs(v)) for v in u]
            py.set_inputs(u)
            nat.set_inputs(u)
            try:
                py.step(h)
            except ValueError as exc:
                with pytest.raises(NativeError) as refused:
                    nat.step(h)
                assert_same_refusal(str(exc), str(refused.value))
                record(name, d["blocks"], count["blocks"])
                return k
            nat.step(h)
            out = py.get_outputs()
            d["blocks"] = max(d["blocks"], difference(out, nat.outputs()))
            count["blocks"] += len(out)
            named = dict(zip(py.outputs, out))
            taus.update({n: v for n, v in named.items() if n.startswith("tau[")})
            if py.kind == "wave_port":
                held_pd = _pd(p, named, signals, c2)
                taus.update(held_pd)
            for src, dst in (("u_v", "u_2"), ("v_2", "v_v")):
                if dst in lines:
                    sent = {n.replace(src, dst): v for n, v in named.items()
                            if n.startswith(src + "[")}
                    if sent:
                        lines[dst].append(sent)
        if env:
            py, nat = env
            u = [signals[i] for i in py.inputs]
            py.set_inputs(u)
            nat.set_inputs(u)
            py.step(h)
            nat.step(h)
            out = py.get_outputs()
            d["blocks"] = max(d["blocks"], difference(out, nat.outputs()))
            count["blocks"] += len(out)
            wrench = dict(zip(py.outputs, out))
            touched = touched or any(out)
        u = [taus.get(i, wrench.get(i, 0.0)) for i in plant.inputs]
        plant.set_inputs(u)
        c_plant.set_inputs(u)
        plant.step(h)
        c_plant.step(h)
        out = plant.get_outputs()
        d["plant"] = max(d["plant"], difference(out, c_plant.outputs()))
        count["plant"] += len(out)
        touched = touched or any(x for n, x in zip(plant.outputs, out) if n.startswith("F_env"))
    assert touched or not contact, f"{name}: the tip never met the environment"
    record(name, d["blocks"], count["blocks"])
    record(name + " (plant)", d["plant"], count["plant"])
    for py, nat in every:
        state = flatten(py.get_state())
        record(name + " (states)", difference(state, nat.state_floats()), len(state))
    return steps


def _wall_at(robot: str, ahead: float, normal) -> dict:
    """A 3-D wall `ahead` m in front of the tip's start along world x (the target steps 0.10 m
    along x), with the normal given (into free space)."""
    p = resolve({"robot": robot})
    x = SpatialRobot(robot).forward_kinematics(p["q0"])
    return {"wall_point": (x[0] + ahead, x[1], x[2]), "wall_normal": normal, "k_w": 2e4,
            "c_w": 30.0, "c_t": 5.0}


MM, UB = ROBOTS
#: mobile-manipulator's URDF file: MuJoCo needs its massless x and y carriages merged into the
#: base (plant/spatial.py), and its tip is a link (a body)
URDF = str(BUILTIN[MM].urdf)
ROTATED = (0.04, -0.02, 0.03, 0.15, -0.1, 0.2)
#: name -> (parameters, kinds, keyword arguments of run_loop)
LOOPS = {
    "MM wave V (M_v 0.1)": ({"robot": MM, "design": "V", "M_v": 0.1}, ("c1", "c2"), {}),
    "MM wave VI": ({"robot": MM, "design": "VI"}, ("c1", "c2"), {}),
    "MM wave V, one b K B for every base joint, M_v per joint":
        ({"robot": MM, "design": "V", "b": 200.0, "K": 20000.0, "B": 2000.0,
          "M_v": (2.0, 2.0, 0.2)}, ("c1", "c2"), {}),
    "UB wave V (M_v 0.1)": ({"robot": UB, "design": "V", "M_v": 0.1}, ("c1", "c2"), {}),
    "UB wave VI": ({"robot": UB, "design": "VI"}, ("c1", "c2"), {}),
    "UB wave VI, noisy inputs": ({"robot": UB}, ("c1", "c2"), {"noise": 1e-3, "seed": 4}),
    "UB wave V, rotated target, D_q on C#2, g0 9": (
        {"robot": UB, "design": "V", "r_step": ROTATED, "g0": 9.0,
         "D_q": (0.5, 2.0, 1.5) + (1.0,) * 7}, ("c1", "c2"), {}),
    "MM wave VI, tip a body (arm_link7), rotated target": (
        {"robot": MM, "tip": "arm_link7", "r_step": ROTATED}, ("c1", "c2"), {}),
    "MM from its URDF (carriages merged, tip a link), wave VI": (
        {"robot": URDF, "c2_joints": BUILTIN[MM].c2_joints, "q0": BUILTIN[MM].q0,
         "armature": (0.0,) * 3 + (0.01,) * 7}, ("c1", "c2"), {}),
    "MM law (3) with D_q": ({"robot": MM}, ("reference",), {}),
    "UB law (3) with D_q, rotated target, noisy": (
        {"robot": UB, "r_step": ROTATED}, ("reference",), {"noise": 1e-3, "seed": 5}),
    "MM wave port + PD (C#1 VI)": ({"robot": MM}, ("c1", "wave_port"), {}),
    "UB wave port + PD (C#1 V)": ({"robot": UB, "design": "V"}, ("c1", "wave_port"), {}),
    "MM 3-D wall in the plant (law (3))": (
        {"robot": MM, **_wall_at(MM, 0.004, (-1.0, 0.3, 0.2))}, ("reference",),
        {"contact": True}),
    "UB 3-D wall as a block, held (C#1 VI)": (
        {"robot": UB, **_wall_at(UB, 0.002, (-1.0, -0.2, 0.4))}, ("c1", "c2"),
        {"environment": True, "contact": True}),
}
STEPS = 1500


@pytest.mark.parametrize("name", list(LOOPS))
def test_spatial_blocks_equal_python(lib, mjb, name):
    """Every C block beside its Python block over STEPS samples of the closed loop (and the C
    plant beside the Python plant): every output of every step and the final states within
    TOL."""
    values, kinds, kw = LOOPS[name]
    assert run_loop(lib, mjb, name, values, kinds, STEPS, **kw) == STEPS


def _planar_wall(ahead: float, normal) -> dict:
    """A wall `ahead` m in front of the planar arm's tip at the start (along x)."""
    p = resolve({})
    x = PlanarArm().forward_kinematics(p["q0"])
    return {"wall_point": (x[0] + ahead, x[1]), "wall_normal": normal, "k_w": 1e4, "c_w": 20.0,
            "c_t": 3.0}


PLANAR = {
    "planar per-joint b K B M_v (V, c2_joints 1, 3)": (
        {"design": "V", "c2_joints": (1, 3), "b": (8.0, 12.0), "K": (900.0, 1100.0),
         "B": (30.0, 50.0), "M_v": (0.1, 0.2)}, ("c1", "c2"), {}),
    "planar wave port + PD": ({}, ("c1", "wave_port"), {}),
    "planar oblique wall as a block, held": (
        _planar_wall(0.01, (-0.8, 0.35)), ("c1", "c2"), {"environment": True, "contact": True}),
    "planar oblique wall in the plant": (
        _planar_wall(0.01, (-0.7, -0.45)), ("reference",), {"contact": True}),
}


@pytest.mark.parametrize("name", list(PLANAR))
def test_planar_blocks_equal_python(lib, mjb, name):
    """The planar plant, wave port and environment blocks and per-joint gains (which the
    core's test does not drive) in the same loop: within TOL."""
    values, kinds, kw = PLANAR[name]
    assert run_loop(lib, mjb, name, values, kinds, 2000, **kw) == 2000


@pytest.mark.parametrize("kind", ["plant", "c1", "reference"])
def test_state_replays_and_reset_restarts(lib, mjb, kind):
    """A spatial block's state saved mid-run and restored replays the run bit for bit; reset
    brings back the start (the outputs and inputs after create)."""
    p = resolve({"robot": UB, "design": "V"})
    nat = NativeBlock(lib, kind, native_parameters(kind, p, mjb))
    start_out, start_in = nat.outputs(), nat.inputs()
    rng = random.Random(7)
    inputs = [[u + rng.gauss(0.0, 1e-3) for u in start_in] for _ in range(200)]
    for u in inputs[:100]:
        nat.set_inputs(u)
        nat.step(1e-4)
    saved = nat.get_state()
    later = []
    for u in inputs[100:]:
        nat.set_inputs(u)
        nat.step(1e-4)
        later.append(nat.outputs())
    nat.set_state(saved)
    for u, out in zip(inputs[100:], later):
        nat.set_inputs(u)
        nat.step(1e-4)
        assert nat.outputs() == out
    nat.reset()
    assert nat.outputs() == start_out and nat.inputs() == start_in


@pytest.fixture(scope="module")
def plain_lib(tmp_path_factory):
    """The library built as the planar FMUs are: without MuJoCo."""
    return build(tmp_path_factory.mktemp("native_plain"))


def test_without_mujoco_a_spatial_robot_is_refused(plain_lib, mjb):
    """Built without WC_MUJOCO (as fmus/cbuild.py builds the planar FMUs) spatial.c references
    nothing of MuJoCo, and a spatial block refuses its robot saying what is missing; the planar
    blocks are unaffected."""
    p = resolve({"robot": MM})
    with pytest.raises(NativeError, match=r"^robot model file '.*mobile-manipulator\.mjb': this "
                                          r"binary was built without MuJoCo"):
        NativeBlock(plain_lib, "c1", native_parameters("c1", p, mjb))
    planar = resolve({})
    NativeBlock(plain_lib, "c1", native_parameters("c1", planar)).close()


# ---- the robot model's functions ------------------------------------------------------------

class NativeRobot:
    """A wc_robot_model of the test library, with SpatialRobot's method names."""

    def __init__(self, lib, path: str, tip: str = "tip", g0: float = 9.81, armature=None):
        err = ctypes.create_string_buffer(2048)
        arm = doubles(armature or [0.0])
        self.lib = lib
        self.r = lib.h_robot_spatial(path.encode(), tip.encode(), g0, arm,
                                     len(armature) if armature else 0, err, 2048)
        if not self.r:
            raise NativeError(err.value.decode())
        self.n, self.m, self.p = lib.h_robot_n(self.r), lib.h_robot_m(self.r), lib.h_robot_p(self.r)

    def close(self):
        if self.r:
            self.lib.h_robot_free(self.r)
            self.r = None

    def __del__(self):
        self.close()

    def _out(self, size):
        return (D * size)()

    def forward_kinematics(self, q):
        pose = self._out(12)
        self.lib.wc_robot_forward_kinematics(self.r, doubles(q), pose)
        return list(pose)

    def kinematics(self, q):
        pose, J = self._out(12), self._out(6 * self.n)
        self.lib.wc_robot_kinematics(self.r, doubles(q), pose, J)
        return list(pose), [list(J[k * self.n:(k + 1) * self.n]) for k in range(6)]

    def pose_and_twist(self, q, qd):
        pose, twist = self._out(12), self._out(6)
        self.lib.wc_robot_pose_and_twist(self.r, doubles(q), doubles(qd), pose, twist)
        return list(pose), list(twist)

    def gravity(self, q):
        g = self._out(self.n)
        self.lib.wc_robot_gravity(self.r, doubles(q), g)
        return list(g)

    def gravity_and_pose(self, q):
        g, pose = self._out(self.n), self._out(12)
        self.lib.wc_robot_gravity_and_pose(self.r, doubles(q), g, pose)
        return list(g), list(pose)

    def gravity_jacobian(self, q, joints):
        nj = len(joints)
        H = self._out(nj * nj)
        self.lib.wc_robot_gravity_jacobian(self.r, doubles(q), (I * nj)(*joints), nj, H)
        return [list(H[r * nj:(r + 1) * nj]) for r in range(nj)]

    def forward_dynamics(self, q, qd, tau):
        qdd = self._out(self.n)
        self.lib.wc_robot_forward_dynamics(self.r, doubles(q), doubles(qd), doubles(tau), qdd)
        return list(qdd)

    def rk4_step(self, q, qd, tau, dt):
        qn, vn = self._out(self.n), self._out(self.n)
        self.lib.wc_robot_rk4_step(self.r, doubles(q), doubles(qd), doubles(tau), dt, qn, vn)
        return list(qn), list(vn)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("tip", ["tip", "arm_link7"])
def test_robot_functions_equal_spatial_robot(lib, mjb, robot, tip):
    """robot.h's functions over the MJB file (a site tip and a body tip, the built-in armature,
    g0 9.81 and 7.5) against SpatialRobot's methods at 40 random states each: equal."""
    rng = random.Random(len(robot) + len(tip))
    d, count = 0.0, 0
    for g0 in (9.81, 7.5):
        p = resolve({"robot": robot})
        arm = list(p["armature"])
        py = SpatialRobot(robot, tip=tip, g0=g0, armature=arm)
        nat = NativeRobot(lib, mjb[robot], tip, g0, arm)
        assert (nat.n, nat.m, nat.p) == (py.n, 6, 12)
        c2 = [py.joint_names.index(j) for j in BUILTIN[robot].c2_joints]
        for _ in range(40):
            q = [x + rng.uniform(-0.5, 0.5) for x in p["q0"]]
            qd = [rng.uniform(-2.0, 2.0) for _ in q]
            tau = [rng.uniform(-20.0, 20.0) for _ in q]
            joints = rng.sample(range(py.n), rng.randint(1, 4))
            for a, b in ((py.forward_kinematics(q), nat.forward_kinematics(q)),
                         (flatten(py.kinematics(q)), flatten(nat.kinematics(q))),
                         (flatten(py.pose_and_twist(q, qd)), flatten(nat.pose_and_twist(q, qd))),
                         (py.gravity(q), nat.gravity(q)),
                         (flatten(py.gravity_and_pose(q)), flatten(nat.gravity_and_pose(q))),
                         (flatten(py.gravity_jacobian(q, c2)), flatten(nat.gravity_jacobian(q, c2))),
                         (flatten(py.gravity_jacobian(q, joints)),
                          flatten(nat.gravity_jacobian(q, joints))),
                         (py.forward_dynamics(q, qd, tau), nat.forward_dynamics(q, qd, tau)),
                         (flatten(py.rk4_step(q, qd, tau, 1e-4)),
                          flatten(nat.rk4_step(q, qd, tau, 1e-4)))):
                d, count = max(d, difference(a, b)), count + len(a)
        nat.close()
    record("robot.c over spatial.c (random states)", d, count)


def test_task_space_helpers_equal_python(lib):
    """task.c (the SE(3) task error, the rotated target), qbar.c's spectral norm and
    environment.c's hypot (CPython 3.11's vector_norm, not libm's hypot) on random values."""
    rng = random.Random(11)
    d, count = 0.0, 0
    arm = SpatialRobot("arm7")

    def rotation():
        return arm.forward_kinematics([rng.uniform(-3, 3) for _ in range(7)])[3:]

    for _ in range(300):
        pose = [rng.uniform(-1, 1) for _ in range(3)] + rotation()
        r_d = [rng.uniform(-1, 1) for _ in range(3)] + rotation()
        e = (D * 6)()
        lib.wc_task_error(12, doubles(r_d), doubles(pose), e)
        d, count = max(d, difference(task_error(r_d, pose), list(e))), count + 6
        step = [rng.uniform(-0.2, 0.2) for _ in range(3)] + rng.choice(
            ([0.0, 0.0, 0.0], [rng.uniform(-2, 2) for _ in range(3)], [0.0, 1e-9, 0.0]))
        out = (D * 12)()
        lib.wc_target_pose(12, doubles(pose), doubles(step), out)
        d, count = max(d, difference(target_pose(pose, step), list(out))), count + 12
        n = rng.randint(1, 6)
        S = [[rng.uniform(-1, 1) * rng.choice((0.0, 1.0, 1e-3)) for _ in range(n)]
             for _ in range(n)]
        got = lib.wc_spectral_norm(n, doubles(flatten(S)))
        d, count = max(d, difference([_spectral_norm(S)], [got])), count + 1
        for k in (2, 3):
            x = [rng.uniform(-1e3, 1e3) * rng.choice((1.0, 1e-6, 1e-300, 0.0)) for _ in range(k)]
            d = max(d, difference([math.hypot(*x)], [lib.wc_py_hypot(k, doubles(x))]))
            count += 1
    record("task.c, spectral norm, hypot (random values)", d, count)


# ---- the MJB file in the FMU's resources ---------------------------------------------------

class HostedBlock(NativeBlock):
    """A native block made as the shell makes it for an FMU with a resources folder
    (create_hosted)."""

    def __init__(self, lib, kind: str, values: dict, resources: str):
        f = lib.h_create_in
        f.restype = P
        f.argtypes = [ctypes.c_char_p, I, P, P, P, P, P, ctypes.c_char_p, ctypes.c_char_p, I]
        self.lib, self.kind = lib, kind
        n, items = len(values), list(values.items())
        names = (ctypes.c_char_p * n)(*[k.encode() for k, _ in items])
        types = (I * n)(*[2 if isinstance(v, str) else 1 if isinstance(v, int) else 0
                          for _, v in items])
        reals = (D * n)(*[v if isinstance(v, float) else 0.0 for _, v in items])
        ints = (I * n)(*[v if isinstance(v, int) else 0 for _, v in items])
        strings = (ctypes.c_char_p * n)(*[v.encode() if isinstance(v, str) else b""
                                          for _, v in items])
        self._err = ctypes.create_string_buffer(1024)
        self.b = f(kind.encode(), n, names, types, reals, ints, strings, resources.encode(),
                   self._err, 1024)
        if not self.b:
            raise NativeError(self._err.value.decode())
        self.n_in, self.n_out = lib.h_n_in(self.b), lib.h_n_out(self.b)
        self._u, self._y = lib.h_u(self.b), lib.h_y(self.b)


@pytest.mark.parametrize("kind", ["plant", "c1", "c2", "wave_port", "reference"])
def test_relative_robot_path_is_taken_in_the_resources(lib, mjb, tmp_path, monkeypatch, kind):
    """`robot` relative (e.g. the MJB file's name in the FMU's resources): taken in the
    resources folder the shell gives (with or without a closing slash); the same block as from
    the absolute path. Without resources it is relative to the working directory."""
    monkeypatch.chdir(tmp_path)
    p = resolve({"robot": MM})
    values = native_parameters(kind, p, mjb)
    folder, name = str(Path(values["robot"]).parent), Path(values["robot"]).name
    plain = NativeBlock(lib, kind, values)
    for resources in (folder, folder + "/"):
        hosted = HostedBlock(lib, kind, {**values, "robot": name}, resources)
        assert hosted.outputs() == plain.outputs() and hosted.inputs() == plain.inputs()
    with pytest.raises(NativeError) as nat:
        HostedBlock(lib, kind, {**values, "robot": "missing.mjb"}, folder)
    assert str(nat.value) == f"robot model file '{folder}/missing.mjb' not found"
    with pytest.raises(NativeError) as nat:
        NativeBlock(lib, kind, {**values, "robot": name})
    assert str(nat.value) == f"robot model file '{name}' not found"


# ---- refusals -------------------------------------------------------------------------------

def same_refusal_but_the_file(python: str, native: str, pairs) -> None:
    """assert_same_refusal after naming the files alike (the Python's model file, the C's MJB
    file: `pairs` of (C's name, the Python's))."""
    for ours, theirs in pairs:
        native = native.replace(ours, theirs)
    assert_same_refusal(python, native)


@pytest.mark.parametrize("tip", ["tipp", "arm_link_7", "ARM", "chest_box", "base_lnk", "Tip"])
@pytest.mark.parametrize("robot", ROBOTS)
def test_unknown_tip_refused_in_python_words(lib, mjb, robot, tip):
    """An unknown tip: the Python's words, the closest frames, the frames listed (the file
    named by its own name); every block refuses it so."""
    with pytest.raises(ParameterError) as py:
        SpatialRobot(robot, tip=tip)
    p = resolve({"robot": robot})
    for kind in ("plant", "c1", "c2", "reference", "wave_port"):
        values = {**native_parameters(kind, p, mjb), "tip": tip}
        with pytest.raises(NativeError) as nat:
            NativeBlock(lib, kind, values)
        same_refusal_but_the_file(str(py.value), str(nat.value), [(f"{robot}.mjb", f"{robot}.xml")])


def test_bad_files_refused_in_python_words(lib, mjb, tmp_path):
    """A missing file, one that is no model, an empty tip and a wrong armature: the Python's
    refusal (a missing file, an empty tip, the armature: word for word; a file MuJoCo cannot
    read: the same sentence, with MuJoCo's own reason)."""
    p = resolve({"robot": MM})
    missing_py, missing_c = tmp_path / "nowhere" / "robot.xml", tmp_path / "nowhere" / "robot.mjb"
    with pytest.raises(ParameterError) as py:
        SpatialRobot(str(missing_py))
    with pytest.raises(NativeError) as nat:
        NativeBlock(lib, "plant", {**native_parameters("plant", p, mjb), "robot": str(missing_c)})
    same_refusal_but_the_file(str(py.value), str(nat.value), [("robot.mjb", "robot.xml")])
    with pytest.raises(NativeError) as nat:        # a folder is no file either
        NativeBlock(lib, "c1", {**native_parameters("c1", p, mjb), "robot": str(tmp_path)})
    assert str(nat.value) == f"robot model file '{tmp_path}' not found"
    (tmp_path / "garbage.xml").write_text("not a model at all")
    (tmp_path / "garbage.mjb").write_text("not a model at all")
    with pytest.raises(ParameterError) as py:
        SpatialRobot(str(tmp_path / "garbage.xml"))
    for path in (tmp_path / "garbage.mjb", BUILTIN[MM].mjcf):   # an MJCF file is no MJB
        with pytest.raises(NativeError) as nat:
            NativeBlock(lib, "reference", {**native_parameters("reference", p, mjb),
                                           "robot": str(path)})
        head = f"robot model file {str(path)!r} could not be read: "
        assert str(py.value).startswith(f"robot model file {str(tmp_path / 'garbage.xml')!r} "
                                        "could not be read: ")
        assert str(nat.value).startswith(head), str(nat.value)
        assert "MJB file" in str(nat.value)
    with pytest.raises(ParameterError) as py:
        SpatialRobot(MM, tip="")
    with pytest.raises(NativeError) as nat:
        NativeBlock(lib, "plant", {**native_parameters("plant", p, mjb), "tip": ""})
    assert_same_refusal(str(py.value), str(nat.value))
    with pytest.raises(ParameterError) as py:
        SpatialRobot(MM, armature=(0.01,) * 4)
    values = {k: v for k, v in native_parameters("plant", p, mjb).items()
              if not k.startswith("armature[")}
    values.update({f"armature[{i + 1}]": 0.01 for i in range(4)})
    with pytest.raises(NativeError) as nat:
        NativeBlock(lib, "plant", values)
    assert_same_refusal(str(py.value), str(nat.value))
    nat = NativeBlock(lib, "plant", {k: v for k, v in values.items()       # none: the file's
                                      if not k.startswith("armature[")})
    assert len(nat.outputs()) == len(BLOCKS["plant"](p).outputs)


def test_q2bar_refusals_in_python_words(lib, mjb):
    """q2bar's contraction at the start (upper-body's spine carries gravity: too soft a K) and
    an iteration that does not converge within qbar_max_iter: both refused as the Python
    refuses them, naming C#2's joints."""
    p = resolve({"robot": UB, "K": 40.0, "b": 20.0})
    with pytest.raises(ParameterError) as py:
        BLOCKS["c1"](p)
    with pytest.raises(NativeError) as nat:
        NativeBlock(lib, "c1", native_parameters("c1", p, mjb))
    assert "spine_yaw, spine_pitch1, spine_pitch2" in str(nat.value)
    assert_same_refusal(str(py.value), str(nat.value))
    for design in ("V", "VI"):
        values = {"robot": UB, "design": design, "qbar_max_iter": 2}
        steps = run_loop(lib, mjb, f"UB q2bar refused ({design})", values, ("c1", "c2"), 50)
        assert steps == 0


def test_non_finite_input_refused_in_python_words(lib, mjb):
    """A NaN input of a spatial C#1: refused naming the input, the state untouched."""
    p = resolve({"robot": MM})
    py, nat = BLOCKS["c1"](p), NativeBlock(lib, "c1", native_parameters("c1", p, mjb))
    before = nat.get_state()
    u = list(py.input_start.values())
    u[3] = math.nan
    py.set_inputs(u)
    nat.set_inputs(u)
    with pytest.raises(ValueError) as a:
        py.step(1e-4)
    with pytest.raises(NativeError) as b:
        nat.step(1e-4)
    assert_same_refusal(str(a.value), str(b.value))
    assert nat.get_state() == before


# ---- MuJoCo's warnings --------------------------------------------------------------------

def test_mujoco_warning_fails_the_step_and_writes_no_log(lib, mjb, tmp_path, monkeypatch):
    """arm7 with its last link massless and no armature: the joint-space inertia is singular
    and MuJoCo warns in the forward dynamics. The C plant's step fails with MuJoCo's message
    (recorded by its own handler: nothing is printed, no MUJOCO_LOG.TXT appears in the working
    directory); MuJoCo's warnings from Python still reach the Python's handler (the C's hook
    passes on what is not its own)."""
    monkeypatch.chdir(tmp_path)
    robot = SpatialRobot("arm7")
    model = robot._model
    last = model.nbody - 1
    model.body_mass[last] = 0.0
    model.body_inertia[last] = 0.0
    path = tmp_path / "singular.mjb"
    robot.save_model(path)
    p = resolve({"robot": "arm7"})
    values = {**native_parameters("plant", p, {"arm7": str(path)})}
    for i in range(7):
        values[f"armature[{i + 1}]"] = 0.0
    plant = NativeBlock(lib, "plant", values)
    with pytest.raises(NativeError) as failed:
        plant.step(1e-4)
    message = str(failed.value)
    assert message.startswith("plant: MuJoCo: ") and "singular" in message.lower(), message
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    m = mujoco.MjModel.from_binary_path(str(path))
    m.dof_armature[:] = 0.0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mujoco.mj_forward(m, mujoco.MjData(m))
    assert any(issubclass(w.category, MujocoWarning) for w in caught), caught
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_planar_arm_model_is_the_arm(lib):
    """robot.c's planar model is arm.c's PlanarArm (a smoke check of the dispatch: the core's
    test compares arm.c itself)."""
    arm = PlanarArm()
    err = ctypes.create_string_buffer(256)
    r = lib.h_robot_planar(3, doubles(arm.l), doubles(arm.m), arm.g0, err, 256)
    q, qd, tau = [0.3, -0.2, 0.5], [0.1, 0.4, -0.3], [1.0, -2.0, 0.5]
    g, pose, J = (D * 3)(), (D * 3)(), (D * 9)()
    lib.wc_robot_gravity(r, doubles(q), g)
    lib.wc_robot_kinematics(r, doubles(q), pose, J)
    qdd = (D * 3)()
    lib.wc_robot_forward_dynamics(r, doubles(q), doubles(qd), doubles(tau), qdd)
    f, Jp = arm.kinematics(q)
    assert list(g) == arm.gravity(q) and list(pose) == f and list(J) == flatten(Jp)
    assert list(qdd) == arm.forward_dynamics(q, qd, tau)
    lib.h_robot_free(r)


# ---- the C's stages, kept for the state they were computed at ------------------------------

def _bits(values) -> bytes:
    return struct.pack(f"{len(values)}d", *values)


@pytest.mark.parametrize("robot", ROBOTS)
def test_kept_stages_give_the_bits_of_fresh_calls(lib, mjb, robot):
    """spatial.c runs a stage of an mjData only when its inputs changed (qpos, qvel: their
    bits) and makes, for a forward dynamics, the calls of MuJoCo's three stages that reach
    qacc_smooth. Calls in the orders the loop makes them (the plant's outputs, then its next
    forward dynamics at the same state; C#1's gravity, then its Jacobian at the same
    configuration; a state repeated; RK4 from rest, whose second stage is at the first's
    configuration; a zero of the other sign) give the bits of SpatialRobot's fresh calls; and
    MuJoCo's own three stages give the bits of that subset of calls at random states."""
    rng = random.Random(len(robot))
    p = resolve({"robot": robot})
    arm = list(p["armature"])
    py = SpatialRobot(robot, armature=arm)
    nat = NativeRobot(lib, mjb[robot], "tip", 9.81, arm)
    count = 0
    for _ in range(30):
        q = [x + rng.uniform(-0.5, 0.5) for x in p["q0"]]
        qd = [rng.uniform(-2.0, 2.0) for _ in q]
        tau = [rng.uniform(-20.0, 20.0) for _ in q]
        q[0], qd[1] = 0.0, -0.0
        flipped = [-0.0] + q[1:]
        calls = [("pose_and_twist", (q, qd)), ("forward_dynamics", (q, qd, tau)),
                 ("forward_dynamics", (q, qd, [2.0 * x for x in tau])),
                 ("rk4_step", (q, [0.0] * len(q), tau, 1e-4)),
                 ("gravity_and_pose", (q,)), ("kinematics", (q,)), ("forward_kinematics", (q,)),
                 ("kinematics", (flipped,)), ("pose_and_twist", (flipped, qd)),
                 ("gravity", (flipped,)), ("kinematics", (q,)),
                 ("forward_dynamics", (flipped, qd, tau))]
        for name, args in calls:
            a, b = flatten(getattr(py, name)(*args)), flatten(getattr(nat, name)(*args))
            assert _bits(a) == _bits(b), (robot, name)
            count += len(a)
    nat.close()
    m = mujoco.MjModel.from_binary_path(mjb[robot])
    m.dof_armature[:] = arm
    full, subset = mujoco.MjData(m), mujoco.MjData(m)
    for _ in range(200):
        for d in (full, subset):
            d.qpos[:] = [x + rng.uniform(-1.0, 1.0) for x in p["q0"]] if d is full else full.qpos
            d.qvel[:] = [rng.uniform(-3.0, 3.0) for _ in p["q0"]] if d is full else full.qvel
            d.qfrc_applied[:] = ([rng.uniform(-50.0, 50.0) for _ in p["q0"]] if d is full
                                 else full.qfrc_applied)
        mujoco.mj_fwdPosition(m, full)
        mujoco.mj_fwdVelocity(m, full)
        mujoco.mj_fwdAcceleration(m, full)
        for call in (mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_makeM, mujoco.mj_factorM,
                     mujoco.mj_comVel, mujoco.mj_passive):
            call(m, subset)
        mujoco.mj_rne(m, subset, 0, subset.qfrc_bias)
        mujoco.mj_fwdAcceleration(m, subset)
        assert full.qacc_smooth.tobytes() == subset.qacc_smooth.tobytes()
    record("spatial.c's kept stages (call sequences)", 0.0, count)

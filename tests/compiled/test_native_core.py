"""The C core of the native controller and network blocks (fmus/compiled: arm, controllers,
the network's generator SplitMix64, the network channel, the c1, c2, reference and network
blocks) against the Python core, step by step.

The C files and tests/compiled/harness.c are compiled once per session into a test library driven
through ctypes. Every C block runs beside its Python block (`fmus.blocks.BLOCKS`) in a closed
loop with the Python plant, fed the same inputs (with seeded noise in some runs); every output of
every step must agree to TOL = 1e-12, and the session ends with a table of the largest
differences found (0 means bit for bit, which the C aims at: the Python's operations in the
Python's order, built with -ffp-contract=off). The generator is checked against its definition's
table (tests/core/test_rng.py) and against the Python's. Errors must refuse what the Python
refuses, in the same words naming the same thing, and with the same values: the C formats its
numbers with C's printf (%g where the Python prints :g, %.17g where it prints a repr), so the
values are compared as the floats they read back as (`assert_same_refusal`), not as text.
"""

from __future__ import annotations

import ctypes
import math
import random
import re
import shutil
import struct
import subprocess
from collections import deque
from pathlib import Path

import pytest

from wavecosim.controllers import ComplianceController
from wavecosim.controllers.compliance import solve_small
from wavecosim.controllers.parameters import delay_samples
from wavecosim.fmus.block import samples_per_step
from wavecosim.fmus.blocks import BLOCKS, fmu_parameter_values, resolve
from wavecosim.parameters import ParameterError
from wavecosim.plant import PlanarArm

#: The agreement every output must reach (issue 18).
TOL = 1e-12
#: Signals of the network blocks under test (the FMU's is 2 n_links: any width will do).
NETWORK_SIZE = 2

HERE = Path(__file__).resolve().parent
MODEL = HERE.parents[1] / "fmus" / "compiled"
#: The C files of the blocks (part B of issue 18) and the parameter table; spatial.c as the
#: planar FMUs build it, without MuJoCo (test_native_spatial.py builds it with MuJoCo).
SOURCES = ("arm.c", "robot.c", "spatial.c", "environment.c", "tip_wrench.c", "block.c",
           "parameters.c", "task.c", "wave.c", "qbar.c", "start.c", "compliance.c", "joint.c",
           "wave_port.c", "reference.c", "plant_block.c", "c1_block.c", "c2_block.c",
           "wave_port_block.c", "reference_block.c", "environment_block.c", "rng.c", "network.c",
           "network_block.c", "../shell/wc_params.c", "../shell/block_state.c")
#: As the FMUs are built: the Python's arithmetic, no contraction into fused multiply-adds.
CFLAGS = ("-O2", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra", "-Werror", "-fPIC",
          "-shared")

D, P, I = ctypes.c_double, ctypes.c_void_p, ctypes.c_int
DP = ctypes.POINTER(D)


def build(out_dir: Path, flags=(), libs=()) -> ctypes.CDLL:
    """Compile SOURCES and harness.c into out_dir/libwcnative.so (warnings are errors); `flags`
    and `libs` add compiler and linker options (test_native_spatial.py: MuJoCo's)."""
    gcc = shutil.which("gcc")
    if not gcc:   # a failure, not a skip: nothing else proves the C core
        raise AssertionError("gcc not found on PATH: it compiles the native core under test")
    lib = out_dir / "libwcnative.so"
    cmd = [gcc, *CFLAGS, *flags, f"-I{MODEL}", f"-I{MODEL.parent / 'shell'}", "-o", str(lib),
           *(str(MODEL / s) for s in SOURCES), str(HERE / "harness.c"), "-lm", *libs]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, f"compiling the native core failed:\n{done.stderr}"
    return _signatures(ctypes.CDLL(str(lib)))


def _signatures(lib: ctypes.CDLL) -> ctypes.CDLL:
    sig = {
        "h_create": (P, [ctypes.c_char_p, I, P, P, P, P, P, ctypes.c_char_p, I]),
        "h_destroy": (None, [P]), "h_n_in": (I, [P]), "h_n_out": (I, [P]),
        "h_u": (DP, [P]), "h_y": (DP, [P]), "h_reset": (None, [P]),
        "h_initialize": (I, [P, ctypes.c_char_p, I]),
        "h_step": (I, [P, D, ctypes.c_char_p, I]),
        "h_run": (I, [P, D, I, DP, ctypes.POINTER(I), ctypes.c_char_p, I]),
        "h_state_size": (ctypes.c_size_t, [P]), "h_get_state": (None, [P, P]),
        "h_set_state": (I, [P, P, ctypes.c_char_p, I]), "h_arm_size": (ctypes.c_size_t, []),
        "wc_arm_init": (I, [P, I, DP, DP, D, P]),
        "wc_arm_gravity_hessian_bound": (D, [P, ctypes.POINTER(I), I]),
        "wc_arm_kinetic_energy": (D, [P, DP, DP]), "wc_arm_potential_energy": (D, [P, DP]),
        "wc_arm_energy": (D, [P, DP, DP]),
        "wc_effective_stiffness": (D, [D, D, D]), "wc_wave_power": (D, [I, DP, DP]),
        "wc_to_waves": (None, [D, I, DP, DP, DP, DP]),
        "wc_from_waves": (None, [D, I, DP, DP, DP, DP]),
        "wc_solve_small": (None, [I, DP, DP, DP]),
        "h_rng_size": (ctypes.c_size_t, []),
        "wc_rng_seed": (None, [P, ctypes.c_uint64]),
        "wc_rng_next": (ctypes.c_uint64, [P]),
        "wc_rng_random": (D, [P]),
        "wc_rng_randint": (ctypes.c_int64, [P, ctypes.c_int64, ctypes.c_int64]),
        "wc_delay_samples": (I, [D, D, ctypes.POINTER(ctypes.c_longlong), P]),
        "wc_samples_per_step": (I, [D, D, ctypes.c_char_p, ctypes.POINTER(ctypes.c_longlong),
                                    P]),
    }
    for name, (res, args) in sig.items():
        f = getattr(lib, name)
        f.restype, f.argtypes = res, args
    return lib


def doubles(values) -> ctypes.Array:
    values = list(values)
    return (D * len(values))(*values)


class NativeError(ValueError):
    """A native block refused a construction or a step (the message is the C's)."""


def native_parameters(kind: str, p) -> dict:
    """The FMU parameter values the shell gives the block: fmu_parameter_values plus the
    structure (n_links, c2_joints[k])."""
    values = fmu_parameter_values(kind, p)
    values["n_links"] = len(p["l"])
    values["network_size"] = NETWORK_SIZE
    for i, j in enumerate(p["c2_joints"]):
        values[f"c2_joints[{i + 1}]"] = int(j)
    return values


class NativeBlock:
    """One native block: inputs, outputs, step, state, as the shell drives it."""

    def __init__(self, lib: ctypes.CDLL, kind: str, values: dict):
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
        self.b = lib.h_create(kind.encode(), n, names, types, reals, ints, strings, self._err,
                              1024)
        if not self.b:
            raise NativeError(self._err.value.decode())
        self.n_in, self.n_out = lib.h_n_in(self.b), lib.h_n_out(self.b)
        self._u, self._y = lib.h_u(self.b), lib.h_y(self.b)

    def close(self) -> None:
        if self.b:
            self.lib.h_destroy(self.b)
            self.b = None

    def __del__(self):
        self.close()

    def set_inputs(self, u) -> None:
        assert len(u) == self.n_in
        for i, v in enumerate(u):
            self._u[i] = v

    def inputs(self) -> list[float]:
        return self._u[:self.n_in]

    def outputs(self) -> list[float]:
        return self._y[:self.n_out]

    def initialize(self) -> None:
        if self.lib.h_initialize(self.b, self._err, 1024):
            raise NativeError(self._err.value.decode())

    def step(self, h: float) -> None:
        if self.lib.h_step(self.b, h, self._err, 1024):
            raise NativeError(self._err.value.decode())

    def reset(self) -> None:
        self.lib.h_reset(self.b)

    def get_state(self) -> bytes:
        buf = ctypes.create_string_buffer(self.lib.h_state_size(self.b))
        self.lib.h_get_state(self.b, buf)
        return buf.raw

    def set_state(self, state: bytes) -> None:
        assert len(state) == self.lib.h_state_size(self.b)
        if self.lib.h_set_state(self.b, state, self._err, 1024):
            raise NativeError(self._err.value.decode())

    def state_floats(self) -> list[float]:
        raw = self.get_state()
        return list(struct.unpack(f"{len(raw) // 8}d", raw))


def flatten(state) -> list[float]:
    """A Python block's state tuple as the flat list of its floats, in order."""
    if isinstance(state, (tuple, list)):
        return [x for part in state for x in flatten(part)]
    return [float(state)]


def pack(floats) -> bytes:
    floats = list(floats)
    return struct.pack(f"{len(floats)}d", *floats)


# ---- the library, once per session, and the table of differences --------------------------

#: Largest |Python - C| found per check, for the closing table: name -> (difference, values).
RESULTS: dict[str, tuple[float, int]] = {}


@pytest.fixture(scope="session")
def lib(tmp_path_factory, request):
    built = build(tmp_path_factory.mktemp("native"))
    yield built
    report = request.config.pluginmanager.getplugin("terminalreporter")
    capture = request.config.pluginmanager.getplugin("capturemanager")
    if RESULTS and report is not None and capture is not None:
        with capture.global_and_fixture_disabled():
            exact = sum(1 for d, _ in RESULTS.values() if d == 0.0)
            report.write_line("")
            report.write_line(f"native core vs Python: {len(RESULTS)} checks, {exact} bit for bit, "
                              f"largest |difference| {max(d for d, _ in RESULTS.values()):.3g}")
            for name, (d, count) in RESULTS.items():
                tag = "bit for bit" if d == 0.0 else f"max |diff| {d:.3g}"
                report.write_line(f"  {name:<44} {count:>9} values  {tag}")


def difference(a, b) -> float:
    """Largest |a_i - b_i|; NaN against NaN counts as equal, NaN against a number as inf."""
    worst = 0.0
    for x, y in zip(a, b, strict=True):
        if x != y:
            d = abs(x - y) if not (math.isnan(x) or math.isnan(y)) else (
                0.0 if math.isnan(x) and math.isnan(y) else math.inf)
            worst = max(worst, d)
    return worst


def record(name: str, d: float, count: int) -> None:
    old = RESULTS.get(name, (0.0, 0))
    RESULTS[name] = (max(old[0], d), old[1] + count)
    assert d <= TOL, f"{name}: the C differs from the Python by {d:.3g} > {TOL:g}"


# ---- refusals: the same words, the same values ------------------------------------------------

#: A number in a message, as C's printf (%d, %g, %.6g, %.17g) or Python (repr, :g) prints it;
#: not the digits of a name ("q1", "dg2"; an index such as u[2] counts as a number, alike in both).
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:nan|inf|(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?)(?![\w.])",
                    re.IGNORECASE)


def words_and_values(message: str) -> tuple[str, list[float]]:
    """What a refusal says with its numbers replaced by ``#``, and those numbers as floats."""
    return NUMBER.sub("#", message), [float(x) for x in NUMBER.findall(message)]


def same_value(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def assert_same_refusal(python: str, native: str) -> None:
    """The C refuses what the Python refuses: the same words (the component, the parameter or
    input named, the kind of refusal, the expected range) and the same values, each read back
    from both messages as a float and equal. Where the Python prints a value's repr (an input,
    q1 and q_v) the C prints %.17g: both read back as the value itself; where the Python prints
    :g or .6g the C prints %g or %.6g, the same rounding of it. The text may differ (0.1 against
    0.10000000000000001)."""
    (pw, pv), (nw, nv) = words_and_values(python), words_and_values(native)
    assert nw == pw, f"the C says\n  {native}\nthe Python\n  {python}"
    assert len(nv) == len(pv) and all(map(same_value, pv, nv)), (
        f"the values differ: C {nv}, Python {pv}\n  {native}\n  {python}")


def test_refusals_compare_words_and_values():
    """The comparison itself: equal values in other formats pass, another value, another name
    or other words fail."""
    assert_same_refusal("c1: q1 = [0.1, 2.0], u[2] = nan (1e-05)",
                        "c1: q1 = [0.10000000000000001, 2], u[2] = nan (1.0000000000000001e-05)")
    for native in ("c1: q1 = [0.1, 2.5], u[2] = nan (1e-05)", "c1: q1 = [0.1, 2.0], u[3] = nan "
                   "(1e-05)", "c2: q1 = [0.1, 2.0], u[2] = nan (1e-05)",
                   "c1: q2 = [0.1, 2.0], u[2] = nan (1e-05)", "c1: q1 = [0.1, 2.0], u[2] = inf "
                   "(1e-05)", "c1: q1 = [0.1], u[2] = nan (1e-05)"):
        with pytest.raises(AssertionError):
            assert_same_refusal("c1: q1 = [0.1, 2.0], u[2] = nan (1e-05)", native)


# ---- closed loop: Python plant and controllers, each controller shadowed by its C twin -------

def run_loop(lib, name: str, values: dict, kinds, steps: int, h: float | None = None,
             noise: float = 0.0, seed: int = 0):
    """Run the Python loop (plant, `kinds` controllers, the wave lines), feeding each C block
    the inputs of its Python twin (plus seeded noise); compare every output of every step, and
    the states at the end. A step the Python refuses must be refused by the C with the same
    refusal (`assert_same_refusal`; the run ends there). Returns the number of steps taken."""
    p = resolve(values)
    h = p["dt"] if h is None else h
    rng = random.Random(seed)
    plant = BLOCKS["plant"](p)
    pairs = [(BLOCKS[k](p), NativeBlock(lib, k, native_parameters(k, p))) for k in kinds]
    for py, nat in pairs:
        assert nat.outputs() and len(nat.outputs()) == len(py.outputs)
        assert nat.inputs() == py.u, f"{py.kind}: start values of the inputs differ"
        record(name, difference(py.get_outputs(), nat.outputs()), len(py.outputs))
    lag = max(1, round(p["T_d"] / h))
    lines = {}
    for py, _ in pairs:
        out = dict(zip(py.outputs, py.get_outputs()))
        for src, dst in (("u_v", "u_2"), ("v_2", "v_v")):
            sent = {k.replace(src, dst): v for k, v in out.items() if k.startswith(src + "[")}
            if sent:
                lines[dst] = deque([sent] * lag)
    d, count = 0.0, 0
    for k in range(steps):
        signals = dict(zip(plant.outputs, plant.get_outputs()))
        for line in lines.values():
            signals.update(line.popleft())
        taus = {}
        for py, nat in pairs:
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
                record(name, d, count)
                return k
            nat.step(h)
            out = py.get_outputs()
            d = max(d, difference(out, nat.outputs()))
            count += len(out)
            named = dict(zip(py.outputs, out))
            taus.update({n: v for n, v in named.items() if n.startswith("tau[")})
            for src, dst in (("u_v", "u_2"), ("v_2", "v_v")):
                if dst in lines:
                    sent = {n.replace(src, dst): v for n, v in named.items() if n.startswith(src + "[")}
                    if sent:
                        lines[dst].append(sent)
        plant.set_inputs([taus.get(i, 0.0) for i in plant.inputs])
        plant.step(h)
    record(name, d, count)
    for py, nat in pairs:
        py_state = flatten(py.get_state())
        record(name + " (state)", difference(py_state, nat.state_floats()), len(py_state))
    return steps


N3 = {"l": (0.5, 0.5, 0.3), "m": (0.3, 0.3, 0.15)}
N2 = {"l": (0.5, 0.4), "m": (0.3, 0.2), "q0": (1.2, -0.9)}
N4 = {"l": (0.4, 0.4, 0.3, 0.2), "m": (0.3, 0.3, 0.2, 0.1), "q0": (1.3, -0.8, -0.6, 0.4)}
MODEL_ERROR = {"model_l": (0.52, 0.48, 0.31), "model_m": (0.33, 0.28, 0.15)}

#: name -> (parameters, keyword arguments of run_loop)
WAVE = {
    "VI default": ({}, {}),
    "V M_v=0.1": ({"design": "V", "M_v": 0.1}, {}),
    "V M_v=1": ({"design": "V", "M_v": 1.0}, {}),
    "VI heavy": ({"m": (2.0, 2.0, 1.0)}, {}),
    "VI c2_joints (2)": ({"c2_joints": (2,)}, {}),
    "V c2_joints (3)": ({"design": "V", "c2_joints": (3,)}, {}),
    "VI c2_joints (1, 3)": ({"c2_joints": (1, 3)}, {}),
    "V c2_joints (2, 3)": ({"design": "V", "c2_joints": (2, 3)}, {}),
    "VI n=2 c2_joints (2)": ({**N2, "c2_joints": (2,)}, {}),
    "V n=2 c2_joints (1)": ({**N2, "design": "V"}, {}),
    "VI n=4 c2_joints (2, 4)": ({**N4, "c2_joints": (2, 4)}, {}),
    "V n=4 c2_joints (1, 2)": ({**N4, "design": "V", "c2_joints": (1, 2)}, {}),
    "VI n=4 c2_joints (1, 2, 3)": ({**N4, "c2_joints": (1, 2, 3)}, {}),
    "VI model error": (MODEL_ERROR, {}),
    "V model error": ({**MODEL_ERROR, "design": "V"}, {}),
    "VI h = 4 dt": ({}, {"h": 4e-4}),
    "V h = 3 dt, T_d = 4.8 ms": ({"design": "V", "T_d": 0.0048}, {"h": 3e-4}),
    "VI T_d = 0": ({"T_d": 0.0}, {}),
    "VI random inputs": ({}, {"noise": 1e-3, "seed": 1}),
    "V random inputs": ({"design": "V", "c2_joints": (1, 3)}, {"noise": 1e-3, "seed": 2}),
}

REFERENCE = {
    "law (3) default": ({}, {}),
    "law (3) heavy": ({"m": (2.0, 2.0, 1.0)}, {}),
    "law (3) n=2": (N2, {}),
    "law (3) n=4": (N4, {}),
    "law (3) n=5": ({"l": (0.3,) * 5, "m": (0.2,) * 5, "q0": (1.4, -0.5, -0.4, -0.3, -0.2)}, {}),
    "law (3) model error": (MODEL_ERROR, {}),
    "law (3) h = 2 dt": ({}, {"h": 2e-4}),
    "law (3) random inputs": ({}, {"noise": 1e-3, "seed": 3}),
}


@pytest.mark.parametrize("name", list(WAVE))
def test_wave_blocks_equal_python(lib, name):
    """C#1 and C#2 in the wave loop: every output of 2000 steps and the final states within TOL."""
    values, kw = WAVE[name]
    assert run_loop(lib, name, values, ("c1", "c2"), 2000, **kw) == 2000


def test_diverging_loop_refused_alike(lib):
    """C#1 in Section V driving a 4-link arm whose C#2 owns the light last link diverges within
    a few milliseconds (B dt / I > 2 on that joint); the C follows the Python into it within TOL
    and refuses the first non-finite input as the Python does (`assert_same_refusal`)."""
    values = {**N4, "design": "V", "c2_joints": (2, 4)}
    steps = run_loop(lib, "V n=4 c2_joints (2, 4), diverging", values, ("c1", "c2"), 2000)
    assert 10 < steps < 100


@pytest.mark.parametrize("name", list(REFERENCE))
def test_reference_block_equals_python(lib, name):
    """Law (3) on the whole arm, undelayed: every output of 2000 steps and the final state."""
    values, kw = REFERENCE[name]
    assert run_loop(lib, name, values, ("reference",), 2000, **kw) == 2000


def random_parameters(rng: random.Random) -> dict:
    """A parameter set within the declared ranges, physically sensible (links 0.2-0.8 m, masses
    0.1-3 kg, delays up to 8 ms); some make q2bar refuse (then both must refuse alike)."""
    n = rng.choice((2, 3, 4))
    dt = rng.choice((1e-4, 2e-4, 5e-5))
    c2 = sorted(rng.sample(range(1, n + 1), rng.randint(1, n - 1)))
    values = {
        "l": tuple(rng.uniform(0.2, 0.8) for _ in range(n)),
        "m": tuple(rng.uniform(0.1, 3.0) for _ in range(n)),
        "g0": rng.uniform(0.0, 20.0), "dt": dt, "T_d": dt * rng.randint(1, 80),
        "q0": tuple(rng.uniform(-1.5, 1.5) for _ in range(n)),
        "c2_joints": tuple(c2), "design": rng.choice(("V", "VI")),
        "Kd": (rng.uniform(100, 3000), rng.uniform(100, 3000), rng.uniform(10, 300)),
        "Dd": (rng.uniform(10, 300), rng.uniform(10, 300), rng.uniform(1, 30)),
        "r_step": tuple(rng.uniform(-0.1, 0.1) for _ in range(3)),
        "b": rng.uniform(1.0, 50.0), "K": rng.uniform(200.0, 5000.0), "B": rng.uniform(5, 100),
        "M_v": rng.uniform(0.05, 1.0),
    }
    if rng.random() < 0.3:
        values["model_m"] = tuple(x * rng.uniform(0.8, 1.2) for x in values["m"])
    return values


#: The random sets whose wave loop does not take its 1500 steps: seed 6 draws a Section V loop
#: (b = 49, K = 640, a 0.1 kg first link) that blows up within 2 ms (the plant's qd[1] turns NaN
#: and C#1 refuses that input: the C in the same words, at the same step as the Python). Every
#: other set's wave loop, and law (3) with every set, take all 1500.
DIVERGES = {6}


@pytest.mark.parametrize("seed", range(8))
def test_random_parameter_sets(lib, seed):
    """Random parameter sets: the wave loop and law (3) agree within TOL for the steps they
    take, with noisy inputs (1500, or, for a set that diverges (DIVERGES), up to the step at
    which both refuse the non-finite input alike), or both refuse the construction with the same
    message."""
    rng = random.Random(1000 + seed)
    values = random_parameters(rng)
    p = resolve(values)
    try:
        BLOCKS["c1"](p)
    except ParameterError as exc:       # q2bar refused: the C must refuse it in the same words
        with pytest.raises(NativeError) as refused:
            NativeBlock(lib, "c1", native_parameters("c1", p))
        assert_same_refusal(str(exc), str(refused.value))
        RESULTS["random sets refused alike"] = (0.0, RESULTS.get("random sets refused alike",
                                                                 (0, 0))[1] + 1)
    else:
        steps = run_loop(lib, "random parameter sets (wave)", values, ("c1", "c2"), 1500,
                         noise=1e-4, seed=seed)
        assert (0 < steps < 1500) if seed in DIVERGES else steps == 1500
    assert run_loop(lib, "random parameter sets (law (3))", values, ("reference",), 1500,
                    noise=1e-4, seed=seed) == 1500


# ---- errors: the Python's refusals, the same words and values ---------------------------------

def pair(lib, kind: str, values: dict | None = None, p: dict | None = None):
    p = resolve(values or {}) if p is None else p
    return BLOCKS[kind](p), NativeBlock(lib, kind, native_parameters(kind, p))


def refusals(python_call, native_call) -> tuple[str, str]:
    """The messages with which the Python and the C refuse the same thing (both must; the
    Python's round raises OverflowError on an infinity)."""
    with pytest.raises((ValueError, OverflowError)) as py:
        python_call()
    with pytest.raises(NativeError) as nat:
        native_call()
    return str(py.value), str(nat.value)


@pytest.mark.parametrize("kind", ["c1", "c2", "reference"])
def test_non_finite_input_refused_in_python_words(lib, kind):
    """A NaN or infinite input: refused naming the input (first one found), state untouched."""
    py, nat = pair(lib, kind, {"c2_joints": (1, 3)} if kind != "reference" else None)
    before = nat.get_state()
    for index in (0, len(py.inputs) // 2, len(py.inputs) - 1):
        for bad in (math.nan, math.inf, -math.inf):
            u = list(py.input_start.values())
            u[index] = bad
            u[-1] = math.nan if index != len(u) - 1 else u[-1]   # a second one, later
            py.set_inputs(u)
            nat.set_inputs(u)
            a, b = refusals(lambda: py.step(1e-4), lambda: nat.step(1e-4))
            assert_same_refusal(a, b)
            assert f"input {py.inputs[index]} = " in b
            assert nat.get_state() == before


@pytest.mark.parametrize("h", [1.5e-4, 0.0, -1e-4, 0.5e-4, 2.5e-4, 1e-4 * (1 + 1e-8), 7.0001e-4,
                               math.nan, math.inf, -math.inf])
def test_step_not_whole_samples_refused_in_python_words(lib, h):
    """A step that is no whole number of samples: the same refusal. A NaN or infinite h (no
    whole number at all) the Python's round refuses in CPython's words ("cannot convert float
    NaN to integer"); the C with the block's own, naming h: the step, dt, h and h/dt."""
    for kind in ("c1", "c2", "reference"):
        py, nat = pair(lib, kind)
        a, b = refusals(lambda: py.step(h), lambda: nat.step(h))
        if math.isfinite(h):
            assert_same_refusal(a, b)
        else:
            assert a.startswith("cannot convert float")
            words, values = words_and_values(b)
            assert words == (f"{kind} is sampled every dt = # s: a communication step of # s is "
                             "not a whole number of samples (#)"), b
            assert values[0] == 1e-4 and same_value(values[1], h) and same_value(values[2], h)


def test_step_within_whole_tolerance_runs_as_python(lib):
    """h = 3 dt (1 + 1e-10) is 3 samples for both."""
    for kind in ("c1", "c2", "reference"):
        py, nat = pair(lib, kind, {"design": "V"})
        for _ in range(50):
            py.step(3e-4 * (1 + 1e-10))
            nat.step(3e-4 * (1 + 1e-10))
        record("h within the whole-sample tolerance", difference(py.get_outputs(),
                                                                 nat.outputs()), len(py.outputs))


def test_qbar_refused_at_construction_in_python_words(lib):
    """K = 1 Nm/rad: K_c below the gravity Hessian bound, so C#1 cannot be built (Remark 1);
    C#2, which needs no q2bar, builds in both."""
    p = resolve({"K": 1.0})
    a, b = refusals(lambda: BLOCKS["c1"](p),
                    lambda: NativeBlock(lib, "c1", native_parameters("c1", p)))
    assert_same_refusal(a, b)
    assert "q2bar cannot be computed" in b
    py, nat = pair(lib, "c2", p=p)
    record("C#2 with K = 1", difference(py.get_outputs(), nat.outputs()), len(py.outputs))


@pytest.mark.parametrize("design", ["V", "VI"])
def test_qbar_not_converging_in_step_in_python_words(lib, design):
    """qbar_max_iter = 1: the first sample's iteration cannot converge; the message carries
    q1 and q_v (the C's %.17g reads back as the values the Python's repr shows), and the state
    is the Python's (unchanged)."""
    py, nat = pair(lib, "c1", {"qbar_max_iter": 1, "design": design, "c2_joints": (1, 2)})
    u = [x + 0.01 * (i + 1) for i, x in enumerate(py.input_start.values())]
    py.set_inputs(u)
    nat.set_inputs(u)
    a, b = refusals(lambda: py.step(1e-4), lambda: nat.step(1e-4))
    assert_same_refusal(a, b)
    assert "did not converge in 1 iterations" in b
    q1 = [float(x) for x in re.search(r"q1 = \[(.*?)\]", b).group(1).split(", ")]
    assert q1 == [u[i] for i, name in enumerate(py.inputs) if name.startswith("q[")]
    state = flatten(py.get_state())
    record("q2bar refused in a step (state)", difference(state, nat.state_floats()), len(state))


@pytest.mark.parametrize("joints", [(1, 2, 3), (1, 1), (4,), (0,), (2, 0), (3, 1, 2)])
@pytest.mark.parametrize("kind", ["c1", "c2"])
def test_bad_joint_sets_refused_in_python_words(lib, kind, joints):
    p = dict(resolve({}))
    p["c2_joints"] = joints
    a, b = refusals(lambda: BLOCKS[kind](p),
                    lambda: NativeBlock(lib, kind, native_parameters(kind, p)))
    assert_same_refusal(a, b)
    assert "'c2_joints'" in b


def test_unknown_design_and_missing_parameter_refused(lib):
    p = dict(resolve({}))
    p["design"] = "VII"
    a, b = refusals(lambda: BLOCKS["c1"](p),
                    lambda: NativeBlock(lib, "c1", native_parameters("c1", p)))
    assert a.startswith(b)      # the Python adds difflib's "did you mean" to the same words
    values = native_parameters("c1", resolve({}))
    del values["Dd[2]"]
    with pytest.raises(NativeError, match=r"c1: parameter Dd has 1 values \(Dd\[1\]...\), "
                                          r"expected 3"):
        NativeBlock(lib, "c1", values)
    values = native_parameters("reference", resolve({}))
    del values["n_links"]
    with pytest.raises(NativeError, match="reference: parameter n_links"):
        NativeBlock(lib, "reference", values)


# ---- state: bytes of the Python's state floats; get/set replays bit for bit -----------------

def drive(blocks, start, steps: int, seed: int, h: float = 1e-4) -> list[list[float]]:
    """Step every block with the same seeded inputs around `start`; the outputs of each step."""
    rng = random.Random(seed)
    out = []
    for _ in range(steps):
        u = [v + rng.gauss(0.0, 1e-3) for v in start]
        row = []
        for b in blocks:
            b.set_inputs(u)
            b.step(h)
            row += b.get_outputs() if hasattr(b, "get_outputs") else b.outputs()
        out.append(row)
    return out


@pytest.mark.parametrize("kind,values", [("c1", {"design": "V"}), ("c1", {"c2_joints": (2, 3)}),
                                         ("c2", {"c2_joints": (1, 3)}), ("reference", {})])
def test_state_round_trip_and_python_state(lib, kind, values):
    """get_state, more steps, set_state: the steps replay bit for bit; the C's state is the
    Python's get_state floats in order, and the C continues from a Python state as the Python;
    reset returns to the start values."""
    py, nat = pair(lib, kind, values)
    start = list(py.input_start.values())
    initial = nat.outputs()
    drive([nat], start, 300, seed=1)
    saved = nat.get_state()
    first = drive([nat], start, 200, seed=2)
    nat.set_state(saved)
    assert nat.get_state() == saved
    assert drive([nat], start, 200, seed=2) == first            # bit for bit
    drive([py], start, 300, seed=3)
    nat.set_state(pack(flatten(py.get_state())))
    assert nat.get_state() == pack(flatten(py.get_state()))
    both = drive([py, nat], start, 300, seed=4)
    half = len(both[0]) // 2
    record("continued from a Python state", max(difference(r[:half], r[half:]) for r in both),
           len(both) * half)
    nat.reset()
    assert nat.outputs() == initial and nat.inputs() == start


# ---- the pieces: arm.c, solve_small, the rules -----------------------------------------------

class NativeArm:
    """A wc_arm in a ctypes buffer, with PlanarArm's methods under their Python names."""

    def __init__(self, lib, l, m, g0):
        self.lib, self.n = lib, len(l)
        self.buf = ctypes.create_string_buffer(lib.h_arm_size())
        assert lib.wc_arm_init(self.buf, self.n, doubles(l), doubles(m), g0, None) == 0

    def _call(self, name, *vectors, size=None):
        out = (D * (size or self.n))()
        getattr(self.lib, "wc_arm_" + name)(self.buf, *map(doubles, vectors), out)
        return list(out)

    def rk4_step(self, q, qd, tau, dt):
        qn, vn = (D * self.n)(), (D * self.n)()
        self.lib.wc_arm_rk4_step(self.buf, doubles(q), doubles(qd), doubles(tau), D(dt), qn, vn)
        return list(qn), list(vn)

    def kinematics(self, q):
        pose, J = (D * 3)(), [(D * self.n)() for _ in range(3)]
        self.lib.wc_arm_kinematics(self.buf, doubles(q), pose, *J)
        return list(pose), [list(row) for row in J]

    def gravity_and_pose(self, q, which=""):
        g, pose = (D * self.n)(), (D * 3)()
        getattr(self.lib, "wc_arm_gravity_and_pose" + which)(self.buf, doubles(q), g, pose)
        return list(g), list(pose)


def test_arm_equals_python(lib):
    """Every PlanarArm function of 1 to 6 links at 200 random states each, both paths of the
    dynamics and of gravity_and_pose for 3 links: within TOL (bit for bit expected)."""
    rng = random.Random(7)
    d, count = 0.0, 0
    for n in range(1, 7):
        for _ in range(200):
            l = [rng.uniform(0.05, 2.0) for _ in range(n)]
            m = [rng.uniform(0.01, 10.0) for _ in range(n)]
            g0 = rng.uniform(0.0, 20.0)
            py, nat = PlanarArm(l, m, g0), NativeArm(lib, l, m, g0)
            q, qd, tau = ([rng.uniform(-4, 4) for _ in range(n)] for _ in range(3))
            dt = rng.choice((1e-4, 1e-3))
            pairs = [
                (py.forward_kinematics(q), nat._call("forward_kinematics", q, size=3)),
                ([x for p in py.joint_positions(q) for x in p],
                 nat._call("joint_positions", q, size=2 * n + 2)),
                (py.kinematics(q)[0] + [x for r in py.kinematics(q)[1] for x in r],
                 nat.kinematics(q)[0] + [x for r in nat.kinematics(q)[1] for x in r]),
                ([x for r in py.mass_matrix(q) for x in r], nat._call("mass_matrix", q,
                                                                        size=n * n)),
                (py.coriolis(q, qd), nat._call("coriolis", q, qd)),
                (py.gravity(q), nat._call("gravity", q)),
                ([x for r in py.gravity_hessian(q) for x in r],
                 nat._call("gravity_hessian", q, size=n * n)),
                (py.forward_dynamics(q, qd, tau), nat._call("forward_dynamics", q, qd, tau)),
                (py._forward_dynamics_n(q, qd, tau), nat._call("forward_dynamics_n", q, qd, tau)),
                (sum(py.rk4_step(q, qd, tau, dt), []), sum(nat.rk4_step(q, qd, tau, dt), [])),
                (sum(py.gravity_and_pose(q), []), sum(nat.gravity_and_pose(q), [])),
                (sum(py._gravity_and_pose_n(q), []), sum(nat.gravity_and_pose(q, "_n"), [])),
                ([py.kinetic_energy(q, qd), py.potential_energy(q), py.energy(q, qd)],
                 [lib.wc_arm_kinetic_energy(nat.buf, doubles(q), doubles(qd)),
                  lib.wc_arm_potential_energy(nat.buf, doubles(q)),
                  lib.wc_arm_energy(nat.buf, doubles(q), doubles(qd))]),
            ]
            joints = sorted(rng.sample(range(n), rng.randint(1, n)))
            pairs.append(([py.gravity_hessian_bound(joints)],
                          [lib.wc_arm_gravity_hessian_bound(nat.buf, (I * len(joints))(*joints),
                                                            len(joints))]))
            if n == 3:
                pairs.append((py._forward_dynamics_3(q, qd, tau),
                              nat._call("forward_dynamics_3", q, qd, tau)))
                pairs.append((sum(py._gravity_and_pose_3(q), []),
                               sum(nat.gravity_and_pose(q, "_3"), [])))
            for a, b in pairs:
                d = max(d, difference(a, b))
                count += len(a)
    record("arm.c functions, 1-6 links", d, count)


def test_solve_small_and_waves_equal_python(lib):
    """solve_small (partial pivoting, 1 to 6 unknowns, zero pivots' rows skipped alike) and the
    wave functions of wave.c on random values."""
    from wavecosim.controllers import effective_stiffness, from_waves, to_waves, wave_power
    rng = random.Random(8)
    d, count = 0.0, 0
    for _ in range(500):
        n = rng.randint(1, 6)
        A = [[rng.choice((0.0, rng.uniform(-5, 5))) for _ in range(n)] for _ in range(n)]
        for i in range(n):
            A[i][i] += 10.0 * rng.choice((1, -1))
        y = [rng.uniform(-5, 5) for _ in range(n)]
        x = (D * n)()
        lib.wc_solve_small(n, doubles(sum(A, [])), doubles(y), x)
        d, count = max(d, difference(solve_small(A, y), list(x))), count + n
        b = 10 ** rng.uniform(-1, 3)
        xd, F = [rng.uniform(-9, 9) for _ in range(n)], [rng.uniform(-99, 99) for _ in range(n)]
        u, v, xd2, F2 = ((D * n)() for _ in range(4))
        lib.wc_to_waves(b, n, doubles(xd), doubles(F), u, v)
        lib.wc_from_waves(b, n, u, v, xd2, F2)
        pu, pv = to_waves(b, xd, F)
        pxd, pF = from_waves(b, pu, pv)
        T_d, K = rng.uniform(0, 0.01), rng.uniform(1, 1e4)
        for a, c in ((pu + pv + pxd + pF, list(u) + list(v) + list(xd2) + list(F2)),
                     ([wave_power(pu, pv)], [lib.wc_wave_power(n, u, v)]),
                     ([effective_stiffness(T_d, b, K)], [lib.wc_effective_stiffness(T_d, b, K)])):
            d, count = max(d, difference(a, c)), count + len(a)
    record("solve_small and wave.c", d, count)


def test_whole_samples_rules_in_python_words(lib):
    """delay_samples and samples_per_step: the same counts, the same refusals."""
    n = ctypes.c_longlong()
    err = ctypes.create_string_buffer(1024)
    for T_d, dt in ((0.006, 1e-4), (0.0061, 1e-4), (0.0, 1e-4), (0.3, 1e-3), (1e-4 / 3, 1e-4),
                    (2.5e-4, 1e-4), (3.5e-4, 1e-4), (7e-4 * (1 + 1e-10), 1e-4)):
        for python, native in ((lambda: delay_samples(T_d, dt),
                                lambda: lib.wc_delay_samples(T_d, dt, ctypes.byref(n), err)),
                               (lambda: samples_per_step(T_d, dt, "c1"),
                                lambda: lib.wc_samples_per_step(T_d, dt, b"c1", ctypes.byref(n),
                                                                err))):
            try:
                expected = python()
            except ValueError as exc:
                assert native() != 0
                assert_same_refusal(str(exc), err.value.decode())
            else:
                assert native() == 0 and n.value == expected


# ---- the network line: SplitMix64, NetworkChannel, NetworkBlock --------------------------------

class NativeRng:
    """A wc_rng (fmus/compiled/rng.c) in a ctypes buffer, with SplitMix64's method names."""

    def __init__(self, lib, seed: int):
        self.lib = lib
        self.buf = ctypes.create_string_buffer(lib.h_rng_size())
        lib.wc_rng_seed(self.buf, seed)

    def next64(self) -> int:
        return self.lib.wc_rng_next(self.buf)

    def random(self) -> float:
        return self.lib.wc_rng_random(self.buf)

    def randint(self, lo: int, hi: int) -> int:
        return self.lib.wc_rng_randint(self.buf, lo, hi)


def test_rng_gives_the_definitions_table(lib):
    """rng.c draws the table written from the definition (tests/core/test_rng.py: printed by a
    transcription of the reference codes, not by this code): the first outputs, doubles and
    integers in [-3, 3] of seeds 0 and 12345, and a range wide enough to exercise the rejection
    (the state after it shows that it consumed exactly the reference's draws)."""
    from tests.core.test_rng import DOUBLES, INTS, NEXT, WIDE
    for seed in NEXT:
        g = NativeRng(lib, seed)
        assert [g.next64() for _ in range(8)] == NEXT[seed]
        g = NativeRng(lib, seed)
        assert [g.random() for _ in range(8)] == DOUBLES[seed]
        g = NativeRng(lib, seed)
        assert [g.randint(-3, 3) for _ in range(8)] == INTS[seed]
        values, draws, state = WIDE[seed]
        g = NativeRng(lib, seed)
        assert [g.randint(0, 2 ** 62) for _ in range(8)] == values
        assert struct.unpack("Q", g.buf.raw[:8])[0] == state


def test_rng_streams_equal_python(lib):
    """rng.c and controllers/rng.py: the same outputs, doubles and integers, interleaved as the
    channel draws them, for small and huge seeds and ranges (the 128-bit product of Lemire's
    method from 32-bit halves in C, Python's integers in Python; ranges up to 2**63 - 1, some
    rejecting often)."""
    from wavecosim.controllers.rng import SplitMix64
    rng = random.Random(5)
    spans = (0, 1, 2, 6, 20, 60, 1000, 2 ** 32, 2 ** 40, 3 * 2 ** 61, 2 ** 62, 2 ** 63 - 1)
    for seed in (0, 1, 42, 12345, 2 ** 31 - 1, 2 ** 32 + 7, 2 ** 63 + 11, 2 ** 64 - 1):
        py, nat = SplitMix64(seed), NativeRng(lib, seed)
        for _ in range(3000):
            what = rng.randrange(3)
            if what == 0:
                assert nat.next64() == py.next64(), seed
            elif what == 1:
                assert nat.random() == py.random(), seed
            else:
                span = rng.choice(spans)
                lo = rng.randint(-2 ** 62, 2 ** 62 - 1 - span) if span < 2 ** 62 else -span // 2
                assert nat.randint(lo, lo + span) == py.randint(lo, lo + span), (seed, lo, span)
        assert struct.unpack("Q", nat.buf.raw[:8])[0] == py.getstate()


def network_pair(lib, values: dict, w0):
    p = resolve(values)
    py = BLOCKS["network"](p, size=NETWORK_SIZE)
    nat = NativeBlock(lib, "network", native_parameters("network", p))
    for b in (py, nat):
        b.set_inputs(w0)
        b.initialize()
    return py, nat


def write_trace(path: Path, rng: random.Random, dt: float = 1e-4) -> str:
    """A trace of 300 delays in every form the format allows (read_delay_trace): decimal and
    exponent forms, signs, a leading point, blanks and comments around, CR LF line ends."""
    forms = (repr, lambda x: f"{x:e}", lambda x: f"+{x:.6f}", lambda x: f"{x:.6f}"[1:],
             lambda x: f"{x * 1e4:g}E-4", lambda x: f"{x * 1e3:g}e-3")
    how = random.Random(len(forms))           # the forms: not drawn from rng (the delays)
    lines = ["# per-packet delays in s", ""]
    for _ in range(300):
        commented = rng.random() < 0.3
        x = how.choice(forms)(rng.randint(1, 90) * dt)
        lines.append(f"  {x}   # packet" if commented else how.choice((x, f"\t{x}\v\f", f"{x}#")))
    path.write_text("\r\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


#: name -> (network parameters, communication step in samples)
NETWORK = {
    "network constant delay": ({}, 1),
    "network jitter": ({"jitter": 0.002}, 1),
    "network jitter, passivity": ({"jitter": 0.003, "passivity": "on"}, 1),
    "network Bernoulli loss, zero": ({"loss": 0.2, "loss_policy": "zero"}, 1),
    "network Gilbert-Elliott, jitter, passivity": ({"p_gb": 0.05, "p_bg": 0.3, "jitter": 0.001,
                                                    "passivity": "on"}, 1),
    "network bounds": ({"jitter": 0.004, "delay_min": 0.004, "delay_max": 0.007}, 1),
    "network latency_added 1, jitter": ({"latency_added": 1, "jitter": 0.001}, 1),
    "network latency_added 2, loss, zero": ({"latency_added": 2, "loss": 0.1,
                                             "loss_policy": "zero"}, 1),
    "network trace": ({"delay_trace": "TRACE"}, 1),
    "network trace, passivity, latency_added 1": ({"delay_trace": "TRACE", "passivity": "on",
                                                   "latency_added": 1}, 1),
    "network h = 3 dt, jitter, loss": ({"jitter": 0.002, "loss": 0.05, "seed": 2**31 - 1}, 3),
    "network congestion": ({"queue_fill": 0.5, "delay_min": 0.004, "delay_max": 0.009}, 1),
    "network congestion, jitter, passivity": ({"queue_fill": 2.0, "jitter": 0.001,
                                               "passivity": "on", "latency_added": 1}, 1),
}


@pytest.mark.parametrize("name", list(NETWORK))
def test_network_block_equals_python(lib, tmp_path, name):
    """The network block fed 3000 samples of noisy waves: every output (the waves and the
    monitors) within TOL; a saved state replays bit for bit."""
    values, n = NETWORK[name]
    rng = random.Random(len(name))
    traced = values.get("delay_trace") == "TRACE"
    if traced:
        values = {**values, "delay_trace": write_trace(tmp_path / "trace.txt", rng)}
    w0 = [0.7, -1.3][:NETWORK_SIZE]
    py, nat = network_pair(lib, values, w0)
    record(name, difference(py.get_outputs(), nat.outputs()), len(py.outputs))
    d, count, saved, replay, later = 0.0, 0, None, [], []
    for k in range(3000 // n):
        u = [w + math.sin(0.01 * k + i) + rng.gauss(0.0, 0.3) for i, w in enumerate(w0)]
        for b in (py, nat):
            b.set_inputs(u)
            b.step(n * 1e-4)
        out = py.get_outputs()
        d, count = max(d, difference(out, nat.outputs())), count + len(out)
        if k == 1500 // n:
            saved, py_saved = nat.get_state(), flatten(py.get_state())
        elif saved is not None:
            replay.append(u)
            later.append(nat.outputs())
    record(name, d, count)
    c = py.channel      # the run exercised what it names
    assert (c.n_clipped > 0) == (values.get("passivity") == "on"), c.n_clipped
    assert (c.n_lost > 0) == any(values.get(x) for x in ("loss", "p_gb")), c.n_lost
    assert (c.n_dropped > 0) == bool(values.get("jitter") or values.get("queue_fill") or traced), c.n_dropped
    floats = struct.unpack(f"{len(saved) // 8}d", saved)
    assert len(saved) % 8 == 0 and all(map(math.isfinite, floats))   # a vector of numbers
    assert list(floats) == py_saved       # the declared state, slot for slot (==)
    broken = list(floats)
    broken[2] = 0.5                       # the Gilbert-Elliott state: 0 or 1
    with pytest.raises(NativeError, match=r"network: not a state of this channel \(bad = 0.5: "
                                          r"expected a whole number in \[0, 1\]\)"):
        nat.set_state(pack(broken))
    nat.set_state(saved)
    for u, out in zip(replay, later):
        nat.set_inputs(u)
        nat.step(n * 1e-4)
        assert nat.outputs() == out


def test_network_refusals_in_python_words(lib, tmp_path):
    """What NetworkChannel and read_delay_trace refuse, the C refuses: the same words, the
    same values (`assert_same_refusal`); a trace file's lines that are no delay by its format
    (inf, nan, hexadecimal, '_', a lone exponent or sign, a NUL byte) alike."""
    def trace(name: str, text: str) -> str:
        (tmp_path / name).write_bytes(text.encode("utf-8"))
        return str(tmp_path / name)
    cases = [{"latency_added": 60}, {"T_d": 0.0}, {"jitter": 0.00015},
             {"delay_min": 0.00005}, {"delay_min": 0.0001, "latency_added": 1},
             {"delay_max": 0.005}, {"delay_min": 0.007}, {"loss": 0.1, "p_gb": 0.1},
             {"jitter": 0.001, "delay_trace": trace("ok.txt", "0.001\n")},
             {"queue_fill": 0.5, "delay_trace": trace("ok.txt", "0.001\n")},
             {"delay_trace": str(tmp_path / "missing.txt")},
             {"delay_trace": str(tmp_path)},
             {"delay_trace": trace("text.txt", "0.001\n\n two ms # no\n")},
             {"delay_trace": trace("half.txt", "0.001\n0.00015\n")},
             {"delay_trace": trace("zero.txt", "0.0\n")},
             {"delay_trace": trace("none.txt", "# nothing\n\n")},
             {"delay_trace": trace("quote's.txt", "x")}]
    for i, line in enumerate(("inf", "-inf", "nan", "1_0e-3", "0x1p-10", "1e", "+", ".", "e-3",
                              "0.001 0.002", "1,5e-3", "0.001\r0.002")):
        cases.append({"delay_trace": trace(f"bad{i}.txt", f"0.001\n  {line}  # a comment\n")})
    cases.append({"delay_trace": trace("huge.txt", "1e300\n-0.001\n")})
    for values in cases:
        p = resolve(values)
        a, b = refusals(lambda: BLOCKS["network"](p, size=NETWORK_SIZE),
                        lambda: NativeBlock(lib, "network", native_parameters("network", p)))
        assert_same_refusal(a, b)
        assert b.startswith("network "), b
    # a NUL byte before the comment: no delay (the C's message shows the line up to it)
    for i, line in enumerate(("0.001\x00", "\x00", "\x000.001")):
        p = resolve({"delay_trace": trace(f"nul{i}.txt", f"0.001\n{line} # \x00\n")})
        a, b = refusals(lambda: BLOCKS["network"](p, size=NETWORK_SIZE),
                        lambda: NativeBlock(lib, "network", native_parameters("network", p)))
        for m in (a, b):
            assert m.startswith(f"network parameter 'delay_trace' = '{tmp_path}/nul{i}.txt': "
                                "line 2: '") and m.endswith("' is not a delay in s"), m
    p = resolve({"delay_trace": trace("nul-comment.txt", "0.001 # \x00\n")})     # accepted
    assert BLOCKS["network"](p, size=NETWORK_SIZE).trace == (10,)
    NativeBlock(lib, "network", native_parameters("network", p)).close()
    py, nat = network_pair(lib, {}, [0.0] * NETWORK_SIZE)
    for h in (1.5e-4, 0.0):
        a, b = refusals(lambda: py.step(h), lambda: nat.step(h))
        assert_same_refusal(a, b)
        assert "not a whole number of samples" in b
    py.set_inputs([1.0, math.inf])
    nat.set_inputs([1.0, math.inf])
    a, b = refusals(lambda: py.step(1e-4), lambda: nat.step(1e-4))
    assert_same_refusal(a, b)
    assert b == "network: input u[2] = inf is not finite"

"""The built FMUs of both flavours, loaded by fmpy: the Python flavour (the Python core behind
wavecosim's C shell, fixture ``fmu_dir``) and the compiled one (the equations in C, fixture
``compiled_dir``). Each test runs once per flavour (fixture ``flavour_dir``, tests/conftest.py)
with the same assertions, unless it says where and why the flavours differ: validation,
capability flags and variables, agreement with the blocks they wrap (walls and hands inside the
plant), the whole state, refused parameters, inputs and steps logged in the core's own words,
isolation of instances; for the Python flavour alone, the core it carries in its resources."""

import json
import math
import os
import random
import re
import subprocess
import sys
from pathlib import Path

import fmpy
import pytest
from fmpy.validation import validate_fmu

from wavecosim.cosim.component import state_floats
from wavecosim.cosim.fmu import FmuComponent, FmuError
from wavecosim.fmus.blocks import BLOCK_PARAMETERS, BLOCKS, fmu_parameter_values, resolve
from wavecosim.fmus.build import FMUS, read_config, source_hash

KINDS = [spec.kind for spec in FMUS]
ROOT = Path(__file__).resolve().parents[2]
DT = 1e-4

#: Environments of the plant: a wall (tilted, damped, with friction), a hand.
WALL = {"k_w": 1e4, "c_w": 20.0, "c_t": 3.0, "wall_point": (0.78, 0.0),
        "wall_normal": (-1.0, 0.25)}
HAND = {"k_h": (50.0, 80.0, 2.0), "c_h": (5.0, 4.0, 0.3), "r_h": (0.7, 0.1, -1.0)}
#: name -> (kind, parameters): every FMU with the defaults, and the other paths of their code.
CASES = {
    **{kind: (kind, {}) for kind in KINDS},
    "plant wall": ("plant", WALL),
    "plant hand": ("plant", HAND),
    "plant wall hand": ("plant", {**WALL, **HAND}),
    "c1 V M_v=1": ("c1", {"design": "V", "M_v": 1.0}),
    "c2 B=55": ("c2", {"B": 55.0}),
    "delay T_d=0.3ms": ("delay", {"T_d": 0.0003}),
    "delay T_d=0": ("delay", {"T_d": 0.0}),
    "environment wall hand": ("environment", {**WALL, **HAND}),
    "network jitter loss passivity": ("network", {"jitter": 3e-4, "loss": 0.05,
                                                  "passivity": "on", "seed": 11}),
    "network burst zero latency": ("network", {"p_gb": 0.05, "p_bg": 0.3, "loss_policy": "zero",
                                               "latency_added": 1}),
}
#: The state round trip's cases: every FMU's defaults and a run of each other kind of state.
STATE_CASES = [*KINDS, "plant hand", "c2 B=55", "delay T_d=0", "environment wall hand",
               "network burst zero latency"]


def path_of(folder, kind):
    return Path(folder) / next(s.file for s in FMUS if s.kind == kind)


def component(folder, kind, values=None, name=None):
    """The FMU of ``kind`` as a component with the parameters ``values`` (block names), and
    the resolved parameters."""
    p = resolve(values or {})
    return FmuComponent(name or kind, path_of(folder, kind),
                        parameters=fmu_parameter_values(kind, p), timing=BLOCKS[kind].timing), p


def make_block(kind, p):
    """The block an FMU of the paper's structure wraps (the delay line 1 signal wide, the
    network 2 n_links)."""
    sizes = {"delay": 1, "network": 2 * len(p["l"])}
    return BLOCKS[kind](p, size=sizes[kind]) if kind in sizes else BLOCKS[kind](p)


def started(folder, kind, values=None, name=None):
    """A component of the FMU of ``kind`` in step mode at t = 0, and its block twin."""
    comp, p = component(folder, kind, values, name)
    comp.setup(0.0, DT)
    comp.exit_initialization()
    return comp, make_block(kind, p)


def inputs(block, rng, n, scale=0.05, wrench=0.0):
    """n input vectors near the block's start values (a physically sane neighbourhood); the
    plant also gets tip wrenches of up to ``wrench`` on half of the steps (zero on the others:
    its free-space path)."""
    rows = []
    for _ in range(n):
        u = [block.input_start[v] + rng.uniform(-scale, scale) for v in block.inputs]
        if block.kind == "plant":
            u[-3:] = [rng.uniform(-wrench, wrench) if rng.random() < 0.5 else 0.0
                      for _ in range(3)]
        rows.append(u)
    return rows


def block_values(values: dict) -> dict:
    """FMU parameter values (``m[2]`` for one element of a vector) as the block's parameters."""
    defaults, out = resolve({}), {}
    for name, value in values.items():
        element = re.fullmatch(r"(\w+)\[(\d+)\]", name)
        if element:
            name, i = element.group(1), int(element.group(2)) - 1
            vector = list(out.get(name, defaults[name]))
            vector[i] = value
            value = tuple(vector)
        out[name] = value
    return out


def error_line(text: str) -> str:
    """A message as the component's log holds one the FMU logged with fmi2Error."""
    return f"[error] logStatusError: {text}"


# ---- what the FMUs are ----------------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_every_fmu_passes_fmpy_validation(flavour_dir, kind):
    """fmpy.validation reports no problem at all (model description, structure, start values)."""
    assert validate_fmu(str(path_of(flavour_dir, kind))) == []


@pytest.mark.parametrize("kind", KINDS)
def test_capability_flags_and_variables_say_the_truth(flavour, flavour_dir, kind):
    """No external tool; variable communication steps; whole-state get/set and serialization;
    a unique model identifier; every block parameter is an FMU parameter whose start value is
    the declared default (vectors element by element, each with its unit); the inputs and
    outputs are the block's, in its order; every variable is described; the build
    configuration carries the structure, the source hash and the flavour's shell; the
    description says what runs the FMU (the flavours differ here, on purpose: the Python
    flavour's core travels in its resources, the compiled one needs no Python)."""
    md = fmpy.read_model_description(str(path_of(flavour_dir, kind)))
    cs = md.coSimulation
    assert cs.needsExecutionTool is False
    assert cs.canHandleVariableCommunicationStepSize is True
    assert cs.canGetAndSetFMUstate is True and cs.canSerializeFMUstate is True
    assert cs.canBeInstantiatedOnlyOncePerProcess is False
    assert cs.modelIdentifier == next(s.class_name for s in FMUS if s.kind == kind)
    variables = {v.name: v for v in md.modelVariables}
    defaults = resolve({})
    for name in BLOCKS[kind].parameters:
        spec = BLOCK_PARAMETERS[name]
        if spec.kind == "vector":
            for i, x in enumerate(defaults[name]):
                v = variables[f"{name}[{i + 1}]"]
                assert v.causality == "parameter" and float(v.start) == x
                assert v.unit
        else:
            v = variables[name]
            assert v.causality == "parameter"
            assert (v.start == defaults[name]) or (float(v.start) == float(defaults[name]))
    block = make_block(kind, defaults)
    assert [v.name for v in md.modelVariables if v.causality == "input"] == list(block.inputs)
    assert [v.name for v in md.modelVariables if v.causality == "output"] == list(block.outputs)
    assert all(v.description for v in md.modelVariables)
    config = read_config(path_of(flavour_dir, kind))
    assert config["n_links"] == 3 and config["c2_joints"] == [1]
    assert config["source_hash"] == source_hash() and config["flavour"] == flavour
    says = {"python": "the core travels in resources/", "compiled": "no Python needed"}
    assert says[flavour] in md.description
    assert says["compiled" if flavour == "python" else "python"] not in md.description


@pytest.mark.parametrize("kind", KINDS)
def test_both_flavours_describe_the_same_variables_and_capabilities(fmu_dir, compiled_dir,
                                                                    kind):
    """The compiled FMU's model description is the Python flavour's: every variable (name,
    value reference, type, causality, variability, initial, start, unit, description) and the
    capability flags, equal (==)."""
    ours = fmpy.read_model_description(str(path_of(compiled_dir, kind)))
    theirs = fmpy.read_model_description(str(path_of(fmu_dir, kind)))
    for flag in ("needsExecutionTool", "canHandleVariableCommunicationStepSize",
                 "canGetAndSetFMUstate", "canSerializeFMUstate",
                 "canBeInstantiatedOnlyOncePerProcess", "canInterpolateInputs",
                 "modelIdentifier"):
        assert getattr(ours.coSimulation, flag) == getattr(theirs.coSimulation, flag), flag

    def table(md):
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial,
                 v.start, v.unit, v.description) for v in md.modelVariables]
    assert table(ours) == table(theirs) and len(table(ours)) >= 4   # the delay line's 4


# ---- equal to the blocks --------------------------------------------------------------------

@pytest.mark.parametrize("case", list(CASES))
def test_fmu_equals_its_python_block_bit_for_bit(flavour_dir, case):
    """300 steps of random inputs (for the plant random tip wrenches too, with walls and hands
    inside it): every output after every step, and the initial ones, equal the Python block's
    exactly (==). The Python flavour runs that block's code; the C follows the Python's
    operations in order, built without contraction."""
    kind, values = CASES[case]
    comp, block = started(flavour_dir, kind, values)
    rng = random.Random(f"{kind}{sorted(values)}")
    try:
        assert comp.get_outputs() == block.get_outputs()
        for k, u in enumerate(inputs(block, rng, 300, wrench=20.0)):
            comp.set_inputs(u)
            comp.do_step(k * DT, DT)
            block.set_inputs(u)
            block.step(DT)
            assert comp.get_outputs() == block.get_outputs(), f"step {k}"
    finally:
        comp.terminate()


def test_plant_in_contact_moves_and_the_wall_pushes(flavour_dir):
    """The plant with a stiff wall crossing its start pose: the in-plant wrench pushes out along
    the normal (F_env.x < -100 N, 1.2 cm inside a 1e5 N/m wall), the joints move, and 200 steps
    still equal the block exactly (==: the contact code is exercised, not only free space)."""
    values = {"k_w": 1e5, "c_w": 50.0, "wall_point": (0.75, 0.0), "wall_normal": (-1.0, 0.0)}
    comp, block = started(flavour_dir, "plant", values)
    try:
        fx = comp.outputs.index("F_env.x")
        initial = comp.get_outputs()
        assert initial[fx] < -100.0
        for k in range(200):
            comp.do_step(k * DT, DT)
            block.step(DT)
        assert comp.get_outputs() == block.get_outputs()
        assert comp.get_outputs()[:3] != initial[:3]           # pushed away: q moved
    finally:
        comp.terminate()


# ---- the whole state ------------------------------------------------------------------------

@pytest.mark.parametrize("case", STATE_CASES)
def test_state_round_trip_and_state_vector(flavour, flavour_dir, case):
    """After 30 steps: the state vector (the floats of the JSON state) is the block's state
    floats then the inputs, exactly; fmi2GetFMUstate, 30 more steps (equal to the block's, ==),
    fmi2SetFMUstate, the same 30 again replay identically; so does the serialized state; a
    state vector changed by 1e-3 everywhere, set, reads back exactly (but for the network's
    unused packet rows, past its count in flight: no state, read back as zero). The integer
    groups of a state (the network's counters, generator, packet times) are JSON integers in
    both flavours, so they are not in the vector; set to a value the block cannot hold, the
    state is refused naming the slot."""
    kind, values = CASES[case]
    comp, block = started(flavour_dir, kind, values)
    rows = inputs(block, random.Random(7), 60, wrench=5.0)
    try:
        for k in range(30):
            comp.set_inputs(rows[k])
            comp.do_step(k * DT, DT)
            block.set_inputs(rows[k])
            block.step(DT)
        vector = comp.state_vector()
        assert vector == state_floats(block.get_state()) + rows[29]
        handle = comp._fmu.getFMUstate()
        blob = comp.get_state()

        def replay():
            out = []
            for k in range(30, 60):
                comp.set_inputs(rows[k])
                comp.do_step(k * DT, DT)
                out.append(comp.get_outputs())
            return out

        first = replay()
        twin = []
        for k in range(30, 60):
            block.set_inputs(rows[k])
            block.step(DT)
            twin.append(block.get_outputs())
        assert first == twin
        comp._fmu.setFMUstate(handle)
        assert replay() == first
        comp._fmu.freeFMUstate(handle)
        comp.set_state(blob)
        assert replay() == first
        perturbed = [x + 1e-3 for x in comp.state_vector()]    # written back through JSON
        comp.set_state_vector(perturbed)
        if kind == "network":
            unused = _unused_packet_floats(block)
            assert len(unused) < len(perturbed)    # none with a constant delay: P in flight
            perturbed = [0.0 if i in unused else x for i, x in enumerate(perturbed)]
        assert comp.state_vector() == perturbed
        if kind == "network":           # an integer slot (k, the first) off by 0.5: refused
            state = json.loads(comp.get_state())
            assert isinstance(state["block"][0], int)
            state["block"][0] += 0.5
            with pytest.raises(FmuError, match=r"network: not a state of this channel \(k = "
                                               r"[0-9.]+: expected a whole number in \[0, "):
                comp.set_state(json.dumps(state).encode())
            assert comp.state_vector() == perturbed
    finally:
        comp.terminate()


def _unused_packet_floats(block) -> set[int]:
    """The positions, among a network block's state floats, of its unused packet rows (the
    rows of groups ``energy`` and ``wave`` past the number in flight)."""
    decl, shape = block.LAYOUT, block.shape
    state = block.get_state()
    count = state[decl.slice("state", "in_flight", shape)][0]
    out, at = set(), 0
    for g in decl.state:
        for name in g.names(shape):
            if not g.integer:
                row = name.rpartition("@")[2]
                if g.key in ("energy", "wave") and int(row) > count:
                    out.add(at)
                at += 1
    return out


# ---- refusals, in the core's words ----------------------------------------------------------

HEAVY = {"m[1]": 2.0, "m[2]": 2.0, "m[3]": 1.0}


@pytest.mark.parametrize("kind, values, needle", [
    ("plant", {"m[2]": 0.0}, "parameter 'm' (link masses, base first) = (0.3, 0, 0.15) kg: out "
                             "of range, expected 0 < m[i] <= 100000"),
    ("plant", {"l[1]": -1.0}, "plant parameter 'l'"),
    ("plant", {"g0": math.nan}, "= nan m/s2: expected a finite number (0 <= g0 <= 100)"),
    ("plant", {"dt": 7e-4}, "'T_d' = 0.006 s is not a whole number of sample periods dt = 0.0007"),
    ("plant", {"wall_normal[1]": 0.0}, "'wall_normal' = (0, 0): expected a nonzero vector"),
    ("c1", {"b": -1.0}, "parameter 'b' (wave impedance) = -1"),
    ("c1", {"design": "v"}, "expected one of 'V', 'VI' (did you mean 'V', 'VI'?)"),
    ("c1", {"design": "VII"}, "(did you mean 'VI', 'V'?)"),
    ("c1", {"design": "Section 6"}, "= 'Section 6': expected one of 'V', 'VI'"),
    ("c1", {"qbar_max_iter": 0}, "'qbar_max_iter' (iteration limit of the q2bar fixed point) = 0"),
    ("c1", {"K": 20.0, "b": 0.5, **HEAVY},
     "K_c = (T_d/b + 1/K)^-1 = 16.129 Nm/rad does not exceed the largest norm of the gravity "
     "Hessian dg2/dq2 over all configurations, 30.9015 Nm/rad"),
    ("c2", {"T_d": 0.00625}, "'T_d' = 0.00625 s is not a whole number of sample periods"),
    ("reference", {"Kd[3]": 1e8}, "'Kd' (Cartesian stiffness diag(x, y, phi)) = (1000, 1000, 1e+08)"),
    ("delay", {"dt": 0.0}, "parameter 'dt' (sample period of every controller) = 0"),
    ("environment", {"c_h[2]": -1.0}, "'c_h' (hand: damping of the tip twist per axis) = (0, -1, 0)"),
    ("network", {"loss": 1.5}, "parameter 'loss'"),
    ("network", {"loss_policy": "holds"}, "(did you mean 'hold'"),
    ("network", {"delay_trace": "/nonexistent/trace.txt"}, "'delay_trace' = '/nonexistent/trace.txt': "
                                                          "cannot be read"),
])
def test_bad_parameter_fails_initialization_with_the_cores_message(flavour_dir, kind, values,
                                                                  needle):
    """An out-of-range parameter: fmi2ExitInitializationMode returns fmi2Error, and the FMU's
    log (carried in the master's error) is exactly one line: "<kind>: " and the message with
    which the in-process block refuses the same parameters (it names the parameter, its value
    and the valid range: ``needle``), in the compiled flavour too (its checks run over tables
    generated from the same Parameter objects)."""
    with pytest.raises(ValueError) as refused:          # ParameterError is a ValueError
        make_block(kind, resolve(block_values(values)))
    assert needle in str(refused.value)
    comp = FmuComponent(kind, path_of(flavour_dir, kind), parameters=values,
                        timing=BLOCKS[kind].timing)
    with pytest.raises(FmuError) as err:
        comp.setup(0.0, DT)
        comp.exit_initialization()
    log = list(comp.log)
    comp.terminate()
    assert "fmi2ExitInitializationMode failed with status 3 (error)" in str(err.value)
    assert needle in str(err.value)
    assert log == [error_line(f"{kind}: {refused.value}")]


def test_failure_inside_a_step_is_logged(flavour, flavour_dir):
    """qbar_max_iter = 1: C#1's q2bar iteration fails inside the step; fmi2DoStep returns
    fmi2Error and the log is the in-process block's message after "c1: step at t = 0 s, h =
    0.0001 s failed: ". The flavours differ here, on purpose: the Python flavour adds the
    Python traceback (through qbar.py), the compiled one has no Python and logs that line
    alone."""
    comp, block = started(flavour_dir, "c1", {"qbar_max_iter": 1})
    u = [0.1] * len(comp.inputs)
    block.set_inputs(u)
    with pytest.raises(ValueError) as refused:
        block.step(DT)
    assert "q2bar iteration did not converge in 1 iterations" in str(refused.value)
    try:
        comp.set_inputs(u)
        comp.log.clear()
        with pytest.raises(FmuError) as err:
            comp.do_step(0.0, DT)
        assert "status 3 (error)" in str(err.value)
        assert "q2bar iteration did not converge in 1 iterations" in str(err.value)
        line = error_line(f"c1: step at t = 0 s, h = 0.0001 s failed: {refused.value}")
        log = list(comp.log)
        if flavour == "python":
            assert len(log) == 1 and log[0].startswith(line + "\nTraceback (most recent call "
                                                              "last)")
            assert "qbar.py" in log[0]
        else:   # the C prints q1 and q_v with %.17g: the same words and values, not the text
            from tests.compiled.test_native_core import assert_same_refusal
            assert len(log) == 1
            assert_same_refusal(line, log[0])
    finally:
        comp.terminate()


@pytest.mark.parametrize("kind", KINDS)
def test_nan_input_is_refused_by_name(flavour_dir, kind):
    """A NaN on the second input (the delay line's only one): fmi2DoStep returns fmi2Error,
    and the log is exactly the line "<kind>: step at t = 0 s, h = 0.0001 s failed: <kind>:
    input <name> = nan is not finite", the in-process block's refusal of the same input."""
    comp, block = started(flavour_dir, kind)
    try:
        u = [comp.input_start[v] for v in comp.inputs]
        at = min(1, len(u) - 1)
        name = comp.inputs[at]
        u[at] = math.nan
        block.set_inputs(u)
        with pytest.raises(ValueError) as refused:
            block.step(DT)
        assert str(refused.value) == f"{kind}: input {name} = nan is not finite"
        comp.set_inputs(u)
        comp.log.clear()
        with pytest.raises(FmuError, match=r"status 3 \(error\)"):
            comp.do_step(0.0, DT)
        assert list(comp.log) == [error_line(f"{kind}: step at t = 0 s, h = 0.0001 s failed: "
                                             f"{kind}: input {name} = nan is not finite")]
    finally:
        comp.terminate()


def test_two_instances_of_one_fmu_do_not_share_state(flavour_dir):
    """Two C#1 instances (Section V, M_v = 0.1 and 1) stepped alternately in one process each
    equal their own block run exactly (==), and differ from each other; a failure in a third
    instance is logged to that instance only."""
    a, ba = started(flavour_dir, "c1", {"design": "V", "M_v": 0.1}, name="a")
    b, bb = started(flavour_dir, "c1", {"design": "V", "M_v": 1.0}, name="b")
    rng = random.Random(3)
    try:
        for k, u in enumerate(inputs(ba, rng, 50)):
            for comp, blk in ((a, ba), (b, bb)):
                comp.set_inputs(u)
                comp.do_step(k * DT, DT)
                blk.set_inputs(u)
                blk.step(DT)
                assert comp.get_outputs() == blk.get_outputs()
        assert a.get_outputs() != b.get_outputs()
        bad, _ = started(flavour_dir, "c1", {"qbar_max_iter": 1}, name="bad")
        bad.set_inputs([0.1] * len(bad.inputs))
        with pytest.raises(FmuError):
            bad.do_step(0.0, DT)
        assert any("did not converge" in line for line in bad.log)
        assert not any("did not converge" in line for line in list(a.log) + list(b.log))
        bad.terminate()
    finally:
        a.terminate()
        b.terminate()


# ---- the Python flavour's own: the core in its resources ------------------------------------

def test_fmu_runs_with_the_core_from_its_own_resources(fmu_dir, tmp_path):
    """Python flavour only (the compiled one carries no Python: tests/compiled/
    test_compiled_host.py runs it in a process without any). In a fresh interpreter where this
    project cannot be imported (repo and editable install hidden), the C#1 FMU still runs 10
    steps (11 rows): it loads plant/controllers/fmus from its resources, under the core's
    private name."""
    script = tmp_path / "probe.py"
    script.write_text(f"""
import sys
sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in type(f).__module__.lower()
                    and 'editable' not in repr(f).lower()]
import os
sys.path[:] = [p for p in sys.path if p and os.path.abspath(p) != {str(ROOT)!r}]
for name in ('wavecosim', 'plant', 'controllers', 'fmus', 'cosim'):
    try:
        __import__(name)
    except ImportError:
        pass
    else:
        raise SystemExit('project still importable: ' + name)
import fmpy
r = fmpy.simulate_fmu({str(path_of(fmu_dir, 'c1'))!r}, stop_time=0.001, step_size=1e-4, output_interval=1e-4,
                      output=['qv[1]', 'tau[2]'])
private = sorted(m for m in sys.modules if m.startswith('wavecosim_') and m.endswith('.plant'))
assert 'wavecosim' not in sys.modules and 'plant' not in sys.modules, sorted(sys.modules)
print('OK', len(r), private, sys.modules[private[0]].__file__)
""")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         cwd=tmp_path, timeout=120, env={**os.environ, "PYTHONPATH": ""})
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.startswith("OK 11") and "resources" in out.stdout
    assert f"wavecosim_{source_hash()}.plant" in out.stdout    # the core under its private name


def test_ensure_fmus_checks_the_kinds_asked_for(fmu_dir, tmp_path):
    """``ensure_fmus(out, kinds=...)`` checks and returns those FMUs only (a scenario's
    component its own): a folder holding c1.fmu alone serves ``kinds=("c1",)``, while the
    whole set from it is refused naming the first missing FMU and the command that builds it.
    (A check of files, the same for either flavour: run on one.)"""
    import shutil

    from wavecosim.fmus.build import MissingFmuError, ensure_fmus
    shutil.copy(fmu_dir / "c1.fmu", tmp_path / "c1.fmu")
    assert ensure_fmus(tmp_path, kinds=("c1",)) == {"c1": tmp_path / "c1.fmu"}
    with pytest.raises(MissingFmuError, match=r"FMU .*\.fmu not found: build the FMUs with "
                       r"`wavecosim build --out "):
        ensure_fmus(tmp_path)


@pytest.mark.soak
def test_no_invalid_memory_access_when_the_process_exits(fmu_dir, tmp_path):
    """pythonfmu 0.7 resets a destroyed static shared_ptr when the process exits (a double free
    that aborted runs now and then). With the master releasing the binary's state itself,
    valgrind finds no access to freed memory from an FMU binary over a run and the exit.
    Soak (about a minute under valgrind): `pytest -m soak -k invalid_memory`. Python flavour
    only: the compiled one has no pythonfmu in it."""
    import shutil
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    script = tmp_path / "run.py"
    script.write_text(f"""
from wavecosim.cosim.app.system.scenarios import run_scenario
r = run_scenario('fig13', {{'stop': 0.002}}, backend='fmu', fmu_dir={str(fmu_dir)!r})
assert r.status == 'complete'
""")
    out = subprocess.run(["valgrind", "--error-limit=no", sys.executable, str(script)],
                         capture_output=True, text=True, timeout=1200,
                         env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert out.returncode == 0, out.stderr[-3000:]
    bad = [block for block in out.stderr.split("\n\n") if "free'd" in block and "Wavecosim" in block]
    assert bad == [], bad[0]

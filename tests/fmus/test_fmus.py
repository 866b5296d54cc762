"""The built FMUs, loaded by fmpy: validation, capability flags, agreement with the blocks they
wrap, state save/restore, errors reported through the FMU log, isolation of instances, and the
paper's scenarios through FMUs against the in-process run."""

import math
import os
import random
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from wavecosim.cosim.fmu import FmuComponent, FmuError
from wavecosim.cosim.app.scenarios import SCENARIOS, run_scenario
from wavecosim.fmus.blocks import BLOCK_PARAMETERS, BLOCKS, resolve
from wavecosim.fmus.build import FMUS, read_config, source_hash
from wavecosim.fmus.blocks import fmu_parameter_values

KINDS = [spec.kind for spec in FMUS]
ROOT = Path(__file__).resolve().parents[2]
DT = 1e-4


def path_of(fmu_dir, kind):
    return Path(fmu_dir) / next(s.file for s in FMUS if s.kind == kind)


def component(fmu_dir, kind, values=None, name=None):
    p = resolve(values or {})
    return FmuComponent(name or kind, path_of(fmu_dir, kind),
                        parameters=fmu_parameter_values(kind, p), timing=BLOCKS[kind].timing), p


def make_block(kind, p):
    """The block an FMU of the default build wraps (the delay line 1 wide, the network
    2 n_links wide)."""
    if kind == "delay":
        return BLOCKS[kind](p, size=1)
    if kind == "network":
        return BLOCKS[kind](p, size=2 * len(p["l"]))
    return BLOCKS[kind](p)


def wobble(block, rng, scale=0.05):
    """Inputs near the block's start values (a physically sane neighbourhood)."""
    return [block.input_start[v] + rng.uniform(-scale, scale) for v in block.inputs]


@pytest.mark.parametrize("kind", KINDS)
def test_every_fmu_passes_fmpy_validation(fmu_dir, kind):
    """fmpy.validation reports no problem at all (model description, structure, start values)."""
    assert validate_fmu(str(path_of(fmu_dir, kind))) == []


@pytest.mark.parametrize("kind", KINDS)
def test_capability_flags_and_variables_say_the_truth(fmu_dir, kind):
    """No external tool; variable communication steps; whole-state get/set and serialization;
    a unique model identifier; every block parameter is an FMU parameter whose start value is
    the declared default (vectors element by element), with its unit; the build configuration
    carries the structure and the source hash."""
    md = fmpy.read_model_description(str(path_of(fmu_dir, kind)))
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
    config = read_config(path_of(fmu_dir, kind))
    assert config["n_links"] == 3 and config["c2_joints"] == [1]
    assert config["source_hash"] == source_hash()


@pytest.mark.parametrize("kind", KINDS)
def test_fmu_alone_matches_its_block_over_100_steps(fmu_dir, kind):
    """The FMU driven with 100 steps of random inputs gives the block's outputs to 1e-12
    (the same Python code runs behind both, so in fact bit for bit)."""
    comp, p = component(fmu_dir, kind)
    block = make_block(kind, p)
    rng = random.Random(hash(kind) % 1000)
    comp.setup(0.0, DT)
    comp.exit_initialization()
    try:
        assert comp.get_outputs() == block.get_outputs()       # initial outputs
        for k in range(100):
            u = wobble(block, rng)
            comp.set_inputs(u)
            comp.do_step(k * DT, DT)
            block.set_inputs(u)
            block.step(DT)
            got, want = comp.get_outputs(), block.get_outputs()
            assert max(abs(a - b) for a, b in zip(got, want)) <= 1e-12
    finally:
        comp.terminate()


def test_sampled_fmu_takes_whole_multiples_of_the_sample_period_and_refuses_fractions(fmu_dir):
    """A step of 5 dt equals 5 samples with held inputs; a step of 1.5 dt is refused with
    fmi2Error and a logged message giving both numbers."""
    comp, p = component(fmu_dir, "c1")
    block = make_block("c1", p)
    comp.setup(0.0, 5 * DT)
    comp.exit_initialization()
    try:
        u = wobble(block, random.Random(1))
        comp.set_inputs(u)
        comp.do_step(0.0, 5 * DT)
        block.set_inputs(u)
        for _ in range(5):
            block.step(DT)
        assert comp.get_outputs() == block.get_outputs()
        with pytest.raises(FmuError) as err:
            comp.do_step(5 * DT, 1.5 * DT)
        text = str(err.value)
        assert "status 3 (error)" in text
        assert "dt = 0.0001 s: a communication step of 0.00015 s is not a whole number" in text
    finally:
        comp.terminate()


@pytest.mark.parametrize("kind", KINDS)
def test_state_save_restore_through_fmi_replays_identically(fmu_dir, kind):
    """fmi2GetFMUstate after 30 steps, 30 more steps, fmi2SetFMUstate, the same 30 steps again:
    identical outputs (==). The component's state (serialized), deserialized and set, replays
    identically too."""
    comp, p = component(fmu_dir, kind)
    block = make_block(kind, p)
    rng = random.Random(7)
    inputs = [wobble(block, rng) for _ in range(60)]
    comp.setup(0.0, DT)
    comp.exit_initialization()
    try:
        for k in range(30):
            comp.set_inputs(inputs[k])
            comp.do_step(k * DT, DT)
        fmu = comp._fmu
        state = fmu.getFMUstate()
        blob = comp.get_state()

        def replay():
            out = []
            for k in range(30, 60):
                comp.set_inputs(inputs[k])
                comp.do_step(k * DT, DT)
                out.append(comp.get_outputs())
            return out

        first = replay()
        fmu.setFMUstate(state)
        assert replay() == first
        fmu.freeFMUstate(state)
        comp.set_state(blob)
        assert replay() == first
    finally:
        comp.terminate()


@pytest.mark.parametrize("kind, values, needle", [
    ("plant", {"m[2]": 0.0}, "parameter 'm' (link masses, base first) = (0.3, 0, 0.15)"),
    ("c1", {"b": -1.0}, "parameter 'b' (wave impedance) = -1"),
    ("c2", {"T_d": 0.00625}, "'T_d' = 0.00625 s is not a whole number of sample periods"),
    ("c1", {"K": 20.0, "b": 0.5, "m[1]": 2.0, "m[2]": 2.0, "m[3]": 1.0},
     "K_c = (T_d/b + 1/K)^-1 = 16.129 Nm/rad does not exceed the largest norm of the gravity Hessian dg2/dq2 over all configurations, 30.9015 Nm/rad"),
    ("delay", {"dt": 0.0}, "parameter 'dt' (sample period of every controller) = 0"),
])
def test_bad_parameter_fails_initialization_with_a_logged_message(fmu_dir, kind, values, needle):
    """An out-of-range parameter makes fmi2ExitInitializationMode return fmi2Error; the FMU's
    log, carried in the master's error, names the parameter and the value."""
    path = path_of(fmu_dir, kind)
    comp = FmuComponent(kind, path, parameters=values, timing=BLOCKS[kind].timing)
    with pytest.raises(FmuError) as err:
        comp.setup(0.0, DT)
        comp.exit_initialization()
    text = str(err.value)
    assert "fmi2ExitInitializationMode failed with status 3 (error)" in text
    assert needle in text
    comp.terminate()


def test_exception_in_a_step_is_logged_with_its_traceback(fmu_dir):
    """qbar_max_iter = 1: the q2bar iteration raises inside C#1's step; fmi2DoStep returns
    fmi2Error and the log holds the message and the Python traceback."""
    comp, _ = component(fmu_dir, "c1", {"qbar_max_iter": 1})
    comp.setup(0.0, DT)
    comp.exit_initialization()
    try:
        comp.set_inputs([0.1] * len(comp.inputs))
        with pytest.raises(FmuError) as err:
            comp.do_step(0.0, DT)
        text = str(err.value)
        assert "status 3 (error)" in text
        assert "q2bar iteration did not converge in 1 iterations" in text
        assert "Traceback (most recent call last)" in text and "qbar.py" in text
    finally:
        comp.terminate()


@pytest.mark.parametrize("kind", ["plant", "c1", "c2", "reference", "delay"])
def test_nan_input_is_reported_by_name(fmu_dir, kind):
    """A NaN on the second input is refused by the step, naming the input."""
    comp, _ = component(fmu_dir, kind)
    comp.setup(0.0, DT)
    comp.exit_initialization()
    try:
        u = [comp.input_start.get(v, 0.0) for v in comp.inputs]
        u[min(1, len(u) - 1)] = math.nan
        comp.set_inputs(u)
        with pytest.raises(FmuError) as err:
            comp.do_step(0.0, DT)
        name = comp.inputs[min(1, len(u) - 1)]
        assert f"input {name} = nan is not finite" in str(err.value)
    finally:
        comp.terminate()


def test_two_instances_of_one_fmu_do_not_share_state(fmu_dir):
    """Two C#1 instances (Section V, M_v = 0.1 and 1) stepped alternately in one process each
    equal their own block run exactly, and differ from each other; a failure in a third
    instance is logged to that instance only."""
    a, pa = component(fmu_dir, "c1", {"design": "V", "M_v": 0.1}, name="a")
    b, pb = component(fmu_dir, "c1", {"design": "V", "M_v": 1.0}, name="b")
    ba, bb = make_block("c1", pa), make_block("c1", pb)
    rng = random.Random(3)
    a.setup(0.0, DT)
    a.exit_initialization()
    b.setup(0.0, DT)
    b.exit_initialization()
    try:
        for k in range(50):
            u = wobble(ba, rng)
            for comp, blk in ((a, ba), (b, bb)):
                comp.set_inputs(u)
                comp.do_step(k * DT, DT)
                blk.set_inputs(u)
                blk.step(DT)
                assert comp.get_outputs() == blk.get_outputs()
        assert a.get_outputs() != b.get_outputs()
        bad, _ = component(fmu_dir, "c1", {"qbar_max_iter": 1}, name="bad")
        bad.setup(0.0, DT)
        bad.exit_initialization()
        bad.set_inputs([0.1] * len(bad.inputs))
        with pytest.raises(FmuError):
            bad.do_step(0.0, DT)
        assert any("did not converge" in line for line in bad.log)
        assert not any("did not converge" in line for line in list(a.log) + list(b.log))
        bad.terminate()
    finally:
        a.terminate()
        b.terminate()


def test_fmu_runs_with_the_core_from_its_own_resources(fmu_dir, tmp_path):
    """In a fresh interpreter where this project cannot be imported (repo and editable install
    hidden), the C#1 FMU still runs a step: it loads plant/controllers/fmus from its resources."""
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


def test_build_command_builds_every_fmu(tmp_path):
    """`wavecosim build --out DIR` builds the five FMUs in one go and lists where they are."""
    out = subprocess.run([sys.executable, "-m", "wavecosim", "build", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    for spec in FMUS:
        assert (tmp_path / spec.file).is_file()
        assert str(tmp_path / spec.file) in out.stdout
    assert not list(tmp_path.glob(".*tmp*"))


@pytest.fixture(scope="module")
def both_backends(fmu_dir):
    return {s.name: (run_scenario(s.name, backend="fmu", fmu_dir=fmu_dir),
                     run_scenario(s.name, backend="inprocess")) for s in SCENARIOS}


@pytest.mark.parametrize("name", [s.name for s in SCENARIOS])
def test_paper_scenario_through_fmus_equals_inprocess(both_backends, name):
    """Every paper scenario run through the FMUs equals the in-process run to 1e-10 on every
    recorded column, with the same status and end time."""
    f, i = both_backends[name]
    assert f.columns == i.columns and f.status == i.status and f.t_end == i.t_end
    assert f.data.shape == i.data.shape
    assert np.max(np.abs(f.data - i.data)) <= 1e-10


@pytest.mark.soak
def test_no_invalid_memory_access_when_the_process_exits(fmu_dir, tmp_path):
    """pythonfmu 0.7 resets a destroyed static shared_ptr when the process exits (a double free
    that aborted runs now and then). With the master releasing the binary's state itself,
    valgrind finds no access to freed memory from an FMU binary over a run and the exit.
    Soak (about a minute under valgrind): `pytest -m soak -k invalid_memory`."""
    import shutil
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    script = tmp_path / "run.py"
    script.write_text(f"""
from wavecosim.cosim.app.scenarios import run_scenario
r = run_scenario('fig13', {{'stop': 0.002}}, backend='fmu', fmu_dir={str(fmu_dir)!r})
assert r.status == 'complete'
""")
    out = subprocess.run(["valgrind", "--error-limit=no", sys.executable, str(script)],
                         capture_output=True, text=True, timeout=1200,
                         env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert out.returncode == 0, out.stderr[-3000:]
    bad = [block for block in out.stderr.split("\n\n") if "free'd" in block and "Wavecosim" in block]
    assert bad == [], bad[0]


def test_other_structure_builds_and_matches_inprocess(tmp_path):
    """`wavecosim build --links 4 --c2-joints 1,2` builds FMUs whose interfaces carry four
    joints and two C#2 joints; Section VI with a 4-link arm through them equals the in-process
    run bit for bit (0.05 s); a structure C#1 could not drive is refused by name."""
    out = subprocess.run([sys.executable, "-m", "wavecosim", "build", "--links", "4",
                          "--c2-joints", "1,2", "--out", str(tmp_path), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert read_config(tmp_path / "c1.fmu")["n_links"] == 4
    values = {"l": [0.4, 0.4, 0.3, 0.2], "m": [0.4, 0.3, 0.2, 0.1], "q0": [1.2, -1.2, -0.6, -0.3],
              "c2_joints": [1, 2], "stop": 0.05}
    f = run_scenario("fig13", values, backend="fmu", fmu_dir=tmp_path)
    i = run_scenario("fig13", values, backend="inprocess")
    assert f.status == i.status == "complete" and "qv[2]" in f.columns
    assert np.array_equal(f.data, i.data)
    bad = subprocess.run([sys.executable, "-m", "wavecosim", "build", "--links", "2",
                          "--c2-joints", "1,2", "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "'c2_joints' = [1, 2]" in bad.stderr


def test_ensure_fmus_checks_the_kinds_asked_for(fmu_dir, tmp_path):
    """``ensure_fmus(out, kinds=...)`` checks and returns those FMUs only (a scenario's
    component its own): a folder holding c1.fmu alone serves ``kinds=("c1",)``, while the
    whole set from it is refused naming the first missing FMU and the command that builds it."""
    import shutil

    from wavecosim.fmus.build import MissingFmuError, ensure_fmus
    shutil.copy(fmu_dir / "c1.fmu", tmp_path / "c1.fmu")
    assert ensure_fmus(tmp_path, kinds=("c1",)) == {"c1": tmp_path / "c1.fmu"}
    with pytest.raises(MissingFmuError, match=r"FMU .*\.fmu not found: build the FMUs with "
                       r"`wavecosim build --out "):
        ensure_fmus(tmp_path)

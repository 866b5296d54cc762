"""wavecosim's own FMI shell (fmus/native/fmi2shell.c), through fmpy: FMI's error state and
the recovery from it, value references checked and named, logging categories, the GUID check,
and the pythonfmu binary kept as an explicit build option."""

import random
import zipfile
from ctypes import byref, c_char_p

import fmpy
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from wavecosim.cosim.fmu import FmuComponent, FmuError
from wavecosim.fmus.blocks import BLOCKS, resolve
from wavecosim.fmus.build import build_fmus, read_config
from wavecosim.fmus.blocks import fmu_parameter_values

DT = 1e-4


def started(fmu_dir, kind="c1", values=None, name=None):
    """A component of the FMU of ``kind`` in step mode, and its block twin."""
    p = resolve(values or {})
    comp = FmuComponent(name or kind, fmu_dir / f"{kind}.fmu",
                        parameters=fmu_parameter_values(kind, p), timing=BLOCKS[kind].timing)
    comp.setup(0.0, DT)
    comp.exit_initialization()
    return comp, BLOCKS[kind](p)


def variable(comp, name):
    return next(v for v in comp.model_description.modelVariables if v.name == name)


def test_binary_is_wavecosims_shell_and_the_build_says_so(fmu_dir):
    """The linux64 binary is the compiled shell (it exports every FMI 2.0 co-simulation
    function and links no Python: the interpreter is found at run time), and the build
    configuration records it."""
    import ctypes
    import subprocess

    path = fmu_dir / "c1.fmu"
    assert read_config(path)["shell"] == "native"
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        data = z.read("binaries/linux64/WavecosimC1.so")
    assert "binaries/win64/WavecosimC1.dll" in names   # pythonfmu's, for Windows hosts
    so = fmu_dir.parent / "WavecosimC1-check.so"
    so.write_bytes(data)
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True,
                               text=True, check=True).stdout
    assert " Py" not in undefined and "_Py" not in undefined
    lib = ctypes.CDLL(str(so))
    for fn in ("fmi2Instantiate", "fmi2DoStep", "fmi2GetFMUstate", "fmi2SerializeFMUstate",
               "fmi2DeSerializeFMUstate", "fmi2GetRealStatus", "fmi2CancelStep", "fmi2Reset"):
        assert hasattr(lib, fn), fn


def test_failed_step_enters_the_error_state_and_a_restored_state_leaves_it(fmu_dir):
    """After a refused step (fmi2Error), FMI allows only getters, fmi2SetFMUstate, fmi2Reset,
    fmi2Terminate and fmi2FreeInstance: a further fmi2DoStep is refused, naming the state.
    fmi2SetFMUstate to a state saved before brings the instance back, and it then replays the
    block's run exactly (==)."""
    comp, block = started(fmu_dir)
    try:
        rng = random.Random(5)
        inputs = [[block.input_start[v] + rng.uniform(-0.05, 0.05) for v in block.inputs]
                  for _ in range(20)]
        for k in range(10):
            comp.set_inputs(inputs[k])
            comp.do_step(k * DT, DT)
            block.set_inputs(inputs[k])
            block.step(DT)
        saved = comp.get_state()
        with pytest.raises(FmuError, match=r"status 3 \(error\)"):
            comp.do_step(10 * DT, 0.5 * DT)
        comp.log.clear()
        with pytest.raises(FmuError, match=r"status 3 \(error\)"):
            comp.do_step(10 * DT, DT)
        assert any("fmi2DoStep is not allowed in error state" in line for line in comp.log)
        assert comp.get_outputs() == block.get_outputs()   # getters still answer
        comp.set_state(saved)
        for k in range(10, 20):
            comp.set_inputs(inputs[k])
            comp.do_step(k * DT, DT)
            block.set_inputs(inputs[k])
            block.step(DT)
            assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()


def test_value_references_are_checked_and_the_offender_named(fmu_dir):
    """Setting an output, a fixed parameter after initialization, a value reference that does
    not exist or a variable of another type returns fmi2Error and logs the variable by name
    and value reference; nothing is written (the outputs stay those of the block)."""
    comp, block = started(fmu_dir)
    fmu = comp._fmu
    try:
        out = variable(comp, "tau[2]")
        k_vr = variable(comp, "K").valueReference
        design = variable(comp, "design").valueReference
        cases = [
            (lambda: fmu.setReal([out.valueReference], [1.0]),
             f"variable tau[2] (value reference {out.valueReference}) cannot be set: it is an output"),
            (lambda: fmu.setReal([k_vr], [5.0]),
             f"variable K (value reference {k_vr}) cannot be set: it is a fixed parameter and "
             "initialization is over"),
            (lambda: fmu.getReal([10_000]), "value reference 10000 does not exist"),
            (lambda: fmu.getInteger([k_vr]), f"variable K (value reference {k_vr}) is not an Integer"),
            (lambda: fmu.setString([design], ["VI"]), "variable design"),
        ]
        for call, needle in cases:
            comp.log.clear()
            with pytest.raises(FMICallException) as err:
                call()
            assert err.value.status == 3
            assert any(needle in line for line in comp.log), (needle, list(comp.log))
        assert comp.get_outputs() == block.get_outputs()
        assert fmu.getReal([k_vr]) == [block.p["K"]]
    finally:
        comp.terminate()


def test_debug_logging_categories_are_checked_and_errors_always_logged(fmu_dir):
    """fmi2SetDebugLogging refuses an unknown category by name; with logging off, an error
    still reaches the logger (the host must learn why a call failed)."""
    comp, _ = started(fmu_dir)
    fmu = comp._fmu
    try:
        cats = (c_char_p * 1)(b"logEverything")
        status = fmu.dll.fmi2SetDebugLogging(fmu.component, 1, 1, cats)
        assert status == 3
        assert any("unknown log category 'logEverything'" in line for line in comp.log)
        assert fmu.dll.fmi2SetDebugLogging(fmu.component, 0, 0, None) == 0
        comp.log.clear()
        with pytest.raises(FmuError):
            comp.do_step(0.0, 0.5 * DT)
        assert any("not a whole number of samples" in line for line in comp.log)
    finally:
        comp.terminate()


def test_guid_mismatch_is_refused_at_instantiation(fmu_dir, tmp_path):
    """A model description and a binary of different builds: fmi2Instantiate returns NULL and
    logs both GUIDs."""
    unzipped = fmpy.extract(str(fmu_dir / "plant.fmu"), str(tmp_path / "plant"))
    md = fmpy.read_model_description(str(fmu_dir / "plant.fmu"))
    messages = []

    def logger(env, name, status, category, message):
        messages.append(message.decode())

    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    from fmpy.logging import addLoggerProxy
    addLoggerProxy(byref(callbacks))
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(callbacks=callbacks)
    fmu.freeLibrary()
    assert any("GUID {00000000-0000-0000-0000-000000000000} does not match this binary's "
               + md.guid in m for m in messages), messages


def test_reset_returns_to_the_defaults(fmu_dir):
    """fmi2Reset: the instance is as after fmi2Instantiate (parameters at their defaults, time
    zero); initialized again it runs the default block exactly (==)."""
    comp, _ = started(fmu_dir, "c2", {"B": 123.0})
    fmu = comp._fmu
    try:
        comp.set_inputs([0.05] * len(comp.inputs))
        comp.do_step(0.0, DT)
        fmu.reset()
        assert fmu.getReal([variable(comp, "B").valueReference]) == [resolve({})["B"]]
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        block = BLOCKS["c2"](resolve({}))
        comp.set_inputs([0.05] * len(comp.inputs))
        block.set_inputs([0.05] * len(comp.inputs))
        comp.do_step(0.0, DT)
        block.step(DT)
        assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()


def test_pythonfmu_binary_is_an_explicit_build_option(tmp_path):
    """shell="pythonfmu" keeps pythonfmu's generic binary (no C compiler needed), which can
    only report a refused step as fmi2Discard: the build records the choice."""
    paths = build_fmus(tmp_path, kinds=["c1"], shell="pythonfmu")
    assert read_config(paths["c1"])["shell"] == "pythonfmu"
    comp = FmuComponent("c1", paths["c1"], timing=BLOCKS["c1"].timing)
    comp.setup(0.0, DT)
    comp.exit_initialization()
    try:
        with pytest.raises(FmuError, match=r"status 2 \(discard\)"):
            comp.do_step(0.0, 0.5 * DT)
    finally:
        comp.terminate()


def test_missing_compiler_is_a_clear_error_and_leaves_nothing(tmp_path):
    """$CC naming no program: `wavecosim build` exits 2 with one line naming the compiler, $CC
    and the way out (--shell pythonfmu); the output folder holds no FMU and no partial file."""
    import os
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "wavecosim", "build", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300,
                         env={**os.environ, "CC": "/nonexistent/cc"})
    assert out.returncode == 2
    assert out.stderr.startswith("wavecosim: error: the C compiler '/nonexistent/cc' (from $CC) "
                                 "could not be run: No such file or directory")
    assert "--shell pythonfmu" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_state_restored_into_a_reset_instance_carries_on_exactly(fmu_dir):
    """A state saved mid-run with a non-default parameter (B = 123), restored after fmi2Reset
    (which put every parameter back to its default), continues the run exactly (==) as the
    block would: the restored state carries the parameters and rebuilds the block, and the
    instance is back in step mode."""
    comp, block = started(fmu_dir, "c2", {"B": 123.0})
    fmu = comp._fmu
    try:
        u = [0.05] * len(comp.inputs)
        for k in range(5):
            comp.set_inputs(u)
            comp.do_step(k * DT, DT)
            block.set_inputs(u)
            block.step(DT)
        saved = comp.get_state()
        fmu.reset()
        comp.set_state(saved)
        assert fmu.getReal([variable(comp, "B").valueReference]) == [123.0]
        for k in range(5, 10):
            comp.set_inputs(u)
            comp.do_step(k * DT, DT)
            block.set_inputs(u)
            block.step(DT)
            assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()


def test_foreign_or_broken_serialized_states_are_refused_by_name(fmu_dir):
    """Bytes that are no serialized state, a well-formed state of another FMU (2 inputs and
    no parameters where c2 has more) and JSON of another shape are refused with fmi2Error and
    a message saying what is wrong; the instance keeps working from a good state afterwards."""
    comp, block = started(fmu_dir, "c2")
    fmu = comp._fmu
    try:
        good = comp.get_state()
        with pytest.raises(FMICallException) as err:
            fmu.deSerializeFMUstate(b"not a state")
        assert err.value.status == 3
        assert any("fmi2DeSerializeFMUstate failed" in line and "JSONDecodeError" in line
                   for line in comp.log), list(comp.log)
        foreign = fmu.deSerializeFMUstate(b'{"block": [], "inputs": [1.0, 2.0], "parameters": '
                                          b'[], "t": "0x0p+0", "running": true}')
        comp.log.clear()
        with pytest.raises(FMICallException):
            fmu.setFMUstate(foreign)
        n_par = sum(v.causality == "parameter" for v in comp.model_description.modelVariables)
        assert any(f"the state has 0 parameter values and 2 inputs, this FMU has {n_par} "
                   f"parameter values and {len(comp.inputs)} inputs" in line
                   for line in comp.log), list(comp.log)
        fmu.freeFMUstate(foreign)
        other = fmu.deSerializeFMUstate(b'{"values": [1.0, 2.0], "t": 0.0, "block": []}')
        comp.log.clear()
        with pytest.raises(FMICallException):
            fmu.setFMUstate(other)
        assert any("not a state of a wavecosim FMU (KeyError: 'inputs')" in line
                   for line in comp.log), list(comp.log)
        fmu.freeFMUstate(other)
        comp.set_state(good)
        u = [0.05] * len(comp.inputs)
        comp.set_inputs(u)
        comp.do_step(0.0, DT)
        block.set_inputs(u)
        block.step(DT)
        assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()

"""wavecosim's one FMI shell (fmus/shell), through fmpy and ctypes, over both flavours'
blocks: the Python block (the Python core behind it) and the compiled blocks, each
test once per flavour (fixture ``flavour_dir``) with the same assertions unless it says where
and why they differ: what the archive carries, FMI's error state and the recovery from it,
value references checked and named, the logging categories, the status queries and
fmi2CancelStep (FMI 2.0, section 4.2.3: these FMUs never return fmi2Pending), the GUID check,
fmi2Reset, outputs read during initialization, broken serialized states; and the Python
flavour's build options (the pythonfmu binary, a missing compiler)."""

import ctypes
import os
import random
import subprocess
import sys
import zipfile
from ctypes import byref, c_char_p
from xml.etree import ElementTree

import fmpy
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from wavecosim.cosim.fmu import FmuComponent, FmuError
from wavecosim.fmus.blocks import BLOCKS, resolve
from wavecosim.fmus.build import FMUS, build_fmus, read_config, source_hash
from wavecosim.fmus.cbuild import WIN64_CC

from tests.fmi2_functions import FMI2_FUNCTIONS
from test_fmus import DT, KINDS, error_line, inputs, path_of, started

#: fmi2StatusKind
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)
OK, ERROR = 0, 3


def variable(comp, name):
    return next(v for v in comp.model_description.modelVariables if v.name == name)


# ---- the archive ----------------------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_the_archive_carries_its_flavours_binaries_and_links_no_python(flavour, flavour_dir,
                                                                       kind, tmp_path,
                                                                       require_win64_tool):
    """Both flavours: a linux64 library and a win64 DLL (a PE file), nothing else under
    binaries/; the linux64 library exports exactly the 34 functions of FMI 2.0 co-simulation
    and links no Python (no libpython needed, no Py symbol: the Python flavour finds the
    interpreter at run time); the build configuration says which shell. Where they differ, on
    purpose: the Python flavour's win64 DLL is pythonfmu's (always there) and its resources carry
    the core under its private name, the slave module and pythonfmu; the compiled flavour's
    resources hold only the build configuration, and its win64 DLL is cross-compiled with
    MinGW-w64: always expected; without the cross compiler the test fails naming it when $CI
    is set, and skips naming it elsewhere (tests/compiled/test_win64.py runs the DLLs)."""
    path = path_of(flavour_dir, kind)
    ident = next(s.class_name for s in FMUS if s.kind == kind)
    linux, win64 = f"binaries/linux64/{ident}.so", f"binaries/win64/{ident}.dll"
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        so = tmp_path / f"{ident}.so"   # never over a library another test has loaded
        so.write_bytes(z.read(linux))
        dll = z.read(win64) if win64 in names else None
    resources = sorted(n for n in names if n.startswith("resources/"))
    assert sorted(names) == sorted({"modelDescription.xml", linux, win64, *resources}
                                   - ({win64} if dll is None else set()))
    if flavour == "python":
        private = f"wavecosim_{source_hash()}"
        assert {"resources/wavecosim_build.json", "resources/slavemodule.txt",
                f"resources/{private}_{kind}.py", f"resources/{private}/plant/arm.py",
                f"resources/{private}/controllers/compliance.py",
                f"resources/{private}/fmus/python_fmu.py", "resources/pythonfmu/fmi2slave.py"} \
            <= set(resources)
        assert all(n.startswith((f"resources/{private}/", "resources/pythonfmu/"))
                   for n in resources if n not in {"resources/wavecosim_build.json",
                                                   "resources/slavemodule.txt",
                                                   f"resources/{private}_{kind}.py"})
    else:
        assert resources == ["resources/wavecosim_build.json"]
    dynamic = subprocess.run(["readelf", "-d", "--dyn-syms", "-W", str(so)], capture_output=True,
                             text=True, check=True).stdout
    assert "libpython" not in dynamic and " Py" not in dynamic and "_Py" not in dynamic
    exported = {line.split()[7] for line in dynamic.splitlines()
                if len(line.split()) >= 8 and line.split()[7].startswith("fmi2")
                and line.split()[6] != "UND"}
    assert exported == set(FMI2_FUNCTIONS)
    assert read_config(path)["flavour"] == flavour
    if dll is not None:
        assert dll[:2] == b"MZ"
        return
    assert flavour == "compiled", f"{path.name} has no {win64} (pythonfmu's)"
    require_win64_tool(WIN64_CC)       # fails under CI, skips elsewhere, naming the compiler
    pytest.fail(f"{path.name} has no {win64} although {WIN64_CC} is installed")


# ---- FMI's error state ----------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["c1", "delay"])
def test_fractional_step_is_refused_then_the_error_state_until_a_state_is_restored(flavour_dir,
                                                                                    kind):
    """A sampled FMU (dt = 1e-4 s) equals its block (==) over 10 random steps and one step of
    5 dt (five samples, the inputs held). A step of 1.5 dt, and from the restored state one of
    0.5 dt: each returns fmi2Error, logged as the one line "<kind>: step at t = 0.0015 s, h =
    <h> s failed: " and the block's own refusal (for 1.5 dt: "<kind> is sampled every dt =
    0.0001 s: a communication step of 0.00015 s is not a whole number of samples (1.5)"). Then
    FMI's error state: fmi2DoStep is refused, logged as such, the getters still answer (the
    block's outputs); fmi2SetFMUstate to a state saved before brings the instance back, and it
    then replays the block's run exactly (==)."""
    comp, block = started(flavour_dir, kind)
    rows = inputs(block, random.Random(5), 20)
    try:
        for k in range(10):
            comp.set_inputs(rows[k])
            comp.do_step(k * DT, DT)
            block.set_inputs(rows[k])
            block.step(DT)
            assert comp.get_outputs() == block.get_outputs()
        comp.set_inputs(rows[10])
        comp.do_step(10 * DT, 5 * DT)
        block.set_inputs(rows[10])
        for _ in range(5):
            block.step(DT)
        assert comp.get_outputs() == block.get_outputs()
        t = 15 * DT
        saved = comp.get_state()
        for h in (1.5 * DT, 0.5 * DT):
            with pytest.raises(ValueError) as refused:
                block.step(h)
            comp.log.clear()
            with pytest.raises(FmuError) as err:
                comp.do_step(t, h)
            assert "status 3 (error)" in str(err.value)
            if h == 1.5 * DT:
                assert (f"{kind} is sampled every dt = 0.0001 s: a communication step of "
                        "0.00015 s is not a whole number of samples (1.5)") in str(err.value)
            assert list(comp.log) == [error_line(f"{kind}: step at t = 0.0015 s, h = {h:g} s "
                                                 f"failed: {refused.value}")]
            comp.log.clear()
            with pytest.raises(FmuError, match=r"status 3 \(error\)"):
                comp.do_step(t, DT)
            assert list(comp.log) == [error_line("fmi2DoStep is not allowed in error state "
                                                 "(after a failed call)")]
            assert comp.get_outputs() == block.get_outputs()     # getters still answer
            comp.set_state(saved)
        for k in range(11, 20):
            comp.set_inputs(rows[k])
            comp.do_step(t, DT)
            block.set_inputs(rows[k])
            block.step(DT)
            t += DT
            assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()


def test_value_references_are_checked_and_the_offender_named(flavour_dir):
    """Setting an output, a fixed parameter after initialization (a Real and a String), a
    value reference that does not exist, a variable as another type (Integer, Boolean): each
    returns fmi2Error and logs exactly one line naming the call, the variable and its value
    reference; nothing is written (the outputs stay the block's, K and design their values)."""
    comp, block = started(flavour_dir, "c1")
    fmu = comp._fmu
    try:
        vr = {v.name: v.valueReference for v in comp.model_description.modelVariables}
        last = len(comp.model_description.modelVariables) - 1
        fixed = "it is a fixed parameter and initialization is over"
        cases = [
            (lambda: fmu.setReal([vr["tau[2]"]], [1.0]),
             f"fmi2SetReal: variable tau[2] (value reference {vr['tau[2]']}) cannot be set: it is "
             "an output"),
            (lambda: fmu.setReal([vr["K"]], [5.0]),
             f"fmi2SetReal: variable K (value reference {vr['K']}) cannot be set: {fixed}"),
            (lambda: fmu.getReal([10_000]),
             f"fmi2GetReal: value reference 10000 does not exist (this FMU has 0..{last})"),
            (lambda: fmu.getInteger([vr["K"]]),
             f"fmi2GetInteger: variable K (value reference {vr['K']}) is not an Integer"),
            (lambda: fmu.setString([vr["design"]], ["V"]),
             f"fmi2SetString: variable design (value reference {vr['design']}) cannot be set: "
             f"{fixed}"),
            (lambda: fmu.getBoolean([vr["design"]]),
             f"fmi2GetBoolean: variable design (value reference {vr['design']}) is not a "
             "Boolean"),
        ]
        for call, line in cases:
            comp.log.clear()
            with pytest.raises(FMICallException) as err:
                call()
            assert err.value.status == ERROR
            assert list(comp.log) == [error_line(line)]
        assert comp.get_outputs() == block.get_outputs()
        assert fmu.getReal([vr["K"]]) == [block.p["K"]]
        assert fmu.getString([vr["design"]]) == [b"VI"]
    finally:
        comp.terminate()


# ---- logging, status queries, fmi2CancelStep ------------------------------------------------

def test_debug_logging_categories_are_checked_and_errors_always_logged(flavour_dir):
    """fmi2SetDebugLogging takes exactly the categories the model description declares (each
    alone, all five, none: fmi2OK, nothing logged), refuses an unknown one, a NULL one or an
    unknown after known ones with fmi2Error and one line naming it and the five, and a NULL
    instance with fmi2Error; with logging off, or on for warnings only, an error still
    reaches the logger (the host must learn why a call failed)."""
    with zipfile.ZipFile(path_of(flavour_dir, "c1")) as z:
        xml = ElementTree.fromstring(z.read("modelDescription.xml"))
    declared = [c.get("name") for c in xml.find("LogCategories")]
    assert declared == ["logStatusWarning", "logStatusDiscard", "logStatusError",
                        "logStatusFatal", "logAll"]
    comp, _ = started(flavour_dir, "c1")
    fmu = comp._fmu
    set_logging = fmu.dll.fmi2SetDebugLogging

    def categories(*names):
        return (c_char_p * max(1, len(names)))(*names)
    try:
        for names in [[c] for c in declared] + [declared]:
            comp.log.clear()
            assert set_logging(fmu.component, 1, len(names),
                               categories(*(n.encode() for n in names))) == OK
            assert list(comp.log) == []
        assert set_logging(fmu.component, 1, 0, None) == OK
        listed = "(this FMU has " + ", ".join(declared) + ")"
        for names, named in (([b"logEverything"], "logEverything"), ([None], "(null)"),
                             ([b"logAll", b"logStatusError", b"logFoo"], "logFoo")):
            comp.log.clear()
            assert set_logging(fmu.component, 1, len(names), categories(*names)) == ERROR
            assert list(comp.log) == [error_line(f"fmi2SetDebugLogging: unknown log category "
                                                 f"'{named}' {listed}")]
        assert set_logging(None, 1, 0, None) == ERROR
        good = comp.get_state()
        for on, names in ((0, []), (1, [b"logStatusWarning"])):
            assert set_logging(fmu.component, on, len(names), categories(*names)) == OK
            comp.log.clear()
            with pytest.raises(FmuError):
                comp.do_step(0.0, 0.5 * DT)
            assert len(comp.log) == 1 and "not a whole number of samples" in comp.log[0]
            assert comp.log[0].startswith(error_line("c1: step at t = 0 s, h = 5e-05 s failed"))
            comp.set_state(good)                  # out of the error state for the next one
    finally:
        comp.terminate()


def test_status_queries_and_cancel_step_say_no_step_is_ever_pending(flavour_dir):
    """FMI 2.0 (4.2.3) for an FMU whose fmi2DoStep never returns fmi2Pending:
    fmi2GetRealStatus(fmi2LastSuccessfulTime) is fmi2OK with the end of the last successful
    step (the start time, 0.25 s, before any; after a refused step unchanged, in the error state
    too; after fmi2SetFMUstate the saved state's; after fmi2Reset 0);
    fmi2GetBooleanStatus(fmi2Terminated) is fmi2OK and fmi2False (the model never asks to
    stop). Every other status kind of those two, fmi2GetStatus, fmi2GetIntegerStatus and
    fmi2GetStringStatus (any kind) and fmi2CancelStep return fmi2Error, write nothing and log
    one line saying why; a NULL instance or value pointer gets fmi2Error."""
    comp = FmuComponent("c2", path_of(flavour_dir, "c2"), timing=BLOCKS["c2"].timing)
    comp.setup(0.25, DT)
    comp.exit_initialization()
    fmu = comp._fmu
    dll, c = fmu.dll, fmu.component
    status, real, integer, boolean = (ctypes.c_int(-7), ctypes.c_double(-7.0), ctypes.c_int(-7),
                                      ctypes.c_int(-7))
    string = ctypes.c_char_p(b"untouched")

    def last_successful_time():
        real.value = -7.0
        comp.log.clear()
        assert dll.fmi2GetRealStatus(c, LAST_SUCCESSFUL_TIME, byref(real)) == OK
        assert list(comp.log) == []
        return real.value

    def refusals():
        """Every query that is refused, in every state: what it logs."""
        unsupported = "is not supported"
        pending = "(fmi2DoStep never returns fmi2Pending)"
        for kind in (DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED):
            calls = [(lambda: dll.fmi2GetStatus(c, kind, byref(status)),
                      f"fmi2GetStatus {unsupported} {pending}"),
                     (lambda: dll.fmi2GetIntegerStatus(c, kind, byref(integer)),
                      f"fmi2GetIntegerStatus {unsupported} (no integer status kinds in FMI 2.0)"),
                     (lambda: dll.fmi2GetStringStatus(c, kind, byref(string)),
                      f"fmi2GetStringStatus {unsupported} {pending}")]
            if kind != LAST_SUCCESSFUL_TIME:
                calls.append((lambda: dll.fmi2GetRealStatus(c, kind, byref(real)),
                              f"fmi2GetRealStatus other than fmi2LastSuccessfulTime {unsupported}"
                              " (no pending steps)"))
            if kind != TERMINATED:
                calls.append((lambda: dll.fmi2GetBooleanStatus(c, kind, byref(boolean)),
                              f"fmi2GetBooleanStatus other than fmi2Terminated {unsupported} "
                              "(no pending steps)"))
            for call, line in calls:
                comp.log.clear()
                real.value = -7.0
                assert call() == ERROR, line
                assert list(comp.log) == [error_line(line)]
            assert (status.value, real.value, integer.value, boolean.value, string.value) == \
                (-7, -7.0, -7, -7, b"untouched")
        comp.log.clear()
        assert dll.fmi2CancelStep(c) == ERROR
        assert list(comp.log) == [error_line("fmi2CancelStep is not supported (fmi2DoStep "
                                             "never runs asynchronously)")]
        boolean.value = -7
        assert dll.fmi2GetBooleanStatus(c, TERMINATED, byref(boolean)) == OK
        assert boolean.value == 0
        boolean.value = -7
    try:
        assert last_successful_time() == 0.25
        refusals()
        u = [0.05] * len(comp.inputs)
        comp.set_inputs(u)
        comp.do_step(0.25, DT)
        comp.do_step(0.25 + DT, 3 * DT)
        assert last_successful_time() == 0.25 + DT + 3 * DT
        saved = comp.get_state()
        comp.do_step(0.25 + 4 * DT, DT)
        with pytest.raises(FmuError):
            comp.do_step(0.25 + 5 * DT, 1.5 * DT)     # refused: FMI's error state
        assert last_successful_time() == 0.25 + 4 * DT + DT
        refusals()
        comp.set_state(saved)
        assert last_successful_time() == 0.25 + DT + 3 * DT
        assert dll.fmi2GetRealStatus(c, LAST_SUCCESSFUL_TIME, None) == ERROR
        assert dll.fmi2GetBooleanStatus(c, TERMINATED, None) == ERROR
        for query, value in ((dll.fmi2GetStatus, status), (dll.fmi2GetRealStatus, real),
                             (dll.fmi2GetIntegerStatus, integer),
                             (dll.fmi2GetBooleanStatus, boolean),
                             (dll.fmi2GetStringStatus, string)):
            assert query(None, LAST_SUCCESSFUL_TIME, byref(value)) == ERROR
        assert dll.fmi2CancelStep(None) == ERROR
        fmu.reset()
        assert last_successful_time() == 0.0
        fmu.setupExperiment(startTime=0.0)      # initialized again, for fmi2Terminate
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
    finally:
        comp.terminate()


# ---- instantiation, reset, initialization ---------------------------------------------------

@pytest.mark.parametrize("kind", ["plant", "delay"])
def test_guid_mismatch_is_refused_at_instantiation(flavour_dir, kind, tmp_path):
    """A model description and a binary of different builds: fmi2Instantiate returns NULL (fmpy
    raises) and logs both GUIDs."""
    path = path_of(flavour_dir, kind)
    unzipped = fmpy.extract(str(path), str(tmp_path / kind))
    md = fmpy.read_model_description(str(path))
    messages = []
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: messages.append(m.decode()))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    addLoggerProxy(byref(callbacks))
    guid = "{00000000-0000-0000-0000-000000000000}"
    fmu = FMU2Slave(guid=guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=kind)
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(callbacks=callbacks)
    fmu.freeLibrary()
    assert any(f"GUID {guid} does not match this binary's {md.guid}" in m for m in messages), \
        messages


def test_reset_returns_to_the_defaults(flavour_dir):
    """fmi2Reset: the instance is as after fmi2Instantiate (parameters at their defaults, time
    zero); initialized again it runs the default block exactly (==)."""
    comp, _ = started(flavour_dir, "c2", {"B": 123.0})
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


def test_state_restored_into_a_reset_instance_carries_on_exactly(flavour_dir):
    """A state saved mid-run with a non-default parameter (B = 123), restored after fmi2Reset
    (which put every parameter back to its default), continues the run exactly (==) as the
    block would: the restored state carries the parameters and rebuilds the block, and the
    instance is back in step mode."""
    comp, block = started(flavour_dir, "c2", {"B": 123.0})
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


def test_outputs_read_during_initialization_follow_the_parameters(flavour_dir, tmp_path):
    """The plant's outputs read in initialization mode are the default block's, and after q0[1]
    is set to 0.5 those of the block built with that q0 (q[1], x, y, exactly); fmi2Reset
    brings back the defaults (q0[1] and q[1] the default q0[1])."""
    path = path_of(flavour_dir, "plant")
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = ["q[1]", "x", "y"]

    def expected(q0_1=None):
        p = resolve({} if q0_1 is None else {"q0": (q0_1, *resolve({})["q0"][1:])})
        block = BLOCKS["plant"](p)
        out = dict(zip(block.outputs, block.get_outputs()))
        return [out[n] for n in names]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path), str(tmp_path / "plant")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        assert fmu.getReal([vr[n] for n in names]) == expected()
        fmu.setReal([vr["q0[1]"]], [0.5])
        assert fmu.getReal([vr[n] for n in names]) == expected(0.5) and expected(0.5)[0] == 0.5
        fmu.exitInitializationMode()
        fmu.doStep(0.0, DT)
        fmu.reset()
        assert fmu.getReal([vr["q0[1]"], vr["q[1]"]]) == [resolve({})["q0"][0]] * 2
    finally:
        fmu.freeInstance()
        fmu.freeLibrary()


# ---- broken states --------------------------------------------------------------------------

def test_foreign_or_broken_serialized_states_are_refused_by_name(flavour, flavour_dir):
    """Bytes that are no serialized state, a state cut short after a comma, JSON of another
    shape and a well-formed state of another FMU (2 inputs and no parameters where c2 has 15
    and 3) are refused with fmi2Error and a logged message saying what is wrong; the instance
    then keeps working from a good state (equal to the block, ==). Both flavours read the state
    in the one shell, so the words are the same: the reader says where the bytes stop being a
    state."""
    comp, block = started(flavour_dir, "c2")
    fmu = comp._fmu
    try:
        good = comp.get_state()
        cut = good[:good.index(b", ") + 2]                 # a number is missing
        other = b'{"values": [1.0, 2.0], "t": 0.0, "block": []}'
        cases = [(b"not a state", "(expected '{' at byte 0)"),
                 (cut, "(its block entry is cut short)"),
                 (other, "(unknown entry 'values')")]
        for blob, says in cases:
            comp.log.clear()
            with pytest.raises(FMICallException) as err:
                fmu.deSerializeFMUstate(blob)
            assert err.value.status == ERROR
            assert list(comp.log) == [error_line("fmi2DeSerializeFMUstate: not a state of a "
                                                 f"wavecosim FMU {says}")]
        foreign = fmu.deSerializeFMUstate(b'{"block": [], "inputs": [1.0, 2.0], "parameters": '
                                          b'[], "t": "0x0p+0", "running": true}')
        comp.log.clear()
        with pytest.raises(FMICallException) as err:
            fmu.setFMUstate(foreign)
        assert err.value.status == ERROR
        n_par = sum(v.causality == "parameter" for v in comp.model_description.modelVariables)
        assert (n_par, len(comp.inputs)) == (15, 3)
        counts = ("c2: the state has 0 parameter values and 2 inputs, this FMU has 15 parameter "
                  "values and 3 inputs")
        assert list(comp.log) == [error_line(f"fmi2SetFMUstate: {counts}")]
        fmu.freeFMUstate(foreign)
        comp.set_state(good)
        u = [0.05] * len(comp.inputs)
        comp.set_inputs(u)
        comp.do_step(0.0, DT)
        block.set_inputs(u)
        block.step(DT)
        assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()


# ---- building -------------------------------------------------------------------------------

def test_pythonfmu_binary_is_an_explicit_build_option(tmp_path):
    """pythonfmu_binary=True keeps pythonfmu's generic binary (no C compiler needed), which can
    only report a refused step as fmi2Discard: the build records the choice. (A third shell of
    the Python flavour, not a flavour of its own.)"""
    paths = build_fmus(tmp_path, kinds=["c1"], pythonfmu_binary=True)
    assert read_config(paths["c1"])["binary"] == "pythonfmu"
    comp = FmuComponent("c1", paths["c1"], timing=BLOCKS["c1"].timing)
    comp.setup(0.0, DT)
    comp.exit_initialization()
    try:
        with pytest.raises(FmuError, match=r"status 2 \(discard\)"):
            comp.do_step(0.0, 0.5 * DT)
    finally:
        comp.terminate()


def test_missing_compiler_is_a_clear_error_and_leaves_nothing(flavour, tmp_path):
    """$CC naming no program: `wavecosim build --flavour F --out DIR` exits 2 with one line
    naming the compiler and that it came from $CC ("could not be run: No such file or
    directory"); the output folder holds no FMU and no partial file. The Python flavour's line
    also says the way out (--pythonfmu-binary, which needs no compiler); the compiled flavour
    has no such way out."""
    out = subprocess.run([sys.executable, "-m", "wavecosim", "build", "--flavour", flavour,
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "CC": "/nonexistent/cc"})
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1
    assert out.stderr.startswith("wavecosim: error: the C compiler '/nonexistent/cc' (from "
                                 "$CC) could not be run: No such file or directory")
    assert ("--flavour python --pythonfmu-binary" in out.stderr) == (flavour == "python")
    assert list(tmp_path.iterdir()) == []

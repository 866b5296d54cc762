"""The compiled FMUs' errors and FMI state machine: a bad parameter, a refused step, a bad value
reference or a broken state returns fmi2Error and logs why, in the Python flavour's words (the
parameter checks run over tables generated from the same Parameter objects); FMI's error state,
the recovery from it, fmi2Reset, the GUID check and outputs read during initialization."""

import math
from ctypes import byref

import fmpy
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from wavecosim.cosim.fmu import FmuComponent, FmuError
from wavecosim.fmus.blocks import BLOCKS, resolve

from test_compiled_fmus import DT, path_of, started

HEAVY = {"m[1]": 2.0, "m[2]": 2.0, "m[3]": 1.0}


def failing_init(folder, kind, values):
    """The log of an instance whose fmi2ExitInitializationMode fails (asserted)."""
    comp = FmuComponent(kind, path_of(folder, kind), parameters=values,
                        timing=BLOCKS[kind].timing)
    with pytest.raises(FmuError, match=r"fmi2ExitInitializationMode failed with status 3"):
        comp.setup(0.0, DT)
        comp.exit_initialization()
    log = list(comp.log)
    comp.terminate()
    return log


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
    ("c1", {"K": 20.0, "b": 0.5, **HEAVY}, "K_c = (T_d/b + 1/K)^-1 = 16.129 Nm/rad does not "
                                           "exceed the largest norm of the gravity Hessian"),
    ("c2", {"T_d": 0.00625}, "'T_d' = 0.00625 s is not a whole number of sample periods"),
    ("reference", {"Kd[3]": 1e8}, "'Kd' (Cartesian stiffness diag(x, y, phi)) = (1000, 1000, 1e+08)"),
    ("delay", {"dt": 0.0}, "parameter 'dt' (sample period of every controller) = 0"),
    ("environment", {"c_h[2]": -1.0}, "'c_h' (hand: damping of the tip twist per axis) = (0, -1, 0)"),
    ("network", {"loss": 1.5}, "parameter 'loss'"),
    ("network", {"loss_policy": "holds"}, "(did you mean 'hold'"),
    ("network", {"delay_trace": "/nonexistent/trace.txt"}, "'delay_trace' = '/nonexistent/trace.txt': "
                                                          "cannot be read"),
])
def test_bad_parameter_is_logged_as_the_python_flavour_logs_it(compiled_dir, fmu_dir, kind,
                                                               values, needle):
    """fmi2ExitInitializationMode returns fmi2Error; the log names the parameter, its value and
    the valid range, and is the Python flavour's log line for line."""
    ours = failing_init(compiled_dir, kind, values)
    assert any(needle in line for line in ours), ours
    assert ours == failing_init(fmu_dir, kind, values)


@pytest.mark.parametrize("kind", ["plant", "c1", "c2", "reference", "delay", "environment",
                                  "network"])
def test_nan_input_fails_the_step_naming_it_as_the_python_flavour(compiled_dir, fmu_dir, kind):
    """A NaN on the second input (the delay line's only one): fmi2DoStep returns fmi2Error,
    logged with the input's name, the time and the step, as the Python flavour logs it."""
    logs = []
    for folder in (compiled_dir, fmu_dir):
        comp, _ = started(folder, kind)
        u = [comp.input_start[v] for v in comp.inputs]
        at = min(1, len(u) - 1)
        name = comp.inputs[at]
        u[at] = math.nan
        comp.set_inputs(u)
        comp.log.clear()
        with pytest.raises(FmuError, match=r"status 3 \(error\)"):
            comp.do_step(0.0, DT)
        logs.append(list(comp.log))
        comp.terminate()
    assert any(f"{kind}: step at t = 0 s, h = 0.0001 s failed: {kind}: input {name} = nan is not "
               "finite" in line for line in logs[0]), logs[0]
    assert logs[0] == logs[1]


@pytest.mark.parametrize("kind", ["c1", "delay"])
def test_fractional_step_is_refused_then_the_error_state_until_a_state_is_restored(compiled_dir,
                                                                                    kind):
    """A step of 1.5 dt: fmi2Error with both numbers; then fmi2DoStep is refused in FMI's error
    state, getters still answer, and a state saved before brings the instance back to replay
    the block exactly."""
    comp, block = started(compiled_dir, kind)
    try:
        u = [comp.input_start[v] + 0.01 for v in comp.inputs]
        comp.set_inputs(u)
        comp.do_step(0.0, DT)
        block.set_inputs(u)
        block.step(DT)
        saved = comp.get_state()
        with pytest.raises(FmuError) as err:
            comp.do_step(DT, 1.5 * DT)
        assert (f"{kind} is sampled every dt = 0.0001 s: a communication step of 0.00015 s is not "
                "a whole number of samples (1.5)") in str(err.value)
        comp.log.clear()
        with pytest.raises(FmuError):
            comp.do_step(DT, DT)
        assert any("fmi2DoStep is not allowed in error state" in line for line in comp.log)
        assert comp.get_outputs() == block.get_outputs()
        comp.set_state(saved)
        for k in range(1, 6):
            comp.set_inputs(u)
            comp.do_step(k * DT, 5 * DT if k == 5 else DT)
            block.set_inputs(u)
            for _ in range(5 if k == 5 else 1):
                block.step(DT)
            assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()


def test_a_step_that_fails_in_the_equations_is_logged(compiled_dir):
    """qbar_max_iter = 1: C#1's q2bar iteration fails inside the step; fmi2Error and the
    message (no traceback: there is no Python)."""
    comp, _ = started(compiled_dir, "c1", {"qbar_max_iter": 1})
    try:
        comp.set_inputs([0.1] * len(comp.inputs))
        with pytest.raises(FmuError) as err:
            comp.do_step(0.0, DT)
        assert "status 3 (error)" in str(err.value)
        assert "q2bar iteration did not converge in 1 iterations" in str(err.value)
    finally:
        comp.terminate()


def test_value_references_are_checked_and_the_offender_named(compiled_dir, fmu_dir):
    """Setting an output, a fixed parameter after initialization, a value reference that does
    not exist, a variable of another type: fmi2Error, and the log line of the Python flavour."""
    logs = []
    for folder in (compiled_dir, fmu_dir):
        comp, block = started(folder, "c1")
        fmu = comp._fmu
        var = {v.name: v.valueReference for v in comp.model_description.modelVariables}
        calls = [lambda: fmu.setReal([var["tau[2]"]], [1.0]),
                 lambda: fmu.setReal([var["K"]], [5.0]), lambda: fmu.getReal([10_000]),
                 lambda: fmu.getInteger([var["K"]]), lambda: fmu.setString([var["design"]], ["V"]),
                 lambda: fmu.getBoolean([var["design"]])]
        log = []
        for call in calls:
            comp.log.clear()
            with pytest.raises(FMICallException) as err:
                call()
            assert err.value.status == 3
            log += list(comp.log)
        assert comp.get_outputs() == block.get_outputs()
        assert fmu.getReal([var["K"]]) == [block.p["K"]] and fmu.getString([var["design"]]) == [b"VI"]
        comp.terminate()
        logs.append(log)
    assert any("variable tau[2] (value reference" in line and "it is an output" in line
               for line in logs[0])
    assert logs[0] == logs[1]


def test_outputs_read_during_initialization_follow_the_parameters(compiled_dir, fmu_dir):
    """The plant's outputs read in initialization mode after q0[1] is set are those of the new
    q0 (as the Python flavour's); fmi2Reset brings back the defaults and time zero."""
    got = []
    for folder in (compiled_dir, fmu_dir):
        path = path_of(folder, "plant")
        md = fmpy.read_model_description(str(path))
        var = {v.name: v.valueReference for v in md.modelVariables}
        unzipped = fmpy.extract(str(path))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([var["q0[1]"]], [0.5])
        during = fmu.getReal([var["q[1]"], var["x"], var["y"]])
        fmu.exitInitializationMode()
        fmu.doStep(0.0, DT)
        fmu.reset()
        after_reset = fmu.getReal([var["q0[1]"], var["q[1]"]])
        fmu.freeInstance()
        got.append((during, after_reset))
    assert got[0][0][0] == 0.5 and got[0] == got[1]
    assert got[0][1] == [resolve({})["q0"][0]] * 2


def test_foreign_or_broken_serialized_states_are_refused(compiled_dir):
    """Bytes that are no state, a state cut short, a state of another shape and a state with
    other counts: fmi2Error with what is wrong; a good state afterwards works. (The reader never
    reads past the bytes given: checked once under AddressSanitizer.)"""
    comp, block = started(compiled_dir, "c2")
    fmu = comp._fmu
    try:
        good = comp.get_state()
        comp.log.clear()
        with pytest.raises(FMICallException):
            fmu.deSerializeFMUstate(b"not a state")
        assert any("not a state of a wavecosim FMU" in line for line in comp.log), list(comp.log)
        comp.log.clear()
        with pytest.raises(FMICallException):     # cut after a comma: a number is missing
            fmu.deSerializeFMUstate(good[:good.index(b", ") + 2])
        assert any("a number expected, found ''" in line for line in comp.log), list(comp.log)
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
        comp.set_state(good)
        u = [0.05] * len(comp.inputs)
        comp.set_inputs(u)
        comp.do_step(0.0, DT)
        block.set_inputs(u)
        block.step(DT)
        assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()


def test_guid_mismatch_is_refused_at_instantiation(compiled_dir):
    md = fmpy.read_model_description(str(path_of(compiled_dir, "delay")))
    unzipped = fmpy.extract(str(path_of(compiled_dir, "delay")))
    messages = []
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: messages.append(m.decode()))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    addLoggerProxy(byref(callbacks))
    fmu = FMU2Slave(guid="{0}", unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="delay")
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(callbacks=callbacks)
    fmu.freeLibrary()
    assert any(f"GUID {{0}} does not match this binary's {md.guid}" in m for m in messages)

"""FmuComponent on a tiny PythonFMU built in the test: interface, stepping, state, errors, cleanup."""

from __future__ import annotations

import json
import re
import os
import textwrap
import warnings

import numpy as np
import pytest

pythonfmu = pytest.importorskip("pythonfmu")

from wavecosim.cosim.errors import ConfigurationError, StateError  # noqa: E402
from wavecosim.cosim.execution import Execution  # noqa: E402
from wavecosim.cosim.fmu import FmuComponent  # noqa: E402
from wavecosim.cosim.system import System  # noqa: E402
from tests.cosim.mocks import Counter  # noqa: E402

# All PythonFMU FMUs in one process share one interpreter: the script gets a
# module name no other test or FMU uses.
SCRIPT = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class WavecosimTestGainCounter(Fmi2Slave):
    """y = gain * u (set before the step), n = number of steps taken; fails when u > 1e6."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.gain = 1.0
        self.y = 0.0
        self.n = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, start=0.0))
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable, start=1.0))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("n", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if self.u > 1e6:
            self.log(f"input u = {self.u} is out of range", Fmi2Status.error)
            return False
        self.y = self.gain * self.u
        self.n += 1.0
        return True
'''


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmu")
    script = folder / "wavecosim_test_fmu_gain_counter.py"
    script.write_text(textwrap.dedent(SCRIPT))
    return pythonfmu.FmuBuilder.build_FMU(script, dest=folder, canGetAndSetFMUstate=True,
                                          canSerializeFMUstate=True)


def test_interface_from_model_description(fmu_path):
    """Inputs, outputs (model-description order), input start values and timing come from the FMU."""
    fmu = FmuComponent("f", fmu_path, parameters={"gain": 3.0})
    assert (fmu.inputs, fmu.outputs, fmu.input_start) == (("u",), ("y", "n"), {"u": 0.0})
    assert fmu.timing == "continuous" and fmu.can_get_set_state


def test_bad_parameters(fmu_path):
    """Unknown parameter (closest offered), a non-parameter, a wrong value type: refused at construction."""
    with pytest.raises(ConfigurationError, match=r"^component 'f': \S+\.fmu has no parameter "
                                                 r"'gian'; closest: gain$"):
        FmuComponent("f", fmu_path, parameters={"gian": 3.0})
    with pytest.raises(ConfigurationError, match=r"'y' is a variable of causality 'output' of "
                                                 r"\S+: only parameters can be set"):
        FmuComponent("f", fmu_path, parameters={"y": 3.0})
    with pytest.raises(ConfigurationError, match=r"^component 'f': parameter 'gain' is Float64: "
                                                 r"expected a number, got str '3'$"):
        FmuComponent("f", fmu_path, parameters={"gain": "3"})


def test_steps_state_and_cleanup(fmu_path):
    """Direct use: y = 3*u after a step, n counts steps; get/set state rewinds n; terminate cleans up."""
    fmu = FmuComponent("f", fmu_path, parameters={"gain": 3.0})
    fmu.setup(0.0, 0.1)
    fmu.exit_initialization()
    assert fmu.get_outputs() == [0.0, 0.0]
    folder = fmu._unzipdir
    assert os.path.isdir(folder)
    fmu.set_inputs([2.0])
    fmu.do_step(0.0, 0.1)
    assert fmu.get_outputs() == [6.0, 1.0]
    state = fmu.get_state()
    fmu.set_inputs([1.0])
    fmu.do_step(0.1, 0.1)
    assert fmu.get_outputs() == [3.0, 2.0]
    fmu.set_state(state)
    assert fmu.get_outputs() == [6.0, 1.0]
    fmu.terminate()
    fmu.terminate()  # idempotent
    assert not os.path.exists(folder)


def test_in_a_system_matches_expected(fmu_path):
    """Counter -> FMU (gain 3, delay 2 steps): the FMU's y at sample k is 3*max(k-3, -1) for k >= 1.

    The FMU is continuous: its sample k is its output after step k-1, computed
    from the input of step k-1 = counter sample k-1-2. Sample 0 is the initial
    output 0.0. n at sample k is k, for k = 0 .. n: the stop row (t_n) has the FMU's outputs
    after the last step, sample n.
    """
    n = 10
    system = System([Counter("c"), FmuComponent("f", fmu_path, parameters={"gain": 3.0})],
                    step=0.1, stop=n * 0.1)
    system.connect("c.y", "f.u", 0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = Execution(system).run()
    assert result.status == "complete", result.message
    k = np.arange(n + 1)
    expected_y = np.where(k >= 1, 3.0 * np.maximum(k - 3, -1), 0.0)
    np.testing.assert_array_equal(result.column("f.y"), expected_y)
    np.testing.assert_array_equal(result.column("f.n"), k.astype(float))


def test_failure_carries_fmu_log(fmu_path):
    """doStep failing (u > 1e6): the run fails naming the component, time and the FMU's own log message."""
    class Big(Counter):
        def do_step(self, t, h):
            super().do_step(t, h)
            self._y = [1e7 if self._k > 2 else 0.0]

    system = System([Big("c"), FmuComponent("f", fmu_path)], step=0.1, stop=1.0)
    system.connect("c.y", "f.u")
    result = Execution(system).run()
    assert result.status == "failed" and result.steps == 2
    assert result.message.startswith("component 'f' failed at t=0.2 s: do_step raised FmuError: "
                                     "fmi2DoStep(t=0.2, h=0.1) failed with status")
    assert "input u = 10000000.0 is out of range" in result.message
    assert system.components["f"]._unzipdir is None  # terminated, folder removed


def variant(folder, class_name: str, extra: str = "", **flags):
    """The test FMU's script under another class (and module) name, with `extra` appended."""
    script = folder / f"wavecosim_test_fmu_{class_name.lower()}.py"
    script.write_text(textwrap.dedent(SCRIPT).replace("WavecosimTestGainCounter", class_name)
                      + textwrap.dedent(extra))
    return pythonfmu.FmuBuilder.build_FMU(script, dest=folder, canGetAndSetFMUstate=True,
                                          **flags)


def stepped(name: str, path, **parameters) -> FmuComponent:
    """An FMU component set up and stepped once from t = 0 with u = 2."""
    fmu = FmuComponent(name, path, parameters=parameters)
    fmu.setup(0.0, 0.1)
    fmu.exit_initialization()
    fmu.set_inputs([2.0])
    fmu.do_step(0.0, 0.1)
    return fmu


def test_state_is_the_serialized_fmu_state_and_its_vector_its_json_floats(fmu_path):
    """get_state is the serialized state (bytes, so it outlives the instance and pickles); the
    state vector is its JSON's floats, here pythonfmu's variables u, gain, y, n; setting n
    through the vector is what the FMU outputs next."""
    fmu = stepped("f", fmu_path, gain=3.0)
    try:
        state = fmu.get_state()
        assert isinstance(state, bytes) and json.loads(state) == {
            "u": 2.0, "gain": 3.0, "y": 6.0, "n": 1.0}
        assert fmu.state_vector() == [2.0, 3.0, 6.0, 1.0]
        fmu.set_state_vector([2.0, 3.0, 6.0, 41.0])
        assert fmu.get_outputs() == [6.0, 41.0]
        fmu.do_step(0.1, 0.1)
        assert fmu.get_outputs() == [6.0, 42.0]
        with pytest.raises(StateError, match=r"component 'f': 3 values given for a state of 4"):
            fmu.set_state_vector([1.0, 2.0, 3.0])
        fmu.set_state(state)
        assert fmu.get_outputs() == [6.0, 1.0]
    finally:
        fmu.terminate()


def test_fmu_that_cannot_serialize_its_state_is_refused_naming_the_flag(tmp_path):
    """canSerializeFMUstate false (pythonfmu's default): get_state and set_state name the
    component, the FMU and the flag."""
    fmu = FmuComponent("g", variant(tmp_path, "WavecosimTestUnserializable"))
    fmu.setup(0.0, 0.1)
    try:
        message = (r"component 'g': cannot save the state of WavecosimTestUnserializable.fmu: "
                   r"its model description says canSerializeFMUstate = false")
        with pytest.raises(StateError, match=message):
            fmu.get_state()
        with pytest.raises(StateError, match="cannot restore the state"):
            fmu.set_state(b"{}")
    finally:
        fmu.terminate()


def test_fmu_whose_serialized_state_is_not_json_has_no_state_vector(tmp_path):
    """An FMU that serializes its state with pickle saves and restores it, but its state vector
    is refused, naming the component and why."""
    path = variant(tmp_path, "WavecosimTestPickledState", '''
        import pickle
        WavecosimTestPickledState._fmu_state_to_bytes = staticmethod(pickle.dumps)
        WavecosimTestPickledState._fmu_state_from_bytes = staticmethod(pickle.loads)
        ''', canSerializeFMUstate=True)
    fmu = stepped("p", path)
    try:
        state = fmu.get_state()
        fmu.do_step(0.1, 0.1)
        fmu.set_state(state)
        assert fmu.get_outputs() == [2.0, 1.0]
        with pytest.raises(StateError, match=r"component 'p': the serialized state of "
                                             r"WavecosimTestPickledState.fmu is not JSON"):
            fmu.state_vector()
    finally:
        fmu.terminate()


def test_fmi_functions_are_declared_as_fmpy_declares_them(tmp_path):
    """The component's loader reads fmpy's table of FMI functions once, from the functions'
    annotations (fmpy reads the signatures with inspect at every instantiation; the table read
    so equals fmpy's entry for entry): a later instance gets the
    same functions (every fmi2 name fmpy loads) with the same argument names, argument types
    and result types as fmpy's own FMU2Slave gives the same FMU (the compiled C#2: no Python
    inside to share the process's); all instantiate."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    from wavecosim.cosim.fmu_library import FMU2SlaveTable, _annotated_table
    from wavecosim.fmus.build import ensure_fmus
    path = str(ensure_fmus()["c2"])
    md = fmpy.read_model_description(path)
    folder = fmpy.extract(path, str(tmp_path / "c2"))
    kw = dict(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier)
    slaves = [FMU2Slave(**kw), FMU2SlaveTable(**kw), FMU2SlaveTable(**kw)]
    assert FMU2SlaveTable._table is not None

    def table(slave):
        return {name: (list(f.argnames), list(f.argtypes), f.restype)
                for name, f in slave._functions.items()}

    ours = table(slaves[2])
    theirs = table(slaves[0])
    assert {n: v for n, v in ours.items() if theirs.get(n) != v} == {}
    assert ours == theirs and len(ours) >= 30 and "fmi2DoStep" in ours
    # the table read from the annotations (not inspect) is fmpy's, entry for entry
    annotated = _annotated_table(FMU2Slave)
    assert annotated is not None
    assert {name: (list(a), list(t), r) for name, a, t, r in annotated} == theirs
    for slave in slaves:      # one library (one folder) under the three: freed once, at the end
        slave.instantiate()
    for slave in slaves:
        slave.freeInstance()
    slaves[0].freeLibrary()


def test_only_this_platforms_binaries_are_unpacked(tmp_path, monkeypatch):
    """An FMU with binaries for linux64 and win64 (the compiled flavour with MinGW-w64, or
    pythonfmu's): the folder the component unpacks during a run holds binaries/linux64 and
    not binaries/win64 (never loaded here), and the run works."""
    import tempfile
    import zipfile

    from wavecosim.fmus.build import ensure_fmus
    source = ensure_fmus()["c2"]
    fmu = tmp_path / "c2.fmu"
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(fmu, "w") as out:
        for info in src.infolist():
            out.writestr(info, src.read(info))
        if not any(n.startswith("binaries/win64/") for n in src.namelist()):
            out.writestr("binaries/win64/WavecosimC2.dll", b"MZ not loaded here")
    folder = tmp_path / "unpacked"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    component = FmuComponent("c2", fmu)
    component.setup(0.0, 1e-4)
    try:
        (unpacked,) = folder.iterdir()
        assert sorted(p.name for p in (unpacked / "binaries").iterdir()) == ["linux64"]
        component.exit_initialization()
        component.do_step(0.0, 1e-4)
        assert len(component.get_outputs()) == len(component.outputs)
    finally:
        component.terminate()


def test_model_description_is_validated_as_fmpy_validates_it(tmp_path):
    """The model description is checked against the FMI 2.0 schema (compiled once per process)
    and by fmpy's own checks, as ``fmpy.read_model_description`` does: a variable without a
    name (schema) and a variable name given twice (fmpy's check) are each refused naming the
    FMU and the problem; the unchanged description reads to what fmpy reads."""
    import zipfile

    import fmpy

    from wavecosim.cosim.fmu_description import read_model_description
    from wavecosim.fmus.build import ensure_fmus
    source = ensure_fmus()["c2"]
    with zipfile.ZipFile(source) as z:
        xml = z.read("modelDescription.xml").decode()

    def fmu_with(name, text):
        path = tmp_path / name
        with zipfile.ZipFile(source) as src, zipfile.ZipFile(path, "w") as out:
            for info in src.infolist():
                out.writestr(info, text.encode() if info.filename == "modelDescription.xml"
                             else src.read(info))
        return path

    first = xml.index('<ScalarVariable name="')
    nameless = xml[:first] + '<ScalarVariable ' + xml[first:].split(" ", 2)[2]
    with pytest.raises(ConfigurationError, match=r"(?s)component 'c2': the model description of "
                       r".*nameless\.fmu' does not parse: .*ERROR \(line \d+, column \d+\): "
                       r"Element 'ScalarVariable': The attribute 'name' is required"):
        read_model_description("c2", fmu_with("nameless.fmu", nameless))
    names = [part.split('"', 1)[0] for part in xml.split('<ScalarVariable name="')[1:]]
    twice = xml.replace(f'name="{names[1]}"', f'name="{names[0]}"', 1)
    with pytest.raises(ConfigurationError, match=rf'(?s)does not parse: .*The variable name '
                       rf'"{re.escape(names[0])}" \(line \d+\) is not unique'):
        read_model_description("c2", fmu_with("twice.fmu", twice))
    ours = read_model_description("c2", fmu_with("same.fmu", xml))
    theirs = fmpy.read_model_description(str(source))
    assert ours.guid == theirs.guid
    assert ([(v.name, v.valueReference, v.causality, v.type, v.start) for v in ours.modelVariables]
            == [(v.name, v.valueReference, v.causality, v.type, v.start)
                for v in theirs.modelVariables])


def test_model_descriptions_are_kept_in_the_user_cache(tmp_path, monkeypatch):
    """A fresh process (the in-process cache cleared) reads an FMU's description once per
    machine: the first read stores it in $WAVECOSIM_CACHE/model-descriptions (one entry), the
    next is served from there without parsing (fmpy's parser not called) and equals fmpy's
    own reading; a damaged entry is parsed and stored again; a cache that cannot be written
    changes nothing but the speed."""
    import fmpy

    from wavecosim.cosim import fmu_description
    from wavecosim.cosim.fmu_description import read_model_description
    from wavecosim.fmus.build import ensure_fmus
    path = ensure_fmus()["c2"]
    cache = tmp_path / "cache"
    monkeypatch.setenv("WAVECOSIM_CACHE", str(cache))
    parses = []
    real = fmu_description._parse_validated
    monkeypatch.setattr(fmu_description, "_parse_validated",
                        lambda *a: parses.append(a) or real(*a))

    def fresh_read():
        fmu_description._parsed.cache_clear()
        return read_model_description("c2", path)

    first = fresh_read()
    (entry,) = (cache / "model-descriptions").iterdir()
    assert len(parses) == 1
    second = fresh_read()
    assert len(parses) == 1                       # served from the cache
    theirs = fmpy.read_model_description(str(path))
    for md in (first, second):
        assert md.guid == theirs.guid and md.coSimulation.modelIdentifier == \
            theirs.coSimulation.modelIdentifier
        assert [(v.name, v.valueReference, v.causality, v.type, v.start, v.variability)
                for v in md.modelVariables] == \
            [(v.name, v.valueReference, v.causality, v.type, v.start, v.variability)
             for v in theirs.modelVariables]
    entry.write_bytes(b"not a pickle")
    assert fresh_read().guid == theirs.guid and len(parses) == 2
    assert entry.read_bytes() != b"not a pickle"  # stored again
    monkeypatch.setenv("WAVECOSIM_CACHE", str(tmp_path / "a-file"))
    (tmp_path / "a-file").write_text("in the way of a folder")
    assert fresh_read().guid == theirs.guid and len(parses) == 3
    fmu_description._parsed.cache_clear()

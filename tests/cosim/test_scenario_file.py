"""TOML scenario files: a valid file builds and runs; every kind of mistake is named."""

from __future__ import annotations

import re
import textwrap

import numpy as np
import pytest

from wavecosim.cosim.errors import ConfigurationError, ScenarioFileError
from wavecosim.cosim.execution import Execution
from wavecosim.cosim import scenario_file
from wavecosim.cosim.scenario_file import component_factory, load_scenario_file
from tests.cosim.mocks import Counter, Gain, Identity

TYPES = {
    "counter": lambda name, params: Counter(name, **params),
    "identity": lambda name, params: Identity(name, **params),
    "gain": lambda name, params: Gain(name, **params),
}

VALID = """\
[scenario]
base = "fig13"
name = "unit"

[system]
step = 1e-4
stop = 0.002
algorithm = "gauss-seidel"
order = ["src", "g", "id"]

[parameters]
T_d = 0.0006
k = 2.5

[components.src]
type = "counter"

[components.g]
type = "gain"
[components.g.parameters]
gain = { param = "k" }

[components.id]
type = "identity"

[[connections]]
from = "src.y"
to = "g.u"

[[connections]]
from = "g.y"
to = "id.u"
delay = "T_d"
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def load_error(tmp_path, text) -> ScenarioFileError:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioFileError) as info:
        load_scenario_file(path, types=TYPES)
    return info.value


def test_valid_file_builds_and_runs(tmp_path):
    """The valid file: delay by parameter name (0.0006 s = 6 steps), gain by { param = "k" }.

    id.y at sample k = 2.5 * (k - 6) for k >= 6; before that the gain's initial
    output 0.0 fills the delay line.
    """
    loaded = load_scenario_file(write(tmp_path, VALID), types=TYPES)
    assert loaded.scenario == {"base": "fig13", "name": "unit"}
    assert loaded.parameters == {"T_d": 0.0006, "k": 2.5}
    system = loaded.system
    assert system.components["g"].gain == 2.5
    assert [c.delay for c in system.connections] == [0.0, 0.0006]
    execution = Execution(system)
    assert [execution.latencies()[c] for c in system.connections] == [0, 6]
    result = execution.run()
    k = np.arange(20)
    y = np.where(k >= 6, 2.5 * (k - 6), 0.0)
    np.testing.assert_array_equal(result.column("id.y"), np.append(y, y[-1]))  # held at stop
    assert result.meta["parameters"] == {"T_d": 0.0006, "k": 2.5}


def test_types_are_passed_in(tmp_path):
    """The types come with each call: a name given in one call's mapping is unknown to the
    next, a file naming a type not given is refused naming it and the closest given ones, and
    the types are a required argument (the module keeps no registry)."""
    path = write(tmp_path, """
        [system]
        step = 0.5
        stop = 1.0
        [components.c]
        type = "test-scenario-counter"
    """)
    result = Execution(load_scenario_file(path, {"test-scenario-counter": TYPES["counter"]}).system).run()
    assert result.column("c.y").tolist() == [0.0, 1.0, 1.0]     # the stop row holds sample 1

    with pytest.raises(ScenarioFileError) as info:
        load_scenario_file(path, {"scenario-counter": TYPES["counter"], "identity": TYPES["identity"],
                                  "test-counter": TYPES["counter"]})
    assert info.value.key == "components.c.type"
    assert info.value.reason == ("unknown component type 'test-scenario-counter'; "
                                 "closest: scenario-counter, test-counter")
    with pytest.raises(ScenarioFileError) as info:
        load_scenario_file(path, {})
    assert info.value.reason == "unknown component type 'test-scenario-counter'; there are none"

    with pytest.raises(TypeError, match="types"):
        load_scenario_file(path)
    assert not hasattr(scenario_file, "register_component_type")
    assert not hasattr(scenario_file, "registered_component_types")


def test_settings_only_file(tmp_path):
    """Without [components] the file carries settings and parameters only (system is None)."""
    loaded = load_scenario_file(write(tmp_path, """
        [scenario]
        base = "fig13"
        [system]
        stop = 2.0
        [parameters]
        T_d = 0.1
    """), types=TYPES)
    assert loaded.system is None
    assert (loaded.settings, loaded.parameters, loaded.scenario) == ({"stop": 2.0}, {"T_d": 0.1}, {"base": "fig13"})


def test_unknown_key(tmp_path):
    """A misspelt key is refused with its path, its table and the closest valid key."""
    error = load_error(tmp_path, VALID.replace('to = "id.u"', 'too = "id.u"'))
    assert error.key == "connections[1].too"
    assert error.reason == "unknown key 'too' in [connections[1]]; closest: to"
    assert str(error) == f"{error.path}: connections[1].too: unknown key 'too' in [connections[1]]; closest: to"

    error = load_error(tmp_path, VALID.replace("stop = 0.002", "stpo = 0.002"))
    assert (error.key, error.reason) == ("system.stpo", "unknown key 'stpo' in [system]; closest: stop, step")

    error = load_error(tmp_path, "[sytem]\nstep = 1\n")
    assert (error.key, error.reason) == ("sytem", "unknown key 'sytem' in the top level; closest: system")


def test_wrong_type(tmp_path):
    """A string where a number is expected: the key and the expected type are named."""
    error = load_error(tmp_path, VALID.replace("step = 1e-4", 'step = "1e-4"'))
    assert (error.key, error.reason) == ("system.step", "expected a number, got a string '1e-4'")
    error = load_error(tmp_path, VALID.replace('order = ["src", "g", "id"]', 'order = "src"'))
    assert (error.key, error.reason) == ("system.order", "expected an array of component names, got a string")


def test_unknown_component_type(tmp_path):
    """type = "identiy": the closest registered type is offered."""
    error = load_error(tmp_path, VALID.replace('type = "identity"', 'type = "identiy"'))
    assert error.key == "components.id.type"
    assert error.reason == "unknown component type 'identiy'; closest: identity"
    with pytest.raises(ConfigurationError, match="unknown component type 'gian'; closest: gain"):
        component_factory("gian", TYPES)


def test_malformed_toml_line_number(tmp_path):
    """A syntax error keeps tomllib's message and gives the line (here line 3)."""
    error = load_error(tmp_path, "[system]\nstep = 1e-4\nstop 0.5\n")
    assert error.line == 3
    assert error.key is None
    assert re.search(r"invalid TOML: .*\(at line 3, column \d+\)", error.reason)


def test_delay_parameter_unknown(tmp_path):
    """delay = "T_dd": not an entry of [parameters]; the closest is offered."""
    error = load_error(tmp_path, VALID.replace('delay = "T_d"', 'delay = "T_dd"'))
    assert (error.key, error.reason) == ("connections[1].delay", "'T_dd' is not an entry of [parameters]; closest: T_d")


def test_wiring_error_points_to_entry(tmp_path):
    """A bad variable in the 2nd connection is reported at connections[1], with closest names."""
    error = load_error(tmp_path, VALID.replace('to = "id.u"', 'to = "id.uu"'))
    assert error.key == "connections[1]"
    assert error.reason == "connection g.y -> id.uu: component 'id' has no input 'uu'; closest: u"


def test_non_whole_delay_in_file(tmp_path):
    """A delay parameter that is not a whole number of steps: both numbers given."""
    error = load_error(tmp_path, VALID.replace("T_d = 0.0006", "T_d = 0.00065"))
    assert error.key == "connections[1]"
    assert error.reason == ("connection g.y -> id.u: delay 0.00065 s is not a whole number of steps "
                            "of 0.0001 s (6.5 steps)")


def test_bad_component_parameter(tmp_path):
    """A factory refusing its parameters (unexpected keyword): reported under the component."""
    error = load_error(tmp_path, VALID.replace("gain = { param = \"k\" }", "gian = 1.0"))
    assert error.key == "components.g"
    assert error.reason.startswith("cannot build a 'gain': ")
    assert "gian" in error.reason


def test_missing_file(tmp_path):
    """A file that does not exist: ScenarioFileError naming it."""
    with pytest.raises(ScenarioFileError, match=r"nope\.toml: cannot read: No such file or directory"):
        load_scenario_file(tmp_path / "nope.toml", types=TYPES)

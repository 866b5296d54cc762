"""Every configuration and run-time error of the master, provoked, with its message checked."""

from __future__ import annotations

import json
import os
import re
import warnings

import numpy as np
import pytest

from wavecosim.cosim.connection import Connection, split_endpoint, whole_steps
from wavecosim.cosim.errors import ComponentError, ConfigurationError, WiringError
from wavecosim.cosim.execution import Execution
from wavecosim.cosim.observers import DivergenceStop, Recorder
from wavecosim.cosim.files import atomic_write
from wavecosim.cosim.system import System
from tests.cosim.mocks import Counter, Failing, Gain, Identity, Interrupting

H = 1e-4


def two(**kwargs) -> System:
    """counter -> id, 10 steps, with keyword overrides."""
    args = dict(step=H, stop=10 * H)
    args.update(kwargs)
    return System([Counter("counter"), Identity("id")], **args)


# -- configuration --------------------------------------------------------------

def test_endpoint_split_at_first_dot():
    """'ctrl.e_fig.x' is variable 'e_fig.x' of component 'ctrl'; no dot is refused."""
    assert split_endpoint("ctrl.e_fig.x") == ("ctrl", "e_fig.x")
    assert split_endpoint("plant.q[1]") == ("plant", "q[1]")
    with pytest.raises(WiringError, match=r"'ctrl' is not of the form 'component.variable'"):
        split_endpoint("ctrl")


def test_whole_steps_tolerance():
    """0.006 / 1e-4 (= 59.99999999999999 in floats) is 60 steps; 0.00625 is refused as 62.5."""
    assert whole_steps(0.006, 1e-4, "delay") == 60
    assert whole_steps(0.5, 1e-4, "stop") == 5000
    with pytest.raises(ConfigurationError, match=re.escape(
            "delay 0.00625 s is not a whole number of steps of 0.0001 s (62.5 steps)")):
        whole_steps(0.00625, 1e-4, "delay")


def test_non_integer_delay():
    """A delay that is not a whole number of steps names the connection and both numbers."""
    system = System([Counter("c1"), Identity("c2")], step=H, stop=10 * H)
    system.connect("c1.y", "c2.u", 0.00625)
    with pytest.raises(WiringError) as info:
        system.validate()
    assert str(info.value) == (
        "connection c1.y -> c2.u: delay 0.00625 s is not a whole number of steps "
        "of 0.0001 s (62.5 steps)")


def test_negative_delay():
    """A negative delay is refused, naming it."""
    system = two()
    system.connect("counter.y", "id.u", -H)
    with pytest.raises(WiringError, match=re.escape("connection counter.y -> id.u: delay -0.0001 s must be finite and >= 0")):
        system.validate()


def test_non_integer_stop():
    """stop - start not a whole number of steps: message gives both numbers and the ratio."""
    with pytest.raises(ConfigurationError) as info:
        two(stop=0.50005, step=1e-4).validate()
    assert str(info.value) == (
        "system: stop 0.50005 s - start 0.0 s = 0.50005 s is not a whole number of steps "
        "of 0.0001 s (5000.5 steps)")


@pytest.mark.parametrize("kwargs, message", [
    (dict(step=0.0), "system: step must be > 0 s, not 0.0"),
    (dict(step=-1e-3), "system: step must be > 0 s, not -0.001"),
    (dict(stop=0.0), "system: stop 0.0 s must be after start 0.0 s"),
    (dict(stop=float("nan")), "system: stop must be a finite number, not nan"),
    (dict(algorithm="gauss-siedel"), "system: unknown algorithm 'gauss-siedel'; closest: gauss-seidel"),
    (dict(order=["counter", "idd"]),
     "system: order must list every component exactly once: unknown 'idd'; closest: id; missing 'id'"),
    (dict(order=["counter", "id", "id"]),
     "system: order must list every component exactly once: repeated 'id'"),
])
def test_bad_system_settings(kwargs, message):
    """Bad step, stop, algorithm or order: ConfigurationError with the exact message."""
    with pytest.raises(ConfigurationError) as info:
        two(**kwargs).validate()
    assert str(info.value) == message


@pytest.mark.parametrize("source, target, message", [
    ("countr.y", "id.u", "connection countr.y -> id.u: unknown component 'countr' in source "
                         "'countr.y'; closest: counter"),
    ("counter.y", "idd.u", "connection counter.y -> idd.u: unknown component 'idd' in target "
                           "'idd.u'; closest: id"),
    ("counter.yy", "id.u", "connection counter.yy -> id.u: component 'counter' has no output 'yy'; "
                           "closest: y"),
    ("counter.y", "id.uu", "connection counter.y -> id.uu: component 'id' has no input 'uu'; "
                           "closest: u"),
    ("counter.y", "id.y", "connection counter.y -> id.y: id.y is an output; "
                          "a connection must end at an input"),
    ("id.u", "id.u", "connection id.u -> id.u: id.u is an input; a connection must start at an output"),
])
def test_bad_connection(source, target, message):
    """Unknown component/variable (closest names offered), into an output, out of an input."""
    system = two()
    connection = system.connect(source, target)
    with pytest.raises(WiringError) as info:
        system.validate()
    assert str(info.value) == message
    assert info.value.connection is connection


def test_two_connections_into_one_input():
    """Two connections into id.u: both sources are named."""
    system = System([Counter("a"), Counter("b"), Identity("id")], step=H, stop=10 * H)
    system.connect("a.y", "id.u")
    system.connect("b.y", "id.u", H)
    with pytest.raises(WiringError, match=re.escape("input id.u has two connections: from a.y and from b.y")):
        system.validate()


def test_unconnected_input_without_start():
    """Gain.u has no start value: leaving it unconnected is an error; Identity.u (start 0) is not."""
    System([Identity("id")], step=H, stop=H).validate()
    with pytest.raises(WiringError, match=re.escape("input g.u is not connected and has no start value")):
        System([Gain("g")], step=H, stop=H).validate()


def test_unknown_observer_signal():
    """An observer reading a misspelt signal: ConfigurationError offering the closest names."""
    system = two()
    system.connect("counter.y", "id.u", H)
    with pytest.raises(ConfigurationError, match=r"reads unknown signal 'id.yy'; closest: id.y"):
        Execution(system, observers=[Recorder(["id.yy"])])


def test_derived_signal_names_must_not_shadow_components():
    """A derived name that reads as "component.variable" (or repeats one) is refused; a dotted
    name beside no such component (``err.x``) is accepted and readable by observers."""
    from wavecosim.cosim.observers import DerivedSignal
    system = two()
    system.connect("counter.y", "id.u", H)
    bad = DerivedSignal.from_function(["id.z"], ["id.y"], lambda v: (v[0],))
    with pytest.raises(ConfigurationError, match=r"derived signal name 'id.z' must be new"):
        Execution(system, derived=[bad])
    ok = DerivedSignal.from_function(["err.x"], ["id.y"], lambda v: (2 * v[0],))
    result = Execution(system, derived=[ok], observers=[Recorder(["err.x", "id.y"])]).run()
    assert np.array_equal(result.column("err.x"), 2 * result.column("id.y"))


def test_connection_hashable_and_text():
    """Connection is frozen/hashable and prints as 'source -> target'."""
    c = Connection("a.y", "b.u", 0.1)
    assert {c: 1}[Connection("a.y", "b.u", 0.1)] == 1
    assert str(c) == "a.y -> b.u"


# -- run-time failures ----------------------------------------------------------

def failing_system(fail_at=5, n=10):
    system = System([Failing("fail", fail_at=fail_at), Identity("id")], step=H, stop=n * H)
    system.connect("fail.y", "id.u", H)
    return system


def test_failing_component_result():
    """do_step raising at step 5: status failed, message names component and t_5, rows 0-4 kept.

    Rows: fail.y = k and id.y = k - 1 (delay 1 step, initial -1.0) for k = 0..4;
    t_end = t_5 (5 completed steps); every component is terminated once.
    """
    system = failing_system()
    result = Execution(system).run()
    assert result.status == "failed" and not result.stable and not result.complete
    assert result.message == (
        "component 'fail' failed at t=0.0005 s: do_step raised RuntimeError: boom at step 5")
    assert result.steps == 5 and result.t_end == 5 * H
    assert result.data.tolist() == [[k * H, float(k), float(k - 1)] for k in range(5)]
    assert [c.terminated for c in system.components.values()] == [1, 1]


def test_failing_component_raise_on_error():
    """raise_on_error=True: ComponentError with attributes and the partial result attached."""
    system = failing_system(fail_at=2)
    with pytest.raises(ComponentError) as info:
        Execution(system).run(raise_on_error=True)
    error = info.value
    assert (error.component, error.time) == ("fail", 2 * H)
    assert error.message == "do_step raised RuntimeError: boom at step 2"
    assert error.result.steps == 2 and len(error.result) == 2
    assert [c.terminated for c in system.components.values()] == [1, 1]


def test_failure_at_setup():
    """A component whose setup raises: failed at t=start, no rows, still terminated."""
    class BadSetup(Identity):
        def setup(self, start_time, step):
            raise OSError("cannot open model file")

    system = System([Counter("counter"), BadSetup("bad")], step=0.5, stop=2.0, start=1.0)
    system.connect("counter.y", "bad.u", 0.5)
    result = Execution(system).run()
    assert result.message == "component 'bad' failed at t=1 s: setup raised OSError: cannot open model file"
    assert (result.steps, len(result), result.t_end) == (0, 0, 1.0)
    assert [c.terminated for c in system.components.values()] == [1, 1]


def test_keyboard_interrupt():
    """KeyboardInterrupt at step 3: components terminated, re-raised with rows 0-2 attached."""
    system = System([Interrupting("intr", at=3)], step=H, stop=10 * H)
    with pytest.raises(KeyboardInterrupt) as info:
        Execution(system).run()
    result = info.value.result
    assert result.status == "failed"
    assert result.message == "interrupted at t=0.0003 s"
    assert result.column("intr.y").tolist() == [0.0, 1.0, 2.0]
    assert system.components["intr"].terminated == 1


def test_divergence_stop():
    """DivergenceStop(limit 4.5 on counter.y): stops at sample 5 (y = 5), rows 0-5 kept."""
    system = two()
    system.connect("counter.y", "id.u", H)
    stop = DivergenceStop({"counter.y": 4.5}, check_finite=["id.y"])
    result = Execution(system, observers=[stop, Recorder(["counter.y"])]).run()
    assert result.status == "unstable" and not result.stable
    assert result.message == "counter.y = 5 exceeds the limit 4.5 at t = 0.0005 s"
    assert result.steps == 6 and result.t_end == 6 * H
    assert result.column("counter.y").tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert [c.terminated for c in system.components.values()] == [1, 1]


def test_divergence_stop_non_finite():
    """A non-finite value of a watched signal stops the run and says so."""
    class NanAt3(Counter):
        def do_step(self, t, h):
            super().do_step(t, h)
            if self._k == 4:
                self._y = [float("nan")]

    system = System([NanAt3("c")], step=H, stop=10 * H)
    result = Execution(system, observers=[DivergenceStop({}, check_finite=["c.y"])]).run()
    assert result.message == "c.y = nan is not finite at t = 0.0003 s"
    assert result.steps == 4
    assert np.isnan(result.column("c.y")[3]) and result.column("c.y")[:3].tolist() == [0.0, 1.0, 2.0]


def test_column_unknown_names_closest():
    """Result.column with a misspelt name: KeyError naming the closest columns."""
    system = two()
    system.connect("counter.y", "id.u", H)
    result = Execution(system).run()
    with pytest.raises(KeyError, match=r"no column 'id.yy' in the result; closest: id.y"):
        result.column("id.yy")


# -- writing files ----------------------------------------------------------------

def test_csv_json_atomic_round_trip(tmp_path):
    """CSV round-trips bit-exactly through numpy.loadtxt; JSON has the summary; no temp files."""
    class Third(Counter):
        def do_step(self, t, h):
            super().do_step(t, h)
            self._y = [self._y[0] / 3.0 + 1e-17]  # non-terminating binary fractions

    system = System([Third("c"), Identity("id")], step=H, stop=10 * H)
    system.connect("c.y", "id.u", 2 * H)
    result = Execution(system).run()
    csv_path = result.to_csv(tmp_path / "run.csv")
    json_path = result.to_json(tmp_path / "run.json", extra={"scenario": "unit"})
    assert sorted(os.listdir(tmp_path)) == ["run.csv", "run.json"]
    with open(csv_path) as f:
        assert f.readline() == "time,c.y,id.y\n"
    back = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    assert back.tobytes() == result.data.tobytes()
    content = json.loads(json_path.read_text())
    assert content["status"] == "complete" and content["stable"] is True and content["complete"] is True
    assert content["message"] == "" and content["steps"] == 10 and content["t_end"] == 10 * H
    assert content["latencies"] == {"c.y -> id.u": 2}
    assert content["columns"] == ["time", "c.y", "id.y"] and content["scenario"] == "unit"


def test_json_is_strict_non_finite_numbers_are_null(tmp_path):
    """A NaN or an infinity in the summary (a ratio with nothing to divide by) is written as
    null, nested or not, so a strict JSON reader (one that refuses NaN) reads the file; finite
    numbers keep their exact value."""
    result = Execution(System([Counter("c")], step=H, stop=3 * H)).run()
    path = result.to_json(tmp_path / "run.json", extra={
        "ratio": float("nan"), "nested": {"a": [1.5, float("inf"), np.float64(-np.inf)]},
        "exact": 0.1 + 0.2})

    def refuse(token):
        raise ValueError(f"non-standard JSON token {token}")

    content = json.loads(path.read_text(), parse_constant=refuse)
    assert content["ratio"] is None and content["nested"] == {"a": [1.5, None, None]}
    assert content["exact"] == 0.1 + 0.2


def test_atomic_write_failure_keeps_old_file(tmp_path):
    """A writer failing half-way leaves the previous file intact and no temporary file."""
    target = tmp_path / "run.csv"
    target.write_text("old\n")

    def write(f):
        f.write("half a fi")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, write)
    assert os.listdir(tmp_path) == ["run.csv"]
    assert target.read_text() == "old\n"


def test_json_unserialisable_meta(tmp_path):
    """Unserialisable system parameters: TypeError naming the value's type; nothing written."""
    system = two(parameters={"bad": object()})
    system.connect("counter.y", "id.u", H)
    result = Execution(system).run()
    with pytest.raises(TypeError, match="of type object is not JSON serialisable"):
        result.to_json(tmp_path / "run.json")
    assert os.listdir(tmp_path) == []


def test_warning_text_names_connection_and_numbers():
    """The hidden-latency warning names the connection, the delay (0) and the latency (1), and
    points to the line that made the Execution (not into the engine)."""
    system = two(algorithm="jacobi")
    system.connect("counter.y", "id.u")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Execution(system)
    assert [str(w.message).split(" (")[0] for w in caught] == [
        "connection counter.y -> id.u: delay 0 steps gives an effective latency of 1 steps under jacobi"]
    assert caught[0].category is UserWarning
    assert caught[0].filename == __file__

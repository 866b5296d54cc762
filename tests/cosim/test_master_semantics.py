"""Master semantics with mock components: exact delays, latencies, schemes, recording."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from wavecosim.cosim.execution import Execution
from wavecosim.cosim.observers import DerivedSignal, Recorder
from wavecosim.cosim.system import System
from tests.cosim.mocks import Accumulator, ContinuousCounter, Counter, Gain, Identity, Integrator

H = 1e-4

# mock components take the per-sample loop, as they say (tests/cosim/test_observer_protocol.py)
pytestmark = pytest.mark.filterwarnings("ignore::wavecosim.cosim.errors.PerSampleLoopNote")


def counter_identity(delay_steps: int, *, algorithm="gauss-seidel", order=None, n=100) -> System:
    """Counter -> Identity over `delay_steps` steps, n steps of H."""
    system = System([Counter("counter"), Identity("id")], step=H, stop=n * H,
                    order=order, algorithm=algorithm)
    system.connect("counter.y", "id.u", delay_steps * H)
    return system


def held(samples) -> np.ndarray:
    """A sampled signal's recorded column: its samples 0 .. n-1, then at the stop row (t_n,
    after the last step) its last sample again, held."""
    samples = np.asarray(samples, dtype=float)
    return np.append(samples, samples[-1])


def run_quietly(system: System, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        execution = Execution(system, **kwargs)
    return execution, execution.run()


@pytest.mark.parametrize("delay", [0, 1, 60])
def test_gauss_seidel_delay_is_exact(delay):
    """Gauss-Seidel, order [counter, id]: id.y at sample k is k - D (k - D >= 0), else -1.0;
    the stop row (t_n) holds both sampled outputs' last samples.

    -1.0 is the counter's initial output, which fills the delay line; the
    effective latency reported is D, and no warning is emitted.
    """
    n = 100
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no hidden-latency warning allowed
        execution = Execution(counter_identity(delay, n=n))
    (connection,) = execution.latencies()
    assert execution.latencies()[connection] == delay
    result = execution.run()
    k = np.arange(n)
    assert result.status == "complete" and result.steps == n
    assert result.columns == ("time", "counter.y", "id.y")
    np.testing.assert_array_equal(result.column("counter.y"), held(k))
    np.testing.assert_array_equal(result.column("id.y"), held(np.maximum(k - delay, -1)))
    assert result.latencies == {"counter.y -> id.u": delay}
    # Time is t_k = start + k*h, not an accumulated sum; the last row is t_n = stop.
    assert result.column("time").tolist() == [0.0 + i * H for i in range(n + 1)]
    assert result.t_end == n * H


@pytest.mark.parametrize("delay, latency", [(0, 1), (1, 1), (60, 60)])
def test_jacobi_latency(delay, latency):
    """Jacobi: D = 0 from a sampled producer has latency 1; D >= 1 is exact; data agrees."""
    n = 100
    system = counter_identity(delay, algorithm="jacobi", n=n)
    if delay != latency:
        with pytest.warns(UserWarning, match=r"counter\.y -> id\.u: delay 0 steps .* latency of 1 steps"):
            execution = Execution(system)
    else:
        execution = Execution(system)
    assert list(execution.latencies().values()) == [latency]
    result = execution.run()
    k = np.arange(n)
    np.testing.assert_array_equal(result.column("id.y"), held(np.maximum(k - latency, -1)))
    assert result.latencies == {"counter.y -> id.u": latency}


@pytest.mark.parametrize("delay, latency", [(0, 1), (1, 1), (60, 60)])
def test_gauss_seidel_reverse_order_latency(delay, latency):
    """Gauss-Seidel, order [id, counter]: D = 0 becomes latency 1 (warned); D >= 1 exact."""
    n = 100
    system = counter_identity(delay, order=["id", "counter"], n=n)
    if delay != latency:
        with pytest.warns(UserWarning, match=r"delay 0 steps gives an effective latency of 1 steps"):
            execution = Execution(system)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            execution = Execution(system)
    assert list(execution.latencies().values()) == [latency]
    result = execution.run()
    np.testing.assert_array_equal(result.column("id.y"),
                                  held(np.maximum(np.arange(n) - latency, -1.0)))


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "sequential", "parallel"])
@pytest.mark.parametrize("order", [["ccounter", "id"], ["id", "ccounter"]])
def test_continuous_producer_zero_delay(algorithm, order):
    """Continuous producer, D = 0: latency 0 under both schemes and both orders.

    ContinuousCounter's sample k (value at t_k) is k, so id.y at sample k is k,
    and the recorded ccounter.y at sample k is k too (its output before step k); at the stop
    row ccounter.y is n (its value at t_n, after the last step) and id.y holds n - 1.
    """
    n = 50
    system = System([ContinuousCounter("ccounter"), Identity("id")], step=H, stop=n * H,
                    order=order, algorithm=algorithm)
    system.connect("ccounter.y", "id.u")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        execution = Execution(system)
    assert list(execution.latencies().values()) == [0]
    result = execution.run()
    k = np.arange(n, dtype=float)
    np.testing.assert_array_equal(result.column("ccounter.y"), np.arange(n + 1.0))
    np.testing.assert_array_equal(result.column("id.y"), held(k))


@pytest.mark.parametrize("delay", [0, 3])
def test_continuous_producer_delay(delay):
    """Continuous producer, D in {0, 3}, Gauss-Seidel: id.y[k] = max(k - D, 0) (initial output
    0), held at the stop row."""
    n = 20
    system = System([ContinuousCounter("cc"), Identity("id")], step=H, stop=n * H)
    system.connect("cc.y", "id.u", delay * H)
    _, result = run_quietly(system)
    np.testing.assert_array_equal(result.column("id.y"), held(np.maximum(np.arange(n) - delay,
                                                                      0.0)))


@pytest.mark.parametrize("algorithm, expected", [
    ("gauss-seidel", [1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125]),  # x_{k+1} = 0.5 x_k
    ("jacobi", [1.0, 1.0, 0.5, 0.0, -0.25, -0.25]),  # x_{k+1} = x_k - 0.5 x_{k-1}, x_{-1} term = 0
])
def test_feedback_loop_schemes(algorithm, expected):
    """Integrator <-> gain loop: x_{k+1} = x_k + h*u_k, u = gain output, gain = -1/(2h).

    Gauss-Seidel [gain, int]: u_k = -0.5/h * x_k, so x_{k+1} = 0.5 x_k.
    Jacobi: u_k = gain output of sample k-1 = -0.5/h * x_{k-1} (initial output 0), so
    x_{k+1} = x_k - 0.5 x_{k-1}. The recorded int.x at sample k is x_k, k = 0 .. 5 (the
    integrator is continuous: at the stop row, its value at t_5 after the last step).
    """
    h = 0.5  # powers of two keep every value exact
    system = System([Gain("gain", gain=-0.5 / h), Integrator("int", x0=1.0)],
                    step=h, stop=5 * h, algorithm=algorithm)
    system.connect("int.x", "gain.u")
    system.connect("gain.y", "int.u")
    execution, result = run_quietly(system)
    lat = {str(c): v for c, v in execution.latencies().items()}
    assert lat == {"int.x -> gain.u": 0, "gain.y -> int.u": 0 if algorithm == "gauss-seidel" else 1}
    assert result.column("int.x").tolist() == expected


def test_determinism():
    """The same system run twice (fresh and reused execution) gives identical arrays."""
    def build():
        return counter_identity(7, n=200)
    _, a = run_quietly(build())
    execution, b = run_quietly(build())
    c = execution.run()
    assert a.data.tobytes() == b.data.tobytes() == c.data.tobytes()
    assert a.data.shape == (201, 3)


def test_recorder_every():
    """Recorder(every=7) over 100 steps: rows k = 0, 7, ..., 98 (ceil(100/7) = 15 rows) and
    the stop row k = 100 (off the grid, recorded all the same: 16 rows), which holds the
    sampled outputs' last samples; with every = 10 the stop row is on the grid, once."""
    n = 100
    recorder = Recorder({"count": "counter.y", "out": "id.y"}, every=7)
    _, result = run_quietly(counter_identity(2, n=n), observers=[recorder])
    assert recorder.capacity == math.ceil(n / 7) + 1 == 16
    assert result.columns == ("time", "count", "out")
    assert len(result) == 16
    k = np.arange(0, n, 7)
    np.testing.assert_array_equal(result.column("count"), [*k, n - 1])
    np.testing.assert_array_equal(result.column("out"), [*np.maximum(k - 2, -1), n - 3])
    np.testing.assert_array_equal(result.column("time"), [*(k * H), n * H])
    tens = Recorder({"count": "counter.y"}, every=10)
    _, result = run_quietly(counter_identity(2, n=n), observers=[tens])
    np.testing.assert_array_equal(result.column("time"), np.arange(0, n + 1, 10) * H)
    np.testing.assert_array_equal(result.column("count"), [*range(0, n, 10), n - 1])


def test_derived_signals_chain_and_reset():
    """A stateful derived sum of counter.y (written per sample), and a derived signal reading
    it (on blocks).

    acc_k = sum_{i<=k} i = k(k+1)/2, twice_k = 2*acc_k; reset() makes a second
    run start from zero again. At the stop row counter.y is held, so the sum (which reads only
    held values there) holds its last value instead of counting the last sample twice.
    """
    twice = DerivedSignal.from_function(["twice"], ["acc"], block=lambda c: (2.0 * c[:, 0],))
    n = 10
    execution, first = run_quietly(counter_identity(1, n=n), derived=[Accumulator(), twice],
                                   observers=[Recorder(["acc", "twice", "id.y"])])
    second = execution.run()
    k = np.arange(n, dtype=float)
    for result in (first, second):
        np.testing.assert_array_equal(result.column("acc"), held(k * (k + 1) / 2))
        np.testing.assert_array_equal(result.column("twice"), held(k * (k + 1)))


def test_a_derived_signal_of_a_continuous_output_is_computed_at_the_stop_row():
    """A running sum of a continuous component's output (ContinuousCounter: k at t_k) counts
    the stop row, a fresh value (n at t_n): acc_k = k(k+1)/2 for k = 0 .. n; a signal derived
    from it is computed there too."""
    n = 12
    system = System([ContinuousCounter("cc"), Identity("id")], step=H, stop=n * H)
    system.connect("cc.y", "id.u")
    twice = DerivedSignal.from_function(["twice"], ["acc"], block=lambda c: (2.0 * c[:, 0],))
    _, result = run_quietly(system, derived=[Accumulator("cc.y"), twice],
                            observers=[Recorder(["acc", "twice"])])
    k = np.arange(n + 1, dtype=float)
    np.testing.assert_array_equal(result.column("acc"), k * (k + 1) / 2)
    np.testing.assert_array_equal(result.column("twice"), k * (k + 1))


def test_one_batched_call_per_step():
    """Each component gets exactly one set_inputs, do_step and get_outputs per step, plus, at
    initialization, one set_inputs (the initial inputs) and two get_outputs (after setup, and
    after initialization)."""
    n = 25
    system = counter_identity(3, n=n)
    identity = system.components["id"]
    run_quietly(system)
    assert identity.calls == {"set_inputs": n + 1, "do_step": n, "get_outputs": n + 2}

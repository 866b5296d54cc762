"""The whole co-simulation state saved and restored: the master's delay lines on mock components,
whole scenarios on both backends (bit for bit), the state vector and its layout, and the
run command's checkpoints."""

from __future__ import annotations

import json
import os
import pickle
import re
import select
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from wavecosim.cosim.app.cli.checkpoints import CHUNK_STEPS
from wavecosim.cosim.app.system.scenarios import build
from wavecosim.cosim.errors import StateError
from wavecosim.cosim.execution import Execution
from wavecosim.cosim.observers import DerivedSignal, Recorder
from wavecosim.cosim.system import System
from tests.cosim.mocks import Accumulator, Counter, Failing, Gain, Identity

H = 1e-4
BACKENDS = ["inprocess", "fmu"]
#: the backends agree to this (SPEC: every scenario of the two to 1e-12)
BACKEND_TOL = 1e-12


def quiet_execution(system, **kwargs) -> Execution:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return Execution(system, **kwargs)


def counter_identity(order, algorithm, n=20) -> System:
    """Counter -> Identity over 3 steps of delay."""
    system = System([Counter("counter"), Identity("id")], step=H, stop=n * H, order=order,
                    algorithm=algorithm)
    system.connect("counter.y", "id.u", 3 * H)
    return system


# -- the master's state, on mock components -----------------------------------------------------

@pytest.mark.parametrize("order, algorithm, size", [
    (["counter", "id"], "gauss-seidel", 4), (["counter", "id"], "jacobi", 3),
    (["id", "counter"], "gauss-seidel", 3), (["id", "counter"], "jacobi", 3)])
def test_delay_line_contents_are_the_last_pushes_oldest_first(order, algorithm, size):
    """After 5 steps the counter (y = k after step k) has pushed 0..4: the line holds (1 where
    the consumer reads after the producer's push,) 2, 3, 4, oldest first. The entry 2.0 is
    what id reads at step 5 (id.y = 5 - 3): entry 0 when id reads before the push, 1 after.
    Set to 99 through the state vector, id.y at sample 5 is 99, and sample 6 is 3 again (the
    line's other entries untouched)."""
    execution = quiet_execution(counter_identity(order, algorithm))
    execution.prepare()
    assert execution.advance(5) is None and execution.step_index == 5
    algorithm_ = execution.algorithm
    line = ("counter.y -> id.u", "delay line", size)
    assert algorithm_.state_layout()[-1] == line
    vector = algorithm_.state_vector()
    assert vector[-size:] == [1.0, 2.0, 3.0, 4.0][-size:]
    vector[len(vector) - 3] = 99.0
    algorithm_.set_state_vector(vector)
    assert execution.advance(100) == "complete"
    y = execution.finish().column("id.y")
    assert y[4:8].tolist() == [1.0, 99.0, 3.0, 4.0]


def test_saved_delay_line_replays_exactly_after_the_run_went_on():
    """Save at step 7, run to the end, restore into a new preparation: the rows after the
    restore are those of the uninterrupted run, and the saved line holds the 4 last pushes."""
    system = counter_identity(["counter", "id"], "gauss-seidel")
    reference = quiet_execution(system).run()
    execution = quiet_execution(system)
    execution.prepare()
    execution.advance(7)
    assert execution.algorithm.state_vector()[-4:] == [3.0, 4.0, 5.0, 6.0]
    state = pickle.loads(pickle.dumps(execution.save()))
    assert state.step == 7
    first = (execution.advance(100), execution.finish())
    execution.prepare()
    execution.restore(state)
    assert execution.step_index == 7
    second = (execution.advance(100), execution.finish())
    for status, result in (first, second):
        assert status == "complete"
        assert np.array_equal(result.data, reference.data)
        assert result.steps == 20 and result.t_end == reference.t_end


def test_state_of_another_system_or_at_the_wrong_time_is_refused_by_name():
    """restore names what differs; save refuses before prepare and after a failure inside a
    step; a component without get_state is named."""
    execution = quiet_execution(counter_identity(["counter", "id"], "gauss-seidel"))
    with pytest.raises(StateError, match="not prepared"):
        execution.save()
    execution.prepare()
    state = execution.save()
    execution.finish()
    other = quiet_execution(counter_identity(["counter", "id"], "gauss-seidel", n=30))
    other.prepare()
    with pytest.raises(StateError, match=r"saved from a system with n_steps 20; this one has 30"):
        other.restore(state)
    other.finish()

    failing = System([Failing("fail", fail_at=3)], step=H, stop=10 * H)
    execution = quiet_execution(failing)
    execution.prepare()
    assert execution.advance(10) == "failed"
    assert not execution.at_step_boundary
    with pytest.raises(StateError, match=r"the run failed inside step 3 \(component 'fail'"):
        execution.save()
    execution.finish()

    gain = System([Counter("counter"), Gain("gain")], step=H, stop=3 * H)
    gain.connect("counter.y", "gain.u")
    execution = quiet_execution(gain)
    execution.prepare()
    with pytest.raises(StateError, match=r"component 'gain' \(Gain\) cannot save its state"):
        execution.save()
    execution.finish()


def test_a_derived_signal_that_keeps_state_but_cannot_save_it_is_named():
    """A derived signal with its own reset keeps state: without get_state, save refuses,
    naming it; with get_state and set_state (from_function), its accumulator is restored."""
    system = counter_identity(["counter", "id"], "gauss-seidel")
    execution = quiet_execution(system, derived=[Accumulator()])
    execution.prepare()
    with pytest.raises(StateError, match=r"<Accumulator acc <- counter.y> keeps state"):
        execution.save()
    execution.finish()

    total = [0.0]

    def add(values):
        total[0] += values[0]
        return (total[0],)

    acc = DerivedSignal.from_function(["acc"], ["counter.y"], add, lambda: total.__setitem__(0, 0.0),
                                      get_state=lambda: total[0],
                                      set_state=lambda x: total.__setitem__(0, x))
    execution = quiet_execution(system, derived=[acc], observers=[Recorder(["acc"])])
    reference = execution.run()
    execution.prepare()
    execution.advance(9)
    state = execution.save()
    execution.advance(100)
    execution.finish()
    execution.prepare()
    execution.restore(state)
    execution.advance(100)
    k = np.arange(20.0)
    sums = np.append(k * (k + 1) / 2, 190.0)     # held at the stop row: counter.y is sampled
    assert np.array_equal(execution.finish().column("acc"), sums)
    assert np.array_equal(reference.column("acc"), sums)


# -- whole scenarios, both backends ---------------------------------------------------------------

def parts(name, overrides, backend, fmu_dir):
    """A prepared execution of a scenario, and its Built."""
    built = build(name, overrides, backend, fmu_dir)
    execution = built.execution()
    execution.prepare()
    return built, execution


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name, overrides, k, status", [
    ("fig13", {"stop": 0.3}, 1234, "complete"),     # the wave loop, its channel energy
    ("fig8", {}, 1500, "unstable"),                 # law (3) on C#1 with delays: diverges
    # a jittered, bursty-lossy network with the passivity controller: packets in flight, the
    # generators' states, the energies
    ("fig13", {"stop": 0.3, "jitter": 3e-3, "p_gb": 0.02, "p_bg": 0.3, "passivity": "on",
               "seed": 4}, 1234, "complete"),
])
def test_save_run_restore_run_again_is_bit_for_bit(backend, fmu_dir, name, overrides, k, status):
    """Save at step k, run to the end, restore (through pickle, as a checkpoint does), run to
    the end again: both results equal the uninterrupted run's exactly (every recorded value,
    status, message, steps), and so does the channel energy's minimum."""
    built = build(name, overrides, backend, fmu_dir)
    reference = built.execution().run()
    e_min = built.energy.minimum if built.energy else None
    assert reference.status == status and reference.steps > k
    built, execution = parts(name, overrides, backend, fmu_dir)
    assert execution.advance(k) is None
    state = pickle.loads(pickle.dumps(execution.save()))
    results = []
    for again in (False, True):
        if again:
            execution.prepare()
            execution.restore(state)
        assert execution.advance(10**9) == status
        results.append(execution.finish())
        if built.energy:
            assert built.energy.minimum == e_min
    for result in results:
        assert np.array_equal(result.data, reference.data)
        assert (result.status, result.message, result.steps) == (
            reference.status, reference.message, reference.steps)


def index_of(layout, owner, name, entry=0):
    """Position in the state vector of entry `entry` of segment (owner, name)."""
    at = 0
    for o, n, length in layout:
        if (o, n) == (owner, name):
            return at + entry
        at += length
    raise KeyError((owner, name))


@pytest.mark.parametrize("backend", BACKENDS)
def test_state_vector_round_trip_and_perturbations(backend, fmu_dir):
    """fig13 at step 800: setting the state vector to itself changes nothing (the run goes on
    bit for bit); perturbing the plant's own q[2] moves only the plant's next output, while
    perturbing the held output plant.q[2] (what C#1 reads at the next step) moves C#1's
    torque tau[2] of that very step."""
    overrides, k = {"stop": 0.1}, 800
    reference = build("fig13", overrides, backend, fmu_dir).execution().run()
    q2, tau2 = reference.columns.index("q[2]"), reference.columns.index("tau[2]")

    def perturbed(where):
        _, execution = parts("fig13", overrides, backend, fmu_dir)
        execution.advance(k)
        algorithm = execution.algorithm
        vector = algorithm.state_vector()
        layout = algorithm.state_layout()
        assert len(vector) == sum(length for *_, length in layout)
        algorithm.set_state_vector(vector)
        assert algorithm.state_vector() == vector
        if where is not None:
            vector[index_of(layout, *where)] += 1e-6
            algorithm.set_state_vector(vector)
        execution.advance(10**9)
        return execution.finish().data

    assert np.array_equal(perturbed(None), reference.data)
    # the plant's state is (q, qd, held torque) then its inputs: q[2] is entry 1
    own = perturbed(("plant", "state", 1))
    assert own[k, tau2] == reference.data[k, tau2]
    assert abs(own[k + 1, q2] - reference.data[k + 1, q2]) > 1e-7
    held = perturbed(("plant", "q[2]"))
    assert held[k, tau2] != reference.data[k, tau2]


def test_in_process_and_fmu_state_vectors_agree_entry_for_entry(fmu_dir):
    """fig13 at step 500: the same layout (segments, lengths), and every entry equal within
    1e-12 (the FMU's serialized state carries, as floats, the block's state and the inputs,
    as the in-process component does)."""
    vectors = {}
    for backend in BACKENDS:
        _, execution = parts("fig13", {"stop": 0.1}, backend, fmu_dir)
        execution.advance(500)
        vectors[backend] = (execution.algorithm.state_layout(), execution.algorithm.state_vector())
        execution.finish()
    (layout_a, a), (layout_b, b) = vectors["inprocess"], vectors["fmu"]
    assert layout_a == layout_b
    assert [(o, n) for o, n, _ in layout_a[:3]] == [("c1", "state"), ("c2", "state"),
                                                     ("plant", "state")]
    assert layout_a[-2:] == [("c1.u_v[1] -> c2.u_2[1]", "delay line", 61),
                             ("c2.v_2[1] -> c1.v_v[1]", "delay line", 60)]
    assert len(a) == len(b) == sum(length for *_, length in layout_a)
    assert np.max(np.abs(np.array(a) - np.array(b))) <= BACKEND_TOL


# -- checkpoints through the command line -------------------------------------------------------

def command(*args):
    return [sys.executable, "-m", "wavecosim", *map(str, args)]


#: The checkpoint after which `stop_midway` holds the run: the third one of
#: ``--checkpoint-every 0``, which writes one at step 0 and one every CHUNK_STEPS steps.
PAUSE_STEP = 2 * CHUNK_STEPS

#: ``python -c PAUSING_RUN FD STEP ARGS...`` is ``wavecosim ARGS`` holding still once, right
#: after its checkpoint at step STEP is written: it says "paused at step STEP" on file
#: descriptor FD and waits for its standard input to be closed (or for a signal to end it).
#: Nothing else changes: the run, its checkpoints and its results are the command's own.
PAUSING_RUN = """
import os, sys
from wavecosim.cosim.app.cli import checkpoints
from wavecosim.cosim.app.cli.cli import main

fd, step = int(sys.argv[1]), int(sys.argv[2])
write = checkpoints.Checkpoints._write

def write_then_pause(self):
    write(self)
    if self.execution.step_index == step and not getattr(self, "paused", False):
        self.paused = True
        os.write(fd, f"paused at step {step}\\n".encode())
        sys.stdin.buffer.read()

checkpoints.Checkpoints._write = write_then_pause
sys.exit(main(sys.argv[3:]))
"""


def _line_from(fd: int, seconds: float) -> str:
    """What `fd` gives up to its first newline: less if it is closed first, or if
    nothing more comes within `seconds` (a guard against a hang only)."""
    data, deadline = b"", time.monotonic() + seconds
    while not data.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            break
        chunk = os.read(fd, 4096)
        if not chunk:
            break
        data += chunk
    return data.decode()


def stop_midway(args, how):
    """Run ``wavecosim ARGS`` (with ``--checkpoint-every 0``), held still right after its
    checkpoint at step PAUSE_STEP is written (`PAUSING_RUN`), send `how` while it is held,
    then let it go on: it cannot have ended before the signal, a SIGKILL leaves that
    checkpoint as the last one, and a SIGINT is taken before the next step, at PAUSE_STEP.
    Returns (exit code, stderr)."""
    said, done = os.pipe()
    try:
        proc = subprocess.Popen(
            [sys.executable, "-c", PAUSING_RUN, str(done), str(PAUSE_STEP), *map(str, args)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            pass_fds=(done,))
    finally:
        os.close(done)
    try:
        line = _line_from(said, 300)
        if line != f"paused at step {PAUSE_STEP}\n":
            proc.kill()
            pytest.fail(f"the run did not pause at step {PAUSE_STEP} (it said {line!r}): "
                        f"{proc.communicate(timeout=300)}")
        proc.send_signal(how)
        _, err = proc.communicate(timeout=300)   # closes its stdin: the run goes on
    finally:
        os.close(said)
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, err


def json_without_wall_time(path):
    content = json.loads(path.read_text())
    del content["wall_time"]
    return content


@pytest.mark.parametrize("backend, how, code", [("inprocess", signal.SIGKILL, -9),
                                                ("fmu", signal.SIGINT, 130)])
def test_checkpoint_and_resume_equal_the_uninterrupted_run(tmp_path, fmu_dir, backend, how,
                                                           code):
    """`run fig13 --checkpoint-every 0` (10000 steps) stopped right after its checkpoint at
    step 1000 (killed: that checkpoint is the last; Ctrl-C: the run stops before its next
    step and writes one there, at step 1000, saying so), then `run fig13 --resume`: resumed
    at step 1000 exactly, CSV identical byte for byte to the uninterrupted run's, JSON
    identical but for the wall time, the checkpoint removed once the results are written."""
    common = ["fig13", "--set", "stop=1", "--backend", backend, "--fmus", fmu_dir, "--quiet"]
    done = subprocess.run(command("run", *common, "--out", tmp_path / "whole"),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "parts"
    checkpoint = out / "fig13.checkpoint"
    returncode, err = stop_midway(["run", *common, "--out", out, "--checkpoint-every", 0], how)
    assert returncode == code, err
    if how == signal.SIGINT:
        assert err.splitlines()[0] == (f"wavecosim: checkpoint at step {PAUSE_STEP} written to "
                                       f"{checkpoint}: continue with --resume"), err
    resumed = subprocess.run(command("run", *common[:-1], "--out", out, "--resume"),
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    step = re.search(r"resumed from .*fig13.checkpoint at t = \S+ s \(step (\d+) of 10000\)",
                     resumed.stderr)
    assert step and int(step.group(1)) == PAUSE_STEP, resumed.stderr
    assert not checkpoint.exists()
    whole = tmp_path / "whole"
    assert (out / "fig13.csv").read_bytes() == (whole / "fig13.csv").read_bytes()
    assert json_without_wall_time(out / "fig13.json") == json_without_wall_time(whole / "fig13.json")
    assert json_without_wall_time(out / "fig13.json")["steps"] == 10000


def test_a_checkpoint_of_another_run_is_refused_in_one_line(tmp_path, fmu_dir):
    """A checkpoint of fig13 (in-process, defaults) resumed with another parameter, backend or
    scenario: exit 2, one line naming what differs; the checkpoint stays."""
    common = ["--set", "stop=1", "--out", tmp_path, "--fmus", fmu_dir]
    checkpoint = tmp_path / "fig13.checkpoint"
    returncode, _ = stop_midway(["run", "fig13", *common, "--backend", "inprocess",
                                 "--checkpoint-every", 0], signal.SIGKILL)
    assert returncode == -9
    (tmp_path / "fig8.checkpoint").write_bytes(checkpoint.read_bytes())
    for args, message in [
        (["fig13", "--backend", "inprocess", "--set", "b=20"],
         "is of another run: parameter b = 10.0 in the checkpoint, 20.0 in this run"),
        (["fig13", "--backend", "fmu"],
         "is of another run: backend 'inprocess' in the checkpoint, 'fmu' in this run"),
        (["fig8", "--backend", "inprocess"],
         "is of another run: scenario 'fig13' in the checkpoint, 'fig8' in this run"),
    ]:
        out = subprocess.run(command("run", *args, *common, "--resume"), capture_output=True,
                             text=True, timeout=300)
        assert out.returncode == 2, out.stderr
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], out.stderr
        assert checkpoint.exists()
    out = subprocess.run(command("run", "fig7", *common, "--resume"), capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 2
    assert f"no checkpoint {tmp_path / 'fig7.checkpoint'} to resume from" in out.stderr

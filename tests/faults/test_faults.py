"""Fault injection: FMUs that fail, discard, turn NaN, or are interrupted, and what the master keeps.

The faulty FMU (faulty_fmu.c, built by conftest.py) computes y = u + n after its n-th step, with
u = 0.5 unconnected (its start value), and fails on demand. Under FMI's own "continuous" timing
the row at t_k holds the output after k steps: y(t_k) = 0.5 + k.

Every test counts the FMUs' extraction folders (``wavecosim_fmu_*``) in a temporary folder of
its own (`private_tmp`, or TMPDIR for the CLI), so other processes using the system's
temporary folder at the same time cannot change the counts.
"""

import ctypes
import json
import os
import platform
import re
import signal
import subprocess
import sys
import termios
import threading
import time
import tty
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from wavecosim.cosim.execution import Execution
from wavecosim.cosim.fmu import FmuComponent
from wavecosim.cosim.observers import DivergenceStop, Observer
from wavecosim.cosim.app.system.scenarios import run_scenario
from wavecosim.cosim.system import System

from tests.fmi2_functions import FMI2_FUNCTIONS

ROOT = Path(__file__).resolve().parents[2]
H = 0.01          # communication step of the faulty-FMU systems, s
STOP = 0.1        # ten steps
U = 0.5           # start value of the faulty FMU's input u


def folders(tmp: Path) -> list[str]:
    """Names of the FMU extraction folders in `tmp`, sorted."""
    return sorted(p.name for p in Path(tmp).glob("wavecosim_fmu_*"))


def mapped(fragment: str) -> int:
    """How many memory mappings of this process are of files extracted from an FMU by the master
    and have `fragment` in their path."""
    with open("/proc/self/maps") as f:
        return sum(1 for line in f if "/wavecosim_fmu_" in line and fragment in line)


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


class FolderProbe(Observer):
    """Records the extraction folders present at sample 0 (proves the count is not always 0)."""

    signals = ()

    def __init__(self, tmp: Path):
        self.tmp, self.seen = tmp, None

    def observe(self, k, t, values):
        if k == 0:
            self.seen = folders(self.tmp)
        return None


def faulty_run(fmu, tmp=None, observers=(), timing="continuous", **parameters):
    """Run the faulty FMU alone (component 'f', u unconnected) for ten steps of 10 ms."""
    component = FmuComponent("f", fmu, parameters=parameters, timing=timing)
    probe = FolderProbe(tmp) if tmp is not None else None
    extra = [probe] if probe is not None else []
    result = Execution(System([component], [], step=H, stop=STOP),
                       observers=[*observers, *extra]).run()
    return result, component, probe


def rows(n, first_y=U):
    """The expected (time, f.y) rows 0 .. n-1: t_k = k*h, y = first_y + k (a completed run of
    N steps has N + 1: the last at the stop time, after the last step)."""
    return np.array([[k * H, first_y + k] for k in range(n)])


# -- the faulty FMU itself ------------------------------------------------------------------------

def test_faulty_fmu_is_a_valid_fmi2_cosimulation_fmu(faulty_fmu, tmp_path):
    """fmpy's validator finds no problem, and the binary exports all 34 FMI 2.0 co-simulation
    functions fmpy loads."""
    assert validate_fmu(str(faulty_fmu)) == []
    with zipfile.ZipFile(faulty_fmu) as zf:
        assert sorted(zf.namelist()) == ["binaries/linux64/faulty.so", "modelDescription.xml"]
        zf.extract("binaries/linux64/faulty.so", tmp_path)
    dll = ctypes.CDLL(str(tmp_path / "binaries/linux64/faulty.so"))
    missing = [name for name in FMI2_FUNCTIONS if not hasattr(dll, name)]
    assert len(FMI2_FUNCTIONS) == 34 and missing == []


def test_faulty_fmu_without_faults_computes_u_plus_steps(faulty_fmu, private_tmp):
    """Fault-free: ten steps complete, y(t_k) = 0.5 + k exactly, k = 0 .. 10 (the row at the
    stop time included); one extraction folder during the run, none after."""
    result, _, probe = faulty_run(faulty_fmu, private_tmp)
    assert (result.status, result.message, result.steps, result.t_end) == ("complete", "", 10, 0.1)
    assert result.columns == ("time", "f.y")
    assert np.array_equal(result.data, rows(11))
    assert len(probe.seen) == 1 and folders(private_tmp) == []


# -- a failing step -------------------------------------------------------------------------------

@pytest.mark.parametrize("mode, status", [(0, "3 (error)"), (1, "2 (discard)")])
def test_failing_step_ends_the_run_keeps_rows_and_frees_the_instance(
        faulty_fmu, private_tmp, mode, status):
    """fmi2DoStep returns fmi2Error (mode 0) or fmi2Discard (mode 1) at step 5: the run ends
    "failed" at t = 5*h = 0.05 s with a message naming the component, the call, its status and
    the FMU's logged line; rows 0..4 are kept; the extraction folder (1 during the run) is removed
    and the library unmapped; the same component then runs again to completion."""
    before = folders(private_tmp)
    result, component, probe = faulty_run(faulty_fmu, private_tmp, fail_at=5, mode=mode)
    label = status.split()[1].strip("()")
    assert result.status == "failed"
    assert result.message == (
        "component 'f' failed at t=0.05 s: do_step raised FmuError: fmi2DoStep(t=0.05, h=0.01) "
        f"failed with status {status}\n FMU log:\n"
        f"  [{label}] logError: step 5 (t = 0.05): injected fault (fail_at = 5)")
    assert (result.steps, result.t_end, len(result)) == (5, 0.05, 5)
    assert np.array_equal(result.data, rows(5))
    assert len(probe.seen) == 1 and before == [] and folders(private_tmp) == []
    assert mapped("faulty.so") == 0
    assert component._fmu is None

    # the same component, fault removed: a fresh instance runs all ten steps
    component._parameters = component._check_parameters({"mode": mode})
    again = Execution(System([component], [], step=H, stop=STOP)).run()
    assert (again.status, again.steps) == ("complete", 10)
    assert np.array_equal(again.data, rows(11))
    assert folders(private_tmp) == []


def test_failing_terminate_fails_a_finished_run_and_still_frees(faulty_fmu, private_tmp):
    """fmi2Terminate returns fmi2Error after all ten steps (mode 2): the run is "failed" at
    t = 0.1 s with the FMU's message, all eleven rows kept (the steps completed, so the row at
    the stop time too), folder removed."""
    result, _, probe = faulty_run(faulty_fmu, private_tmp, mode=2)
    assert result.status == "failed"
    assert result.message == (
        "component 'f' failed at t=0.1 s: terminate raised FmuError: fmi2Terminate failed with "
        "status 3 (error).\n FMU log:\n"
        "  [error] logError: injected fault in fmi2Terminate after 10 steps (mode = 2)")
    assert (result.steps, len(result)) == (10, 11)
    assert np.array_equal(result.data, rows(11))
    assert len(probe.seen) == 1 and folders(private_tmp) == [] and mapped("faulty.so") == 0


def test_failing_initialization_fails_at_t0_with_no_rows_and_frees(faulty_fmu, private_tmp):
    """fmi2ExitInitializationMode returns fmi2Error (mode 3): "failed" at t = 0 with no rows,
    nothing left behind."""
    result, _, probe = faulty_run(faulty_fmu, private_tmp, mode=3)
    assert result.status == "failed"
    assert result.message == (
        "component 'f' failed at t=0 s: exit_initialization raised FmuError: faulty.fmu: "
        "fmi2ExitInitializationMode failed with status 3 "
        "(error).\n FMU log:\n"
        "  [error] logError: injected fault in fmi2ExitInitializationMode (mode = 3)")
    assert (result.steps, result.t_end, len(result)) == (0, 0.0, 0)
    assert probe.seen is None and folders(private_tmp) == [] and mapped("faulty.so") == 0


# -- a Python exception inside one of the project's FMUs ------------------------------------------

def test_exception_in_a_python_step_fails_the_run_with_its_traceback(fmu_dir, private_tmp):
    """fig13 through the project's FMUs with qbar_max_iter = 1: C#1's q2bar iteration raises in
    its first step; the FMU returns fmi2Error and logs the traceback. The run is "failed" at
    t = 0 naming c1, the call, the reason and the traceback; no rows; all three extraction
    folders removed. The next run in the process (default parameters, 100 steps) completes and
    equals the in-process run bit for bit."""
    result = run_scenario("fig13", {"qbar_max_iter": 1, "stop": 0.01}, backend="fmu",
                          fmu_dir=fmu_dir)
    assert result.status == "failed"
    assert result.message.startswith(
        "component 'c1' failed at t=0 s: do_step raised FmuError: fmi2DoStep(t=0, h=0.0001) "
        "failed with status 3 (error)\n FMU log:\n"
        "  [error] logStatusError: c1: step at t = 0 s, h = 0.0001 s failed: q2bar iteration did "
        "not converge in 1 iterations (last update 0.00366 rad > tol 1e-12 rad)")
    assert "\nTraceback (most recent call last):\n" in result.message
    assert re.search(r'File ".*controllers/qbar\.py", line \d+, in solve_with_gravity',
                     result.message)
    assert ("controllers.qbar.QbarConvergenceError: q2bar iteration did not converge in 1 "
            "iterations") in result.message
    assert (result.steps, result.t_end, len(result), len(result.columns)) == (0, 0.0, 0, 26)
    assert folders(private_tmp) == []

    again = run_scenario("fig13", {"stop": 0.01}, backend="fmu", fmu_dir=fmu_dir)
    reference = run_scenario("fig13", {"stop": 0.01}, backend="inprocess")
    assert (again.status, again.steps, len(again)) == ("complete", 100, 101)
    assert again.columns == reference.columns
    assert np.array_equal(again.data, reference.data)
    assert folders(private_tmp) == []


# -- an output that turns NaN ---------------------------------------------------------------------

@pytest.mark.parametrize("timing, t_nan, n_rows", [("continuous", 0.08, 9), ("sampled", 0.07, 8)])
def test_nan_output_stops_the_run_as_unstable(faulty_fmu, private_tmp, timing, t_nan, n_rows):
    """y = NaN from step index 7 on, watched by DivergenceStop: the run stops "unstable" at the
    first NaN sample (t_8 = 0.08 s under continuous timing, where step 7's output is the value at
    t_8; t_7 = 0.07 s under sampled timing), the rows up to and including that sample are kept
    (finite ones exact, the last NaN), and the instance is freed."""
    stop = DivergenceStop({}, check_finite=["f.y"])
    result, _, probe = faulty_run(faulty_fmu, private_tmp, observers=[stop], timing=timing,
                                  nan_at=7)
    assert result.status == "unstable"
    assert result.message == f"f.y = nan is not finite at t = {t_nan:g} s"
    assert (result.steps, len(result)) == (n_rows, n_rows)
    assert result.t_end == pytest.approx(n_rows * H, abs=0, rel=1e-15)
    first_y = U if timing == "continuous" else U + 1
    assert np.array_equal(result.data[:-1], rows(n_rows - 1, first_y))
    assert result.data[-1, 0] == (n_rows - 1) * H and np.isnan(result.data[-1, 1])
    assert len(probe.seen) == 1 and folders(private_tmp) == [] and mapped("faulty.so") == 0


# -- Ctrl-C ---------------------------------------------------------------------------------------

#: The interrupted run: 1e8 steps of 0.1 ms (finishing them before the progress bar is first
#: drawn, 1 s in, would take 10 ns a step; a step is several calls into three FMUs), recorded
#: every 1000 steps (1e5 rows allocated: 22 MB).
SIGINT_STOP, SIGINT_EVERY, SIGINT_STEPS, SIGINT_H = 1e4, 1000, 10**8, 1e-4

#: write(2)'s number, the first field of /proc/PID/syscall while a thread is in it.
WRITE_SYSCALL = {"x86_64": 1, "aarch64": 64}


def writing_to(pid: int, fd: int) -> bool:
    """Whether the main thread of process `pid` is inside write(2) to its file descriptor `fd`
    (/proc/PID/syscall: the call's number and arguments while it is in one, "running" else)."""
    number = WRITE_SYSCALL.get(platform.machine())
    if number is None:
        pytest.fail(f"write(2)'s system call number is not known here ({platform.machine()})")
    try:
        fields = Path(f"/proc/{pid}/syscall").read_text().split()
    except PermissionError:
        pytest.fail(f"/proc/{pid}/syscall cannot be read (ptrace restricted?): the test needs "
                    f"it to see the run blocked in its write")
    except (FileNotFoundError, ProcessLookupError):
        return False
    return len(fields) > 1 and fields[0] == str(number) and int(fields[1], 16) == fd


@pytest.fixture(scope="module")
def interrupted_cli(fmu_dir, tmp_path_factory):
    """`wavecosim run fig13 --set stop=1e4 --set record_every=1000` (`SIGINT_STEPS` steps: it
    cannot end by itself here) whose stderr is a terminal (a pseudo-terminal) with its output
    suspended from the start, as Ctrl-S suspends a terminal's: the run steps until its progress
    bar is first drawn (1 s in) and then stays blocked in that write, mid-run. Once it is seen
    blocked there (/proc/PID/syscall), SIGINT is sent and the output resumed: the bar is the
    last thing the run drew before the signal, and what follows it on stderr is what the
    interrupt made. TMPDIR is a fresh folder, so its extraction folders are exactly the ones
    this process made."""
    base = tmp_path_factory.mktemp("sigint")
    tmp, out = base / "tmp", base / "out"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    master, slave = os.openpty()
    tty.setraw(slave)                          # bytes as written: no "\n" -> "\r\n"
    termios.tcflow(slave, termios.TCOOFF)      # every write to it blocks until TCOON
    received: list[bytes] = []

    def read_terminal():                       # until the last writer has closed it (EIO)
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:
                return
            if not chunk:
                return
            received.append(chunk)

    proc = reader = None
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "wavecosim", "run", "fig13", "--set", f"stop={SIGINT_STOP:g}",
             "--set", f"record_every={SIGINT_EVERY}", "--out", str(out), "--fmus",
             str(fmu_dir)], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave,
            text=True, env=env, cwd=ROOT)
        reader = threading.Thread(target=read_terminal, daemon=True)
        reader.start()
        deadline = time.monotonic() + 600      # a guard against a hang only
        while True:
            if proc.poll() is not None:
                pytest.fail(f"the run ended by itself (exit {proc.returncode}): "
                            f"{proc.communicate()[0]}")
            if writing_to(proc.pid, 2):
                break
            assert time.monotonic() < deadline, "no progress bar written within 600 s"
            time.sleep(0.01)
        during = folders(tmp)
        proc.send_signal(signal.SIGINT)
        termios.tcflow(slave, termios.TCOON)
        stdout, _ = proc.communicate(timeout=600)
        os.close(slave)                        # the run's copy is closed too: EIO once read
        slave = None
        reader.join(timeout=600)
        assert not reader.is_alive(), "the terminal was not closed"
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.communicate()
        if slave is not None:
            os.close(slave)
        if reader is not None:
            reader.join(timeout=60)
        os.close(master)
    return dict(code=proc.returncode, stdout=stdout, stderr=b"".join(received).decode(),
                out=out, tmp=tmp, during=during)


def test_sigint_exits_130_with_one_line_and_leaves_no_folders(interrupted_cli):
    """SIGINT mid-run: exit code 130, nothing on stdout; on stderr (a terminal) the progress
    bar drawn once, the one the run was writing when the signal came, then exactly one line
    saying when it stopped and what it wrote; and none of the 3 extraction folders of that
    process left behind. Promptly: it stopped at the first step boundary after the signal,
    without another step or redraw: the steps it reports are those of the bar (its t = k*h
    equal to the bar's to the 1 ms the bar shows)."""
    r = interrupted_cli
    assert r["code"] == 130, r["stderr"]
    assert r["stdout"] == ""
    lines = r["stderr"].split("\n")
    assert len(lines) == 3 and lines[2] == "", r["stderr"]
    bar = re.fullmatch(rf"\rfig13 \[[#.]{{24}}\] t = (\d+\.\d{{3}})/{SIGINT_STOP:.3f} s  "
                       r"[\d,]+ steps/s  [\d.]+ s left ", lines[0])
    assert bar, r["stderr"]
    csv, js = r["out"] / "fig13.csv", r["out"] / "fig13.json"
    said = re.fullmatch(
        rf"wavecosim: interrupted at t = [0-9.]+ s after (\d+) steps; results so far written "
        rf"to {re.escape(str(csv))} and {re.escape(str(js))} \(complete: false\)", lines[1])
    assert said, r["stderr"]
    assert f"{int(said.group(1)) * SIGINT_H:.3f}" == bar.group(1)
    assert len(r["during"]) == 3 and folders(r["tmp"]) == []


def test_sigint_writes_the_results_so_far_marked_incomplete(interrupted_cli):
    """Requirement "the results so far written and marked incomplete": fig13.json says
    complete = false, status "failed", message "interrupted at t=<t_end> s"; steps = N with
    0 < N < SIGINT_STEPS, t_end = N*h, rows = CSV data rows = ceil(N/1000) (one every 1000
    steps), at t = 0, 1000 h, 2000 h, ... exactly, all finite; the same t and N as the stderr
    line; no temporary file and no figure left in the output folder."""
    r = interrupted_cli
    out = r["out"]
    assert sorted(os.listdir(out)) == ["fig13.csv", "fig13.json"]
    meta = json.loads((out / "fig13.json").read_text())
    n, h = meta["steps"], meta["meta"]["step"]
    rows = -(-n // SIGINT_EVERY)
    assert (meta["complete"], meta["stable"], meta["status"]) == (False, False, "failed")
    assert h == SIGINT_H and 0 < n < SIGINT_STEPS and meta["rows"] == rows
    assert meta["t_end"] == n * h
    assert meta["message"] == f"interrupted at t={meta['t_end']:.10g} s"
    data = np.loadtxt(out / "fig13.csv", delimiter=",", skiprows=1, ndmin=2)
    header = (out / "fig13.csv").read_text().split("\n", 1)[0].split(",")
    assert header == meta["columns"] and data.shape == (rows, len(header))
    assert np.array_equal(data[:, 0], np.arange(rows) * SIGINT_EVERY * h)
    assert np.isfinite(data).all()
    assert f"interrupted at t = {meta['t_end']:.6g} s after {n} steps;" in r["stderr"]


def test_interrupt_during_setup_stops_before_the_first_step(faulty_fmu, private_tmp):
    """A SIGINT arriving while a component is being set up, with a handler like the CLI's
    (``execution.interrupt()``) installed, stops the run before its first step: KeyboardInterrupt
    with a partial result of 0 steps, status "failed", everything freed."""

    class SignalledDuringSetup(FmuComponent):
        def setup(self, start_time, step):
            super().setup(start_time, step)
            os.kill(os.getpid(), signal.SIGINT)   # the handler runs before the next bytecode

    component = SignalledDuringSetup("f", faulty_fmu)
    execution = Execution(System([component], [], step=H, stop=STOP))
    previous = signal.signal(signal.SIGINT, lambda signum, frame: execution.interrupt())
    try:
        with pytest.raises(KeyboardInterrupt) as caught:
            execution.run()
    finally:
        signal.signal(signal.SIGINT, previous)
        assert folders(private_tmp) == []
    result = caught.value.result
    assert (result.status, result.steps, len(result)) == ("failed", 0, 0)
    assert result.message == "interrupted at t=0 s"


def test_second_interrupt_while_terminating_still_frees_every_component(faulty_fmu, private_tmp):
    """A KeyboardInterrupt raised while the first of two components terminates (a second
    Ctrl-C) propagates, yet both instances are freed and no extraction folder is left."""

    class SignalledDuringTerminate(FmuComponent):
        armed = False

        def terminate(self):
            if self.armed and self._fmu is not None:   # not the terminate() inside setup()
                self.armed = False
                os.kill(os.getpid(), signal.SIGINT)   # default handler: KeyboardInterrupt here
            super().terminate()

    a = SignalledDuringTerminate("a", faulty_fmu)
    b = FmuComponent("b", faulty_fmu)
    execution = Execution(System([a, b], [], step=H, stop=STOP))
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        a.armed = True
        with pytest.raises(KeyboardInterrupt):
            execution.run()
        left = folders(private_tmp)
    finally:
        signal.signal(signal.SIGINT, previous)
        a.armed = False
        a.terminate()
        b.terminate()
    assert left == []


# -- no leaks over many faulty runs ---------------------------------------------------------------

def test_repeated_fault_runs_do_not_leak(faulty_fmu, fmu_dir, private_tmp):
    """20 alternating failing (fmi2Error at step 3) and succeeding runs of the faulty FMU, then 6
    alternating failing (qbar_max_iter = 1) and succeeding fig13 runs through the project's
    FMUs: after one warm-up run of each kind, the open file descriptors, the extraction folders
    (0) and the mappings of the faulty binary (0) are exactly the same before and after, and the
    mappings of extracted binaries are the same and the thread count does not grow."""
    def faulty(k):
        params = {"fail_at": 3} if k % 2 == 0 else {}
        result, _, _ = faulty_run(faulty_fmu, **params)
        assert (result.status, result.steps) == (("failed", 3) if k % 2 == 0 else ("complete", 10))

    def fig13(k):
        result = run_scenario("fig13", {"stop": 0.005, "qbar_max_iter": 1 if k % 2 == 0 else 100},
                              backend="fmu", fmu_dir=fmu_dir)
        assert (result.status, result.steps) == (("failed", 0) if k % 2 == 0 else ("complete", 50))

    def state():
        return dict(fds=open_fds(), folders=folders(private_tmp), faulty=mapped("faulty.so"),
                    extracted=mapped("/binaries/linux64/"),
                    threads=len(os.listdir("/proc/self/task")))

    faulty(0)
    fig13(0)
    before = state()
    for k in range(20):
        faulty(k)
    for k in range(6):
        fig13(k)
    after = state()
    assert after["fds"] == before["fds"]
    assert after["folders"] == before["folders"] == []
    assert after["faulty"] == before["faulty"] == 0
    # the project's binaries are unloaded with their instances (a pythonfmu binary loaded
    # earlier in the process stays mapped: its own thread keeps it, see cosim.fmu)
    assert after["extracted"] == before["extracted"]
    assert after["threads"] <= before["threads"]

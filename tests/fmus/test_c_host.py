"""The FMUs in a host that is not Python: c_host.c, a plain C FMI 2.0 co-simulation host (no
Python linked, as Simulink, Dymola or libcosim's C++ CLI load an FMU). There the FMU's shell
(fmus/native/fmi2shell.c) finds no interpreter in the process and has to load libpython and run
an embedded one over the model code in the FMU's resources folder."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
from fmpy.fmi2 import FMU2Slave

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
NATIVE = ROOT / "fmus" / "native"
N_STEPS = 100
H = 1e-4   # the communication step, s; the controllers' sample period dt is 1e-4 s as well


def build_host(tmp_path: Path) -> Path:
    """Compile c_host.c into tmp_path with the warnings the brief asks for, as errors."""
    gcc = shutil.which("gcc")
    if not gcc:   # a failure, not a skip: without it nothing proves the non-Python host case
        raise AssertionError("gcc not found on PATH: it is needed to compile tests/fmus/c_host.c, "
                             "the non-Python FMI host of this test (install gcc)")
    host = tmp_path / "c_host"
    done = subprocess.run([gcc, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{NATIVE}", "-o",
                           str(host), str(HERE / "c_host.c"), "-ldl"],
                          capture_output=True, text=True)
    assert done.returncode == 0, f"compiling c_host.c failed:\n{done.stderr}"
    return host


def unpack(fmu: Path, dest: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    return dest.resolve()


def run_host(host: Path, unzipped: Path, md, n_steps: int, step: float, vrs, **extra_env):
    """Run the C host on an unpacked FMU, in an environment without PYTHONPATH / PYTHONHOME and
    outside the source tree, so that only the FMU's resources folder can provide the model."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(extra_env)
    cmd = [str(host), str(unzipped), md.coSimulation.modelIdentifier, md.guid, str(n_steps),
           repr(step)] + [str(vr) for vr in vrs]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=host.parent,
                          timeout=60)


def assert_not_python(host: Path):
    """The process the test starts is our compiled ELF binary, not a Python interpreter, and it
    is linked against no libpython (a NEEDED entry would put the library's name in the file)."""
    data = host.read_bytes()
    assert data[:4] == b"\x7fELF", "c_host is not an ELF executable"
    assert not os.path.samefile(host, sys.executable)
    assert b"libpython" not in data, "c_host is linked against libpython"
    assert b"Py_Initialize" not in data, "c_host refers to the Python C API"


def run_in_fmpy(unzipped: Path, md, n_steps: int, step: float, vrs) -> list[list[float]]:
    """The same call sequence as c_host.c, through fmpy in this Python process."""
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fmpy")
    fmu.instantiate(loggingOn=False)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        rows, t = [], 0.0
        for i in range(n_steps):
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            t = (i + 1) * step
            rows.append(list(fmu.getReal(list(vrs))))
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return rows


def test_plant_in_a_c_host_matches_fmpy(fmu_dir, tmp_path):
    """The plant FMU, run for 100 steps of 1e-4 s by the C host (no Python in the process: the
    shell loads libpython and embeds an interpreter), gives every Real output, at every step,
    equal to the same 100 steps through fmpy in this Python process to 1e-12 absolute.

    Both runs execute the same binary over the same Python model code (stdlib float arithmetic,
    same libm), and %.17g round-trips a double exactly, so the values should agree bit for bit;
    1e-12 (against outputs of order 1 rad and 1e-2 rad/s) only leaves room for last-bit libm
    differences, while any difference of behaviour (a missed step, a lost parameter, another
    interpreter state) would be many orders larger."""
    host = build_host(tmp_path)
    assert_not_python(host)
    fmu = Path(fmu_dir) / "plant.fmu"
    md = fmpy.read_model_description(str(fmu))
    vrs = [v.valueReference for v in md.modelVariables
           if v.type == "Real" and v.causality == "output"]
    assert vrs, "the plant has no Real outputs"
    unzipped = unpack(fmu, tmp_path / "plant")

    done = run_host(host, unzipped, md, N_STEPS, H, vrs)
    assert done.returncode == 0, (f"c_host exit {done.returncode}\nstdout:\n{done.stdout[-2000:]}"
                                  f"\nstderr:\n{done.stderr[-4000:]}")
    lines = done.stdout.splitlines()
    assert len(lines) == N_STEPS, f"{len(lines)} lines printed, expected {N_STEPS}"
    from_c = [[float(x) for x in line.split()] for line in lines]
    assert all(len(row) == len(vrs) for row in from_c)

    from_python = run_in_fmpy(unzipped, md, N_STEPS, H, vrs)
    for step, (row_c, row_py) in enumerate(zip(from_c, from_python), start=1):
        for vr, a, b in zip(vrs, row_c, row_py):
            assert abs(a - b) <= 1e-12, f"step {step}, value reference {vr}: C host {a!r}, " \
                                        f"fmpy {b!r}"
    # the run moved: the plant falls under gravity with zero torque, so it is not all constant
    assert from_c[-1] != from_c[0]


def test_c1_refuses_a_fractional_step_in_a_c_host(fmu_dir, tmp_path):
    """The c1 controller FMU (sample period dt = 1e-4 s), asked by the C host for a first step
    of 1.5e-4 s, refuses it with fmi2Error (status 3), not a crash or fmi2Fatal, and its log
    reaches the C host's logger saying why ("is not a whole number of samples"). No tolerance:
    statuses and messages are compared exactly."""
    host = build_host(tmp_path)
    assert_not_python(host)
    fmu = Path(fmu_dir) / "c1.fmu"
    md = fmpy.read_model_description(str(fmu))
    assert md.coSimulation.modelIdentifier == "WavecosimC1"
    dt = next(v for v in md.modelVariables if v.name == "dt")
    assert float(dt.start) == H, f"c1's dt is {dt.start}, the test assumes {H}"
    unzipped = unpack(fmu, tmp_path / "c1")

    done = run_host(host, unzipped, md, 1, H, [], C_HOST_BAD_STEP="1")
    assert done.returncode == 0, (f"c_host exit {done.returncode}\nstdout:\n{done.stdout}"
                                  f"\nstderr:\n{done.stderr}")
    assert "refused with status 3" in done.stdout
    assert "is not a whole number of samples" in done.stderr, done.stderr


def test_unusable_python_home_is_refused_not_a_crash(fmu_dir, tmp_path):
    """PYTHONHOME naming no folder: the embedded interpreter could not find its standard
    library (and Py_Initialize would end the host process), so fmi2Instantiate returns NULL
    with a message naming the variable and its value; the host itself decides what to do
    (c_host exits 1 after printing the log)."""
    host = build_host(tmp_path)
    fmu = Path(fmu_dir) / "plant.fmu"
    md = fmpy.read_model_description(str(fmu))
    unzipped = unpack(fmu, tmp_path / "plant")
    done = run_host(host, unzipped, md, 1, H, [], PYTHONHOME="/nonexistent/python")
    assert done.returncode == 1, done.stderr
    assert ("fmi2Instantiate: PYTHONHOME = '/nonexistent/python' is not a folder: the embedded "
            "Python could not find its standard library") in done.stderr, done.stderr
    assert "Fatal Python error" not in done.stderr

"""The FMUs in a host that is not Python: c_host.c, a plain C FMI 2.0 co-simulation host (no
Python linked, as Simulink, Dymola or libcosim's C++ CLI load an FMU). There the FMU's shell
(fmus/shell, its Python block) finds no interpreter in the process and has to load libpython and run
an embedded one over the model code in the FMU's resources folder."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi2 import FMU2Slave

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
#: c_cosim.c (the plain C master, also the benchmark's floor) and host_log.h live in the package
APP = ROOT / "cosim" / "app" / "bench"
NATIVE = ROOT / "fmus" / "shell"
N_STEPS = 100
H = 1e-4   # the communication step, s; the controllers' sample period dt is 1e-4 s as well


def build_host(tmp_path: Path) -> Path:
    """Compile c_host.c into tmp_path with the warnings the brief asks for, as errors."""
    gcc = shutil.which("gcc")
    if not gcc:   # a failure, not a skip: without it nothing proves the non-Python host case
        raise AssertionError("gcc not found on PATH: it is needed to compile tests/fmus/c_host.c, "
                             "the non-Python FMI host of this test (install gcc)")
    host = tmp_path / "c_host"
    done = subprocess.run([gcc, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{NATIVE}", f"-I{APP}", "-o",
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
                          timeout=600)   # a guard against a hang only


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


# -- a whole scenario in a host without Python, whatever the environment says -------------------

def build_cosim(tmp_path: Path) -> Path:
    """Compile c_cosim.c, the C co-simulation master, with warnings as errors."""
    gcc = shutil.which("gcc")
    if not gcc:
        raise AssertionError("gcc not found on PATH: it is needed to compile cosim/app/bench/c_cosim.c")
    host = tmp_path / "c_cosim"
    done = subprocess.run([gcc, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{NATIVE}", "-o",
                           str(host), str(APP / "c_cosim.c"), "-ldl"],
                          capture_output=True, text=True)
    assert done.returncode == 0, f"compiling c_cosim.c failed:\n{done.stderr}"
    assert_not_python(host)
    return host


def write_spec(built, tmp_path: Path) -> tuple[Path, list[str]]:
    """The spec c_cosim runs (`cosim.app.bench.bench_floor.write_spec`: the FMUs unpacked, the
    parameter values the master set, every connection with the delay-line depth of wavecosim's
    own plan), printing the plant's joints; returns the spec and the printed columns."""
    from wavecosim.cosim.app.bench.bench_floor import write_spec as spec_of
    joints = {f"{x}[{i + 1}]" for x in ("q", "qd") for i in range(len(built.parameters["l"]))}
    spec, printed = spec_of(built, tmp_path, printed=joints)
    columns = [column for column, _ in printed]
    assert set(columns) == joints
    return spec, columns


def run_cosim(host: Path, spec: Path, **env_changes):
    """c_cosim in an environment without PYTHONPATH/PYTHONHOME but for ``env_changes``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(env_changes)
    return subprocess.run([str(host), str(spec)], capture_output=True, text=True, env=env,
                          cwd=host.parent, timeout=600)


def assert_reproduces(done, result, columns):
    """Every printed joint value after every step equals wavecosim's own FMU run of the same
    scenario exactly (same binaries, same Python arithmetic): row k of the host is the plant
    after step k, at t_k+1, which is row k + 1 of the result (whose rows are t_0 ... t_N, the
    last at the stop time)."""
    assert done.returncode == 0, f"c_cosim exit {done.returncode}\n{done.stderr[-3000:]}"
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert len(rows) == len(result) - 1 and len(rows) > 100
    for j, column in enumerate(columns):
        ours = result.column(column)[1:]
        assert [row[j] for row in rows] == list(ours), column


def assert_ends_cleanly(done, *messages):
    """fmi2Instantiate returned NULL with the reason in the log; the host went on to exit by
    itself (code 1), no signal, no Python fatal error."""
    assert done.returncode == 1, (done.returncode, done.stderr)
    assert "fmi2Instantiate returned NULL" in done.stderr
    assert "Fatal Python error" not in done.stderr and "Segmentation" not in done.stderr
    for message in messages:
        assert message in done.stderr, done.stderr


def _prepared(fmu_dir, tmp: Path, overrides: dict):
    """Fig. 13 run by wavecosim through the FMUs, and the C master's spec of the same system."""
    from wavecosim.cosim.app.system.scenarios import build
    built = build("fig13", overrides, backend="fmu", fmu_dir=fmu_dir)
    result = built.execution().run()
    assert result.status == "complete"
    spec, columns = write_spec(built, tmp)
    return build_cosim(tmp), spec, result, columns


@pytest.fixture(scope="module")
def fig13(fmu_dir, tmp_path_factory):
    """Fig. 13 (Section VI), its first 0.2 s."""
    return _prepared(fmu_dir, tmp_path_factory.mktemp("fig13"), {"stop": 0.2})


def other_python() -> str:
    """Debian's /usr/bin/python3: a Python other than the one the FMUs were built with."""
    other = "/usr/bin/python3"
    assert Path(other).exists(), "Debian's python3 is needed (apt-get install python3)"
    assert os.path.realpath(other) != os.path.realpath(sys._base_executable)
    return other


@pytest.fixture(scope="module")
def whole_fig13(fmu_dir, tmp_path_factory):
    """The whole Fig. 13 scenario: 1.5 s, 15,000 steps (15,001 rows: the last at t = stop)."""
    prepared = _prepared(fmu_dir, tmp_path_factory.mktemp("whole_fig13"), {})
    assert len(prepared[2]) == 15001
    return prepared


def test_whole_scenario_in_a_c_host_with_another_python_first_on_path(whole_fig13):
    """The whole Fig. 13 scenario (plant, C#1 and C#2 with the 6 ms wave link) in the C master,
    with Debian's python3 first on PATH (it used to mix that Python's standard library into the
    embedded one): every joint at every step equals wavecosim's run, with no warning."""
    host, spec, result, columns = whole_fig13
    path = f"{Path(other_python()).parent}:/bin"
    assert shutil.which("python3", path=path) == other_python()
    done = run_cosim(host, spec, PATH=path)
    assert_reproduces(done, result, columns)
    assert "[fmi2Warning]" not in done.stderr


def test_whole_scenario_with_no_python_on_path(whole_fig13):
    """No python3 on PATH at all (the default path configuration would look there): the whole
    scenario is reproduced exactly, with no warning."""
    host, spec, result, columns = whole_fig13
    done = run_cosim(host, spec, PATH="/nonexistent")
    assert_reproduces(done, result, columns)
    assert "[fmi2Warning]" not in done.stderr


def test_pythonhome_of_another_python_is_ignored_with_a_warning(fig13):
    """PYTHONHOME=/usr (Debian's Python) is not the home of the libpython loaded: ignored, said
    in a warning in the log of the FMU that started the interpreter; the run is exact."""
    host, spec, result, columns = fig13
    home = str(Path(other_python()).resolve().parents[1])      # /usr
    done = run_cosim(host, spec, PYTHONHOME=home)
    assert_reproduces(done, result, columns)
    assert (f"[fmi2Warning] c1: logStatusWarning: fmi2Instantiate: PYTHONHOME = '{home}' "
            "ignored by the embedded Python: it is not the home of the libpython loaded") \
        in done.stderr


def test_pythonhome_that_is_no_folder_is_ignored_with_a_warning(fig13):
    """PYTHONHOME naming no folder (Py_Initialize used to end the host): ignored, with a
    warning that says it is not even a folder; the run is exact."""
    host, spec, result, columns = fig13
    done = run_cosim(host, spec, PYTHONHOME="/nonexistent/python")
    assert_reproduces(done, result, columns)
    assert ("PYTHONHOME = '/nonexistent/python' ignored by the embedded Python: it is not the "
            "home of the libpython loaded") in done.stderr
    assert "it is not even a folder" in done.stderr


def test_pythonpath_with_another_pythons_packages_is_filtered_with_a_warning(fig13, tmp_path):
    """Entries of another installation are dropped (named in the warning); a plain folder of
    the user's is kept."""
    host, spec, result, columns = fig13
    home = Path(other_python()).resolve().parents[1]
    foreign = f"{home}/lib/python3/dist-packages:{home}/lib/python3.11"
    done = run_cosim(host, spec, PYTHONPATH=f"{foreign}:{tmp_path}")
    assert_reproduces(done, result, columns)
    assert f"PYTHONPATH entries ignored by the embedded Python: {foreign} (part of another " \
           "Python installation" in done.stderr
    assert str(tmp_path) not in done.stderr.split("PYTHONPATH entries ignored")[1].split("(")[0]


def test_wavecosim_libpython_naming_a_missing_file_ends_cleanly(fig13):
    """An explicit $WAVECOSIM_LIBPYTHON that cannot be loaded is an error (no other Python is
    taken silently): fmi2Instantiate returns NULL and the log names the file and the fix."""
    host, spec, _, _ = fig13
    done = run_cosim(host, spec, WAVECOSIM_LIBPYTHON="/nonexistent/libpython3.11.so")
    assert_ends_cleanly(done, "this host has no Python and none could be loaded: "
                              "$WAVECOSIM_LIBPYTHON = '/nonexistent/libpython3.11.so': ",
                        "set WAVECOSIM_LIBPYTHON to the path of a libpython3.11")


def test_wavecosim_libpython_naming_a_library_that_is_not_python_ends_cleanly(fig13):
    """$WAVECOSIM_LIBPYTHON naming the C maths library: refused as not a Python library."""
    host, spec, _, _ = fig13
    done = run_cosim(host, spec, WAVECOSIM_LIBPYTHON="libm.so.6")
    assert_ends_cleanly(done, "$WAVECOSIM_LIBPYTHON = 'libm.so.6': not a Python library (it "
                              "has no Py_IsInitialized)")


def test_wavecosim_libpython_may_choose_another_python_of_the_same_version(fig13):
    """Debian's libpython3.11 chosen on purpose: the embedded interpreter then runs with
    Debian's own standard library, and the scenario is the same to the last bit."""
    host, spec, result, columns = fig13
    lib = "/usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0"
    assert Path(lib).exists(), "Debian's libpython3.11 is needed (apt-get install libpython3.11)"
    done = run_cosim(host, spec, WAVECOSIM_LIBPYTHON=lib)
    assert_reproduces(done, result, columns)


def test_fmus_of_two_builds_in_one_c_host(fig13, tmp_path):
    """The plant FMU of another build (a copy of the sources whose default g0 is changed; the
    scenario sets g0 itself) beside this build's C#1 and C#2 in one C host: both builds' shells
    share the one embedded interpreter, each runs its own private core, and the scenario is
    reproduced exactly."""
    from test_private_core import MARS, _build_from, _copy_sources
    host, spec, result, columns = fig13
    arm = _copy_sources(tmp_path / "src") / "plant" / "arm.py"
    arm.write_text(arm.read_text().replace('"gravitational acceleration (along -y)", 9.81',
                                           f'"gravitational acceleration (along -y)", {MARS}'))
    _build_from(tmp_path / "src", tmp_path / "other")
    other = unpack(tmp_path / "other" / "plant.fmu", tmp_path / "other-plant")
    md = fmpy.read_model_description(str(tmp_path / "other" / "plant.fmu"))
    text = spec.read_text().splitlines()
    mixed = [f"fmu plant {other} {md.coSimulation.modelIdentifier} {md.guid}"
             if line.startswith("fmu plant ") else line for line in text]
    assert mixed != text
    (tmp_path / "mixed.txt").write_text("\n".join(mixed) + "\n")
    done = run_cosim(host, tmp_path / "mixed.txt")
    assert_reproduces(done, result, columns)

"""The compiled FMUs in a process with no Python: no_python_host.c (cosim/app/bench/c_cosim.c's
master in plain C, which then checks /proc/self/maps for libpython) runs whole scenarios through
them, and every printed value after every step equals wavecosim's own run of the same system."""

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

from wavecosim.cosim.app.bench.bench_floor import write_spec
from wavecosim.cosim.app.system.scenarios import build
from wavecosim.cosim.latency import plan_links

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    gcc = shutil.which("gcc")
    if not gcc:   # a failure, not a skip: without it nothing proves the no-Python case
        raise AssertionError("gcc not found on PATH: it compiles tests/compiled/no_python_host.c")
    exe = tmp_path_factory.mktemp("host") / "no_python_host"
    done = subprocess.run([gcc, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{ROOT / 'fmus' / 'shell'}",
                           f"-I{ROOT / 'cosim' / 'app' / 'bench'}", "-o", str(exe),
                           str(HERE / "no_python_host.c"), "-ldl"], capture_output=True, text=True)
    assert done.returncode == 0, f"compiling no_python_host.c failed:\n{done.stderr}"
    assert exe.read_bytes()[:4] == b"\x7fELF"
    dynamic = subprocess.run(["readelf", "-d", "--dyn-syms", str(exe)], capture_output=True,
                             text=True, check=True).stdout
    assert "libpython" not in dynamic and " Py" not in dynamic   # linked to no Python
    return exe


@pytest.mark.parametrize("name", ["wave-no-virtual-inertia", "wave-virtual-inertia-0.1",
                                  "reference-cross", "stiff-wall-wave-no-virtual-inertia",
                                  "wall-wave-no-virtual-inertia-held",
                                  "network-VI-burst-zero-pc-on"])
def test_scenario_in_a_host_without_python_equals_wavecosims_run(compiled_dir, host, tmp_path,
                                                                 name):
    """0.3 s of the scenario (3000 steps; a stiff wall met inside the plant, a wall as an FMU of
    its own whose wrench the plant holds, a lossy network FMU per direction) in the C host,
    with no Python mapped in its process (checked there, in /proc/self/maps) and none on its
    paths: every recorded column that is an FMU output (joints, torques, waves, errors...) after
    every step equals wavecosim's master run through the same FMUs exactly (%.17g round-trips a
    double)."""
    built = build(name, {"stop": 0.3}, backend="fmu", fmu_dir=compiled_dir)
    n_fmus = len(built.system.stepping_order)
    spec, columns = write_spec(built, tmp_path)
    assert {"q[1]", "qd[3]"} <= {column for column, _ in columns}
    result = built.execution().run()
    assert result.status == "complete"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PATH"] = "/nonexistent"
    done = subprocess.run([str(host), str(spec)], capture_output=True, text=True, env=env,
                          cwd=tmp_path, timeout=120)
    assert done.returncode == 0, f"exit {done.returncode}\n{done.stderr[-3000:]}"
    assert f"maps: {n_fmus} FMU libraries, 0 libpython" in done.stderr, done.stderr
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert len(rows) == len(result) - 1 == 3000
    for j, (column, timing) in enumerate(columns):
        # host row k is after step k: a continuous output at t_k+1 (the result's row k + 1), a
        # sampled one computed at t_k and held over the step (the result's row k); the
        # result's row at t = stop (its last) is the host's last: after the last step
        host, ours = [row[j] for row in rows], list(result.column(column))
        assert host == (ours[1:] if timing == "continuous" else ours[:-1]), column
        assert host[-1] == ours[-1], column

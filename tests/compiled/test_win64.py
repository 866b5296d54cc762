"""The compiled FMUs' win64 binaries, cross-compiled with MinGW-w64, run in Windows under Wine:
c_cosim.c built as a Windows program loads them (LoadLibrary, no Python anywhere) and steps
whole scenarios; every printed output after every step equals the linux64 binaries' run of the
same spec to 1e-12 (the two C libraries' sin, cos and sqrt may differ in the last bit).

CI installs the cross compiler and Wine (.ci/run); elsewhere, without them, these tests skip
(and say so)."""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from wavecosim.cosim.app.bench.bench_floor import write_spec
from wavecosim.cosim.app.system.scenarios import build
from wavecosim.fmus.cbuild import WIN64_CC

ROOT = Path(__file__).resolve().parents[2]
NATIVE, APP = ROOT / "fmus" / "shell", ROOT / "cosim" / "app" / "bench"


@pytest.fixture(scope="module")
def hosts(tmp_path_factory, require_win64_tool) -> tuple[Path, Path]:
    """c_cosim built for linux64 and for win64 (warnings as errors)."""
    cross, gcc = require_win64_tool(WIN64_CC), shutil.which("gcc")
    require_win64_tool("wine")
    folder = tmp_path_factory.mktemp("win64_hosts")
    linux, windows = folder / "c_cosim", folder / "c_cosim.exe"
    for cc, exe, extra in ((gcc, linux, ["-ldl"]), (cross, windows,
                                                     ["-D__USE_MINGW_ANSI_STDIO=1"])):
        done = subprocess.run([cc, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{NATIVE}",
                               f"-I{APP}", "-o", str(exe), str(APP / "c_cosim.c"), *extra],
                              capture_output=True, text=True)
        assert done.returncode == 0, f"compiling c_cosim.c with {cc} failed:\n{done.stderr}"
    assert windows.read_bytes()[:2] == b"MZ"
    return linux, windows


def test_every_compiled_fmu_carries_a_win64_dll_needing_only_windows_itself(compiled_dir,
                                                                          require_win64_tool,
                                                                          tmp_path):
    """Each FMU of the compiled flavour holds binaries/win64/<modelIdentifier>.dll next to the
    linux64 library: a PE file exporting the FMI functions, importing only KERNEL32.dll and
    msvcrt.dll (every Windows has both; libgcc is linked in)."""
    require_win64_tool(WIN64_CC)
    objdump = require_win64_tool("x86_64-w64-mingw32-objdump")
    fmus = sorted(compiled_dir.glob("*.fmu"))
    assert len(fmus) == 8
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
            dll = next(n for n in names if n.startswith("binaries/win64/"))
            assert dll.endswith(".dll") and any(n.startswith("binaries/linux64/") for n in names)
            data = z.read(dll)
        assert data[:2] == b"MZ"
        path = tmp_path / f"{fmu.stem}.dll"      # the test's own folder, not the shared FMUs'
        path.write_bytes(data)
        dump = subprocess.run([objdump, "-p", str(path)], capture_output=True, text=True,
                              check=True).stdout
        imported = {line.split(":", 1)[1].strip() for line in dump.splitlines()
                    if "DLL Name:" in line}
        assert imported == {"KERNEL32.dll", "msvcrt.dll"}, (fmu.name, imported)
        for function in ("fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SerializeFMUstate"):
            assert f"] {function}\n" in dump, (fmu.name, function)


@pytest.mark.parametrize("name", ["wave-no-virtual-inertia", "wall-wave-no-virtual-inertia-held",
                                  "network-VI-burst-zero-pc-on"])
def test_a_scenario_in_windows_equals_the_linux_run(compiled_dir, hosts, tmp_path, name):
    """0.2 s of the scenario (2000 steps; a wall as its own FMU, a lossy network FMU per
    direction) through the win64 DLLs in Wine and through the linux64 libraries, from one spec:
    both exit 0 and print 2000 rows of every recorded FMU output; they agree to 1e-12 (absolute)
    on every value."""
    linux, windows = hosts
    built = build(name, {"stop": 0.2}, backend="fmu", fmu_dir=compiled_dir)
    spec, columns = write_spec(built, tmp_path)
    env = {**os.environ, "WINEDEBUG": "-all"}
    runs = {}
    for label, cmd in (("linux64", [str(linux), str(spec)]),
                       ("win64", ["wine", str(windows), str(spec)])):
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=env,
                              timeout=300)
        assert done.returncode == 0, f"{label}: exit {done.returncode}\n{done.stderr[-2000:]}"
        runs[label] = np.array([[float(x) for x in line.split()]
                                for line in done.stdout.splitlines()])
    assert runs["win64"].shape == runs["linux64"].shape == (2000, len(columns))
    assert np.all(np.isfinite(runs["linux64"]))
    assert float(np.max(np.abs(runs["win64"] - runs["linux64"]))) <= 1e-12

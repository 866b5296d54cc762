"""Soak and scale through real FMUs. CI runs the short forms; the long ones are marked soak and
run with `pytest -m soak tests/soak` (about 3 minutes on 2 cores)."""

import glob
import os
import subprocess
import sys
import tempfile

import pytest

from wavecosim.cosim.app.system.scenarios import run_scenario


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


def temp_folders() -> set:
    return set(glob.glob(os.path.join(tempfile.gettempdir(), "wavecosim_fmu_*")))


def long_run(fmu_dir, seconds: float) -> tuple[str, int, float]:
    """A fresh process runs Section VI through the FMUs for ``seconds``, recording every ms;
    returns its status, the rows recorded and its peak resident memory (MB): VmHWM, the high
    water mark of its own address space (ru_maxrss would also count the pytest process it was
    forked from, before exec)."""
    code = (
        "import resource, warnings; warnings.simplefilter('ignore');"
        "from wavecosim.cosim.app.system.scenarios import run_scenario;"
        f"r = run_scenario('fig13', {{'stop': {seconds}, 'record_every': 10}}, backend='fmu',"
        f" fmu_dir={str(fmu_dir)!r});"
        "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM:')][0];"
        "print(r.status, len(r), int(hwm.split()[1]) / 1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=1800)
    assert out.returncode == 0, out.stderr[-2000:]
    status, rows, peak = out.stdout.split()
    return status, int(rows), float(peak)


@pytest.mark.parametrize("seconds", [pytest.param(10.0, id="10s"),
                                     pytest.param(60.0, id="60s", marks=pytest.mark.soak)])
def test_long_fmu_run_completes_with_bounded_memory(fmu_dir, seconds):
    """10 s (CI) / 60 s (soak, 600,000 steps) simulated through the three FMUs, recording every
    millisecond: completes, records exactly seconds/1 ms rows and the one at the stop time,
    and peaks below 250 MB resident
    (the recorder preallocates rows x columns; nothing grows with the step count)."""
    status, rows, peak = long_run(fmu_dir, seconds)
    assert status == "complete"
    assert rows == round(seconds / 1e-3) + 1
    assert peak < 250.0


@pytest.mark.parametrize("runs, growth_mb", [pytest.param(100, 8.0, id="100"),
                                              pytest.param(1000, 15.0, id="1000",
                                                           marks=pytest.mark.soak)])
def test_many_consecutive_fmu_runs_do_not_leak(fmu_dir, runs, growth_mb, tmp_path, monkeypatch):
    """`runs` consecutive runs in one process (instantiate three FMUs, 0.05 s, free): all
    complete; open file descriptors, extraction folders and sys.path are exactly as before;
    resident memory grows by less than `growth_mb`. Measured on 2026-12-13: +4.7 MB after 100
    runs (allocator and cache warm-up), +0.02 MB from run 100 to 200, +0.7 MB to 300; the
    module of an FMU is imported once per process, not re-executed per instance (pythonfmu's own
    binary did, keeping about 35 kB a run)."""
    # the FMUs unpack into a folder of this test's own, so other processes' extraction
    # folders (other test runs on the machine) do not count
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    for _ in range(5):      # warm up: imports, first allocations
        run_scenario("fig13", {"stop": 0.05}, backend="fmu", fmu_dir=fmu_dir)
    fds, folders, path, rss = len(os.listdir("/proc/self/fd")), temp_folders(), list(sys.path), rss_mb()
    for _ in range(runs):
        result = run_scenario("fig13", {"stop": 0.05}, backend="fmu", fmu_dir=fmu_dir)
        assert result.status == "complete" and result.steps == 500
    assert len(os.listdir("/proc/self/fd")) == fds
    assert temp_folders() == folders
    assert sys.path == path
    assert rss_mb() - rss < growth_mb

"""FMUs kept loaded from one run to the next (`cosim.fmu_library`), as a sweep's processes do:
the next run of the same FMU file takes the loaded binary and its folder (a fresh instance),
with results equal to the bit to a run that unpacked and loaded everything itself; nothing is
kept outside `keeping_loaded`, two live instances never share, a rewritten FMU file is unpacked
anew, and what is kept is freed at the end (or at exit, for `keep_loaded`)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wavecosim.cosim import fmu_library
from wavecosim.cosim.app.system.scenarios import run_scenario
from wavecosim.cosim.app.studies.sweep import sweep
from wavecosim.cosim.fmu import FmuComponent

RUN = {"stop": 0.05}            # 500 steps of Section VI


@pytest.fixture
def fmus(flavour_dir):
    """The FMUs of each flavour (the session's builds, tests/conftest.py)."""
    return flavour_dir


def unpacked(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob("wavecosim_fmu_*"))


def counting_unpacks(monkeypatch) -> list:
    calls = []
    real = fmu_library.unpack

    def unpack(path, what):
        calls.append(Path(path).name)
        return real(path, what)
    monkeypatch.setattr(fmu_library, "unpack", unpack)
    return calls


def test_a_kept_fmu_serves_the_next_run_with_the_same_results(fmus, private_tmp, monkeypatch):
    """Section VI twice within keeping_loaded: the first run unpacks its three FMUs and leaves
    them kept (three folders, kept() == 3), the second unpacks nothing and uses the same three
    folders; both runs' every recorded column equals a plain run's to the bit; at the end
    nothing is kept and every folder is gone. Outside keeping_loaded a run keeps nothing."""
    plain = run_scenario("fig13", RUN, backend="fmu", fmu_dir=fmus)
    assert unpacked(private_tmp) == [] and fmu_library.kept() == 0
    unpacks = counting_unpacks(monkeypatch)
    with fmu_library.keeping_loaded():
        first = run_scenario("fig13", RUN, backend="fmu", fmu_dir=fmus)
        folders = unpacked(private_tmp)
        assert len(folders) == 3 and fmu_library.kept() == 3
        assert sorted(unpacks) == ["c1.fmu", "c2.fmu", "plant.fmu"]
        second = run_scenario("fig13", RUN, backend="fmu", fmu_dir=fmus)
        assert len(unpacks) == 3                    # nothing unpacked for the second run
        assert unpacked(private_tmp) == folders and fmu_library.kept() == 3
    assert fmu_library.kept() == 0 and unpacked(private_tmp) == []
    for run in (first, second):
        assert run.status == "complete" and run.columns == plain.columns
        assert np.array_equal(run.data, plain.data)


def test_live_instances_never_share_and_a_rewritten_file_is_unpacked_anew(fmu_dir, tmp_path,
                                                                        private_tmp,
                                                                        monkeypatch):
    """Two live instances of one FMU each unpack their own folder; freed, both are kept (up
    to KEEP_PER_FILE); the next instance takes one of those folders. After the FMU file is
    rewritten (a new modification time) its next instance unpacks again, not the kept ones."""
    path = tmp_path / "c2.fmu"
    path.write_bytes((fmu_dir / "c2.fmu").read_bytes())
    unpacks = counting_unpacks(monkeypatch)
    with fmu_library.keeping_loaded():
        a, b = FmuComponent("a", path), FmuComponent("b", path)
        a.setup(0.0, 1e-4)
        b.setup(0.0, 1e-4)
        assert len(unpacks) == 2 and a._unzipdir != b._unzipdir
        kept_folders = {a._unzipdir, b._unzipdir}
        a.terminate()
        b.terminate()
        assert fmu_library.kept() == 2 and fmu_library.KEEP_PER_FILE >= 2
        c = FmuComponent("c", path)
        c.setup(0.0, 1e-4)
        assert len(unpacks) == 2 and c._unzipdir in kept_folders
        c.exit_initialization()
        c.do_step(0.0, 1e-4)
        assert len(c.get_outputs()) == len(c.outputs)
        c.terminate()
        stat = path.stat()
        os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
        d = FmuComponent("d", path)
        d.setup(0.0, 1e-4)
        assert len(unpacks) == 3 and d._unzipdir not in kept_folders
        d.terminate()
        assert fmu_library.kept() == 3
    assert fmu_library.kept() == 0 and unpacked(private_tmp) == []


def test_a_serial_sweep_keeps_nothing_after_it(fmu_dir, tmp_path, private_tmp):
    """A serial sweep runs its points keeping the FMUs loaded, and frees them when it ends:
    nothing kept, no folder left."""
    summary = sweep("fig13", [("b", [5.0, 10.0])], tmp_path / "out", fixed=RUN, workers=0,
                    fmu_dir=fmu_dir, quiet=True, plots=False)
    assert summary["rows"] == 2 and summary["failed"] == 0
    assert fmu_library.kept() == 0 and unpacked(private_tmp) == []


def test_a_process_that_keeps_loaded_fmus_for_life_frees_them_at_exit(fmu_dir, tmp_path):
    """keep_loaded (a sweep's worker): after a run its three FMUs are kept in their folders
    while the process lives, and the folders are gone once it has exited."""
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    code = ("from wavecosim.cosim import fmu_library; fmu_library.keep_loaded();"
            "from wavecosim.cosim.app.system.scenarios import run_scenario;"
            f"r = run_scenario('fig13', {RUN!r}, backend='fmu', fmu_dir={str(fmu_dir)!r});"
            "import glob, tempfile;"
            "print(r.status, fmu_library.kept(),"
            " len(glob.glob(tempfile.gettempdir() + '/wavecosim_fmu_*')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["complete", "3", "3"]
    assert unpacked(tmp_path) == []


def test_at_most_keep_total_are_kept_the_file_used_longest_ago_giving_way(fmu_dir, tmp_path,
                                                                           private_tmp,
                                                                           monkeypatch):
    """With room for 2 kept FMUs in all, three FMU files used one after the other: the first
    file's is freed (library unloaded, folder removed) when the third's comes back, the two
    used last stay kept."""
    monkeypatch.setattr(fmu_library, "KEEP_TOTAL", 2)
    paths = []
    for i in range(3):
        path = tmp_path / f"c2-{i}.fmu"
        path.write_bytes((fmu_dir / "c2.fmu").read_bytes())
        paths.append(path)
    folders = []
    with fmu_library.keeping_loaded():
        for i, path in enumerate(paths):
            fmu = FmuComponent(f"c{i}", path)
            fmu.setup(0.0, 1e-4)
            folders.append(Path(fmu._unzipdir))
            fmu.terminate()
            assert fmu_library.kept() == min(i + 1, 2)
        assert not folders[0].exists() and folders[1].is_dir() and folders[2].is_dir()
        again = FmuComponent("again", paths[1])
        again.setup(0.0, 1e-4)
        assert Path(again._unzipdir) == folders[1]       # still kept, taken again
        again.terminate()
    assert fmu_library.kept() == 0 and unpacked(private_tmp) == []

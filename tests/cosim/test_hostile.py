"""Hostile and broken input through the command line: each refused with one clear line on
stderr and exit status 2, nothing written outside the chosen folders, no partial file."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.snapshot import tree
from wavecosim.cosim.errors import ConfigurationError
from wavecosim.cosim.fmu import FmuComponent


def wavecosim(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "wavecosim", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def one_line(out, needle):
    assert out.returncode == 2, (out.returncode, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert needle in lines[0], lines[0]


@pytest.mark.parametrize("content, needle", [
    (b"", "is not a readable zip archive"),
    (b"garbage, not a zip" * 10, "is not a readable zip archive"),
])
def test_garbage_ssp_is_refused(tmp_path, content, needle):
    bad = tmp_path / "bad.ssp"
    bad.write_bytes(content)
    one_line(wavecosim("run", bad, "--out", tmp_path / "out"), needle)
    assert not (tmp_path / "out" / "bad.csv").exists()


def test_truncated_fmu_is_refused(fmu_dir, tmp_path):
    """An FMU cut in half: the component refuses it, naming the file (no crash in fmpy)."""
    data = (Path(fmu_dir) / "c2.fmu").read_bytes()
    cut = tmp_path / "c2.fmu"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ConfigurationError, match=r"is not a readable zip archive"):
        FmuComponent("c2", cut)
    garbage = tmp_path / "g.fmu"
    garbage.write_bytes(os.urandom(4096))
    with pytest.raises(ConfigurationError, match=r"component 'g': FMU .* is not a readable zip"):
        FmuComponent("g", garbage)


@pytest.mark.parametrize("member, needle", [("../../outside.txt", "contains '..'"),
                                             ("{root}/outside.txt", "has an absolute path")])
def test_fmu_with_members_outside_is_refused(fmu_dir, tmp_path, unpack_root, member, needle):
    """An FMU with a member outside its folder (``../../``, or an absolute path) is refused,
    naming the member, and nothing at all is written anywhere in this test's folder but the FMU
    itself: it unpacks three folders deep in it (``unpack_root``), so an escape would land in
    it, and the absolute member names a path inside it."""
    member = member.format(root=tmp_path / "a")
    evil = tmp_path / "evil.fmu"
    with zipfile.ZipFile(Path(fmu_dir) / "c2.fmu") as src, zipfile.ZipFile(evil, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, src.read(item))
        dst.writestr(member, b"x")
    before = tree(tmp_path)
    with pytest.raises(ConfigurationError) as err:
        FmuComponent("c2", evil)
    assert f"member '{member}' {needle}" in str(err.value)
    assert tree(tmp_path) == before


@pytest.mark.parametrize("setting, needle", [
    ("m=1e300,1,1", "'m' (link masses, base first) = (1e+300, 1, 1) kg: out of range"),
    ("b=1e300", "'b' (wave impedance) = 1e+300 Nms/rad: out of range"),
    ("stop=1e300", "'stop' (simulated time) = 1e+300 s: out of range"),
    ("T_d=nan", "'T_d' (one-way communication delay between C#1 and C#2) = nan s: expected a finite"),
    ("record_every=inf", "'record_every' (record every k-th sample) = inf: expected a finite"),
])
def test_enormous_or_non_finite_parameters_are_refused(tmp_path, setting, needle):
    one_line(wavecosim("run", "fig13", "--set", setting, "--out", tmp_path, "--backend",
                       "inprocess"), needle)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text, needle", [
    ('[scenario]\nbase = "fig13"\n[parameters]\nb = "ten"\n', "'b' (wave impedance) = 'ten'"),
    ('[scenario]\nbase = "fig13"\n[parameters]\nwave_impedance = 10\n',
     "unknown scenario parameter 'wave_impedance'"),
    ('[scenario]\nbase = "fig13"\n[parametres]\nb = 10\n', "parametres"),
    ('[system]\nstep = "0.1"\nstop = 1\n[components.p]\ntype = "plant"\n', "system.step"),
])
def test_scenario_files_with_wrong_types_or_unknown_keys(tmp_path, text, needle):
    f = tmp_path / "s.toml"
    f.write_text(text)
    one_line(wavecosim("run", f, "--out", tmp_path / "out", "--backend", "inprocess"), needle)
    assert not (tmp_path / "out").exists()


def test_results_folder_that_cannot_be_written(tmp_path):
    """--out below a regular file: refused in one line (root ignores permission bits, so a
    read-only folder would not test this here), no stray file."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    one_line(wavecosim("run", "fig13", "--set", "stop=0.01", "--backend", "inprocess",
                       "--out", blocker / "out"), "file")
    assert blocker.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) == ["file"]

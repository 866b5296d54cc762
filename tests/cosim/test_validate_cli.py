"""``wavecosim validate`` without arguments (the default folder, relative to the working
directory), ``--quiet``, and the exit status when there are many problems (cosim/app/cli/commands.py).

The exit status is the number of problems, capped at 100 (`cmd_validate`: an exit status is
one byte, and 256 problems must not read as 0). Problems are counted by fmpy's validator, which
the tests call directly on the same files as the oracle, or are FMUs that are not there. Each
test runs in its own empty working directory.
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

from fmpy.validation import validate_fmu

from wavecosim.cosim.app.cli.cli import main

#: The FMUs `wavecosim build` writes (README, "The FMUs"), in the default folder.
README_FMUS = ("plant", "c1", "c2", "wave_port", "reference", "delay", "environment", "network")
DEFAULT = Path("build") / "fmus"
NOT_FOUND = "not found (build the FMUs with `wavecosim build`)"


def _validate(capsys, *args) -> tuple[int, list[str], list[str]]:
    code = main(["validate", *map(str, args)])
    out = capsys.readouterr()
    return code, out.out.splitlines(), out.err.splitlines()


def _broken(fmu: Path, to: Path, variables: int) -> Path:
    """A copy of ``fmu`` whose first ``variables`` calculated outputs claim an exact initial
    value without giving one (each a problem for fmpy, and its InitialUnknowns one more)."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(to, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                assert data.count(b'initial="calculated"') >= variables
                data = data.replace(b'initial="calculated"', b'initial="exact"', variables)
            dst.writestr(item, data)
    return to


def test_without_arguments_it_validates_the_default_folder_of_the_working_directory(
        tmp_path, fmu_dir, monkeypatch, capsys):
    """``wavecosim validate`` with no FMU named looks in build/fmus of the working directory:

    * in an empty directory each of the eight FMUs the README lists is missing: one line each
      on stderr naming build/fmus/<kind>.fmu and the command that builds it, exit 8, nothing
      on stdout;
    * with the eight built FMUs copied there: each "valid" on stdout, exit 0;
    * ``--quiet``: the same verdict, exit 0, nothing printed at all."""
    monkeypatch.chdir(tmp_path)
    code, out, err = _validate(capsys)
    assert code == len(README_FMUS) == 8 and out == []
    assert err == [f"{DEFAULT / f'{kind}.fmu'}: {NOT_FOUND}" for kind in README_FMUS]
    DEFAULT.mkdir(parents=True)
    for kind in README_FMUS:
        shutil.copy(Path(fmu_dir) / f"{kind}.fmu", DEFAULT)
    code, out, err = _validate(capsys)
    assert code == 0 and err == []
    assert out == [f"{DEFAULT / f'{kind}.fmu'}: valid" for kind in README_FMUS]
    assert _validate(capsys, "--quiet") == (0, [], [])


def test_without_arguments_it_finds_the_python_flavours_folder_too(tmp_path, fmu_dir,
                                                                    monkeypatch, capsys):
    """`wavecosim build` writes the Python flavour into build/fmus-python (the compiled one into
    build/fmus): with only that folder present, ``wavecosim validate`` validates its eight FMUs
    (eight "valid" lines naming build/fmus-python/<kind>.fmu, exit 0) instead of reporting the
    compiled folder missing."""
    from wavecosim.fmus.build import managed_root
    monkeypatch.chdir(tmp_path)
    python = managed_root("python")          # build/fmus-python on linux64
    python.mkdir(parents=True)
    for kind in README_FMUS:
        shutil.copy(Path(fmu_dir) / f"{kind}.fmu", python)
    code, out, err = _validate(capsys)
    assert (code, err) == (0, [])
    assert out == [f"{python / f'{kind}.fmu'}: valid" for kind in README_FMUS]


def test_quiet_prints_only_the_problems_and_the_exit_status_counts_them(tmp_path, fmu_dir,
                                                                        monkeypatch, capsys):
    """``validate --quiet bad.fmu c1.fmu`` with three outputs of C#2's FMU broken: every
    problem fmpy finds in bad.fmu (asked directly: four, one per variable and one for the
    InitialUnknowns) is one line on stderr prefixed with the file; the valid c1.fmu is not
    mentioned; the exit status is that number of problems. Without --quiet c1.fmu is "valid"
    on stdout and the problems are the same."""
    monkeypatch.chdir(tmp_path)
    bad = _broken(Path(fmu_dir) / "c2.fmu", tmp_path / "bad.fmu", 3)
    problems = validate_fmu(str(bad))
    assert len(problems) == 3 + 1
    good = Path(fmu_dir) / "c1.fmu"
    code, out, err = _validate(capsys, "--quiet", bad, good)
    assert (code, out) == (4, [])
    assert err == [f"{bad}: {p}" for p in problems]
    code, out, err_loud = _validate(capsys, bad, good)
    assert (code, out, err_loud) == (4, [f"{good}: valid"], err)


def test_more_problems_than_the_cap_list_every_one_and_exit_100(tmp_path, fmu_dir,
                                                                monkeypatch, capsys):
    """99 FMUs that are not there and one with four problems (fmpy's count): 103 problems, each
    listed on stderr (none dropped, in the order given), and the exit status is the cap, 100,
    not 103 (and never a count modulo 256 that could read as success); 99 problems exit 99."""
    monkeypatch.chdir(tmp_path)
    missing = [tmp_path / f"missing-{i:02d}.fmu" for i in range(99)]
    bad = _broken(Path(fmu_dir) / "c2.fmu", tmp_path / "bad.fmu", 3)
    problems = validate_fmu(str(bad))
    code, out, err = _validate(capsys, *missing, bad)
    assert len(err) == 99 + len(problems) == 103
    assert err == [f"{m}: {NOT_FOUND}" for m in missing] + [f"{bad}: {p}" for p in problems]
    assert code == 100 and out == []
    code, _, err = _validate(capsys, *missing)
    assert code == 99 and len(err) == 99

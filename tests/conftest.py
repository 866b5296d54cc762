"""Session-wide set-up.

**The suite's own machine.** Every test session runs in a fresh folder of its own
(``wavecosim-tests-*`` under the system's temporary folder), made before any test runs, and
points everything machine-wide into it, for this process and every process it starts: ``HOME``
(so ``~/.cache/wavecosim``, matplotlib's font cache and Wine's prefix are the session's),
``XDG_CACHE_HOME``, ``XDG_CONFIG_HOME``, ``WAVECOSIM_CACHE`` (the compiled loop and the model
descriptions: cold at every session, as on a new machine), ``TMPDIR`` and ``tempfile.tempdir``
(the FMUs' extraction folders, the Dask workers' scratch space, pytest's own ``tmp_path``),
and the working directory (what a command builds into ``build/fmus`` by default lands there,
never in the checkout). Two sessions on one machine therefore share nothing, and a test that
counts ``wavecosim_fmu_*`` folders counts its own session's only. The folder is removed when
the session passes and kept (its path printed) when it fails.

Hypothesis keeps no example database, and its other files (``HYPOTHESIS_STORAGE_DIRECTORY``)
go into the session's folder too: every property test states its own examples and
derandomization.

**The FMUs** are built once per test session into a temporary folder (``fmu_dir``).
"""

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import configuration, settings

settings.register_profile("wavecosim-tests", database=None)
settings.load_profile("wavecosim-tests")

_SESSION: dict = {}

# the shared test modules (``tests.snapshot``, ``tests.fmi2_functions``) under plain ``pytest`` too
_ROOT = str(Path(__file__).resolve().parents[1])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)


def pytest_configure(config):
    base = Path(tempfile.mkdtemp(prefix="wavecosim-tests-"))
    home, tmp, work = base / "home", base / "tmp", base / "work"
    for folder in (home / ".cache", home / ".config", tmp, work):
        folder.mkdir(parents=True)
    env = {"HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache"),
           "XDG_CONFIG_HOME": str(home / ".config"),
           "WAVECOSIM_CACHE": str(home / ".cache" / "wavecosim"), "TMPDIR": str(tmp),
           "HYPOTHESIS_STORAGE_DIRECTORY": str(base / "hypothesis")}
    _SESSION.update(base=base, env={k: os.environ.get(k) for k in env}, cwd=os.getcwd(),
                    tempdir=tempfile.tempdir)
    os.environ.update(env)
    tempfile.tempdir = str(tmp)
    os.chdir(work)
    # hypothesis' own files (its cache of the tests' constants) go there too
    configuration.set_hypothesis_home_dir(base / "hypothesis")


def pytest_unconfigure(config):
    if not _SESSION:
        return
    os.chdir(_SESSION["cwd"])
    tempfile.tempdir = _SESSION["tempdir"]
    for key, value in _SESSION["env"].items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    if _SESSION.get("passed"):
        shutil.rmtree(_SESSION["base"], ignore_errors=True)


def pytest_sessionfinish(session, exitstatus):
    _SESSION["passed"] = exitstatus == 0


def pytest_terminal_summary(terminalreporter, exitstatus):
    if _SESSION and exitstatus != 0:
        terminalreporter.write_line(f"the session's folder (home, tmp, work) is kept: "
                                    f"{_SESSION['base']}")


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A folder with every FMU built from this source tree (`fmus.build.build_fmus`)."""
    from wavecosim.fmus.build import build_fmus
    folder = tmp_path_factory.mktemp("fmus")
    build_fmus(folder)
    return folder


@pytest.fixture
def private_tmp(tmp_path, monkeypatch) -> Path:
    """Point `tempfile` (hence the FMUs' extraction folders) at a folder of this test only, so
    that they can be counted."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


@pytest.fixture
def unpack_root(tmp_path, monkeypatch):
    """Point `tempfile` (where packages and FMUs are unpacked) three folders deep into this
    test's own folder, so that a member escaping its extraction folder by ``..`` lands in
    ``tmp_path`` still; :func:`tree` of ``tmp_path`` before and after shows whether anything
    was written outside (``tests/snapshot.py``)."""
    folder = tmp_path / "a" / "b" / "unpack"
    folder.mkdir(parents=True)
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


# ---- the two flavours of the FMUs, for tests that run on both (tests/fmus) --------------------

#: The fixture with each flavour's FMUs: the Python core behind the C shell's Python block
#: (fmus/shell), and the equations compiled to C (fmus/compiled, no Python at run time).
FLAVOURS = {"python": "fmu_dir", "compiled": "compiled_dir"}


@pytest.fixture(scope="session")
def compiled_dir(tmp_path_factory):
    """A folder with every FMU of the compiled flavour (`fmus.cbuild`), the paper's structure."""
    from wavecosim.fmus.build import build_fmus
    folder = tmp_path_factory.mktemp("compiled_fmus")
    build_fmus(folder, flavour="compiled")
    return folder


@pytest.fixture(scope="session")
def robot_fmus(tmp_path_factory):
    """``robot_fmus(robot, flavour="compiled")``: the folder of a default spatial robot's FMUs
    (C#2's joints its default), built once per session as ``reproduce --fmus ROOT`` lays them
    out beside ``ROOT = robot_fmus.root(flavour)`` (`fmus.build.robot_fmus`): the spatial FMU
    builds take 10-40 s each, so every module shares them."""
    from wavecosim.fmus.build import FmuSource, robot_fmus as build_robot_fmus
    from wavecosim.plant.robots import BUILTIN
    base = tmp_path_factory.mktemp("robot_fmus")
    built = {}

    def get(robot: str, flavour: str = "compiled") -> Path:
        if (robot, flavour) not in built:
            built[robot, flavour] = build_robot_fmus(
                FmuSource(str(base / flavour), flavour), robot=robot,
                c2_joints=BUILTIN[robot].c2_joints)
        return built[robot, flavour]
    get.root = lambda flavour="compiled": base / flavour
    return get


@pytest.fixture(params=list(FLAVOURS))
def flavour(request):
    """The flavour a test runs on: "python" or "compiled" (each test once per flavour)."""
    return request.param


@pytest.fixture
def flavour_dir(flavour, request):
    """The folder with the FMUs of `flavour` (``fmu_dir`` or ``compiled_dir``, built once per
    session: only the flavour asked for is built)."""
    return request.getfixturevalue(FLAVOURS[flavour])


@pytest.fixture(scope="session")
def require_win64_tool():
    """``require(tool)``: the path of a tool of the win64 build and tests (MinGW-w64, Wine). A
    missing one fails the test naming it when $CI is set (CI installs them, .ci/run), and skips
    it naming it elsewhere: never a smaller expectation that passes."""
    import os
    import shutil

    def require(tool: str) -> str:
        path = shutil.which(tool)
        if path is None:
            if os.environ.get("CI"):
                pytest.fail(f"{tool} is not installed; CI needs it (.ci/run: apt-get install "
                            f"gcc-mingw-w64-x86-64 wine wine64)")
            pytest.skip(f"{tool} is not installed (apt-get install gcc-mingw-w64-x86-64 wine "
                        f"wine64)")
        return path
    return require

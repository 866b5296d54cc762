"""Build the FMUs (FMI 2.0 co-simulation): plant, C#1, C#2, law (3), delay line, environment,
network channel.

pythonfmu writes each FMU (model description, resources, its generic binaries); then the
linux64 binary is replaced by wavecosim's one FMI shell (`fmus/shell`, compiled by
`fmus.cbuild` with the FMU's tables) over the FMU's block: the Python flavour's Python block,
which calls the core in the resources once per step, or the compiled flavour's C block (then
win64 too, and the Python leaves the resources). The shell returns fmi2Error where FMI asks
for it (pythonfmu's binary can only say fmi2Discard or fmi2Fatal). ``pythonfmu_binary=True``
keeps pythonfmu's binary (no C compiler needed).

All Python FMUs in a process share one interpreter and ``sys.modules`` with the host, so each FMU
carries the core under a package name private to its sources, ``wavecosim_<source hash>``
(``parameters``, ``plant``, ``controllers`` and the ``fmus`` shell), and a generated script
``wavecosim_<source hash>_<kind>``: an FMU built from other sources, or a host that imported
another ``wavecosim`` (or a ``plant`` of its own), never runs code that is not its own. A build
configuration in the resources fixes the structure: number of links, C#2's joints, the delay
line's width. Capability flags say the truth: no external tool,
variable communication steps (any step for the plant, whole numbers of sample periods for the
sampled blocks, refused otherwise), state get/set and serialization of the whole state.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from ..cosim.files import atomic_path
from .blocks import BLOCKS
from ..ccompile import BuildError
from .cbuild import MODEL_DIR, SHELL_DIR, compile_objects, install_compiled
from .python_fmu import BUILD_CONFIG

__all__ = ["FMUS", "FmuSpec", "build_fmus", "ensure_fmus", "fmu_paths", "source_hash",
           "structure_dir", "DEFAULT_DIR", "MissingFmuError", "BuildError", "FLAVOURS",
           "RUN_FLAVOUR", "FmuSource", "check_flavour", "robot_fmus"]

DEFAULT_DIR = Path("build") / "fmus"
_ROOT = Path(__file__).resolve().parents[1]

#: The two flavours of FMUs: ``python`` (the Python core in resources/, behind wavecosim's FMI
#: shell compiled for linux64, pythonfmu's generic binary for other platforms) and ``compiled``
#: (the equations in C behind wavecosim's shell, no Python at run time; linux64, and win64 with
#: MinGW-w64: `fmus.cbuild`).
FLAVOURS = ("python", "compiled")
#: The flavour of the FMUs the runs build for themselves (``ensure_fmus`` without a folder:
#: run, reproduce, sweep, export-ssp): on linux64 the compiled one, no Python inside and equal
#: to the Python core bit for bit on every scenario (tests/compiled), 3.5x faster a run;
#: elsewhere the Python one. ``wavecosim build`` builds the Python flavour by default, whose
#: FMUs also carry pythonfmu's binaries for other platforms.
RUN_FLAVOUR = ("compiled" if sys.platform.startswith("linux") and platform.machine() in
               ("x86_64", "AMD64") else "python")


def check_flavour(flavour: str) -> str:
    """``flavour`` if it is one of :data:`FLAVOURS`, else a ValueError naming the valid ones
    (and the new name of an old spelling)."""
    if flavour in FLAVOURS:
        return flavour
    new = {"native": "python", "pythonfmu": "python (with pythonfmu_binary)"}.get(flavour)
    raise ValueError(f"flavour = {flavour!r}: expected one of {', '.join(FLAVOURS)}"
                     + (f" ({flavour!r} is now called {new})" if new else ""))


@dataclass(frozen=True)
class FmuSource:
    """Where a run takes its FMUs from: an explicit ``folder`` (taken as given, of any flavour
    unless ``flavour`` is set: then FMUs of another flavour are refused), or, with ``folder``
    None, the managed folder of ``flavour`` (built when missing or stale). Picklable: it travels
    to a sweep's workers as a folder name does."""
    folder: str | None = None
    flavour: str | None = None

    def __post_init__(self):
        if self.flavour is not None:
            check_flavour(self.flavour)


@dataclass(frozen=True)
class FmuSpec:
    kind: str          # block kind
    file: str          # FMU file name
    class_name: str    # model class and modelIdentifier (unique per process)
    title: str


FMUS = (
    FmuSpec("plant", "plant.fmu", "WavecosimPlant", "robot plant"),
    FmuSpec("c1", "c1.fmu", "WavecosimC1", "C#1 compliance controller (Sections V/VI)"),
    FmuSpec("c2", "c2.fmu", "WavecosimC2", "C#2 wave joint controller"),
    FmuSpec("wave_port", "wave_port.fmu", "WavecosimWavePort",
            "wave port for a joint controller of the user's own"),
    FmuSpec("reference", "reference.fmu", "WavecosimReference", "reference law (3)"),
    FmuSpec("delay", "delay.fmu", "WavecosimDelay", "delay line"),
    FmuSpec("environment", "environment.fmu", "WavecosimEnvironment",
            "environment at the tip (wall, hand)"),
    FmuSpec("network", "network.fmu", "WavecosimNetwork", "network channel (one direction)"),
)

# The generated script. pythonfmu's loader looks for the literal "class X(Fmi2Slave):".
_TEMPLATE = '''"""wavecosim FMU: {title}. Generated by fmus/build.py; the model is in fmus/blocks.py."""
from pythonfmu import Fmi2Slave
from {package}.fmus.python_fmu import BlockShell


class {class_name}(Fmi2Slave):
    author = "wavecosim"
    description = {description!r}
    version = {version!r}

    def __init__(self, **kwargs):
        kwargs.pop("logging_on", None)   # passed by wavecosim's binary; logging is filtered there
        super().__init__(**kwargs)
        self.shell = BlockShell(self, {kind!r})
        # the calls of every step go straight to the shell (one Python frame less each)
        self.do_step = self.shell.do_step
        self.get_real = self.shell.get_real
        self.set_real = self.shell.set_real

    def to_xml(self, model_options=dict()):
        return self.shell.to_xml(super().to_xml(model_options))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.shell.setup_experiment(start_time)

    def exit_initialization_mode(self):
        self.shell.exit_initialization_mode()

    def do_step(self, current_time, step_size):
        return self.shell.do_step(current_time, step_size)

    def get_real(self, vrs):
        return self.shell.get_real(vrs)

    def set_real(self, vrs, values):
        self.shell.set_real(vrs, values)

    def _get_fmu_state(self):
        return self.shell.get_state()

    def _set_fmu_state(self, state):
        self.shell.set_state(state)
'''


class MissingFmuError(FileNotFoundError):
    """An FMU the run needs is not where it was asked for."""


#: What an FMU carries of the package: (folder, file names or None for every module).
_SOURCES = [("", ("parameters.py",)), ("plant", None), ("plant/robots", ("__init__.py",)),
            ("controllers", None),
            ("fmus", ("__init__.py", "block.py", "blocks.py", "layout.py", "network_block.py", "python_fmu.py",
                       "signals.py"))]

#: The ``__init__`` of the private copy (the package's own one is not carried).
_PRIVATE_INIT = '''"""wavecosim's core, private to the FMU that carries it (built from sources {hash})."""
'''


def _source_files() -> list[Path]:
    """The package's files an FMU carries, in a fixed order."""
    files = []
    for pkg, names in _SOURCES:
        folder = _ROOT / pkg
        files += [folder / n for n in names] if names else sorted(folder.glob("*.py"))
    return files


def private_package(digest: str | None = None) -> str:
    """The name the FMUs built from these sources carry the core under."""
    return f"wavecosim_{digest or source_hash()}"


def _copy_core(dest: Path, package: str) -> Path:
    """Copy the core into ``dest/<package>``, the FMU's private package; return that folder."""
    root = dest / package
    root.mkdir()
    (root / "__init__.py").write_text(_PRIVATE_INIT.format(hash=package.split("_", 1)[1]))
    for f in _source_files():
        target = root / f.relative_to(_ROOT)
        target.parent.mkdir(exist_ok=True)
        shutil.copy2(f, target)
    return root


def source_hash(robot: str = "", tip: str = "tip") -> str:
    """Hash of everything that goes into an FMU: a built FMU with another hash is stale. A
    spatial robot's FMUs hash its model file too (an edited file makes them stale)."""
    h = hashlib.sha256(_TEMPLATE.encode() + _PRIVATE_INIT.encode())
    c_files = sorted(SHELL_DIR.glob("*.[ch]")) + sorted(MODEL_DIR.glob("*.[ch]"))
    for f in _source_files() + c_files:
        h.update(f.relative_to(_ROOT).as_posix().encode())
        h.update(f.read_bytes())
    if robot:
        model = Path(_robot(robot, tip).source)
        h.update(b"robot\0" + model.name.encode() + b"\0" + tip.encode() + b"\0")
        h.update(model.read_bytes())
    return h.hexdigest()[:16]


def _robot(robot: str, tip: str):
    """The :class:`plant.robot.RobotInfo` of a spatial robot (a built-in name or a model file)."""
    from ..plant.robot import robot_info
    return robot_info({"robot": str(robot), "tip": tip})


def robot_source(robot: str) -> str:
    """What names a spatial robot in a build configuration: a built-in robot's name, else the
    model file's absolute path."""
    from ..plant.robots import BUILTIN
    robot = str(robot)
    return robot if robot in BUILTIN else str(Path(robot).resolve())


def _builtin(robot: str) -> bool:
    from ..plant.robots import BUILTIN
    return str(robot) in BUILTIN


def spatial_joints(robot: str, tip: str, c2_joints) -> tuple[int, ...]:
    """C#2's joints of a spatial robot as numbers from 1 (given as names or numbers)."""
    from ..plant.robot import joint_numbers
    return tuple(int(j) for j in joint_numbers(tuple(c2_joints), _robot(robot, tip).joint_names))


def structure_dir(n_links: int = 3, c2_joints: Sequence[int] = (1,), root=DEFAULT_DIR, *,
                  robot: str = "", tip: str = "tip") -> Path:
    """Default folder of the FMUs for a structure: ``build/fmus`` for the paper's robot;
    ``<root>-<robot>-<tip>-c2_<joints>`` for a spatial robot (a model file: its stem and a
    hash of its path)."""
    joints = "_".join(map(str, c2_joints))
    if robot:
        source = robot_source(robot)
        label = source if _builtin(source) else (
            f"{Path(source).stem}-{hashlib.sha256(source.encode()).hexdigest()[:8]}")
        return Path(f"{root}-{label}-{tip}-c2_{joints}")
    if n_links == 3 and tuple(c2_joints) == (1,):
        return Path(root)
    return Path(f"{root}-{n_links}links-c2_{joints}")


def read_config(path: str | Path) -> dict:
    """The build configuration stored in an FMU (read once per file version and process:
    every run checks its FMUs' configurations; a fresh dict each call)."""
    stat = os.stat(path)
    return json.loads(_config_text(str(Path(path).resolve()),
                                   (stat.st_ino, stat.st_size, stat.st_mtime_ns)))


@functools.lru_cache(maxsize=64)
def _config_text(path: str, version: tuple) -> bytes:
    """The configuration's JSON in the FMU at ``path`` (``version`` only keys the cache)."""
    with zipfile.ZipFile(path) as z:
        return z.read(f"resources/{BUILD_CONFIG}")


def ensure_fmus(out: str | Path | FmuSource | None = None, *, n_links: int = 3,
                c2_joints: Sequence[int] = (1,), kinds: Sequence[str] | None = None,
                robot: str = "", tip: str = "tip") -> dict[str, Path]:
    """Paths of FMUs for this structure, building them first when needed.

    With ``out`` None (or an :class:`FmuSource` without a folder), the managed folder of the
    structure and flavour (:data:`RUN_FLAVOUR` unless the source names one) is used and
    (re)built when an FMU is missing, stale (built from other sources), of another structure
    or of another flavour. An explicit folder is taken as given: a missing FMU there raises
    :class:`MissingFmuError` naming the command that builds it, and so does an FMU of another
    flavour than the source asks for. ``kinds`` (default: every kind) are the FMUs checked and
    returned (a scenario's component checks its own FMU, not the seven); a rebuild builds them
    all. A spatial robot (``robot``: a built-in name or a model file; ``tip``; ``c2_joints`` as
    names or numbers) is part of the structure (``n_links`` is then its joint count), and its
    model file part of the source hash.
    """
    source = out if isinstance(out, FmuSource) else FmuSource(
        None if out is None else str(out), None)
    explicit = source.folder is not None
    flavour = source.flavour or (None if explicit else RUN_FLAVOUR)
    if robot:
        c2_joints = spatial_joints(robot, tip, c2_joints)
        n_links = _robot(robot, tip).n
    out = (Path(source.folder) if explicit else
           structure_dir(n_links, c2_joints, root=managed_root(flavour), robot=robot, tip=tip))
    paths = fmu_paths(out)
    if kinds is not None:
        paths = {kind: paths[kind] for kind in kinds}
    want = {"n_links": n_links, "c2_joints": list(c2_joints),
            "robot_source": robot_source(robot) if robot else None,
            "tip": tip if robot else None}
    if flavour is not None:
        want["flavour"] = flavour
    rebuild = lambda: _kinds(build_fmus(out, n_links=n_links, c2_joints=c2_joints,  # noqa: E731
                                        flavour=flavour, robot=robot, tip=tip), kinds)
    for kind, path in paths.items():
        if not path.is_file():
            if explicit:
                raise MissingFmuError(
                    f"FMU {path} not found: build the FMUs with `wavecosim build --out {out}"
                    + (f" --robot {robot} --tip {tip} --c2-joints "
                       f"{','.join(map(str, c2_joints))}" if robot else "")
                    + (f" --flavour {flavour}`" if flavour else "`"))
            return rebuild()
        config = read_config(path)
        if any(config.get(k) != v for k, v in want.items()):
            if not explicit:
                return rebuild()
            if config.get("flavour") != want.get("flavour", config.get("flavour")):
                raise MissingFmuError(
                    f"FMU {path} is of the {config.get('flavour')} flavour, the run asks for "
                    f"--flavour {flavour}: build them with `wavecosim build --out {out} "
                    f"--flavour {flavour}`, or leave out --fmus")
            if want["robot_source"] or config.get("robot_source"):
                raise MissingFmuError(
                    f"FMU {path} was built for "
                    + (f"the robot {config.get('robot_source')!r} (tip {config.get('tip')!r})"
                       if config.get("robot_source") else "the planar arm")
                    + f" and C#2 joints {config.get('c2_joints')}, the run needs "
                    + (f"the robot {want['robot_source']!r} (tip {tip!r})" if robot
                       else "the planar arm") + f" and {list(c2_joints)}: build them with "
                    f"`wavecosim build --out {out}"
                    + (f" --robot {robot} --tip {tip} --c2-joints "
                       f"{','.join(map(str, c2_joints))}`" if robot else "`"))
            raise MissingFmuError(
                f"FMU {path} was built for {config.get('n_links')} links and C#2 joints "
                f"{config.get('c2_joints')}, the run needs {n_links} and {list(c2_joints)}")
        if not explicit and config.get("source_hash") != source_hash(robot, tip):
            return rebuild()
    return paths


def robot_fmus(source: str | Path | FmuSource | None, *, robot: str, tip: str = "tip",
               c2_joints: Sequence = ()) -> Path:
    """The folder of a spatial robot's FMUs for a command that runs several structures at once
    (``reproduce``), built first when needed: with ``source`` naming a folder DIR (the paper's
    robot's FMUs), beside it in ``structure_dir(root=DIR, robot=...)``, of the source's flavour,
    else of the flavour of the FMUs in DIR, else :data:`RUN_FLAVOUR`; (re)built there when
    missing, stale or of another structure or flavour. Without a folder: the managed folder of
    the source's flavour (:func:`ensure_fmus`)."""
    src = source if isinstance(source, FmuSource) else FmuSource(
        None if source is None else str(source), None)
    if src.folder is None:
        return ensure_fmus(src, robot=robot, tip=tip, c2_joints=c2_joints)["plant"].parent
    flavour = src.flavour
    if flavour is None:
        plant = fmu_paths(src.folder)["plant"]
        flavour = (read_config(plant).get("flavour") if plant.is_file() else None) or RUN_FLAVOUR
    joints = spatial_joints(robot, tip, c2_joints)
    out = structure_dir(_robot(robot, tip).n, joints, root=src.folder, robot=robot, tip=tip)
    want = {"c2_joints": list(joints), "robot_source": robot_source(robot), "tip": tip,
            "flavour": flavour, "source_hash": source_hash(robot, tip)}
    paths = fmu_paths(out)
    if not all(p.is_file() and all(read_config(p).get(k) == v for k, v in want.items())
               for p in paths.values()):
        build_fmus(out, n_links=_robot(robot, tip).n, c2_joints=joints, flavour=flavour,
                   robot=robot, tip=tip)
    return out


def managed_root(flavour: str) -> Path:
    """The managed folder of a flavour's FMUs for the paper's robot: :data:`DEFAULT_DIR` for
    :data:`RUN_FLAVOUR`, ``build/fmus-<flavour>`` for the other."""
    return DEFAULT_DIR if flavour == RUN_FLAVOUR else Path(f"{DEFAULT_DIR}-{flavour}")


def _kinds(paths: dict[str, Path], kinds: Sequence[str] | None) -> dict[str, Path]:
    return paths if kinds is None else {kind: paths[kind] for kind in kinds}


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("wavecosim")
    except Exception:  # not installed: running from a source tree
        return "0+source"


def fmu_paths(out: str | Path = DEFAULT_DIR) -> dict[str, Path]:
    """Where each FMU is (or will be) in ``out``, by block kind."""
    return {spec.kind: Path(out) / spec.file for spec in FMUS}


def build_fmus(out: str | Path = DEFAULT_DIR, *, n_links: int = 3,
               c2_joints: Sequence[int] = (1,), delay_size: int = 1,
               kinds: Sequence[str] | None = None, flavour: str = "python",
               pythonfmu_binary: bool = False, robot: str = "", tip: str = "tip"
               ) -> dict[str, Path]:
    """Build the FMUs into ``out`` and return their paths by kind.

    Parameters
    ----------
    n_links : int
        Number of links of the arm (fixed in the FMUs' interfaces).
    c2_joints : sequence of int
        Joints driven by C#2 (1 = base), fixed in C#1's and C#2's interfaces.
    delay_size : int
        Number of signals through the delay-line FMU.
    kinds : sequence of str, optional
        Build only these block kinds.
    flavour : {"python", "compiled"}
        ``python``: the Python core behind wavecosim's FMI shell (linux64, compiled here; needs
        a C compiler and the Python headers); ``compiled``: the equations in C, no Python at run
        time (linux64, and win64 when MinGW-w64 is installed; needs a C compiler).
    pythonfmu_binary : bool
        Python flavour only: keep pythonfmu's generic binary for linux64 too (no C compiler
        needed; failures are then reported as fmi2Discard or fmi2Fatal, not fmi2Error).
    robot, tip : str
        A spatial robot (a built-in name or an MJCF/URDF file) and its task frame: the FMUs
        carry its compiled model (an MJB file in resources, meshes included) and are sized from
        it (``n_links`` is ignored: the robot's joints; ``c2_joints`` names or numbers). The
        compiled flavour links MuJoCo and carries its library (linux64 only).
    """
    if robot:
        c2_joints = spatial_joints(robot, tip, c2_joints)
        n_links = _robot(robot, tip).n
    if n_links < 1:
        raise ValueError(f"n_links = {n_links}: expected at least 1")
    check_flavour(flavour)
    if pythonfmu_binary and flavour != "python":
        raise ValueError("pythonfmu_binary applies to the python flavour only (the compiled "
                         "flavour's binary is the compiled model)")
    binary = "pythonfmu" if pythonfmu_binary else "wavecosim"
    config = _config(n_links, c2_joints, delay_size, flavour, binary, robot, tip)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="wavecosim_build_") as tmp:
        tmp = Path(tmp)
        package = private_package(config["source_hash"])
        (tmp / BUILD_CONFIG).write_text(json.dumps(config, indent=1))
        files = [_copy_core(tmp, package), tmp / BUILD_CONFIG]
        if robot:
            from ..plant.spatial import SpatialRobot
            SpatialRobot(robot, tip=tip).save_model(tmp / config["robot"])
            files.append(tmp / config["robot"])
        specs = [spec for spec in FMUS if kinds is None or spec.kind in kinds]
        objects = None
        if binary == "wavecosim":
            objects = compile_objects(tmp / "objects", [spec.kind for spec in specs], flavour,
                                      spatial=bool(robot))
        return {spec.kind: _build_fmu(spec, out, tmp, package, files, config, objects)
                for spec in specs}


def _config(n_links: int, c2_joints: Sequence[int], delay_size: int, flavour: str,
            binary: str, robot: str = "", tip: str = "tip") -> dict:
    """The build configuration an FMU carries: its structure, the defaults sized for it, the
    sources it was built from and its binary. A spatial robot's: ``robot`` (its MJB file,
    relative to the resources), ``tip``, ``robot_source`` (the built-in name or the model
    file it was built from) and the robot's own defaults (start, D_q, armature: a model
    file's armature is the file's)."""
    from ..plant import ARM_PARAMETERS

    defaults = {}
    spatial = {}
    if robot:
        info = _robot(robot, tip)
        own = dict(info.defaults)
        defaults = {"q0": list(own.get("q0", [0.0] * info.n))}
        if "D_q" in own:
            defaults["D_q"] = list(own["D_q"])
        if "armature" in own:
            defaults["armature"] = list(own["armature"])
        else:
            from ..plant.spatial import SpatialRobot
            defaults["armature"] = list(SpatialRobot(robot, tip=tip).armature)
        source = robot_source(robot)
        name = source if _builtin(source) else Path(source).stem
        spatial = {"robot": f"{name}.mjb", "tip": tip, "robot_source": source}
    elif n_links != 3:
        base = ARM_PARAMETERS.defaults()
        defaults = {"l": [base["l"][0]] * n_links, "m": [base["m"][0]] * n_links,
                    "q0": [0.2] * n_links}
    # the network FMU carries any group of one scenario's delayed signals: at most the angles and
    # rates of every joint (law (3)); the wave loop uses |C#2| of them, the rest stay 0
    return {"n_links": n_links, "c2_joints": list(c2_joints), "delay_size": int(delay_size),
            "network_size": 2 * n_links, **spatial,
            "defaults": defaults, "source_hash": source_hash(robot, tip), "flavour": flavour,
            "binary": binary}


def _description(spec: FmuSpec, config: dict) -> str:
    """The model description's ``description``: what the FMU is and what it needs to run."""
    structure = (f"the spatial robot {Path(config['robot_source']).name} ({config['n_links']} "
                 f"joints, its model in resources/{config['robot']}), tip {config['tip']!r}"
                 if config.get("robot") else f"{config['n_links']} links")
    compiled = ("Compiled C (the equations of the Python core, operation for operation) over "
                "MuJoCo (its libmujoco beside the model library), for linux64 only: runs in any "
                "FMI host, no Python needed." if config.get("robot") else
                "Compiled C (the equations of the Python core, operation for operation), for "
                "the platforms under binaries/ (linux64, and win64 when built with MinGW-w64): "
                "runs in any FMI host, no Python needed.")
    return (f"wavecosim {spec.title}: {BLOCKS[spec.kind].description} "
            f"Structure: {structure}, C#2 joints {config['c2_joints']}"
            + (f", {config[spec.kind + '_size']} signals" if spec.kind in ("delay", "network")
               else "")
            + (". " + compiled
               if config["flavour"] == "compiled" else
               (". linux64: runs in any FMI host (the host's Python, else an "
                "embedded libpython >= 3.11); win64: in a host with Python >= 3.11"
                if config["binary"] == "wavecosim" else
                ". Runs in any host that provides Python >= 3.11")
               + (" (with the mujoco package)" if config.get("robot") else
                  " (standard library only)") + "; the core travels in resources/."))


def _build_fmu(spec: FmuSpec, out: Path, tmp: Path, package: str, files: list[Path],
               config: dict, objects=None) -> Path:
    """Build one FMU into ``out`` (atomically: never a half-written FMU under its name)."""
    module = f"{package}_{spec.kind}"
    script = tmp / f"{module}.py"
    script.write_text(_TEMPLATE.format(title=spec.title, class_name=spec.class_name,
                                       description=_description(spec, config),
                                       version=_version(), kind=spec.kind, package=package))
    target = out / spec.file
    with atomic_path(target, suffix=".fmu") as building:
        _build_one(script, building, files)
        if config["flavour"] == "compiled":
            install_compiled(building, spec.kind, spec.class_name, tmp, objects, config)
        elif config["binary"] == "wavecosim":
            install_compiled(building, spec.kind, spec.class_name, tmp, objects, config,
                             python_module=f"{package}.fmus.python_fmu")
    return target


def _build_one(script: Path, dest: Path, project_files: list[Path]) -> None:
    """pythonfmu's build of one FMU, with the capability flags that are true of it."""
    from pythonfmu import FmuBuilder  # build-time only

    FmuBuilder.build_FMU(
        script, dest=dest,
        project_files=project_files,
        needsExecutionTool=False,
        canHandleVariableCommunicationStepSize=True,
        canGetAndSetFMUstate=True,
        canSerializeFMUstate=True,
        canBeInstantiatedOnlyOncePerProcess=False)

"""The compiled flavour of the FMUs (issue 18): the block's equations in C behind wavecosim's FMI
shell for compiled blocks (`fmus/compiled/fmi2model.c`), no Python at run time.

pythonfmu still writes each FMU first (`fmus.build`), so that the model description, its
variables, parameters, units and start values have one source: the blocks of `fmus.blocks`
behind `fmus.python_fmu`. Then this module

* generates the FMU's tables (``wc_fmu_tables.c``) from that model description (the variables
  by value reference) and from the Parameter objects of `fmus.blocks.BLOCK_PARAMETERS` (the
  ranges, units, documentation and the range texts the messages quote), never hand-copied;
* compiles the shell, the block's adapter and the C ports of `plant/` and `controllers/` with
  ``-O2 -ffp-contract=off`` (no contraction into fused multiply-adds, no fast-math: the
  arithmetic is the Python's, operation for operation);
* replaces the FMU's binaries by that linux64 library and removes the Python model code from
  its resources (only the build configuration stays).
"""

from __future__ import annotations

import json
import os
import sysconfig
import shutil
import zipfile
from pathlib import Path
from typing import Sequence
from xml.etree import ElementTree

from .. import ccompile
from ..ccompile import BuildError
from ..cosim.files import atomic_path
from .blocks import BLOCK_PARAMETERS, BLOCKS
from .python_fmu import BUILD_CONFIG

__all__ = ["LAYOUT_HEADER", "layout_header", "write_layout_header", "BLOCK_SOURCES", "MODEL_DIR", "BuildError", "compile_objects", "install_compiled",
           "tables_source", "CFLAGS"]


MODEL_DIR = Path(__file__).resolve().parent / "compiled"
SHELL_DIR = MODEL_DIR.parent / "shell"

#: The adapter of each block kind (the C port of its class in fmus/blocks.py).
BLOCK_SOURCES = {"plant": "plant_block.c", "c1": "c1_block.c", "c2": "c2_block.c",
                 "wave_port": "wave_port_block.c",
                 "reference": "reference_block.c", "delay": "delay_block.c",
                 "environment": "environment_block.c", "network": "network_block.c"}

#: The FMI shell's C files (fmus/shell) every FMU links.
SHELL_SOURCES = ("fmi2model.c", "fmi2instance.c", "fmi2state.c", "fmi2fmustate.c", "wc_check.c",
                 "wc_params.c", "block_state.c")

#: The Python flavour's own C files (fmus/shell): the Python block and the embedding.
PYTHON_SOURCES = ("python_block.c", "embed.c")

#: Every C file of an FMU: the project's flags (`wavecosim.ccompile`: the Python's arithmetic,
#: warnings as errors) and what a library of one FMU adds (only the FMI functions exported,
#: unused code dropped at the link).
CFLAGS = [*ccompile.CFLAGS, "-fPIC", "-fvisibility=hidden", "-ffunction-sections",
          "-fdata-sections"]

#: The kinds that take a spatial robot's model (the string parameter ``robot``, the MJB file
#: relative to the resources, which the blocks' create_hosted resolve), and its ``tip``.
ROBOT_KINDS = ("plant", "c1", "c2", "wave_port", "reference", "environment")
TIP_KINDS = ("plant", "c1", "c2", "wave_port", "reference")

_KIND_CODES = {"real": "r", "int": "i", "vector": "v", "choice": "c", "text": "t"}


#: The cross compiler of the win64 binary (MinGW-w64; Debian: gcc-mingw-w64-x86-64), and what
#: differs from the linux64 flags: no -fPIC or visibility (a DLL exports what is marked
#: __declspec(dllexport), see fmi2_types.h), MinGW's own C99 printf (the Microsoft runtime's has
#: no %zu and writes exponents with three digits: the logged messages and the JSON state must
#: read as on linux64), libgcc linked in (a user's Windows has no libgcc DLL).
WIN64_CC = "x86_64-w64-mingw32-gcc"
WIN64_CFLAGS = [f for f in CFLAGS if f not in ("-fPIC", "-fvisibility=hidden")] + [
    "-D__USE_MINGW_ANSI_STDIO=1"]
WIN64_LDFLAGS = ["-static-libgcc", "-s"]


def _compiler():
    return ccompile.compiler(
        "the FMUs' binaries are built from C sources; install gcc, or build with --flavour "
        "python --pythonfmu-binary (pythonfmu's binary: failures are reported as fmi2Discard "
        "or fmi2Fatal instead of fmi2Error)")


def platforms() -> dict[str, tuple[str, list[str], list[str], str]]:
    """The platforms the compiled FMUs get a binary for: (compiler, compile flags, link flags,
    binary suffix) by FMI platform name. linux64 always; win64 when the MinGW-w64 cross
    compiler is installed (``$WAVECOSIM_WIN64_CC`` names another; set it empty to leave win64
    out)."""
    out = {"linux64": (_compiler(), CFLAGS, [], ".so")}
    cross = os.environ.get("WAVECOSIM_WIN64_CC", WIN64_CC)
    if cross and shutil.which(cross):
        out["win64"] = (cross, WIN64_CFLAGS, WIN64_LDFLAGS, ".dll")
    return out


_run = ccompile.run


def mujoco_library() -> tuple[Path, Path]:
    """MuJoCo's headers folder and shared library, from the installed ``mujoco`` package (the
    very libmujoco the Python core runs on: the compiled spatial robot equals it bit for bit)."""
    try:
        import mujoco
    except ImportError as exc:
        raise BuildError(f"a spatial robot's compiled FMUs need the mujoco package ({exc})"
                         ) from None
    folder = Path(mujoco.__file__).resolve().parent
    libs = sorted(folder.glob("libmujoco.so.*"))
    if not libs or not (folder / "include" / "mujoco" / "mujoco.h").is_file():
        raise BuildError(f"MuJoCo's library or headers not found in {folder} (expected "
                         f"libmujoco.so.<version> and include/mujoco/mujoco.h)")
    return folder / "include", libs[0]


def _spatial_platforms(targets: dict) -> dict:
    """A spatial robot's compiled FMUs: linux64 only (MuJoCo's library is the linux64 one of
    the Python package); a win64 build asked for by $WAVECOSIM_WIN64_CC is refused."""
    if os.environ.get("WAVECOSIM_WIN64_CC"):
        raise BuildError("a spatial robot's compiled FMUs are built for linux64 only (they link "
                         "the linux64 libmujoco of the mujoco package): unset "
                         "WAVECOSIM_WIN64_CC, or build the planar FMUs for win64")
    return {"linux64": targets["linux64"]}


def compile_objects(dest: Path, kinds: Sequence[str], flavour: str = "compiled",
                    spatial: bool = False) -> dict[str, list[Path]]:
    """Compile the C parts of a flavour once per platform into ``dest/<platform>``: the shell
    (fmus/shell: the FMI functions, the checks, the FMU state) and the compiled model
    (fmus/compiled: the blocks and the C ports of the core), and for the Python flavour the
    Python block and the embedding (fmus/shell/python_block.c, embed.c; linux64 only, against
    this Python's headers). One set of flags (:data:`CFLAGS`, warnings as errors).
    BuildError if a kind has no compiled block yet. ``spatial`` (the compiled flavour of a
    spatial robot): with MuJoCo (``-DWC_MUJOCO`` and its headers), linux64 only."""
    if flavour == "compiled":
        missing = [k for k in kinds if not (MODEL_DIR / BLOCK_SOURCES[k]).is_file()]
        if missing:
            raise BuildError("no compiled block for " + ", ".join(missing) + " (expected "
                             + ", ".join(f"fmus/compiled/{BLOCK_SOURCES[k]}" for k in missing)
                             + "): build that kind with --flavour python")
    sources = [SHELL_DIR / s for s in SHELL_SOURCES] + sorted(MODEL_DIR.glob("*.c"))
    extra: list[str] = []
    hint = ""
    targets = platforms()
    if flavour == "python":
        include, libpython = _python_build_info()
        sources += [SHELL_DIR / s for s in PYTHON_SOURCES]
        extra = [f"-I{include}", f"-DWAVECOSIM_LIBPYTHON={json.dumps(libpython)}"]
        targets = {"linux64": targets["linux64"]}
        hint = ("; install gcc, or build with --flavour python --pythonfmu-binary (pythonfmu's "
                "binary: failures are reported as fmi2Discard or fmi2Fatal instead of fmi2Error)")
    elif spatial:
        include, _ = mujoco_library()
        extra = ["-DWC_MUJOCO", f"-I{include}"]
        targets = _spatial_platforms(targets)
    objects: dict[str, list[Path]] = {}
    for platform, (cc, flags, _, _) in targets.items():
        folder = dest / platform
        folder.mkdir(parents=True, exist_ok=True)
        objects[platform] = []
        for source in sources:
            obj = folder / (source.stem + ".o")
            _run([cc, *flags, *extra, f"-I{MODEL_DIR}", f"-I{SHELL_DIR}", "-c", str(source),
                  "-o", str(obj)], f"fmus/{source.parent.name}/{source.name} for {platform}",
                 hint)
            objects[platform].append(obj)
    return objects


def _python_build_info() -> tuple[str, str]:
    """The Python headers to compile the Python block against, and the libpython a host
    without Python loads."""
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").is_file():
        raise BuildError(f"Python.h not found in {include}: install the Python development "
                         "headers (Debian: python3-dev), or build with --flavour python "
                         "--pythonfmu-binary")
    libpython = ""
    if sysconfig.get_config_var("Py_ENABLE_SHARED"):
        name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
        libdir = sysconfig.get_config_var("LIBDIR") or ""
        if name and (Path(libdir) / name).is_file():
            libpython = str(Path(libdir) / name)
    return include, libpython


# -- the generated tables ----------------------------------------------------------------

def _c_string(text: str | None) -> str:
    if text is None:
        return "NULL"
    out = []
    for byte in text.encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= byte < 127 and ch != "?":   # no trigraphs
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def _c_double(x: float) -> str:
    return float(x).hex()


def _variables(md: ElementTree.Element) -> list[tuple[str, str, str, str | None]]:
    """(name, type code, causality code, start text) by value reference."""
    out = []
    for vr, sv in enumerate(md.find("ModelVariables")):
        assert int(sv.get("valueReference")) == vr, "value references must be 0, 1, 2, ..."
        (value,) = list(sv)
        out.append((sv.get("name"), value.tag[0], sv.get("causality")[0], value.get("start")))
    return out


def tables_source(md_text: bytes | str, kind: str, config: dict, class_name: str,
                  python_module: str | None = None) -> str:
    """The C source of one FMU's tables (the struct ``wc_fmu_model`` of wc_fmu.h)."""
    md = ElementTree.fromstring(md_text)
    variables = _variables(md)
    causalities = "".join(c for _, _, c, _ in variables)
    n_params = causalities.count("p")
    n_in, n_out = causalities.count("i"), causalities.count("o")
    if causalities != "p" * n_params + "i" * n_in + "o" * n_out:
        raise ValueError(f"{class_name}: expected parameters, then inputs, then outputs "
                         f"(causalities {causalities})")
    vr_of = {name: vr for vr, (name, *_) in enumerate(variables)}
    lines = ['/* Generated by fmus/cbuild.py for ' + class_name + ': do not edit. */',
             '#include "wc_fmu.h"', '', "static const wc_variable variables[] = {"]
    for name, type_, causality, start in variables:
        real = _c_double(float(start)) if type_ == "R" and start is not None else "0.0"
        integer = int(start) if type_ == "I" and start is not None else 0
        string = _c_string(start if type_ == "S" else None)
        lines.append(f"    {{{_c_string(name)}, '{type_}', '{causality}', {real}, {integer}, "
                     f"{string}}},")
    lines.append("};")
    declared = []
    from .block import block_parameters
    taken = set(block_parameters(BLOCKS[kind], {"robot": config.get("robot", "")}))
    for spec in BLOCK_PARAMETERS:
        if spec.name not in taken:
            continue
        vector = f"{spec.name}[1]" in vr_of        # a vector, or a "joints" one per joint
        if vector:
            first = vr_of[f"{spec.name}[1]"]
            size = sum(1 for n in vr_of if n.startswith(spec.name + "["))
        else:
            first, size = vr_of[spec.name], 1
        code = _KIND_CODES["vector" if vector else "real"] if spec.kind == "joints" \
            else _KIND_CODES[spec.kind]
        choices = "NULL"
        if spec.kind == "choice":
            choices = f"choices_{spec.name}"
            lines.append(f"static const char *const {choices}[] = {{"
                         + ", ".join(_c_string(c) for c in spec.choices) + "};")
        owner = "plant" if spec.name == "l" else BLOCK_PARAMETERS.owner   # as resolve() checks
        declared.append(
            f"    {{{_c_string(spec.name)}, {_c_string(owner)}, {_c_string(spec.doc)}, "
            f"{_c_string(spec.unit)}, {_c_string(spec.range_text())}, "
            f"'{code}', {first}, {size}, {int(spec.low is not None)}, "
            f"{int(spec.high is not None)}, {int(spec.low_open)}, {int(spec.high_open)}, "
            f"{_c_double(spec.low or 0.0)}, {_c_double(spec.high or 0.0)}, {choices}, "
            f"{len(spec.choices)}}},")
    lines += ["static const wc_declared declared[] = {", *declared, "};"]
    joints = config["c2_joints"]
    lines.append("static const int c2_joints[] = {" + ", ".join(map(str, joints)) + "};")
    d = {p.name: p.default for p in BLOCK_PARAMETERS}
    robot = config.get("robot") or ""
    # the defaults of what a block does not take: a spatial robot's wall is 3-D (fmus/block.py)
    normal = [-1.0, 0.0, 0.0] if robot else list(d["wall_normal"])
    cross = ", ".join(_c_double(x) for x in (d["T_d"], d["dt"], *normal, *[0.0] * (3 - len(normal))))
    lines += [
        "const wc_model wc_fmu_model = {",
        f"    .guid = {_c_string(md.get('guid'))}, .model_identifier = {_c_string(class_name)},",
        f"    .kind = {_c_string(kind)}, .block_type = &wc_"
        f"{'python' if python_module else kind}_type,",
        f"    .variables = variables, .n_variables = {len(variables)}, .n_params = {n_params},",
        f"    .in0 = {n_params}, .n_in = {n_in}, .out0 = {n_params + n_in}, .n_out = {n_out},",
        f"    .declared = declared, .n_declared = {len(declared)},",
        f"    .cross_defaults = {{{cross}}}, .wall_dim = {len(normal)},",
        f"    .robot = {_c_string(robot if kind in ROBOT_KINDS else '')}, "
        f".tip = {_c_string(config.get('tip', 'tip') if robot and kind in TIP_KINDS else '')},",
        f"    .n_links = {config['n_links']}, .n_c2 = {len(joints)}, "
        f".delay_size = {config['delay_size']}, .network_size = {config.get('network_size', 0)},",
        "    .c2_joints = c2_joints,",
        f"    .python_module = {_c_string(python_module)},",
        "};", ""]
    return "\n".join(lines)


def _link(platform: str, dest: Path, tables: Path, objects: Sequence[Path], what: str,
          libs: Sequence[str] = ()) -> None:
    # "$ORIGIN" reaches the linker as written (no shell between)
    cc, flags, ldflags, _ = platforms()[platform]
    _run([cc, "-shared", *flags, f"-I{MODEL_DIR}", f"-I{SHELL_DIR}", "-Wl,--no-undefined",
          "-Wl,--gc-sections", *ldflags, "-o", str(dest), str(tables), *map(str, objects), "-lm",
          *libs], f"{what} for {platform}")


def _needs(library: Path, name: str) -> bool:
    """Whether the ELF ``library`` names ``name`` among its needed libraries (DT_NEEDED)."""
    import subprocess
    try:
        done = subprocess.run(["readelf", "-d", str(library)], capture_output=True, text=True)
    except OSError:
        return True         # no readelf: carry it
    return done.returncode != 0 or f"[{name}]" in done.stdout


def install_compiled(fmu: Path, kind: str, class_name: str, build_dir: Path,
                     objects: dict[str, Sequence[Path]], config: dict,
                     python_module: str | None = None) -> None:
    """Put wavecosim's FMI shell into the pythonfmu-built ``fmu``, one library per platform of
    ``objects``.

    Compiled flavour (``python_module`` None): the shell over the compiled block of ``kind``
    (linux64, and win64 when cross-compiled) is the only binary, and the resources are reduced
    to the build configuration. Python flavour: the shell over the Python block, which calls
    the core in the resources (module ``python_module``), replaces pythonfmu's linux64 binary;
    the resources and the other platforms' binaries stay.
    """
    with zipfile.ZipFile(fmu) as z:
        entries = [(info, z.read(info)) for info in z.infolist()]
    md_text = next(data for info, data in entries if info.filename == "modelDescription.xml")
    tables = build_dir / f"{class_name}_tables.c"
    tables.write_text(tables_source(md_text, kind, config, class_name, python_module))
    binaries = {}
    libs = ["-ldl", "-lpthread"] if python_module else []
    mujoco_lib = None
    if config.get("robot") and not python_module:
        # MuJoCo beside the model library, found there ($ORIGIN); only the robot's kinds need it
        _, mujoco_lib = mujoco_library()
        libs = ["-Wl,--as-needed", f"-L{mujoco_lib.parent}", f"-l:{mujoco_lib.name}",
                "-Wl,-rpath,$ORIGIN"]
    for platform, objs in objects.items():
        suffix = platforms()[platform][3]
        binaries[platform] = build_dir / platform / f"{class_name}{suffix}"
        binaries[platform].parent.mkdir(parents=True, exist_ok=True)
        _link(platform, binaries[platform], tables, objs,
              f"the {'Python' if python_module else 'compiled'} FMU {class_name}", libs)
    names = {f"binaries/{platform}/{binary.name}" for platform, binary in binaries.items()}
    keep = {"modelDescription.xml", f"resources/{BUILD_CONFIG}"}
    if config.get("robot"):
        keep.add(f"resources/{config['robot']}")      # the robot's model (MJB)
    with atomic_path(fmu, suffix=".fmu") as rebuilt, \
            zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in entries:
            if (info.filename in keep if not python_module else info.filename not in names):
                z.writestr(info, data)
        for platform, binary in binaries.items():    # stored: unpacking it is a copy
            z.write(binary, f"binaries/{platform}/{binary.name}", zipfile.ZIP_STORED)
        if mujoco_lib is not None and _needs(binaries["linux64"], mujoco_lib.name):
            z.write(mujoco_lib, f"binaries/linux64/{mujoco_lib.name}", zipfile.ZIP_DEFLATED)


# -- the blocks' layout in C ---------------------------------------------------------------

#: The compiled blocks' offsets and sizes, generated from the blocks' declarations.
LAYOUT_HEADER = MODEL_DIR / "wc_layout.h"


def layout_header() -> str:
    """``wc_layout.h`` as the declarations (each block class's LAYOUT) make it."""
    from .layout import c_header
    return c_header({kind: cls.LAYOUT for kind, cls in BLOCKS.items()})


def write_layout_header() -> Path:
    """Write :data:`LAYOUT_HEADER` from the declarations (after changing a block's LAYOUT)."""
    LAYOUT_HEADER.write_text(layout_header())
    return LAYOUT_HEADER


if __name__ == "__main__":
    print(f"wrote {write_layout_header()}")

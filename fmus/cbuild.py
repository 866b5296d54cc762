"""The compiled flavour of the FMUs (issue 18): the block's equations in C behind wavecosim's FMI
shell for compiled blocks (`fmus/native/model/fmi2model.c`), no Python at run time.

pythonfmu still writes each FMU first (`fmus.build`), so that the model description, its
variables, parameters, units and start values have one source: the blocks of `fmus.blocks`
behind `fmus.shell`. Then this module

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

import os
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Sequence
from xml.etree import ElementTree

from ..cosim.files import atomic_path
from .blocks import BLOCK_PARAMETERS, BLOCKS
from .shell import BUILD_CONFIG

__all__ = ["BLOCK_SOURCES", "MODEL_DIR", "BuildError", "compile_objects", "install_compiled",
           "tables_source", "CFLAGS"]


class BuildError(RuntimeError):
    """An FMU could not be built (no C compiler, no Python headers, a compiler error).

    Defined here, where the compiled flavour needs it, and exported by `fmus.build` (which
    imports this module, not the other way round)."""

MODEL_DIR = Path(__file__).resolve().parent / "native" / "model"
_NATIVE = MODEL_DIR.parent

#: The adapter of each block kind (the C port of its class in fmus/blocks.py).
BLOCK_SOURCES = {"plant": "plant_block.c", "c1": "c1_block.c", "c2": "c2_block.c",
                 "reference": "reference_block.c", "delay": "delay_block.c",
                 "environment": "environment_block.c", "network": "network_block.c"}

#: Every C file is compiled with these: IEEE arithmetic in the Python's order.
CFLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math", "-std=gnu11", "-fPIC",
          "-fvisibility=hidden", "-ffunction-sections", "-fdata-sections", "-Wall", "-Wextra",
          "-Wno-unused-parameter"]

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
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        raise BuildError("no C compiler found (gcc, cc or $CC): the compiled FMUs are built "
                         "from C sources; install gcc, or build another flavour (--shell)")
    return cc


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


def _run(cmd: list[str], what: str) -> None:
    try:
        done = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        raise BuildError(f"the C compiler {cmd[0]!r} could not be run: {exc.strerror}") from None
    if done.returncode != 0:
        raise BuildError(f"compiling {what} failed ({cmd[0]} exit {done.returncode}):\n"
                         f"{done.stderr.strip()}")


def compile_objects(dest: Path, kinds: Sequence[str]) -> dict[str, list[Path]]:
    """Compile every C file of fmus/native/model (the shell, the blocks, the ports) once per
    platform (`platforms`) into ``dest/<platform>``; BuildError if a kind has no compiled block
    yet."""
    missing = [k for k in kinds if not (MODEL_DIR / BLOCK_SOURCES[k]).is_file()]
    if missing:
        raise BuildError("no compiled block for " + ", ".join(missing) + " (expected "
                         + ", ".join(f"fmus/native/model/{BLOCK_SOURCES[k]}" for k in missing)
                         + "): build that kind with another flavour (--shell)")
    objects: dict[str, list[Path]] = {}
    for platform, (cc, flags, _, _) in platforms().items():
        folder = dest / platform
        folder.mkdir(parents=True, exist_ok=True)
        objects[platform] = []
        for source in sorted(MODEL_DIR.glob("*.c")):
            obj = folder / (source.stem + ".o")
            _run([cc, *flags, f"-I{MODEL_DIR}", f"-I{_NATIVE}", "-c", str(source), "-o",
                  str(obj)], f"fmus/native/model/{source.name} for {platform}")
            objects[platform].append(obj)
    return objects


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


def tables_source(md_text: bytes | str, kind: str, config: dict, class_name: str) -> str:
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
    lines = ['/* Generated by fmus/compiled.py for ' + class_name + ': do not edit. */',
             '#include "wc_fmu.h"', '', "static const wc_variable variables[] = {"]
    for name, type_, causality, start in variables:
        real = _c_double(float(start)) if type_ == "R" and start is not None else "0.0"
        integer = int(start) if type_ == "I" and start is not None else 0
        string = _c_string(start if type_ == "S" else None)
        lines.append(f"    {{{_c_string(name)}, '{type_}', '{causality}', {real}, {integer}, "
                     f"{string}}},")
    lines.append("};")
    declared = []
    taken = set(BLOCKS[kind].parameters)
    for spec in BLOCK_PARAMETERS:
        if spec.name not in taken:
            continue
        if spec.kind == "vector":
            first = vr_of[f"{spec.name}[1]"]
            size = sum(1 for n in vr_of if n.startswith(spec.name + "["))
        else:
            first, size = vr_of[spec.name], 1
        choices = "NULL"
        if spec.kind == "choice":
            choices = f"choices_{spec.name}"
            lines.append(f"static const char *const {choices}[] = {{"
                         + ", ".join(_c_string(c) for c in spec.choices) + "};")
        owner = "plant" if spec.name == "l" else BLOCK_PARAMETERS.owner   # as resolve() checks
        declared.append(
            f"    {{{_c_string(spec.name)}, {_c_string(owner)}, {_c_string(spec.doc)}, "
            f"{_c_string(spec.unit)}, {_c_string(spec.range_text())}, "
            f"'{_KIND_CODES[spec.kind]}', {first}, {size}, {int(spec.low is not None)}, "
            f"{int(spec.high is not None)}, {int(spec.low_open)}, {int(spec.high_open)}, "
            f"{_c_double(spec.low or 0.0)}, {_c_double(spec.high or 0.0)}, {choices}, "
            f"{len(spec.choices)}}},")
    lines += ["static const wc_declared declared[] = {", *declared, "};"]
    joints = config["c2_joints"]
    lines.append("static const int c2_joints[] = {" + ", ".join(map(str, joints)) + "};")
    d = {p.name: p.default for p in BLOCK_PARAMETERS}
    cross = ", ".join(_c_double(x) for x in (d["T_d"], d["dt"], *d["wall_normal"]))
    lines += [
        "const wc_model wc_fmu_model = {",
        f"    .guid = {_c_string(md.get('guid'))}, .model_identifier = {_c_string(class_name)},",
        f"    .kind = {_c_string(kind)}, .block_type = &wc_{kind}_type,",
        f"    .variables = variables, .n_variables = {len(variables)}, .n_params = {n_params},",
        f"    .in0 = {n_params}, .n_in = {n_in}, .out0 = {n_params + n_in}, .n_out = {n_out},",
        f"    .declared = declared, .n_declared = {len(declared)},",
        f"    .cross_defaults = {{{cross}}},",
        f"    .n_links = {config['n_links']}, .n_c2 = {len(joints)}, "
        f".delay_size = {config['delay_size']}, .network_size = {config.get('network_size', 0)},",
        "    .c2_joints = c2_joints,",
        "};", ""]
    return "\n".join(lines)


def _link(platform: str, dest: Path, tables: Path, objects: Sequence[Path], what: str) -> None:
    cc, flags, ldflags, _ = platforms()[platform]
    _run([cc, "-shared", *flags, f"-I{MODEL_DIR}", f"-I{_NATIVE}", "-Wl,--no-undefined",
          "-Wl,--gc-sections", *ldflags, "-o", str(dest), str(tables), *map(str, objects), "-lm"],
         f"{what} for {platform}")


def install_compiled(fmu: Path, kind: str, class_name: str, build_dir: Path,
                     objects: dict[str, Sequence[Path]], config: dict) -> None:
    """Turn the pythonfmu-built ``fmu`` into a compiled one: the library of its block for each
    platform of ``objects`` (linux64, and win64 when cross-compiled) as its only binaries, its
    resources reduced to the build configuration."""
    with zipfile.ZipFile(fmu) as z:
        entries = [(info, z.read(info)) for info in z.infolist()]
    md_text = next(data for info, data in entries if info.filename == "modelDescription.xml")
    tables = build_dir / f"{class_name}_tables.c"
    tables.write_text(tables_source(md_text, kind, config, class_name))
    binaries = {}
    for platform, objs in objects.items():
        suffix = platforms()[platform][3]
        binaries[platform] = build_dir / platform / f"{class_name}{suffix}"
        binaries[platform].parent.mkdir(parents=True, exist_ok=True)
        _link(platform, binaries[platform], tables, objs, f"the compiled FMU {class_name}")
    keep = {"modelDescription.xml", f"resources/{BUILD_CONFIG}"}
    with atomic_path(fmu, suffix=".fmu") as rebuilt, \
            zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in entries:
            if info.filename in keep:
                z.writestr(info, data)
        for platform, binary in binaries.items():    # stored: unpacking it is a copy
            z.write(binary, f"binaries/{platform}/{binary.name}", zipfile.ZIP_STORED)

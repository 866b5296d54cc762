"""The benchmark's compiled floor: ``c_cosim.c`` (beside this file), a plain C Gauss-Seidel
master with wavecosim's semantics (instantiate, parameters, initialization, delay lines, per
step and FMU one fmi2SetReal, fmi2DoStep, fmi2GetReal) and nothing else: no recording, no
derived signals, no observers. It runs the very system `scenarios.build` makes, from the spec
`write_spec` writes; tests/compiled/test_compiled_host.py proves that it steps it exactly as this
master does (every output after every step equal)."""

from __future__ import annotations

import ctypes
import tempfile
import time
import zipfile
from pathlib import Path

import fmpy

from .... import ccompile
from ...latency import plan_links

__all__ = ["SOURCE", "write_spec", "c_floor"]

SOURCE = Path(__file__).with_name("c_cosim.c")
NATIVE = Path(__file__).resolve().parents[3] / "fmus" / "shell"


def write_spec(built, folder: Path, *, unpack: bool = True,
               printed=True) -> tuple[Path, list[tuple[str, str]]]:
    """c_cosim's spec of a built scenario (the format is in c_cosim.c): its FMUs unpacked
    into ``folder`` (``unpack``), the parameter values the master sets on each instance (the
    wiring's too), every connection with the delay-line depth of wavecosim's own plan, and
    the recorded columns to print: with ``printed`` True every one that is a component's
    output, with a collection of column names those, with False none; returns the spec and
    the printed columns (in the recorder's order) with their component's timing."""
    system = built.system
    order = [system.components[name] for name in system.stepping_order]
    lines = [f"step {system.step!r}", f"steps {round(system.stop / system.step)}"]
    vr = {}
    for comp in order:
        md = fmpy.read_model_description(str(comp.path))
        target = folder / f"fmu-{comp.name}"
        if unpack:
            with zipfile.ZipFile(comp.path) as z:
                z.extractall(target)
        lines.append(f"fmu {comp.name} {target.resolve()} {md.coSimulation.modelIdentifier} "
                     f"{md.guid}")
        vr.update({f"{comp.name}.{v.name}": v.valueReference for v in md.modelVariables
                   if v.causality in ("input", "output")})
        for name, type_, ref, value in comp.parameter_settings():
            if value == "":
                continue   # the spec cannot write an empty string: it is the start value anyway
            lines.append(f"{type_.lower()} {comp.name} {ref} "
                         + (repr(float(value)) if type_ == "Real" else str(value)))
    for link in plan_links(order, system.connections, system.step, "gauss-seidel"):
        src, dst = order[link.producer], order[link.consumer]
        lines.append(f"link {src.name} {vr[f'{src.name}.{src.outputs[link.output]}']} "
                     f"{dst.name} {vr[f'{dst.name}.{dst.inputs[link.input]}']} {link.back}")
    recorder = built.observers[0]
    shown = [(column, signal) for column, signal in zip(recorder.columns[1:], recorder.signals)
             if signal in vr and (printed is True or (printed and column in printed))]
    lines += [f"print {signal.split('.', 1)[0]} {vr[signal]}" for _, signal in shown]
    spec = folder / "spec.txt"
    spec.write_text("\n".join(lines) + "\n")
    return spec, [(column, system.components[signal.split(".", 1)[0]].timing)
                  for column, signal in shown]


def _library(folder: Path):
    """c_cosim.c compiled as a shared library whose ``c_cosim_main`` is its main."""
    cc = ccompile.compiler("the benchmark's compiled floor is built from c_cosim.c")
    lib = folder / "libc_cosim.so"
    ccompile.run([cc, *ccompile.CFLAGS, *ccompile.LIBRARY_FLAGS, "-Dmain=c_cosim_main",
                  f"-I{NATIVE}", f"-I{SOURCE.parent}", "-o", str(lib), str(SOURCE), "-ldl"],
                 SOURCE.name)
    return ctypes.CDLL(str(lib))


def c_floor(built) -> tuple[float, float]:
    """The wall time of c_cosim on a built system: its FMUs unpacked (as this master's set-up
    does), then loaded, instantiated, initialized, stepped to the stop and freed in C; and the
    time of its step loop alone (measured in C). The compilation and the spec are made before
    the clock starts."""
    with tempfile.TemporaryDirectory(prefix="wavecosim_floor_") as tmp:
        tmp = Path(tmp)
        lib = _library(tmp)
        spec, _ = write_spec(built, tmp, unpack=False, printed=False)
        argv = (ctypes.c_char_p * 3)(b"c_cosim", str(spec).encode(), None)
        t0 = time.perf_counter()
        for comp in built.system.components.values():
            with zipfile.ZipFile(comp.path) as z:
                z.extractall(tmp / f"fmu-{comp.name}")
        rc = lib.c_cosim_main(2, argv)
        wall = time.perf_counter() - t0
        loop = ctypes.c_double.in_dll(lib, "c_cosim_loop_seconds").value
    if rc != 0:
        raise RuntimeError(f"c_cosim exited with {rc}")
    return wall, loop

"""The compiled FMUs in a process with no Python: no_python_host.c (tests/fmus/c_cosim.c's
master in plain C, which then checks /proc/self/maps for libpython) runs whole scenarios through
them, and every printed value after every step equals wavecosim's own run of the same system."""

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

from wavecosim.cosim.app.scenarios import build
from wavecosim.cosim.latency import plan_links

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    gcc = shutil.which("gcc")
    if not gcc:   # a failure, not a skip: without it nothing proves the no-Python case
        raise AssertionError("gcc not found on PATH: it compiles tests/native/no_python_host.c")
    exe = tmp_path_factory.mktemp("host") / "no_python_host"
    done = subprocess.run([gcc, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{ROOT / 'fmus' / 'native'}",
                           f"-I{ROOT / 'tests' / 'fmus'}", "-o", str(exe),
                           str(HERE / "no_python_host.c"), "-ldl"], capture_output=True, text=True)
    assert done.returncode == 0, f"compiling no_python_host.c failed:\n{done.stderr}"
    assert exe.read_bytes()[:4] == b"\x7fELF"
    dynamic = subprocess.run(["readelf", "-d", "--dyn-syms", str(exe)], capture_output=True,
                             text=True, check=True).stdout
    assert "libpython" not in dynamic and " Py" not in dynamic   # linked to no Python
    return exe


def write_spec(built, tmp: Path) -> tuple[Path, list[str]]:
    """c_cosim's spec of a built scenario: its FMUs unpacked, their parameters, every connection
    with the delay-line depth of wavecosim's own plan, and every recorded column that is a
    component's output to print (the format is in tests/fmus/c_cosim.c); returns the spec and
    those columns."""
    system, p = built.system, built.parameters
    order = [system.components[name] for name in system.stepping_order]
    lines = [f"step {system.step!r}", f"steps {round(system.stop / system.step)}"]
    vr = {}
    for comp in order:
        fmu = Path(comp.path)
        md = fmpy.read_model_description(str(fmu))
        folder = tmp / f"fmu-{comp.name}"
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
        lines.append(f"fmu {comp.name} {folder.resolve()} {md.coSimulation.modelIdentifier} "
                     f"{md.guid}")
        vr.update({f"{comp.name}.{v.name}": v.valueReference for v in md.modelVariables
                   if v.causality == "output"})
        # the values the master sets on this instance (the wiring's own too, e.g. a network's
        # latency_added; a plant without the environment that is an FMU of its own)
        for name, type_, ref, value in comp._parameters:
            if value == "":
                continue   # the spec cannot write an empty string: it is the start value anyway
            lines.append(f"{type_.lower()} {comp.name} {ref} "
                         + (repr(float(value)) if type_ == "Real" else str(value)))
    for link in plan_links(order, system.connections, system.step, "gauss-seidel"):
        src, dst = order[link.producer], order[link.consumer]
        out_vr = vr[f"{src.name}.{src.outputs[link.output]}"]
        in_vr = next(v.valueReference for v in fmpy.read_model_description(str(dst.path))
                     .modelVariables if v.name == dst.inputs[link.input])
        lines.append(f"link {src.name} {out_vr} {dst.name} {in_vr} {link.back}")
    recorder = built.observers[0]
    printed = [(column, signal) for column, signal in zip(recorder.columns[1:], recorder.signals)
               if signal in vr]
    lines += [f"print {signal.split('.', 1)[0]} {vr[signal]}" for _, signal in printed]
    spec = tmp / "spec.txt"
    spec.write_text("\n".join(lines) + "\n")
    return spec, [(column, system.components[signal.split(".", 1)[0]].timing)
                  for column, signal in printed]


@pytest.mark.parametrize("name", ["wave-no-virtual-inertia", "wave-virtual-inertia-0.1",
                                  "reference-cross", "stiff-wall-wave-no-virtual-inertia",
                                  "wall-wave-no-virtual-inertia-held",
                                  "network-VI-burst-zero-pc-on"])
def test_scenario_in_a_host_without_python_equals_wavecosims_run(compiled_dir, host, tmp_path,
                                                                 name):
    """0.3 s of the scenario (3000 steps; a stiff wall met inside the plant, a wall as an FMU of
    its own whose wrench the plant holds, a lossy network FMU per direction) in the C host,
    with no Python mapped in its process (checked there, in /proc/self/maps) and none on its
    paths: every recorded column that is an FMU output (joints, torques, waves, errors...) after
    every step equals wavecosim's master run through the same FMUs exactly (%.17g round-trips a
    double)."""
    built = build(name, {"stop": 0.3}, backend="fmu", fmu_dir=compiled_dir)
    n_fmus = len(built.system.stepping_order)
    spec, columns = write_spec(built, tmp_path)
    assert {"q[1]", "qd[3]"} <= {column for column, _ in columns}
    result = built.execution().run()
    assert result.status == "complete"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PATH"] = "/nonexistent"
    done = subprocess.run([str(host), str(spec)], capture_output=True, text=True, env=env,
                          cwd=tmp_path, timeout=120)
    assert done.returncode == 0, f"exit {done.returncode}\n{done.stderr[-3000:]}"
    assert f"maps: {n_fmus} FMU libraries, 0 libpython" in done.stderr, done.stderr
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert len(rows) == len(result) == 3000
    for j, (column, timing) in enumerate(columns):
        # host row k is after step k: a continuous output at t_k+1 (the result's row k + 1), a
        # sampled one computed at t_k and held over the step (the result's row k)
        host, ours = [row[j] for row in rows], list(result.column(column))
        if timing == "continuous":
            host, ours = host[:-1], ours[1:]
        assert host == ours, column

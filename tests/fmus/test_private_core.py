"""Every FMU runs its own copy of the core, whatever else the process has imported.

All Python FMUs in a process share one interpreter and ``sys.modules`` with the host. Each FMU
carries the core under ``wavecosim_<source hash>``, so FMUs built from other sources, and a host
that imported another ``wavecosim`` (or a ``plant`` of its own), never run code not their own.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
from fmpy.fmi2 import FMU2Slave

import wavecosim
from wavecosim.fmus.blocks import BLOCKS, resolve
from wavecosim.fmus.build import private_package, source_hash

ROOT = Path(wavecosim.__file__).resolve().parent
DT = 1e-4
MARS = 3.71   # the changed default of g0 in the second build


def _copy_sources(dest: Path) -> Path:
    """A copy of the package's sources as ``dest/wavecosim`` (importable with dest on sys.path)."""
    pkg = dest / "wavecosim"
    pkg.mkdir(parents=True)
    for name in ("__init__.py", "__main__.py", "parameters.py"):
        shutil.copy2(ROOT / name, pkg / name)
    for sub in ("plant", "controllers", "fmus", "cosim"):
        shutil.copytree(ROOT / sub, pkg / sub, ignore=shutil.ignore_patterns("__pycache__"))
    return pkg


def _build_from(src: Path, out: Path) -> str:
    """Build the plant FMU from the sources under ``src`` in a fresh interpreter; return the
    private package name it used."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import wavecosim, wavecosim.fmus.build "
            "as b; assert wavecosim.__file__.startswith(sys.argv[1]), wavecosim.__file__; "
            "b.build_fmus(sys.argv[2], kinds=['plant']); print(b.private_package())")
    done = subprocess.run([sys.executable, "-c", code, str(src), str(out)], capture_output=True,
                          text=True, timeout=300, cwd=out.parent)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def _plant_after(fmu: Path, where: Path, steps: int) -> tuple[float, list[float]]:
    """Instantiate the plant FMU, step it ``steps`` times with zero torque (the inputs' start
    values) and return (g0 as the FMU reports it, q). Left instantiated: the caller frees."""
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu), str(where)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=where.name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    for k in range(steps):
        slave.doStep(k * DT, DT)
    g0, *q = slave.getReal([vr["g0"], vr["q[1]"], vr["q[2]"], vr["q[3]"]])
    return g0, q, slave


def _reference(g0: float, steps: int) -> list[float]:
    block = BLOCKS["plant"](resolve({"g0": g0}))
    for _ in range(steps):
        block.step(DT)
    return block.get_outputs()[:3]


def test_two_builds_from_different_sources_each_run_their_own_core(fmu_dir, tmp_path):
    """One process holds the plant FMU of this source tree and one built from a copy whose
    default g0 is 3.71 instead of 9.81, both instantiated at once: each reports its own g0
    and, after 100 steps with zero torque, its joints equal the in-process block with that g0
    exactly; the two private packages are both loaded, under different names."""
    arm = _copy_sources(tmp_path / "src") / "plant" / "arm.py"
    text = arm.read_text()
    assert text.count('"gravitational acceleration (along -y)", 9.81') == 1
    arm.write_text(text.replace('"gravitational acceleration (along -y)", 9.81',
                                f'"gravitational acceleration (along -y)", {MARS}'))
    other = _build_from(tmp_path / "src", tmp_path / "other")
    ours = private_package()
    assert other != ours and other.startswith("wavecosim_") and ours == f"wavecosim_{source_hash()}"

    steps = 100
    g_ours, q_ours, a = _plant_after(fmu_dir / "plant.fmu", tmp_path / "ours", steps)
    g_other, q_other, b = _plant_after(tmp_path / "other" / "plant.fmu", tmp_path / "theirs", steps)
    try:
        assert (g_ours, g_other) == (9.81, MARS)
        assert q_ours == _reference(9.81, steps)
        assert q_other == _reference(MARS, steps)
        assert abs(q_ours[0] - q_other[0]) > 1e-4        # the two defaults really differ (1.6e-4)
        assert {f"{ours}.plant", f"{other}.plant"} <= set(sys.modules)
        assert sys.modules[f"{other}.plant"].__file__.startswith(str(tmp_path / "theirs"))
    finally:
        for slave in (a, b):
            slave.terminate()
            slave.freeInstance()


def test_an_fmu_ignores_the_wavecosim_and_plant_the_host_imported_first(fmu_dir, tmp_path):
    """A host that imported another ``wavecosim`` and top-level ``plant``, ``controllers`` and
    ``fmus`` packages (each of which would fail the run if used) runs C#1's and the plant's FMU
    exactly as the in-process blocks do."""
    fake = tmp_path / "fake"
    for name in ("wavecosim", "plant", "controllers", "fmus", "wavecosim/plant"):
        (fake / name).mkdir(parents=True, exist_ok=True)
        (fake / name / "__init__.py").write_text(
            "def __getattr__(name):\n    raise RuntimeError(f'the host\\'s own {__name__} was "
            "used for {name}')\nIMPOSTOR = True\n")
    probe = tmp_path / "probe.py"
    probe.write_text(f"""
import json, sys
sys.path.insert(0, {str(fake)!r})
import wavecosim, wavecosim.plant, plant, controllers, fmus
assert wavecosim.IMPOSTOR and plant.IMPOSTOR and wavecosim.plant.IMPOSTOR
import fmpy
out = {{}}
for kind, names in (("plant", ["q[1]", "q[2]", "q[3]"]), ("c1", ["qv[1]", "tau[2]", "u_v[1]"])):
    r = fmpy.simulate_fmu({str(fmu_dir)!r} + f"/{{kind}}.fmu", stop_time=0.01, step_size=1e-4,
                          output_interval=1e-4, output=names)
    out[kind] = [[float(r[n][k]) for n in names] for k in (0, 50, 100)]
print(json.dumps(out))
""")
    done = subprocess.run([sys.executable, str(probe)], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout)

    p = resolve({})
    for kind, names in (("plant", ["q[1]", "q[2]", "q[3]"]), ("c1", ["qv[1]", "tau[2]", "u_v[1]"])):
        block = BLOCKS[kind](p)
        block.initialize()
        index = [block.outputs.index(n) for n in names]
        rows = []
        for k in range(101):
            if k in (0, 50, 100):
                rows.append([block.get_outputs()[i] for i in index])
            block.step(DT)
        assert got[kind] == rows, kind

"""The FMUs of a spatial robot (SPEC section 11), both flavours: built for the robot's structure
(its compiled model as an MJB file in resources, the tip, C#2's joints), sized from the model,
validated, and run: the Section VI scenario through them equals the in-process blocks bit for
bit (np.array_equal: the Python flavour runs the same Python code, the compiled one makes the
Python's MuJoCo calls and arithmetic in the same order, -ffp-contract=off, against the very
libmujoco the Python package carries; the largest difference is checked to be within 1e-12 and
reported first). The compiled FMU carries its libmujoco (found through $ORIGIN) and runs in a
process with no Python of ours; its FMU state replays bit for bit.

The FMUs (fixtures ``spatial_dirs`` and ``upper_body``) are built once per session
(tests/fmus/conftest.py), shared with the SSP tests."""

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from wavecosim.cosim.app.system.scenarios import run_scenario
from wavecosim.fmus.build import ensure_fmus, read_config, structure_dir
from wavecosim.fmus.build import FmuSource

MM = "mobile-manipulator"
MM_C2 = ("base_x", "base_y", "base_yaw")
SCENARIO = "mobile-manipulator-wave-no-virtual-inertia"
LIBMUJOCO = "libmujoco.so.4.2.0"


def variables(path):
    from fmpy import read_model_description
    md = read_model_description(str(path))
    return {v.name: v for v in md.modelVariables}


@pytest.mark.parametrize("flavour", ["python", "compiled"])
def test_valid_and_sized_from_the_model(spatial_dirs, flavour):
    """fmpy.validate finds nothing; the variables are sized from the model: n = 10 joints,
    n2 = 3 C#2 joints, a task of 6, a pose of 12; joint names in the descriptions and a slide
    joint's units m, m/s, N."""
    from fmpy.validation import validate_fmu
    paths = spatial_dirs[flavour]
    for kind, path in paths.items():
        assert validate_fmu(str(path)) == [], kind
        config = read_config(path)
        assert (config["robot"], config["tip"], config["c2_joints"], config["n_links"]) == \
            (f"{MM}.mjb", "tip", [1, 2, 3], 10)
        with zipfile.ZipFile(path) as z:
            assert f"resources/{MM}.mjb" in z.namelist(), kind
    plant = variables(paths["plant"])
    count = lambda vs, stem: sum(1 for n in vs if n.startswith(stem + "[")  # noqa: E731
                                 or n.startswith(stem + "."))
    assert count(plant, "q") == 10 and count(plant, "tau") == 10 and count(plant, "F_ext") == 6
    assert count(plant, "armature") == 10
    assert sum(1 for n in ("x", "y", "z", *(f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)))
               if n in plant) == 12
    assert plant["q[1]"].description == "joint angle (relative to the previous link), base_x"
    assert (plant["q[1]"].unit, plant["qd[1]"].unit, plant["tau[1]"].unit) == ("m", "m/s", "N")
    assert (plant["q[3]"].unit, plant["tau[4]"].unit) == ("rad", "Nm")
    assert plant["tau[4]"].description.endswith(", arm_1")
    c1 = variables(paths["c1"])
    assert count(c1, "q") == 7 and count(c1, "v_v") == 3 and count(c1, "e_fig") == 6
    assert count(c1, "D_q") == 10 and "l[1]" not in c1
    assert c1["qv[2]"].description.endswith(", base_y") and c1["qv[2]"].unit == "m"
    c2 = variables(paths["c2"])
    assert count(c2, "u_2") == 3 and count(c2, "K") == 3 and c2["u_2[3]"].description.endswith(
        ", base_yaw")
    env = variables(paths["environment"])
    assert count(env, "wall_normal") == 3 and count(env, "F_ext") == 6


def test_upper_body_sized_from_its_model(upper_body):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(upper_body["plant"])) == []
    plant = variables(upper_body["plant"])
    assert sum(1 for n in plant if n.startswith("q[")) == 10
    assert plant["q[2]"].description.endswith(", spine_pitch1") and plant["q[2]"].unit == "rad"
    assert read_config(upper_body["plant"])["robot"] == "upper-body.mjb"


@pytest.fixture(scope="module")
def inprocess_run():
    return run_scenario(SCENARIO, {"stop": 0.3}, backend="inprocess")


@pytest.mark.parametrize("flavour", ["python", "compiled"])
def test_section_vi_through_fmus_equals_inprocess(spatial_dirs, inprocess_run, flavour):
    """0.3 s of Section VI (3000 steps) through the flavour's FMUs: every column equal to the
    in-process run to the bit (tolerance 0; 1e-12 reported first)."""
    folder = spatial_dirs[flavour]["plant"].parent
    f, i = run_scenario(SCENARIO, {"stop": 0.3}, backend="fmu", fmu_dir=folder), inprocess_run
    assert f.columns == i.columns
    assert (f.status, f.t_end, f.data.shape) == (i.status, i.t_end, i.data.shape)
    worst = float(np.max(np.abs(f.data - i.data)))
    assert worst <= 1e-12, f"largest difference {worst:g}"
    assert np.array_equal(f.data, i.data), f"within 1e-12 ({worst:g}) but not bit for bit"


def test_ensure_fmus_keys_the_robot(spatial_dirs, tmp_path):
    """ensure_fmus takes an explicit folder of the structure; another robot's is refused with
    the command that builds it; the managed folder is named by robot, tip and joints."""
    folder = spatial_dirs["compiled"]["plant"].parent
    paths = ensure_fmus(FmuSource(str(folder), "compiled"), robot=MM, c2_joints=MM_C2,
                        kinds=("plant",))
    assert paths["plant"] == folder / "plant.fmu"
    from wavecosim.fmus.build import MissingFmuError
    with pytest.raises(MissingFmuError, match="upper-body"):
        ensure_fmus(FmuSource(str(folder), "compiled"), robot="upper-body",
                    c2_joints=("spine_yaw",), kinds=("plant",))
    assert structure_dir(10, (1, 2, 3), root="build/fmus", robot=MM) == \
        Path("build/fmus-mobile-manipulator-tip-c2_1_2_3")


def test_compiled_carries_libmujoco(spatial_dirs, tmp_path):
    """binaries/linux64 holds libmujoco.so.4.2.0, and ldd of the model library finds it beside
    it ($ORIGIN)."""
    path = spatial_dirs["compiled"]["plant"]
    with zipfile.ZipFile(path) as z:
        assert f"binaries/linux64/{LIBMUJOCO}" in z.namelist()
        z.extractall(tmp_path / "plant")
    lib = tmp_path / "plant" / "binaries" / "linux64" / "WavecosimPlant.so"
    out = subprocess.run(["ldd", str(lib)], capture_output=True, text=True, check=True,
                         env={"PATH": os.environ.get("PATH", "")}).stdout
    line = next(x for x in out.splitlines() if LIBMUJOCO in x)
    assert str(lib.parent / LIBMUJOCO) in line, out


_NO_PYTHON_OF_OURS = textwrap.dedent('''
    import sys
    class Refuse:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("wavecosim", "mujoco", "numpy_mujoco"):
                raise ImportError("not here: " + name)
    sys.meta_path.insert(0, Refuse())
    from fmpy import simulate_fmu
    lib = []

    def loaded(time, recorder):     # while the FMU is loaded: which libmujoco is mapped
        if not lib:
            lib.extend(l.split()[-1] for l in open("/proc/self/maps") if "libmujoco" in l)
        return True

    r = simulate_fmu(sys.argv[1], stop_time=0.01, step_size=1e-4, output_interval=1e-3,
                     output=["q[4]", "x", "F_env.x"], step_finished=loaded)
    print(len(r), float(r["q[4]"][-1]), lib[0] if lib else "")
    assert not any(m.split(".")[0] in ("wavecosim", "mujoco") for m in sys.modules)
''')


def test_compiled_runs_with_no_python_of_ours(spatial_dirs, tmp_path):
    """The compiled plant FMU in a process that can import fmpy but neither wavecosim nor
    mujoco: it simulates, on the libmujoco it carries."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    done = subprocess.run([sys.executable, "-c", _NO_PYTHON_OF_OURS,
                           str(spatial_dirs["compiled"]["plant"])], capture_output=True,
                          text=True, env=env, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows, q4, lib = done.stdout.split()
    assert int(rows) == 11 and np.isfinite(float(q4))
    assert lib.endswith(f"binaries/linux64/{LIBMUJOCO}") and "site-packages" not in lib


@pytest.mark.parametrize("flavour", ["python", "compiled"])
@pytest.mark.parametrize("kind", ["plant", "c1"])
def test_fmu_state_replays_bit_for_bit(spatial_dirs, flavour, kind, tmp_path):
    """Step 50, save the FMU state, step 50 more; restore and step the 50 again: the same
    outputs to the bit (also after serializing the state)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path = spatial_dirs[flavour][kind]
    md = read_model_description(str(path))
    unzipped = extract(str(path), unzipdir=str(tmp_path / "x"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=kind)
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    ins = [v for v in md.modelVariables if v.causality == "input"]
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    h, t = 1e-4, 0.0
    rng = np.random.default_rng(3)

    def steps(t, k, seed):
        r = np.random.default_rng(seed)
        rows = []
        for _ in range(k):
            if kind == "plant":      # a small torque on every joint
                fmu.setReal([v.valueReference for v in ins if v.name.startswith("tau")],
                            list(r.normal(0.0, 1.0, 10)))
            fmu.doStep(t, h)
            t += h
            rows.append(fmu.getReal(outs))
        return t, np.array(rows)

    t, _ = steps(t, 50, rng.integers(1 << 30))
    state = fmu.getFMUstate()
    serialized = fmu.serializeFMUstate(state)
    t1, first = steps(t, 50, 7)
    fmu.setFMUstate(state)
    _, again = steps(t, 50, 7)
    fmu.setFMUstate(fmu.deSerializeFMUstate(serialized))
    _, third = steps(t, 50, 7)
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.freeInstance()
    assert np.array_equal(first, again) and np.array_equal(first, third)
    assert np.all(np.isfinite(first))


_UNLOADED = r'''
import math, sys, warnings
import fmpy
from fmpy.fmi2 import FMU2Slave
import mujoco
from wavecosim.plant.spatial import MujocoWarning, SpatialRobot
path = sys.argv[1]
md = fmpy.read_model_description(path)
unzipped = fmpy.extract(path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="plant")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(0.0, 1e-4)
fmu.terminate()
fmu.freeInstance()          # the FMU's library is unloaded here
robot = SpatialRobot("mobile-manipulator")       # the host's MuJoCo and its warning hook
m = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><body><joint type="hinge"/><geom size="0.1"/></body></worldbody>'
    '</mujoco>')
d = mujoco.MjData(m)
d.qpos[0] = math.nan
with warnings.catch_warnings(record=True) as seen:
    warnings.simplefilter("always")
    mujoco.mj_checkPos(m, d)                     # MuJoCo warns: "Nan, Inf or huge value"
print("warned", sum(issubclass(w.category, MujocoWarning) for w in seen))
'''


def test_a_freed_compiled_fmu_leaves_no_hook_behind(spatial_dirs, tmp_path):
    """A host that frees a compiled spatial FMU and goes on using MuJoCo (the FMU's libmujoco
    is the host's, by its soname): MuJoCo's warning hooks point into the FMU only during its
    own calls, so a warning raised afterwards by the host's MuJoCo (a NaN state) reaches the
    host's handler (one MujocoWarning) and does not crash (it did: a hook into the unloaded
    library, found by the whole suite)."""
    script = tmp_path / "unloaded.py"
    script.write_text(_UNLOADED)
    done = subprocess.run([sys.executable, str(script), str(spatial_dirs["compiled"]["plant"])],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "warned 1" in done.stdout, done.stdout
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()

"""Every scenario through the FMUs of each flavour equals the Python core (the in-process
blocks) on every recorded column, as do runs with random parameter sets and another structure
(4 links, two C#2 joints, built by `wavecosim build`). The Python flavour runs the same Python
code as the in-process run; the compiled one follows the Python operation for operation and is
built without contraction: both are equal bit for bit, which is what is asserted
(np.array_equal, after the largest difference is checked to be within 1e-12 and reported)."""

import random
import subprocess
import sys

import numpy as np
import pytest

from wavecosim.cosim.app.system.scenarios import ALL_SCENARIOS, SCENARIOS, run_scenario
from wavecosim.fmus.build import FMUS, read_config


#: The paper's scenarios run whole (Figs. 7-14: up to 1.5 s, 15 000 steps); the walls and the
#: networks for their first 0.2 s (2000 steps of every component, enough for contact, the wave
#: delay and law (3)).
PAPER = {s.name for s in SCENARIOS}
STOP = 0.2


def assert_equal_runs(f, i, what):
    assert f.columns == i.columns, what
    assert (f.status, f.t_end, f.data.shape) == (i.status, i.t_end, i.data.shape), what
    assert len(f.data) > 100, what
    worst = float(np.max(np.abs(f.data - i.data)))
    assert worst <= 1e-12, f"{what}: largest difference {worst:g}"
    assert np.array_equal(f.data, i.data), f"{what}: within 1e-12 ({worst:g}) but not bit for bit"


@pytest.fixture(scope="module")
def inprocess():
    """The in-process run of (scenario, values), made once for both flavours."""
    runs = {}

    def run(name, values):
        key = (name, repr(sorted(values.items())))
        if key not in runs:
            runs[key] = run_scenario(name, values, backend="inprocess")
        return runs[key]
    return run


@pytest.mark.parametrize("name", [s.name for s in ALL_SCENARIOS])
def test_scenario_through_fmus_equals_the_python_core(flavour_dir, inprocess, name):
    """The scenario (the paper's whole, the others' first 0.2 s) through the flavour's FMUs:
    the same columns, status, end time and number of rows as the in-process run, and every
    value equal to the bit."""
    values = {} if name in PAPER else {"stop": STOP}
    f = run_scenario(name, values, backend="fmu", fmu_dir=flavour_dir)
    assert_equal_runs(f, inprocess(name, values), name)


def random_values(rng: random.Random, name: str) -> dict:
    """A physically sane random parameter set: robot, controllers' model error, gains, delay,
    and for the wall scenarios the wall."""
    scale = [rng.uniform(0.7, 1.5) for _ in range(3)]
    m = [round(a * b, 6) for a, b in zip((0.3, 0.3, 0.15), scale)]
    v = {"stop": 0.1, "m": m, "l": [round(rng.uniform(0.4, 0.6), 4), 0.5, 0.3],
         "q0": [rng.uniform(1.1, 1.5), rng.uniform(-1.7, -1.4), rng.uniform(-0.9, -0.6)],
         "b": rng.uniform(5.0, 20.0), "K": rng.uniform(600.0, 2000.0), "B": rng.uniform(20, 60),
         "T_d": 1e-4 * rng.randint(5, 80), "M_v": rng.uniform(0.05, 0.5),
         "Kd": [rng.uniform(500, 2000), rng.uniform(500, 2000), rng.uniform(50, 200)],
         "r_step": [rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.05), 0.0]}
    if rng.random() < 0.5:
        v["model_m"] = [x * rng.uniform(0.9, 1.1) for x in m]
    if "wall" in name:
        v["k_w"] = 10 ** rng.uniform(3, 5)
        v["c_w"] = rng.uniform(0.0, 50.0)
        v["c_t"] = rng.uniform(0.0, 5.0)
    return v


@pytest.mark.parametrize("seed", range(6))
def test_random_parameter_sets_through_fmus_equal_the_python_core(flavour_dir, inprocess, seed):
    """A random scenario with a random parameter set (0.1 s): equal to the in-process run to
    the bit, as above."""
    rng = random.Random(seed)
    name = rng.choice([s.name for s in ALL_SCENARIOS])
    values = random_values(rng, name)
    f = run_scenario(name, values, backend="fmu", fmu_dir=flavour_dir)
    assert_equal_runs(f, inprocess(name, values), f"{name} with {values}")


def test_four_links_two_c2_joints_build_and_equal_the_python_core(flavour, tmp_path):
    """`wavecosim build --flavour F --links 4 --c2-joints 1,2 --out DIR` builds every FMU in one
    go, lists where each is and leaves no partial file; the structure and the flavour's shell
    arrive in the build configuration; Sections V and VI and law (3) with a 4-link arm through
    those FMUs equal the in-process run bit for bit (0.05 s, q[4] recorded, and with the waves
    qv[2]: C#2's second joint). A structure C#1
    could not drive (2 links, C#2 on both) is refused by name, exit 2."""
    out = subprocess.run([sys.executable, "-m", "wavecosim", "build", "--flavour", flavour,
                          "--links", "4",
                          "--c2-joints", "1,2", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    for spec in FMUS:
        assert (tmp_path / spec.file).is_file()
        assert str(tmp_path / spec.file) in out.stdout
    assert not list(tmp_path.glob(".*tmp*"))
    config = read_config(tmp_path / "c1.fmu")
    assert (config["flavour"], config["n_links"], config["c2_joints"]) == (flavour, 4, [1, 2])
    values = {"l": [0.4, 0.4, 0.3, 0.2], "m": [0.4, 0.3, 0.2, 0.1], "q0": [1.2, -1.2, -0.6, -0.3],
              "c2_joints": [1, 2], "stop": 0.05}
    for name in ("wave-no-virtual-inertia", "wave-virtual-inertia-0.1", "reference-cross"):
        f = run_scenario(name, values, backend="fmu", fmu_dir=tmp_path)
        i = run_scenario(name, values, backend="inprocess")
        assert "q[4]" in f.columns and f.status == "complete"
        if name.startswith("wave"):
            assert "qv[2]" in f.columns            # C#2 drives two joints
        assert_equal_runs(f, i, name)
    bad = subprocess.run([sys.executable, "-m", "wavecosim", "build", "--flavour", flavour, "--links", "2",
                          "--c2-joints", "1,2", "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "'c2_joints' = [1, 2]" in bad.stderr
    assert not (tmp_path / "x").exists() or list((tmp_path / "x").iterdir()) == []

"""Every scenario through the compiled FMUs equals the Python core (the in-process blocks) on
every recorded column, as do runs with random parameter sets and another structure (4 links,
two C#2 joints). The tolerance asked is 1e-12; the C follows the Python operation for operation
and is built without contraction, so the runs are in fact equal bit for bit, which is what is
asserted (np.array_equal), with the largest difference reported on failure."""

import random
import subprocess
import sys

import numpy as np
import pytest

from wavecosim.cosim.app.scenarios import ALL_SCENARIOS, run_scenario
from wavecosim.fmus.build import build_fmus, read_config

STOP = 0.2   # s: 2000 steps of every component, enough for contact, the wave delay and law (3)


def assert_equal_runs(f, i, what):
    assert f.columns == i.columns, what
    assert (f.status, f.t_end, f.data.shape) == (i.status, i.t_end, i.data.shape), what
    assert len(f.data) > 100, what
    worst = float(np.max(np.abs(f.data - i.data)))
    assert worst <= 1e-12, f"{what}: largest difference {worst:g}"
    assert np.array_equal(f.data, i.data), f"{what}: within 1e-12 ({worst:g}) but not bit for bit"


@pytest.mark.parametrize("name", [s.name for s in ALL_SCENARIOS])
def test_scenario_through_compiled_fmus_equals_the_python_core(compiled_dir, name):
    values = {"stop": STOP}
    f = run_scenario(name, values, backend="fmu", fmu_dir=compiled_dir)
    i = run_scenario(name, values, backend="inprocess")
    assert_equal_runs(f, i, name)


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
def test_random_parameter_sets_through_compiled_fmus_equal_the_python_core(compiled_dir, seed):
    rng = random.Random(seed)
    name = rng.choice([s.name for s in ALL_SCENARIOS])
    values = random_values(rng, name)
    f = run_scenario(name, values, backend="fmu", fmu_dir=compiled_dir)
    i = run_scenario(name, values, backend="inprocess")
    assert_equal_runs(f, i, f"{name} with {values}")


def test_four_links_two_c2_joints_build_natively_and_equal_the_python_core(tmp_path):
    """`wavecosim build --native --links 4 --c2-joints 1,2`: the structure arrives in the blocks
    (n_links, c2_joints), and Section VI with a 4-link arm equals the in-process run."""
    out = subprocess.run([sys.executable, "-m", "wavecosim", "build", "--native", "--links", "4",
                          "--c2-joints", "1,2", "--out", str(tmp_path), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    config = read_config(tmp_path / "c1.fmu")
    assert (config["shell"], config["n_links"], config["c2_joints"]) == ("compiled", 4, [1, 2])
    values = {"l": [0.4, 0.4, 0.3, 0.2], "m": [0.4, 0.3, 0.2, 0.1], "q0": [1.2, -1.2, -0.6, -0.3],
              "c2_joints": [1, 2], "stop": 0.05}
    for name in ("wave-no-virtual-inertia", "wave-virtual-inertia-0.1", "reference-cross"):
        f = run_scenario(name, values, backend="fmu", fmu_dir=tmp_path)
        i = run_scenario(name, values, backend="inprocess")
        assert "q[4]" in f.columns
        assert_equal_runs(f, i, name)

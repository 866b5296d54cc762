"""The spatial robots (SPEC section 11) as SSP packages, with both flavours of their FMUs: the
export (one delay line per wave and C#2 joint, compensated for the scheme; one parameter-set
name; C#2's gains per joint), this master's run of the package (bit for bit the direct run),
libcosim (libcosimpy) and fmpy.ssp running the same package (to 1e-12, the tolerance of the
planar system's interop tests, tests/cosim/test_ssp.py), and what no package can carry refused
naming the offender.

0.3 s simulated (3000 steps); the FMUs come from the session's fixtures (tests/fmus/conftest.py),
each package is exported once per module."""

import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from tests.cosim.test_ssp import (FmpySspConventions, bound_parameter_sets, libcosim_run,
                                  run_package)
from wavecosim.cosim.app.system import ssp_export
from wavecosim.cosim.app.system.scenarios import run_scenario
from wavecosim.cosim.app.system.ssp_export import export_ssp
from wavecosim.cosim.errors import ConfigurationError
from wavecosim.cosim.ssp import NS
from wavecosim.fmus.build import MissingFmuError

STOP = 0.3
STEPS = 3000
MM = "mobile-manipulator-wave-no-virtual-inertia"
UB = "upper-body-wave-virtual-inertia"
#: the tolerance of the planar interop tests (libcosim, fmpy.ssp against this master)
TOL = 1e-12
#: the outputs compared: every joint, the tip pose, C#1's q_v and C#2's torques and waves
PLANT = [f"q[{i}]" for i in range(1, 11)] + [f"qd[{i}]" for i in range(1, 11)] + [
    "x", "y", "z", *(f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))]
SAMPLED = [("c1", f"qv[{i}]") for i in (1, 2, 3)] + [("c1", f"tau[{i}]") for i in (4, 7, 10)] + [
    ("c2", f"tau[{i}]") for i in (1, 2, 3)] + [("c2", f"v_2[{i}]") for i in (1, 2, 3)]


def _quiet(f, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # Jacobi's hidden samples are expected here
        return f(*args, **kwargs)


@pytest.fixture(scope="module")
def packages(spatial_dirs, upper_body, tmp_path_factory):
    """The mobile manipulator's Section VI for Jacobi engines with either flavour's FMUs, and
    the upper body's Section V (per-joint M_v) with the compiled ones."""
    folder = tmp_path_factory.mktemp("spatial_ssp")
    out = {flavour: export_ssp(MM, {"stop": STOP}, folder / f"mm-{flavour}.ssp",
                               fmu_dir=spatial_dirs[flavour]["plant"].parent)
           for flavour in ("python", "compiled")}
    out["upper-body"] = export_ssp(UB, {"stop": STOP}, folder / "ub.ssp",
                                   fmu_dir=upper_body["plant"].parent)
    return out


@pytest.fixture(scope="module")
def direct():
    """This master's in-process Jacobi runs of the two scenarios, recording every step as a
    package's run does (a spatial scenario records every 10th; a package carries no recorder)."""
    return {name: _quiet(run_scenario, name, {"stop": STOP, "algorithm": "jacobi",
                                              "record_every": 1},
                         backend="inprocess") for name in (MM, UB)}


@pytest.fixture(scope="module")
def ours(packages):
    """This master's runs of the packages."""
    return {key: _quiet(run_package, path) for key, path in packages.items()}


def _ssd(path):
    return ET.fromstring(zipfile.ZipFile(path).read("SystemStructure.ssd"))


def test_package_is_ssp_1_0_with_a_delay_line_per_wave_and_joint(packages):
    """The SSD validates against the SSP 1.0 schema; the six waves (u_v, v_2 for each of the
    base's three joints) each go through a delay line of 58 steps (T_d = 60 steps less the two
    a Jacobi engine adds); the FMUs are the robot's (its MJB in their resources, a compiled
    flavour's libmujoco)."""
    from fmpy.ssp.ssd import read_ssd
    for flavour in ("python", "compiled"):
        path = packages[flavour]
        ssd = read_ssd(str(path), validate=True)          # raises on a schema violation
        lines = [f"delay_c1_u_v_{j}_to_c2" for j in (1, 2, 3)] + [
            f"delay_c2_v_2_{j}_to_c1" for j in (1, 2, 3)]
        assert [e.name for e in ssd.system.elements] == ["c1", *lines[:3], "c2", *lines[3:],
                                                         "plant"]
        sets = {c: v for c, _, v in bound_parameter_sets(path)}
        assert all(round(sets[x]["T_d"] / 1e-4) == 58 for x in lines)
        links = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                  c.get("endConnector")) for c in _ssd(path).iter(f"{{{NS['ssd']}}}Connection")}
        for j in (1, 2, 3):
            assert {("c1", f"u_v[{j}]", f"delay_c1_u_v_{j}_to_c2", "u[1]"),
                    (f"delay_c1_u_v_{j}_to_c2", "y[1]", "c2", f"u_2[{j}]"),
                    ("c2", f"v_2[{j}]", f"delay_c2_v_2_{j}_to_c1", "u[1]"),
                    (f"delay_c2_v_2_{j}_to_c1", "y[1]", "c1", f"v_v[{j}]")} <= links
        with zipfile.ZipFile(path) as z, z.open("resources/plant.fmu") as f:
            inner = zipfile.ZipFile(f).namelist()
        assert "resources/mobile-manipulator.mjb" in inner
        assert any(n.startswith("binaries/linux64/libmujoco") for n in inner) == \
            (flavour == "compiled")


def test_one_parameter_set_name_and_per_joint_gains(packages, spatial_dirs, tmp_path):
    """Every component's set has the scenario's name, so an engine that applies one named
    set gets the union, and no name is bound twice. C#2's gains are bound one per joint: the
    upper body's M_v = 0.1 kg m^2 on each spine joint, and a single value given for all
    (--set b=100) as b[1..3]."""
    for path, scenario in ((packages["compiled"], MM), (packages["upper-body"], UB)):
        sets = bound_parameter_sets(path)
        assert {name for _, name, _ in sets} == {scenario}
        union = {f"{c}.{k}": v for c, _, values in sets for k, v in values.items()}
        assert len(union) == sum(len(v) for *_, v in sets)
    ub = {c: v for c, _, v in bound_parameter_sets(packages["upper-body"])}
    assert [ub["c1"][f"M_v[{j}]"] for j in (1, 2, 3)] == [0.1, 0.1, 0.1]
    assert "M_v" not in ub["c1"] and ub["c1"]["design"] == "V"
    path = export_ssp(MM, {"stop": 0.01, "b": 100.0}, tmp_path / "b.ssp",
                      fmu_dir=spatial_dirs["compiled"]["plant"].parent)
    c2 = {c: v for c, _, v in bound_parameter_sets(path)}["c2"]
    assert [c2[f"b[{j}]"] for j in (1, 2, 3)] == [100.0] * 3 and "b" not in c2


@pytest.mark.parametrize("key, scenario", [("python", MM), ("compiled", MM), ("upper-body", UB)])
def test_this_master_runs_the_package_as_the_scenario(ours, direct, key, scenario):
    """The package run by this master equals the scenario's direct Jacobi run bit for bit:
    every joint and q_v."""
    res, ref = ours[key], direct[scenario]
    assert res.status == "complete" and len(res) == len(ref) == STEPS + 1
    for i in range(1, 11):
        assert np.array_equal(res.column(f"plant.q[{i}]"), ref.column(f"q[{i}]")), i
    for j in (1, 2, 3):
        assert np.array_equal(res.column(f"c1.qv[{j}]"), ref.column(f"qv[{j}]")), j


def _agree(pairs, engine):
    """Each engine's signal equals ours to TOL in units of the signal's size (its largest
    magnitude, at least 1: absolute for joints, pose and q_v; relative for the base's forces of
    some 100 N and their waves); the largest difference is reported."""
    worst = {name: float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))
             for name, (a, b) in pairs.items()}
    name, most = max(worst.items(), key=lambda kv: kv[1])
    a, b = pairs[name]
    print(f"\n{engine}: largest difference {np.max(np.abs(a - b)):.3g} in {name} "
          f"(of size {np.max(np.abs(b)):.3g}); {most:.3g} in its units")
    assert most < TOL, (name, most)


@pytest.mark.parametrize("key", ["python", "compiled", "upper-body"])
def test_libcosim_runs_the_package_as_this_master_does(packages, ours, key):
    """libcosim (fixed step, every component from the previous step's values) on the package
    equals this master's run of it (= the direct Jacobi run) to 1e-12 on every joint angle
    and rate, the tip pose (position and rotation matrix), C#1's q_v and torques, C#2's
    torques and returned waves (measured: about 1e-15, libcosim's step being 1e-4 s in
    integer nanoseconds). The largest difference is reported."""
    lib = libcosim_run(packages[key], [("plant", v) for v in PLANT] + SAMPLED, stop=STOP)
    res = ours[key]
    n = len(lib["plant.x"]) - 1
    assert n >= STEPS - 1
    pairs = {f"plant.{v}": (lib[f"plant.{v}"][:n], res.column(f"plant.{v}")[:n])
             for v in PLANT}          # libcosim step s: the plant's state at t_s, our row s
    pairs.update({f"{c}.{v}": (lib[f"{c}.{v}"][1:n + 1], res.column(f"{c}.{v}")[:n])
                  for c, v in SAMPLED})   # a sampled output: step s holds sample s - 1
    _agree(pairs, f"libcosim, {key}")
    # and it moved: the tip travelled towards the 0.10 m step, C#2 drove its joints
    assert np.ptp(lib["plant.x"]) > 1e-3
    assert max(np.max(np.abs(lib[f"c2.tau[{j}]"])) for j in (1, 2, 3)) > 1.0


def fmpy_parameter_set(path):
    """The package's bindings as fmpy.ssp's ParameterSet (names "component.parameter"), the
    String parameter 'design' left out (fmpy.ssp cannot set strings): its FMU default is
    'VI', the value of Section VI."""
    from fmpy.ssp.ssd import Parameter, ParameterSet
    pset = ParameterSet(name="bindings")
    for comp in _ssd(path).iter(f"{{{NS['ssd']}}}Component"):
        for par in comp.iter(f"{{{NS['ssv']}}}Parameter"):
            (el,) = list(par)
            kind = el.tag.split("}")[1]
            if kind == "String":
                assert (par.get("name"), el.get("value")) == ("design", "VI")
                continue
            p = Parameter(name=f"{comp.get('name')}.{par.get('name')}")
            p.type, p.value = kind, el.get("value")
            pset.parameters.append(p)
    return pset


@pytest.mark.parametrize("flavour", ["python", "compiled"])
def test_fmpy_ssp_runs_the_package_as_this_master_does_under_its_conventions(
        packages, direct, flavour):
    """fmpy.ssp.simulate_ssp on the package (its bindings passed as a parameter set) equals
    this master's run of the package under fmpy.ssp's start convention (every input 0.0 until
    the first outputs, the delay lines filled with 0.0: `FmpySspConventions`) to 1e-12, on
    the same outputs as libcosim. That convention is the whole difference from the intended
    start: measured in q_v of the base (about 4e-5 m; nonzero and bounded here)."""
    from fmpy.ssp.simulation import simulate_ssp
    path = packages[flavour]
    res = simulate_ssp(str(path), stop_time=STOP, step_size=1e-4,
                       parameter_set=fmpy_parameter_set(path))
    emulated = _quiet(run_package, path, wrap=FmpySspConventions)
    n = STEPS - 1
    pairs = {f"plant.{v}": (res[f"plant.{v}"][:n], emulated.column(f"plant.{v}")[1:n + 1])
             for v in PLANT}          # fmpy.ssp row i: outputs after step i: the plant at t_i+1
    pairs.update({f"{c}.{v}": (res[f"{c}.{v}"][:n], emulated.column(f"{c}.{v}")[:n])
                  for c, v in SAMPLED})   # a sampled output's sample i
    _agree(pairs, f"fmpy.ssp, {flavour}")
    start = np.max(np.abs(res["c1.qv[1]"][:n] - direct[MM].column("qv[1]")[:n]))
    print(f"fmpy.ssp's start convention: {start:.3g} m in q_v[1]")
    assert 1e-6 < start < 1e-3


# -- what no package can carry ------------------------------------------------------------------

def test_a_delay_trace_is_refused_naming_it(spatial_dirs, tmp_path):
    """A network's delay trace is a file of this machine: the package would name it but not
    carry it (and fmpy.ssp sets no String parameter): refused, naming the parameter and the
    file; nothing is written."""
    trace = tmp_path / "trace.txt"
    trace.write_text("0.004\n0.006\n")
    out = tmp_path / "net.ssp"
    with pytest.raises(ConfigurationError, match=r"network parameter 'delay_trace' = '.*trace"
                       r"\.txt': an SSP package cannot carry the trace file"):
        export_ssp("mobile-manipulator-network", {"stop": 0.01, "delay_trace": str(trace),
                                                  "jitter": 0.0}, out,
                   fmu_dir=spatial_dirs["compiled"]["plant"].parent)
    assert not out.exists()


def test_fmus_of_another_robot_are_refused_with_the_command_that_builds_them(
        spatial_dirs, upper_body, tmp_path):
    """The upper body's FMUs for the mobile manipulator's scenario, or an empty folder:
    refused, naming the FMU, both robots and the build command of the right ones."""
    with pytest.raises(MissingFmuError, match=r"plant\.fmu was built for the robot "
                       r"'upper-body' .* the run needs the robot 'mobile-manipulator' .*"
                       r"wavecosim build --out .* --robot mobile-manipulator --tip tip "
                       r"--c2-joints 1,2,3"):
        export_ssp(MM, {"stop": 0.01}, tmp_path / "x.ssp", fmu_dir=upper_body["plant"].parent)
    with pytest.raises(MissingFmuError, match=r"nowhere/plant\.fmu not found: build the FMUs "
                       r"with `wavecosim build --out .*nowhere --robot mobile-manipulator "
                       r"--tip tip --c2-joints 1,2,3`"):
        export_ssp(MM, {"stop": 0.01}, tmp_path / "x.ssp", fmu_dir=tmp_path / "nowhere")
    assert not (tmp_path / "x.ssp").exists()


def test_a_binding_the_fmu_lacks_is_refused_at_export(spatial_dirs, tmp_path, monkeypatch):
    """FMUs built from other sources (as C#1's of an older build, with one M_v for every joint
    where the package binds M_v[1..3]) would give a package that no engine runs as intended:
    the export reads each FMU's model description and refuses, naming the scenario, the
    component, the parameter and the FMU file, with the command that rebuilds them."""
    values = ssp_export.fmu_parameter_values

    def older(kind, p):
        out = values(kind, p)
        if kind == "c1":
            out["M_v[4]"] = 1.0
        return out
    monkeypatch.setattr(ssp_export, "fmu_parameter_values", older)
    folder = spatial_dirs["compiled"]["plant"].parent
    with pytest.raises(ConfigurationError) as err:
        export_ssp(MM, {"stop": 0.01}, tmp_path / "x.ssp", fmu_dir=folder)
    message = str(err.value)
    assert message.startswith(f"scenario '{MM}': the package would bind a value that "
                              f"{folder / 'c1.fmu'} cannot take: component 'c1': c1.fmu has no "
                              f"parameter 'M_v[4]'")
    assert message.endswith(f"rebuild them with `wavecosim build --out {folder} --robot "
                            f"mobile-manipulator --tip tip --c2-joints 1,2,3`")
    assert not (tmp_path / "x.ssp").exists()


def test_export_from_the_command_line_with_the_python_flavour(spatial_dirs, tmp_path):
    """`wavecosim export-ssp <spatial scenario> --fmus DIR --flavour python` writes the package
    (a folder of the other flavour is refused, naming it), and `wavecosim run FILE.ssp` runs
    it."""
    folder = spatial_dirs["python"]["plant"].parent
    ssp = tmp_path / "mm.ssp"
    cmd = [sys.executable, "-m", "wavecosim", "export-ssp", MM, "--set", "stop=0.01", "--out",
           str(ssp)]
    done = subprocess.run(cmd + ["--fmus", str(folder), "--flavour", "python"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    other = subprocess.run(cmd + ["--fmus", str(spatial_dirs["compiled"]["plant"].parent),
                                  "--flavour", "python"],
                           capture_output=True, text=True, timeout=300)
    assert other.returncode != 0 and "is of the compiled flavour, the run asks for --flavour " \
        "python" in other.stderr
    run = subprocess.run([sys.executable, "-m", "wavecosim", "run", str(ssp), "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "mm.csv").exists() and (tmp_path / "mm.json").exists()

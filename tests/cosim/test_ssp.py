"""The system as an SSP package: export, re-import into this master, and the same package run
unchanged in libcosim (libcosimpy) and fmpy.ssp, with each difference explained by the scheme;
one parameter-set name for the whole system. The engine's generic writer on a system of its
own (delay lines, compensation, refusals naming the offender). Also: malformed packages are
refused with a clear message and nothing is written outside."""

import io
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tests.snapshot import tree
from wavecosim.cosim.archive import ArchiveError
from wavecosim.cosim.component import Component
from wavecosim.cosim.errors import ConfigurationError
from wavecosim.cosim.execution import Execution
from wavecosim.cosim.app.system.scenarios import run_scenario
from wavecosim.cosim.app.system.ssp_export import export_ssp
from wavecosim.cosim.ssp import NS, SspError, load_ssp
from wavecosim.cosim.ssp_write import (DelayLine, SspComponent, SspConnection, SspSystem,
                                       layout_ssp, write_ssp)

STOP = 0.3
STEPS = 3000


@pytest.fixture(scope="module")
def packages(fmu_dir, tmp_path_factory):
    """The Section VI scenario exported for both schemes (0.3 s)."""
    folder = tmp_path_factory.mktemp("ssp")
    return {scheme: export_ssp("fig13", {"stop": STOP}, folder / f"fig13-{scheme}.ssp",
                               scheme=scheme, fmu_dir=fmu_dir)
            for scheme in ("gauss-seidel", "jacobi")}


def run_package(path, wrap=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # Jacobi's hidden samples are expected here
        with load_ssp(path) as pkg:
            if wrap is not None:
                for name, comp in list(pkg.system.components.items()):
                    pkg.system.components[name] = wrap(comp)
            return Execution(pkg.system).run()


@pytest.fixture(scope="module")
def direct():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {s: run_scenario("fig13", {"stop": STOP, "algorithm": s}, backend="inprocess")
                for s in ("gauss-seidel", "jacobi")}


def test_package_layout_is_ssp_1_0(packages):
    """SystemStructure.ssd at the root validates against the SSP 1.0 schema (fmpy ships it);
    FMUs under resources/, documentation/index.html, the OSP fixed-step annotation with
    h = 1e-4 s, and one delay-line instance per delayed connection."""
    from fmpy.ssp.ssd import read_ssd
    path = packages["jacobi"]
    names = zipfile.ZipFile(path).namelist()
    assert names[0] == "SystemStructure.ssd" and "documentation/index.html" in names
    assert {"resources/plant.fmu", "resources/c1.fmu", "resources/c2.fmu",
            "resources/delay.fmu"} <= set(names)
    ssd = read_ssd(str(path), validate=True)          # raises on a schema violation
    assert [e.name for e in ssd.system.elements] == [
        "c1", "delay_c1_u_v_1_to_c2", "c2", "delay_c2_v_2_1_to_c1", "plant"]
    root = ET.fromstring(zipfile.ZipFile(path).read("SystemStructure.ssd"))
    fixed = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                      "osp:FixedStepAlgorithm", NS)
    assert float(fixed.get("baseStepSize")) == 1e-4
    doc = zipfile.ZipFile(path).read("documentation/index.html").decode()
    assert "How to run it" in doc and "libcosim" in doc and "fmpy" in doc


@pytest.mark.parametrize("scheme, delay_steps", [("jacobi", (58, 58)), ("gauss-seidel", (60, 59))])
def test_delay_lines_are_compensated_for_the_scheme(packages, scheme, delay_steps):
    """T_d = 60 steps: under Jacobi both hops into and out of a delay line add a step (58 + 2);
    under Gauss-Seidel only the return line's hop into C#1, stepped earlier, does (59 + 1)."""
    root = ET.fromstring(zipfile.ZipFile(packages[scheme]).read("SystemStructure.ssd"))
    got = []
    for comp in root.iter(f"{{{NS['ssd']}}}Component"):
        if comp.get("source") == "resources/delay.fmu":
            for par in comp.iter(f"{{{NS['ssv']}}}Parameter"):
                if par.get("name") == "T_d":
                    got.append(round(float(par.find("ssv:Real", NS).get("value")) / 1e-4))
    assert tuple(got) == delay_steps


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_reimported_package_equals_the_direct_run(packages, direct, scheme):
    """The exported package run by this master equals the direct run of the scenario with the
    same scheme bit for bit: joint angles, q_v, the controller's error, the tip pose."""
    res, ref = run_package(packages[scheme]), direct[scheme]
    assert res.status == "complete" and len(res) == len(ref) == STEPS + 1   # and t = stop
    pairs = [(f"plant.q[{i}]", f"q[{i}]") for i in (1, 2, 3)] + [
        ("c1.qv[1]", "qv[1]"), ("c1.e_ctrl.x", "e_ctrl.x"), ("c1.e_fig.y", "e_fig.y"),
        ("c2.q2d[1]", "q2d[1]")]
    for ours, theirs in pairs:
        assert np.array_equal(res.column(ours), ref.column(theirs)), ours


def libcosim_run(path, signals, stop=STOP):
    """Run the package in libcosim until ``stop``; return {signal: samples} with step 0 =
    initial values."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(path))
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
    refs = {}
    for slave, var in signals:
        refs[(slave, var)] = next(v.reference for v in ex.slave_variables(index[slave])
                                  if v.name.decode() == var)
    steps_ = int(round(stop / 1e-4))
    obs = CosimObserver.create_time_series(buffer_size=steps_ + 10)
    ex.add_observer(obs)
    for (slave, var), ref in refs.items():
        obs.start_time_series(index[slave], ref, CosimVariableType.REAL)
    assert ex.simulate_until(int(round(stop * 1e9)))
    out = {}
    for (slave, var), ref in refs.items():
        _, steps, values = obs.time_series_real_samples(index[slave], ref, from_step=0,
                                                        sample_count=steps_ + 5)
        assert list(steps[:3]) == [0, 1, 2]
        out[f"{slave}.{var}"] = np.array(values)
    return out


def test_libcosim_runs_the_package_as_this_master_runs_it_with_jacobi(packages, direct):
    """libcosim (fixed-step, parallel stepping) on the Jacobi package equals this master's
    Jacobi run to 1e-12 on the tip pose and q_v (rounding: libcosim steps in integer ns, so its
    h is 1e-4 to within one ulp). Against the exact Gauss-Seidel run, the difference is the
    one step of latency Jacobi adds to the local loops: measured below 1e-4 rad / 1e-4 m, and
    nonzero (> 1e-6), which our own Jacobi run accounts for completely."""
    sig = [("c1", "qv[1]"), ("plant", "x"), ("plant", "y"), ("plant", "phi")]
    lib = libcosim_run(packages["jacobi"], sig)
    ours, exact = direct["jacobi"], direct["gauss-seidel"]
    n = len(lib["plant.x"]) - 1
    assert n >= STEPS - 1
    # libcosim step s: the plant's state at t_s (our row s); a sampled output of sample s-1
    qv = lib["c1.qv[1]"][1:n + 1]
    assert np.max(np.abs(qv - ours.column("qv[1]")[:n])) < 1e-12
    r_d = ours.column("e_true.x")[0] + lib["plant.x"][0]
    assert np.max(np.abs((r_d - lib["plant.x"][:n]) - ours.column("e_true.x")[:n])) < 1e-12
    for a in ("y", "phi"):
        target = ours.column(f"e_true.{a}")[0] + lib[f"plant.{a}"][0]
        assert np.max(np.abs((target - lib[f"plant.{a}"][:n]) - ours.column(f"e_true.{a}")[:n])) < 1e-12
    gap_qv = np.max(np.abs(ours.column("qv[1]") - exact.column("qv[1]")))
    gap_x = np.max(np.abs(ours.column("e_true.x") - exact.column("e_true.x")))
    assert 1e-6 < gap_qv < 1e-4 and 1e-6 < gap_x < 1e-4


class FmpySspConventions(Component):
    """Wraps a component so that this master feeds it as fmpy.ssp does: every input is 0.0
    until the first step's outputs exist (fmpy.ssp initializes connectors to 0.0 and sets no
    input during initialization, so delay lines fill with 0.0)."""

    def __init__(self, inner):
        super().__init__(inner.name, inner.inputs, inner.outputs, inner.timing, inner.input_start)
        self.inner, self.steps = inner, 0

    def setup(self, start_time, step):
        self.steps = 0
        self.inner.setup(start_time, step)

    def exit_initialization(self):
        self.inner.exit_initialization()

    def set_inputs(self, values):    # during initialization and at step 0: zeros
        self.inner.set_inputs([0.0] * len(values) if self.steps == 0 else values)

    def do_step(self, t, h):
        self.steps += 1
        self.inner.do_step(t, h)

    def get_outputs(self):
        return self.inner.get_outputs()

    def terminate(self):
        self.inner.terminate()


def test_fmpy_ssp_runs_the_package_as_this_master_does_under_its_conventions(packages, direct):
    """fmpy.ssp.simulate_ssp on the Jacobi package (its parameter bindings passed as
    parameter_set, since fmpy.ssp does not apply them itself; the String parameter 'design'
    is left at the FMU's default 'VI', as fmpy.ssp cannot set strings) equals this master's
    Jacobi run of the same package under fmpy.ssp's start convention (inputs 0.0 until the
    first outputs, delay lines filled with 0.0) to 1e-12. That convention is the whole
    difference from the intended consistent start: about 1e-3 rad in q_v (measured and bounded
    here), decaying as the arm settles."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet
    path = packages["jacobi"]
    root = ET.fromstring(zipfile.ZipFile(path).read("SystemStructure.ssd"))
    pset = ParameterSet(name="bindings")
    for comp in root.iter(f"{{{NS['ssd']}}}Component"):
        for par in comp.iter(f"{{{NS['ssv']}}}Parameter"):
            string = par.find("ssv:String", NS)
            if string is not None:
                assert (par.get("name"), string.get("value")) == ("design", "VI")
                continue
            value = par.find("ssv:Real", NS)
            kind = "Real"
            if value is None:
                value, kind = par.find("ssv:Integer", NS), "Integer"
            p = Parameter(name=f"{comp.get('name')}.{par.get('name')}")
            p.type, p.value = kind, value.get("value")
            pset.parameters.append(p)
    res = simulate_ssp(str(path), stop_time=STOP, step_size=1e-4, parameter_set=pset)
    emulated = run_package(path, wrap=FmpySspConventions)
    n = STEPS - 1
    # fmpy.ssp row i: outputs after step i (a sampled output's sample i; the plant at t_i+1)
    assert np.max(np.abs(res["c1.qv[1]"][:n] - emulated.column("c1.qv[1]")[:n])) < 1e-12
    assert np.max(np.abs(res["plant.x"][:n] - emulated.column("plant.x")[1:n + 1])) < 1e-12
    intended = direct["jacobi"]
    start_effect = np.max(np.abs(res["c1.qv[1]"][:n] - intended.column("qv[1]")[:n]))
    assert 1e-4 < start_effect < 5e-3
    late = np.abs(res["c1.qv[1]"][n - 100:n] - intended.column("qv[1]")[n - 100:n]).max()
    assert late < 0.2 * start_effect


def bound_parameter_sets(path):
    """Every inline ``ssv:ParameterSet`` of the package's SSD as (component, set name,
    {parameter: value}), the values converted by their SSP type."""
    convert = {"Real": float, "Integer": int, "String": str,
               "Boolean": lambda v: v == "true"}
    root = ET.fromstring(zipfile.ZipFile(path).read("SystemStructure.ssd"))
    sets = []
    for comp in root.iter(f"{{{NS['ssd']}}}Component"):
        for pset in comp.iter(f"{{{NS['ssv']}}}ParameterSet"):
            values = {}
            for par in pset.iter(f"{{{NS['ssv']}}}Parameter"):
                (el,) = list(par)
                values[par.get("name")] = convert[el.tag.split("}")[1]](el.get("value"))
            sets.append((comp.get("name"), pset.get("name"), values))
    return sets


def test_one_parameter_set_name_carries_every_value(fmu_dir, tmp_path, monkeypatch):
    """Every component's parameter set is named after the scenario, so an engine that applies
    one named set to the whole system gets their union: exactly the values the export gave the
    writer (each block's FMU parameter values; dt and the compensated T_d = 58 steps of each
    delay line), with their types (Real, Integer, String)."""
    from wavecosim.cosim.app.system import ssp_export
    given = []
    write = ssp_export.write_ssp
    monkeypatch.setattr(ssp_export, "write_ssp",
                        lambda spec, out, **kw: given.append(spec) or write(spec, out, **kw))
    path = export_ssp("fig13", {"stop": STOP}, tmp_path / "fig13.ssp", fmu_dir=fmu_dir)
    (spec,) = given
    sets = bound_parameter_sets(path)
    assert [(c, name) for c, name, _ in sets] == [
        (c, "wave-no-virtual-inertia") for c in
        ("c1", "delay_c1_u_v_1_to_c2", "c2", "delay_c2_v_2_1_to_c1", "plant")]
    applied = {f"{c}.{k}": v for c, name, values in sets if name == "wave-no-virtual-inertia"
               for k, v in values.items()}
    expected = {f"{c.name}.{k}": v for c in spec.components for k, v in c.parameters.items()}
    for line in ("delay_c1_u_v_1_to_c2", "delay_c2_v_2_1_to_c1"):
        expected[f"{line}.dt"], expected[f"{line}.T_d"] = 1e-4, 58 * 1e-4
    # C#1 27, C#2 15, the plant 27 (11 of the robot, 16 of its environment), each delay line
    # 2: no name is bound twice
    assert applied == expected and len(applied) == sum(len(v) for *_, v in sets) == 73
    assert {k: type(v) for k, v in applied.items()} == {k: type(v) for k, v in expected.items()}
    assert (applied["c1.T_d"], applied["c2.T_d"], applied["plant.dt"]) == (0.006, 0.006, 1e-4)
    assert (applied["c1.design"], applied["c1.qbar_max_iter"]) == ("VI", 100)


def test_export_and_run_from_the_command_line(tmp_path, fmu_dir):
    """`wavecosim export-ssp fig13` writes the package; `wavecosim run FILE.ssp` runs it with
    this master and writes CSV and JSON; under Jacobi the hidden samples are warned about in
    one line each."""
    ssp = tmp_path / "fig13.ssp"
    out = subprocess.run([sys.executable, "-m", "wavecosim", "export-ssp", "fig13", "--out",
                          str(ssp), "--set", "stop=0.02", "--fmus", str(fmu_dir)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    run = subprocess.run([sys.executable, "-m", "wavecosim", "run", str(ssp), "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "fig13.csv").exists() and (tmp_path / "fig13.json").exists()
    assert "wavecosim: warning: connection c1.tau[2] -> plant.tau[2]: delay 0 steps gives an " \
           "effective latency of 1 steps under jacobi" in run.stderr


# -- hostile packages ------------------------------------------------------------------------

def rewrite(src: Path, dst: Path, change):
    """Copy an SSP, letting ``change(name, data)`` return (name, data) or None to drop it."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            new = change(item.filename, zin.read(item))
            if new is not None:
                zout.writestr(new[0], new[1])
    return dst


def edit_ssd(old: bytes, new: bytes):
    return lambda name, data: (name, data.replace(old, new, 1) if name == "SystemStructure.ssd"
                               else data)


@pytest.mark.parametrize("case, change, message", [
    ("absolute", None, "member '{absolute}' has an absolute path"),
    ("dotdot", lambda n, d: ("../../evil.txt", b"x") if n == "documentation/index.html" else (n, d),
     "member '../../evil.txt' contains '..'"),
    ("no-ssd", lambda n, d: None if n == "SystemStructure.ssd" else (n, d),
     "has no SystemStructure.ssd at its root"),
    ("bad-component", edit_ssd(b'endElement="plant"', b'endElement="plnat"'),
     "no component 'plnat'; closest: plant"),
    ("bad-connector", edit_ssd(b'endConnector="tau[2]"', b'endConnector="tau[7]"'),
     "component 'plant' has no input 'tau[7]'"),
    ("no-start", edit_ssd(b' startElement="c1"', b""), "connection 0: no startElement"),
    ("no-name", edit_ssd(b'Component name="c1"', b"Component"),
     "an ssd:Component with source 'resources/c1.fmu' has no name"),
    ("bad-ssd-xml", edit_ssd(b"<ssd:Elements>", b"<ssd:Elements"),
     "SystemStructure.ssd does not parse"),
    ("outside-source", edit_ssd(b'source="resources/c2.fmu"', b'source="../c2.fmu"'),
     "source '../c2.fmu' must be a relative path inside the package"),
])
def test_malformed_packages_are_refused(packages, tmp_path, unpack_root, case, change, message):
    """Each malformed package is refused with the message naming the offender, and nothing at
    all is written anywhere in this test's folder but the package itself: the package unpacks
    three folders deep in it (``unpack_root``), so a ``../../`` member would land inside it,
    and the absolute member names a path inside it too."""
    if case == "absolute":
        target = str(tmp_path / "a" / "evil.txt")
        change = (lambda n, d: (target, b"x") if n == "documentation/index.html" else (n, d))
        message = message.format(absolute=target)
    bad = rewrite(packages["jacobi"], tmp_path / f"{case}.ssp", change)
    before = tree(tmp_path)
    with pytest.raises((SspError, ArchiveError)) as err:
        load_ssp(bad)
    assert message in str(err.value)
    assert tree(tmp_path) == before


def test_fmu_with_unparsable_model_description_is_refused(packages, tmp_path):
    """An FMU inside the package whose modelDescription.xml is not XML: refused naming the
    component and the file."""
    def break_fmu(name, data):
        if name != "resources/c2.fmu":
            return name, data
        buf = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(data)) as zin, zipfile.ZipFile(buf, "w") as zout:
            for item in zin.infolist():
                body = zin.read(item)
                zout.writestr(item.filename, b"<not xml" if item.filename == "modelDescription.xml"
                              else body)
        return name, buf.getvalue()
    bad = rewrite(packages["jacobi"], tmp_path / "badfmu.ssp", break_fmu)
    with pytest.raises(SspError) as err:
        load_ssp(bad)
    assert "component 'c2'" in str(err.value) and "model description" in str(err.value)


def test_cli_refuses_a_hostile_package_in_one_line(packages, tmp_path):
    bad = rewrite(packages["jacobi"], tmp_path / "evil.ssp",
                  lambda n, d: ("../evil.txt", b"x") if n == "documentation/index.html" else (n, d))
    out = subprocess.run([sys.executable, "-m", "wavecosim", "run", str(bad), "--out",
                          str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "contains '..'" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and not (tmp_path / "evil.txt").exists()


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", ["fig7", "fig8", "reference-cross", "reference-law-on-c2",
                                  "fig9", "fig10"])
def test_every_scenario_exports_and_reimports_exactly(fmu_dir, tmp_path, name, scheme):
    """Every scenario (delays on waves, or on joint angles and torques for law (3)) exported for
    either scheme and run by this master equals the direct run with that scheme bit for bit
    on the joint angles (0.05 s). law (3) on C#2 diverges within that time: the direct run's
    divergence stop ends it first (a package carries no observers, so its run goes on until a
    component refuses a NaN); every row both have must agree."""
    path = export_ssp(name, {"stop": 0.05}, tmp_path / f"{name}.ssp", scheme=scheme,
                      fmu_dir=fmu_dir)
    res = run_package(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = run_scenario(name, {"stop": 0.05, "algorithm": scheme}, backend="inprocess")
    if ref.status == "complete":
        assert res.status == "complete" and len(res) == len(ref)
    else:
        assert ref.status == "unstable" and len(res) >= len(ref)
    n = len(ref)
    for i in (1, 2, 3):
        assert np.array_equal(res.column(f"plant.q[{i}]")[:n], ref.column(f"q[{i}]"))


# -- the engine's generic writer --------------------------------------------------------------

@pytest.fixture
def toy(tmp_path):
    """A system of the engine's own: ``a`` (sampled) feeds both inputs of ``b`` (continuous)
    from one output, each delayed 3 steps of 0.5 s. The FMU files are dummies: the writer
    copies them and never opens them."""
    fmus = {}
    for n in ("a", "b", "line"):
        fmus[n] = tmp_path / f"{n}.fmu"
        fmus[n].write_bytes(n.encode())
    line = DelayLine(fmus["line"], "in", "out", lambda steps, h: {"N": steps, "h": h})
    return SspSystem(
        "toy", "two components",
        [SspComponent("a", fmus["a"], "sampled", {"k": 2.5, "on": True, "mode": "x"}, (), ("y",)),
         SspComponent("b", fmus["b"], "continuous", {"n": 3}, ("u1", "u2"), ())],
        [SspConnection("a.y", "b.u1", 3), SspConnection("a.y", "b.u2", 3)],
        ["a", "b"], "jacobi", 0.5, 0.0, 2.0, line)


@pytest.mark.parametrize("scheme, order, steps, added", [
    ("jacobi", ["a", "b"], 1, (1, 1)),             # both hops out of a sampled component
    ("gauss-seidel", ["a", "b"], 3, (0, 0)),       # b steps after the delay line
    ("gauss-seidel", ["b", "a"], 2, (0, 1)),       # b steps first: reads the previous sample
])
def test_writer_compensates_each_delay_line_for_the_scheme(toy, scheme, order, steps, added):
    """A delay line right after its producer per delayed connection, uniquely named (two lines
    from ``a.y`` into ``b``), its delay D = 3 less what the scheme adds on the way."""
    layout = layout_ssp(replace(toy, scheme=scheme, order=order))
    names = ["delay_a_y_to_b", "delay_a_y_to_b_2"]
    i = order.index("a") + 1
    assert layout.order == order[:i] + names + order[i:]
    assert [(d.name, d.wanted, d.added, d.steps) for d in layout.delays] == [
        (n, 3, added, steps) for n in names]
    assert [layout.instances[n].parameters for n in names] == [{"N": steps, "h": 0.5}] * 2
    assert layout.links == [("a", "y", names[0], "in"), (names[0], "out", "b", "u1"),
                            ("a", "y", names[1], "in"), (names[1], "out", "b", "u2")]


@pytest.mark.parametrize("scheme, order", [("jacobi", ["a", "b"]), ("gauss-seidel", ["b", "a"])])
def test_a_delay_the_scheme_adds_anyway_is_a_plain_connection(toy, scheme, order):
    """One step out of a sampled component that has not stepped yet is what the scheme gives
    a direct connection: no delay line (which would add two under Jacobi), the link as is."""
    layout = layout_ssp(replace(toy, scheme=scheme, order=order,
                                connections=[SspConnection("a.y", "b.u1", 1)]))
    assert layout.delays == [] and layout.order == order
    assert layout.links == [("a", "y", "b", "u1")]


def test_writer_writes_the_package(toy, tmp_path):
    """Members: the SSD, each FMU file once under resources/ by its file name, no page when
    none is given; values typed Real, Boolean, String, Integer; one parameter-set name; the
    step, interval, scheme and timings in the annotations; no temporary file left."""
    out = write_ssp(toy, tmp_path / "pkg" / "toy.ssp")
    z = zipfile.ZipFile(out)
    assert z.namelist() == ["SystemStructure.ssd", "resources/a.fmu", "resources/b.fmu",
                            "resources/line.fmu"]
    assert z.read("resources/line.fmu") == b"line"
    assert bound_parameter_sets(out) == [
        ("a", "toy", {"k": 2.5, "on": True, "mode": "x"}),
        ("delay_a_y_to_b", "toy", {"N": 1, "h": 0.5}),
        ("delay_a_y_to_b_2", "toy", {"N": 1, "h": 0.5}),
        ("b", "toy", {"n": 3})]
    root = ET.fromstring(z.read("SystemStructure.ssd"))
    fixed = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                      "osp:FixedStepAlgorithm", NS)
    exp = root.find("ssd:DefaultExperiment", NS)
    assert (fixed.get("baseStepSize"), exp.get("startTime"), exp.get("stopTime")) == (
        "0.5", "0.0", "2.0")
    stepping = root.find("ssd:System/ssd:Annotations/ssc:Annotation/wc:Stepping", NS)
    assert (stepping.get("algorithm"), stepping.get("order")) == (
        "jacobi", "a delay_a_y_to_b delay_a_y_to_b_2 b")
    assert [c.get("timing") for c in stepping] == ["sampled", "sampled", "sampled", "continuous"]
    assert not [f for f in out.parent.iterdir() if f != out]
    page = write_ssp(toy, tmp_path / "doc.ssp", documentation=lambda layout: " ".join(layout.order))
    assert zipfile.ZipFile(page).read("documentation/index.html") == \
        b"a delay_a_y_to_b delay_a_y_to_b_2 b"


def _component(system, name, **change):
    return [replace(c, **change) if c.name == name else c for c in system.components]


@pytest.mark.parametrize("change, message", [
    (lambda s: replace(s, connections=[SspConnection("a.y", "c.u1")]),
     "system 'toy': connection a.y -> c.u1: no component 'c'; valid: a, b"),
    (lambda s: replace(s, connections=[SspConnection("a.yy", "b.u1")]),
     "system 'toy': connection a.yy -> b.u1: component 'a' has no output 'yy'; closest: y"),
    (lambda s: replace(s, connections=[SspConnection("a.y", "b.u3")]),
     "connection a.y -> b.u3: component 'b' has no input 'u3'; closest: u2, u1"),
    (lambda s: replace(s, connections=[SspConnection("a.y", "b.u1", 1.5)]),
     "connection a.y -> b.u1: delay must be a whole number of steps >= 0, not 1.5"),
    (lambda s: replace(s, delay_line=None),
     "connection a.y -> b.u1: delayed 3 steps, but no delay-line FMU is given"),
    (lambda s: replace(s, order=["a"]), "system 'toy': stepping order misses component 'b'"),
    (lambda s: replace(s, order=["a", "b", "a"]), "stepping order lists 'a' twice"),
    (lambda s: replace(s, order=["a", "bb"]), "stepping order names no component 'bb'; closest: b"),
    (lambda s: replace(s, components=[*s.components, s.components[0]]),
     "system 'toy': component 'a' is given twice"),
    (lambda s: replace(s, components=_component(s, "b", timing="later")),
     "component 'b': timing must be one of sampled, continuous, not 'later'"),
    (lambda s: replace(s, components=_component(s, "b", fmu=Path("/nonexistent/b.fmu"))),
     "component 'b': FMU '/nonexistent/b.fmu' not found"),
    (lambda s: replace(s, components=_component(s, "b", fmu=s.components[0].fmu.parent / "x"
                                                / "a.fmu")),
     "components 'a' and 'b': two FMU files"),
    (lambda s: replace(s, components=_component(s, "a", parameters={"k": [1.0]})),
     "component 'a', parameter 'k': value [1.0] is not a number, string or bool"),
    (lambda s: replace(s, scheme="zigzag"), "unknown algorithm 'zigzag'"),
])
def test_writer_refuses_naming_the_offender(toy, tmp_path, change, message):
    """Nothing is written: neither the package nor a temporary file."""
    bad = change(toy)
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "a.fmu").write_bytes(b"another a")
    with pytest.raises(ConfigurationError) as err:          # SspError but the scheme's
        write_ssp(bad, tmp_path / "out" / "toy.ssp")
    assert message in str(err.value)
    assert not (tmp_path / "out").exists()

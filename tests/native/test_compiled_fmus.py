"""The compiled FMUs (issue 18) one by one, through fmpy: validation, what the model description
and the archive say, equality with the blocks they port, the whole state, and the errors, whose
logged messages are those of the Python flavour word for word."""

import math
import random
import subprocess
import zipfile

import fmpy
import pytest
from fmpy.validation import validate_fmu

from wavecosim.cosim.fmu import FmuComponent, FmuError
from wavecosim.fmus.blocks import BLOCKS, fmu_parameter_values, resolve
from wavecosim.fmus.build import FMUS, read_config, source_hash
from wavecosim.fmus.compiled import platforms

KINDS = [spec.kind for spec in FMUS]
DT = 1e-4

#: Environments of the plant: none, a wall (tilted, damped, with friction), a hand, both.
WALL = {"k_w": 1e4, "c_w": 20.0, "c_t": 3.0, "wall_point": (0.78, 0.0),
        "wall_normal": (-1.0, 0.25)}
HAND = {"k_h": (50.0, 80.0, 2.0), "c_h": (5.0, 4.0, 0.3), "r_h": (0.7, 0.1, -1.0)}
CASES = [("plant", {}), ("plant", WALL), ("plant", HAND), ("plant", {**WALL, **HAND}),
         ("c1", {}), ("c1", {"design": "V", "M_v": 1.0}), ("c2", {"B": 55.0}),
         ("reference", {}), ("delay", {"T_d": 0.0003}), ("delay", {"T_d": 0.0}),
         ("environment", {**WALL, **HAND}),
         ("network", {"jitter": 3e-4, "loss": 0.05, "passivity": "on", "seed": 11}),
         ("network", {"p_gb": 0.05, "p_bg": 0.3, "loss_policy": "zero", "latency_added": 1})]


def path_of(folder, kind):
    return folder / next(s.file for s in FMUS if s.kind == kind)


def component(folder, kind, values=None, name=None):
    p = resolve(values or {})
    return FmuComponent(name or kind, path_of(folder, kind),
                        parameters=fmu_parameter_values(kind, p), timing=BLOCKS[kind].timing), p


def make_block(kind, p):
    """The block twin of an FMU of the paper's structure (a 1-signal delay line, a network of
    2 n = 6 signals)."""
    sizes = {"delay": 1, "network": 2 * len(p["l"])}
    return BLOCKS[kind](p, size=sizes[kind]) if kind in sizes else BLOCKS[kind](p)


def started(folder, kind, values=None):
    comp, p = component(folder, kind, values)
    comp.setup(0.0, DT)
    comp.exit_initialization()
    return comp, make_block(kind, p)


def inputs(block, rng, n, scale=0.05, wrench=0.0):
    """n input vectors near the block's start values; the plant also gets tip wrenches of up
    to ``wrench`` on half of the steps (zero on the others: its free-space path)."""
    rows = []
    for _ in range(n):
        u = [block.input_start[v] + rng.uniform(-scale, scale) for v in block.inputs]
        if block.kind == "plant":
            u[-3:] = [rng.uniform(-wrench, wrench) if rng.random() < 0.5 else 0.0
                      for _ in range(3)]
        rows.append(u)
    return rows


@pytest.mark.parametrize("kind", KINDS)
def test_every_compiled_fmu_passes_fmpy_validation(compiled_dir, kind):
    assert validate_fmu(str(path_of(compiled_dir, kind))) == []


@pytest.mark.parametrize("kind", KINDS)
def test_the_archive_carries_no_python_and_the_description_says_so(compiled_dir, fmu_dir, kind,
                                                                  tmp_path):
    """One linux64 binary with no Python in it (no Py symbol, no libpython needed), and a win64
    DLL exactly when the MinGW-w64 cross compiler was there to build it (tests/native/
    test_win64.py checks it), resources with only the build configuration (flavour
    "compiled"); the model description's variables (names, types, causalities, starts, units)
    and capability flags are those of the Python flavour, its description says what runs it."""
    path = path_of(compiled_dir, kind)
    ident = next(s.class_name for s in FMUS if s.kind == kind)
    win64 = [f"binaries/win64/{ident}.dll"] if "win64" in platforms() else []
    with zipfile.ZipFile(path) as z:
        assert sorted(z.namelist()) == sorted(["modelDescription.xml", f"binaries/linux64/{ident}.so",
                                               "resources/wavecosim_build.json", *win64])
        so = tmp_path / f"{ident}.so"   # never over a library another test has loaded
        so.write_bytes(z.read(f"binaries/linux64/{ident}.so"))
    dynamic = subprocess.run(["readelf", "-d", "--dyn-syms", str(so)], capture_output=True,
                             text=True, check=True).stdout
    assert "libpython" not in dynamic and " Py" not in dynamic and "_Py" not in dynamic
    config = read_config(path)
    assert config["shell"] == "compiled" and config["source_hash"] == source_hash()
    assert config["n_links"] == 3 and config["c2_joints"] == [1]
    ours = fmpy.read_model_description(str(path))
    theirs = fmpy.read_model_description(str(path_of(fmu_dir, kind)))
    assert "no Python needed" in ours.description
    for flag in ("needsExecutionTool", "canHandleVariableCommunicationStepSize",
                 "canGetAndSetFMUstate", "canSerializeFMUstate",
                 "canBeInstantiatedOnlyOncePerProcess", "modelIdentifier"):
        assert getattr(ours.coSimulation, flag) == getattr(theirs.coSimulation, flag), flag
    assert ours.coSimulation.needsExecutionTool is False
    assert ours.coSimulation.canGetAndSetFMUstate and ours.coSimulation.canSerializeFMUstate

    def table(md):
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial,
                 v.start, v.unit, v.description) for v in md.modelVariables]
    assert table(ours) == table(theirs)


@pytest.mark.parametrize("kind, values", CASES)
def test_compiled_fmu_equals_its_python_block_bit_for_bit(compiled_dir, kind, values):
    """300 steps of random inputs (and for the plant random tip wrenches, with walls and hands
    inside it): every output after every step, and the initial ones, equal the Python block's
    exactly (==: the C follows the Python's operations in order, built without contraction)."""
    comp, block = started(compiled_dir, kind, values)
    rng = random.Random(f"{kind}{sorted(values)}")
    try:
        assert comp.get_outputs() == block.get_outputs()
        for k, u in enumerate(inputs(block, rng, 300, wrench=20.0)):
            comp.set_inputs(u)
            comp.do_step(k * DT, DT)
            block.set_inputs(u)
            block.step(DT)
            assert comp.get_outputs() == block.get_outputs(), f"step {k}"
    finally:
        comp.terminate()


def test_plant_in_contact_moves_and_the_wall_pushes(compiled_dir):
    """The plant with a stiff wall crossing its start pose: the in-plant wrench is nonzero and
    pushes out along the normal, and the run still equals the block exactly (the contact code
    is exercised, not only free space)."""
    values = {"k_w": 1e5, "c_w": 50.0, "wall_point": (0.75, 0.0), "wall_normal": (-1.0, 0.0)}
    comp, block = started(compiled_dir, "plant", values)
    try:
        fx = comp.outputs.index("F_env.x")
        assert comp.get_outputs()[fx] < -100.0     # 1.2 cm inside a 1e5 N/m wall
        for k in range(200):
            comp.do_step(k * DT, DT)
            block.step(DT)
        assert comp.get_outputs() == block.get_outputs()
    finally:
        comp.terminate()


@pytest.mark.parametrize("kind, values", CASES[::2] + CASES[-1:])
def test_state_round_trip_and_state_vector_equal_the_python_flavour(compiled_dir, fmu_dir,
                                                                     kind, values):
    """fmi2GetFMUstate after 30 steps, 30 more, fmi2SetFMUstate: the same 30 again replay
    identically; so does the serialized state. The state vector (the floats of the JSON state)
    equals the Python flavour's after the same steps, element for element; not for the network
    block, whose C state holds its integers (generator, counters, packet times) as doubles in a
    fixed layout where the Python's holds ints and a variable list of packets in flight."""
    comp, block = started(compiled_dir, kind, values)
    python, _ = started(fmu_dir, kind, values)
    rows = inputs(block, random.Random(7), 60, wrench=5.0)
    try:
        for k in range(30):
            for c in (comp, python):
                c.set_inputs(rows[k])
                c.do_step(k * DT, DT)
        if kind != "network":
            assert comp.state_vector() == python.state_vector()
        handle = comp._fmu.getFMUstate()
        blob = comp.get_state()

        def replay():
            out = []
            for k in range(30, 60):
                comp.set_inputs(rows[k])
                comp.do_step(k * DT, DT)
                out.append(comp.get_outputs())
            return out

        first = replay()
        comp._fmu.setFMUstate(handle)
        assert replay() == first
        comp._fmu.freeFMUstate(handle)
        comp.set_state(blob)
        assert replay() == first
        if kind != "network":   # its vector holds integers too (see above)
            perturbed = [x + 1e-3 for x in comp.state_vector()]    # written back through json
            comp.set_state_vector(perturbed)
            assert comp.state_vector() == perturbed
    finally:
        comp.terminate()
        python.terminate()

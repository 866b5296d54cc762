"""The blocks' interfaces are declared once (`fmus.layout`, each block class's LAYOUT) and both
flavours follow the declaration slot by slot:

* ``fmus/compiled/wc_layout.h``, which the compiled blocks index their inputs, outputs and
  state with, is exactly what the declarations generate (regenerate it with
  ``python -m wavecosim.fmus.cbuild``);
* each Python block's variables, outputs and flattened state have the declared sizes and names,
  for several structures;
* the two flavours' FMUs, driven with the same inputs, hold the same FMU state: every slot of
  the block's state equal (``==``), in the declared order, for every block kind; so a block
  whose C reads or writes another slot than the Python fails here by the slot's name.
"""

from __future__ import annotations

import json
import math
import random

import pytest

from wavecosim.fmus import cbuild
from wavecosim.fmus.blocks import BLOCKS, resolve
from wavecosim.fmus.layout import Shape, flatten

from test_fmus import DT, inputs, started

#: The structures tried: (number of links, C#2's joints).
STRUCTURES = [(3, (1,)), (4, (1, 2)), (2, (2,)), (5, (1, 3, 5))]


def test_the_c_header_is_the_declarations():
    """wc_layout.h, compiled into every compiled block, equals the header the declarations
    generate, character for character."""
    assert cbuild.LAYOUT_HEADER.read_text() == cbuild.layout_header(), \
        "fmus/compiled/wc_layout.h is stale: run `python -m wavecosim.fmus.cbuild`"


def _block(kind: str, n: int, c2: tuple[int, ...]):
    values = {"c2_joints": c2}
    if n != 3:
        values.update(l=[0.5] * n, m=[1.0] * n, q0=[0.3] * n)
    p = resolve(values)
    cls = BLOCKS[kind]
    return cls(p, size=2 * n) if kind in ("delay", "network") else cls(p)


@pytest.mark.parametrize("kind", sorted(BLOCKS))
@pytest.mark.parametrize("n, c2", STRUCTURES)
def test_python_blocks_follow_their_declaration(kind, n, c2):
    """Names, output values and the flattened state have the declared sizes; the names are the
    declared ones in the declared order (group by group); the declared slices of the inputs
    and outputs tile them without gap."""
    block = _block(kind, n, c2)
    decl = BLOCKS[kind].LAYOUT
    c2_0 = tuple(j - 1 for j in c2)
    expected = {"plant": Shape(tuple(range(n))), "reference": Shape(tuple(range(n))),
                "environment": Shape(()), "delay": Shape((), w=2 * n, N=getattr(block, "N", 0)),
                "network": Shape((), w=2 * n, P=60)}.get(   # T_d = 6 ms: 60 samples
        kind, Shape(tuple(range(n)), tuple(j for j in range(n) if j not in c2_0), c2_0))
    assert block.shape == expected
    shape = block.shape
    for part, names in (("inputs", block.inputs), ("outputs", block.outputs)):
        assert list(names) == decl.names(part, shape)
        spans = sorted(decl.offsets(part, shape).values())
        assert sum(size for _, size in spans) == len(names)
        assert all(a + s == b for (a, s), (b, _) in zip(spans, spans[1:]))
    assert len(block.get_outputs()) == len(block.outputs)
    state = flatten(block.get_state())
    assert len(state) == decl.size("state", shape)
    assert all(isinstance(x, (int, float)) for x in state)
    # an integer group holds ints, the others floats (what state_floats counts)
    kinds = [g.integer for g in decl.state for _ in g.names(shape)]
    assert [isinstance(x, int) for x in state] == kinds


#: The network with packets that overtake each other and get lost (so that the order of the
#: packets in flight is tested), its delay 6 ms: 60 samples, 80 with the jitter.
NETWORK = {"jitter": 0.002, "loss": 0.2, "seed": 3}


@pytest.mark.parametrize("kind", sorted(BLOCKS))
def test_both_flavours_hold_the_same_state_slot_by_slot(kind, fmu_dir, compiled_dir):
    """Each flavour's FMU of a kind, given the same inputs for 20 steps (seeded, near the start
    values, the plant with tip wrenches), serializes a state whose block entry, flattened, is
    equal slot for slot (==, the same JSON type, NaN-free), and whose inputs are equal: the
    declared state order holds in the Python core and in the C block alike (the delay line's
    ring turned to start at its oldest row, the network's packets in flight listed by arrival
    then send index). A mismatch names the slot."""
    states = []
    for folder in (fmu_dir, compiled_dir):
        comp, block = started(folder, kind, NETWORK if kind == "network" else None)
        try:
            for k, u in enumerate(inputs(block, random.Random(7), 20, wrench=2.0)):
                comp.set_inputs(u)
                comp.do_step(k * DT, DT)
            state = json.loads(comp.get_state())
            states.append((flatten(state["block"]), state["inputs"]))
        finally:
            comp.terminate()
    (py_block, py_in), (c_block, c_in) = states
    assert len(py_block) == len(c_block) and len(py_block) > 0
    decl = BLOCKS[kind].LAYOUT
    shape = _shape_of(kind)
    names = decl.names("state", shape)
    assert len(names) == len(py_block)
    wrong = [(name, a, b) for name, a, b in zip(names, py_block, c_block)
             if not (a == b and type(a) is type(b) and not (isinstance(a, float) and math.isnan(a)))]
    assert wrong == []
    assert py_in == c_in


def _shape_of(kind: str) -> Shape:
    """The paper's structure (3 links, C#2 on joint 1) as each kind sees it (the delay line:
    one signal, T_d/dt = 60 samples by default)."""
    if kind in ("delay", "network"):
        return Shape((), w=6, P=80) if kind == "network" else Shape((), w=1, N=60)
    if kind == "environment":
        return Shape(())
    return Shape((0, 1, 2), (1, 2), (0,))

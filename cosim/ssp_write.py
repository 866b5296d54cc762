"""Any system of FMU components written as an SSP 1.0 package (the reader is `cosim.ssp`).

No FMI tool in common use has delayed connections, and SSP has no way to write a delay, so the
writer replaces every delayed connection ``P -(D steps)-> C`` by ``P -> X -> C`` through an
instance ``X`` of a delay-line FMU that the caller describes (`DelayLine`), stepped right after
its producer. The engines that run an SSP step every component from the values of the previous
communication point (a Jacobi scheme: libcosim's fixed-step algorithm, fmpy.ssp), which adds one
step of latency to every connection out of a sampled component. The writer compensates inside
the delay line: its delay is ``N_d = D - L1 - L2``, where ``L1`` and ``L2`` are the latencies the
target scheme adds on ``P -> X`` and ``X -> C`` (computed with the master's own rule,
`cosim.algorithm`), so the connection keeps exactly ``D`` steps. A connection whose delay is
exactly the latency the scheme adds on it anyway (one step out of a sampled component that has
not stepped yet) is written as a plain connection. ``scheme="gauss-seidel"`` is
for sequential engines (this master), which then reproduce the direct run exactly.

Types: each connector is written with its variable's SSP 1.0 type (`cosim.ssd.SspType`:
``ssc:Real`` unless a component's ``types`` say otherwise), an enumeration's type declared once
in the SSD's ``ssd:Enumerations``, and each parameter value with its type (``ssv:Enumeration``
by item name, ``ssv:Binary`` in hexadecimal). The delay line carries Real values: a delayed
connection of another kind is refused, naming it and its type. `SspSystem.from_system` writes
a connector for every input a connection feeds and every output (engines record connectors),
except an output that no connection reads whose type is String, Enumeration or Binary: an
engine that cannot handle such a type refuses the whole package for any connector of it
(libcosim aborts on an ``ssc:Enumeration`` or ``ssc:Binary`` connector, fmpy.ssp fails on
an ``ssc:String`` one), which for an unread output would be for nothing.

Package layout: ``SystemStructure.ssd`` at the root (components, connectors, connections,
parameter values bound inline, the OSP fixed-step annotation that libcosim reads, and a
``org.wavecosim`` annotation with the scheme, stepping order and component timings that this
master reads back), the FMUs under ``resources/`` (by file name), and, when given,
``documentation/index.html``. Every component's ``ssv:ParameterSet`` carries the same name, the
system's: an engine that applies one named parameter set to the whole system gets every value.
"""

from __future__ import annotations

import numbers
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .latency import canonical_algorithm, effective_latency, newest_lag
from .component import TIMINGS
from .connection import split_endpoint
from .errors import WiringError, closest_hint
from .files import atomic_path
from .ssd import (INT_RANGE, WAVECOSIM_ANNOTATION, SspError, SspType, check_endpoint, qname,
                  real, ssp_type, sub)
from .system import System

__all__ = ["SspComponent", "SspConnection", "DelayLine", "SspSystem", "DelayInstance",
           "SspLayout", "layout_ssp", "ssd_text", "write_ssp", "component_types"]


#: the types of an output that no connection reads that are still written as connectors
RECORDED = ("Real", "Integer", "Boolean")


@dataclass(frozen=True)
class SspComponent:
    """One FMU instance of the package.

    Parameters
    ----------
    name : str
        Instance name, unique in the system.
    fmu : path-like
        The FMU file; stored as ``resources/<its file name>``.
    timing : {"sampled", "continuous"}
        What its outputs after a step describe (`cosim.component`); sets the compensation of
        the delay lines it feeds, and this master reads it back.
    parameters : mapping of str to value
        FMU parameter values (and start values of inputs), bound inline: with the type
        ``types`` gives them, else by their Python type as Real, Integer, String or Boolean.
    inputs, outputs : sequence of str
        Its connectors.
    types : mapping of str to SspType, optional
        The SSP type of connectors and parameters by name (`component_types` reads them off
        an FMU component); a connector not named is ``ssc:Real``.
    """

    name: str
    fmu: Path
    timing: str
    parameters: Mapping[str, Any]
    inputs: Sequence[str]
    outputs: Sequence[str]
    types: Mapping[str, SspType] = field(default_factory=dict)


@dataclass(frozen=True)
class SspConnection:
    """A connection ``"component.output" -> "component.input"``, delayed ``delay_steps``."""

    source: str
    target: str
    delay_steps: int = 0


@dataclass(frozen=True)
class DelayLine:
    """The delay-line FMU that carries the delayed connections.

    Parameters
    ----------
    fmu : path-like
        The FMU file.
    input, output : str
        Its input and output connector.
    parameters : callable
        ``parameters(steps, step)``: its parameter values for a delay of ``steps`` whole steps
        (already compensated for the scheme) of ``step`` seconds.
    timing : {"sampled", "continuous"}
        Its timing; a delay line samples its input.
    """

    fmu: Path
    input: str
    output: str
    parameters: Callable[[int, float], Mapping[str, Any]]
    timing: str = "sampled"


@dataclass(frozen=True)
class SspSystem:
    """A system to write as an SSP package.

    Parameters
    ----------
    name : str
        System name; also the name of every component's parameter set.
    description : str
    components : sequence of SspComponent
    connections : sequence of SspConnection
    order : sequence of str
        Stepping order, a permutation of the component names.
    scheme : {"jacobi", "gauss-seidel"}
        The stepping scheme of the engines the package is meant for (aliases accepted).
    step, start, stop : float
        Communication step and experiment interval in s.
    delay_line : DelayLine, optional
        Needed when a connection is delayed.
    """

    name: str
    description: str
    components: Sequence[SspComponent]
    connections: Sequence[SspConnection]
    order: Sequence[str]
    scheme: str
    step: float
    start: float
    stop: float
    delay_line: DelayLine | None = None

    @classmethod
    def from_system(cls, system: System, *, name: str, description: str,
                    fmus: Mapping[str, Path], parameters: Mapping[str, Mapping[str, Any]],
                    scheme: str, delay_line: DelayLine | None = None) -> "SspSystem":
        """An engine `System` with the FMU file and parameter values of each component (by
        name); connections, stepping order and time grid are the system's, the types of
        connectors and parameters each component's (`component_types`)."""
        for what, given in (("FMU file", fmus), ("parameter values", parameters)):
            missing = [n for n in system.components if n not in given]
            if missing:
                raise SspError(f"system {name!r}: no {what} for component {missing[0]!r}")
        # an input no connection feeds keeps its start value: no connector (fmpy.ssp would
        # connect an undeclared-source input connector to whatever it resolved last); every
        # output is one (engines record connectors), but an unread String, Enumeration or
        # Binary output: an engine that cannot handle the type refuses the whole package for
        # it (libcosim an Enumeration or Binary connector, fmpy.ssp a String one)
        fed = {c.target for c in system.connections}
        read = {c.source for c in system.connections}
        components = []
        for n, c in system.components.items():
            types = component_types(c)
            outputs = [v for v in c.outputs if f"{n}.{v}" in read
                       or types.get(v, SspType("Real")).name in RECORDED]
            components.append(SspComponent(n, fmus[n], c.timing, parameters[n],
                                           [v for v in c.inputs if f"{n}.{v}" in fed],
                                           outputs, types))
        connections = [SspConnection(c.source, c.target, c.delay_steps(system.step))
                       for c in system.connections]
        return cls(name, description, components, connections, system.stepping_order, scheme,
                   system.step, system.start, system.stop, delay_line)


def component_types(component) -> dict[str, SspType]:
    """The SSP types of a component's connectors and parameters that are not Real: an FMU
    component's (``interface``: enumerations with their declared type's name and items,
    parameters too), else those its `Component.types` name (connectors only)."""
    iface = getattr(component, "interface", None)
    if iface is None:
        return {v: ssp_type(t) for v, t in component.types.items() if ssp_type(t).name != "Real"}
    out = {}
    for port in (*iface.inputs, *iface.outputs, *iface.parameters.values()):
        declared = getattr(getattr(port, "variable", None), "declaredType", None)
        t = ssp_type(port.type, port.items, getattr(declared, "name", None))
        if t.name != "Real" or t.variable != "Float64":
            out[port.name] = t
    return out


@dataclass(frozen=True)
class DelayInstance:
    """A delay line the writer inserted: ``source -> name -> target``.

    Attributes
    ----------
    wanted : int
        The connection's delay D in steps.
    added : (int, int)
        Latency L1, L2 the scheme adds on the way into and out of the delay line.
    steps : int
        The delay line's own delay, ``D - L1 - L2``.
    """

    name: str
    source: str
    target: str
    wanted: int
    added: tuple[int, int]
    steps: int


@dataclass(frozen=True)
class SspLayout:
    """What the package holds: every instance in stepping order (delay lines included, right
    after their producers), the connections as (component, connector, component, connector),
    and the delay lines inserted."""

    system: SspSystem
    scheme: str
    instances: dict[str, SspComponent]
    links: list[tuple[str, str, str, str]]
    delays: list[DelayInstance]

    @property
    def order(self) -> list[str]:
        """The stepping order of the package."""
        return list(self.instances)


def write_ssp(system: SspSystem, out: str | Path, *,
              documentation: str | Callable[[SspLayout], str] | None = None) -> Path:
    """Write ``system`` as the SSP package ``out`` (atomically); return its path.

    Parameters
    ----------
    documentation : str or callable, optional
        The HTML of ``documentation/index.html``, or a function of the `SspLayout` returning
        it (for a page that shows the delay lines); no page when None.

    Raises
    ------
    SspError
        Naming the component, connector, parameter or FMU file at fault.
    """
    layout = layout_ssp(system)
    resources = _resources(layout)
    ssd = ssd_text(layout)
    page = documentation(layout) if callable(documentation) else documentation
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for member in sorted(resources):
            z.write(resources[member], member)
        if page is not None:
            z.writestr("documentation/index.html", page)
    return out


# -- layout: checks, delay lines, compensation ------------------------------------------------

def layout_ssp(system: SspSystem) -> SspLayout:
    """Check ``system`` and lay out its package: a delay-line instance for every delayed
    connection, compensated for the scheme (module docstring)."""
    scheme = canonical_algorithm(system.scheme)
    comps = _checked_components(system)
    connections = [_checked_connection(system, comps, c) for c in system.connections]
    order, links, pending = _insert_delay_lines(system, comps, connections)
    pos = {name: i for i, name in enumerate(order)}
    delays = [_compensate(system, scheme, comps[conn[0]].timing, pos, x, conn)
              for x, conn in pending]
    line = system.delay_line
    lines = {d.name: SspComponent(d.name, line.fmu, line.timing,
                                  dict(line.parameters(d.steps, system.step)),
                                  (line.input,), (line.output,)) for d in delays}
    instances = {name: comps[name] if name in comps else lines[name] for name in order}
    return SspLayout(system, scheme, instances, links, delays)


def _checked_components(system: SspSystem) -> dict[str, SspComponent]:
    """The components by name; the names unique, the order a permutation of them."""
    comps: dict[str, SspComponent] = {}
    for c in system.components:
        if c.name in comps:
            raise SspError(f"system {system.name!r}: component {c.name!r} is given twice")
        if c.timing not in TIMINGS:
            raise SspError(f"system {system.name!r}: component {c.name!r}: timing must be one of "
                           f"{', '.join(TIMINGS)}, not {c.timing!r}")
        comps[c.name] = c
    order = list(system.order)
    for name in order:
        if name not in comps:
            raise SspError(f"system {system.name!r}: stepping order names no component {name!r}"
                           + closest_hint(name, comps))
        if order.count(name) > 1:
            raise SspError(f"system {system.name!r}: stepping order lists {name!r} twice")
    missing = [n for n in comps if n not in order]
    if missing:
        raise SspError(f"system {system.name!r}: stepping order misses component {missing[0]!r}")
    return comps


def _checked_connection(system: SspSystem, comps: Mapping[str, SspComponent],
                        conn: SspConnection) -> tuple[str, str, str, str, int]:
    """(source, output, target, input, delay steps) of a connection between known connectors."""
    where = f"system {system.name!r}: connection {conn.source} -> {conn.target}"
    try:
        (src, var), (dst, dvar) = split_endpoint(conn.source), split_endpoint(conn.target)
    except WiringError as exc:
        raise SspError(f"{where}: {exc}") from None
    check_endpoint(where, comps, src, var, "output")
    check_endpoint(where, comps, dst, dvar, "input")
    a, b = _connector_type(comps[src], var), _connector_type(comps[dst], dvar)
    if _kind(a) != _kind(b):
        raise SspError(f"{where}: an output of {a.shown} cannot feed an input of {b.shown}")
    d = conn.delay_steps
    if isinstance(d, bool) or not isinstance(d, numbers.Integral) or d < 0:
        raise SspError(f"{where}: delay must be a whole number of steps >= 0, not {d!r}")
    if d > 0 and system.delay_line is None:
        raise SspError(f"{where}: delayed {d} steps, but no delay-line FMU is given")
    return src, var, dst, dvar, int(d)


def _connector_type(comp: SspComponent, connector: str) -> SspType:
    return comp.types.get(connector) or SspType("Real")


def _kind(t: SspType) -> str:
    """Integer and Enumeration connect (as in this master); any other two types do not."""
    return "Integer" if t.name == "Enumeration" else t.name


def _insert_delay_lines(system, comps, connections):
    """The stepping order with each delay line right after its producer, the links, and the
    delay lines to compensate as (name, connection)."""
    order: list[str] = []
    links: list[tuple[str, str, str, str]] = []
    pending: list[tuple[str, tuple]] = []
    taken = set(comps)
    line = system.delay_line
    scheme = canonical_algorithm(system.scheme)
    pos = {name: i for i, name in enumerate(system.order)}
    # a delay the scheme adds anyway on the direct connection needs no delay line
    connections = [(src, var, dst, dvar, 0 if d == effective_latency(0, newest_lag(
        comps[src].timing, pos[src] < pos[dst], scheme)) else d)
        for src, var, dst, dvar, d in connections]
    for name in system.order:
        order.append(name)
        for src, var, dst, dvar, d in connections:
            if d > 0 and src == name:
                carried = _connector_type(comps[src], var)
                if carried.name != "Real":
                    raise SspError(
                        f"system {system.name!r}: connection {src}.{var} -> {dst}.{dvar}: "
                        f"delayed {d} steps, but it carries {carried.shown} values and the "
                        f"delay-line FMU carries Real values only: export it without the "
                        f"delay, or delay the value inside a component")
                x = _unique(f"delay_{src}_{var}_to_{dst}".replace("[", "_").replace("]", "")
                            .replace(".", "_"), taken)
                order.append(x)
                links += [(src, var, x, line.input), (x, line.output, dst, dvar)]
                pending.append((x, (src, var, dst, dvar, d)))
    links += [(src, var, dst, dvar) for src, var, dst, dvar, d in connections if d == 0]
    return order, links, pending


def _unique(name: str, taken: set[str]) -> str:
    """``name``, or ``name_2``, ``name_3``... when taken (two delayed connections from one
    output into one component); recorded as taken."""
    candidate, i = name, 1
    while candidate in taken:
        i += 1
        candidate = f"{name}_{i}"
    taken.add(candidate)
    return candidate


def _compensate(system, scheme, source_timing, pos, x, conn) -> DelayInstance:
    """The delay line ``x`` on the connection ``conn``, shortened by the latency the scheme
    adds on the way into it and out of it."""
    src, var, dst, dvar, wanted = conn
    line = system.delay_line
    l1 = effective_latency(0, newest_lag(source_timing, pos[src] < pos[x], scheme))
    l2 = effective_latency(0, newest_lag(line.timing, pos[x] < pos[dst], scheme))
    steps = wanted - l1 - l2
    if steps < 0:
        raise SspError(
            f"system {system.name!r}: connection {src}.{var} -> {dst}.{dvar}: cannot export "
            f"its delay of {wanted} steps for {scheme}: the scheme itself adds {l1 + l2} steps "
            f"on the way through a delay line; use a delay of at least {l1 + l2} steps")
    return DelayInstance(x, src, dst, wanted, (l1, l2), steps)


def _resources(layout: SspLayout) -> dict[str, Path]:
    """Package member -> FMU file, each file present and each member name used by one file."""
    resources: dict[str, Path] = {}
    owner: dict[str, str] = {}
    for inst in layout.instances.values():
        path = Path(inst.fmu)
        member = _resource(inst)
        if not path.is_file():
            raise SspError(f"component {inst.name!r}: FMU {str(path)!r} not found")
        if member in resources and resources[member].resolve() != path.resolve():
            raise SspError(f"components {owner[member]!r} and {inst.name!r}: two FMU files "
                           f"{str(resources[member])!r} and {str(path)!r} have the same name "
                           f"{path.name!r}")
        resources.setdefault(member, path)
        owner.setdefault(member, inst.name)
    return resources


def _resource(inst: SspComponent) -> str:
    return f"resources/{Path(inst.fmu).name}"


# -- the SSD ---------------------------------------------------------------------------------

def ssd_text(layout: SspLayout) -> str:
    """``SystemStructure.ssd`` of the layout, as UTF-8 text with its XML declaration."""
    s = layout.system
    enumerations = _enumerations(layout)
    root = ET.Element(qname("ssd:SystemStructureDescription"), {"version": "1.0", "name": s.name})
    sysel = sub(root, "ssd:System", name=s.name, description=s.description)
    elements = sub(sysel, "ssd:Elements")
    for inst in layout.instances.values():
        _component_element(elements, inst, s.name)
    connections = sub(sysel, "ssd:Connections")
    for src, var, dst, dvar in layout.links:
        sub(connections, "ssd:Connection", startElement=src, startConnector=var,
            endElement=dst, endConnector=dvar)
    note = sub(sub(sysel, "ssd:Annotations"), "ssc:Annotation", type=WAVECOSIM_ANNOTATION)
    stepping = sub(note, "wc:Stepping", algorithm=layout.scheme, order=" ".join(layout.order),
                   scenario=s.name)
    for inst in layout.instances.values():
        sub(stepping, "wc:Component", name=inst.name, timing=inst.timing)
    if enumerations:
        declared = sub(root, "ssd:Enumerations")
        for enum_name, items in enumerations.items():
            el = sub(declared, "ssc:Enumeration", name=enum_name)
            for item, value in items:
                sub(el, "ssc:Item", name=item, value=value)
    exp = sub(root, "ssd:DefaultExperiment", startTime=real(s.start), stopTime=real(s.stop))
    osp = sub(sub(exp, "ssd:Annotations"), "ssc:Annotation", type="com.opensimulationplatform")
    sub(sub(osp, "osp:Algorithm"), "osp:FixedStepAlgorithm", baseStepSize=real(s.step))
    ET.indent(root)
    text = ET.tostring(root, encoding="unicode", xml_declaration=False)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + text + "\n"


def _enumerations(layout: SspLayout) -> dict[str, tuple]:
    """The SSD's ``ssd:Enumerations``: the name of every enumeration that a connector or a
    parameter value of the package uses, with its items (two different enumerations of one
    name are refused, naming both users; so is an item beyond 32 bits)."""
    found: dict[str, tuple] = {}
    user: dict[str, str] = {}
    for inst in layout.instances.values():
        for var in (*inst.inputs, *inst.outputs, *inst.parameters):
            t = inst.types.get(var)
            if t is None or t.name != "Enumeration":
                continue
            where = f"component {inst.name!r}, {var!r}"
            if t.enumeration in found and found[t.enumeration] != t.items:
                raise SspError(f"{user[t.enumeration]} and {where}: two enumerations named "
                               f"{t.enumeration!r} with different items "
                               f"({_items(found[t.enumeration])}; {_items(t.items)})")
            for item, value in t.items:
                if not INT_RANGE[0] <= value <= INT_RANGE[1]:
                    raise SspError(f"{where}: enumeration {t.enumeration!r} has item {item!r} = "
                                   f"{value}, which SSP 1.0's 32-bit item values cannot hold")
            found.setdefault(t.enumeration, t.items)
            user.setdefault(t.enumeration, where)
    return found


def _items(items) -> str:
    return ", ".join(f"{n} = {v}" for n, v in items)


def _connector(connectors: ET.Element, name: str, kind: str, t: SspType | None) -> None:
    el = sub(connectors, "ssd:Connector", name=name, kind=kind)
    if t is None or t.name == "Real":
        sub(el, "ssc:Real")
    elif t.name == "Enumeration":
        sub(el, "ssc:Enumeration", name=t.enumeration)
    else:
        sub(el, f"ssc:{t.name}")


def _component_element(elements: ET.Element, inst: SspComponent, set_name: str) -> None:
    """An ``ssd:Component`` with its connectors and its parameter values bound inline as the
    parameter set ``set_name``."""
    comp = sub(elements, "ssd:Component", name=inst.name, type="application/x-fmu-sharedlibrary",
               source=_resource(inst))
    connectors = sub(comp, "ssd:Connectors")
    for kind, names in (("input", inst.inputs), ("output", inst.outputs)):
        for v in names:
            _connector(connectors, v, kind, inst.types.get(v))
    if not inst.parameters:
        return
    values = sub(sub(sub(comp, "ssd:ParameterBindings"), "ssd:ParameterBinding"),
                 "ssd:ParameterValues")
    params = sub(sub(values, "ssv:ParameterSet", version="1.0", name=set_name), "ssv:Parameters")
    for name, value in inst.parameters.items():
        par = sub(params, "ssv:Parameter", name=name)
        t = inst.types.get(name)
        if t is not None:
            _typed_value(par, inst.name, name, value, t)
        elif isinstance(value, bool):
            sub(par, "ssv:Boolean", value="true" if value else "false")
        elif isinstance(value, str):
            sub(par, "ssv:String", value=value)
        elif isinstance(value, numbers.Integral):
            sub(par, "ssv:Integer", value=_int32(inst.name, name, value, "Integer"))
        elif isinstance(value, numbers.Real):
            sub(par, "ssv:Real", value=real(value))
        else:
            raise SspError(f"component {inst.name!r}, parameter {name!r}: value {value!r} is "
                           f"not a number, string or bool")


def _typed_value(par: ET.Element, comp: str, name: str, value, t: SspType) -> None:
    """The ``ssv:`` value of a parameter of type ``t``, refused naming it unless of that type
    and within what SSP 1.0 can write."""
    where = f"component {comp!r}, parameter {name!r}"
    number = isinstance(value, numbers.Real) and not isinstance(value, bool)
    ok = {"Real": number,
          "Integer": isinstance(value, numbers.Integral) and not isinstance(value, bool),
          "Boolean": isinstance(value, bool), "String": isinstance(value, str),
          "Binary": isinstance(value, (bytes, bytearray)),
          "Enumeration": isinstance(value, (str, numbers.Integral))
          and not isinstance(value, bool)}[t.name]
    if not ok:
        raise SspError(f"{where}: value {value!r} is no {t.shown} value")
    if t.name == "Real":
        sub(par, "ssv:Real", value=real(value))
    elif t.name == "Integer":
        sub(par, "ssv:Integer", value=_int32(comp, name, value, t.shown))
    elif t.name == "Boolean":
        sub(par, "ssv:Boolean", value="true" if value else "false")
    elif t.name == "String":
        sub(par, "ssv:String", value=value)
    elif t.name == "Binary":
        sub(par, "ssv:Binary", value=bytes(value).hex())
    else:                              # an enumeration: by its item's name, as SSV wants
        names = dict(t.items)
        if isinstance(value, numbers.Integral):
            item = next((n for n, v in t.items if v == value), None)
            if item is None:
                raise SspError(f"{where}: {value} is no item of enumeration "
                               f"{t.enumeration!r} ({_items(t.items)})")
        elif value in names:
            item = value
        else:
            raise SspError(f"{where}: {value!r} is no item of enumeration {t.enumeration!r} "
                           f"({_items(t.items)})")
        sub(par, "ssv:Enumeration", value=item, name=t.enumeration)


def _int32(comp: str, name: str, value, shown: str) -> int:
    """An ``ssv:Integer`` value: SSP 1.0 writes it as a 32-bit ``xs:int``."""
    value = int(value)
    if not INT_RANGE[0] <= value <= INT_RANGE[1]:
        raise SspError(f"component {comp!r}, parameter {name!r}: {shown} value {value} is "
                       f"outside what SSP 1.0's ssv:Integer holds ({INT_RANGE[0]} .. "
                       f"{INT_RANGE[1]}, 32 bits)")
    return value

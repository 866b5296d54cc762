"""The system as an SSP 1.0 package, and SSP packages as systems for this master.

No FMI tool in common use has delayed connections, and SSP has no way to write a delay, so the
export replaces every delayed connection ``P -(D steps)-> C`` by ``P -> X -> C`` through an
instance ``X`` of the delay-line FMU. The engines that run an SSP step every component from the
values of the previous communication point (a Jacobi scheme: libcosim's fixed-step algorithm,
fmpy.ssp), which adds one step of latency to every connection out of a sampled component. The
export compensates inside the delay line: its delay is ``N_d = D - L1 - L2``, where ``L1`` and
``L2`` are the latencies the target scheme adds on ``P -> X`` and ``X -> C`` (computed with the
master's own rule, `cosim.algorithm`), so the wave channel keeps exactly ``T_d``. What no delay
line can remove is the step a Jacobi engine adds to the local loops (controller -> plant, no
delay to take it from): an exported system run in such an engine equals this master's run with
``algorithm = "jacobi"``, not its Gauss-Seidel run. ``scheme="gauss-seidel"`` exports for
sequential engines (this master) and then reproduces the direct run exactly.

Package layout: ``SystemStructure.ssd`` at the root (components, connectors, connections,
parameter values bound inline, the OSP fixed-step annotation that libcosim reads, and a
``org.wavecosim`` annotation with the scheme, stepping order and component timings that this
master reads back), the FMUs under ``resources/``, and ``documentation/index.html``.
"""

from __future__ import annotations

import html
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .algorithm import canonical_algorithm, effective_latency, newest_lag
from .archive import check_archive, safe_extract
from .connection import Connection
from .errors import ConfigurationError, WiringError, closest
from .system import System

__all__ = ["export_ssp", "load_ssp", "SspPackage", "NS", "SspError"]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "wc": "urn:wavecosim:ssp",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)
WAVECOSIM_ANNOTATION = "org.wavecosim"


class SspError(ConfigurationError):
    """An SSP package cannot be exported or loaded; the message names the offender."""


def _q(tag: str) -> str:
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def _sub(parent, tag, **attrib):
    return ET.SubElement(parent, _q(tag), {k: str(v) for k, v in attrib.items()})


def _real(x: float) -> str:
    return repr(float(x))


# -- export --------------------------------------------------------------------------------

@dataclass
class _Instance:
    name: str
    kind: str          # block kind, also the FMU
    timing: str
    params: dict
    inputs: tuple
    outputs: tuple


def _delay_steps(conn: Connection, h: float) -> int:
    return conn.delay_steps(h)


def export_ssp(scenario, overrides: Mapping[str, Any] | None = None,
               out: str | Path | None = None, *, scheme: str = "jacobi",
               fmu_dir=None) -> Path:
    """Write scenario ``scenario`` (with ``overrides``) as an SSP package; return its path.

    Parameters
    ----------
    scheme : {"jacobi", "gauss-seidel"}
        The stepping scheme of the engines it is meant for; the delay lines are compensated
        for it (see the module docstring).
    """
    from ..fmus.build import ensure_fmus
    from ..fmus.blocks import fmu_parameter_values

    from .app.scenarios import build, find_scenario

    scheme = canonical_algorithm(scheme)
    if isinstance(scenario, str):
        scenario = find_scenario(scenario)
    built = build(scenario, overrides, backend="inprocess")
    system, p = built.system, built.parameters
    h = system.step
    out = Path(out) if out is not None else Path(f"{scenario.name}.ssp")
    paths = ensure_fmus(fmu_dir, n_links=len(p["l"]), c2_joints=p["c2_joints"])
    comps = system.components
    kinds = {name: type(c.block).kind for name, c in comps.items()}

    # stepping order: each delay line right after its producer
    order: list[str] = []
    instances: dict[str, _Instance] = {}
    links: list[tuple[str, str, str, str]] = []          # (src, out, dst, in)
    delayed = [c for c in system.connections if _delay_steps(c, h) > 0]
    direct = [c for c in system.connections if _delay_steps(c, h) == 0]
    for name in system.stepping_order:
        c = comps[name]
        instances[name] = _Instance(name, kinds[name], c.timing,
                                    fmu_parameter_values(kinds[name], p), c.inputs, c.outputs)
        order.append(name)
        for conn in delayed:
            src, var = conn.source_parts
            if src == name:
                dst, dvar = conn.target_parts
                x = f"delay_{src}_{var}_to_{dst}".replace("[", "_").replace("]", "").replace(".", "_")
                instances[x] = _Instance(x, "delay", "sampled", {}, ("u[1]",), ("y[1]",))
                order.append(x)
                links += [(src, var, x, "u[1]"), (x, "y[1]", dst, dvar)]
                instances[x].params = {"_D": _delay_steps(conn, h), "_src": src, "_dst": dst}
    for conn in direct:
        (src, var), (dst, dvar) = conn.source_parts, conn.target_parts
        links.append((src, var, dst, dvar))
    pos = {name: i for i, name in enumerate(order)}
    for x, inst in instances.items():
        if inst.kind != "delay":
            continue
        D, src, dst = inst.params.pop("_D"), inst.params.pop("_src"), inst.params.pop("_dst")
        l1 = effective_latency(0, newest_lag(instances[src].timing, pos[src] < pos[x], scheme))
        l2 = effective_latency(0, newest_lag("sampled", pos[x] < pos[dst], scheme))
        n_d = D - l1 - l2
        if n_d < 0:
            raise SspError(
                f"cannot export the delay of {D} steps from {src!r} to {dst!r} for {scheme}: "
                f"the scheme itself adds {l1 + l2} steps on the way through a delay line; use a "
                f"delay of at least {l1 + l2} steps")
        inst.params = {"dt": float(h), "T_d": float(n_d * h)}
        inst.params["_note"] = (D, l1, l2, n_d)

    root = ET.Element(_q("ssd:SystemStructureDescription"),
                      {"version": "1.0", "name": scenario.name})
    sysel = _sub(root, "ssd:System", name=scenario.name, description=scenario.title)
    elements = _sub(sysel, "ssd:Elements")
    for name in order:
        inst = instances[name]
        comp = _sub(elements, "ssd:Component", name=name, type="application/x-fmu-sharedlibrary",
                    source=f"resources/{inst.kind}.fmu")
        connectors = _sub(comp, "ssd:Connectors")
        for kind, names in (("input", inst.inputs), ("output", inst.outputs)):
            for v in names:
                con = _sub(connectors, "ssd:Connector", name=v, kind=kind)
                _sub(con, "ssc:Real")
        bindings = _sub(comp, "ssd:ParameterBindings")
        binding = _sub(bindings, "ssd:ParameterBinding")
        values = _sub(binding, "ssd:ParameterValues")
        pset = _sub(values, "ssv:ParameterSet", version="1.0", name=f"{name}-parameters")
        params = _sub(pset, "ssv:Parameters")
        for pname, value in inst.params.items():
            if pname.startswith("_"):
                continue
            par = _sub(params, "ssv:Parameter", name=pname)
            if isinstance(value, str):
                _sub(par, "ssv:String", value=value)
            elif isinstance(value, int):
                _sub(par, "ssv:Integer", value=value)
            else:
                _sub(par, "ssv:Real", value=_real(value))
    connections = _sub(sysel, "ssd:Connections")
    for src, var, dst, dvar in links:
        _sub(connections, "ssd:Connection", startElement=src, startConnector=var,
             endElement=dst, endConnector=dvar)
    annotations = _sub(sysel, "ssd:Annotations")
    note = _sub(annotations, "ssc:Annotation", type=WAVECOSIM_ANNOTATION)
    stepping = _sub(note, "wc:Stepping", algorithm=scheme, order=" ".join(order),
                    scenario=scenario.name)
    for name in order:
        _sub(stepping, "wc:Component", name=name, timing=instances[name].timing)
    exp = _sub(root, "ssd:DefaultExperiment", startTime=_real(system.start),
               stopTime=_real(system.stop))
    exp_ann = _sub(exp, "ssd:Annotations")
    osp = _sub(exp_ann, "ssc:Annotation", type="com.opensimulationplatform")
    _sub(_sub(osp, "osp:Algorithm"), "osp:FixedStepAlgorithm", baseStepSize=_real(h))
    ET.indent(root)
    ssd = ET.tostring(root, encoding="unicode", xml_declaration=False)
    ssd = '<?xml version="1.0" encoding="UTF-8"?>\n' + ssd + "\n"

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for kind in sorted({i.kind for i in instances.values()}):
            z.write(paths[kind], f"resources/{kind}.fmu")
        z.writestr("documentation/index.html", _documentation(scenario, p, scheme, order,
                                                                instances, h, system))
    tmp.replace(out)
    return out


def _documentation(scenario, p, scheme, order, instances, h, system) -> str:
    esc = html.escape
    delays = "".join(
        f"<tr><td>{esc(name)}</td><td>{i.params['_note'][0]}</td><td>{i.params['_note'][1]}"
        f" + {i.params['_note'][2]}</td><td>{i.params['_note'][3]} ({i.params['T_d']:g} s)</td></tr>"
        for name, i in instances.items() if i.kind == "delay")
    params = "".join(f"<tr><td>{esc(k)}</td><td>{esc(str(v))}</td></tr>" for k, v in p.items())
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{esc(scenario.name)} (wavecosim SSP)</title>
<style>body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; }}
td, th {{ border: 1px solid #ccc; padding: 0.2em 0.5em; }} table {{ border-collapse: collapse; }}</style>
</head><body>
<h1>{esc(scenario.name)}: {esc(scenario.title)}</h1>
<p>A robot arm (plant.fmu) driven by two control computers, C#1 and C#2, that exchange data over
a link with a one-way delay T_d = {p['T_d']:g} s (Ott, Artigas, Preusche, wave variables). The
delayed connections of the system go through instances of delay.fmu.</p>
<h2>How to run it</h2>
<ul>
<li>wavecosim: <code>wavecosim run {esc(scenario.name)}.ssp --out out</code></li>
<li>libcosim (Python): <code>CosimExecution.from_ssp_file("{esc(scenario.name)}.ssp")</code>, then
<code>simulate_until({system.stop:g})</code>; the cosim CLI: <code>cosim run {esc(scenario.name)}.ssp</code>.
The step {h:g} s is in the OSP FixedStepAlgorithm annotation.</li>
<li>fmpy: <code>fmpy.ssp.simulate_ssp("{esc(scenario.name)}.ssp", stop_time={system.stop:g},
step_size={h:g}, parameter_set=...)</code>; fmpy.ssp does not apply the package's parameter
bindings by itself: pass them as a parameter set (names "component.parameter").</li>
</ul>
<p>Every FMU needs a host that provides Python 3.11 or newer (pythonfmu); the model code travels
inside each FMU.</p>
<h2>Stepping scheme and delays</h2>
<p>Exported for the <b>{esc(scheme)}</b> scheme, stepping order {esc(', '.join(order))}. Under
Jacobi stepping every connection out of a sampled component (the controllers, the delay lines)
takes one communication step; each delay line is shortened by what the scheme adds, so that the
link keeps its delay exactly. The local loops (controller to plant) keep the one step a Jacobi
engine adds; they cannot be compensated.</p>
<table><tr><th>delay line</th><th>delay wanted [steps]</th><th>added by the scheme</th>
<th>delay line set to [steps]</th></tr>{delays}</table>
<h2>Parameters</h2>
<table><tr><th>name</th><th>value</th></tr>{params}</table>
</body></html>
"""


# -- import ---------------------------------------------------------------------------------

@dataclass
class SspPackage:
    """An SSP package made into a system of FMU components (extracted to a private folder).

    Use as a context manager, or call :meth:`close`, to remove the extracted files.
    """

    path: Path
    system: System
    folder: Path
    scheme: str
    info: dict = field(default_factory=dict)

    def close(self) -> None:
        for c in self.system.components.values():
            c.terminate()
        shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self) -> "SspPackage":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _value(par: ET.Element, where: str):
    for tag, conv in (("ssv:Real", float), ("ssv:Integer", int), ("ssv:String", str),
                      ("ssv:Boolean", lambda v: v.lower() == "true")):
        el = par.find(tag, NS)
        if el is not None:
            try:
                return conv(el.get("value"))
            except (TypeError, ValueError):
                raise SspError(f"{where}: value {el.get('value')!r} is not a valid "
                               f"{tag.split(':')[1]}") from None
    raise SspError(f"{where}: no Real, Integer, String or Boolean value")


def load_ssp(path: str | Path, *, algorithm: str | None = None) -> SspPackage:
    """Read an SSP package: components (FMUs), connectors, connections, parameter bindings,
    start/stop and the OSP step; the stepping scheme and order from the ``org.wavecosim``
    annotation when present (else Jacobi, in document order), unless ``algorithm`` is given."""
    from .fmu import FmuComponent

    path = Path(path)
    members = check_archive(path, "SSP package")
    if "SystemStructure.ssd" not in members:
        raise SspError(f"SSP package {str(path)!r} has no SystemStructure.ssd at its root "
                       f"(members: {', '.join(members[:8])}{'...' if len(members) > 8 else ''})")
    folder = Path(tempfile.mkdtemp(prefix="wavecosim_ssp_"))
    try:
        safe_extract(path, folder, "SSP package")
        ssd_path = folder / "SystemStructure.ssd"
        try:
            root = ET.parse(ssd_path).getroot()
        except ET.ParseError as exc:
            raise SspError(f"{path.name}: SystemStructure.ssd does not parse: {exc}") from None
        if root.tag != _q("ssd:SystemStructureDescription"):
            raise SspError(f"{path.name}: the root element of SystemStructure.ssd is {root.tag}, "
                           f"not ssd:SystemStructureDescription")
        sysel = root.find("ssd:System", NS)
        if sysel is None:
            raise SspError(f"{path.name}: SystemStructure.ssd has no ssd:System")
        # settings
        exp = root.find("ssd:DefaultExperiment", NS)
        start = float(exp.get("startTime", 0.0)) if exp is not None else 0.0
        stop = exp.get("stopTime") if exp is not None else None
        fixed = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                          "osp:FixedStepAlgorithm", NS)
        if stop is None or fixed is None:
            raise SspError(f"{path.name}: needs ssd:DefaultExperiment with stopTime and the OSP "
                           f"FixedStepAlgorithm annotation (baseStepSize)")
        step = float(fixed.get("baseStepSize"))
        stepping = sysel.find("ssd:Annotations/ssc:Annotation/wc:Stepping", NS)
        timing = {}
        order = None
        scheme = "jacobi"
        if stepping is not None:
            scheme = stepping.get("algorithm", scheme)
            order = stepping.get("order", "").split() or None
            timing = {c.get("name"): c.get("timing") for c in stepping.findall("wc:Component", NS)}
        scheme = canonical_algorithm(algorithm or scheme)
        # components
        components = []
        for el in sysel.findall("ssd:Elements/ssd:Component", NS):
            name = el.get("name")
            source = el.get("source") or ""
            where = f"{path.name}: component {name!r}"
            if source.startswith(("/", "\\")) or ".." in Path(source).parts or ":" in source:
                raise SspError(f"{where}: source {source!r} must be a relative path inside the "
                               f"package")
            fmu_path = folder / source
            if not fmu_path.is_file():
                raise SspError(f"{where}: source {source!r} is not in the package")
            params = {}
            for par in el.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                                  "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
                params[par.get("name")] = _value(par, f"{where}, parameter {par.get('name')!r}")
            for binding in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
                src = binding.get("source")
                if src:
                    ssv = folder / src
                    if ".." in Path(src).parts or src.startswith("/") or not ssv.is_file():
                        raise SspError(f"{where}: parameter file {src!r} is not in the package")
                    try:
                        sroot = ET.parse(ssv).getroot()
                    except ET.ParseError as exc:
                        raise SspError(f"{where}: {src} does not parse: {exc}") from None
                    for par in sroot.findall("ssv:Parameters/ssv:Parameter", NS):
                        params[par.get("name")] = _value(par, f"{where}, {src}, {par.get('name')!r}")
            try:
                comp = FmuComponent(name, fmu_path, parameters=params,
                                    timing=timing.get(name, "continuous"))
            except ConfigurationError as exc:
                raise SspError(f"{where}: {exc}") from None
            declared = {c.get("name") for c in el.findall("ssd:Connectors/ssd:Connector", NS)}
            unknown = declared - set(comp.inputs) - set(comp.outputs)
            if unknown:
                first = sorted(unknown)[0]
                raise SspError(f"{where}: connector {first!r} is not a variable of {source}"
                               + closest(first, [*comp.inputs, *comp.outputs]))
            components.append(comp)
        names = [c.name for c in components]
        by_name = {c.name: c for c in components}
        connections = []
        for i, el in enumerate(sysel.findall("ssd:Connections/ssd:Connection", NS)):
            a, ac, b, bc = (el.get(k) for k in ("startElement", "startConnector", "endElement",
                                                  "endConnector"))
            where = f"{path.name}: connection {i} ({a}.{ac} -> {b}.{bc})"
            for comp_name, conn_name, role in ((a, ac, "start"), (b, bc, "end")):
                if comp_name not in by_name:
                    raise SspError(f"{where}: no component {comp_name!r}" + closest(comp_name, names))
                comp = by_name[comp_name]
                pool = comp.outputs if role == "start" else comp.inputs
                if conn_name not in pool:
                    raise SspError(f"{where}: component {comp_name!r} has no "
                                   f"{'output' if role == 'start' else 'input'} {conn_name!r}"
                                   + closest(conn_name, pool))
            connections.append(Connection(f"{a}.{ac}", f"{b}.{bc}"))
        system = System(components, connections, step=step, start=start, stop=float(stop),
                        order=order, algorithm=scheme,
                        parameters={"ssp": path.name})
        try:
            system.validate()
        except WiringError as exc:
            raise SspError(f"{path.name}: {exc}") from None
        return SspPackage(path, system, folder, scheme,
                          {"scenario": stepping.get("scenario") if stepping is not None else None})
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise

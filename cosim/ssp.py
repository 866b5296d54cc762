"""SSP 1.0 packages read as systems for this master; the writer is `cosim.ssp_write`.

`load_ssp` reads ``SystemStructure.ssd``: the components (FMUs inside the package), their
connectors, the connections, the parameter values (bound inline or in ``.ssv`` files of the
package), start and stop from ``ssd:DefaultExperiment``, the step from the OSP
``FixedStepAlgorithm`` annotation, and, from the ``org.wavecosim`` annotation when present, the
stepping scheme, order and component timings (else Jacobi, in document order, every component
continuous). A package is extracted to a private folder with the checks of `cosim.archive`; any
component, connector, connection or parameter at fault is refused naming it.

Types: a component's variables may be of any FMI 2.0 or 3.0 type (`cosim.fmu`). A connector's
declared SSP type (``ssc:Real``, ``ssc:Integer``, ``ssc:Boolean``, ``ssc:String``,
``ssc:Enumeration``, ``ssc:Binary``; none is allowed) must be of its variable's kind
(`cosim.ssd.ssp_type`: Real for Float32 and Float64, Integer or Enumeration for the integer
types and enumerations), else the package is refused naming the component, the connector and
both types. A parameter value is read by its SSV type (an ``ssv:Enumeration`` as its item's
name, an ``ssv:Binary`` from hexadecimal) and checked against its variable by `FmuComponent`;
a value bound to an input is that input's start value.
"""

from __future__ import annotations

import shutil
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from .latency import canonical_algorithm
from .archive import check_archive, safe_extract
from .connection import Connection
from .errors import ConfigurationError, WiringError, closest_hint, said_once
from .ssd import NS, SspError, check_endpoint, declared_type, qname, ssp_type
from .system import System

__all__ = ["load_ssp", "SspPackage", "NS", "SspError"]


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


@dataclass
class _Stepping:
    """What the ``org.wavecosim`` annotation says (defaults when it is absent)."""

    scheme: str = "jacobi"
    order: list[str] | None = None
    timing: dict[str, str] = field(default_factory=dict)
    scenario: str | None = None


def load_ssp(path: str | Path, *, algorithm: str | None = None) -> SspPackage:
    """Read an SSP package as a validated system of FMU components.

    Parameters
    ----------
    path : path-like
        The ``.ssp`` file.
    algorithm : str, optional
        Stepping scheme to run it with, instead of the one the package's annotation names.

    Raises
    ------
    SspError, ArchiveError
        Naming the file, component, connector, connection or parameter at fault.
    """
    path = Path(path)
    members = check_archive(path, "SSP package")
    if "SystemStructure.ssd" not in members:
        raise SspError(f"SSP package {str(path)!r} has no SystemStructure.ssd at its root "
                       f"(members: {', '.join(members[:8])}{'...' if len(members) > 8 else ''})")
    folder = Path(tempfile.mkdtemp(prefix="wavecosim_ssp_"))
    try:
        safe_extract(path, folder, "SSP package")
        root, sysel = _read_ssd(path, folder)
        start, stop, step = _experiment(path, root)
        stepping = _stepping(sysel)
        scheme = canonical_algorithm(algorithm or stepping.scheme)
        components = [_component(path, folder, el, stepping.timing)
                      for el in sysel.findall("ssd:Elements/ssd:Component", NS)]
        system = System(components, _connections(path, sysel, components), step=step,
                        start=start, stop=stop, order=stepping.order, algorithm=scheme,
                        parameters={"ssp": path.name})
        try:
            system.validate()
        except WiringError as exc:
            raise SspError(f"{path.name}: {exc}") from None
        return SspPackage(path, system, folder, scheme, {"scenario": stepping.scenario})
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _read_ssd(path: Path, folder: Path) -> tuple[ET.Element, ET.Element]:
    """The root element of the extracted ``SystemStructure.ssd`` and its ``ssd:System``."""
    try:
        root = ET.parse(folder / "SystemStructure.ssd").getroot()
    except ET.ParseError as exc:
        raise SspError(f"{path.name}: SystemStructure.ssd does not parse: {exc}") from None
    if root.tag != qname("ssd:SystemStructureDescription"):
        raise SspError(f"{path.name}: the root element of SystemStructure.ssd is {root.tag}, "
                       f"not ssd:SystemStructureDescription")
    sysel = root.find("ssd:System", NS)
    if sysel is None:
        raise SspError(f"{path.name}: SystemStructure.ssd has no ssd:System")
    return root, sysel


def _experiment(path: Path, root: ET.Element) -> tuple[float, float, float]:
    """(start, stop, step): the default experiment and the OSP fixed step."""
    exp = root.find("ssd:DefaultExperiment", NS)
    start = exp.get("startTime", 0.0) if exp is not None else 0.0
    stop = exp.get("stopTime") if exp is not None else None
    fixed = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                      "osp:FixedStepAlgorithm", NS)
    if stop is None or fixed is None:
        raise SspError(f"{path.name}: needs ssd:DefaultExperiment with stopTime and the OSP "
                       f"FixedStepAlgorithm annotation (baseStepSize)")
    values = {"startTime": start, "stopTime": stop, "baseStepSize": fixed.get("baseStepSize")}
    numbers = []
    for key, text in values.items():
        try:
            numbers.append(float(text))
        except (TypeError, ValueError):
            raise SspError(f"{path.name}: {key} {text!r} is not a number") from None
    return tuple(numbers)


def _stepping(sysel: ET.Element) -> _Stepping:
    """The ``org.wavecosim`` stepping annotation of the system, or the defaults."""
    el = sysel.find("ssd:Annotations/ssc:Annotation/wc:Stepping", NS)
    if el is None:
        return _Stepping()
    return _Stepping(el.get("algorithm", "jacobi"), el.get("order", "").split() or None,
                     {c.get("name"): c.get("timing") for c in el.findall("wc:Component", NS)},
                     el.get("scenario"))


def _component(path: Path, folder: Path, el: ET.Element, timing: dict[str, str]):
    """The `FmuComponent` of an ``ssd:Component``, its parameters bound, its connectors checked
    against the FMU's variables."""
    from .fmu import FmuComponent          # loads fmpy: only when a package is read

    name, source = el.get("name"), el.get("source") or ""
    if not name:
        raise SspError(f"{path.name}: an ssd:Component with source {source!r} has no name")
    where = f"{path.name}: component {name!r}"
    fmu_path = _member(folder, source, where, "source")
    values = _parameters(folder, el, where)           # SspError naming the package already
    try:
        parameters, start = _split(name, fmu_path, values)
        comp = FmuComponent(name, fmu_path, parameters=parameters, start=start,
                            timing=timing.get(name, "continuous"))
    except ConfigurationError as exc:
        raise SspError(said_once(where, str(exc))) from None
    connectors = el.findall("ssd:Connectors/ssd:Connector", NS)
    declared = {c.get("name") for c in connectors}
    unknown = declared - set(comp.inputs) - set(comp.outputs)
    if unknown:
        first = sorted(unknown)[0]
        raise SspError(f"{where}: connector {first!r} is not a variable of {source}"
                       + closest_hint(first, [*comp.inputs, *comp.outputs]))
    for c in connectors:
        _check_connector_type(where, comp, c, Path(source).name)
    return comp


def _split(name: str, fmu_path: Path, values: dict) -> tuple[dict, dict]:
    """The bound values as (parameters, start values of inputs): SSP binds both alike."""
    from .fmu_description import read_model_description
    from .fmu_interface import read_interface
    iface = read_interface(name, read_model_description(name, fmu_path))
    inputs = {p.name for p in iface.inputs}
    inputs |= {a for a, elements in iface.arrays.items() if elements[0] in inputs}
    return ({k: v for k, v in values.items() if k not in inputs},
            {k: v for k, v in values.items() if k in inputs})


def _check_connector_type(where: str, comp, el: ET.Element, fmu: str) -> None:
    """Refuse a connector whose declared SSP type is of another kind than its variable (an
    Integer and an Enumeration are of one kind, as in this master)."""
    declared = declared_type(el)
    if declared is None:
        return
    var = el.get("name")
    actual = ssp_type(comp.variable_type(var))
    if _kind(declared) != _kind(actual.name):
        wanted = ("ssc:Enumeration (or ssc:Integer)" if actual.variable == "Enumeration"
                  else f"ssc:{actual.name}")
        raise SspError(f"{where}: connector {var!r} is declared ssc:{declared}, but variable "
                       f"{var!r} of {fmu} is {actual.variable}: declare it {wanted}")


def _kind(ssp_name: str) -> str:
    return "Integer" if ssp_name == "Enumeration" else ssp_name


def _member(folder: Path, name: str, where: str, what: str) -> Path:
    """The extracted file of package member ``name``, refused unless a file inside it."""
    if name.startswith(("/", "\\")) or ".." in Path(name).parts or ":" in name:
        raise SspError(f"{where}: {what} {name!r} must be a relative path inside the package")
    file = folder / name
    if not file.is_file():
        raise SspError(f"{where}: {what} {name!r} is not in the package")
    return file


def _parameters(folder: Path, el: ET.Element, where: str) -> dict:
    """The component's parameter values: bound inline, then from ``.ssv`` files."""
    params = {}
    for par in el.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                          "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
        params[par.get("name")] = _value(par, f"{where}, parameter {par.get('name')!r}")
    for binding in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        src = binding.get("source")
        if not src:
            continue
        ssv = _member(folder, src, where, "parameter file")
        try:
            sroot = ET.parse(ssv).getroot()
        except ET.ParseError as exc:
            raise SspError(f"{where}: {src} does not parse: {exc}") from None
        for par in sroot.findall("ssv:Parameters/ssv:Parameter", NS):
            params[par.get("name")] = _value(par, f"{where}, {src}, {par.get('name')!r}")
    return params


def _boolean(text: str) -> bool:
    """An ``xs:boolean``: true, false, 1 or 0."""
    return {"true": True, "1": True, "false": False, "0": False}[text.strip().lower()]


#: each SSV 1.0 value type as this master's Python value (an enumeration by item name)
_CONVERT = (("ssv:Real", float), ("ssv:Integer", int), ("ssv:String", str),
            ("ssv:Boolean", _boolean), ("ssv:Enumeration", str),
            ("ssv:Binary", lambda v: bytes.fromhex(v)))


def _value(par: ET.Element, where: str):
    """The value of an ``ssv:Parameter``: its Real, Integer, String, Boolean, Enumeration (the
    item's name) or Binary (hexadecimal digits)."""
    for tag, conv in _CONVERT:
        el = par.find(tag, NS)
        if el is not None:
            try:
                return conv(el.get("value"))
            except (TypeError, ValueError, AttributeError, KeyError):
                raise SspError(f"{where}: value {el.get('value')!r} is not a valid "
                               f"{tag.split(':')[1]}") from None
    raise SspError(f"{where}: no Real, Integer, Boolean, String, Enumeration or Binary value")


def _connections(path: Path, sysel: ET.Element, components) -> list[Connection]:
    """The ``ssd:Connection`` elements, each between known connectors of known components."""
    by_name = {c.name: c for c in components}
    connections = []
    keys = ("startElement", "startConnector", "endElement", "endConnector")
    for i, el in enumerate(sysel.findall("ssd:Connections/ssd:Connection", NS)):
        a, ac, b, bc = ends = [el.get(k) for k in keys]
        if not all(ends):
            missing = keys[[bool(e) for e in ends].index(False)]
            raise SspError(f"{path.name}: connection {i}: no {missing}")
        where = f"{path.name}: connection {i} ({a}.{ac} -> {b}.{bc})"
        check_endpoint(where, by_name, a, ac, "output")
        check_endpoint(where, by_name, b, bc, "input")
        connections.append(Connection(f"{a}.{ac}", f"{b}.{bc}"))
    return connections

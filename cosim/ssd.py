"""The XML vocabulary of an SSP 1.0 System Structure Description, shared by the SSP reader
(`cosim.ssp`) and writer (`cosim.ssp_write`): namespaces, element helpers, the error class.

The namespace prefixes are registered with ElementTree on import, so that a written SSD uses
the prefixes of the standard (``ssd:``, ``ssc:``, ``ssv:``) and of the OSP annotation
(``osp:``) that libcosim reads, and ``wc:`` for this master's own annotation.

Types. SSP 1.0 has six types for a connector (``ssc:Real``, ``ssc:Integer``, ``ssc:Boolean``,
``ssc:String``, ``ssc:Enumeration name="..."``, ``ssc:Binary``) and the same six for a parameter
value (``ssv:Real`` ... ``ssv:Binary``), and no narrower ones: FMI 3.0's types map onto them by
kind (`cosim.variable_types`): Float32 and Float64 are Real, Int8 ... UInt64 are Integer (whose
``ssv:Integer`` value is a 32-bit ``xs:int``), an enumeration is Enumeration (a value by its
item name), Binary is Binary (a value in hexadecimal). `SspType` is one of them, `ssp_type`
the one of a variable.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

from .errors import ConfigurationError, closest_hint
from .variable_types import VarType

__all__ = ["NS", "WAVECOSIM_ANNOTATION", "SspError", "qname", "sub", "real", "check_endpoint",
           "SSP_TYPES", "SspType", "ssp_type", "declared_type", "INT_RANGE"]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "wc": "urn:wavecosim:ssp",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

#: ``type`` of the ``ssc:Annotation`` with the scheme, stepping order and component timings.
WAVECOSIM_ANNOTATION = "org.wavecosim"


class SspError(ConfigurationError):
    """An SSP package cannot be exported or loaded; the message names the offender."""


#: SSP 1.0's types of connectors (``ssc:``) and parameter values (``ssv:``)
SSP_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
#: the range of an ``ssv:Integer`` value and of an enumeration item (``xs:int``)
INT_RANGE = (-(1 << 31), (1 << 31) - 1)
_BY_KIND = {"float": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String",
            "binary": "Binary"}


@dataclass(frozen=True)
class SspType:
    """The SSP 1.0 type of a connector or parameter.

    Attributes
    ----------
    name : str
        One of `SSP_TYPES`.
    variable : str
        The variable's own type ("Float32", "Int8", "Enumeration"...), for messages; empty
        when unknown.
    enumeration : str or None
        Enumeration: the name of its ``ssc:Enumeration`` in the SSD's ``ssd:Enumerations``.
    items : tuple of (str, int)
        Enumeration: its items (name, value) in declared order.
    """

    name: str
    variable: str = ""
    enumeration: str | None = None
    items: tuple = ()

    @property
    def shown(self) -> str:
        """The variable's type and the SSP type, as messages name them: ``"Int8
        (ssc:Integer)"``, ``"String (ssc:String)"``."""
        return f"{self.variable or self.name} (ssc:{self.name})"


def ssp_type(vtype: VarType, items: Mapping[str, int] | None = None,
             enumeration: str | None = None) -> SspType:
    """The SSP type of a variable of type ``vtype``: by kind, an enumeration with its declared
    type's name and items (without them, Integer)."""
    if vtype.name == "Enumeration" and enumeration and items:
        return SspType("Enumeration", vtype.name, enumeration, tuple(items.items()))
    return SspType(_BY_KIND[vtype.kind], vtype.name)


def declared_type(connector: ET.Element) -> str | None:
    """The SSP type (one of `SSP_TYPES`) an ``ssd:Connector`` declares, or None when it
    declares none."""
    for child in connector:
        for name in SSP_TYPES:
            if child.tag == qname(f"ssc:{name}"):
                return name
    return None


def qname(tag: str) -> str:
    """``"ssd:System"`` as ElementTree's ``"{namespace}System"``."""
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def sub(parent: ET.Element, tag: str, **attrib) -> ET.Element:
    """Append a child element ``tag`` (prefixed name) with the attributes as strings."""
    return ET.SubElement(parent, qname(tag), {k: str(v) for k, v in attrib.items()})


def real(x: float) -> str:
    """A Real as written in the SSD: ``repr``, which reads back to the same double."""
    return repr(float(x))


def check_endpoint(where: str, components: Mapping, component: str, connector: str,
                   role: str) -> None:
    """Refuse a connection end unless ``component`` is one of ``components`` (by name; each with
    ``inputs`` and ``outputs``) and has ``connector`` as an ``role`` ("output" or "input")."""
    if component not in components:
        raise SspError(f"{where}: no component {component!r}" + closest_hint(component, components))
    pool = getattr(components[component], f"{role}s")
    if connector not in pool:
        raise SspError(f"{where}: component {component!r} has no {role} {connector!r}"
                       + closest_hint(connector, pool))

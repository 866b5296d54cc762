"""The XML vocabulary of an SSP 1.0 System Structure Description, shared by the SSP reader
(`cosim.ssp`) and writer (`cosim.ssp_write`): namespaces, element helpers, the error class.

The namespace prefixes are registered with ElementTree on import, so that a written SSD uses
the prefixes of the standard (``ssd:``, ``ssc:``, ``ssv:``) and of the OSP annotation
(``osp:``) that libcosim reads, and ``wc:`` for this master's own annotation.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping

from .errors import ConfigurationError, closest_hint

__all__ = ["NS", "WAVECOSIM_ANNOTATION", "SspError", "qname", "sub", "real", "check_endpoint"]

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

"""What the FMU component reads of an FMU's model description: the description itself (with
errors naming the component), its Real interface, and the check of a parameter value against a
variable's type."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import fmpy

from .archive import ArchiveError, open_checked
from .cache import load_pickle, store_pickle
from .errors import ConfigurationError

__all__ = ["read_model_description", "real_interface", "check_value"]


def read_model_description(name: str, path: Path):
    """The model description of an FMI 2.0 co-simulation FMU (ConfigurationError otherwise).

    Read once per file version and process (keyed by the resolved path, inode, size and
    modification time): a sweep builds the same FMUs hundreds of times. The object is shared: read it only.
    """
    if not path.is_file():
        raise ConfigurationError(f"component {name!r}: FMU file {str(path)!r} does not exist")
    stat = path.stat()
    try:
        md = _parsed(str(path.resolve()), (stat.st_ino, stat.st_size, stat.st_mtime_ns),
                     str(path))
    except ConfigurationError as exc:     # ArchiveError too: the same class, named
        raise type(exc)(f"component {name!r}: {exc}") from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise ConfigurationError(
            f"component {name!r}: {path.name} must be an FMI 2.0 co-simulation FMU "
            f"(found FMI {md.fmiVersion}, co-simulation {'yes' if md.coSimulation else 'no'})")
    return md


@functools.lru_cache(maxsize=256)
def _parsed(path: str, version: tuple, shown: str):
    """The checked archive's parsed model description (``version``: inode, size and
    modification time, which only key the cache;
    ``shown``: the path as the caller gave it, for the messages)."""
    try:
        with open_checked(Path(shown), "FMU") as z:   # checked and read with one opening
            xml = z.read("modelDescription.xml")
        return _read_validated(path, xml)
    except ArchiveError:
        raise                      # unreadable or unsafe: its own message
    except Exception as exc:
        raise ConfigurationError(f"the model description of {shown!r} does not parse: "
                                 f"{exc}") from None


def _read_validated(path: str, xml: bytes):
    """What ``fmpy.read_model_description(path)`` returns (``xml``: its modelDescription.xml,
    read with the archive's check), with its validation (the XML
    schema, then fmpy's own checks of the description), but the FMI 2.0 schema compiled once
    per process (fmpy compiles it at every call), and the description of an FMI 2.0 FMU read
    once per machine: kept in the user's cache (`cosim.cache`) under a digest of the XML and
    fmpy's version, which a fresh process unpickles in a third of the time of parsing and
    validating it (6 ms of a compiled run's 20 ms set-up, three FMUs)."""
    from fmpy.model_description import ModelDescription

    key = hashlib.sha256(xml + f"|fmpy {fmpy.__version__}|{_FORMAT}".encode()).hexdigest()[:32]
    md = load_pickle("model-descriptions", key, ModelDescription)
    if md is None:
        md = _parse_validated(path, xml)
        if md.fmiVersion == "2.0":
            store_pickle("model-descriptions", key, md)
    return md


#: Changes when what `_parse_validated` makes of a description changes (the cache's key).
_FORMAT = 1


def _parse_validated(path: str, xml: bytes):
    """`fmpy.read_model_description` with its validation, the schema compiled once."""
    from fmpy.model_description import ValidationError
    from fmpy.validation import validate_model_description
    from lxml import etree

    root = etree.fromstring(xml)
    if root.get("fmiVersion") != "2.0":
        return fmpy.read_model_description(path)      # fmpy's own way for any other version
    schema = _fmi2_schema()
    if not schema.validate(root):
        raise ValidationError([f"{e.level_name} (line {e.line}, column {e.column}): {e.message}"
                               for e in schema.error_log])
    md = fmpy.read_model_description(path, validate=False)
    problems = validate_model_description(md)
    if problems:
        raise ValidationError(problems)
    return md


@functools.lru_cache(maxsize=1)
def _fmi2_schema():
    """fmpy's FMI 2.0 model-description schema, compiled (the same file fmpy validates with)."""
    from lxml import etree
    return etree.XMLSchema(file=str(Path(fmpy.__file__).parent / "schema" / "fmi2"
                                    / "fmi2ModelDescription.xsd"))


def real_interface(name: str, md) -> tuple[list[str], list[str], dict[str, float]]:
    """Inputs, outputs (model-description order) and input start values; all must be Real."""
    inputs, outputs, input_start = [], [], {}
    for v in md.modelVariables:
        if v.causality in ("input", "output"):
            if v.type != "Real":
                raise ConfigurationError(
                    f"component {name!r}: {v.causality} {v.name!r} is {v.type}; only Real "
                    "inputs and outputs can be connected")
            if v.causality == "input":
                inputs.append(v.name)
                if v.start is not None:
                    input_start[v.name] = float(v.start)
            else:
                outputs.append(v.name)
    return inputs, outputs, input_start


def check_value(component: str, name: str, vtype: str, value: object) -> object:
    """Check a parameter value against its FMI type (ConfigurationError naming both)."""
    ok = {
        "Real": isinstance(value, (int, float)) and not isinstance(value, bool),
        "Integer": isinstance(value, int) and not isinstance(value, bool),
        "Enumeration": isinstance(value, int) and not isinstance(value, bool),
        "Boolean": isinstance(value, bool),
        "String": isinstance(value, str),
    }.get(vtype, False)
    if not ok:
        raise ConfigurationError(
            f"component {component!r}: parameter {name!r} is {vtype}, got {type(value).__name__} {value!r}")
    return float(value) if vtype == "Real" else value

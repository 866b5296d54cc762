"""What the FMU component reads of an FMU's model description: the description itself, read
once per file version and checked (errors naming the component); its variables are read by
`cosim.fmu_interface`."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import fmpy

from .archive import ArchiveError, open_checked
from .cache import load_pickle, store_pickle
from .errors import ConfigurationError

__all__ = ["read_model_description"]


def read_model_description(name: str, path: Path):
    """The model description of an FMI 2.0 or 3.0 co-simulation FMU (ConfigurationError
    otherwise, naming the component, the file and what it is instead).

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
    if md.fmiVersion not in ("2.0", "3.0"):
        raise ConfigurationError(
            f"component {name!r}: {path.name} is an FMI {md.fmiVersion} FMU: this master "
            f"steps FMI 2.0 and 3.0 co-simulation FMUs")
    if md.coSimulation is None:
        offered = [kind for kind, attr in (("model exchange", "modelExchange"),
                                           ("scheduled execution", "scheduledExecution"))
                   if getattr(md, attr, None) is not None]
        raise ConfigurationError(
            f"component {name!r}: {path.name} is no co-simulation FMU (it offers "
            f"{' and '.join(offered) or 'no interface'} only): this master steps "
            f"co-simulation FMUs; export it for co-simulation (with its own solver)")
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

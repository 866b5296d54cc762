"""Load a system from a TOML scenario file, building its components with the types given.

Format
------
::

    [scenario]               # optional, passed through untouched (LoadedFile.scenario)
    base = "fig13"
    name = "fig13-long-delay"

    [system]
    step = 1e-4              # s, > 0 (required)
    start = 0.0              # s (default 0)
    stop = 0.5               # s (required); (stop - start) / step must be whole
    algorithm = "gauss-seidel"   # or "jacobi" (aliases "sequential", "parallel")
    order = ["src", "id"]    # stepping order (default: order of [components.*])

    [parameters]             # named values, referenced by name below
    T_d = 0.006

    [components.src]
    type = "counter"         # a key of the `types` given to load_scenario_file
    [components.src.parameters]
    gain = 2.0               # number, bool, string or list: passed literally
    delay = { param = "T_d" }    # the value of [parameters].T_d

    [components.pd]
    fmu = "pd_controller.fmu"    # any FMI 2.0 or 3.0 co-simulation FMU (path relative to
                                 # this file); instead of a type
    timing = "sampled"       # its outputs after a step: "continuous" (FMI's, the default)
                             # or "sampled" (computed at the step's start, held over it)
    [components.pd.parameters]
    K = 500.0                # by variable name, checked against its type, range and items
    mode = 1
    [components.pd.start]
    q_ref = 0.1              # start values of inputs, checked the same way

    [[connections]]
    from = "src.y"           # "component.output" (split at the first dot)
    to = "id.u"              # "component.input"
    delay = "T_d"            # s: a number, or the name of an entry of [parameters]

Allowed top-level tables: ``scenario``, ``system``, ``parameters``,
``components``, ``connections``. Strings are never interpreted, except
``connections[i].delay`` (a parameter name) and the inline table
``{ param = "name" }``. Without a ``[components]`` table the file only carries
settings and parameters (``LoadedFile.system`` is None).

Component types
---------------
The engine knows one kind of component of its own, an FMU file (``fmu = "..."``: a
`cosim.fmu.FmuComponent`); the caller passes the others, a mapping of type name to
``factory(name, parameters) -> Component`` (an application offers its own, e.g. one set for
in-process blocks and one for FMUs). The module keeps no state, so two loads with different
types never see each other's.

Overrides
---------
``overrides`` (the command line's ``--set``) change the file's settings before anything is
built: ``step``, ``start``, ``stop`` and ``algorithm`` those of ``[system]``, any other name an
entry of ``[parameters]`` (which must exist: a misspelt name is refused with the closest).

Errors are `ScenarioFileError`, naming the file, the key path (e.g.
``connections[2].delay``, 0-based) and, for TOML syntax errors, the line.
Unknown keys, and component types not among those given, are refused with the
closest valid ones.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .component import Component
from .connection import Connection
from .errors import ConfigurationError, ScenarioFileError, WiringError, closest_hint, unsaid
from .system import System

__all__ = ["LoadedFile", "load_scenario_file", "component_factory", "ComponentFactory"]

#: Builds a component from its name and its (resolved) parameter table.
ComponentFactory = Callable[[str, dict], Component]

_TOP_KEYS = ("scenario", "system", "parameters", "components", "connections")
_SYSTEM_KEYS = ("step", "start", "stop", "algorithm", "order")
_COMPONENT_KEYS = ("type", "fmu", "parameters", "start", "timing")
#: What ``overrides`` may set of [system] (any other name is an entry of [parameters]).
_SYSTEM_OVERRIDES = ("step", "start", "stop", "algorithm")
_CONNECTION_KEYS = ("from", "to", "delay")


def component_factory(type_name: str, types: Mapping[str, ComponentFactory]) -> ComponentFactory:
    """The factory of `type_name` among `types` (ConfigurationError naming the closest types)."""
    try:
        return types[type_name]
    except KeyError:
        raise ConfigurationError(
            f"unknown component type {type_name!r}" + closest_hint(type_name, sorted(types))) from None


@dataclass
class LoadedFile:
    """What a scenario file holds.

    Attributes
    ----------
    path : Path
    system : System or None
        Built and validated; None without a ``[components]`` table.
    settings : dict
        The checked ``[system]`` table (only the keys given).
    parameters : dict
        The ``[parameters]`` table.
    scenario : dict
        The raw ``[scenario]`` table, or {}.
    """

    path: Path
    system: System | None
    settings: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    scenario: dict = field(default_factory=dict)


class _Reader:
    """Checks tables of one file, raising ScenarioFileError with key paths."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str | None, message: str, line: int | None = None) -> ScenarioFileError:
        return ScenarioFileError(str(self.path), key, message, line)

    def table(self, value: object, key: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(key, f"expected a table, got {_kind(value)}")
        return value

    def keys(self, table: dict, allowed: tuple[str, ...], key: str) -> None:
        for name in table:
            if name not in allowed:
                where = f"[{key}]" if key else "the top level"
                raise self.fail(_join(key, name), f"unknown key {name!r} in {where}" + closest_hint(name, allowed))

    def number(self, value: object, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {_kind(value)} {value!r}")
        if not math.isfinite(value):
            raise self.fail(key, f"expected a finite number, got {value!r}")
        return float(value)

    def string(self, value: object, key: str) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"expected a string, got {_kind(value)} {value!r}")
        return value


def _kind(value: object) -> str:
    return {bool: "a boolean", int: "an integer", float: "a float", str: "a string",
            list: "an array", dict: "a table"}.get(type(value), f"a {type(value).__name__}")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def load_scenario_file(path: str | Path, types: Mapping[str, ComponentFactory],
                       overrides: Mapping[str, object] | None = None) -> LoadedFile:
    """Read, check and build the system of a TOML scenario file.

    Parameters
    ----------
    path : path-like
    types : mapping of type name to factory
        The component types the file may name: ``type = "<name>"`` builds the
        component with ``types[name](component name, parameters)``.
    overrides : mapping, optional
        Settings and parameters that replace the file's (see the module docstring).

    Raises
    ------
    ScenarioFileError
        For any problem, naming file, key path and (syntax errors) line.
    """
    path = Path(path)
    r = _Reader(path)
    doc = _read_toml(r)
    r.keys(doc, _TOP_KEYS, "")
    scenario = r.table(doc.get("scenario", {}), "scenario")
    parameters = dict(r.table(doc.get("parameters", {}), "parameters"))
    settings = dict(r.table(doc.get("system", {}), "system"))
    _override(r, overrides or {}, settings, parameters, base=bool(scenario.get("base")))
    settings = _check_settings(r, settings)
    if "components" not in doc:
        if "connections" in doc:
            raise r.fail("connections", "connections given without a [components] table")
        return LoadedFile(path, None, dict(settings), dict(parameters), dict(scenario))
    for key in ("step", "stop"):
        if key not in settings:
            raise r.fail(f"system.{key}", "required when [components] is given")
    components = [_build_component(r, name, spec, parameters, types)
                  for name, spec in r.table(doc["components"], "components").items()]
    connections, where = _read_connections(r, doc.get("connections", []), parameters)
    system = _build_system(r, components, connections, where, settings, parameters)
    return LoadedFile(path, system, dict(settings), dict(parameters), dict(scenario))


def _override(r: _Reader, overrides: Mapping[str, object], settings: dict, parameters: dict,
              base: bool) -> None:
    """Apply ``overrides`` to the [system] settings and the [parameters] (see the module
    docstring); with a ``[scenario] base`` every name is a parameter of the base (checked
    where the base's parameters are)."""
    for name, value in overrides.items():
        if name in _SYSTEM_OVERRIDES and not base:
            settings[name] = value
        elif name in parameters or base:
            parameters[name] = value
        else:
            names = [*_SYSTEM_OVERRIDES, *parameters]
            raise r.fail(f"parameters.{name}", f"--set {name}: the file has no [parameters] "
                         f"entry {name!r} and it is no setting of [system]"
                         + closest_hint(name, names))


def _read_toml(r: _Reader) -> dict:
    """The parsed file; unreadable files and TOML syntax errors (with their line) refused."""
    try:
        with open(r.path, "rb") as f:
            return tomllib.load(f)
    except OSError as exc:
        raise r.fail(None, f"cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"line (\d+)", str(exc))
        raise r.fail(None, f"invalid TOML: {exc}", int(match.group(1)) if match else None) from None


def _check_settings(r: _Reader, settings: dict) -> dict:
    """The ``[system]`` table, its keys and their types checked."""
    r.keys(settings, _SYSTEM_KEYS, "system")
    for key in ("step", "start", "stop"):
        if key in settings:
            r.number(settings[key], f"system.{key}")
    if "algorithm" in settings:
        r.string(settings["algorithm"], "system.algorithm")
    if "order" in settings:
        order = settings["order"]
        if not isinstance(order, list):
            raise r.fail("system.order", f"expected an array of component names, got {_kind(order)}")
        for i, name in enumerate(order):
            r.string(name, f"system.order[{i}]")
    return settings


def _param(r: _Reader, name: object, key: str, parameters: dict) -> object:
    """The value of the ``[parameters]`` entry that `name` (found at `key`) refers to."""
    name = r.string(name, key)
    if name not in parameters:
        raise r.fail(key, f"{name!r} is not an entry of [parameters]" + closest_hint(name, parameters))
    return parameters[name]


def _build_component(r: _Reader, name: str, spec: object, parameters: dict,
                     types: Mapping[str, ComponentFactory]) -> Component:
    """``[components.<name>]``: its type's factory called with its parameter values."""
    key = f"components.{name}"
    spec = r.table(spec, key)
    r.keys(spec, _COMPONENT_KEYS, key)
    if ("type" in spec) == ("fmu" in spec):
        raise r.fail(f"{key}.type", "every component needs a type or an fmu (a file), not "
                     + ("both" if "type" in spec else "neither"))
    values = _values(r, spec, "parameters", key, parameters)
    if "fmu" in spec:
        return _fmu_component(r, name, spec, key, values, parameters)
    for extra in ("start", "timing"):
        if extra in spec:
            raise r.fail(f"{key}.{extra}", f"{extra!r} is for a component given by its fmu "
                         f"file; a {spec['type']!r} takes parameters")
    type_name = r.string(spec["type"], f"{key}.type")
    try:
        factory = component_factory(type_name, types)
    except ConfigurationError as exc:
        raise r.fail(f"{key}.type", str(exc)) from None
    try:
        component = factory(name, values)
    except (ConfigurationError, ValueError, TypeError) as exc:
        said = unsaid(f"component {name!r}", str(exc))
        raise r.fail(key, f"cannot build a {type_name!r}: {said}") from None
    if not isinstance(component, Component) or component.name != name:
        raise r.fail(key, f"factory of type {type_name!r} returned {component!r}, "
                          f"not a Component named {name!r}")
    return component


def _values(r: _Reader, spec: dict, table: str, key: str, parameters: dict) -> dict:
    """A component's ``parameters`` or ``start`` table, ``{ param = ... }`` resolved."""
    values = {}
    for pname, value in r.table(spec.get(table, {}), f"{key}.{table}").items():
        pkey = f"{key}.{table}.{pname}"
        if isinstance(value, dict):
            r.keys(value, ("param",), pkey)
            if "param" not in value:
                raise r.fail(pkey, 'a table value must be { param = "<name of a [parameters] entry>" }')
            value = _param(r, value["param"], f"{pkey}.param", parameters)
        values[pname] = value
    return values


def _fmu_component(r: _Reader, name: str, spec: dict, key: str, values: dict,
                   parameters: dict) -> Component:
    """``fmu = "<file>"``: the FMU (relative to the scenario file), its parameters and input
    start values set by name (checked by `FmuComponent`)."""
    from .component import TIMINGS, CONTINUOUS
    from .fmu import FmuComponent
    fmu = Path(r.string(spec["fmu"], f"{key}.fmu"))
    path = fmu if fmu.is_absolute() else r.path.parent / fmu
    if not path.is_file():
        raise r.fail(f"{key}.fmu", f"the FMU file {str(path)!r} does not exist")
    timing = r.string(spec.get("timing", CONTINUOUS), f"{key}.timing")
    if timing not in TIMINGS:
        raise r.fail(f"{key}.timing", f"{timing!r}: expected one of {', '.join(TIMINGS)}"
                     + closest_hint(timing, TIMINGS))
    start = _values(r, spec, "start", key, parameters)
    try:
        return FmuComponent(name, path, parameters=values, start=start, timing=timing)
    except ConfigurationError as exc:       # the key path names the component already
        raise r.fail(key, unsaid(f"component {name!r}", str(exc))) from None


def _read_connections(r: _Reader, raw: object, parameters: dict
                      ) -> tuple[list[Connection], dict[Connection, str]]:
    """The ``[[connections]]``, and the key path of the entry that declared each."""
    if not isinstance(raw, list):
        raise r.fail("connections", "expected an array of tables: write [[connections]]")
    connections = []
    where: dict[Connection, str] = {}
    for i, spec in enumerate(raw):
        key = f"connections[{i}]"
        spec = r.table(spec, key)
        r.keys(spec, _CONNECTION_KEYS, key)
        for end in ("from", "to"):
            if end not in spec:
                raise r.fail(f"{key}.{end}", 'missing: write from = "component.output", to = "component.input"')
            r.string(spec[end], f"{key}.{end}")
        delay = spec.get("delay", 0.0)
        if isinstance(delay, str):
            delay = _param(r, delay, f"{key}.delay", parameters)
        delay = r.number(delay, f"{key}.delay")
        connection = Connection(spec["from"], spec["to"], delay)
        connections.append(connection)
        where.setdefault(connection, key)
    return connections, where


def _build_system(r: _Reader, components: list[Component], connections: list[Connection],
                  where: dict[Connection, str], settings: dict, parameters: dict) -> System:
    """The validated system; a wiring error points to the connection entry it concerns."""
    try:
        system = System(
            components, connections,
            step=settings["step"], stop=settings["stop"], start=settings.get("start", 0.0),
            order=settings.get("order"), algorithm=settings.get("algorithm", "gauss-seidel"),
            parameters=dict(parameters),
        )
        system.validate()
    except WiringError as exc:
        key = where.get(exc.connection, "connections") if exc.connection is not None else "connections"
        raise r.fail(key, str(exc)) from None
    except ConfigurationError as exc:
        raise r.fail("system", str(exc)) from None
    return system

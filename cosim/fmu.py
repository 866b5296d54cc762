"""A co-simulation FMU (FMI 2.0 or 3.0) as a `Component` (the one module that talks to fmpy).

Variable names are resolved to value references once, at construction, from the model
description (`cosim.fmu_interface`: every input and output, of any type; an FMI 3.0 array is
one variable per element). An FMI 2.0 FMU whose inputs and outputs are all Real takes the fast
path: each step makes one batched ``fmi2SetReal`` (all inputs) and one ``fmi2GetReal`` (all
outputs) on preallocated ctypes arrays, plus ``fmi2DoStep``, and the compiled loop can step
it. Any other FMU sets and gets its variables through fmpy, one call per type and step, each
value checked against its variable's type first (an integer outside a narrower input's range
is an error naming it, not a wrapped value). Messages the FMU logs are kept in a bounded list
and appended to every error, because fmpy alone only reports e.g. "failed to instantiate".

The component's state is the FMU's serialized state (``fmi2GetFMUstate`` then
``fmi2SerializeFMUstate``, or FMI 3.0's; the FMU state is freed at once), so it is bytes that
outlive the instance; its state vector needs the serialized state to be JSON (as wavecosim's
FMUs write it).
"""

from __future__ import annotations

import ctypes
import itertools
import json
import shutil
import weakref
from collections import deque
from collections.abc import Mapping
from ctypes import byref
from pathlib import Path

import fmpy
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2FMUstate,
    fmi2Real,
    fmi2True,
    fmi2ValueReference,
)

from . import fmu_library
from .component import CONTINUOUS, Component, state_floats, with_state_floats
from .errors import ConfigurationError, CosimError, StateError, closest_hint
from .fmu_description import read_model_description
from .fmu_interface import read_interface
from .variable_types import FLOAT64

__all__ = ["FmuComponent", "FmuError"]

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")

_log_keys = itertools.count(1)
_log_routes: dict[int, "weakref.ref[FmuComponent]"] = {}


def _route_log(env, instance_name, status, category, message) -> None:
    """The one logger callback of the process: hand the message to the instance it came from."""
    ref = _log_routes.get(env or 0)
    component = ref() if ref is not None else None
    if component is not None:
        component._on_log(env, instance_name, status, category, message)


# kept referenced for the life of the process: C code holds a pointer to it
_LOGGER = fmi2CallbackLoggerTYPE(_route_log)


class FmuError(CosimError, RuntimeError):
    """An FMI call failed; the message ends with the FMU's recent log messages."""


class FmuComponent(Component):
    """A co-simulation FMU (FMI 2.0 or 3.0) behind the `Component` interface.

    Parameters
    ----------
    name : str
        Instance name (also passed to fmi2Instantiate / fmi3InstantiateCoSimulation).
    path : path-like
        The ``.fmu`` file.
    parameters : mapping of str to value, optional
        Values of variables with causality "parameter" (FMI 3.0: also "structuralParameter"),
        set after instantiation and before initialization mode; each checked against its
        variable's type, declared range and (an enumeration) items, which may be given by
        name. An array takes a list of all its elements, or one element by ``name[i]``.
    start : mapping of str to value, optional
        Start values of inputs (checked the same way), used where an input is not connected
        and for the first exchange; the model description's own start values otherwise.
    timing : {"continuous", "sampled"}
        Meaning of the outputs after a step; FMI's own is "continuous".
    log_limit : int
        How many of the FMU's most recent log messages are kept.

    Notes
    -----
    Inputs are the variables with causality "input" and outputs those with causality
    "output", in model-description order (an array's elements in order), of every type FMI
    2.0 and 3.0 have but FMI 3.0's clocks; `types` says which are not Float64. An input's start
    value becomes its entry in `input_start`.
    """

    def __init__(
        self,
        name: str,
        path: str | Path,
        *,
        parameters: Mapping[str, object] | None = None,
        start: Mapping[str, object] | None = None,
        timing: str = CONTINUOUS,
        log_limit: int = 50,
    ):
        self.name = name              # for the messages until Component.__init__
        self.path = Path(path)
        md = read_model_description(name, self.path)
        self.model_description = md
        self.interface = iface = read_interface(name, md)
        self.fmi_version = md.fmiVersion
        inputs = [p.name for p in iface.inputs]
        outputs = [p.name for p in iface.outputs]
        input_start = {p.name: p.start for p in iface.inputs if p.start is not None}
        given = self._checked_starts(start or {})
        input_start.update(given)
        types = {p.name: p.type for p in (*iface.inputs, *iface.outputs) if p.type is not FLOAT64}
        super().__init__(name, inputs, outputs, timing=timing, input_start=input_start,
                         types=types)
        self._fast = iface.real_only
        # the calls of every step, chosen once: the fast path keeps its own code unbranched
        if not self._fast:
            self.set_inputs, self.get_outputs = self._set_typed, self._get_typed
        if self.fmi_version != "2.0":
            self.do_step = self._step_fmi3
        self._in_vr = (fmi2ValueReference * len(inputs))(*(p.vr for p in iface.inputs))
        self._out_vr = (fmi2ValueReference * len(outputs))(*(p.vr for p in iface.outputs))
        self._in_values = (fmi2Real * len(inputs))()
        self._out_values = (fmi2Real * len(outputs))()
        self._in_batches = iface.batches(iface.inputs)
        self._out_batches = iface.batches(iface.outputs)
        self._narrow = [p.type.kind == "integer" and p.type.bits < 64 for p in iface.inputs]
        self._parameters = self._check_parameters(parameters or {})
        # the start values given are set with the parameters, before initialization, so
        # that the FMU's initial outputs follow them (an input's own start is the FMU's)
        ports = [p for p in iface.inputs if p.name in given]
        self._parameters += [(suffix, vrs, [given[ports[i].name] for i in indices])
                             for suffix, vrs, indices in iface.batches(ports)]
        self.can_get_set_state = bool(md.coSimulation.canGetAndSetFMUstate)
        self.can_serialize_state = bool(md.coSimulation.canSerializeFMUstate)
        self.log: deque[str] = deque(maxlen=log_limit)
        self._callbacks = self._make_callbacks() if self.fmi_version == "2.0" else None
        self._fmu = None
        self._hot = None
        self._unzipdir: str | None = None
        self._initialized = False

    def _known(self, name: str, kinds: str) -> ConfigurationError:
        """The error for a name that is no settable variable of this FMU, with the closest."""
        iface = self.interface
        names = [*iface.parameters, *iface.arrays, *(p.name for p in iface.inputs)]
        variable = next((v for v in self.model_description.modelVariables if v.name == name),
                        None)
        if variable is not None:
            return ConfigurationError(
                f"component {self.name!r}: {name!r} is a variable of causality "
                f"{variable.causality!r} of {self.path.name}: only {kinds} can be set")
        return ConfigurationError(f"component {self.name!r}: {self.path.name} has no "
                                  f"{kinds.rstrip('s')} {name!r}" + closest_hint(name, names))

    def _checked_starts(self, start: Mapping[str, object]) -> dict:
        """Input start values given by name, checked."""
        ports = {p.name: p for p in self.interface.inputs}
        out = {}
        for name, value in start.items():
            elements = self.interface.arrays.get(name)
            if elements is not None and name not in ports:
                values = self._array_values(name, elements, value)
                out.update((e, ports[e].check(v, f"component {self.name!r}: input {e!r}"))
                           for e, v in zip(elements, values))
                continue
            port = ports.get(name)
            if port is None:
                raise self._known(name, "inputs")
            out[name] = self._value(port, value, "input")
        return out

    def _value(self, port, value, role: str):
        try:
            return port.check(value, f"component {self.name!r}: {role} {port.name!r}")
        except ValueError as exc:
            raise ConfigurationError(str(exc)) from None

    def _array_values(self, name: str, elements: list, value) -> list:
        if not isinstance(value, (list, tuple)) or len(value) != len(elements):
            raise ConfigurationError(
                f"component {self.name!r}: {name!r} is an array of {len(elements)} elements: "
                f"expected a list of {len(elements)} values, got {value!r}")
        return list(value)

    def _check_parameters(self, parameters: Mapping[str, object]) -> list[tuple[str, list, list]]:
        """The given parameters, checked, as ``(fmpy suffix, value references, values)``
        batches to set (an array whole: its given elements, the others at their start)."""
        iface = self.interface
        chosen: dict[str, object] = {}
        for pname, value in parameters.items():
            elements = iface.arrays.get(pname)
            if elements is not None and pname not in iface.parameters and elements[0] in iface.parameters:
                for e, v in zip(elements, self._array_values(pname, elements, value)):
                    chosen[e] = self._value(iface.parameters[e], v, "parameter")
                continue
            port = iface.parameters.get(pname)
            if port is None:
                raise self._known(pname, "parameters")
            chosen[pname] = self._value(port, value, "parameter")
        # whole arrays: an element given sets the array, the others at their start values
        ports, values = [], []
        for pname, port in iface.parameters.items():
            array = next((a for a, els in iface.arrays.items() if pname in els), None)
            if pname in chosen or (array is not None and any(e in chosen for e in iface.arrays[array])):
                if pname not in chosen and port.start is None:
                    raise ConfigurationError(
                        f"component {self.name!r}: parameter {pname!r} has no start value: "
                        f"give every element of {array!r}")
                ports.append(port)
                values.append(chosen.get(pname, port.start))
        self._set_parameters = list(zip(ports, values))
        return [(suffix, vrs, [values[i] for i in indices])
                for suffix, vrs, indices in iface.batches(ports)]

    def parameter_settings(self) -> list[tuple[str, str, int, object]]:
        """``(name, type, value reference, value)`` of every parameter value this component
        sets at set-up (the type as fmpy's setter names it: "Real", "Integer", "Boolean",
        "String" for FMI 2.0, "Float64", "Int8"... for FMI 3.0), in the order set."""
        suffix = self.interface.setters()
        return [(port.name, suffix[port.type.name], port.vr, value)
                for port, value in self._set_parameters]

    # -- logging ------------------------------------------------------------------

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        """The FMI callbacks of this instance: the process's one logger, fmpy's memory functions."""
        callbacks = fmi2CallbackFunctions()
        # fmpy's logger proxy keeps ONE logger for the whole process (the last one added), so
        # every instance shares one callback that routes each message by componentEnvironment.
        self._log_key = next(_log_keys)
        _log_routes[self._log_key] = weakref.ref(self)
        callbacks.logger = _LOGGER
        callbacks.componentEnvironment = self._log_key
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        try:
            from fmpy.logging import addLoggerProxy  # formats the variadic message in C

            addLoggerProxy(byref(callbacks))
        except Exception as exc:  # without the proxy, messages arrive unformatted
            self.log.append(f"[master] fmpy logger proxy unavailable: {exc}")
        return callbacks

    def __del__(self):
        _log_routes.pop(getattr(self, "_log_key", None), None)

    def _on_log(self, env, instance_name, status, category, message) -> None:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        self.log.append(f"[{label}] {cat}: {text}" if cat else f"[{label}] {text}")

    def _error(self, what: str, exc: BaseException) -> FmuError:
        """``what`` failed, why, and the FMU's log. Each thing is said once: where the
        exception names the call already (fmpy's "fmi2Terminate failed with status 3"), its
        words follow ``what`` (which may give the call's arguments) instead of repeating it."""
        tail = "\n  ".join(self.log) if self.log else "(none)"
        text = str(exc)
        call = what.rsplit(": ", 1)[-1]
        name = call.split("(")[0]
        if name and text.startswith(name + " "):
            return FmuError(f"{what}{text[len(name):]}\n FMU log:\n  {tail}")
        return FmuError(f"{what} failed: {text}\n FMU log:\n  {tail}")

    # -- Component interface ----------------------------------------------------

    def setup(self, start_time: float, step: float) -> None:
        self.terminate()  # a second run starts from a fresh instance
        md = self.model_description
        self.log.clear()
        stage = "extract"
        try:
            self._fmu = fmu_library.take(self.path, md, self.name)
            if self._fmu is None:
                self._unzipdir = fmu_library.unpack(self.path, f"component {self.name!r}: FMU")
                stage = "load"
                self._fmu = fmu_library.load(self._unzipdir, self.path, md, self.name)
            self._unzipdir = self._fmu.unzipDirectory
            if self.fmi_version == "2.0":
                stage = "fmi2Instantiate"
                self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
                stage = "fmi2SetupExperiment"
                self._fmu.setupExperiment(startTime=start_time)
            else:
                stage = "fmi3InstantiateCoSimulation"
                self._fmu.instantiate(loggingOn=True, logMessage=self._fmi3_logger())
            for suffix, vrs, values in self._parameters:
                stage = f"setting parameters {self._names(vrs)} = {values!r}"
                getattr(self._fmu, f"set{suffix}")(vrs, values)
            stage = f"{self._fmi}EnterInitializationMode"
            if self.fmi_version == "2.0":
                self._fmu.enterInitializationMode()
            else:
                self._fmu.enterInitializationMode(startTime=start_time)
            self._initialized = True
        except Exception as exc:
            error = self._error(f"{self.path.name}: {stage}", exc)
            self._release()
            raise error from exc

    @property
    def _fmi(self) -> str:
        """The prefix of the FMI functions: "fmi2" or "fmi3"."""
        return "fmi2" if self.fmi_version == "2.0" else "fmi3"

    def _names(self, vrs) -> str:
        names = {v.valueReference: v.name for v in self.model_description.modelVariables}
        return ", ".join(repr(names.get(vr, vr)) for vr in vrs)

    def _fmi3_logger(self):
        """The FMI 3.0 log callback of this instance (not variadic: no proxy needed)."""
        ref = weakref.ref(self)

        def log(env, status, category, message):
            component = ref()
            if component is not None:
                component._on_log(env, None, status, category, message)
        return log

    def exit_initialization(self) -> None:
        try:
            self._fmu.exitInitializationMode()
        except Exception as exc:
            error = self._error(f"{self.path.name}: {self._fmi}ExitInitializationMode", exc)
            self._release()
            raise error from exc

    # The three calls of every step go straight to the binary's functions: fmpy's checking
    # wrapper costs about 3 us a call, more than the master's own work, and even ctypes'
    # conversion of declared argument types costs 0.65 us a call (measured 2026-12-13). So
    # fmi2SetReal and fmi2GetReal use undeclared function pointers at the same addresses,
    # called with arguments that are already C values (the instance as c_void_p, the ctypes
    # arrays, c_size_t counts); fmi2DoStep keeps fmpy's declaration (its two doubles would
    # need converting anyway). The status is checked here the way fmpy checks it.

    def _raw(self):
        dll, comp = self._fmu.dll, self._fmu.component

        def undeclared(name):
            fn = dll._FuncPtr(ctypes.cast(getattr(dll, name), ctypes.c_void_p).value)
            fn.restype = ctypes.c_int
            return fn

        self._hot = (undeclared("fmi2SetReal"), dll.fmi2DoStep, undeclared("fmi2GetReal"),
                     ctypes.c_void_p(comp), ctypes.c_size_t(len(self._in_vr)),
                     ctypes.c_size_t(len(self._out_vr)))
        return self._hot

    def _status(self, what: str, status: int) -> FmuError:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        return self._error(what, RuntimeError(f"{what.split('(')[0]} failed with status "
                                              f"{status} ({label})"))   # said once: _error

    def fmi_functions(self) -> tuple | None:
        """The instance, the binary's fmi2SetReal / fmi2DoStep / fmi2GetReal and the value
        references, for a compiled loop (see `Component.fmi_functions`); None before setup,
        and for an FMU that is not FMI 2.0 with Real inputs and outputs only (see
        `compiled_loop_refusal`)."""
        if self._fmu is None or not self._fast:
            return None
        dll = self._fmu.dll
        address = [ctypes.cast(getattr(dll, f), ctypes.c_void_p).value
                   for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")]
        return (self._fmu.component, *address, self._in_vr, self._out_vr)

    def call_error(self, call: str, status: int, t: float, h: float) -> FmuError:
        """The error `set_inputs`, `do_step` or `get_outputs` raises when `call`
        (fmi2SetReal, fmi2DoStep, fmi2GetReal) returns `status` at t with step h."""
        return self._status(f"fmi2DoStep(t={t:.10g}, h={h!r})" if call == "fmi2DoStep" else call,
                            status)

    def compiled_loop_refusal(self) -> str | None:
        """Why the compiled loop cannot step this FMU (None if it can): it calls fmi2SetReal,
        fmi2DoStep and fmi2GetReal only."""
        if self.fmi_version != "2.0":
            return f"component {self.name!r} is an FMI {self.fmi_version} FMU"
        if not self._fast:
            odd = next(p for p in (*self.interface.inputs, *self.interface.outputs)
                       if p.type is not FLOAT64)
            return (f"component {self.name!r} has {odd.type.name} variables ({odd.name!r}): "
                    f"the compiled loop exchanges Real values only")
        return None

    def set_inputs(self, values: list) -> None:
        self._in_values[:] = values
        setr, _, _, comp, n_in, _ = self._hot or self._raw()
        status = setr(comp, self._in_vr, n_in, self._in_values)
        if status > 1:
            raise self._status("fmi2SetReal", status)

    def do_step(self, t: float, h: float) -> None:
        _, step, _, comp, _, _ = self._hot or self._raw()
        status = step(comp, t, h, fmi2True)
        if status > 1:
            raise self.call_error("fmi2DoStep", status, t, h)

    def get_outputs(self) -> list:
        _, _, getr, comp, _, n_out = self._hot or self._raw()
        status = getr(comp, self._out_vr, n_out, self._out_values)
        if status > 1:
            raise self._status("fmi2GetReal", status)
        return self._out_values[:]

    # -- any type, any version (through fmpy, one call per type; chosen in __init__) ------

    def _set_typed(self, values: list) -> None:
        ports = self.interface.inputs
        for i in range(len(values)):
            if self._narrow[i]:       # ctypes would wrap a value outside a narrower integer
                port = ports[i]
                value = values[i]
                if not port.type.low <= value <= port.type.high:
                    raise FmuError(f"input {port.name!r} = {value} is outside the range of "
                                   f"{port.type.name} ({port.type.low} .. {port.type.high})")
        for suffix, vrs, indices in self._in_batches:
            call = f"{self._fmi}Set{suffix}"
            try:
                getattr(self._fmu, f"set{suffix}")(vrs, [values[i] for i in indices])
            except Exception as exc:
                raise self._error(call, exc) from exc

    def _get_typed(self) -> list:
        out = [None] * len(self.outputs)
        fmi2 = self.fmi_version == "2.0"
        for suffix, vrs, indices in self._out_batches:
            call = f"{self._fmi}Get{suffix}"
            try:
                got = (getattr(self._fmu, f"get{suffix}")(vrs) if fmi2 else
                       getattr(self._fmu, f"get{suffix}")(vrs, nValues=len(indices)))
            except Exception as exc:
                raise self._error(call, exc) from exc
            if suffix == "Boolean":
                got = [bool(x) for x in got]
            elif suffix == "String":
                got = [x.decode("utf-8") if isinstance(x, bytes) else (x or "") for x in got]
            elif suffix == "Binary":
                got = [bytes(x or b"") for x in got]
            for i, value in zip(indices, got):
                out[i] = value
        return out

    def _step_fmi3(self, t: float, h: float) -> None:
        what = f"fmi3DoStep(t={t:.10g}, h={h!r})"
        try:
            _, terminate, early, last = self._fmu.doStep(t, h)
        except Exception as exc:
            raise self._error(what, exc) from exc
        if terminate:
            raise self._error(what, RuntimeError("the FMU asked to terminate the simulation"))
        if early:
            raise self._error(what, RuntimeError(f"the FMU returned early, at t = {last:.10g}"))

    def _check_state(self, what: str) -> None:
        """StateError unless the FMU can get, set and serialize its state and is set up."""
        for flag, able in (("canGetAndSetFMUstate", self.can_get_set_state),
                           ("canSerializeFMUstate", self.can_serialize_state)):
            if not able:
                raise StateError(f"component {self.name!r}: cannot {what} the state of "
                                 f"{self.path.name}: its model description says {flag} = false")
        if self._fmu is None:
            raise StateError(f"component {self.name!r}: cannot {what} the state of "
                             f"{self.path.name} before setup (no instance)")

    def _free_state(self, handle) -> None:
        try:
            if self.fmi_version == "2.0":
                self._fmu.freeFMUstate(handle)
            else:
                self._fmu.freeFMUState(handle)
        except Exception as exc:
            raise self._error(f"{self._fmi}FreeFMU{self._s}tate", exc) from exc

    @property
    def _s(self) -> str:
        """FMI 2.0 spells the FMU state "FMUstate", FMI 3.0 "FMUState"."""
        return "s" if self.fmi_version == "2.0" else "S"

    def get_state(self) -> bytes:
        """The serialized FMU state (fmi2GetFMUstate, fmi2SerializeFMUstate, fmi2FreeFMUstate,
        or FMI 3.0's).

        Raises
        ------
        StateError
            If the model description says canGetAndSetFMUstate or canSerializeFMUstate false.
        FmuError
            If an FMI call fails.
        """
        self._check_state("save")
        fmi2, s = self.fmi_version == "2.0", self._s
        try:
            handle = self._fmu.getFMUstate() if fmi2 else self._fmu.getFMUState()
        except Exception as exc:
            raise self._error(f"{self._fmi}GetFMU{s}tate", exc) from exc
        try:
            blob = (self._fmu.serializeFMUstate(handle) if fmi2 else
                    self._fmu.serializeFMUState(handle))
        except Exception as exc:
            error = self._error(f"{self._fmi}SerializeFMU{s}tate", exc)
            self._free_state(handle)
            raise error from exc
        self._free_state(handle)
        return blob

    def set_state(self, state: bytes) -> None:
        """Restore a state from `get_state` (fmi2DeSerializeFMUstate, fmi2SetFMUstate,
        fmi2FreeFMUstate, or FMI 3.0's)."""
        self._check_state("restore")
        if not isinstance(state, (bytes, bytearray)):
            raise StateError(f"component {self.name!r}: a serialized FMU state (bytes) is "
                             f"expected, not a {type(state).__name__}")
        fmi2, s = self.fmi_version == "2.0", self._s
        handle = fmi2FMUstate() if fmi2 else None
        try:
            if fmi2:
                self._fmu.deSerializeFMUstate(bytes(state), handle)
                self._fmu.setFMUstate(handle)
            else:
                handle = self._fmu.deserializeFMUState(bytes(state))
                self._fmu.setFMUState(handle)
        except Exception as exc:
            what = (f"{self._fmi}SetFMU{s}tate" if handle else
                    f"{self._fmi}De{'S' if fmi2 else 's'}erializeFMU{s}tate")
            error = self._error(what, exc)
            if handle:
                self._free_state(handle)
            raise error from exc
        self._free_state(handle)

    def _decoded(self, blob: bytes) -> object:
        """The serialized state as JSON (StateError naming the component if it is not)."""
        try:
            return json.loads(blob.decode("utf-8"))
        except ValueError as exc:     # UnicodeDecodeError and JSONDecodeError
            raise StateError(
                f"component {self.name!r}: the serialized state of {self.path.name} is not "
                f"JSON ({type(exc).__name__}: {exc}), so its floating-point entries are "
                f"unknown: a state vector needs an FMU whose serialized state is JSON") from None

    def state_vector(self) -> list[float]:
        """The floating-point entries of the serialized state, decoded as JSON (see
        `cosim.component.state_floats`); StateError if it is not JSON."""
        return state_floats(self._decoded(self.get_state()), f"component {self.name!r}")

    def set_state_vector(self, values) -> None:
        """The current serialized state with its floating-point entries replaced, encoded
        again as JSON and restored."""
        state = with_state_floats(self._decoded(self.get_state()), values,
                                  f"component {self.name!r}")
        self.set_state(json.dumps(state).encode("utf-8"))

    def terminate(self) -> None:
        """fmi2Terminate (fmi3Terminate), free the instance and give its binary back: unloaded and its folder
        deleted, or kept loaded for the next instance within `fmu_library.keeping_loaded`
        (idempotent)."""
        error = None
        try:
            if self._fmu is not None and self._initialized:
                try:
                    self._fmu.terminate()
                except Exception as exc:
                    error = self._error(f"{self._fmi}Terminate", exc)
        finally:
            self._release()       # whatever happened above, even a KeyboardInterrupt
        if error is not None:
            raise error

    def _release(self) -> None:
        """Free whatever exists, never raising: used on every exit path."""
        fmu, self._fmu = self._fmu, None
        self._hot = None
        self._initialized = False
        if fmu is not None:
            if fmu.component is not None:
                if self.fmi_version == "2.0":
                    fmu.fmi2FreeInstance(fmu.component)
                else:
                    fmu.fmi3FreeInstance(fmu.component)
            fmu_library.unload(fmu)            # kept loaded for the next instance, or freed
        elif self._unzipdir is not None:       # unpacked, but the binary did not load
            shutil.rmtree(self._unzipdir, ignore_errors=True)
        self._unzipdir = None

"""An FMI 2.0 co-simulation FMU as a `Component` (the one module that talks to fmpy).

Variable names are resolved to value references once, at construction, from
the model description. Each step makes one batched ``fmi2SetReal`` (all inputs)
and one ``fmi2GetReal`` (all outputs) on preallocated ctypes arrays, plus
``fmi2DoStep``. Messages the FMU logs are kept in a bounded list and appended
to every error, because fmpy alone only reports e.g. "failed to instantiate".

The component's state is the FMU's serialized state (``fmi2GetFMUstate`` then
``fmi2SerializeFMUstate``; the FMU state is freed at once), so it is bytes that outlive the
instance; its state vector needs the serialized state to be JSON (as wavecosim's FMUs write it).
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
    FMU2Slave,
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
from .fmu_description import check_value, read_model_description, real_interface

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
    """A co-simulation FMU (FMI 2.0) behind the `Component` interface.

    Parameters
    ----------
    name : str
        Instance name (also passed to fmi2Instantiate).
    path : path-like
        The ``.fmu`` file.
    parameters : mapping of str to value, optional
        Values of variables with causality "parameter", set after
        instantiation and before initialisation mode (Real, Integer, Boolean or
        String, according to the variable's type).
    timing : {"continuous", "sampled"}
        Meaning of the outputs after a step; FMI's own is "continuous".
    log_limit : int
        How many of the FMU's most recent log messages are kept.

    Notes
    -----
    Inputs are the Real variables with causality "input" and outputs those
    with causality "output", in model-description order; an input's start
    value becomes its entry in `input_start`.
    """

    def __init__(
        self,
        name: str,
        path: str | Path,
        *,
        parameters: Mapping[str, object] | None = None,
        timing: str = CONTINUOUS,
        log_limit: int = 50,
    ):
        self.path = Path(path)
        md = read_model_description(name, self.path)
        self.model_description = md
        variables = {v.name: v for v in md.modelVariables}
        inputs, outputs, input_start = real_interface(name, md)
        super().__init__(name, inputs, outputs, timing=timing, input_start=input_start)
        self._in_vr = (fmi2ValueReference * len(inputs))(*(variables[n].valueReference for n in inputs))
        self._out_vr = (fmi2ValueReference * len(outputs))(*(variables[n].valueReference for n in outputs))
        self._in_values = (fmi2Real * len(inputs))()
        self._out_values = (fmi2Real * len(outputs))()
        self._parameters = self._check_parameters(parameters or {}, variables)
        self.can_get_set_state = bool(md.coSimulation.canGetAndSetFMUstate)
        self.can_serialize_state = bool(md.coSimulation.canSerializeFMUstate)
        self.log: deque[str] = deque(maxlen=log_limit)
        self._callbacks = self._make_callbacks()
        self._fmu: FMU2Slave | None = None
        self._hot = None
        self._unzipdir: str | None = None
        self._initialized = False

    def _check_parameters(self, parameters: Mapping[str, object],
                          variables: Mapping) -> list[tuple[str, str, int, object]]:
        """``(name, type, value reference, value)`` of each given parameter, checked."""
        checked = []
        for pname, value in parameters.items():
            v = variables.get(pname)
            if v is None:
                raise ConfigurationError(
                    f"component {self.name!r}: {self.path.name} has no variable {pname!r}"
                    + closest_hint(pname, [x.name for x in self.model_description.modelVariables
                                     if x.causality == "parameter"]))
            if v.causality != "parameter":
                raise ConfigurationError(
                    f"component {self.name!r}: {pname!r} has causality {v.causality!r}, not 'parameter'")
            checked.append((pname, v.type, v.valueReference, check_value(self.name, pname, v.type, value)))
        return checked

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
        tail = "\n  ".join(self.log) if self.log else "(none)"
        return FmuError(f"{what} failed: {exc}\n FMU log:\n  {tail}")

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
            stage = "fmi2Instantiate"
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
            stage = "fmi2SetupExperiment"
            self._fmu.setupExperiment(startTime=start_time)
            for pname, ptype, vr, value in self._parameters:
                stage = f"setting parameter {pname!r} = {value!r}"
                setter = "Integer" if ptype == "Enumeration" else ptype
                getattr(self._fmu, f"set{setter}")([vr], [value])
            stage = "fmi2EnterInitializationMode"
            self._fmu.enterInitializationMode()
            self._initialized = True
        except Exception as exc:
            error = self._error(f"{self.path.name}: {stage}", exc)
            self._release()
            raise error from exc

    def exit_initialization(self) -> None:
        try:
            self._fmu.exitInitializationMode()
        except Exception as exc:
            error = self._error(f"{self.path.name}: fmi2ExitInitializationMode", exc)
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
                                              f"{status} ({label})"))

    def fmi_functions(self) -> tuple | None:
        """The instance, the binary's fmi2SetReal / fmi2DoStep / fmi2GetReal and the value
        references, for a compiled loop (see `Component.fmi_functions`); None before setup."""
        if self._fmu is None:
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

    def set_inputs(self, values: list[float]) -> None:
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

    def get_outputs(self) -> list[float]:
        _, _, getr, comp, _, n_out = self._hot or self._raw()
        status = getr(comp, self._out_vr, n_out, self._out_values)
        if status > 1:
            raise self._status("fmi2GetReal", status)
        return self._out_values[:]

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
            self._fmu.freeFMUstate(handle)
        except Exception as exc:
            raise self._error("fmi2FreeFMUstate", exc) from exc

    def get_state(self) -> bytes:
        """The serialized FMU state (fmi2GetFMUstate, fmi2SerializeFMUstate, fmi2FreeFMUstate).

        Raises
        ------
        StateError
            If the model description says canGetAndSetFMUstate or canSerializeFMUstate false.
        FmuError
            If an FMI call fails.
        """
        self._check_state("save")
        try:
            handle = self._fmu.getFMUstate()
        except Exception as exc:
            raise self._error("fmi2GetFMUstate", exc) from exc
        try:
            blob = self._fmu.serializeFMUstate(handle)
        except Exception as exc:
            error = self._error("fmi2SerializeFMUstate", exc)
            self._free_state(handle)
            raise error from exc
        self._free_state(handle)
        return blob

    def set_state(self, state: bytes) -> None:
        """Restore a state from `get_state` (fmi2DeSerializeFMUstate, fmi2SetFMUstate,
        fmi2FreeFMUstate)."""
        self._check_state("restore")
        if not isinstance(state, (bytes, bytearray)):
            raise StateError(f"component {self.name!r}: a serialized FMU state (bytes) is "
                             f"expected, not a {type(state).__name__}")
        handle = fmi2FMUstate()
        try:
            self._fmu.deSerializeFMUstate(bytes(state), handle)
            self._fmu.setFMUstate(handle)
        except Exception as exc:
            what = "fmi2SetFMUstate" if handle else "fmi2DeSerializeFMUstate"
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
        """fmi2Terminate, free the instance and give its binary back: unloaded and its folder
        deleted, or kept loaded for the next instance within `fmu_library.keeping_loaded`
        (idempotent)."""
        error = None
        try:
            if self._fmu is not None and self._initialized:
                try:
                    self._fmu.terminate()
                except Exception as exc:
                    error = self._error("fmi2Terminate", exc)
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
                fmu.fmi2FreeInstance(fmu.component)
            fmu_library.unload(fmu)            # kept loaded for the next instance, or freed
        elif self._unzipdir is not None:       # unpacked, but the binary did not load
            shutil.rmtree(self._unzipdir, ignore_errors=True)
        self._unzipdir = None

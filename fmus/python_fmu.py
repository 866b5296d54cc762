"""The Python side of every FMU, written once for every block: pythonfmu variables,
initialization, stepping, state and errors. Each FMU's script is a few generated lines that hand their ``Fmi2Slave``
to a :class:`BlockShell` (see `fmus.build`). On linux64 the FMU's binary is wavecosim's own
(`fmus/shell`), whose Python block calls :class:`CoreBlock`; other platforms (and
``--pythonfmu-binary``) carry pythonfmu's generic binary, which calls the pythonfmu methods of
:class:`BlockShell`. pythonfmu also writes every FMU's model description from
:class:`BlockShell`'s variables (both flavours).

Behaviour an importer can rely on:

* every block parameter is an FMU parameter (vectors element by element: ``Kd[1]``...), with
  the declared default, unit and description; the block is built, and every parameter checked,
  when initialization mode is left;
* a bad parameter is logged (status error, naming the parameter, its value and the valid range)
  and makes ``fmi2ExitInitializationMode`` return fmi2Error (pythonfmu's binary: fmi2Fatal);
* a step that fails (an exception in the block, a non-finite input, a communication step that
  is not a whole number of sample periods) is logged with status error, with the traceback for
  exceptions, and ``fmi2DoStep`` returns fmi2Error (pythonfmu's binary can only say
  fmi2Discard);
* ``fmi2GetFMUstate``/``fmi2SetFMUstate`` and serialization cover the whole internal state of
  the block, not only the registered variables.
"""

from __future__ import annotations

import json
import traceback
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Integer, Real, String

from .block import block_parameters
from .blocks import BLOCK_PARAMETERS, BLOCKS, resolve
from .signals import signal_info
from ..plant.robot import is_spatial, robot_info

__all__ = ["BlockShell", "CoreBlock", "core_block", "BUILD_CONFIG"]

#: Name of the build configuration file in the FMU's resources (structure fixed at build time).
BUILD_CONFIG = "wavecosim_build.json"

def structure(config: dict, resources) -> dict:
    """What the build configuration fixes of the parameters: C#2's joints and, for a spatial
    robot, its model (the MJB file in the resources, ``config["robot"]`` relative to them) and
    its task frame ``tip``."""
    out = {"c2_joints": tuple(config["c2_joints"])}
    if config.get("robot"):
        out["robot"] = str(Path(resources or ".") / config["robot"])
        out["tip"] = config.get("tip", "tip")
    return out


def joint_info(p: dict):
    """A spatial robot's joints as (name, type) pairs (the variables' descriptions and units
    name them), None for the planar arm (its variables are described as before)."""
    if not is_spatial(p):
        return None
    info = robot_info(p)
    return list(zip(info.joint_names, info.joint_types))


def _element_units(unit: str, size: int) -> list[str]:
    """Per-element units of a vector parameter ("N/m, N/m, Nm/rad" -> 3 units)."""
    parts = [u.strip() for u in unit.split(",")] if "," in unit else [unit] * size
    return parts if len(parts) == size else [unit] * size


class BlockShell:
    """Binds a block kind to a pythonfmu slave.

    Parameters
    ----------
    slave : pythonfmu.Fmi2Slave
        The FMU's model instance; its variables are registered here.
    kind : str
        Block kind (key of `fmus.blocks.BLOCKS`).
    """

    def __init__(self, slave, kind: str):
        self.slave = slave
        self.kind = kind
        self.config = self._read_config(slave.resources)
        self.values: list = []                   # value reference -> value (identity kept)
        self.fmi_names: list[str] = []           # value reference -> variable name
        self.fmi_types = ""                      # value reference -> R, I, B or S
        self.fmi_causalities = ""                # value reference -> p(arameter), i(nput), o(utput)
        self.units: dict[int, str] = {}
        self.params: list[tuple[str, int, list[int]]] = []   # (name, size or 0, vrs)
        self.block = self._make(self._structure_defaults())
        self.t = 0.0
        self.running = False   # False until initialization mode is left
        self._register()
        self.dirty = False

    def _set(self, vr: int, value) -> None:
        self.values[vr] = value
        self.dirty = True

    # -- set-up -------------------------------------------------------------------
    @staticmethod
    def _read_config(resources) -> dict:
        path = Path(resources or ".") / BUILD_CONFIG
        with open(path, encoding="utf-8") as f:
            return json.load(f)

    def _structure_defaults(self) -> dict:
        """Defaults sized for the built structure (number of links, C#2's joints)."""
        defaults = dict(self.config.get("defaults", {}))
        defaults.update(structure(self.config, self.slave.resources))
        return resolve(defaults)

    def _make(self, p: dict):
        return _make_block(self.kind, p, self.config)

    def _add(self, var, value, unit: str = "") -> int:
        vr = len(self.slave.vars)
        assert vr == len(self.values)            # value references are 0, 1, 2, ...
        self.values.append(value)
        self.fmi_names.append(var.name)
        self.fmi_types += _TYPE_CODES[type(var).__name__]
        self.fmi_causalities += var.causality.name[0]
        if unit:
            self.units[vr] = unit
        var.getter = lambda vr=vr: self.values[vr]
        var.setter = lambda v, vr=vr: self._set(vr, v)
        self.slave.register_variable(var, nested=False)
        return vr

    def _register(self) -> None:
        p = self.block.p
        for name in block_parameters(BLOCKS[self.kind], p):
            spec = BLOCK_PARAMETERS[name]
            value = p[name]
            kind = spec.form(value)
            fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                         initial=Fmi2Initial.exact)
            if kind in ("choice", "text"):
                vr = self._add(String(name, description=spec.doc, **fixed), value)
                self.params.append((name, 0, [vr]))
            elif kind == "int":
                vr = self._add(Integer(name, description=spec.doc, **fixed), int(value))
                self.params.append((name, 0, [vr]))
            elif kind == "vector":
                units = _element_units(spec.unit, len(value))
                vrs = [self._add(Real(f"{name}[{i + 1}]", description=f"{spec.doc} ({i + 1})",
                                      **fixed), float(x), units[i])
                       for i, x in enumerate(value)]
                self.params.append((name, len(value), vrs))
            else:
                vr = self._add(Real(name, description=spec.doc, **fixed), float(value), spec.unit)
                self.params.append((name, 0, [vr]))
        b = self.block
        joints = joint_info(p)
        info = {v: signal_info(v, joints) for v in b.inputs + b.outputs}
        self.in_vrs = [self._add(Real(v, causality=Fmi2Causality.input,
                                      variability=Fmi2Variability.continuous,
                                      description=info[v][1]),
                                 float(b.input_start[v]), info[v][0])
                       for v in b.inputs]
        variability = (Fmi2Variability.continuous if b.timing == "continuous"
                       else Fmi2Variability.discrete)
        outs = b.get_outputs()
        self.out_vrs = [self._add(Real(v, causality=Fmi2Causality.output, variability=variability,
                                       initial=Fmi2Initial.calculated,
                                       description=info[v][1]), float(x), info[v][0])
                        for v, x in zip(b.outputs, outs)]
        self._in0, self._out0 = len(self.values) - len(outs) - len(self.in_vrs), len(self.values) - len(outs)
        assert self.in_vrs == list(range(self._in0, self._out0))
        assert self.out_vrs == list(range(self._out0, len(self.values)))
        self._built_params = tuple(self.values[:self._in0])   # parameters come first

    # -- model description ------------------------------------------------------------
    def to_xml(self, root: Element) -> Element:
        """Add what pythonfmu leaves out: units, exact start values, and the calculated outputs
        as initial unknowns."""
        units = sorted(set(self.units.values()))
        if units:
            defs = Element("UnitDefinitions")
            for u in units:
                SubElement(defs, "Unit", name=u)
            children = list(root)
            at = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
            root.insert(at, defs)
        variables = root.find("ModelVariables")
        for vr, sv in enumerate(variables):
            real = sv.find("Real")
            if real is None:
                continue
            if vr in self.units:
                real.set("unit", self.units[vr])
            if "start" in real.attrib:   # pythonfmu writes %.16g: keep every bit
                real.set("start", repr(float(self.values[vr])))
        structure = root.find("ModelStructure")
        initial = SubElement(structure, "InitialUnknowns")
        for vr in self.out_vrs:
            SubElement(initial, "Unknown", index=str(vr + 1))
        return root

    # -- FMI calls -------------------------------------------------------------------
    def log(self, message: str, status=Fmi2Status.error) -> None:
        self.slave.log(message, status)

    def setup_experiment(self, start_time: float) -> None:
        self.t = float(start_time)

    def _build(self):
        """The block for the parameters and inputs set so far (raises ParameterError)."""
        given = {}
        for name, size, vrs in self.params:
            vals = [self.values[vr] for vr in vrs]
            given[name] = vals if size else vals[0]
        given.update(structure(self.config, self.slave.resources))
        block = self._make(resolve(given))
        block.set_inputs([float(self.values[vr]) for vr in self.in_vrs])
        block.initialize()
        self._built_params = tuple(self.values[:self._in0])
        return block

    def fmi_exit_initialization(self) -> int:
        """Check every parameter, build the block, take the inputs set during initialization.

        Returns the FMI status: OK, or Error after logging what is wrong (the parameter, its
        value and the valid range).
        """
        try:
            self.block = self._build()
        except Exception as exc:
            self.log(f"{self.slave.instance_name}: {exc}")
            return Fmi2Status.error
        self._publish()
        self.running = True
        self.dirty = False
        return Fmi2Status.ok

    def exit_initialization_mode(self) -> None:
        """pythonfmu's binary: it can report a failure here only by an exception (fmi2Fatal)."""
        if self.fmi_exit_initialization() != Fmi2Status.ok:
            raise RuntimeError(f"{self.slave.instance_name}: initialization failed (see the log)")

    def _publish(self) -> None:
        # inputs and outputs were registered last, outputs after inputs: contiguous slices
        self.values[self._out0:] = self.block.get_outputs()

    def fmi_step(self, t: float, h: float) -> int:
        """One communication step; the FMI status: OK, or Error after logging why (with the
        traceback of an unexpected exception)."""
        block = self.block
        block.u = self.values[self._in0:self._out0]
        try:
            block.step(h)
        except Exception as exc:
            detail = "" if type(exc).__name__ == "StepError" else "\n" + traceback.format_exc()
            self.log(f"{self.slave.instance_name}: step at t = {t:.10g} s, h = {h:g} s failed: "
                     f"{exc}{detail}")
            return 3   # Fmi2Status.error (a plain int: this is the hot path)
        self._publish()
        self.t = t + h
        return 0

    def do_step(self, t: float, h: float) -> bool:
        """pythonfmu's binary: False becomes fmi2Discard, the only failure it can return."""
        return self.fmi_step(t, h) == 0

    def get_real(self, vrs) -> list[float]:
        if self.dirty and not self.running:
            # outputs read during initialization follow the parameters set so far
            try:
                self.block = self._build()
                self._publish()
            except Exception:
                pass   # reported when initialization mode is left
            self.dirty = False
        values = self.values
        return [values[vr] for vr in vrs]

    def set_real(self, vrs, values) -> None:
        table = self.values
        for vr, x in zip(vrs, values):
            table[vr] = x
        if not self.running:
            self.dirty = True

    def get_state(self) -> dict:
        """The whole state, JSON-able (pythonfmu serializes it with `json`).

        The floating-point entries are exactly the dynamic state, so that a master can treat
        them as a vector (`cosim.component.state_floats`): the block's own state, then the
        inputs. What is fixed for a run is written so that it is not mistaken for state: the
        parameter values (Real ones) and the time as exact hexadecimal strings (`float.hex`).
        The outputs are the block's; `set_state` publishes them again from it.
        """
        fixed = [float.hex(v) if code == "R" else v
                 for v, code in zip(self.values[:self._in0], self.fmi_types)]
        return {"block": self.block.get_state(), "inputs": self.values[self._in0:self._out0],
                "parameters": fixed, "t": float.hex(self.t), "running": self.running}

    def set_state(self, state: dict) -> None:
        name = self.slave.instance_name
        try:
            block, inputs, fixed = state["block"], list(state["inputs"]), state["parameters"]
            t, running = float.fromhex(state["t"]), bool(state["running"])
            params = [float.fromhex(v) if code == "R" else v
                      for v, code in zip(fixed, self.fmi_types)]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{name}: not a state of a wavecosim FMU "
                             f"({type(exc).__name__}: {exc})") from None
        n_in = self._out0 - self._in0
        if len(fixed) != self._in0 or len(inputs) != n_in:
            raise ValueError(f"{name}: the state has {len(fixed)} parameter values and "
                             f"{len(inputs)} inputs, this FMU has {self._in0} parameter values "
                             f"and {n_in} inputs")
        self.values[:self._in0] = params
        self.values[self._in0:self._out0] = inputs
        if tuple(params) != self._built_params:
            # saved with other parameters (e.g. restored after fmi2Reset): the block first
            self.block = self._build()
        self.t = t
        self.running = running
        self.dirty = False
        self.block.set_state(_tuples(block))
        self._publish()


_TYPE_CODES = {"Real": "R", "Integer": "I", "Boolean": "B", "String": "S"}


def _make_block(kind: str, p: dict, config: dict):
    """The block of ``kind`` for resolved parameters ``p``; a delay line or network channel
    with the width the build configuration fixes."""
    cls = BLOCKS[kind]
    return cls(p, size=config[f"{kind}_size"]) if kind in ("delay", "network") else cls(p)


def _tuples(x):
    """JSON turns tuples into lists; give the block back the tuples it made."""
    return tuple(_tuples(v) for v in x) if isinstance(x, list) else x



class CoreBlock:
    """One block of the Python core behind wavecosim's C FMI shell: the callbacks of the
    shell's Python block type (`fmus/shell/python_block.c`) call these methods. The shell does
    everything FMI (state machine, checks of calls, value references and parameters, logging,
    the FMU state); this object only builds, steps and saves the block.

    Parameters
    ----------
    kind : str
        Block kind (key of `fmus.blocks.BLOCKS`).
    resources : str
        The FMU's resources folder (its build configuration fixes the structure).
    values : dict
        Every parameter value by FMU variable name (``"Kd[1]"``...), as the shell holds them.

    A refusal (a bad parameter, a non-finite input, a step that is no whole number of
    samples) comes back as the message string; success as None; the outputs are in
    :attr:`outputs` after every call.
    """

    def __init__(self, kind: str, resources: str, values: dict):
        self.kind = kind
        self.config = BlockShell._read_config(resources)
        given = {}
        fixed = structure(self.config, resources)
        for name in block_parameters(BLOCKS[kind], {**self.config.get("defaults", {}), **fixed}):
            if BLOCK_PARAMETERS[name].kind in ("vector", "joints") and f"{name}[1]" in values:
                items, i = [], 1
                while f"{name}[{i}]" in values:
                    items.append(values[f"{name}[{i}]"])
                    i += 1
                given[name] = items
            else:
                given[name] = values[name]
        given.update(fixed)
        self.block = _make_block(kind, resolve(given), self.config)
        self.input_start = [float(self.block.input_start[v]) for v in self.block.inputs]
        self.outputs = list(self.block.get_outputs())

    def sizes(self) -> list[int]:
        return [len(self.block.inputs), len(self.block.outputs)]

    def _publish(self) -> None:
        self.outputs[:] = self.block.get_outputs()

    def reset(self):
        self.block.reset()
        self._publish()

    def initialize(self, u: list):
        self.block.set_inputs(u)
        try:
            self.block.initialize()
        except Exception as exc:
            return f"{exc}"
        self._publish()
        return None

    def step(self, h: float, u: list):
        """One communication step with the inputs ``u``: None, or the message of the failure
        (with the traceback of an unexpected exception)."""
        block = self.block
        block.u = u
        try:
            block.step(h)
        except Exception as exc:
            detail = "" if type(exc).__name__ == "StepError" else "\n" + traceback.format_exc()
            return f"{exc}{detail}"
        self.outputs[:] = block.get_outputs()
        return None

    def get_state(self) -> str:
        """The block's state as JSON (its floating-point entries are the dynamic state)."""
        return json.dumps(self.block.get_state())

    def set_state(self, text: str):
        try:
            self.block.set_state(_tuples(json.loads(text)))
        except (TypeError, ValueError) as exc:
            return f"not a state of a wavecosim {self.kind} block ({type(exc).__name__}: {exc})"
        self._publish()
        return None


def core_block(kind: str, resources: str, values: dict):
    """The shell's Python block's constructor: a :class:`CoreBlock`, or the message of why the
    parameters make none (as the block's construction words it, no traceback: a bad parameter
    is the user's input, not a fault of the code)."""
    try:
        return CoreBlock(kind, resources, values)
    except Exception as exc:
        return f"{exc}"

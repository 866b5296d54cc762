"""A scenario of the paper exported as an SSP 1.0 package (`wavecosim export-ssp`).

The scenario is built in-process for its components, connections and stepping order; each
component becomes an instance of its block's FMU with the block's FMU parameter values (an
environment coupled as a component is an instance of ``environment.fmu``, a network on the
link is the scenario's instances of ``network.fmu``, built for the target scheme), every
delayed connection (the wave channel, or the joint angles and torques of law (3)) goes through
an instance of ``delay.fmu``, and the engine writer (`cosim.ssp_write`) compensates each delay
line for the target scheme, so the link keeps exactly ``T_d``. What no delay line can remove is
the step a Jacobi engine adds to the local loops (controller -> plant, no delay to take it
from): an exported system run in such an engine equals this master's run with
``algorithm = "jacobi"``, not its Gauss-Seidel run. ``scheme="gauss-seidel"`` exports for
sequential engines (this master) and then reproduces the direct run exactly. A spatial robot's
scenario takes the FMUs of its structure (model, tip, C#2's joints), one delay line per wave and
C#2 joint. What a package cannot carry is refused before anything is written, naming it: a
network's delay trace (a file of this machine), and a binding or connector that an FMU of the
folder lacks (FMUs built from other sources).

`export_scenario_file` writes a scenario file (TOML) the same way: a file written out component
by component (every component an FMU: wavecosim's own blocks as their FMUs, ``fmu = ...``
components as the user's FMU files, with their variables of any FMI 2.0 or 3.0 type, each
connector and parameter value typed as SSP 1.0 has them), or a file with ``[scenario] base`` as
its base scenario with its parameters.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any, Mapping

from ....fmus.build import ensure_fmus, read_config
from ....fmus.blocks import fmu_parameter_values
from ...errors import ConfigurationError
from ...latency import canonical_algorithm
from ...ssp_write import DelayLine, SspLayout, SspSystem, write_ssp
from .network import network_requested
from .scenarios import Scenario, build, find_scenario, fmu_component_types

__all__ = ["export_ssp", "export_scenario_file"]


def _delay_parameters(steps: int, step: float) -> dict[str, float]:
    """Parameters of ``delay.fmu`` for a delay of ``steps`` steps of ``step`` s."""
    return {"dt": float(step), "T_d": float(steps * step)}


def export_ssp(scenario: Scenario | str, overrides: Mapping[str, Any] | None = None,
               out: str | Path | None = None, *, scheme: str = "jacobi",
               fmu_dir=None) -> Path:
    """Write scenario ``scenario`` (with ``overrides``) as an SSP package; return its path.

    Parameters
    ----------
    scenario : Scenario or str
        The scenario, or its name or alias.
    overrides : mapping, optional
        Parameter values, as ``--set`` gives them.
    out : path-like, optional
        The package; default ``<scenario name>.ssp`` in the working folder.
    scheme : {"jacobi", "gauss-seidel"}
        The stepping scheme of the engines it is meant for; the delay lines are compensated
        for it (see the module docstring).
    fmu_dir : path-like, optional
        Folder of the FMUs (`fmus.build.ensure_fmus`: built when missing, by default).
    """
    scheme = canonical_algorithm(scheme)          # refused before any FMU is built
    if isinstance(scenario, str):
        scenario = find_scenario(scenario)
    built = build(scenario, overrides, backend="inprocess")
    if network_requested(built.parameters) and built.parameters["algorithm"] != scheme:
        # each network block takes off the steps the scheme adds around it: those of the
        # engines the package is for
        built = build(scenario, {**(overrides or {}), "algorithm": scheme}, backend="inprocess")
    system, p = built.system, built.parameters
    out = Path(out) if out is not None else Path(f"{scenario.name}.ssp")
    if p.get("robot"):       # a spatial robot: the FMUs of its structure (model, tip, joints)
        paths = ensure_fmus(fmu_dir, robot=p["robot"], tip=p.get("tip", "tip"),
                            c2_joints=p["c2_joints"])
    else:
        paths = ensure_fmus(fmu_dir, n_links=len(p["l"]), c2_joints=p["c2_joints"])
    kinds = {name: type(c.block).kind for name, c in system.components.items()}
    fmus = {name: paths[kind] for name, kind in kinds.items()}
    # each block's own values: the plant's environment is off when it is a component
    values = {name: fmu_parameter_values(kind, system.components[name].block.p)
              for name, kind in kinds.items()}
    _refuse_what_no_package_carries(scenario.name, p, system, fmus, values)
    spec = SspSystem.from_system(
        system, name=scenario.name, description=scenario.title, scheme=scheme,
        fmus=fmus, parameters=values,
        delay_line=DelayLine(paths["delay"], "u[1]", "y[1]", _delay_parameters))
    flavour = read_config(paths["plant"]).get("flavour")
    return write_ssp(spec, out, documentation=lambda layout: _documentation(scenario, p, layout,
                                                                            flavour))


def _refuse_what_no_package_carries(name: str, p: Mapping[str, Any], system,
                                    fmus: Mapping[str, Path],
                                    values: Mapping[str, Mapping[str, Any]]) -> None:
    """Refuse, naming the offender, a scenario whose package would not run as it runs here:
    a network's ``delay_trace`` (a file of this machine, which the package would name but not
    carry; and fmpy.ssp sets no String parameter), or an FMU that lacks a parameter the
    package binds or a connector it connects (FMUs of other sources or of another structure
    in an explicit folder: every engine would refuse the package, or run it without the
    value)."""
    from ...fmu import FmuComponent
    if p.get("delay_trace"):
        raise ConfigurationError(
            f"scenario {name!r}: network parameter 'delay_trace' = {p['delay_trace']!r}: an "
            f"SSP package cannot carry the trace file (the network FMU would read that path "
            f"on the machine that runs the package; fmpy.ssp sets no String parameter): "
            f"export without it (the network's own delays), or run the trace with "
            f"`wavecosim run`")
    for cname, comp in system.components.items():
        path = Path(fmus[cname])
        try:
            fmu = FmuComponent(cname, path, parameters=values[cname], timing=comp.timing)
        except ConfigurationError as exc:
            raise ConfigurationError(
                f"scenario {name!r}: the package would bind a value that {path} cannot "
                f"take: {exc}. The FMUs in {path.parent} were built from other sources; "
                f"rebuild them with `{_build_command(p, path.parent)}`") from None
        for role, want, have in (("input", comp.inputs, fmu.inputs),
                                 ("output", comp.outputs, fmu.outputs)):
            missing = [v for v in want if v not in have]
            if missing:
                raise ConfigurationError(
                    f"scenario {name!r}: component {cname!r}: {path} has no {role} "
                    f"{missing[0]!r}, which the package connects: the FMUs in {path.parent} "
                    f"were built from other sources; rebuild them with "
                    f"`{_build_command(p, path.parent)}`")


def _build_command(p: Mapping[str, Any], folder: Path) -> str:
    """The command that builds the FMUs of the structure of ``p`` into ``folder``."""
    joints = ",".join(str(j) for j in p["c2_joints"])
    if p.get("robot"):
        return (f"wavecosim build --out {folder} --robot {p['robot']} --tip "
                f"{p.get('tip', 'tip')} --c2-joints {joints}")
    return f"wavecosim build --out {folder} --links {len(p['l'])} --c2-joints {joints}"


def export_scenario_file(path: str | Path, overrides: Mapping[str, Any] | None = None,
                         out: str | Path | None = None, *, scheme: str = "jacobi",
                         fmu_dir=None) -> Path:
    """Write the scenario file ``path`` (with ``overrides``) as an SSP package; return its path.

    A file written out component by component (``[system]``, ``[components.*]``,
    ``[[connections]]``) is loaded with FMU components (`scenarios.fmu_component_types`:
    wavecosim's types as the FMUs of ``fmu_dir``, ``fmu = ...`` components as the files they
    name); each component becomes an instance of its FMU file with the parameter values it
    sets (and the start values it gives its inputs), its connectors and values typed by its
    variables. A delayed connection goes through ``delay.fmu`` (Real values only: a delayed
    connection of another type is refused naming it). A file with ``[scenario] base`` (and no
    components) is its base scenario with the file's ``[parameters]``, exported as
    `export_ssp` does.

    Parameters
    ----------
    path : path-like
        The ``.toml`` file.
    overrides : mapping, optional
        As ``--set`` gives them (`cosim.scenario_file`).
    out : path-like, optional
        The package; default ``<file stem>.ssp`` in the working folder.
    scheme, fmu_dir
        As for `export_ssp`.
    """
    from ...scenario_file import load_scenario_file
    scheme = canonical_algorithm(scheme)
    path = Path(path)
    loaded = load_scenario_file(path, types=fmu_component_types(fmu_dir), overrides=overrides)
    out = Path(out) if out is not None else Path(f"{path.stem}.ssp")
    if loaded.system is None:
        from .joint_controller import refuse_joint_controller
        refuse_joint_controller(path, loaded.scenario, "export-ssp")
        base = loaded.scenario.get("base")
        if not base:
            raise ConfigurationError(
                f"{path}: give either [scenario] base = \"<scenario name>\" with "
                f"[parameters], or a full system ([system], [components], [[connections]])")
        return export_ssp(base, {**loaded.parameters, **(overrides or {})}, out, scheme=scheme,
                          fmu_dir=fmu_dir)
    system = loaded.system
    name = str(loaded.scenario.get("name") or path.stem)
    line = None
    if any(c.delay_steps(system.step) > 0 for c in system.connections):
        line = DelayLine(ensure_fmus(fmu_dir, kinds=("delay",))["delay"], "u[1]", "y[1]",
                         _delay_parameters)
    spec = SspSystem.from_system(
        system, name=name, description=f"scenario file {path.name}", scheme=scheme,
        fmus={n: c.path for n, c in system.components.items()},
        parameters={n: _bound_values(c) for n, c in system.components.items()},
        delay_line=line)
    return write_ssp(spec, out, documentation=lambda layout: _file_documentation(
        path, name, system, layout))


def _bound_values(component) -> dict[str, Any]:
    """What an FMU component sets at set-up, as the package binds it: its parameter values
    (`FmuComponent.parameter_settings`), then the start values given to its inputs (those that
    differ from the model description's)."""
    values = {name: value for name, _, _, value in component.parameter_settings()}
    own = {p.name: p.start for p in component.interface.inputs}
    values.update((name, value) for name, value in component.input_start.items()
                  if repr(own.get(name)) != repr(value))
    return values


def _file_documentation(path: Path, name: str, system, layout: SspLayout) -> str:
    """``documentation/index.html`` of a scenario file's package: its components, how to run
    it, the scheme and the delay lines, the types of its connectors."""
    esc = html.escape
    s, h = layout.system, layout.system.step
    comps = "".join(
        f"<tr><td>{esc(c.name)}</td><td>{esc(Path(c.fmu).name)}</td>"
        f"<td>{esc(getattr(system.components.get(c.name), 'fmi_version', '2.0'))}</td>"
        f"<td>{esc(c.timing)}</td></tr>" for c in layout.instances.values())
    typed = "".join(
        f"<tr><td>{esc(c.name)}.{esc(v)}</td><td>{esc(c.types[v].shown)}</td></tr>"
        for c in layout.instances.values() for v in (*c.inputs, *c.outputs) if v in c.types)
    delays = "".join(
        f"<tr><td>{esc(d.name)}</td><td>{d.wanted}</td><td>{d.added[0]}"
        f" + {d.added[1]}</td><td>{d.steps}</td></tr>" for d in layout.delays)
    n = esc(name)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{n} (wavecosim SSP)</title></head><body>
<h1>{n}</h1>
<p>The system of the scenario file {esc(path.name)}, written by wavecosim as an SSP 1.0
package; delayed connections go through instances of delay.fmu.</p>
<h2>How to run it</h2>
<ul>
<li>wavecosim: <code>wavecosim run {n}.ssp --out out</code></li>
<li>libcosim: <code>CosimExecution.from_ssp_file("{n}.ssp")</code>, then
<code>simulate_until({s.stop:g})</code> (FMI 2.0 components only).</li>
<li>fmpy: <code>fmpy.ssp.simulate_ssp("{n}.ssp", stop_time={s.stop:g}, step_size={h:g},
parameter_set=...)</code> (Real, Integer, Boolean connectors of FMI 2.0 components).</li>
</ul>
<h2>Components</h2>
<table><tr><th>name</th><th>FMU</th><th>FMI</th><th>timing</th></tr>{comps}</table>
<h2>Connectors that are not Real</h2>
<table><tr><th>connector</th><th>type</th></tr>{typed}</table>
<h2>Stepping scheme and delays</h2>
<p>Exported for the <b>{esc(layout.scheme)}</b> scheme, stepping order
{esc(', '.join(layout.order))}, step {h:g} s.</p>
<table><tr><th>delay line</th><th>delay wanted [steps]</th><th>added by the scheme</th>
<th>delay line set to [steps]</th></tr>{delays}</table>
</body></html>
"""


def _documentation(scenario: Scenario, p: Mapping[str, Any], layout: SspLayout,
                   flavour: str | None = None) -> str:
    """``documentation/index.html``: the system, how to run it in each engine, the scheme and
    the compensation of every delay line, the parameter values."""
    esc = html.escape
    s, h = layout.system, layout.system.step
    delays = "".join(
        f"<tr><td>{esc(d.name)}</td><td>{d.wanted}</td><td>{d.added[0]}"
        f" + {d.added[1]}</td><td>{d.steps} ({d.steps * h:g} s)</td></tr>"
        for d in layout.delays)
    params = "".join(f"<tr><td>{esc(k)}</td><td>{esc(str(v))}</td></tr>" for k, v in p.items())
    name = esc(scenario.name)
    robot = (f"The robot {esc(str(p['robot']))} (plant.fmu, its model in the FMUs' resources; "
             f"C#2 drives its joints {esc(', '.join(map(str, p['c2_joints'])))}, counted "
             f"from 1)" if p.get("robot") else
             "A robot arm (plant.fmu)")
    hosts = ("Every FMU is of the compiled flavour: its equations in C, no Python needed in "
             "the host." if flavour == "compiled" else
             "Every FMU is of the Python flavour: a host that runs Python uses its interpreter "
             "(3.11 or newer), any other loads a libpython 3.11; the model code travels inside "
             "each FMU.")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{name} (wavecosim SSP)</title>
<style>body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; }}
td, th {{ border: 1px solid #ccc; padding: 0.2em 0.5em; }} table {{ border-collapse: collapse; }}</style>
</head><body>
<h1>{name}: {esc(scenario.title)}</h1>
<p>{robot} driven by two control computers, C#1 and C#2, that exchange data over
a link with a one-way delay T_d = {p['T_d']:g} s (Ott, Artigas, Preusche, wave variables). The
delayed connections of the system go through instances of delay.fmu.</p>
<h2>How to run it</h2>
<ul>
<li>wavecosim: <code>wavecosim run {name}.ssp --out out</code></li>
<li>libcosim (Python): <code>CosimExecution.from_ssp_file("{name}.ssp")</code>, then
<code>simulate_until({s.stop:g})</code>; the cosim CLI: <code>cosim run {name}.ssp</code>.
The step {h:g} s is in the OSP FixedStepAlgorithm annotation. libcosim applies the package's
parameter bindings.</li>
<li>fmpy: <code>fmpy.ssp.simulate_ssp("{name}.ssp", stop_time={s.stop:g},
step_size={h:g}, parameter_set=...)</code>; fmpy.ssp does not apply the package's parameter
bindings by itself: pass them as a parameter set (names "component.parameter").</li>
<li>Engines that apply one named parameter set to the whole system: every component's
parameter set is named "{name}".</li>
</ul>
<p>{hosts}</p>
<h2>Stepping scheme and delays</h2>
<p>Exported for the <b>{esc(layout.scheme)}</b> scheme, stepping order
{esc(', '.join(layout.order))}. Under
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

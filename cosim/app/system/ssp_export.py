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
sequential engines (this master) and then reproduces the direct run exactly.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any, Mapping

from ....fmus.build import ensure_fmus
from ....fmus.blocks import fmu_parameter_values
from ...latency import canonical_algorithm
from ...ssp_write import DelayLine, SspLayout, SspSystem, write_ssp
from .network import network_requested
from .scenarios import Scenario, build, find_scenario

__all__ = ["export_ssp"]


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
    paths = ensure_fmus(fmu_dir, n_links=len(p["l"]), c2_joints=p["c2_joints"])
    kinds = {name: type(c.block).kind for name, c in system.components.items()}
    spec = SspSystem.from_system(
        system, name=scenario.name, description=scenario.title, scheme=scheme,
        fmus={name: paths[kind] for name, kind in kinds.items()},
        # each block's own values: the plant's environment is off when it is a component
        parameters={name: fmu_parameter_values(kind, system.components[name].block.p)
                    for name, kind in kinds.items()},
        delay_line=DelayLine(paths["delay"], "u[1]", "y[1]", _delay_parameters))
    return write_ssp(spec, out, documentation=lambda layout: _documentation(scenario, p, layout))


def _documentation(scenario: Scenario, p: Mapping[str, Any], layout: SspLayout) -> str:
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
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{name} (wavecosim SSP)</title>
<style>body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; }}
td, th {{ border: 1px solid #ccc; padding: 0.2em 0.5em; }} table {{ border-collapse: collapse; }}</style>
</head><body>
<h1>{name}: {esc(scenario.title)}</h1>
<p>A robot arm (plant.fmu) driven by two control computers, C#1 and C#2, that exchange data over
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
<p>Every FMU needs a host that provides Python 3.11 or newer (pythonfmu); the model code travels
inside each FMU.</p>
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

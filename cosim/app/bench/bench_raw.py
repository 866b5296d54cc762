"""The floor of the benchmark (`cosim.app.bench.bench`): the FMI calls this master makes, and nothing
else, from a bare Python loop over the FMUs' own functions (ctypes, no fmpy wrapper)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

__all__ = ["raw_loop"]


def _raw_unit(kind: str, fmu_dir: str, p: dict) -> dict:
    """One FMU of the floor, instantiated and initialized, with its preallocated buffers."""
    from ctypes import c_double, c_uint

    import fmpy
    from fmpy.fmi2 import FMU2Slave

    from ....fmus.blocks import fmu_parameter_values
    path = str(Path(fmu_dir) / f"{kind}.fmu")
    md = fmpy.read_model_description(path)
    d = fmpy.extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=kind)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    var = {v.name: v for v in md.modelVariables}
    for name, value in fmu_parameter_values(kind, p).items():
        v = var[name]
        getattr(fmu, f"set{v.type}")([v.valueReference], [value])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    ins = [v.name for v in md.modelVariables if v.causality == "input"]
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    unit = dict(fmu=fmu, dir=d, ins=ins, outs=outs,
                in_vr=(c_uint * len(ins))(*(var[x].valueReference for x in ins)),
                out_vr=(c_uint * len(outs))(*(var[x].valueReference for x in outs)),
                inbuf=(c_double * len(ins))(), outbuf=(c_double * len(outs))())
    fmu.fmi2GetReal(fmu.component, unit["out_vr"], len(outs), unit["outbuf"])
    return unit


def _raw_plan(units: dict) -> list[tuple]:
    """Per FMU: the input copies from the producers' output buffers and the binary's own
    functions, as the master calls them (no fmpy wrapper)."""
    wiring = {"c1": {"v_v[1]": ("c2", "v_2[1]")}, "c2": {"u_2[1]": ("c1", "u_v[1]")}}
    plan = []
    for kind, u in units.items():
        copies = []
        for i, name in enumerate(u["ins"]):
            src = wiring.get(kind, {}).get(name)
            if src is None and kind != "plant":
                src = ("plant", name)
            elif src is None:
                owner = next((k for k in ("c2", "c1") if name in units[k]["outs"]), None)
                if owner is None:
                    continue      # driven by no one (the external wrench): 0, its start value
                src = (owner, name)
            copies.append((i, units[src[0]]["outbuf"], units[src[0]]["outs"].index(src[1])))
        f = u["fmu"]
        plan.append((copies, u["inbuf"], f.dll.fmi2SetReal, f.dll.fmi2DoStep, f.dll.fmi2GetReal,
                     f.component,
                     u["in_vr"], len(u["ins"]), u["out_vr"], len(u["outs"]), u["outbuf"]))
    return plan


def raw_loop(stop: float, fmu_dir: str):
    """The FMI calls this master makes, and nothing else: per step and FMU one fmi2SetReal of
    all inputs (copied from the producers' output buffers), one fmi2DoStep, one fmi2GetReal
    of all outputs; preallocated ctypes buffers; no recording, no delay lines (the wave
    signals pass straight through, so its physics is not the scenario's: it is a floor)."""
    import shutil

    from ....fmus.blocks import resolve
    p = resolve({})
    h = 1e-4
    n = int(round(stop / h))
    t0 = time.perf_counter()
    units = {kind: _raw_unit(kind, fmu_dir, p) for kind in ("c1", "c2", "plant")}
    plan = _raw_plan(units)
    qi = units["c1"]["outs"].index("qv[1]")
    xi = units["plant"]["outs"].index("x")
    qv, x = np.empty(n), np.empty(n)
    x0 = units["plant"]["outbuf"][xi]
    c1buf, pbuf = units["c1"]["outbuf"], units["plant"]["outbuf"]
    for k in range(n):
        t = k * h
        for copies, inbuf, setr, step, getr, comp, in_vr, nin, out_vr, nout, outbuf in plan:
            for i, src, j in copies:
                inbuf[i] = src[j]
            if setr(comp, in_vr, nin, inbuf) > 1 or step(comp, t, h, 1) > 1 \
                    or getr(comp, out_vr, nout, outbuf) > 1:
                raise RuntimeError(f"an FMI call failed at t = {t}")
        qv[k] = c1buf[qi]      # two numbers per step, for the sanity check only
        x[k] = pbuf[xi] - x0
    for u in units.values():
        u["fmu"].terminate()
        u["fmu"].freeInstance()
    wall = time.perf_counter() - t0
    for u in units.values():
        shutil.rmtree(u["dir"], ignore_errors=True)
    return wall, qv, x

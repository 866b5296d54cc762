"""The benchmark's spatial section: the 10-joint mobile manipulator's Section VI co-simulation
(:data:`SCENARIO`, :data:`STOP` simulated) through its compiled FMUs and through its Python
FMUs, and, timed alone in the same run, the rigid-body library calls its steps need
(``mujoco_floor.c`` beside this file: per step the plant's four forward dynamics of RK4 and
C#1's gravity and Jacobian, MuJoCo's own calls on the same model file, for the same number of
steps).

Each (engine, repetition) runs in a fresh subprocess (`bench._worker`), interleaved with the
others; the two flavours' results must be identical (q_v and the tip's x) before any time is
printed. Engines: ``spatial-compiled``, ``spatial-mujoco`` (the floor), ``spatial-python``.
"""

from __future__ import annotations

import ctypes
import json
import math
import statistics
from pathlib import Path

import numpy as np

from .... import ccompile

__all__ = ["SCENARIO", "STOP", "ENGINES", "engines_of", "prepare", "floor", "section",
           "targets"]

SCENARIO = "mobile-manipulator-wave-no-virtual-inertia"
#: simulated seconds of each spatial run (20,000 steps of 0.1 ms)
STOP = 2.0
ENGINES = ("spatial-compiled", "spatial-mujoco", "spatial-python")
SOURCE = Path(__file__).with_name("mujoco_floor.c")
#: the FMUs the scenario loads
KINDS = ("c1", "c2", "plant")


def engines_of(flavour: str | None) -> tuple[str, ...]:
    """The spatial engines of a bench on ``flavour``'s FMUs (None: both)."""
    if flavour is None:
        return ENGINES
    return ENGINES[:2] if flavour == "compiled" else ENGINES[2:]


def prepare(folder: Path, engines, say) -> dict[str, str]:
    """Build what the engines need under ``folder`` (before any clock): each flavour's FMUs of
    the scenario; for the floor the model file (the plant's: `SpatialRobot.save_model` with
    the scenario's armature), its parameters, and mujoco_floor.c compiled. The folder of each
    engine's inputs, by engine."""
    if not engines:
        return {}
    from ....fmus.build import build_fmus
    from ....fmus.cbuild import mujoco_library
    from ....plant.robot import robot_model
    from ..system.scenarios import find_scenario, resolve_parameters

    p = resolve_parameters(find_scenario(SCENARIO), {"stop": STOP})
    out = {}
    for engine in engines:
        target = folder / engine
        target.mkdir(parents=True, exist_ok=True)
        if engine == "spatial-mujoco":
            robot = robot_model(p)
            robot.save_model(target / "robot.mjb")
            (target / "floor.json").write_text(json.dumps({
                "tip": robot.tip, "g0": robot.g0, "armature": list(robot.armature),
                "q0": [float(x) for x in p["q0"]], "dt": p["dt"]}))
            include, lib = mujoco_library()
            cc = ccompile.compiler("the benchmark's MuJoCo floor is built from mujoco_floor.c")
            ccompile.run([cc, *ccompile.CFLAGS, *ccompile.LIBRARY_FLAGS, f"-I{include}", "-o",
                          str(target / "libmujoco_floor.so"), str(SOURCE), f"-L{lib.parent}",
                          f"-l:{lib.name}", f"-Wl,-rpath,{lib.parent}"], SOURCE.name)
        else:
            flavour = engine.removeprefix("spatial-")
            say(f"building the {SCENARIO} FMUs ({flavour})")
            build_fmus(target, flavour=flavour, robot=p["robot"], tip=p.get("tip", "tip"),
                       c2_joints=tuple(p["c2_joints"]), kinds=KINDS)
        out[engine] = str(target)
    return out


def floor(stop: float, folder: str) -> tuple[float, np.ndarray]:
    """Run the floor (in a worker): ``(seconds of its steps, the final joint positions)``."""
    folder = Path(folder)
    spec = json.loads((folder / "floor.json").read_text())
    lib = ctypes.CDLL(str(folder / "libmujoco_floor.so"))
    fn = lib.wc_mujoco_floor
    D = ctypes.c_double
    fn.restype = D
    fn.argtypes = [ctypes.c_char_p, ctypes.c_char_p, D, ctypes.POINTER(D), ctypes.c_int,
                   ctypes.POINTER(D), ctypes.c_long, D, ctypes.POINTER(D)]
    arm, q0 = spec["armature"], spec["q0"]
    last = (D * len(q0))()
    steps = int(round(stop / spec["dt"]))
    seconds = fn(str(folder / "robot.mjb").encode(), spec["tip"].encode(), spec["g0"],
                 (D * len(arm))(*arm), len(arm), (D * len(q0))(*q0), steps, spec["dt"], last)
    if seconds < 0 or not np.all(np.isfinite(np.asarray(last))):
        raise RuntimeError(f"the MuJoCo floor failed ({seconds})")
    return seconds, np.asarray(last)


def section(runs: dict, steps_s: dict, stop: float) -> dict:
    """The spatial rows of the report from each engine's ``(wall, rss)`` runs and step-loop
    times: medians, real-time factors and the ratio of the compiled step loop to the floor."""
    rows = {}
    for engine, values in runs.items():
        walls = [w for w, _ in values]
        med = statistics.median(walls)
        row = {"median_s": med, "min_s": min(walls), "max_s": max(walls),
               "real_time_factor": stop / med, "peak_rss_mb": max(r for _, r in values)}
        loops = [x for x in steps_s.get(engine, []) if not math.isnan(x)]
        if loops:
            row["steps_median_s"] = statistics.median(loops)
            row["steps_real_time_factor"] = stop / row["steps_median_s"]
        rows[engine] = row
    out = {"scenario": SCENARIO, "simulated_s": stop, "steps": int(round(stop / 1e-4)),
           "engines": rows}
    if "spatial-compiled" in rows and "spatial-mujoco" in rows:
        out["compiled_steps_to_floor"] = (rows["spatial-compiled"]["steps_median_s"]
                                          / rows["spatial-mujoco"]["median_s"])
    return out


def targets(spatial: dict | None, add) -> None:
    """The spatial targets (``add(name, value, limit, better)``, bench._targets')."""
    if not spatial:
        return
    rows = spatial["engines"]
    if "spatial-compiled" in rows:
        add("the mobile manipulator's Section VI with compiled FMUs at least 3x faster than real "
            "time (whole runs)", lambda: rows["spatial-compiled"]["real_time_factor"], 3.0,
            "higher")
    if "compiled_steps_to_floor" in spatial:
        add("its compiled step loop no more than 2x the MuJoCo calls its steps need, timed "
            "alone (4 forward dynamics, C#1's gravity and Jacobian)",
            lambda: spatial["compiled_steps_to_floor"], 2.0, "lower")
    if "spatial-python" in rows:
        add("the same with the Python FMUs at least 0.3x real time (whole runs)",
            lambda: rows["spatial-python"]["real_time_factor"], 0.3, "higher")

"""Metrics of a run in contact (SPEC 8), computed from its recorded signals: the steady contact
force and penetration beside the static equilibrium, the peak force and the port energy.

Pure post-processing on arrays (numpy); this module is not needed inside the FMUs.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

__all__ = ["contact_metrics"]


def _relative(x: float | None, ref: float | None) -> float | None:
    if x is None or ref is None or ref == 0.0:
        return None
    return (x - ref) / abs(ref)


def contact_metrics(t: np.ndarray, wrench: Sequence[np.ndarray], penetration: np.ndarray,
                    E_env: np.ndarray, *, V_end: float, window: float, complete: bool,
                    expected: Mapping[str, float] | None = None) -> dict:
    """The contact metrics of one run.

    Parameters
    ----------
    t : array
        Sample times, s.
    wrench : three arrays
        ``F_ext.x`` [N], ``F_ext.y`` [N], ``F_ext.phi`` [Nm] on the tip.
    penetration : array
        Penetration of the tip into the wall, m (negative: out of contact).
    E_env : array
        Port energy, J (work of the environment on the robot).
    V_end : float
        Energy stored in the environment at the end, J.
    window : float
        The final window the steady values are averaged over, s.
    complete : bool
        Whether the run completed (steady values only then).
    expected : mapping, optional
        ``force`` [N] and ``penetration`` [m] of the static equilibrium.

    Returns
    -------
    dict
        ``steady_force`` (mean |(F_x, F_y)| over the window), ``steady_penetration``,
        their ``expected_*`` values and relative errors ``force_error``,
        ``penetration_error``; ``peak_force``; ``E_env_final``, ``E_env_max``, ``V_env_final``
        and ``E_generated = E_env_final + V_env_final`` (zero for an exact lossless coupling,
        negative with dissipation, positive when the coupling made energy).
    """
    t = np.asarray(t, dtype=float)
    force = np.hypot(np.asarray(wrench[0], dtype=float), np.asarray(wrench[1], dtype=float))
    out: dict = {"steady_force": None, "steady_penetration": None, "steady_moment": None}
    if complete and len(t):
        last = t >= t[-1] - window
        out["steady_force"] = float(np.mean(force[last]))
        out["steady_moment"] = float(np.mean(np.asarray(wrench[2])[last]))
        out["steady_penetration"] = float(np.mean(np.asarray(penetration)[last]))
    expected = expected or {}
    out["expected_force"] = expected.get("force")
    out["expected_penetration"] = expected.get("penetration")
    out["force_error"] = _relative(out["steady_force"], out["expected_force"])
    out["penetration_error"] = _relative(out["steady_penetration"], out["expected_penetration"])
    finite = np.isfinite(force)
    out["peak_force"] = float(np.max(force[finite])) if finite.any() else None
    E = np.asarray(E_env, dtype=float)
    out["E_env_final"] = float(E[-1]) if len(E) else None
    out["E_env_max"] = float(np.max(E)) if len(E) else None
    out["V_env_final"] = float(V_end) if math.isfinite(V_end) else None
    out["E_generated"] = (out["E_env_final"] + out["V_env_final"]
                          if out["E_env_final"] is not None and out["V_env_final"] is not None
                          else None)
    return out

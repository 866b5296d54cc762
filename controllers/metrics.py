"""Performance metrics of one run, computed from its recorded signals.

One function, :func:`run_metrics`, used by the command line, the report and the tests alike.
Pure post-processing on arrays (numpy); this module is not needed inside the FMUs.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

__all__ = ["run_metrics", "settling_time", "SETTLING_BAND"]

#: Settling band, as a fraction of the step size (2 %).
SETTLING_BAND = 0.02


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> float:
    """First time after which ``|e| <= band`` holds to the end; ``inf`` if it never settles.

    Returns ``t[0]`` when ``e`` is within the band throughout.
    """
    outside = np.nonzero(np.abs(e) > band)[0]
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else math.inf


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def run_metrics(signals: Mapping[str, np.ndarray], *, r_step: Sequence[float], stable: bool,
                t_end: float, sag_expected: float | None = None) -> dict:
    """Metrics of a step response.

    Parameters
    ----------
    signals : mapping of column name to array
        At least ``time``, ``e_true.x``, ``e_true.y``, ``e_true.phi``; for wave-variable runs
        also ``E_channel`` and ``qv[i]``/``q[i]`` of a C#2 joint (``qv_minus_q2`` may be given
        directly as an array).
    r_step : sequence of 3 floats
        The target step (its x part sets the settling band and the overshoot direction).
    stable, t_end : bool, float
        Whether the run completed, and the simulated time it reached.
    sag_expected : float, optional
        ``K_c^-1 g_2`` at the final configuration, to compare with the final ``q_v - q2``.

    Returns
    -------
    dict
        ``stable``, ``diverged_at`` (s or None), ``settling_time_x`` (s, 2 % band; None if it
        did not settle or the run diverged), ``overshoot_x`` (m, past the target, >= 0), ``peak_abs_y`` (m),
        ``peak_abs_phi`` (rad), ``steady_state`` (final e_true x, y, phi), and for wave runs
        ``min_channel_energy`` (J), ``final_qv_minus_q2`` (rad), ``expected_qv_minus_q2``
        (rad) and their ratio.
    """
    t = np.asarray(signals["time"])
    ex, ey, ep = (np.asarray(signals[f"e_true.{a}"]) for a in ("x", "y", "phi"))
    step = float(r_step[0])
    band = SETTLING_BAND * abs(step) if step else SETTLING_BAND
    direction = 1.0 if step >= 0 else -1.0
    out = {
        "stable": bool(stable),
        "diverged_at": None if stable else float(t_end),
        "settling_time_x": _finite_or_none(settling_time(t, ex, band)) if stable and len(t)
        else None,
        "overshoot_x": float(max(0.0, -(direction * ex).min())) if len(t) else math.nan,
        "peak_abs_y": float(np.abs(ey).max()) if len(t) else math.nan,
        "peak_abs_phi": float(np.abs(ep).max()) if len(t) else math.nan,
        "steady_state": {"x": float(ex[-1]), "y": float(ey[-1]), "phi": float(ep[-1])}
        if len(t) else None,
    }
    if "E_channel" in signals:
        out["min_channel_energy"] = float(np.min(signals["E_channel"]))
        diff = signals.get("qv_minus_q2")
        if diff is not None and len(diff):
            final = float(np.asarray(diff)[-1])
            out["final_qv_minus_q2"] = final
            if sag_expected is not None:
                out["expected_qv_minus_q2"] = float(sag_expected)
                out["qv_minus_q2_ratio"] = final / sag_expected if sag_expected else math.nan
    return out

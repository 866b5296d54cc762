"""run_metrics on signals with known answers."""

import math

import numpy as np
import pytest

from wavecosim.controllers.metrics import run_metrics, settling_time


def signals(t, ex, ey=None, ephi=None, **more):
    z = np.zeros_like(t)
    return {"time": t, "e_true.x": ex, "e_true.y": z if ey is None else ey,
            "e_true.phi": z if ephi is None else ephi, **more}


def test_exponential_settles_at_the_analytic_time():
    """e_x = 0.1 exp(-t/tau): within 2 % of the 0.1 m step from t = tau ln 50 on (to one
    sample of 1e-4 s); no overshoot; peaks of y and phi as given."""
    tau = 0.05
    t = np.arange(0, 1, 1e-4)
    m = run_metrics(signals(t, 0.1 * np.exp(-t / tau), 0.003 * np.sin(20 * t),
                            -0.02 * np.exp(-t)), r_step=(0.1, 0, 0), stable=True, t_end=1.0)
    assert abs(m["settling_time_x"] - tau * math.log(50)) <= 1e-4
    assert m["overshoot_x"] == 0.0
    assert m["peak_abs_y"] == pytest.approx(0.003, rel=1e-6)
    assert m["peak_abs_phi"] == pytest.approx(0.02, rel=1e-12)
    assert m["steady_state"]["x"] == pytest.approx(0.1 * math.exp(-(1 - 1e-4) / tau), rel=1e-9)
    assert m["stable"] and m["diverged_at"] is None


def test_overshoot_is_measured_past_the_target():
    """e_x dips to -0.007 m: overshoot 0.007 m; a negative step mirrors the sign."""
    t = np.linspace(0, 1, 1001)
    ex = 0.1 * np.cos(2 * np.pi * t) * np.exp(-3 * t)
    m = run_metrics(signals(t, ex), r_step=(0.1, 0, 0), stable=True, t_end=1)
    assert m["overshoot_x"] == pytest.approx(-ex.min(), rel=1e-12)
    m2 = run_metrics(signals(t, -ex), r_step=(-0.1, 0, 0), stable=True, t_end=1)
    assert m2["overshoot_x"] == pytest.approx(m["overshoot_x"], rel=1e-12)


def test_unsettled_or_diverged_runs_have_no_settling_time():
    t = np.linspace(0, 1, 101)
    m = run_metrics(signals(t, 0.1 * np.ones_like(t)), r_step=(0.1, 0, 0), stable=True, t_end=1)
    assert m["settling_time_x"] is None and settling_time(t, 0.1 * np.ones_like(t), 0.002) == math.inf
    m = run_metrics(signals(t, 0.001 * t), r_step=(0.1, 0, 0), stable=False, t_end=0.42)
    assert m["settling_time_x"] is None and m["diverged_at"] == 0.42 and not m["stable"]


def test_wave_metrics_compare_the_sag():
    t = np.linspace(0, 1, 11)
    m = run_metrics(signals(t, 0 * t, E_channel=np.linspace(2, 1, 11), qv_minus_q2=0.004 + 0 * t),
                    r_step=(0.1, 0, 0), stable=True, t_end=1, sag_expected=0.005)
    assert m["min_channel_energy"] == 1.0
    assert m["final_qv_minus_q2"] == 0.004 and m["qv_minus_q2_ratio"] == pytest.approx(0.8)

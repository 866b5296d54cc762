"""run_metrics and run_verdict on signals with known answers."""

import math

import numpy as np
import pytest

from wavecosim.controllers.metrics import (dominant_mode, envelope_rate, oscillation_period,
                                           rest_spread, run_metrics, run_verdict, settling_time)

CONVERGED = {"verdict": "converged", "stable": True, "evidence": None}
TOL = {"x": 1e-4, "y": 1e-4, "phi": 1e-4}
H = 1e-4          # s, the scenarios' sample period


def signals(t, ex, ey=None, ephi=None, **more):
    z = np.zeros_like(t)
    return {"time": t, "e_true.x": ex, "e_true.y": z if ey is None else ey,
            "e_true.phi": z if ephi is None else ephi, **more}


def verdict(t, ex, ey=None, ephi=None, speeds=None, status="complete", **kw):
    """run_verdict with the scenarios' default tolerances (window 0.2 s, 1e-4 m and rad,
    0.01 rad/s, sustained below 0.5 1/s, fit over 8 periods)."""
    z = np.zeros_like(t)
    settings = dict(window=0.2, error_tol=TOL, speed_tol=0.01, sustained_rate=0.5, fit_periods=8)
    settings.update(kw)
    errors = {"x": ex, "y": z if ey is None else ey, "phi": z if ephi is None else ephi}
    return run_verdict(t, errors, [z] if speeds is None else speeds, status=status, **settings)


# -- step-response metrics --------------------------------------------------------------------

def test_exponential_settles_at_the_analytic_time():
    """e_x = 0.1 exp(-t/tau): within 2 % of the 0.1 m step from t = tau ln 50 on (to one
    sample of 1e-4 s); no overshoot; peaks of y and phi as given."""
    tau = 0.05
    t = np.arange(0, 1, 1e-4)
    m = run_metrics(signals(t, 0.1 * np.exp(-t / tau), 0.003 * np.sin(20 * t),
                            -0.02 * np.exp(-t)), r_step=(0.1, 0, 0), verdict=CONVERGED, t_end=1.0)
    assert abs(m["settling_time_x"] - tau * math.log(50)) <= 1e-4
    assert m["overshoot_x"] == 0.0
    assert m["peak_abs_y"] == pytest.approx(0.003, rel=1e-6)
    assert m["peak_abs_phi"] == pytest.approx(0.02, rel=1e-12)
    assert m["steady_state"]["x"] == pytest.approx(0.1 * math.exp(-(1 - 1e-4) / tau), rel=1e-9)
    assert m["stable"] and m["verdict"] == "converged" and m["diverged_at"] is None


def test_overshoot_is_measured_past_the_target():
    """e_x dips to -0.007 m: overshoot 0.007 m; a negative step mirrors the sign."""
    t = np.linspace(0, 1, 1001)
    ex = 0.1 * np.cos(2 * np.pi * t) * np.exp(-3 * t)
    m = run_metrics(signals(t, ex), r_step=(0.1, 0, 0), verdict=CONVERGED, t_end=1)
    assert m["overshoot_x"] == pytest.approx(-ex.min(), rel=1e-12)
    m2 = run_metrics(signals(t, -ex), r_step=(-0.1, 0, 0), verdict=CONVERGED, t_end=1)
    assert m2["overshoot_x"] == pytest.approx(m["overshoot_x"], rel=1e-12)


def test_unsettled_or_diverged_runs_have_no_settling_time():
    t = np.linspace(0, 1, 101)
    m = run_metrics(signals(t, 0.1 * np.ones_like(t)), r_step=(0.1, 0, 0), verdict=CONVERGED,
                    t_end=1)
    assert m["settling_time_x"] is None and settling_time(t, 0.1 * np.ones_like(t), 0.002) == math.inf
    diverged = {"verdict": "diverged", "stable": False, "evidence": None}
    m = run_metrics(signals(t, 0.001 * t), r_step=(0.1, 0, 0), verdict=diverged, t_end=0.42)
    assert m["settling_time_x"] is None and m["diverged_at"] == 0.42 and not m["stable"]


def test_metrics_only_for_converged_runs():
    """A run that did not converge (or diverged) has no settling time, overshoot, peaks or
    final errors, nor a final q_v - q2; its minimum channel energy stays (any run)."""
    t = np.linspace(0, 1, 11)
    sig = signals(t, 0 * t, E_channel=np.linspace(2, 1, 11), qv_minus_q2=0.004 + 0 * t)
    for v in ("not-converged", "diverged", "failed", "interrupted"):
        m = run_metrics(sig, r_step=(0.1, 0, 0), verdict={"verdict": v, "stable": False,
                                                          "evidence": None},
                        t_end=1, sag_expected=0.005)
        assert m["verdict"] == v and m["stable"] is False
        assert all(m[k] is None for k in ("settling_time_x", "overshoot_x", "peak_abs_y",
                                          "peak_abs_phi", "steady_state"))
        assert "final_qv_minus_q2" not in m and m["min_channel_energy"] == 1.0
        assert (m["diverged_at"] == 1.0) == (v == "diverged")


def test_wave_metrics_compare_the_sag():
    t = np.linspace(0, 1, 11)
    m = run_metrics(signals(t, 0 * t, E_channel=np.linspace(2, 1, 11), qv_minus_q2=0.004 + 0 * t),
                    r_step=(0.1, 0, 0), verdict=CONVERGED, t_end=1, sag_expected=0.005)
    assert m["min_channel_energy"] == 1.0
    assert m["final_qv_minus_q2"] == 0.004 and m["qv_minus_q2_ratio"] == pytest.approx(0.8)


# -- the verdict: building blocks -------------------------------------------------------------

def test_building_blocks_on_known_signals():
    """rest_spread of a constant is 0, of a sine its amplitude; the autocorrelation period of
    a sine with a strong second harmonic is the fundamental (to 0.1 %); envelope_rate of
    a decaying sine is its rate (to 1 %), with a standard error below 1e-3 of it;
    dominant_mode of a decaying sine seen over a fifth of its period gives rate and
    frequency to 1 %; a constant has no period, no mode."""
    t = np.arange(0, 0.4, H)
    assert rest_spread(0.004 + 0 * t) == 0.0
    assert rest_spread(0.3 * np.sin(2 * np.pi * t / 0.05)) == pytest.approx(0.3, rel=1e-6)
    wave = np.sin(2 * np.pi * t / 0.053) + 0.8 * np.sin(4 * np.pi * t / 0.053 + 1)
    assert oscillation_period(t, wave) == pytest.approx(0.053, rel=1e-3)
    assert oscillation_period(t, 0.004 + 0 * t) is None
    rate, err = envelope_rate(t, 0.2 + 0.05 * np.exp(-3 * t) * np.sin(2 * np.pi * t / 0.04), 0.04)
    assert rate == pytest.approx(-3, rel=0.01) and err < 3e-3
    t = np.arange(0, 0.2, H)
    sigma, f = dominant_mode(t, 0.004 + np.exp(-6 * t) * np.cos(2 * np.pi * 1.5 * t + 0.3))
    assert sigma == pytest.approx(-6, rel=0.01) and f == pytest.approx(1.5, rel=0.01)
    assert dominant_mode(t, 0.004 + 0 * t) is None


# -- the verdict on synthetic runs ------------------------------------------------------------

def test_constant_with_noise_below_tolerance_is_converged():
    """A 4 mm sag in y with noise of +-5e-5 m (below the 1e-4 m tolerance) and joint speeds
    of +-1e-3 rad/s: converged; the evidence gives the window and the spreads (<= 5e-5 m)."""
    rng = np.random.default_rng(1)
    t = np.arange(0, 1.5, H)
    noise = lambda s: s * rng.uniform(-1, 1, len(t))     # noqa: E731
    v = verdict(t, -4e-4 + noise(5e-5), 0.004 + noise(5e-5), 0.0046 + noise(5e-5),
                speeds=[noise(1e-3) for _ in range(3)])
    assert v["verdict"] == "converged" and v["stable"] is True
    ev = v["evidence"]
    assert ev["window"][0] == pytest.approx(1.3, abs=2 * H) and ev["full_window"]
    assert max(ev["error_spread"].values()) <= 1e-4 and ev["max_speed"] <= 1e-3
    # the same signals with the noise above the tolerance, or a joint too fast: not converged
    assert verdict(t, 0.004 + noise(3e-4))["verdict"] == "not-converged"
    assert verdict(t, 0 * t, speeds=[0.02 + 0 * t])["verdict"] == "not-converged"


def test_decaying_sine_is_not_converged_decaying_at_its_rate():
    """e_y = 0.004 + 0.05 exp(-3 t) sin(2 pi t / 0.05) over 2 s (still 2e-4 m at the end):
    not converged, decaying, rate -3 1/s to 2 %, period 50 ms to 0.5 %, no amplitude."""
    t = np.arange(0, 2, H)
    v = verdict(t, 0 * t, 0.004 + 0.05 * np.exp(-3 * t) * np.sin(2 * np.pi * t / 0.05))
    ev = v["evidence"]
    assert v["verdict"] == "not-converged" and not v["stable"]
    assert ev["axis"] == "y" and ev["trend"] == "decaying"
    assert ev["envelope_rate"] == pytest.approx(-3, rel=0.02)
    assert ev["period"] == pytest.approx(0.05, rel=0.005) and ev["amplitude"] is None
    assert ev["fit_window"][0] == pytest.approx(2 - 8 * 0.05, abs=2e-3)   # eight periods


def test_growing_sine_is_not_converged_growing_at_its_rate():
    """e_phi = 1e-3 exp(2 t) sin(2 pi t / 0.08) over 1 s: growing, +2 1/s to 2 %, period 80 ms
    to 0.5 %."""
    t = np.arange(0, 1, H)
    v = verdict(t, 0 * t, ephi=1e-3 * np.exp(2 * t) * np.sin(2 * np.pi * t / 0.08))
    ev = v["evidence"]
    assert v["verdict"] == "not-converged" and ev["axis"] == "phi" and ev["trend"] == "growing"
    assert ev["envelope_rate"] == pytest.approx(2, rel=0.02)
    assert ev["period"] == pytest.approx(0.08, rel=0.005)


def test_sustained_sine_is_a_limit_cycle_never_converged():
    """A bounded oscillation of 0.3 m in y and 0.6 rad in phi (period 53.3 ms) about a 4 mm
    sag, joints at up to 100 rad/s: not converged, sustained (|rate| < 0.01 1/s), amplitudes
    0.3 m and 0.6 rad to 0.5 %, period to 0.5 %."""
    t = np.arange(0, 3, H)
    P = 0.0533
    v = verdict(t, 0 * t, 0.004 + 0.3 * np.sin(2 * np.pi * t / P),
                0.6 * np.sin(2 * np.pi * t / P + 1), speeds=[100 * np.cos(2 * np.pi * t / P)])
    ev = v["evidence"]
    assert v["verdict"] == "not-converged" and v["stable"] is False
    assert ev["trend"] == "sustained" and abs(ev["envelope_rate"]) < 0.01
    assert ev["amplitude"]["y"] == pytest.approx(0.3, rel=0.005)
    assert ev["amplitude"]["phi"] == pytest.approx(0.6, rel=0.005)
    assert ev["period"] == pytest.approx(P, rel=0.005)


def test_monotone_and_slow_decays_use_the_dominant_mode():
    """No oscillation in the window: e_x = 0.1 exp(-10.8 t) cut at 0.3 s gives -10.8 1/s to
    1 % and no period; an oscillation of period 0.68 s decaying at -6.5 1/s seen over 0.2 s
    (Fig. 10 cut at 0.5 s) is decaying at -6.5 1/s, period 0.68 s, both to 2 %."""
    t = np.arange(0, 0.3, H)
    ev = verdict(t, -4e-4 + 0.1 * np.exp(-10.8 * t))["evidence"]
    assert ev["trend"] == "decaying" and ev["period"] is None
    assert ev["envelope_rate"] == pytest.approx(-10.8, rel=0.01)
    t = np.arange(0, 0.5, H)
    ev = verdict(t, 0 * t, ephi=0.05 * np.exp(-6.5 * t) * np.cos(2 * np.pi * t / 0.68))["evidence"]
    assert ev["trend"] == "decaying"
    assert ev["envelope_rate"] == pytest.approx(-6.5, rel=0.02)
    assert ev["period"] == pytest.approx(0.68, rel=0.02)


@pytest.mark.parametrize("slow, fast, expected", [(-2.9, -20.0, "decaying"),
                                                   (-0.2, -20.0, "decaying"),
                                                   (0.2, -20.0, "growing")])
def test_a_tail_that_does_not_oscillate_is_never_sustained(slow, fast, expected):
    """A tail creeping to (or from) a final value with no oscillation, over a 1 s window:
    e_phi = 0.09 + 0.02 exp(slow t) - 0.05 exp(fast t) on [0, 2] s (the Section V soak's
    draw had this shape: a slow mode at -2.9 1/s after a fast one). Not a limit cycle, whatever
    the rate: ``decaying`` (or ``growing`` when the slow mode grows), the envelope rate that of
    the slow mode to 3 % (the speed's envelope over 1/8 pieces of the window: the fast mode is
    exp(-17) below it by t = 1 s), no period, no amplitude, even where |rate| is inside the
    0.5 1/s band that makes an oscillation's flat envelope sustained."""
    t = np.arange(0, 2.0, H)
    ephi = 0.09 + 0.02 * np.exp(slow * t) - 0.05 * np.exp(fast * t)
    ev = verdict(t, 0 * t, ephi=ephi, window=1.0)["evidence"]
    assert (ev["axis"], ev["trend"], ev["period"], ev["amplitude"]) == ("phi", expected, None,
                                                                         None)
    assert ev["envelope_rate"] == pytest.approx(slow, rel=0.03)


def test_an_irregular_drift_is_drifting_not_sustained_nor_decaying():
    """An error pushed along by random kicks (a random walk: 2000 steps of +-1e-5 rad, seeded,
    over the last 0.2 s, as a link that replaces lost packets by zero drifts the arm) and no
    oscillation: its speed's envelope has no significant trend (|rate| within twice its
    standard error), so the trend is ``drifting``: neither a limit cycle nor an approach to
    rest, and never converged (it strays by far more than 1e-4 rad)."""
    t = np.arange(0, 1.0, H)
    kicks = np.random.default_rng(7).choice([-1e-5, 1e-5], size=len(t))
    v = verdict(t, 0 * t, ephi=0.01 + np.cumsum(kicks) + 0.02 * t)
    ev = v["evidence"]
    assert v["verdict"] == "not-converged" and ev["axis"] == "phi"
    assert (ev["trend"], ev["period"], ev["amplitude"]) == ("drifting", None, None)
    assert abs(ev["envelope_rate"]) <= 2 * ev["envelope_rate_error"]


def test_an_error_that_does_not_move_with_a_joint_that_does_is_sustained():
    """Errors constant over the window (exactly) while a joint still turns at 0.5 rad/s (above
    the 0.01 rad/s tolerance): not converged, and with no motion of the error to fit (no rate),
    ``sustained`` with amplitude 0 on every axis."""
    t = np.arange(0, 1.0, H)
    v = verdict(t, 0.003 + 0 * t, speeds=[0.5 + 0 * t])
    ev = v["evidence"]
    assert v["verdict"] == "not-converged"
    assert (ev["trend"], ev["envelope_rate"], ev["period"]) == ("sustained", None, None)
    assert ev["amplitude"] == {"x": 0.0, "y": 0.0, "phi": 0.0}
    from wavecosim.cosim.app.report.report import describe_verdict
    assert describe_verdict(v, 1.0) == ("not converged at t = 1 s: no motion of the error to "
                                        "fit, amplitude x 0 m, y 0 m, phi 0 rad (from x; joints "
                                        "up to 0.5 rad/s)")


def test_a_run_shorter_than_the_window_is_not_converged():
    """Even at rest, a run of 0.1 s cannot show 0.2 s of rest: not converged, full_window
    false."""
    t = np.arange(0, 0.1, H)
    v = verdict(t, 0.1 + 0 * t)
    assert v["verdict"] == "not-converged" and v["evidence"]["full_window"] is False
    assert verdict(t, 0.1 + 0 * t, window=0.05)["verdict"] == "converged"


def test_runs_that_did_not_complete():
    """Status unstable -> diverged, failed -> failed, interrupted -> interrupted, no evidence;
    an unknown status is refused."""
    t = np.arange(0, 0.1, H)
    for status, expected in (("unstable", "diverged"), ("failed", "failed"),
                             ("interrupted", "interrupted")):
        v = verdict(t, 0 * t, status=status)
        assert (v["verdict"], v["stable"], v["evidence"]) == (expected, False, None)
    with pytest.raises(ValueError, match="unknown run status 'done'"):
        verdict(t, 0 * t, status="done")

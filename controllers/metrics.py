"""Performance metrics and the verdict of one run, computed from its recorded signals.

:func:`run_verdict` says whether a run converged (by the end its task error and joint speeds are
within tolerances of rest), did not converge (with the evidence: the error envelope's fitted
rate, or the amplitude and period of a sustained oscillation), diverged, failed or was
interrupted; :func:`run_metrics` adds the step-response metrics, which are only given for a
converged run. Used by the command line, the report, the sweeps and the tests alike. Pure
post-processing on arrays (numpy); this module is not needed inside the FMUs.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

__all__ = ["run_metrics", "run_verdict", "settling_time", "rest_spread", "oscillation_period",
           "envelope_rate", "dominant_mode", "SETTLING_BAND", "VERDICTS", "TRENDS"]

#: Settling band, as a fraction of the step size (2 %).
SETTLING_BAND = 0.02

#: The verdicts of a run, in the order of how far it got.
VERDICTS = ("converged", "not-converged", "diverged", "failed", "interrupted")

#: How the error of a run that did not converge evolves: an envelope that decays or grows, an
#: oscillation whose envelope is flat (a limit cycle), or an error that moves on without
#: oscillating and with no significant trend in its speed (a drift).
TRENDS = ("decaying", "growing", "sustained", "drifting")

#: Run status (``cosim.result``) -> verdict, for runs that did not complete.
_STATUS_VERDICT = {"unstable": "diverged", "failed": "failed", "interrupted": "interrupted"}


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> float:
    """First time after which ``|e| <= band`` holds to the end; ``inf`` if it never settles.

    Returns ``t[0]`` when ``e`` is within the band throughout.
    """
    outside = np.nonzero(np.abs(e) > band)[0]
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else math.inf


def rest_spread(e: np.ndarray) -> float:
    """How far ``e`` strays from a constant: ``max |e - mean(e)|`` (0 for no samples).

    Parameters
    ----------
    e : array
        One signal over the window considered.

    Returns
    -------
    float
        In the unit of ``e``; 0 exactly for a constant signal.
    """
    e = np.asarray(e, dtype=float)
    if not len(e) or np.ptp(e) == 0:
        return 0.0
    return float(np.max(np.abs(e - e.mean())))


def oscillation_period(t: np.ndarray, x: np.ndarray, *, min_correlation: float = 0.5
                       ) -> float | None:
    """Period of the oscillation in ``x``: the first peak of its autocorrelation.

    The mean is removed, the autocorrelation normalised per lag (unbiased) and its first
    local maximum of at least ``min_correlation`` after its first zero crossing taken,
    refined by a parabola through the three samples around it. Harmonics do not disturb it
    (their peaks are lower). It is then refined by the spacing of the crests (the highest
    local maximum of every period), which a decaying or growing envelope does not shift.

    Parameters
    ----------
    t : array
        Sample times, uniformly spaced (s).
    x : array
        The signal, same length.
    min_correlation : float
        The normalised autocorrelation at the peak must reach this (1 for a perfectly periodic
        signal) for ``x`` to count as oscillating.

    Returns
    -------
    float or None
        The period (s), or None when ``x`` shows no oscillation with at least two periods in
        the record (no zero crossing of the autocorrelation, or a peak below
        ``min_correlation``).
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 8:
        return None
    x = x - x.mean()
    if not np.any(x):
        return None
    spec = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec), 2 * n)[:n] / (n - np.arange(n))
    ac = ac / ac[0]
    half = n // 2                       # lags up to half the record: two periods at least
    negative = np.nonzero(ac[:half] < 0)[0]
    if not len(negative):
        return None
    lags = np.arange(max(int(negative[0]), 1), half - 1)
    peaks = lags[(ac[lags] >= ac[lags - 1]) & (ac[lags] > ac[lags + 1])
                 & (ac[lags] >= min_correlation)]
    if not len(peaks):
        return None
    k = int(peaks[0])
    a, b, c = ac[k - 1], ac[k], ac[k + 1]
    curvature = a - 2 * b + c
    shift = 0.5 * (a - c) / curvature if curvature < 0 else 0.0
    t = np.asarray(t, dtype=float)
    period = float((k + shift) * (t[-1] - t[0]) / (n - 1))
    return _peak_spacing(t, x, period)


def _peak_spacing(t: np.ndarray, x: np.ndarray, period: float) -> float:
    """``period`` refined by the spacing of the signal's crests: the highest local maximum of
    each piece of one period, their times fitted against their count. An envelope that decays
    or grows shifts the autocorrelation's peak, not the crests (``exp(s t) sin(w t)`` has its
    maxima exactly one period apart). Kept as it is if the crests are not evenly spaced (within
    a quarter period)."""
    crest = np.nonzero((x[1:-1] >= x[:-2]) & (x[1:-1] > x[2:]))[0] + 1
    times = []
    for start in np.arange(float(t[0]), float(t[-1]) - period, period):
        inside = crest[(t[crest] >= start) & (t[crest] < start + period)]
        if len(inside):
            times.append(float(t[inside[np.argmax(x[inside])]]))
    if len(times) < 3 or np.any(np.abs(np.diff(times) - period) > 0.25 * period):
        return period
    return float(np.polyfit(np.arange(len(times)), times, 1)[0])


def envelope_rate(t: np.ndarray, x: np.ndarray, period: float | None = None,
                  segments: int = 8) -> tuple[float, float] | None:
    """Fitted exponential rate (1/s) of the envelope of ``x`` about its rest value.

    The rest value is unknown (a sag, a steady error), so the envelope is taken of the
    derivative ``dx/dt``, which has the same rate for every mode ``A exp(sigma t) sin(omega t)``
    and no offset: the record is cut, from its end back, into pieces of one ``period`` (or of
    ``1/segments`` of the record when ``x`` does not oscillate), the largest ``|dx/dt|`` of each
    piece taken, and a line fitted by least squares to their logarithms against their times.
    Meant for smooth (simulated) signals: noise in ``x`` is amplified by the derivative.

    Parameters
    ----------
    t : array
        Sample times (s).
    x : array
        The signal.
    period : float, optional
        The oscillation's period (s), e.g. from :func:`oscillation_period`.
    segments : int
        Number of pieces when there is no period.

    Returns
    -------
    (float, float) or None
        The rate sigma (1/s: negative when the envelope decays, positive when it grows, near
        zero when sustained) and its standard error from the scatter of the pieces about the
        line (1/s; nan with only two pieces); None when fewer than two pieces have a nonzero
        derivative.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if len(t) < 3:
        return None
    d = np.abs(np.gradient(x, t))
    span = float(t[-1] - t[0])
    piece = period if period else span / segments
    count = int(span / piece + 1e-9)
    if count < 2:
        return None
    edges = np.searchsorted(t, float(t[-1]) - piece * np.arange(count, -1, -1), side="left")
    edges[-1] = len(t)
    times, peaks = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        i = a + int(np.argmax(d[a:b]))
        if d[i] > 0 and math.isfinite(d[i]):
            times.append(t[i])
            peaks.append(math.log(d[i]))
    if len(times) < 2:
        return None
    times, peaks = np.array(times), np.array(peaks)
    slope, icept = np.polyfit(times, peaks, 1)
    if len(times) < 3:
        return float(slope), math.nan
    residual = peaks - (slope * times + icept)
    spread = float(np.sum((times - times.mean()) ** 2))
    if not spread:
        return float(slope), math.nan
    return float(slope), math.sqrt(float(np.sum(residual ** 2)) / (len(times) - 2) / spread)


def dominant_mode(t: np.ndarray, x: np.ndarray, *, samples: int = 400
                  ) -> tuple[float, float] | None:
    """Rate and frequency of the mode that dominates ``x`` at the end of the record.

    For records shorter than the oscillation (no period shows, so :func:`envelope_rate` cannot
    see a peak per period): ``x`` is taken as a constant plus two modes ``exp(lambda t)`` (a
    damped or growing oscillation, or two exponentials). Its differences (which drop the
    constant) then obey a second-order linear recurrence, fitted by least squares on at most
    ``samples`` evenly decimated samples (Prony's method); of its two roots ``z = exp(lambda
    h)`` the one with the larger amplitude at the last sample is taken.

    Parameters
    ----------
    t : array
        Sample times (s), uniformly spaced.
    x : array
        The signal.
    samples : int
        Decimate to about this many samples first.

    Returns
    -------
    (float, float) or None
        ``(Re lambda, |Im lambda| / (2 pi))``: the envelope's rate (1/s) and the frequency
        (Hz, 0 for a non-oscillating mode); None when ``x`` is constant or too short.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    every = max(1, len(t) // samples)
    t, x = t[::every], x[::every]
    if len(t) < 6:
        return None
    h = (t[-1] - t[0]) / (len(t) - 1)
    y = np.diff(x)
    if not np.any(y):
        return None
    coef = np.linalg.lstsq(np.column_stack([y[1:-1], y[:-2]]), y[2:], rcond=None)[0]
    roots = np.roots([1.0, -coef[0], -coef[1]]).astype(complex)
    roots = roots[np.abs(roots) > 0]
    if not len(roots):
        return None
    n = np.arange(len(y))
    if len(roots) == 2 and abs(roots[0] - roots[1]) > 1e-12 * abs(roots[0]):
        basis = np.column_stack([r ** n for r in roots])
        amp = np.linalg.lstsq(basis, y.astype(complex), rcond=None)[0]
        z = roots[int(np.argmax(np.abs(amp * roots ** n[-1])))]
    else:
        z = roots[0]
    lam = np.log(z) / h
    return float(lam.real), float(abs(lam.imag) / (2 * np.pi))


def run_verdict(t: np.ndarray, errors: Mapping[str, np.ndarray], speeds: Sequence[np.ndarray], *,
                status: str, window: float, error_tol: Mapping[str, float], speed_tol: float,
                sustained_rate: float, fit_periods: int = 8) -> dict:
    """The verdict of a run, with its evidence.

    A run that did not complete is ``diverged`` (status "unstable": a limit tripped),
    ``failed`` or ``interrupted``. A completed run is ``converged`` when it lasted the final
    ``window`` and, over it, every error stays within its tolerance of a constant (its mean
    there: rest need not be zero error, the wave designs keep a sag) and every joint speed
    within ``speed_tol`` of zero. Otherwise it is ``not-converged``, and the error that strays
    most (relative to its tolerance) says how:

    * if it oscillates with at least two periods in the window (:func:`oscillation_period`),
      its envelope is fitted from one peak per period over the last ``fit_periods`` periods
      (or the window, if longer) by :func:`envelope_rate`;
    * otherwise, if its dominant mode over the window (:func:`dominant_mode`) oscillates (a
      period longer than the window), that mode's rate and period;
    * otherwise (no oscillation: the error creeps towards or away from a final value) the rate
      of that approach: :func:`envelope_rate` of the error's speed over ``1/8`` pieces of the
      window, which every exponential mode shares with its own speed and no offset disturbs.

    An oscillation (the first two cases) is ``decaying`` (rate < 0) or ``growing`` (rate > 0),
    unless ``|rate|`` is at most ``sustained_rate`` or at most twice its standard error (an
    irregular envelope with no significant trend): then ``sustained`` (a limit cycle), and
    the amplitude of every error (half its range over the window) is given with the period.
    An error that does not oscillate is never sustained: ``decaying`` while its speed falls
    (rate < 0), ``growing`` while it rises, and ``drifting`` when the rate is within twice its
    standard error (it moves on at no significantly changing pace, e.g. pushed by lost
    packets); only one that does not move at all over the window (no rate to fit) is called
    ``sustained``. A bounded oscillation is never converged.

    Parameters
    ----------
    t : array
        Sample times (s), uniformly spaced.
    errors : mapping of axis name to array
        The task errors (e.g. ``{"x": e_x, "y": e_y, "phi": e_phi}``), or the tip pose
        itself: only their variation counts.
    speeds : sequence of arrays
        The joint speeds (rad/s).
    status : {"complete", "unstable", "failed", "interrupted"}
        How the run ended.
    window : float
        Length of the final window (s).
    error_tol : mapping of axis name to float
        Tolerance of each error about its constant (its unit), same keys as ``errors``.
    speed_tol : float
        Tolerance of the joint speeds (rad/s).
    sustained_rate : float
        Envelopes with ``|rate|`` at most this (1/s) are sustained.
    fit_periods : int
        Number of periods the envelope of an oscillation is fitted over (fewer if the run is
        shorter).

    Returns
    -------
    dict
        ``verdict`` (one of :data:`VERDICTS`), ``stable`` (``verdict == "converged"``) and
        ``evidence`` (None for a run that did not complete). For a completed run:
        ``window`` ([t0, t1] s, the samples judged), ``full_window`` (whether the run lasted
        the window), ``error_spread`` (axis -> ``max |e - mean|`` over the window, unit of the
        error) and ``max_speed`` (rad/s); if it did not converge also ``axis`` (the error that
        strays most), ``trend`` (one of :data:`TRENDS`), ``envelope_rate`` (1/s, None if it
        could not be fitted), ``envelope_rate_error`` (its standard error, 1/s, None when not
        estimated), ``fit_window`` ([t0, t1] s), ``period`` (s, None if no oscillation shows)
        and ``amplitude`` (axis -> half the range over the window; None unless sustained).
    """
    if status != "complete":
        verdict = _STATUS_VERDICT.get(status)
        if verdict is None:
            raise ValueError(f"unknown run status {status!r}; expected complete, "
                             f"{', '.join(_STATUS_VERDICT)}")
        return {"verdict": verdict, "stable": False, "evidence": None}
    t = np.asarray(t, dtype=float)
    if not len(t):
        raise ValueError("a completed run has at least one sample")
    errors = {a: np.asarray(e, dtype=float) for a, e in errors.items()}
    slack = 1e-9 * max(1.0, abs(float(t[-1])))          # time rounding
    start = float(t[-1]) - window
    inside = t >= start - slack
    tw = t[inside]
    spread = {a: rest_spread(e[inside]) for a, e in errors.items()}
    max_speed = max((float(np.max(np.abs(np.asarray(q, dtype=float)[inside]))) for q in speeds),
                    default=0.0)
    evidence = {"window": [float(tw[0]), float(tw[-1])],
                "full_window": bool(float(t[0]) <= start + slack),
                "error_spread": spread, "max_speed": max_speed}
    at_rest = all(spread[a] <= error_tol[a] for a in errors) and max_speed <= speed_tol
    if at_rest and evidence["full_window"]:
        return {"verdict": "converged", "stable": True, "evidence": evidence}

    axis = max(errors, key=lambda a: spread[a] / error_tol[a])
    e = errors[axis]
    period = oscillation_period(tw, e[inside])
    rate, stderr, fitted = None, math.nan, evidence["window"]
    if period is not None:
        over = t >= float(t[-1]) - max(window, fit_periods * period) - slack
        period = _peak_spacing(t[over], e[over], period)     # over more crests
        fit = envelope_rate(t[over], e[over], period)
        if fit is not None:
            (rate, stderr), fitted = fit, [float(t[over][0]), float(t[-1])]
    else:
        mode = dominant_mode(tw, e[inside])
        if mode is not None and mode[1] > 0:
            rate, period = mode[0], 1.0 / mode[1]
        else:
            # no oscillation: a two-mode fit of a creeping tail may pick a spurious slow root
            # (-0.21 1/s where the tail's speed falls at -2.9 1/s, the linearization's rate)
            fit = envelope_rate(tw, e[inside])
            if fit is not None:
                rate, stderr = fit
    if rate is None:
        trend = "sustained"
    elif abs(rate) <= 2 * stderr:
        trend = "sustained" if period is not None else "drifting"
    elif period is not None and abs(rate) <= sustained_rate:
        trend = "sustained"
    else:
        trend = "decaying" if rate < 0 else "growing"
    amplitude = ({a: 0.5 * float(np.ptp(x[inside])) for a, x in errors.items()}
                 if trend == "sustained" else None)
    evidence.update(axis=axis, trend=trend, envelope_rate=rate,
                    envelope_rate_error=None if math.isnan(stderr) else stderr,
                    fit_window=fitted, period=period, amplitude=amplitude)
    return {"verdict": "not-converged", "stable": False, "evidence": evidence}


def run_metrics(signals: Mapping[str, np.ndarray], *, r_step: Sequence[float],
                verdict: Mapping, t_end: float, sag_expected: float | None = None,
                axes: Sequence[str] = ("x", "y", "phi")) -> dict:
    """The verdict of a run and, for a converged one, the metrics of its step response.

    Parameters
    ----------
    signals : mapping of column name to array
        At least ``time``, ``e_true.x``, ``e_true.y``, ``e_true.phi``; for wave-variable runs
        also ``E_channel`` and ``qv[i]``/``q[i]`` of a C#2 joint (``qv_minus_q2`` may be given
        directly as an array).
    r_step : sequence of 3 floats
        The target step (its x part sets the settling band and the overshoot direction).
    verdict : mapping
        What :func:`run_verdict` returned for this run (at least ``verdict``).
    t_end : float
        The simulated time the run reached (s).
    sag_expected : float, optional
        ``K_c^-1 g_2`` at the final configuration, to compare with the final ``q_v - q2``.
    axes : sequence of str
        The task error's axes, x first (a spatial robot's: x, y, z, rx, ry, rz): a
        ``peak_abs_<axis>`` for each but x.

    Returns
    -------
    dict
        The keys of ``verdict`` (``verdict``, ``stable``, ``evidence``), ``diverged_at`` (s,
        for a diverged run, else None), and the step-response metrics, None unless the run
        converged: ``settling_time_x`` (s, 2 % band; None also if it never settled),
        ``overshoot_x`` (m, past the target, >= 0), ``peak_abs_y`` (m), ``peak_abs_phi``
        (rad), ``steady_state`` (final e_true x, y, phi); for wave runs
        ``min_channel_energy`` (J, any run), and for converged ones ``final_qv_minus_q2``
        (rad), ``expected_qv_minus_q2`` (rad) and their ratio.
    """
    t = np.asarray(signals["time"])
    e = {a: np.asarray(signals[f"e_true.{a}"]) for a in axes}
    ex = e[axes[0]]
    converged = verdict["verdict"] == "converged" and len(t) > 0
    out = {"stable": converged, **verdict,
           "diverged_at": float(t_end) if verdict["verdict"] == "diverged" else None,
           "settling_time_x": None, "overshoot_x": None,
           **{f"peak_abs_{a}": None for a in axes[1:]}, "steady_state": None}
    if converged:
        step = float(r_step[0])
        band = SETTLING_BAND * abs(step) if step else SETTLING_BAND
        direction = 1.0 if step >= 0 else -1.0
        settle = settling_time(t, ex, band)
        out.update(settling_time_x=settle if math.isfinite(settle) else None,
                   overshoot_x=float(max(0.0, -(direction * ex).min())),
                   **{f"peak_abs_{a}": float(np.abs(e[a]).max()) for a in axes[1:]},
                   steady_state={a: float(e[a][-1]) for a in axes})
    if "E_channel" in signals:
        energy = np.asarray(signals["E_channel"])
        out["min_channel_energy"] = float(np.min(energy)) if len(energy) else None
        diff = signals.get("qv_minus_q2")
        if converged and diff is not None and len(diff):
            final = float(np.asarray(diff)[-1])
            out["final_qv_minus_q2"] = final
            if sag_expected is not None:
                out["expected_qv_minus_q2"] = float(sag_expected)
                out["qv_minus_q2_ratio"] = final / sag_expected if sag_expected else math.nan
    return out

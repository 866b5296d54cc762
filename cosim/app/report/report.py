"""Figures laid out like the paper's, the metrics table, and a self-contained HTML report.

Plotting and wording only: every number shown comes from a run's result table or from
`controllers.metrics.run_metrics` (the verdict: `controllers.metrics.run_verdict`). matplotlib
is imported inside the functions that draw.
"""

from __future__ import annotations

import base64
import html
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from ...files import atomic_write
from ...result import Result

__all__ = ["FIGURES", "PaperFigure", "draw_run", "draw_paper_figure", "write_report",
           "metrics_rows", "write_metrics", "describe_verdict", "verdict_cell"]


@dataclass(frozen=True)
class PaperFigure:
    number: int
    scenario: str
    signal: str          # "e_true", "e_fig", "e_ctrl" (Cartesian error) or "joints" (q2, q_v)
    caption: str         # the paper's caption, shortened


FIGURES = (
    PaperFigure(7, "reference-no-delay", "e_true",
                "Cartesian error of the reference controller (3) for a system without "
                "communication delay."),
    PaperFigure(8, "reference-law-on-c1", "e_true",
                "Cartesian error of the reference controller (3) with a communication delay of "
                "T_d = 6 ms. The simulation was stopped after 0.5 s."),
    PaperFigure(9, "wave-virtual-inertia-0.1", "e_fig",
                "Cartesian error r_d - f(q1, q2bar(q1, q_v)) of the controller (20) from Section "
                "V, T_d = 6 ms, virtual inertia 0.1 Nms^2/rad."),
    PaperFigure(10, "wave-virtual-inertia-1", "e_fig",
                "Cartesian error r_d - f(q1, q2bar(q1, q_v)) of the controller (20) from Section "
                "V, T_d = 6 ms, virtual inertia 1 Nms^2/rad."),
    PaperFigure(11, "wave-virtual-inertia-0.1", "joints",
                "Real joint angle q2 (black solid) and virtual joint angle q_v (blue dashed), "
                "Section V, virtual inertia 0.1 Nms^2/rad."),
    PaperFigure(12, "wave-virtual-inertia-1", "joints",
                "Real joint angle q2 (black solid) and virtual joint angle q_v (blue dashed), "
                "Section V, virtual inertia 1 Nms^2/rad."),
    PaperFigure(13, "wave-no-virtual-inertia", "e_ctrl",
                "Cartesian error (r_d - fbar) of the controller from Section VI, T_d = 6 ms."),
    PaperFigure(14, "wave-no-virtual-inertia", "joints",
                "Real joint angle q2 (black solid) and virtual joint angle q_v (blue dashed), "
                "controller from Section VI, T_d = 6 ms."),
)

_ERROR_LABEL = {"e_true": "r_d - f(q)", "e_fig": "r_d - f(q1, q2bar(q1, q_v))",
                "e_ctrl": "r_d - f(q1, q_v)"}


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def time_axes(ax, ylabel: str) -> None:
    """Finish an axes of signals over time as every figure of a run does: labels, grid,
    legend."""
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def _error_axes(ax, result: Result, signal: str) -> None:
    t = result.column("time")
    ax.plot(t, result.column(f"{signal}.x"), "k-", lw=1.2, label="x [m]")
    ax.plot(t, result.column(f"{signal}.y"), "b--", lw=1.2, label="y [m]")
    ax.plot(t, result.column(f"{signal}.phi"), "r:", lw=1.5, label="phi [rad]")
    time_axes(ax, f"error {_ERROR_LABEL[signal]}")


def _joint_axes(ax, result: Result, joint: int) -> None:
    t = result.column("time")
    ax.plot(t, result.column(f"q[{joint}]"), "k-", lw=1.2, label=f"q2 = q[{joint}] (real)")
    ax.plot(t, result.column(f"qv[{joint}]"), "b--", lw=1.2, label=f"q_v[{joint}] (virtual, C#1)")
    time_axes(ax, "joint angle [rad]")


def _c2_joint(result: Result) -> int:
    return int(next(c for c in result.columns if c.startswith("qv["))[3:-1])


def _save(fig, path: Path) -> Path:
    """The figure as a PNG at ``path`` (atomically). A figure laid out already (by
    ``tight_layout``, which leaves a placeholder layout engine behind) is saved without that
    engine: with it, ``savefig`` draws the whole figure once more before the drawing it writes
    (the same pixels, a third of the time)."""
    from matplotlib.layout_engine import PlaceHolderLayoutEngine
    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        fig.set_layout_engine(None)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return atomic_write(path, lambda f: f.write(buf.getvalue()), binary=True)


def draw_run(result: Result, path: str | Path, title: str, signal: str | None = None) -> Path:
    """The figure of one run: its Cartesian error and, for wave-variable runs, q2 and q_v."""
    plt = _pyplot()
    wave = "E_channel" in result.columns
    signal = signal or ("e_fig" if wave else "e_true")
    fig, axes = plt.subplots(2 if wave else 1, 1, figsize=(7, 6.5 if wave else 3.6),
                             squeeze=False)
    _error_axes(axes[0][0], result, signal)
    axes[0][0].set_title(title, fontsize=10)
    if wave:
        _joint_axes(axes[1][0], result, _c2_joint(result))
    fig.tight_layout()
    try:
        return _save(fig, Path(path))
    finally:
        plt.close(fig)


def draw_paper_figure(figure: PaperFigure, result: Result, path: str | Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    if figure.signal == "joints":
        _joint_axes(ax, result, _c2_joint(result))
    else:
        _error_axes(ax, result, figure.signal)
    ax.set_title(f"Fig. {figure.number} ({figure.scenario})", fontsize=10)
    fig.tight_layout()
    try:
        return _save(fig, Path(path))
    finally:
        plt.close(fig)


def draw_paper_figures(results: Mapping[str, Result], out: Path) -> list[tuple[PaperFigure, Path]]:
    """``out/fig<N>.png`` of every paper figure whose scenario has a result with rows (none
    for a figure whose scenario did not run)."""
    return [(fig, draw_paper_figure(fig, results[fig.scenario], out / f"fig{fig.number}.png"))
            for fig in FIGURES if fig.scenario in results and len(results[fig.scenario])]


def _fmt(x, unit="", digits=4) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float) and not math.isfinite(x):
        return "-"
    return f"{x:.{digits}g}{(' ' + unit) if unit else ''}"


_UNITS = {"x": "m", "y": "m", "phi": "rad"}


def _amplitudes(amplitude: Mapping[str, float]) -> str:
    return ", ".join(f"{a} {v:.3g} {_UNITS.get(a, '')}".rstrip() for a, v in amplitude.items())


def describe_verdict(v: Mapping, t_end: float | None = None) -> str:
    """A run's verdict in words, with its evidence (``v``: what `run_verdict` or `run_metrics`
    returned), e.g. "not converged at t = 8 s: sustained oscillation, period 53.5 ms, ..."."""
    at = "" if t_end is None else f" at t = {t_end:.6g} s"
    verdict, ev = v.get("verdict"), v.get("evidence") or {}
    if verdict is None:
        return f"complete{at} (no verdict: the tip pose and joint speeds were not recorded)"
    if verdict == "converged":
        w = ev["window"]
        worst = max(ev["error_spread"].values())
        return (f"converged{at} (at rest over the last {w[1] - w[0]:.3g} s: errors within "
                f"{worst:.2g} m or rad of a constant, joints below {ev['max_speed']:.2g} rad/s)")
    if verdict != "not-converged":
        return f"{verdict}{at}"
    rate, period = ev.get("envelope_rate"), ev.get("period")
    rate_text = "not fitted" if rate is None else f"{rate:+.3g} 1/s"
    period_text = "" if period is None else f", period {period * 1e3:.3g} ms"
    short = "" if ev.get("full_window") else " (the run is shorter than the window)"
    if ev["trend"] == "sustained" and period is None:
        return (f"not converged{at}: no motion of the error to fit, amplitude "
                f"{_amplitudes(ev['amplitude'])} (from {ev['axis']}; joints up to "
                f"{ev['max_speed']:.2g} rad/s){short}")
    if ev["trend"] == "sustained":
        return (f"not converged{at}: sustained oscillation{period_text}, amplitude "
                f"{_amplitudes(ev['amplitude'])} (envelope rate {rate_text}, from "
                f"{ev['axis']}){short}")
    if ev["trend"] == "drifting":
        error = ev.get("envelope_rate_error")
        spread = "" if error is None else f" +- {error:.3g}"
        return (f"not converged{at}: the error drifts, no oscillation and no significant trend "
                f"in its speed ({rate_text}{spread}, from {ev['axis']}){short}")
    return (f"not converged{at}: error envelope still {ev['trend']} at {rate_text} (from "
            f"{ev['axis']}{period_text}){short}")


def verdict_cell(v: Mapping) -> str:
    """The verdict as a table cell: the word, and for a run that did not converge its trend
    and numbers ("not converged: sustained, 53.5 ms, y 0.311 m")."""
    verdict, ev = v.get("verdict"), v.get("evidence") or {}
    if verdict is None:
        return "-"
    if verdict != "not-converged":
        return verdict
    rate, period = ev.get("envelope_rate"), ev.get("period")
    if ev["trend"] == "sustained":
        amp = ev["amplitude"]
        axis = "y" if "y" in amp else ev["axis"]
        text = f"not converged: sustained, {axis} {amp[axis]:.3g} {_UNITS.get(axis, '')}".rstrip()
        return text + ("" if period is None else f", {period * 1e3:.3g} ms")
    return f"not converged: {ev['trend']}" + ("" if rate is None else f", {rate:+.3g} 1/s")


METRIC_COLUMNS = (
    ("verdict", "verdict", ""), ("diverged_at", "diverged at", "s"),
    ("settling_time_x", "settling x (2 %)", "s"), ("overshoot_x", "overshoot x", "m"),
    ("peak_abs_y", "max abs e_y", "m"), ("peak_abs_phi", "max abs e_phi", "rad"),
    ("steady_y", "final e_y", "m"), ("min_channel_energy", "min channel energy", "J"),
    ("qv_minus_q2_ratio", "(q_v - q2) / (K_c^-1 g_2)", ""),
)

#: Raw columns of ``metrics.csv`` after those of :data:`METRIC_COLUMNS`: the verdict's evidence.
EVIDENCE_COLUMNS = ("stable", "trend", "envelope_rate", "period", "amplitude_x", "amplitude_y",
                    "amplitude_phi")


def _value(m: Mapping, key: str):
    """A metric, or a field of the verdict's evidence, by its column name."""
    ev = m.get("evidence") or {}
    if key == "steady_y":
        return (m.get("steady_state") or {}).get("y")
    if key in ("trend", "envelope_rate", "period"):
        return ev.get(key)
    if key.startswith("amplitude_"):
        return (ev.get("amplitude") or {}).get(key[len("amplitude_"):])
    return m.get(key)


def metrics_rows(metrics: Mapping[str, dict]) -> list[list[str]]:
    """One row of formatted values per scenario, in METRIC_COLUMNS order."""
    rows = []
    for name, m in metrics.items():
        rows.append([name] + [verdict_cell(m) if key == "verdict" else
                              _fmt(_value(m, key), unit, 7 if key.endswith("ratio") else 4)
                              for key, _, unit in METRIC_COLUMNS])
    return rows


def write_metrics(metrics: Mapping[str, dict], out: Path) -> tuple[Path, Path]:
    """``metrics.csv`` (raw numbers, the verdict's evidence after them) and ``metrics.md``
    (formatted table)."""
    keys = [k for k, _, _ in METRIC_COLUMNS] + list(EVIDENCE_COLUMNS)

    def raw(m, k):
        v = _value(m, k)
        return "" if v is None else v if isinstance(v, str) else repr(v)

    csv = atomic_write(out / "metrics.csv", lambda f: f.write(
        "scenario," + ",".join(keys) + "\n"
        + "".join(name + "," + ",".join(raw(m, k) for k in keys) + "\n"
                  for name, m in metrics.items())))
    header = ["scenario"] + [label for _, label, _ in METRIC_COLUMNS]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in metrics_rows(metrics)]
    md = atomic_write(out / "metrics.md", lambda f: f.write("\n".join(lines) + "\n"))
    return csv, md


def runs_table(out: Path, metrics: Mapping[str, dict], key: str, labels, cell,
               kind: str) -> str | None:
    """The table of every run whose metrics have ``key`` (scenario, verdict, then
    ``cell(metrics[key], i)`` under each of ``labels``) and their figures ``out/<name>.png``
    that exist, as a report section's body (figures of class ``kind``); None when no run has
    ``key`` (the wall and network sections)."""
    esc = html.escape
    runs = {name: m for name, m in metrics.items() if m and m.get(key)}
    if not runs:
        return None
    header = "".join(f"<th>{esc(label)}</th>" for label in labels)
    rows = "".join(
        f"<tr><td>{esc(name)}</td><td>{esc(verdict_cell(m))}</td>"
        + "".join(f"<td>{esc(cell(m[key], i))}</td>" for i in range(len(labels))) + "</tr>"
        for name, m in runs.items())
    figures = "".join(f'<figure class="{kind}">{_img(Path(out) / f"{name}.png")}'
                      f"<figcaption>{esc(name)}</figcaption></figure>"
                      for name in runs if (Path(out) / f"{name}.png").is_file())
    return f"""<table><tr><th>scenario</th><th>verdict</th>{header}</tr>{rows}</table>
<style>figure.{kind} {{ margin: 1em 0; }} figure.{kind} img {{ width: 100%; }}</style>
<div class="{kind}-figures">{figures}</div>
"""


def _img(path: Path) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(Path(path).name)}" src="data:image/png;base64,{data}">'


def _observed(figure: PaperFigure, m: dict) -> str:
    if m["verdict"] == "diverged":
        return f"Diverged: stopped as unstable at t = {m['diverged_at']:.4g} s."
    text = describe_verdict(m)
    parts = [text[0].upper() + text[1:] + "."]
    if m["verdict"] == "converged" and figure.signal == "joints":
        if "qv_minus_q2_ratio" in m:
            parts.append(f"Final q_v - q2 = {m['final_qv_minus_q2']:.5g} rad, "
                         f"{m['qv_minus_q2_ratio']:.5f} times K_c^-1 g_2 = "
                         f"{m['expected_qv_minus_q2']:.5g} rad.")
    elif m["verdict"] == "converged":
        parts.append(f"True tip error settles within 2 % of the step after "
                     f"{_fmt(m['settling_time_x'], 's')}; overshoot in x "
                     f"{_fmt(m['overshoot_x'], 'm')}; peak |e_y| {_fmt(m['peak_abs_y'], 'm')}, "
                     f"peak |e_phi| {_fmt(m['peak_abs_phi'], 'rad')}; final e_y "
                     f"{_fmt(m['steady_state']['y'], 'm')}.")
    if m.get("min_channel_energy") is not None:
        parts.append(f"Channel energy stays positive (minimum {m['min_channel_energy']:.4g} J)."
                     if m["min_channel_energy"] > 0 else
                     f"Channel energy minimum {m['min_channel_energy']:.4g} J.")
    return " ".join(parts)


def write_report(out: Path, figures: Sequence[tuple[PaperFigure, Path]],
                 paper_text: Mapping[str, str], metrics: Mapping[str, dict],
                 meta: Mapping[str, object], sections: Sequence[str] = ()) -> Path:
    """A self-contained ``report.html``: every figure embedded, beside what the paper says
    about it and what this run measured; further ``sections`` (HTML, e.g. the runs in
    contact); the metrics table; how it was made."""
    esc = html.escape
    cards = []
    for figure, path in figures:
        m = metrics[figure.scenario]
        cards.append(
            f'<section class="fig"><div class="plot">{_img(path)}</div><div class="text">'
            f"<h2>Fig. {figure.number}</h2><p class=\"cap\">{esc(figure.caption)}</p>"
            f"<h3>The paper</h3><p>{esc(paper_text.get(figure.scenario, ''))}</p>"
            f"<h3>This co-simulation</h3><p>{esc(_observed(figure, m))}</p>"
            f"<p class=\"src\">scenario <code>{esc(figure.scenario)}</code></p></div></section>")
    header = "".join(f"<th>{esc(label)}</th>" for _, label, _ in METRIC_COLUMNS)
    rows = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>"
                   for row in metrics_rows(metrics))
    meta_rows = "".join(f"<tr><th>{esc(str(k))}</th><td>{esc(str(v))}</td></tr>"
                        for k, v in meta.items())
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>wavecosim: reproduction of Ott, Artigas, Preusche, Figs. 7-14</title>
<style>
body {{ font-family: sans-serif; max-width: 1200px; margin: 2em auto; color: #222; }}
section.fig {{ display: flex; gap: 1.5em; align-items: flex-start; border-top: 1px solid #ccc;
  padding: 1em 0; }}
section.fig img {{ width: 600px; max-width: 55vw; }}
.text {{ flex: 1; }} .cap {{ font-style: italic; }} .src {{ color: #666; font-size: 90%; }}
table {{ border-collapse: collapse; font-size: 90%; }}
td, th {{ border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }}
td:first-child, th:first-child {{ text-align: left; }}
</style></head><body>
<h1>Wave variables for a robot with two control computers: reproduction</h1>
<p>Every figure below comes from a co-simulation of FMUs (robot plant, C#1, C#2) stepped by the
wavecosim master, with the delay of the link in its connections. The paper's statement is beside
each figure, with what this run measured. Errors: black solid x [m], blue dashed y [m], red dotted
phi [rad].</p>
{''.join(cards)}
{''.join(sections)}
<h2>Metrics</h2>
<p>Verdict: <b>converged</b> when, over the final window, the true tip error stays within its
tolerance of a constant (a steady sag is rest) and every joint is nearly still; <b>not
converged</b> otherwise, with the trend of the error envelope (decaying, growing, sustained:
an oscillation with a flat envelope, a limit cycle, with its amplitude and period, or drifting:
no oscillation and no significant trend; an error that creeps without oscillating is decaying
or growing, never sustained); <b>diverged</b> when a limit stopped the run
(tolerances: the <code>verdict_*</code> parameters, see <code>wavecosim parameters</code>).
The step-response metrics are given for converged runs only. True tip error r_d - f(q);
settling to within 2 % of the 0.1 m step in x.</p>
<table><tr><th>scenario</th>{header}</tr>{rows}</table>
<h2>How this was made</h2>
<table>{meta_rows}</table>
</body></html>
"""
    return atomic_write(Path(out) / "report.html", lambda f: f.write(page))

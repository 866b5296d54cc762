"""Figures and the report section of the runs in contact (SPEC 8): the contact force over time
beside the tip error, and a table of the steady force and penetration against the static
equilibrium (`cosim.app.system.contact`). Plotting and wording only; matplotlib is imported inside
the functions that draw (through `cosim.app.report.report`).
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Mapping

from ...result import Result
from .report import _error_axes, _fmt, _pyplot, _save, runs_table, time_axes

__all__ = ["is_contact_run", "draw_contact_run", "contact_section", "CONTACT_COLUMNS"]


def is_contact_run(result: Result) -> bool:
    """Whether a result has the wrench of an environment (columns ``F_ext.*``)."""
    return "F_ext.x" in result.columns


def _force_axes(ax, result: Result) -> None:
    t = result.column("time")
    ax.plot(t, result.column("F_ext.x"), "k-", lw=1.2, label="F_ext.x [N]")
    ax.plot(t, result.column("F_ext.y"), "b--", lw=1.2, label="F_ext.y [N]")
    time_axes(ax, "contact force on the tip [N]")


def draw_contact_run(result: Result, path: str | Path, title: str) -> Path:
    """The figure of a run in contact: the true tip error beside the contact force."""
    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    _error_axes(left, result, "e_true")
    _force_axes(right, result)
    fig.suptitle(textwrap.fill(title, 110), fontsize=9)
    fig.tight_layout()
    try:
        return _save(fig, Path(path))
    finally:
        plt.close(fig)


#: Columns of the contact table: (key of the contact metrics, label, unit, scale).
CONTACT_COLUMNS = (
    ("steady_force", "steady force", "N", 1.0),
    ("expected_force", "equilibrium force", "N", 1.0),
    ("force_error", "rel. error", "", 1.0),
    ("steady_penetration", "steady penetration", "mm", 1e3),
    ("expected_penetration", "equilibrium penetration", "mm", 1e3),
    ("peak_force", "peak force", "N", 1.0),
    ("E_generated", "E_env + stored at the end", "J", 1.0),
)


def _cell(c: Mapping, key: str, unit: str, scale: float) -> str:
    v = c.get(key)
    return _fmt(None if v is None else v * scale, unit, 4 if key.endswith("error") else 5)


def contact_section(out: Path, metrics: Mapping[str, dict]) -> str:
    """The report's section on contact: the table of every run with contact metrics and the
    figures ``out/<name>.png`` that exist. Empty when no run had an environment."""
    def cell(facts, i):
        key, _, unit, scale = CONTACT_COLUMNS[i]
        return _cell(facts, key, unit, scale)

    body = runs_table(out, metrics, "contact", [label for _, label, _, _ in CONTACT_COLUMNS],
                      cell, "contact")
    if body is None:
        return ""
    return f"""<h2>Contact with the world: walls</h2>
<p>The tip pushed against a wall (normal -x, 2 cm inside the target; SPEC section 8). Steady
values are means over the final verdict window; the equilibrium is computed independently of
the run (law (3): K_d (r_d - r) + F_ext = 0; the wave designs: C#1's torques at rest, the
series spring q_v - q2 = K_c^-1 tau_v2 of (21) and the plant's statics). "-held": the wall is a
component whose wrench the plant holds over each step; the last column is the energy the
coupling made (zero for an exact lossless wall).</p>
{body}"""

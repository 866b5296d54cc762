"""Stability maps of a sweep: one PNG per metric, a heat map over the first two grid axes (a line
plot for a one-axis grid), unstable points hatched with 'x', failed ones with dots."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from .grid import point_key, point_key_value

__all__ = ["draw_sweep", "PLOTTED"]

#: Metrics drawn as heat maps (``min_channel_energy`` only for wave-variable scenarios).
PLOTTED = ("settling_time_x", "overshoot_x", "peak_abs_y", "steady_state_y", "min_channel_energy")

_LABELS = {"settling_time_x": "settling time of x (2 % band) [s]",
           "overshoot_x": "overshoot of x [m]",
           "peak_abs_y": "peak |e_true.y| [m]", "steady_state_y": "final e_true.y [m]",
           "min_channel_energy": "minimum channel energy [J]"}

_UNSTABLE = {"hatch": "xx", "edgecolor": "r"}
_FAILED = {"hatch": "..", "edgecolor": "0.4"}


def _float(text) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except (TypeError, ValueError):
        return math.nan


def draw_sweep(rows: Sequence[Mapping[str, Any]], axes: Sequence[tuple[str, Sequence]],
               out: str | os.PathLike, kind: str = "wave") -> list[Path]:
    """One PNG per metric of :data:`PLOTTED` in ``out``: ``heatmap_<metric>.png`` over the first
    two axes, or ``line_<metric>.png`` for a one-axis grid; unstable points hatched with 'x',
    failed ones with dots (``min_channel_energy`` only for ``kind`` "wave").

    With more than two axes the maps show the slice where the other axes take their first value.
    """
    from matplotlib.figure import Figure

    names = [n for n, _ in axes]
    index = _slice(rows, axes)
    sliced = "" if len(axes) <= 2 else " (" + ", ".join(f"{n} = {axes[i][1][0]}" for i, n in
                                                       enumerate(names) if i >= 2) + ")"
    written = []
    for metric in (m for m in PLOTTED if kind == "wave" or m != "min_channel_energy"):
        fig = Figure(figsize=(6.4, 4.8), layout="constrained")
        ax = fig.add_subplot()
        if len(axes) == 1:
            _line_plot(ax, index, axes, metric)
        else:
            _heat_map(fig, ax, index, axes, metric)
        ax.set_title(f"{metric}{sliced}", fontsize="medium")
        path = Path(out) / (f"{'line' if len(axes) == 1 else 'heatmap'}_{metric}.png")
        fig.savefig(path, dpi=100)
        written.append(path)
    return written


def _slice(rows: Sequence[Mapping[str, Any]], axes: Sequence[tuple[str, Sequence]]) -> dict:
    """The rows where the axes after the second take their first value, by the keys of their
    first two grid values."""
    names = [n for n, _ in axes]
    first = {n: point_key_value(v[0]) for n, v in axes[2:]}
    index = {}
    for r in rows:
        key = point_key(r, names)
        if all(key[i] == first[n] for i, n in enumerate(names) if n in first):
            index[key[:2]] = r
    return index


def _line_plot(ax, index: Mapping[tuple, Mapping], axes: Sequence[tuple[str, Sequence]],
               metric: str) -> None:
    """The metric over the one axis; a vertical line marks each unstable or failed point."""
    name, xs = axes[0]
    cells = [index.get((point_key_value(x),)) for x in xs]
    pos = list(range(len(xs)))
    ax.plot(pos, [_float(c.get(metric)) if c else math.nan for c in cells], "o-",
            color="k", label=metric)
    for i, c in enumerate(cells):
        status = c.get("status") if c else None
        if status in ("unstable", "failed"):
            ax.axvline(i, color="r" if status == "unstable" else "0.5",
                       ls="--" if status == "unstable" else ":")
    ax.set_xticks(pos, [str(x) for x in xs])
    ax.set_xlabel(name)
    ax.set_ylabel(_LABELS[metric])
    ax.plot([], [], "r--", label="unstable")
    ax.plot([], [], color="0.5", ls=":", label="failed")
    ax.legend(loc="best", fontsize="small")


def _heat_map(fig, ax, index: Mapping[tuple, Mapping], axes: Sequence[tuple[str, Sequence]],
              metric: str) -> None:
    """The metric over the first two axes, its value written in each cell of a small grid."""
    import numpy as np
    from matplotlib.patches import Patch, Rectangle

    (xname, xs), (yname, ys) = axes[0], axes[1]
    grid = np.full((len(ys), len(xs)), np.nan)
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            c = index.get((point_key_value(x), point_key_value(y)))
            if c is not None:
                grid[j, i] = _float(c.get(metric))
                status = c.get("status")
                if status in ("unstable", "failed"):
                    ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, fill=False, lw=0,
                                           **(_UNSTABLE if status == "unstable" else _FAILED)))
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label=_LABELS[metric])
    if grid.size <= 64:
        for (j, i), v in np.ndenumerate(grid):
            if math.isfinite(v):
                ax.text(i, j, f"{v:.3g}", ha="center", va="center", fontsize=7,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "w", "alpha": 0.7, "lw": 0})
    ax.set_xticks(range(len(xs)), [str(x) for x in xs])
    ax.set_yticks(range(len(ys)), [str(y) for y in ys])
    ax.set_xlabel(xname)
    ax.set_ylabel(yname)
    ax.legend(handles=[Patch(fill=False, label="unstable", **_UNSTABLE),
                       Patch(fill=False, label="failed", **_FAILED)],
              loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize="small")

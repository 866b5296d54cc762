"""Maps of a sweep: the verdict of every point, and one PNG per metric; a heat map over the first
two grid axes (a line plot for a one-axis grid). Four colours: converged, not converged,
diverged, failed (:data:`VERDICT_COLOURS`); a metric is only given for converged points, the
others show their verdict's colour, hatched."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from .grid import point_key, point_key_value

__all__ = ["draw_sweep", "PLOTTED", "VERDICT_COLOURS"]

#: Metrics drawn as heat maps (``min_channel_energy`` only for wave-variable scenarios).
PLOTTED = ("settling_time_x", "overshoot_x", "peak_abs_y", "steady_state_y", "min_channel_energy")

_LABELS = {"settling_time_x": "settling time of x (2 % band) [s]",
           "overshoot_x": "overshoot of x [m]",
           "peak_abs_y": "peak |e_true.y| [m]", "steady_state_y": "final e_true.y [m]",
           "min_channel_energy": "minimum channel energy [J]"}

#: Colour of each verdict of a sweep row, and its hatch in the metric maps.
VERDICT_COLOURS = {"converged": "#2ca02c", "not-converged": "#ff7f0e", "diverged": "#d62728",
                   "failed": "#8c8c8c"}
_HATCH = {"not-converged": "//", "diverged": "xx", "failed": ".."}
_SHORT = {"converged": "conv.", "not-converged": "not\nconv.", "diverged": "div.",
          "failed": "failed"}


def _float(text) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except (TypeError, ValueError):
        return math.nan


def _verdict(cell: Mapping | None) -> str | None:
    return None if cell is None else (cell.get("verdict") or None)


def draw_sweep(rows: Sequence[Mapping[str, Any]], axes: Sequence[tuple[str, Sequence]],
               out: str | os.PathLike, kind: str = "wave") -> list[Path]:
    """The verdict map and one PNG per metric of :data:`PLOTTED` in ``out``:
    ``heatmap_<name>.png`` over the first two axes, or ``line_<name>.png`` for a one-axis grid
    (``name`` "verdict" or the metric; ``min_channel_energy`` only for ``kind`` "wave").

    The verdict map colours every point by its verdict (:data:`VERDICT_COLOURS`); the metric
    maps show the metric of the converged points and the verdict colour, hatched, elsewhere.
    With more than two axes the maps show the slice where the other axes take their first value.
    """
    from matplotlib.figure import Figure

    names = [n for n, _ in axes]
    index = _slice(rows, axes)
    sliced = "" if len(axes) <= 2 else " (" + ", ".join(f"{n} = {axes[i][1][0]}" for i, n in
                                                       enumerate(names) if i >= 2) + ")"
    prefix = "line" if len(axes) == 1 else "heatmap"
    written = []
    for metric in ("verdict", *(m for m in PLOTTED if kind == "wave" or m != "min_channel_energy")):
        fig = Figure(figsize=(6.4, 4.8 if len(axes) > 1 or metric != "verdict" else 2.6),
                     layout="constrained")
        ax = fig.add_subplot()
        if metric == "verdict":
            _verdict_map(fig, ax, index, axes)
        elif len(axes) == 1:
            _line_plot(fig, ax, index, axes, metric)
        else:
            _heat_map(fig, ax, index, axes, metric)
        ax.set_title(f"{metric}{sliced}", fontsize="medium")
        path = Path(out) / f"{prefix}_{metric}.png"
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


def _legend(fig, verdicts: Sequence[str], hatched: bool) -> None:
    """The verdicts' colours below the axes (the layout makes room for it)."""
    from matplotlib.patches import Patch
    handles = [Patch(facecolor=VERDICT_COLOURS[v], alpha=0.85 if not hatched else 0.45,
                     hatch=_HATCH.get(v) if hatched else None, edgecolor="k", lw=0.5,
                     label=v.replace("-", " ")) for v in verdicts]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles),
               fontsize="small")


def _cells(index: Mapping[tuple, Mapping], axes: Sequence[tuple[str, Sequence]]):
    """``(i, j, cell or None)`` over the first two axes (j = 0 for a one-axis grid)."""
    xs = axes[0][1]
    ys = axes[1][1] if len(axes) > 1 else [None]
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            key = (point_key_value(x),) if y is None else (point_key_value(x), point_key_value(y))
            yield i, j, index.get(key)


def _verdict_map(fig, ax, index: Mapping[tuple, Mapping],
                 axes: Sequence[tuple[str, Sequence]]) -> None:
    """Every point coloured by its verdict (a strip of cells for a one-axis grid)."""
    from matplotlib.patches import Rectangle

    xs = axes[0][1]
    ys = axes[1][1] if len(axes) > 1 else [None]
    small = len(xs) * len(ys) <= 64
    for i, j, c in _cells(index, axes):
        v = _verdict(c)
        if v not in VERDICT_COLOURS:
            continue
        ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, facecolor=VERDICT_COLOURS[v],
                               edgecolor="w", lw=1))
        if small:
            ax.text(i, j, _SHORT[v], ha="center", va="center", fontsize=7, color="w")
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_ylim(-0.5, len(ys) - 0.5)
    ax.set_xticks(range(len(xs)), [str(x) for x in xs])
    ax.set_xlabel(axes[0][0])
    if len(axes) > 1:
        ax.set_yticks(range(len(ys)), [str(y) for y in ys])
        ax.set_ylabel(axes[1][0])
    else:
        ax.set_yticks([])
    _legend(fig, list(VERDICT_COLOURS), hatched=False)


def _line_plot(fig, ax, index: Mapping[tuple, Mapping], axes: Sequence[tuple[str, Sequence]],
               metric: str) -> None:
    """The metric over the one axis (converged points only); the points of the other verdicts
    are shaded in their colour."""
    name, xs = axes[0]
    cells = [index.get((point_key_value(x),)) for x in xs]
    pos = list(range(len(xs)))
    values = [_float(c.get(metric)) if c and _verdict(c) == "converged" else math.nan
              for c in cells]
    ax.plot(pos, values, "o-", color="k", label=metric)
    shown = []
    for i, c in enumerate(cells):
        v = _verdict(c)
        if v in _HATCH:
            ax.axvspan(i - 0.5, i + 0.5, facecolor=VERDICT_COLOURS[v], alpha=0.45,
                       hatch=_HATCH[v], edgecolor="k", lw=0)
            shown.append(v)
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_xticks(pos, [str(x) for x in xs])
    ax.set_xlabel(name)
    ax.set_ylabel(_LABELS[metric])
    _legend(fig, [v for v in _HATCH if v in shown] or list(_HATCH), hatched=True)


def _heat_map(fig, ax, index: Mapping[tuple, Mapping], axes: Sequence[tuple[str, Sequence]],
              metric: str) -> None:
    """The metric of the converged points over the first two axes, its value written in each
    cell of a small grid; the other points in their verdict's colour, hatched."""
    import numpy as np
    from matplotlib.patches import Rectangle

    (xname, xs), (yname, ys) = axes[0], axes[1]
    grid = np.full((len(ys), len(xs)), np.nan)
    for i, j, c in _cells(index, axes):
        v = _verdict(c)
        if v == "converged":
            grid[j, i] = _float(c.get(metric))
        elif v in _HATCH:
            ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, facecolor=VERDICT_COLOURS[v],
                                   alpha=0.45, hatch=_HATCH[v], edgecolor="k", lw=0))
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label=_LABELS[metric] + " (converged points)")
    if grid.size <= 64:
        for (j, i), v in np.ndenumerate(grid):
            if math.isfinite(v):
                ax.text(i, j, f"{v:.3g}", ha="center", va="center", fontsize=7,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "w", "alpha": 0.7, "lw": 0})
    ax.set_xticks(range(len(xs)), [str(x) for x in xs])
    ax.set_yticks(range(len(ys)), [str(y) for y in ys])
    ax.set_xlabel(xname)
    ax.set_ylabel(yname)
    _legend(fig, list(_HATCH), hatched=True)

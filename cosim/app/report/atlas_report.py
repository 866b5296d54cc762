"""The report's section on the stability atlas (`cosim.app.studies.atlas`): the linearized
critical delay and the growth rate at the scenario's own delay over a grid of gains, for the
wave loop of Section VI (Fig. 13, ``b`` x ``K``), that of Section V (Fig. 9, ``b`` x ``M_v``) and
law (3) on C#1 (Fig. 8, the Cartesian stiffness ``Kd`` x damping ``Dd``, each a scale factor of
the scenario's diagonal: the three axes x, y, phi together, so that the law keeps its shape).

:func:`atlas_section` computes the three atlases into ``out/atlas/<name>/`` (resuming any that
is already there with the same settings) and returns the HTML section with their maps. The
default grids are small (3 x 3 for the wave loops, coarse delay samples: tens of seconds on
2 cores); ``full=True`` takes the grids of the docs (10 x 10 or more).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any, Mapping

__all__ = ["ATLASES", "atlas_section"]

#: name -> (scenario, what it shows, small grid, full grid, delay range, ``every``, full every)
ATLASES: dict[str, dict[str, Any]] = {
    "section-vi": {"scenario": "fig13", "title": "Wave loop, Section VI (Fig. 13): b x K",
                   "small": ["b=5:50:3", "K=300:3000:3"], "full": ["b=5:50:20", "K=300:3000:20"],
                   "between": (0.0, 0.05), "every": 100, "full_every": None},
    "section-v": {"scenario": "fig9", "title": "Wave loop, Section V (Fig. 9): b x M_v",
                  "small": ["b=5:50:3", "M_v=0.001,0.01,0.1"],
                  "full": ["b=5:50:10", "M_v=0.001,0.002,0.005,0.01,0.02,0.05,0.1,0.2,0.5,1"],
                  "between": (0.0, 0.05), "every": 100, "full_every": None},
    "law-on-c1": {"scenario": "fig8", "title": "Law (3) on C#1 (Fig. 8): scale of Kd x scale "
                                              "of Dd",
                  "small": ["Kd*=0.5:2:3", "Dd*=0.5:2:3"], "full": ["Kd*=0.25:2:8",
                                                                   "Dd*=0.25:2:8"],
                  "between": (0.0, 0.01), "every": 10, "full_every": None},
}


def _ms(v) -> str:
    return "-" if v is None else f"{v * 1e3:.1f} ms"


def atlas_section(out: str | Path, *, full: bool = False, workers: int | None = None,
                  which: Mapping[str, Mapping[str, Any]] | None = None) -> str:
    """Compute the atlases (``which``, default :data:`ATLASES`) into ``out/atlas/<name>/`` and
    return the report's HTML section: per atlas its two maps (``<img>`` relative to ``out``)
    and a line of numbers; how to read them first.

    ``full``: the larger grids (minutes to hours while a linearization costs 0.3 s);
    ``workers`` as for :func:`.studies.atlas.atlas` (None: the default choice). An atlas
    already in its folder with the same settings is resumed (only missing points scanned)."""
    import warnings
    from ..studies.atlas import atlas
    out = Path(out)
    parts = []
    for name, spec in (which or ATLASES).items():
        folder = out / "atlas" / name
        grid = spec["full" if full else "small"]
        every = spec["full_every" if full else "every"]
        with warnings.catch_warnings():      # T_d = 0: the latency the stepping scheme adds
            warnings.simplefilter("ignore", UserWarning)
            s = atlas(spec["scenario"], grid, folder, between=spec["between"], every=every,
                      workers=workers, resume=True, quiet=True)
        lo, hi = (x * 1e3 for x in s["between"])
        facts = (f"{s['rows']} points ({' x '.join(html.escape(g) for g in grid)}), delays "
                 f"{lo:g}-{hi:g} ms every {s['every']} samples then each change bisected to "
                 f"one sample; {s['stable_throughout']} converge over the whole range"
                 + (f"; critical delay {_ms(s['critical_min'])} to {_ms(s['critical_max'])} "
                    f"elsewhere; " if s['critical_min'] is not None else "; ")
                 + f"{s['several_intervals']} with more than one interval of convergence; "
                 f"{s['own_diverges']} grow at the scenario's own T_d = "
                 f"{s['own_delay'] * 1e3:g} ms; {s['failed']} not linearized "
                 f"({s['wall_time']:.0f} s, {html.escape(str(s.get('where')))})")
        # embedded, as every figure of the report (a self-contained page)
        imgs = "\n".join(
            f'<img src="data:image/png;base64,'
            f'{base64.b64encode((folder / png).read_bytes()).decode("ascii")}" '
            f'alt="{html.escape(spec["title"])}: {what}" style="max-width:49%">'
            for png, what in (("atlas_critical_delay.png", "critical delay"),
                              ("atlas_growth_rate.png", "growth rate at the scenario's delay")))
        parts.append(f"<h3>{html.escape(spec['title'])}</h3>\n<p>{facts}. Rows: "
                     f'<a href="atlas/{name}/atlas.csv">atlas.csv</a>.</p>\n{imgs}')
    return ("<h2>Stability atlas</h2>\n<p>The linearization about the rest state at the target "
            "(SPEC section 10) over a grid of gains. Left: the critical delay, the first delay "
            "with a growing mode (colour, contours every fifth of the range; the red contour "
            "where it equals the scenario's own delay: on its dark side the point converges "
            "at that delay); white, hatched green: converges over the whole range; a white "
            "dot: more than one interval of convergence. Right: the growth rate of the "
            "dominant mode at the scenario's own delay (blue converges, red grows; the black "
            "contour is 0). The star marks the scenario's own gains.</p>\n" + "\n".join(parts))

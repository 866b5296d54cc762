"""The network maps of the README (issue 17): every design on a grid of jitter width x loss
rate, with hold or zero on loss and the passivity controller off or on, each a `wavecosim sweep`
through the FMUs (2 s runs), then one figure of all the verdicts (``docs/network-maps.png``)
and a table of what each design tolerates. Run: ``python benchmarks/network_maps.py [--out
maps/network] [--workers N]`` with wavecosim installed (about 10 minutes on 2 cores); a
finished sweep is kept (``--resume``), so a second run only redraws."""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import time
from pathlib import Path

JITTER = "0,0.001,0.002,0.003,0.004,0.005"     # half-width, s, around T_d = 6 ms
JITTER_2MS = "0,0.0005,0.001,0.0015"             # law (3) at T_d = 2 ms
LOSS = "0,0.02,0.05,0.1,0.2"

#: (label, base scenario, jitter grid, fixed settings)
DESIGNS = (("Section VI", "network-VI-jitter-hold-pc-off", JITTER, {}),
           ("Section V, M_v = 0.1", "wave-virtual-inertia-0.1", JITTER, {}),
           ("law (3) on C#1, T_d = 2 ms", "network-law3-2ms-jitter", JITTER_2MS, {}))
POLICIES = ("hold", "zero")
COLOURS = {"converged": "#2ca02c", "not-converged": "#ff7f0e", "diverged": "#d62728",
           "failed": "#8c8c8c"}


def configurations():
    for label, base, jitter, fixed in DESIGNS:
        wave = not base.startswith("network-law3")
        for policy in POLICIES:
            for pc in (("off", "on") if wave else ("off",)):
                name = f"{base}-{policy}-pc-{pc}"
                yield name, label, base, jitter, {**fixed, "loss_policy": policy,
                                                   "passivity": pc}


def sweep(out: Path, name: str, base: str, jitter: str, settings: dict, workers: str) -> Path:
    folder = out / name
    cmd = [sys.executable, "-m", "wavecosim", "sweep", base, "--grid", f"jitter={jitter}",
           "--grid", f"loss={LOSS}", "--set", "stop=2", "--out", str(folder), "--quiet",
           "--resume", "--workers", workers]
    for k, v in settings.items():
        cmd += ["--set", f"{k}={v}"]
    subprocess.run(cmd, check=True)
    return folder / "sweep.csv"


def draw(results, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    n = len(results)
    cols = 4
    rows_ = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows_, cols, figsize=(3.3 * cols, 2.9 * rows_), squeeze=False)
    for ax in axes.flat[n:]:
        ax.axis("off")
    for ax, (title, rows) in zip(axes.flat, results):
        jit = sorted({float(r["jitter"]) for r in rows})
        loss = sorted({float(r["loss"]) for r in rows})
        for r in rows:
            i, j = jit.index(float(r["jitter"])), loss.index(float(r["loss"]))
            ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, lw=0.5, ec="k",
                                       fc=COLOURS.get(r["verdict"] or "failed", "#8c8c8c")))
        ax.set_xlim(-0.5, len(jit) - 0.5)
        ax.set_ylim(-0.5, len(loss) - 0.5)
        ax.set_xticks(range(len(jit)), [f"{1e3 * x:g}" for x in jit])
        ax.set_yticks(range(len(loss)), [f"{100 * x:g}" for x in loss])
        ax.set_xlabel("jitter half-width [ms]", fontsize=8)
        ax.set_ylabel("packet loss [%]", fontsize=8)
        ax.set_title(title, fontsize=8)
    fig.legend(handles=[Patch(fc=c, ec="k", label=v.replace("-", " ")) for v, c in COLOURS.items()],
               loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=90)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="maps/network")
    ap.add_argument("--workers", default="2")
    ap.add_argument("--figure", default="docs/network-maps.png")
    args = ap.parse_args(argv)
    out = Path(args.out)
    t0 = time.perf_counter()
    results = []
    for name, label, base, jitter, settings in configurations():
        rows = list(csv.DictReader(open(sweep(out, name, base, jitter, settings, args.workers))))
        title = f"{label}: {settings['loss_policy']}, controller {settings['passivity']}"
        results.append((title, rows))
        counts = {v: sum(r["verdict"] == v for r in rows) for v in COLOURS}
        ok = [(float(r["jitter"]), float(r["loss"])) for r in rows if r["verdict"] == "converged"]
        print(f"{title}: {counts}; converges at {len(ok)} of {len(rows)} points", flush=True)
    draw(results, Path(args.figure))
    print(f"{time.strftime('%Y-%m-%d %H:%M')}: {sum(len(r) for _, r in results)} runs in "
          f"{time.perf_counter() - t0:.0f} s; wrote {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

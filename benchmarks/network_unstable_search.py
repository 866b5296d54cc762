"""The search behind the `network-unstable-*` scenario pair (issue 17: a network that drives a
wave loop unstable without the passivity controller, and that the loop converges on with it).

Each probe is one design on one network, run through the FMUs (the runs' compiled flavour)
with the passivity controller off and, when that run is not converged, on; both are judged by
the product's own verdict (`Built.metrics`, i.e. `controllers.metrics.run_verdict` with the
scenario's verdict settings). A pair is a case when the run without the controller is
diverged or not converged and growing, and the run with it is converged.

Stages (``--stage``) and what they found (2026-12-16, compiled FMUs, one worker):

* ``gravity`` (4 pairs, 20 s): the congestion pair of earlier (`network-queue-V`: Section V,
  M_v 1, K 3000, B 5, b 10 on the 2-30 ms sawtooth, 6 s) in the paper's vertical plane and
  in the horizontal plane (``g0 = 0``: a SCARA-like arm). Vertical: off growing +0.64 1/s,
  on decaying but drifting (68 mm in y at 6 s, 127 mm at 12 s): the controller cuts the wave
  that carries C#2's static gravity torque whenever the queue fills. Horizontal: off growing
  +0.71 1/s (a limit cycle of 0.39 m by 12 s), on converged (rest 3.96 mm off in y).
* ``designs`` (180 designs on the sawtooth, horizontal, 5 min): Section V with M_v 0.1-3,
  K 1000-10000, B 2-40, b 3-30, and Section VI with the same K, B, b. Not converged without
  the controller: 26 of the 144 Section V designs (12 diverged: every one with K = 10000,
  M_v >= 0.3 and b = 10; 11 growing, +0.54 to +1.31 1/s: K = 3000, M_v >= 0.3, b = 10; 3
  still decaying: M_v = 0.1, K = 10000), none of the 36 Section VI designs; all 26 converge
  with the controller.
* ``robust`` (the case, `CASE`, one thing changed at a time): without the controller it is
  unstable for b 7-11 (diverged 8.5-11), K 5000-20000 (diverged 7000-20000), M_v 0.3-3
  (diverged), with gravity, under Jacobi, with 0.5-1 ms jitter or 1 % loss on top of the
  sawtooth, and on irregular sawtooths (every cycle's top drawn in 26-34 ms and its fill in
  0.4-0.6; three seeds, all diverged); sustained for the bounds 1-30 ms (19 mm) and 4-30 ms
  (0.16 mm) and with 2 ms jitter on top (15 and 11 mm, seeds 0 and 1); converged (or still
  decaying) for fill 1 or 2, the bounds 2-20, 2-40 or 2-60 ms, zero on loss, a constant
  delay, iid 3 ms jitter or 5 % loss. With the controller every run of the horizontal arm
  converges but four: M_v 0.2 (sustained, 0.2 mm), 2 ms jitter with seed 0 (sustained, 4 mm
  in y; seed 1 converges), fill 0.25 and b = 12 (both still decaying at 6 s, b = 12 as
  without it). The probes that draw random numbers (jitter, loss) were re-run on 2026-12-19
  with the network's generator SplitMix64 (`controllers.rng`; before, CPython's
  random.Random): the same verdicts but for 2 ms jitter with seed 0 and the controller
  (converged before); the others draw nothing and are unchanged.
* ``scan`` (the sawtooth's top 22-40 ms, b 6-11): unstable without the controller for tops
  of 23-34 ms (sawtooth periods 42-64 ms; diverged for 29-33 ms, a limit cycle of 1-50 rad/s
  joint speed for the others), converged with it for every top.

Run: ``python benchmarks/network_unstable_search.py [--stage designs] [--workers 1]
[--csv out.csv]`` with wavecosim installed; one line per run on stdout (a probe of 6 s takes
about 1.5 s of wall with the compiled FMUs).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import sys
import time
from concurrent.futures import ProcessPoolExecutor

#: The congestion sawtooth of the earlier pair: 2 -> 30 ms at half a sample per packet.
QUEUE = {"queue_fill": 0.5, "delay_min": 0.002, "delay_max": 0.03}
#: Verdict settings of the long network runs (6 s, the last 2 s judged, up to 50 periods fitted).
RUN = {"stop": 6.0, "verdict_window": 2.0, "verdict_fit_periods": 50}

FIELDS = ("label", "pc", "verdict", "trend", "rate", "rate_err", "axis", "spread_y", "max_speed",
          "e_x", "e_y", "E_min", "E_generated", "E_removed", "wall")


def probe(label: str, scenario: str, values: dict) -> dict:
    """One run: its verdict and the numbers that judge it."""
    from wavecosim.cosim.app.system.scenarios import build
    t0 = time.perf_counter()
    built = build(scenario, values, backend="fmu")
    result = built.execution().run()
    m = built.metrics(result)
    ev = m.get("evidence") or {}
    net = m.get("network") or {}
    row = {"label": label, "pc": values.get("passivity", "off"), "verdict": m["verdict"],
           "trend": ev.get("trend"), "rate": ev.get("envelope_rate"),
           "rate_err": ev.get("envelope_rate_error"), "axis": ev.get("axis"),
           "spread_y": (ev.get("error_spread") or {}).get("y"), "max_speed": ev.get("max_speed"),
           "e_x": float(result.column("e_true.x")[-1]) if len(result) else None,
           "e_y": float(result.column("e_true.y")[-1]) if len(result) else None,
           "E_min": m.get("min_channel_energy"),
           "E_generated": net.get("E_generated_max"), "E_removed": net.get("E_removed"),
           "wall": time.perf_counter() - t0}
    return row


def unstable(row: dict) -> bool:
    return row["verdict"] == "diverged" or (row["verdict"] == "not-converged"
                                            and row["trend"] == "growing")


def pair(label: str, scenario: str, values: dict) -> list[dict]:
    """The run without the controller, and with it when the first one is not converged."""
    off = probe(label, scenario, {**values, "passivity": "off"})
    rows = [off]
    if off["verdict"] != "converged":
        rows.append(probe(label, scenario, {**values, "passivity": "on"}))
    return rows


#: The earlier congestion pair (`network-queue-V`, replaced by `network-unstable-queue-V`):
#: the same network and run, Section V with M_v 1, K 3000, B 5, b 10.
OLD_QUEUE = {"M_v": 1.0, "K": 3000.0, "B": 5.0, "b": 10.0}


def stage_gravity():
    for g0 in (9.81, 0.0):
        yield (f"queue-V g0={g0}", "network-unstable-queue-V-pc-off", {**OLD_QUEUE, "g0": g0})
        yield (f"queue-V g0={g0} stop=12", "network-unstable-queue-V-pc-off",
               {**OLD_QUEUE, "g0": g0, "stop": 12.0})


def stage_designs():
    base = {"g0": 0.0, **QUEUE, **RUN}
    for M_v, K, B, b in itertools.product((0.1, 0.3, 1.0, 3.0), (1000.0, 3000.0, 10000.0),
                                          (2.0, 5.0, 10.0, 40.0), (3.0, 10.0, 30.0)):
        yield (f"V M_v={M_v} K={K:g} B={B:g} b={b:g}", "wave-virtual-inertia-1",
               {**base, "M_v": M_v, "K": K, "B": B, "b": b})
    for K, B, b in itertools.product((1000.0, 3000.0, 10000.0), (2.0, 5.0, 10.0, 40.0),
                                     (3.0, 10.0, 30.0)):
        yield (f"VI K={K:g} B={B:g} b={b:g}", "wave-no-virtual-inertia",
               {**base, "K": K, "B": B, "b": b})


#: The case (Fig. 10's design with a ten times stiffer C#2, horizontal plane) and the
#: congestion it is shown on.
CASE = {"g0": 0.0, "design": "V", "M_v": 1.0, "K": 10000.0, "B": 40.0, "b": 10.0}


def irregular_sawtooth(seed: int, spread: int, dt: float = 1e-4, stop: float = 6.0) -> str:
    """A trace file of a congestion whose every cycle is drawn: the queue fills from 2 ms to
    30 +- ``spread`` ms (whole ms) at 0.4-0.6 samples per packet, then flushes; per-packet
    delays in s, one a line, for ``stop`` s of packets. Returns its path (a temporary file)."""
    import random
    import tempfile
    rng = random.Random(seed)
    delays: list[int] = []
    n_min = round(0.002 / dt)
    while len(delays) < round(stop / dt) + 1:
        top = round((0.03 + rng.randint(-spread, spread) / 1000) / dt)
        fill = rng.uniform(0.4, 0.6)
        j = 0
        while n_min + int(j * fill) <= top:
            delays.append(n_min + int(j * fill))
            j += 1
    f = tempfile.NamedTemporaryFile("w", suffix=".txt", prefix=f"sawtooth-{seed}-{spread}-",
                                    delete=False)
    with f:
        f.write("".join(f"{d * dt:.4f}\n" for d in delays))
    return f.name


def stage_robust():
    """The case with one thing changed at a time: how far it is from an edge."""
    base = {**CASE, **QUEUE, **RUN}
    yield ("case", "wave-virtual-inertia-1", base)
    for b in (5.0, 7.0, 8.5, 12.0, 15.0, 20.0):
        yield (f"case b={b:g}", "wave-virtual-inertia-1", {**base, "b": b})
    for K in (5000.0, 7000.0, 15000.0, 20000.0):
        yield (f"case K={K:g}", "wave-virtual-inertia-1", {**base, "K": K})
    for M_v in (0.1, 0.2, 0.5, 2.0):
        yield (f"case M_v={M_v:g}", "wave-virtual-inertia-1", {**base, "M_v": M_v})
    yield ("case g0=9.81", "wave-virtual-inertia-1", {**base, "g0": 9.81})
    yield ("case zero", "wave-virtual-inertia-1", {**base, "loss_policy": "zero"})
    yield ("case constant delay", "wave-virtual-inertia-1",
           {k: v for k, v in base.items() if k not in QUEUE})
    for fill in (0.25, 1.0, 2.0):
        yield (f"case fill={fill:g}", "wave-virtual-inertia-1", {**base, "queue_fill": fill})
    for lo, hi in ((0.001, 0.03), (0.004, 0.03), (0.002, 0.02), (0.002, 0.04), (0.002, 0.06)):
        yield (f"case {1e3 * lo:g}-{1e3 * hi:g} ms", "wave-virtual-inertia-1",
               {**base, "delay_min": lo, "delay_max": hi})
    yield ("case jacobi", "wave-virtual-inertia-1", {**base, "algorithm": "jacobi"})
    for jitter in (0.0005, 0.001, 0.002):
        for seed in (0, 1):
            yield (f"case + jitter {1e3 * jitter:g} ms seed {seed}", "wave-virtual-inertia-1",
                   {**base, "jitter": jitter, "seed": seed, "delay_max": 0.03 + jitter})
    yield ("case + loss 1 %", "wave-virtual-inertia-1", {**base, "loss": 0.01})
    for seed in (0, 1, 2):
        for spread in (2, 4):
            yield (f"case irregular sawtooth 2-{30 - spread}..{30 + spread} ms, fill 0.4-0.6, "
                   f"seed {seed}", "wave-virtual-inertia-1",
                   {**{k: v for k, v in base.items() if k not in QUEUE},
                    "delay_trace": irregular_sawtooth(seed, spread), "delay_min": 0.002,
                    "delay_max": 0.03 + spread / 1000})
    yield ("case jitter 3 ms", "wave-virtual-inertia-1",
           {**{k: v for k, v in base.items() if k not in QUEUE}, "jitter": 0.003})
    yield ("case loss 5 %", "wave-virtual-inertia-1",
           {**{k: v for k, v in base.items() if k not in QUEUE}, "loss": 0.05})


def stage_scan():
    """The case over the sawtooth's upper bound (its period) and over the wave impedance."""
    base = {**CASE, **QUEUE, **RUN}
    for hi in range(22, 41):
        yield (f"case 2-{hi} ms (period {(10 * hi - 20 + 1) / 0.5 / 10:g} ms)",
               "wave-virtual-inertia-1", {**base, "delay_max": hi / 1000})
    for b in (6.0, 9.0, 11.0):
        yield (f"case b={b:g}", "wave-virtual-inertia-1", {**base, "b": b})


STAGES = {"gravity": stage_gravity, "designs": stage_designs, "robust": stage_robust,
          "scan": stage_scan}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stage", choices=tuple(STAGES), default="gravity")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--csv", help="write every run's row here")
    ap.add_argument("--match", help="only the probes whose label contains this")
    args = ap.parse_args(argv)
    jobs = [job for job in STAGES[args.stage]() if not args.match or args.match in job[0]]
    rows = []
    writer = None
    out = open(args.csv, "w", newline="") if args.csv else None
    if out:
        writer = csv.DictWriter(out, FIELDS)
        writer.writeheader()

    def emit(batch):
        for row in batch:
            rows.append(row)
            print(" ".join(f"{k}={_fmt(row[k])}" for k in FIELDS), flush=True)
            if writer:
                writer.writerow(row)
                out.flush()
        if len(batch) == 2 and unstable(batch[0]) and batch[1]["verdict"] == "converged":
            print(f"CASE {batch[0]['label']}: off {batch[0]['trend'] or batch[0]['verdict']} "
                  f"{_fmt(batch[0]['rate'])} 1/s, on converged", flush=True)

    if args.workers <= 1:
        for job in jobs:
            emit(pair(*job))
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            for batch in pool.map(pair, *zip(*jobs)):
                emit(batch)
    if out:
        out.close()
    return 0


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


if __name__ == "__main__":
    sys.exit(main())

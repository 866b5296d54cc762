"""Benchmark of the linearized critical-delay scan: every sample of 0-50 ms for each placement
of law (3) and for the wave loop, as `wavecosim critical-delay ... --linear-only` runs it (the
delays in chunks on a local Dask cluster of one worker per core), and, with ``--serial``, in
this process too. Prints the wall time, the work (the chunks' times added up) and the cost per
delay. Run: ``python benchmarks/critical_delay_scan.py [--hi 0.05] [--serial]`` with wavecosim
installed."""

from __future__ import annotations

import argparse
import os
import platform
import time

from wavecosim.cosim.app.studies.linear_scan import linear_scans

LOOPS = (("fig8", "law_on_c1"), ("fig8", "law_on_c2"), ("fig8", "cross"), ("fig13", None))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hi", type=float, default=0.05, help="upper delay, s (default 0.05)")
    ap.add_argument("--serial", action="store_true", help="also scan in this process")
    args = ap.parse_args(argv)
    workers = os.cpu_count() or 1
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
          f"{workers} cores, Python {platform.python_version()}")
    modes = [("cluster", workers)] + ([("serial", 0)] if args.serial else [])
    for scenario, placement in LOOPS:
        for mode, n_workers in modes:
            t0 = time.perf_counter()
            (scan,) = linear_scans(scenario, [placement], 0.0, args.hi, workers=n_workers)
            wall = time.perf_counter() - t0
            n = len(scan.delays)
            print(f"{scenario} {placement or 'wave loop'} ({mode}): {n} delays in {wall:.1f} s "
                  f"wall, {scan.wall_time:.1f} s of work ({scan.wall_time / n * 1e3:.0f} ms a "
                  f"delay); converges over {scan.intervals()}; first growing mode at "
                  f"{scan.critical}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the linearized critical-delay scan: every sample of 0-50 ms for law (3) on C#1
(`wavecosim critical-delay fig8 --placement law_on_c1 --linear-only`) and the wave loop, wall
time and the cost per delay. Run: ``python benchmarks/critical_delay_scan.py [--hi 0.05]``
with wavecosim installed."""

from __future__ import annotations

import argparse
import platform
import time

from wavecosim.cosim.app.linear_scan import linear_scan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hi", type=float, default=0.05, help="upper delay, s (default 0.05)")
    args = ap.parse_args(argv)
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}")
    for scenario, placement, lo in (("fig8", "law_on_c1", 0.0), ("fig13", None, 1e-4)):
        scan = linear_scan(scenario, placement, lo, args.hi)
        n = len(scan.delays)
        print(f"{scenario} {placement or 'wave loop'}: {n} delays in {scan.wall_time:.1f} s "
              f"({scan.wall_time / n * 1e3:.0f} ms a delay); converges over "
              f"{scan.intervals()}; first growing mode at {scan.critical}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

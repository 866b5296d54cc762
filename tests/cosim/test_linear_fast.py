"""The fast linearized scan: law (3)'s delays counted from one delay's blocks of ``A``, the
count's determinant in C, and one set of first samples shared by many delays
(`cosim.linearize.line_blocks`, `count_unstable`, `count_unstable_many`, `cosim.linear_count`;
`cosim.app.studies.linear_scan`).

Each fast piece is checked against the path it replaces, on the scenarios themselves: the
blocks of law (3)'s ``A`` at two delays agree to 1e-12 (so reusing them is exact), the C and
NumPy determinants give the same counts, the shared samples give the same counts as each
delay's own, and a scan with the blocks reused finds the same count at every delay as one
that linearizes every delay; the thresholds of the stability guide stay (law (3) on C#1
first grows at 3.6 ms). No time is asserted.
"""

from __future__ import annotations

import numpy as np
import pytest

from wavecosim.cosim import linear_count
from wavecosim.cosim import linearize as L
from wavecosim.cosim.app.studies.linear_scan import _range, linear_scans
from wavecosim.cosim.app.studies.stability import unstable_mode_blocks, unstable_mode_count

needs_c = pytest.mark.skipif(linear_count.kernel() != "C",
                             reason="no C compiler: the count runs in NumPy")


def _blocks(scenario: str, placement: str | None, samples: int):
    scen, base, dt, *_ = _range(scenario, placement, 0.0, 0.0, {})
    return unstable_mode_blocks(scen, {**base, "T_d": samples * dt})


@pytest.mark.parametrize("placement", ["law_on_c1", "law_on_c2", "cross"])
def test_law3_blocks_are_the_same_at_every_delay(placement):
    """Law (3)'s components' blocks of ``A`` (their Jacobian about the rest state, with
    respect to their states and the lines' read entries) at 2 ms and at 30 ms of delay agree to
    1e-12 of their largest entries (they are the same numbers: the delay only sets how long
    the lines are), and the rest states' component entries are equal: what the scan reuses."""
    _, (x0, lay0), b0 = _blocks("fig8", placement, 20)
    _, (x1, lay1), b1 = _blocks("fig8", placement, 300)
    assert b0.same(b1, rtol=1e-12)
    for a, b in zip(b0.arrays, b1.arrays):
        assert np.max(np.abs(a - b), initial=0.0) <= 1e-12 * max(1.0, np.max(np.abs(a)))
    assert np.all(b1.sizes - b0.sizes == 280)
    assert np.allclose(L.carry_rest(x0, lay0, lay1), x1, rtol=1e-12, atol=1e-12)


def test_wave_loop_blocks_depend_on_the_delay():
    """The wave loop's C#1 holds K_c = (T_d/b + 1/K)^-1: its blocks at 2 ms and 30 ms differ,
    so its scan reuses no other delay's blocks (each delay is counted from its own)."""
    _, _, b0 = _blocks("fig13", None, 20)
    _, _, b1 = _blocks("fig13", None, 300)
    assert not b0.same(b1)


@needs_c
@pytest.mark.parametrize("scenario, placement, samples", [
    ("fig8", "law_on_c1", 36), ("fig8", "law_on_c1", 35), ("fig8", "law_on_c2", 250),
    ("fig8", "cross", 400), ("fig13", None, 60), ("fig13", None, 490)])
def test_c_and_numpy_determinants_count_the_same(scenario, placement, samples, monkeypatch):
    """The count with the C determinant equals the count with NumPy's (the path without a
    compiler) and the count of the full ``A`` by `unstable_modes`, on law (3) either side of
    its threshold and far past it, and on the wave loop (Section VI) at 6 and 49 ms; and
    `count_unstable_many` (one set of first samples for all) equals each delay's own count
    over the next 40 delays' line lengths (without the C library it counts each delay with
    NumPy: the same counts)."""
    count, _, blocks = _blocks(scenario, placement, samples)
    sizes = [blocks.sizes + k for k in range(0, 40, 3)]
    c_counts = [L.count_unstable(blocks, s) for s in sizes]
    many = L.count_unstable_many(blocks, sizes)
    monkeypatch.setattr(L, "_compiled_count", lambda: None)
    numpy_counts = [L.count_unstable(blocks, s) for s in sizes]
    assert c_counts[0] == count
    assert c_counts == numpy_counts == many == L.count_unstable_many(blocks, sizes)


@needs_c
@pytest.mark.parametrize("seed", range(4))
def test_c_count_with_modes_crowding_z_1(seed):
    """The constructed loop whose spectrum crowds z = 1 (`test_linearize._slow_cluster`: four
    neutral modes, slow growing and decaying ones, three delay lines of 40): the C count equals
    the dense spectrum's; and the blocks of that ``A`` with lines of 47 (the same seeded core
    and couplings) count what the dense spectrum of the loop built with 47 says, through
    `count_unstable_many`."""
    import test_linearize as tl

    def dense(A):
        return int(np.sum(np.abs(np.linalg.eigvals(A.toarray())) > 1 + 1e-5))

    A, layout = tl._slow_cluster(seed, S=40)
    A47, _ = tl._slow_cluster(seed, S=47)
    blocks = L.line_blocks(A, layout)
    assert L.count_unstable(blocks) == L.unstable_modes(A, layout) == dense(A)
    assert L.count_unstable_many(blocks, [blocks.sizes + 7]) == [dense(A47)]


@pytest.mark.parametrize("placement, hi", [("law_on_c1", 0.006), ("law_on_c2", 0.003),
                                           ("cross", 0.003)])
def test_scan_reusing_blocks_equals_the_scan_of_every_delay(placement, hi):
    """A scan of law (3) that reuses the blocks finds the same number of growing modes at
    every delay as one that linearizes every delay (``reuse=False``, the earlier path), and
    says which path counted what: the delays of 0 and 1 sample (lines too short to reuse) and
    the chunk's first and last linearized, the others from the blocks."""
    fast, = linear_scans("fig8", [placement], 0.0, hi)
    slow, = linear_scans("fig8", [placement], 0.0, hi, reuse=False)
    assert fast.delays == slow.delays
    assert fast.growing == slow.growing and None not in fast.growing
    n = len(fast.delays)
    assert fast.paths == {"per delay": 4, "blocks": n - 4}
    assert slow.paths == {"per delay": n, "blocks": 0}
    assert fast.critical == slow.critical
    assert fast.describe_paths() == f"{n - 4} of {n} delays counted from another delay's " \
        "blocks of A"
    assert slow.describe_paths() == "every delay linearized"


def test_fig8_law_on_c1_threshold_over_the_whole_range_with_the_fast_path():
    """The default range of ``critical-delay fig8`` (0-50 ms, every 0.1 ms) for law (3) on
    C#1, counted from the blocks: converges over 0-3.5 ms, a growing mode from 3.6 ms to
    50 ms, as the stability guide's table says."""
    scan, = linear_scans("fig8", ["law_on_c1"], 0.0, 0.05)
    assert len(scan.delays) == 501 and scan.paths["blocks"] == 497
    assert scan.critical == pytest.approx(0.0036)
    assert scan.intervals() == [(0.0, pytest.approx(0.0035))]
    assert scan.intervals(stable=False) == [(pytest.approx(0.0036), pytest.approx(0.05))]


def test_wave_loop_scan_does_not_reuse_another_delays_blocks():
    """The wave loop's scan (its blocks depend on the delay) reuses no other delay's blocks:
    each delay is counted from its own (short lines, `test_wave_fast`), none growing over
    1-3 ms."""
    scan, = linear_scans("fig13", [None], 0.001, 0.003)
    assert scan.paths["blocks"] == 0
    assert scan.paths["per delay"] + scan.paths["short lines"] == len(scan.delays)
    assert scan.growing == [0] * len(scan.delays)


def test_unstable_mode_count_unchanged_by_the_blocks():
    """`unstable_mode_count` (the per-delay path) and `unstable_mode_blocks` give the same
    count and rest state."""
    scen, base, dt, *_ = _range("fig8", "law_on_c1", 0.0, 0.0, {})
    count, (x, _) = unstable_mode_count(scen, {**base, "T_d": 36 * dt})
    count2, (x2, _), _ = unstable_mode_blocks(scen, {**base, "T_d": 36 * dt})
    assert count == count2 == 2
    assert np.array_equal(x, x2)


def test_bench_linear_stage_checks_and_reports(monkeypatch):
    """The bench's linearized-scan stage: each scan's thresholds are checked (a scan that
    found another threshold is refused), its median over the yardstick is the target's value,
    and the target is a "no more than" row of limit 165."""
    from wavecosim.cosim.app.bench import bench_linear as bl
    report = {"linearized_wall_time": 2.0, "linearized_kernel": "C",
              "linearized_executor": "serial (in this process)",
              "linearized": [{"placement": "law_on_c1", "critical": 0.0036, "delays": [0] * 501,
                              "paths": {"per delay": 4, "blocks": 497}},
                             {"placement": "law_on_c2", "critical": 0.0002, "delays": [0] * 501,
                              "paths": {"per delay": 4, "blocks": 497}},
                             {"placement": "cross", "critical": None, "delays": [0] * 501,
                              "paths": {"per delay": 4, "blocks": 497}}]}
    monkeypatch.setattr(bl, "_one_scan", lambda extra=(): report)
    lin = bl.linear_scans(2)
    assert lin["delays"] == 1503 and lin["scan_wall_s"]["median"] == 2.0
    assert lin["paths"] == {"per delay": 12, "blocks": 1491} and lin["kernel"] == "C"
    rows = []
    bl.target(lin, lambda: 0.05, lambda name, value, limit, better:
              rows.append((name, value(), limit, better)))
    (name, value, limit, better), = rows
    assert "no more than 165 compiled 2 s fig13 runs" in name and better == "lower"
    assert value == pytest.approx(40.0) and limit == 165.0
    assert "law_on_c1 3.6 ms" in bl.describe(lin)
    report["linearized"][0]["critical"] = 0.0037
    with pytest.raises(RuntimeError, match="law_on_c1"):
        bl.linear_scans(1)

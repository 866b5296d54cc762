"""The wave loop's fast linearization: each delay's components linearized with short delay
lines (`cosim.app.studies.stability.unstable_mode_count_path`, path "short lines"), the modes
counted with the system's own line lengths, the spectrum from the short Jacobian with its lines
stretched (`cosim.linearize.stretch_lines`), the next delay's rest state found by chord steps
with this one's Jacobian.

Each piece is checked against the path it replaces (every delay linearized on its own), on
the scenarios themselves: the same counts at every delay checked (Section VI, Section V with
and without a growing mode, a spatial robot), the stretched Jacobian equal to the system's
own at the same rest state, the same spectral radius and growth rate. No time is asserted.
"""

from __future__ import annotations

import numpy as np
import pytest

from wavecosim.cosim import linearize as L
from wavecosim.cosim.app.studies import stability as st
from wavecosim.cosim.app.studies.grid import clean
from wavecosim.cosim.app.studies.linear_scan import linear_scans


def _counts(scenario, extra, ns, short):
    near, out = None, []
    dt = st.resolve_parameters(st.find_scenario(scenario), extra)["dt"]
    for n in ns:
        count, near, path = st.unstable_mode_count_path(
            scenario, {**extra, "T_d": clean(n * dt)}, near=near, short=short)
        out.append((count, path))
    return out


@pytest.mark.parametrize("scenario, extra, ns", [
    ("fig13", {}, [0, 4, 60, 61, 250, 490, 500]),             # Section VI
    ("fig9", {}, [2, 10, 120, 400]),                           # Section V, M_v = 0.1
    ("fig9", {"M_v": 0.001}, [10, 60, 200]),                    # Section V, a growing mode
])
def test_short_lines_count_what_every_delay_linearized_counts(scenario, extra, ns):
    """At every delay checked the short path counts the growing modes the system's own
    linearization counts (each chained from the previous delay's rest, as a scan does); the
    delays of at most `SHORT_LINES` samples are linearized on their own."""
    fast = _counts(scenario, extra, ns, True)
    slow = _counts(scenario, extra, ns, False)
    assert [c for c, _ in fast] == [c for c, _ in slow]
    assert [p for _, p in fast] == ["per delay" if n <= st.SHORT_LINES else "short lines"
                                    for n in ns]
    assert {p for _, p in slow} == {"per delay"}
    if extra.get("M_v") == 0.001:
        assert all(c == 1 for c, _ in fast)
    if scenario == "fig13":
        assert all(c == 0 for c, _ in fast)


def test_spatial_wave_loop_short_lines_count_the_same():
    """The mobile manipulator's Section VI loop (10 joints): the same counts at 6 and 20 ms."""
    name = "mobile-manipulator-wave-no-virtual-inertia"
    fast = _counts(name, {}, [60, 200], True)
    slow = _counts(name, {}, [60, 200], False)
    assert [c for c, _ in fast] == [c for c, _ in slow] == [0, 0]
    assert [p for _, p in fast] == ["short lines"] * 2


@pytest.mark.parametrize("n", [60, 490])
def test_stretched_short_jacobian_is_the_systems_jacobian(n):
    """fig13 at 6 and 49 ms: the short system's Jacobian with its lines stretched equals the
    system's own Jacobian at the same rest state to 1e-11 of its largest entry (the same
    central differences of the same component steps); the rest carried there is at rest."""
    T = {"T_d": clean(n * 1e-4)}
    count, rest, path = st.unstable_mode_count_path("fig13", T)
    assert path == "short lines"
    A = L.stretch_lines(rest.short_jacobian, rest.short_layout, rest[1])
    with st._at_rest(st.find_scenario("fig13"), T, "target", "inprocess", None) as (phi, _):
        J = L.jacobian(phi, rest[0])
        assert np.max(np.abs(phi.advance(rest[0]) - rest[0])) <= 1e-9 * np.max(np.abs(rest[0]))
    assert A.shape == J.shape
    assert abs(A - J).max() <= 1e-11 * abs(J).max()
    assert L.unstable_modes(A, rest[1]) == L.unstable_modes(J, rest[1]) == count == 0


@pytest.mark.parametrize("scenario, extra, n", [("fig13", {}, 60), ("fig13", {}, 300),
                                                ("fig9", {"M_v": 0.001}, 60)])
def test_spectrum_from_a_scans_rest_equals_the_systems(scenario, extra, n):
    """`scenario_linearization` given a scan's nearby rest (the short path) finds the verdict,
    spectral radius, growth rate and frequency of the system linearized from its own guess.
    The wave loop's rest states are a family along its neutral mode and each path finds its
    own member: the radii agree to 1e-7 on Section VI; Section V's fast growing mode (radius
    8.65 a step) moves by 4e-5 between the two members (the system's own Jacobian at the
    short path's rest gives the short path's radius, to the 8 digits printed)."""
    dt = 1e-4
    _, near, _ = st.unstable_mode_count_path(scenario, {**extra, "T_d": clean((n - 10) * dt)})
    fast = st.scenario_linearization(scenario, {**extra, "T_d": clean(n * dt)}, near=near)
    slow = st.scenario_linearization(scenario, {**extra, "T_d": clean(n * dt)})
    assert fast.size == slow.size and fast.verdict == slow.verdict
    assert fast.rho_modes == pytest.approx(slow.rho_modes, rel=1e-7 if scenario == "fig13"
                                           else 1e-4, abs=0)
    assert fast.growth_rate == pytest.approx(slow.growth_rate, rel=1e-3, abs=1e-3)
    assert fast.frequency == pytest.approx(slow.frequency, rel=1e-3, abs=1e-2)
    assert fast.neutral_modes == slow.neutral_modes


@pytest.mark.parametrize("seed", range(3))
def test_stretch_lines_on_a_constructed_loop(seed):
    """The constructed loop of `test_linearize._slow_cluster` with lines of 40, stretched to
    47, is exactly the same loop built with lines of 47; layouts that differ otherwise are
    refused."""
    import test_linearize as tl
    A40, lay40 = tl._slow_cluster(seed, S=40)
    A47, lay47 = tl._slow_cluster(seed, S=47)
    assert abs(L.stretch_lines(A40, lay40, lay47) - A47).max() == 0.0
    with pytest.raises(ValueError):
        L.stretch_lines(A40, lay40, lay47[:-1])


def test_wave_loop_scan_counts_from_short_lines():
    """The wave loop's scan over 1-3 ms counts every delay from short lines (``reuse=False``:
    every delay linearized, the earlier path), the same counts, and says so."""
    fast, = linear_scans("fig13", [None], 0.001, 0.003)
    slow, = linear_scans("fig13", [None], 0.001, 0.003, reuse=False)
    n = len(fast.delays)
    assert fast.growing == slow.growing == [0] * n
    assert fast.paths == {"per delay": 0, "blocks": 0, "short lines": n}
    assert slow.paths == {"per delay": n, "blocks": 0}
    assert fast.describe_paths() == f"{n} of {n} delays counted from their components " \
        "linearized with short delay lines"


def test_fig13_atlas_counts_on_short_lines_and_says_so(tmp_path):
    """A 2-point fig13 atlas over 0-10 ms: each point's delay 0 linearized on its own, the
    others on short lines (the summary's ``paths``); every delay converges, as the system's
    own linearization says at each of them."""
    import warnings
    from wavecosim.cosim.app.studies.atlas import atlas, read_atlas
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        summary = atlas("fig13", ["b=5,50"], tmp_path / "a", between=(0.0, 0.01), every=50,
                        workers=0, quiet=True, plots=False)
    rows, _ = read_atlas(tmp_path / "a")
    assert summary["paths"] == {"per delay": 2, "short lines": 4}
    assert [r["stable_over"] for r in rows] == ["0.0:0.01"] * 2
    for b in (5.0, 50.0):
        assert [c for c, _ in _counts("fig13", {"b": b}, [0, 50, 100], False)] == [0, 0, 0]


def test_the_bench_atlas_line_says_how_the_delays_were_linearized():
    """The bench's atlas line names the paths of the atlas's delays when its summary has them
    (and reads as before when it does not)."""
    from wavecosim.cosim.app.bench import bench_atlas
    row = {"scenario": "fig13", "grid": list(bench_atlas.ATLAS_SAMPLE), "points": 8,
           "full_grid": list(bench_atlas.ATLAS_GRID), "full_points": 400, "between": "0:0.05",
           "command_wall_s": 9.0, "atlas_wall_s": 7.3, "start_s": 1.7, "where": "here",
           "every": 50, "full_grid_s": 366.7, "how": "extrapolated from 8 points",
           "paths": {"per delay": 8, "short lines": 80}}
    (line,) = bench_atlas.lines({"atlas": row})
    assert line.endswith("(extrapolated from 8 points); delays linearized: per delay 8, "
                         "short lines 80")
    (plain,) = bench_atlas.lines({"atlas": {**row, "paths": None}})
    assert plain.endswith("(extrapolated from 8 points)")

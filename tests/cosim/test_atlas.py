"""``wavecosim atlas``: the linearized stability over a gain grid and a delay range
(`cosim.app.studies.atlas`). The atlas agrees with the scenario's own runs on both sides of its
boundaries; the scan reports every interval (no monotonicity assumed); an interrupted atlas
resumes without scanning its finished points again; bad input is refused naming it."""

from __future__ import annotations

import csv
import json
import warnings

import pytest

from wavecosim.cosim.app.cli.cli import main
from wavecosim.cosim.app.studies.atlas import (atlas, intervals, parse_axis, read_atlas,
                                               scan_intervals)
from wavecosim.cosim.app.studies.sweep import run_point

#: law (3) on C#1 (Fig. 8): Cartesian damping diag(x, y, phi), scaled on the grid.
DD = (100.0, 100.0, 10.0)


@pytest.fixture(scope="module")
def fig8_atlas(tmp_path_factory):
    """fig8 over a scale of its damping, 2-8 ms every 10 samples then bisected."""
    out = tmp_path_factory.mktemp("atlas8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        summary = atlas("fig8", ["Dd*=0.5,1.25"], out, between=(0.002, 0.008), every=10,
                        workers=0, quiet=True)
    rows, _ = read_atlas(out)
    return out, summary, {float(r["Dd*"]): r for r in rows}


def test_the_atlas_agrees_with_the_runs_on_both_sides_of_its_boundaries(fig8_atlas,
                                                                       compiled_dir):
    """At each point, an 8 s run of the scenario (its compiled FMUs) half a millisecond below
    the critical delay the atlas found converges and one half a millisecond above does not;
    at the scenario's own 6 ms, the point the atlas says converges converges and the one it
    says grows does not (a boundary in the gain plane)."""
    out, summary, rows = fig8_atlas
    assert summary["points"] == summary["rows"] == 2 and summary["failed"] == 0
    # less damping takes more delay (law (3) on C#1: 3.6 ms with the scenario's own gains)
    assert float(rows[0.5]["critical_delay"]) == pytest.approx(0.0064, abs=1.5e-4)
    assert float(rows[1.25]["critical_delay"]) == pytest.approx(0.0029, abs=1.5e-4)
    assert rows[0.5]["own_verdict"] == "converges" and float(rows[0.5]["growth_rate"]) < -1
    assert rows[1.25]["own_verdict"] == "diverges" and float(rows[1.25]["growth_rate"]) > 10
    for scale, r in rows.items():
        dd = tuple(scale * x for x in DD)
        c = float(r["critical_delay"])
        lo, hi = round(c - 0.0005, 6), round(c + 0.0005, 6)
        spans = [tuple(map(float, s.split(":"))) for s in r["stable_over"].split(";")]
        assert len(spans) == 1 and spans[0][0] == 0.002
        assert spans[0][1] == pytest.approx(c - 1e-4, abs=1e-9)     # to one sample
        assert run_point("fig8", {"Dd": dd, "T_d": lo, "stop": 8.0},
                         compiled_dir)["verdict"] == "converged", (scale, lo)
        assert run_point("fig8", {"Dd": dd, "T_d": hi, "stop": 8.0},
                         compiled_dir)["verdict"] != "converged", (scale, hi)
        own = run_point("fig8", {"Dd": dd, "T_d": 0.006, "stop": 8.0}, compiled_dir)
        assert (own["verdict"] == "converged") == (r["own_verdict"] == "converges"), scale
    assert {p.rsplit("/", 1)[-1] for p in summary["plots"]} == {
        "atlas_critical_delay.png", "atlas_growth_rate.png"}


def test_the_scan_reports_every_interval_of_a_non_monotonic_count():
    """A count that switches four times (converges, grows, converges again, grows): the coarse
    samples every 7 then bisection find both intervals of convergence, each end to one sample,
    linearizing far fewer samples than all; a change between two coarse samples into a third
    verdict (a sample not linearized) has both its changes found."""
    truth = lambda n: 0 if n < 23 or 41 <= n < 66 else 2
    calls = []
    def count(n):
        calls.append(n)
        return truth(n)
    seen = scan_intervals(count, 0, 100, 7)
    spans = intervals({n: c for n, c in seen.items()})
    assert spans == [(0, 22), (41, 65)]
    assert intervals(seen, stable=False) == [(23, 40), (66, 100)]
    assert len(set(calls)) == len(calls) < 35          # 16 coarse + about 3 per change
    # every sample: the same intervals
    assert intervals(scan_intervals(truth, 0, 100, 1)) == spans
    # a failed linearization (None) between a converging and a growing coarse sample
    odd = lambda n: None if n == 10 else (0 if n < 10 else 1)
    seen = scan_intervals(odd, 0, 20, 7)
    assert seen[9] == 0 and seen[10] is None and seen[11] == 1
    assert intervals(seen) == [(0, 9)] and intervals(seen, stable=False) == [(11, 20)]


def test_an_interrupted_atlas_resumes_without_scanning_its_finished_points(tmp_path):
    """Ctrl-C after the first point keeps its row; ``resume`` scans only the two others and
    gives the rows a run in one go gives; without ``resume`` the folder is refused, and a
    resume with other settings too."""
    axes, between = ["Kd*=0.5,1,2"], (0.003, 0.004)
    kw = dict(between=between, every=5, workers=0, quiet=True, plots=False)

    def stop(row):
        raise KeyboardInterrupt
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        with pytest.raises(KeyboardInterrupt):
            atlas("fig8", axes, tmp_path, on_row=stop, **kw)
        first = list(csv.DictReader(open(tmp_path / "atlas.csv")))
        assert [r["Kd*"] for r in first] == ["0.5"]
        assert json.loads((tmp_path / "atlas.json").read_text())["interrupted"] is True
        with pytest.raises(Exception, match="--resume"):
            atlas("fig8", axes, tmp_path, **kw)
        with pytest.raises(Exception, match="between"):
            atlas("fig8", axes, tmp_path, resume=True, **{**kw, "between": (0.003, 0.005)})
        scanned = []
        summary = atlas("fig8", axes, tmp_path, resume=True, on_row=scanned.append, **kw)
    assert [r["Kd*"] for r in scanned] == [1.0, 2.0]
    assert summary["skipped"] == 1 and summary["run"] == 2 and summary["rows"] == 3
    rows = list(csv.DictReader(open(tmp_path / "atlas.csv")))
    assert rows[0] == first[0]                       # kept as it was
    assert [float(r["Kd*"]) for r in rows] == [0.5, 1.0, 2.0]
    # law (3) on C#1 with its own gains: converges at 3.5 ms, a growing mode from 3.6 ms
    assert float(rows[1]["critical_delay"]) == pytest.approx(0.0036, abs=1e-9)
    assert rows[1]["stable_over"] == "0.003:0.0035"
    assert len(json.loads((tmp_path / "atlas.json").read_text())["samples"]) == 3


@pytest.mark.parametrize("argv, says", [
    (["--grid", "bb=5:50:3"], "bb"),                       # unknown parameter
    (["--grid", "b=5:50"], "start:stop:count"),            # a range without a count
    (["--grid", "b=-5:50:3"], "b"),                        # a value the scenario refuses
    (["--grid", "T_d=0:0.01:3"], "T_d"),                   # the scanned delay
    (["--grid", "b[0]=5,10"], "not a vector"),             # a component of a scalar
    (["--grid", "b=5,10", "--between", "0.01:0.005"], "--between"),   # lo > hi
])
def test_bad_input_is_refused_naming_it(capsys, tmp_path, argv, says):
    """Exit status 2 and one line on stderr naming the offending parameter or option; nothing
    scanned, no atlas.csv."""
    code = main(["atlas", "fig13", *argv, "--out", str(tmp_path / "a"), "--workers", "0"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert says in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "a" / "atlas.csv").exists()


def test_axes_parse_scales_and_components():
    """``NAME*`` scales the scenario's vector, ``NAME[i]`` sets one component."""
    a = parse_axis("Kd*=0.5:2:4")
    assert (a.parameter, a.mode, a.values) == ("Kd", "scale", [0.5, 1.0, 1.5, 2.0])
    assert a.override(0.5, (1000.0, 1000.0, 100.0)) == (500.0, 500.0, 50.0)
    c = parse_axis("Dd[2]=1,20")
    assert (c.parameter, c.mode, c.index) == ("Dd", "component", 2)
    assert c.override(20, (100.0, 100.0, 10.0)) == (100.0, 100.0, 20)
    with pytest.raises(ValueError, match="Kd\\*=0.5:2"):
        parse_axis("Kd*=0.5:2")


def test_the_bench_row_is_the_full_grid_over_the_compiled_run():
    """The bench's atlas target: the full grid's time (measured, or extrapolated from the
    sample: the command's start plus the atlas's own time scaled by the points) over the
    compiled 2 s Fig. 13 run's median, at most 4000; its line says which."""
    from wavecosim.cosim.app.bench import bench_atlas
    row = {"scenario": "fig13", "grid": list(bench_atlas.ATLAS_SAMPLE), "points": 8,
           "full_grid": list(bench_atlas.ATLAS_GRID), "full_points": 400, "between": "0:0.05",
           "command_wall_s": 12.0, "atlas_wall_s": 10.0, "start_s": 2.0, "where": "here",
           "every": 50, "full_grid_s": 2.0 + 10.0 * 400 / 8, "how": "extrapolated from 8 points"}
    found = []
    bench_atlas.targets(row, {"ours-compiled": {"median_s": 0.1}},
                        lambda name, value, limit, better: found.append(
                            (name, value(), limit, better)))
    ((name, value, limit, better),) = found
    assert value == pytest.approx(5020.0) and limit == 4000.0 and better == "lower"
    assert "extrapolated from 8 points" in name and "b=5:50:20 x K=300:3000:20" in name
    (line,) = bench_atlas.lines({"atlas": row})
    assert "the 400-point grid 502 s (extrapolated from 8 points)" in line
    assert bench_atlas._points(bench_atlas.ATLAS_GRID) == 400


def test_the_report_section_shows_each_atlas_with_its_maps(tmp_path):
    """`atlas_report.atlas_section` (here one small atlas): the section's heading, its maps
    (embedded as PNG data, each the file written beside the report), the CSV and its
    numbers."""
    from wavecosim.cosim.app.report.atlas_report import ATLASES, atlas_section
    spec = dict(ATLASES["law-on-c1"], small=["Kd*=1,2"], between=(0.003, 0.004), every=5)
    text = atlas_section(tmp_path, workers=0, which={"law-on-c1": spec})
    assert text.startswith("<h2>Stability atlas</h2>") and "Law (3) on C#1" in text
    import base64
    for png in ("atlas_critical_delay.png", "atlas_growth_rate.png"):
        data = (tmp_path / "atlas" / "law-on-c1" / png).read_bytes()
        assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"
        assert f'src="data:image/png;base64,{base64.b64encode(data).decode()}"' in text
    assert "2 points (Kd*=1,2)" in text and "critical delay 3.5 ms to 3.6 ms" in text

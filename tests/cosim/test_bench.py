"""The benchmark runs end to end at a small size and every engine's result agrees with ours,
as do the sweep's rows on the two flavours of FMUs (no timing is asserted: the benchmark
reports, the tests check correctness)."""

import json

import pytest

from wavecosim.cosim.app.bench import ENGINES, TOLERANCE, format_report, run_benchmark
from wavecosim.cosim.app.bench_sweep import SWEEP_FLAVOURS, SWEEP_TOLERANCE, sweep_agreement

#: The sweep stage at test size: 2 x 2 points, 0.05 s each, still on a 2-worker Dask cluster.
SMALL_SWEEP = (["b=5:50:2", "K=300:3000:2"], 0.05)


def test_benchmark_end_to_end_small(tmp_path, fmu_dir):
    """0.05 s simulated, one run per engine: all ten engines (five, four of them again on the
    compiled FMUs, and the plain C master c_cosim.c on those as the floor) ran in their own
    process, their results agree with ours within each engine's stated tolerance (in-process
    identical), ours ran in the compiled loop on either flavour of FMU and in the Python loop
    in process, the JSON holds the table and the targets, and the printed table names every
    engine. The sweep stage (a 4-point grid) ran on both flavours, their rows agreed point by
    point (or run_benchmark would have raised), the sweep's target row follows the others and
    the printed report has the sweep's lines."""
    out = tmp_path / "bench.json"
    report = run_benchmark(stop=0.05, repeat=1, fmu_dir=str(fmu_dir), out=str(out),
                           long_run=False, quiet=True, sweep_grid=SMALL_SWEEP)
    assert set(report["engines"]) == set(ENGINES)
    for engine, agreement in report["agreement"].items():
        tol_qv, tol_x = TOLERANCE[engine]
        assert agreement["max_abs_diff_qv"] <= tol_qv and agreement["max_abs_diff_x"] <= tol_x
    assert report["agreement"]["ours-inprocess"]["max_abs_diff_qv"] == 0.0
    assert report["agreement"]["ours-compiled"]["max_abs_diff_qv"] == 0.0   # bit for bit
    loops = {e: report["engines"][e].get("loop") for e in ("ours-fmu", "ours-compiled",
                                                           "ours-inprocess")}
    assert loops == {"ours-fmu": "compiled", "ours-compiled": "compiled",
                     "ours-inprocess": "python"}
    for row in report["engines"].values():
        assert row["median_s"] > 0 and row["peak_rss_mb"] > 10
    saved = json.loads(out.read_text())
    assert saved["steps"] == 500 and len(saved["targets"]) == 11
    text = format_report(report)
    assert all(engine in text for engine in ENGINES)

    sweep = saved["sweep"]
    assert (sweep["grid"], sweep["stop"]) == tuple(SMALL_SWEEP)
    assert sweep["points"] == 4
    assert all(sweep["flavours"][f]["where"] == "serial (in this process)"   # milliseconds a point
               for f in ("python", "compiled"))
    assert set(sweep["flavours"]) == set(SWEEP_FLAVOURS)
    python, compiled = (sweep["flavours"][f] for f in ("python", "compiled"))
    assert python["verdicts"] == compiled["verdicts"]                # checked point by point
    assert sum(python["verdicts"].values()) == 4 and python["verdicts"]["failed"] == 0
    assert 0.0 <= sweep["agreement"]["max_abs_diff"] <= SWEEP_TOLERANCE
    for flavour in (python, compiled):
        for times in ("sweep_wall_s", "command_wall_s", "work_s"):
            assert flavour[times]["median"] > 0
    target = saved["targets"][-1]
    assert target["target"].startswith("4-point sweep (fig13 b x K, stop 0.05 s, default executor)")
    assert target["limit"] == 10.0
    assert "sweep, 4 points" in text and "compiled FMUs" in text and "python FMUs" in text


def _rows():
    """Two sweep rows as `sweep.read_rows` gives them (text, empty cells for None)."""
    base = {"status": "complete", "stable": "False", "verdict": "not-converged",
            "trend": "decaying", "envelope_rate": "-11.66", "t_end": "0.5", "settling_time_x": "",
            "overshoot_x": "", "peak_abs_y": "", "steady_state_x": "", "steady_state_y": "",
            "steady_state_phi": "", "min_channel_energy": "0.0031", "wall_time": "0.4",
            "error": ""}
    return [{"b": "5.0", "K": "300.0", **base}, {"b": "5.0", "K": "600.0", **base}]


def test_sweep_agreement_refuses_a_disagreement():
    """Equal rows agree (empty on both sides counts as equal; wall_time is not compared); one
    verdict, one value off by 1e-6, a value on one side only or another point each raise,
    naming the point and the column."""
    rows = _rows()
    other = _rows()
    other[0]["wall_time"] = "9.9"
    assert sweep_agreement(rows, other) == 0.0
    other[1]["envelope_rate"] = repr(-11.66 + 1e-12)
    assert 0.0 < sweep_agreement(rows, other) <= SWEEP_TOLERANCE

    other = _rows()
    other[1]["verdict"] = "converged"
    with pytest.raises(RuntimeError, match=r"K=600.0: verdict 'not-converged'"):
        sweep_agreement(rows, other)
    other = _rows()
    other[1]["min_channel_energy"] = repr(0.0031 + 1e-6)
    with pytest.raises(RuntimeError, match=r"b=5.0, K=600.0: min_channel_energy"):
        sweep_agreement(rows, other)
    other = _rows()
    other[0]["overshoot_x"] = "0.01"
    with pytest.raises(RuntimeError, match=r"K=300.0: overshoot_x empty with the Python"):
        sweep_agreement(rows, other)
    other = _rows()
    other[1]["K"] = "900.0"
    with pytest.raises(RuntimeError, match=r"point b=5.0, K=600.0 .* b=5.0, K=900.0"):
        sweep_agreement(rows, other)
    with pytest.raises(RuntimeError, match=r"2 rows with the Python FMUs, 1 with"):
        sweep_agreement(rows, other[:1])

"""The benchmark runs end to end at a small size and every engine's result agrees with ours
(no timing is asserted: the benchmark reports, the tests check correctness)."""

import json

from wavecosim.cosim.app.bench import ENGINES, TOLERANCE, format_report, run_benchmark


def test_benchmark_end_to_end_small(tmp_path, fmu_dir):
    """0.05 s simulated, one run per engine: all ten engines (five, four of them again on the
    compiled FMUs, and the plain C master c_cosim.c on those as the floor) ran in their own
    process, their results agree with ours within each engine's stated tolerance (in-process
    identical), ours ran in the compiled loop on either flavour of FMU and in the Python loop
    in process, the JSON holds the table and the targets, and the printed table names every
    engine."""
    out = tmp_path / "bench.json"
    report = run_benchmark(stop=0.05, repeat=1, fmu_dir=str(fmu_dir), out=str(out),
                           long_run=False, quiet=True)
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
    assert saved["steps"] == 500 and len(saved["targets"]) == 10
    text = format_report(report)
    assert all(engine in text for engine in ENGINES)

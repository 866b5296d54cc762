"""The benchmark runs end to end at a small size and every engine's result agrees with ours,
as do the sweep's rows on the two flavours of FMUs (no timing is asserted: the benchmark
reports, the tests check correctness)."""

import json

import pytest

from wavecosim.cosim.app.bench import bench_spatial
from wavecosim.cosim.app.bench.bench import ENGINES, TOLERANCE, format_report
from wavecosim.cosim.app.bench.bench_sweep import SWEEP_FLAVOURS, SWEEP_TOLERANCE, sweep_agreement

#: The sweep stage at test size: 2 x 2 points, 0.05 s each, still on a 2-worker Dask cluster.
SMALL_SWEEP = (["b=5:50:2", "K=300:3000:2"], 0.05)


def test_bench_command_end_to_end_small(tmp_path, fmu_dir, monkeypatch, capsys):
    """``wavecosim bench --stop 0.05 --repeat 1 --skip-long --fmus DIR --out bench.json
    --quiet`` with the sweep stage at test size (`SMALL_SWEEP` in place of the README's 100
    points): all ten engines (five, four of them again on the compiled FMUs, and the plain C
    master c_cosim.c on those as the floor) ran in their own process, their results agree with
    ours within each engine's stated tolerance (in-process identical), ours ran in the compiled
    loop on either flavour of FMU and in Python steps in blocks in process; the sweep ran on both
    flavours and their rows agreed point by point (or the command would have failed).

    No time is asserted against a threshold; the report must be consistent with itself: with
    one run each, min = median = max; each real-time factor is the simulated 0.05 s over its
    median and each ratio its median over ours-fmu's (1 for ours); the steps alone take no
    longer than the whole run they are part of (likewise a sweep's own wall time within its
    command's, and, run serially, its points' work within the sweep); every target's value is
    the ratio of the table's medians it names and "met" says whether it is within its limit;
    each engine's peak memory is reported (measured by its worker process; no bound on it is
    asserted either: a bare interpreter importing numpy peaks within 2 % of a worker). The
    JSON file is the printed report's source: the printed table
    shows each engine's median as the file has it, and one MET/MISS line per target.

    The spatial section (the mobile manipulator's Section VI, here 0.05 s, on each flavour's
    FMUs, and the MuJoCo calls its steps need, alone) has its three rows, the two flavours'
    results were identical, its real-time factors and the ratio of the compiled step loop to
    the calls alone are those of its medians, and its three targets their values."""
    import wavecosim.cosim.app.bench.bench as bench
    from wavecosim.cosim.app.cli.cli import main
    monkeypatch.setattr(bench, "SWEEP_GRID", SMALL_SWEEP[0])
    monkeypatch.setattr(bench, "SWEEP_STOP", SMALL_SWEEP[1])
    monkeypatch.setattr(bench_spatial, "STOP", 0.05)
    monkeypatch.setenv("WAVECOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "bench.json"
    assert main(["bench", "--stop", "0.05", "--repeat", "1", "--skip-long", "--skip-linear",
                 "--skip-cli",
                 "--fmus", str(fmu_dir), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr()
    assert printed.err == ""                                        # --quiet: no progress lines
    report = json.loads(out.read_text())
    assert report["simulated_s"] == 0.05 and report["steps"] == 500 and report["repeat"] == 1
    assert set(report["engines"]) == set(ENGINES) and report["long_run"] is None
    for engine, agreement in report["agreement"].items():
        tol_qv, tol_x = TOLERANCE[engine]
        assert agreement["max_abs_diff_qv"] <= tol_qv and agreement["max_abs_diff_x"] <= tol_x
    assert report["agreement"]["ours-inprocess"]["max_abs_diff_qv"] == 0.0
    assert report["agreement"]["ours-compiled"]["max_abs_diff_qv"] == 0.0   # bit for bit
    loops = {e: report["engines"][e].get("loop") for e in ("ours-fmu", "ours-compiled",
                                                           "ours-inprocess")}
    assert loops == {"ours-fmu": "compiled", "ours-compiled": "compiled",
                     "ours-inprocess": "blocks"}

    table = report["engines"]
    ours = table["ours-fmu"]["median_s"]
    lines = printed.out.splitlines()
    for engine, row in table.items():
        assert row["min_s"] == row["median_s"] == row["max_s"]
        assert row["real_time_factor"] == pytest.approx(0.05 / row["median_s"], rel=1e-12)
        assert row["ratio_to_reference"] == pytest.approx(row["median_s"] / ours, rel=1e-12)
        if "steps_median_s" in row:
            assert row["steps_median_s"] <= row["median_s"]
        assert isinstance(row["peak_rss_mb"], float)
        (line,) = [x for x in lines if x.split()[:1] == [engine]]
        assert f"{row['median_s']:.3f} [{row['min_s']:.3f}-{row['max_s']:.3f}]" in line
    assert table["ours-fmu"]["ratio_to_reference"] == 1.0
    assert {"ours-fmu", "ours-inprocess", "ours-compiled", "c-floor-compiled"} <= {
        e for e, row in table.items() if "steps_median_s" in row}

    targets = {t["target"]: t for t in report["targets"]}
    assert len(report["targets"]) == 14          # no long run: its two targets left out
    ratios = {"ours-fmu at least 3x faster than libcosim": table["libcosim"]["median_s"] / ours,
              "ours-fmu at least 1.5x faster than fmpy.ssp": table["fmpy.ssp"]["median_s"] / ours,
              "ours-fmu no more than 1.25x the raw-FMI floor": ours / table["raw-fmi"]["median_s"],
              "real-time factor of the FMU run at least 2": table["ours-fmu"]["real_time_factor"]}
    for name, value in ratios.items():
        assert targets[name]["value"] == pytest.approx(value, rel=1e-12), name
    for t in report["targets"]:
        lower = "no more than" in t["target"]         # else "at least" (or "the same" as one)
        assert t["met"] == (t["value"] <= t["limit"] if lower else t["value"] >= t["limit"]), t
    assert sum(x.startswith(("MET ", "MISS ")) for x in lines) == len(report["targets"])

    sweep = report["sweep"]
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
            assert flavour[times]["min"] == flavour[times]["median"] == flavour[times]["max"]
        assert flavour["work_s"]["median"] <= flavour["sweep_wall_s"]["median"] \
            <= flavour["command_wall_s"]["median"]
    spatial = report["spatial"]
    assert (spatial["simulated_s"], spatial["steps"]) == (0.05, 500)
    assert set(spatial["engines"]) == set(bench_spatial.ENGINES) and spatial["flavours_identical"]
    rows = spatial["engines"]
    for row in rows.values():
        assert row["min_s"] == row["median_s"] == row["max_s"]
        assert row["real_time_factor"] == pytest.approx(0.05 / row["median_s"], rel=1e-12)
        assert row["steps_median_s"] <= row["median_s"]
    assert spatial["compiled_steps_to_floor"] == pytest.approx(
        rows["spatial-compiled"]["steps_median_s"] / rows["spatial-mujoco"]["median_s"], rel=1e-12)
    assert [t["value"] for t in report["targets"][-3:]] == [
        rows["spatial-compiled"]["real_time_factor"], spatial["compiled_steps_to_floor"],
        rows["spatial-python"]["real_time_factor"]]
    assert "spatial: mobile-manipulator-wave-no-virtual-inertia, 0.05 s simulated" in printed.out
    target = report["targets"][-4]
    assert target["target"].startswith("4-point sweep (fig13 b x K, stop 0.05 s, default executor)")
    assert target["limit"] == 10.0
    assert target["value"] == pytest.approx(python["sweep_wall_s"]["median"]
                                            / compiled["sweep_wall_s"]["median"], rel=1e-12)
    assert "sweep, 4 points" in printed.out and "compiled FMUs" in printed.out
    assert "python FMUs" in printed.out
    assert printed.out.rstrip("\n") == format_report(report)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench.json", "cache"]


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


def test_bench_of_one_flavour_runs_its_engines_and_targets_only(tmp_path, monkeypatch):
    """``wavecosim bench --flavour compiled`` (0.05 s, one run each): exactly the engines on the
    compiled FMUs and the in-process run; their ratios and agreement against ours-compiled (1.0
    for it; the in-process run bit for bit); only the targets among those engines (three, and
    the spatial section's two on the compiled FMUs: its Python FMUs are left out); no sweep and
    no long run (they compare or use both flavours)."""
    from wavecosim.cosim.app.cli.cli import main
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(bench_spatial, "STOP", 0.05)
    out = tmp_path / "bench.json"
    assert main(["bench", "--flavour", "compiled", "--stop", "0.05", "--repeat", "1",
                 "--skip-linear", "--skip-cli", "--out", str(out), "--quiet"]) == 0
    report = json.loads(out.read_text())
    assert list(report["engines"]) == ["ours-inprocess", "ours-compiled", "libcosim-compiled",
                                       "fmpy.ssp-compiled", "raw-fmi-compiled",
                                       "c-floor-compiled"]
    assert (report["flavour"], report["reference"]) == ("compiled", "ours-compiled")
    assert report["engines"]["ours-compiled"]["ratio_to_reference"] == 1.0
    assert report["agreement"]["ours-inprocess"]["max_abs_diff_qv"] == 0.0
    assert set(report["agreement"]) == {"ours-inprocess", "libcosim-compiled",
                                        "fmpy.ssp-compiled"}
    assert [t["target"] for t in report["targets"]] == [
        "ours-compiled at least 3x faster than libcosim on the compiled FMUs",
        "ours-compiled at least 3x faster than fmpy.ssp on the compiled FMUs",
        "ours-compiled's step loop (recording every output, derived signals, observers) no "
        "more than 1.5x c_cosim.c's (the same FMI calls and delay lines, nothing else)",
        ("the mobile manipulator's Section VI with compiled FMUs at least 3x faster than real "
         "time (whole runs)"),
        ("its compiled step loop no more than 2x the MuJoCo calls its steps need, timed alone "
         "(4 forward dynamics, C#1's gravity and Jacobian)")]
    assert list(report["spatial"]["engines"]) == ["spatial-compiled", "spatial-mujoco"]
    assert report["sweep"] is None and report["long_run"] is None

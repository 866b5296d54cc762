"""Parameter sweeps and the critical-delay search (cosim/app: grid, executors, sweep, maps,
critical_delay, sweep_commands).

Every sweep here runs fig13 (Section VI) for 0.1 s: long enough for the step to move the tip
(about 6 cm of the 10 cm) and for the channel to store energy, short enough to keep the file
fast. The critical-delay tests use the scenarios' own stop times where the claim needs them.
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wavecosim.cosim.app.studies import grid
from wavecosim.cosim.app.studies import sweep as sw
from wavecosim.cosim.app.cli.cli import main
from wavecosim.cosim.app.studies.critical_delay import critical_delay
from wavecosim.cosim.app.studies.maps import PLOTTED
from wavecosim.cosim.app.system.scenarios import build
from wavecosim.cosim.errors import ConfigurationError
from wavecosim.fmus.build import FMUS
from wavecosim.parameters import ParameterError, whole_multiple

DASK = Path(sys.executable).with_name("dask")
AXES = [("b", [5, 20]), ("T_d", [0.002, 0.006])]
FIXED = {"stop": 0.1}


def _csv(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _comparable(rows):
    """Rows without the one column that may differ between two runs of a point."""
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


@pytest.fixture(scope="module")
def serial(tmp_path_factory, fmu_dir):
    """The 2x2 sweep run serially once: (summary, rows of sweep.csv)."""
    out = tmp_path_factory.mktemp("serial")
    summary = sw.sweep("fig13", AXES, out, fixed=FIXED, workers=0, fmu_dir=fmu_dir, quiet=True)
    return summary, _csv(out / "sweep.csv")


@pytest.fixture
def worker_tmp(tmp_path, monkeypatch):
    """A TMPDIR for worker processes (their local FMU copies land there, not in /tmp)."""
    folder = tmp_path / "worker-tmp"
    folder.mkdir()
    monkeypatch.setenv("TMPDIR", str(folder))
    return folder


def test_parse_grid_lists_ranges_and_errors():
    """Comma lists keep ints, floats and words; start:stop:count is an inclusive linspace
    without float noise that remembers its range; malformed specs are refused naming the spec."""
    assert grid.parse_grid("b=5,10,20") == ("b", [5, 10, 20])
    assert grid.parse_grid("placement=cross, law_on_c1") == ("placement", ["cross", "law_on_c1"])
    name, values = grid.parse_grid("T_d=0:0.02:11")
    assert name == "T_d" and len(values) == 11
    assert values[0] == 0.0 and values[3] == 0.006 and values[-1] == 0.02
    assert (values.start, values.stop, values.count, values.spec()) == (0.0, 0.02, 11,
                                                                         "0:0.02:11")
    assert grid.parse_grid("M_v=0.5:0.5:1") == ("M_v", [0.5])
    for bad in ("b", "b=", "=1,2", "b=1,,2", "T_d=0:1", "T_d=0:1:x", "T_d=0:1:1", "b=1,1.0"):
        with pytest.raises(ValueError, match="--grid"):
            grid.parse_grid(bad)


def test_fitting_counts_are_the_nearest_whole_sample_ranges():
    """0.002:0.02 is 180 samples of 0.1 ms apart: every point is whole exactly when count - 1
    divides 180, so around 12 the counts 11 (1.8 ms apart) and 13 (1.5 ms) fit; with dt also
    0.2 ms (90 samples), 11 and 16; none fits when an end is not whole."""
    assert grid.fitting_counts(0.002, 0.02, 12, [1e-4]) == [11, 13]
    assert grid.fitting_counts(0.002, 0.02, 12, [1e-4, 2e-4]) == [11, 16]
    assert grid.fitting_counts(0.0, 0.0002, 5, [1e-4]) == [3]      # nothing above 3 fits
    assert grid.fitting_counts(0.00205, 0.02, 12, [1e-4]) == []
    for count in (11, 13, 19):
        _, values = grid.parse_grid(f"T_d=0.002:0.02:{count}")
        assert all(whole_multiple(v, 1e-4)[0] is not None for v in values)


def test_serial_sweep_rows_summary_and_heatmaps(serial, tmp_path):
    """The serial 2x2 sweep writes 4 complete rows in grid order (b outer, T_d inner), each
    not converged (0.1 s is still settling: no step-response metrics, stable False) with a
    passive channel, a summary with the counts of each verdict, the verdict map and one heat
    map per metric."""
    summary, rows = serial
    assert list(rows[0])[:8] == ["b", "T_d", "status", "stable", "verdict", "trend",
                                 "envelope_rate", "t_end"]
    assert [(r["b"], r["T_d"]) for r in rows] == [("5", "0.002"), ("5", "0.006"),
                                                  ("20", "0.002"), ("20", "0.006")]
    assert [(r["status"], r["stable"], r["verdict"]) for r in rows] == \
        [("complete", "False", "not-converged")] * 4
    for r in rows:
        assert float(r["t_end"]) == pytest.approx(0.1)
        assert r["trend"] in ("decaying", "sustained", "growing") and r["envelope_rate"] != ""
        assert 0.0 < float(r["min_channel_energy"]) < 0.01      # J, passive channel
        assert r["settling_time_x"] == r["steady_state_x"] == r["peak_abs_y"] == ""
        assert r["error"] == ""
    assert (summary["points"], summary["stable"], summary["converged"],
            summary["not_converged"], summary["diverged"], summary["failed"]) == \
        (4, 0, 0, 4, 0, 0)
    assert summary["where"].startswith("serial")
    on_disk = json.loads(Path(summary["csv"]).with_name("summary.json").read_text())
    assert on_disk["state"] == "finished" and on_disk["rows"] == 4
    pngs = sorted(Path(p).name for p in summary["plots"])
    assert pngs == sorted(f"heatmap_{m}.png" for m in ("verdict", *PLOTTED))
    assert all(Path(p).stat().st_size > 5000 for p in summary["plots"])


def test_sweep_of_mixed_verdicts_and_its_maps(tmp_path, fmu_dir):
    """Law (3) on C#1 for 1 s at 3, 4 and 6 ms: converged (settles in 0.374 s, the row has
    its metrics), not converged (a sustained oscillation: no metrics), diverged (a limit
    tripped before 0.5 s); the verdict map shows the three colours, each on about a third of
    its strip, and the metric plots shade the two points that did not converge."""
    from matplotlib.image import imread
    from wavecosim.cosim.app.studies.maps import VERDICT_COLOURS
    out = tmp_path / "out"
    summary = sw.sweep("fig8", [("T_d", [0.003, 0.004, 0.006])], out, fixed={"stop": 1.0},
                       workers=0, fmu_dir=fmu_dir, quiet=True)
    rows = _csv(out / "sweep.csv")
    assert [(r["status"], r["stable"], r["verdict"]) for r in rows] == [
        ("complete", "True", "converged"), ("complete", "False", "not-converged"),
        ("unstable", "False", "diverged")]
    assert float(rows[0]["settling_time_x"]) == pytest.approx(0.374, abs=0.002)
    assert abs(float(rows[0]["steady_state_x"])) < 1e-4
    assert rows[1]["settling_time_x"] == rows[1]["steady_state_y"] == ""
    assert float(rows[2]["t_end"]) < 0.5 and rows[2]["peak_abs_y"] == ""
    assert (summary["converged"], summary["not_converged"], summary["diverged"],
            summary["stable"], summary["unstable"]) == (1, 1, 1, 1, 1)
    image = imread(out / "line_verdict.png")[..., :3]
    for verdict in ("converged", "not-converged", "diverged"):
        rgb = [int(VERDICT_COLOURS[verdict][i:i + 2], 16) / 255 for i in (1, 3, 5)]
        share = (abs(image - rgb).max(axis=-1) < 0.02).mean()
        assert 0.1 < share < 0.3, verdict      # a third of a strip that fills ~2/3 of the figure
    assert {Path(p).name for p in summary["plots"]} == {
        f"line_{m}.png" for m in ("verdict", "settling_time_x", "overshoot_x", "peak_abs_y",
                                  "steady_state_y")}


def test_local_cluster_equals_serial(serial, tmp_path, fmu_dir, worker_tmp):
    """On a local cluster of 2 worker processes the sweep gives the serial rows, column for
    column (wall_time aside), and each worker machine got the FMUs as bytes in its own temp."""
    summary = sw.sweep("fig13", AXES, tmp_path / "out", fixed=FIXED, workers=2,
                       fmu_dir=fmu_dir, quiet=True, plots=False)
    assert summary["where"] == "local Dask cluster (2 worker processes)"
    assert _comparable(_csv(tmp_path / "out" / "sweep.csv")) == _comparable(serial[1])
    copies = list(worker_tmp.glob("wavecosim-fmus-*"))
    assert len(copies) == 1 and len(list(copies[0].glob("*.fmu"))) == len(FMUS)


_RUN_POINTS = sw.run_points


def _taking(seconds):
    """A stand-in for `sw.run_points` (in this process: the rows of the probe, and of a
    cluster as they come back) whose rows report the wall time ``seconds`` (a number, or a
    function of the point) instead of their own: the probe's inputs are then the test's, not
    the machine's speed."""
    def run_points(executor, calls):
        for tag, row in _RUN_POINTS(executor, calls):
            point = {k: row[k] for k in ("b", "T_d")}
            yield tag, {**row, "wall_time": seconds(point) if callable(seconds) else seconds}
    return run_points


def test_default_executor_runs_short_sweeps_here_and_long_ones_on_a_cluster(
        serial, tmp_path, fmu_dir, worker_tmp, monkeypatch):
    """Neither workers nor scheduler: the first points run here and decide, from known inputs
    (every point reported as taking a fixed time, `_taking`; 2 cores; a cluster costing 1 s
    to start and stop, on which a point takes as long as here): no time limit on the probe, so
    3 probe points and 1 point left. Points of 0.5 s: that point takes 0.5 s here, 1 + 0.5/2 =
    1.25 s on a cluster: serial, the summary saying so in those numbers; rows equal to the
    serial ones. Points of 10 s: 10 s here, 1 + 10/2 = 6 s on a cluster: the point left goes
    to a local cluster of 2 workers (one per core), every point once, the same rows. On one
    core it stays here even with a cluster that costs nothing. Ctrl-C among the first points
    keeps them and starts no cluster; a probe with no time at all stops after one point."""
    monkeypatch.setattr(sw, "PROBE_SECONDS", math.inf)
    monkeypatch.setattr(sw, "DASK_COST_S", 1.0)
    monkeypatch.setattr(sw, "DASK_EFFICIENCY", 1.0)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(sw, "run_points", _taking(0.5))
    out = tmp_path / "short"
    summary = sw.sweep("fig13", AXES, out, fixed=FIXED, fmu_dir=fmu_dir, quiet=True, plots=False)
    choice = summary["executor_choice"]
    assert choice == {"probe_points": 3, "point_s": 0.5, "left": 1, "cores": 2,
                      "estimate_here_s": pytest.approx(0.5, rel=1e-12),
                      "estimate_dask_s": pytest.approx(1.25, rel=1e-12), "chosen": "serial"}
    assert summary["where"] == ("serial (in this process): a point takes 500 ms, the 1 left "
                                "about 0.5 s here, 1.25 s on a local Dask cluster of 2 workers "
                                "(its start and stop included); --workers N to use one")
    assert _comparable(_csv(out / "sweep.csv")) == _comparable(serial[1])

    monkeypatch.setattr(sw, "run_points", _taking(10.0))
    out = tmp_path / "long"
    summary = sw.sweep("fig13", AXES, out, fixed=FIXED, fmu_dir=fmu_dir, quiet=True, plots=False)
    choice = summary["executor_choice"]
    assert (choice["chosen"], choice["point_s"], choice["left"]) == ("dask", 10.0, 1)
    assert (choice["estimate_here_s"], choice["estimate_dask_s"]) == \
        pytest.approx((10.0, 6.0), rel=1e-12)
    assert summary["where"] == "local Dask cluster (2 worker processes)"
    assert summary["run"] == 4 and _comparable(_csv(out / "sweep.csv")) == _comparable(serial[1])

    def interrupt(row):
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):     # Ctrl-C among the first points: kept, no cluster
        sw.sweep("fig13", AXES, tmp_path / "cut", fixed=FIXED, fmu_dir=fmu_dir, quiet=True,
                 plots=False, on_row=interrupt)
    cut = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert (cut["state"], cut["rows"], cut["where"]) == ("interrupted", 1,
                                                         "serial (in this process)")
    assert "dask" not in cut and len(_csv(tmp_path / "cut" / "sweep.csv")) == 1

    monkeypatch.setattr(sw, "DASK_COST_S", 0.0)
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    summary = sw.sweep("fig13", AXES, tmp_path / "one-core", fixed=FIXED, fmu_dir=fmu_dir,
                       quiet=True, plots=False)
    assert (summary["executor_choice"]["chosen"], summary["executor_choice"]["cores"],
            summary["run"]) == ("serial", 1, 4)
    monkeypatch.setattr(sw, "PROBE_SECONDS", 0.0)
    summary = sw.sweep("fig13", AXES, tmp_path / "no-time", fixed=FIXED, fmu_dir=fmu_dir,
                       quiet=True, plots=False)
    assert summary["executor_choice"]["probe_points"] == 1 and summary["run"] == 4


def test_default_executor_estimates_from_a_point_that_ran(tmp_path, fmu_dir, monkeypatch):
    """Points refused (b = -1) say nothing of the others' time: the estimate is the wall time
    of the last probe point that ran (here the third, b = 5, T_d = 2 ms), not that of a refused
    one. Each point is reported as taking a time of its own (`_taking`: 1 and 2 ms refused, 300
    and 400 ms run), so the point that gave the estimate is told by its value, exactly."""
    reported = {(-1, 0.002): 0.001, (-1, 0.006): 0.002, (5, 0.002): 0.3, (5, 0.006): 0.4}
    monkeypatch.setattr(sw, "PROBE_SECONDS", math.inf)     # three probe points on any machine
    monkeypatch.setattr(sw, "run_points", _taking(lambda p: reported[(p["b"], p["T_d"])]))
    out = tmp_path / "out"
    summary = sw.sweep("fig13", [("b", [-1, 5]), ("T_d", [0.002, 0.006])], out, fixed=FIXED,
                       fmu_dir=fmu_dir, quiet=True, plots=False)
    rows = {(r["b"], r["T_d"]): r for r in _csv(out / "sweep.csv")}
    assert [rows[k]["status"] for k in [("-1", "0.002"), ("-1", "0.006"), ("5", "0.002")]] == \
        ["failed", "failed", "complete"]
    choice = summary["executor_choice"]
    assert (choice["probe_points"], choice["left"], choice["point_s"]) == (3, 1, 0.3)
    assert choice["estimate_here_s"] == pytest.approx(0.3, rel=1e-12)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def _scheduler_address(path: Path, seconds: float) -> str:
    """The address in the scheduler file `path` once it is complete (the scheduler writes it
    in place: it can be there and still empty, or cut short); `seconds` guard against a
    hang."""
    deadline = time.monotonic() + seconds
    while True:
        try:
            return json.loads(path.read_text())["address"]
        except (FileNotFoundError, json.JSONDecodeError, KeyError):
            assert time.monotonic() < deadline, f"no complete {path} within {seconds:g} s"
            time.sleep(0.05)


def test_external_scheduler_equals_serial(serial, tmp_path, fmu_dir, worker_tmp, capsys):
    """A scheduler and a worker started as separate processes (loopback) run the sweep given
    only the scheduler address, through the command line, with the serial rows."""
    from distributed import Client
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "TMPDIR": str(worker_tmp)}
    procs = []
    try:
        procs.append(subprocess.Popen(
            [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(sched_file)], env=env, cwd=tmp_path,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        address = _scheduler_address(sched_file, 300)
        # --no-nanny: one process to stop; --host: stay on loopback
        procs.append(subprocess.Popen(
            [str(DASK), "worker", "--scheduler-file", str(sched_file), "--nworkers", "1",
             "--nthreads", "1", "--no-dashboard", "--no-nanny", "--host", "127.0.0.1"],
            env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        assert address.startswith("tcp://127.0.0.1:")
        with Client(address, timeout=300) as client:      # the timeouts guard against a hang
            client.wait_for_workers(1, timeout=300)
        out = tmp_path / "out"
        code = main(["sweep", "fig13", "--grid", "b=5,20", "--grid", "T_d=0.002,0.006",
                     "--set", "stop=0.1", "--out", str(out), "--scheduler", address,
                     "--fmus", str(fmu_dir), "--quiet"])
        assert code == 0
        assert _comparable(_csv(out / "sweep.csv")) == _comparable(serial[1])
        summary = json.loads((out / "summary.json").read_text())
        assert summary["where"] == f"Dask scheduler {address} (1 workers)"
        assert (summary["stable"], summary["not_converged"]) == (0, 4)
    finally:
        for proc in reversed(procs):
            _stop(proc)


def test_failing_points_become_rows(tmp_path, fmu_dir):
    """A b out of range and a q2bar iteration limit of 1 each give failed rows with their
    reason (refused by the scenario, not by the grid check); the other point still runs."""
    out = tmp_path / "out"
    summary = sw.sweep("fig13", [("b", [10, -1]), ("qbar_max_iter", [100, 1])], out,
                       fixed=FIXED, workers=0, fmu_dir=fmu_dir, quiet=True, plots=False)
    rows = {(r["b"], r["qbar_max_iter"]): r for r in _csv(out / "sweep.csv")}
    assert rows[("10", "100")]["status"] == "complete"
    assert rows[("10", "100")]["verdict"] == "not-converged"       # 0.1 s: still settling
    assert float(rows[("10", "100")]["min_channel_energy"]) > 0
    for key in (("-1", "100"), ("-1", "1")):
        assert (rows[key]["status"], rows[key]["verdict"]) == ("failed", "failed")
        assert "parameter 'b'" in rows[key]["error"] and "out of range" in rows[key]["error"]
    assert rows[("10", "1")]["status"] == "failed"
    assert "did not converge in 1 iterations" in rows[("10", "1")]["error"]
    assert (summary["stable"], summary["not_converged"], summary["failed"]) == (0, 1, 3)


def test_grid_of_fractional_samples_is_refused_before_anything_runs(tmp_path, capsys):
    """T_d=0.002:0.02:12 puts 10 of 12 delays between samples (1.636... ms apart): exit 2 with
    one line naming the axis, the first offenders, dt and the counts that fit, and no folder
    written; a list names the nearest whole values, and a --set dt the counts of that dt."""
    out = tmp_path / "out"
    assert main(["sweep", "fig13", "--grid", "T_d=0.002:0.02:12", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == ("wavecosim: error: --grid T_d=0.002:0.02:12: T_d must be a whole number of "
                   "sample periods dt = 0.0001 s, but 10 of its 12 values are not (0.00363636, "
                   "0.00527273, 0.00690909, ...); count 11 or 13 fits\n")
    assert not out.exists()
    with pytest.raises(ParameterError, match=r"--grid T_d: .* 1 of its 2 values is not "
                                             r"\(0\.00625\); whole values nearest to 0\.00625: "
                                             r"0\.0062 or 0\.0063$"):
        sw.sweep("fig13", [("b", [5, 20]), ("T_d", [0.002, 0.00625])], out, workers=0)
    with pytest.raises(ParameterError, match=r"dt = 0\.0002 s, .*; count 11 or 16 fits$"):
        sw.sweep("fig13", [grid.parse_grid("T_d=0.002:0.02:12")], out, fixed={"dt": 2e-4},
                 workers=0)
    with pytest.raises(ParameterError, match=r"no count fits while start 0\.00205 is not whole "
                                             r"\(nearest: 0\.002 or 0\.0021\)$"):
        sw.sweep("fig13", [grid.parse_grid("T_d=0.00205:0.02:12")], out, workers=0)
    assert not out.exists()


def test_interrupt_keeps_rows_and_resume_runs_only_missing_points(tmp_path, fmu_dir):
    """Ctrl-C after the first row leaves a valid CSV with that row; --resume (after a row cut
    short is appended) keeps it untouched (a marker in wall_time survives) and runs the 3 others."""
    out = tmp_path / "out"

    def interrupt(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sw.sweep("fig13", AXES, out, fixed=FIXED, workers=0, fmu_dir=fmu_dir, quiet=True,
                 on_row=interrupt)
    rows = _csv(out / "sweep.csv")
    assert len(rows) == 1 and rows[0]["status"] == "complete"
    assert json.loads((out / "summary.json").read_text())["state"] == "interrupted"
    # mark the finished row, and leave half a row as if killed while writing
    text = (out / "sweep.csv").read_text()
    marked = text.replace(rows[0]["wall_time"], "-1")
    (out / "sweep.csv").write_text(marked + "20,0.002,compl")
    with pytest.raises(ConfigurationError, match="--resume"):
        sw.sweep("fig13", AXES, out, fixed=FIXED, workers=0, fmu_dir=fmu_dir, quiet=True)
    summary = sw.sweep("fig13", AXES, out, fixed=FIXED, workers=0, fmu_dir=fmu_dir,
                       quiet=True, resume=True, plots=False)
    assert (summary["skipped"], summary["run"], summary["rows"]) == (1, 3, 4)
    after = _csv(out / "sweep.csv")
    assert [(r["b"], r["T_d"]) for r in after] == [("5", "0.002"), ("5", "0.006"),
                                                   ("20", "0.002"), ("20", "0.006")]
    assert [r["wall_time"] == "-1" for r in after] == [True, False, False, False]
    with pytest.raises(ConfigurationError, match="summary.json"):
        sw.sweep("fig13", AXES, out, fixed={"stop": 0.2}, workers=0, fmu_dir=fmu_dir,
                 quiet=True, resume=True)


def test_cli_refuses_bad_input_in_one_line(tmp_path, capsys):
    """A malformed grid spec and an unknown axis name each exit 2 with one line on stderr."""
    assert main(["sweep", "fig13", "--grid", "T_d=0:0.02", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'T_d=0:0.02'" in err
    assert main(["sweep", "fig13", "--grid", "bb=1,2", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'bb'" in err and "closest: b" in err


def test_critical_delay_law_on_c1_thresholds_agree_with_the_linearization_and_longer_runs(
        fmu_dir):
    """Law (3) on C#1, 0-6 ms, 8 s runs through the FMUs, given the linearized critical delay
    3.6 ms: the run stops converging there (two runs: 3.5 ms converges, 3.6 ms does not, so no
    bisection), and diverges from 4.9 ms (bisected from 3.6 ms). Runs twice as long on both
    sides of the divergence threshold agree: 4.8 ms stays bounded (a sustained oscillation),
    4.9 ms trips the limit. (Either side of 3.6 ms: test_stability's 8 s runs.)"""
    (search,) = critical_delay("fig8", ["law_on_c1"], (0.0, 0.006), workers=0, fmu_dir=fmu_dir,
                               linearized={"law_on_c1": 0.0036})
    assert search.outcome == "done" and search.stop == 8.0 and search.dt == 1e-4
    conv, div = search.stops_converging, search.diverges
    assert (conv.outcome, conv.checked) == ("found", "linearized")
    assert (conv.first, conv.before) == pytest.approx((0.0036, 0.0035), abs=1e-12)
    assert div.outcome == "found"
    assert (div.first, div.before) == pytest.approx((0.0049, 0.0048), abs=1e-12)
    assert search.runs[:2] == [[0.0035, "converging", "converged", None, None],
                               [0.0036, "not-converging", "not-converged", "sustained",
                                pytest.approx(0.0, abs=0.5)]]
    assert len(search.runs) <= 2 + 2 + math.ceil(math.log2(24))   # bisection of 3.6-6 ms
    verdicts = {}
    for T_d in (0.0048, 0.0049):
        built = build("fig8", {"T_d": T_d, "stop": 16.0}, backend="inprocess")
        result = built.execution().run()
        verdicts[T_d] = built.metrics(result)
    assert verdicts[0.0048]["verdict"] == "not-converged"
    assert verdicts[0.0048]["evidence"]["trend"] == "sustained"
    assert verdicts[0.0049]["verdict"] == "diverged"


def test_critical_delay_section_vi_stable_1_to_50_ms(tmp_path, fmu_dir, capsys):
    """Section VI (wave-no-virtual-inertia), runs only, 1-50 ms: the one 8 s run at 50 ms
    converges, so neither threshold is met in the range (the verdict assumed to change once
    at most), and the output says so, with the resolution and the run length."""
    code = main(["critical-delay", "wave-no-virtual-inertia", "--between", "0.001:0.05",
                 "--workers", "0", "--fmus", str(fmu_dir), "--out", str(tmp_path),
                 "--runs-only"])
    assert code == 0
    text = capsys.readouterr().out
    assert "wave loop (runs): converges up to 50.0 ms; does not diverge up to 50.0 ms" in text
    assert "changes once" in text
    assert "dt = 0.1 ms" in text and "stop = 8 s" in text
    saved = json.loads((tmp_path / "critical_delay.json").read_text())
    (search,) = saved["runs"]["searches"]
    assert search["outcome"] == "done"
    assert search["stops_converging"]["outcome"] == search["diverges"]["outcome"] == "none"
    assert search["runs"] == [[0.05, "converging", "converged", None, None]]
    assert saved["linearized"] == []


def test_critical_delay_with_a_failing_run_exits_1_and_names_it(tmp_path, fmu_dir, capsys):
    """A run that fails (qbar_max_iter = 1 makes C#1 fail at its first step) ends the search
    as "failed" naming the component and the delay; the command exits 1 and still writes its
    JSON, whose thresholds stay unfound."""
    code = main(["critical-delay", "fig13", "--between", "0.001:0.002", "--runs-only",
                 "--workers", "0", "--fmus", str(fmu_dir), "--set", "qbar_max_iter=1",
                 "--set", "stop=0.05", "--out", str(tmp_path)])
    assert code == 1
    assert "search failed: at T_d = 0.002 s: component 'c1' failed" in capsys.readouterr().out
    (search,) = json.loads((tmp_path / "critical_delay.json").read_text())["runs"]["searches"]
    assert search["outcome"] == "failed" and search["runs"][0][1] == "failed"
    assert search["stops_converging"]["first"] is None

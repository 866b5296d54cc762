"""The command line around the runs: the CSV writer (the same bytes as ``"%.17g"``, fast), the
Parquet tables, ``--figures none``, ``reproduce``'s workers returning no tables, and the
benchmark's command-line section (its phases and targets computed from its timings; no time
is asserted)."""

from __future__ import annotations

import io
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from wavecosim.cosim import csv_format
from wavecosim.cosim.app.bench import bench_cli
from wavecosim.cosim.result import Result


def _savetxt(data: np.ndarray) -> bytes:
    f = io.StringIO()
    np.savetxt(f, data, fmt="%.17g", delimiter=",")
    return f.getvalue().encode()


def _edge_values() -> np.ndarray:
    """Values at the edges of the formatter's fast path: zeros, NaN of either sign, infinities,
    subnormals, the extremes, powers of ten and their neighbours, exact halves, large
    integers, the boundaries of the fixed and exponent forms."""
    p = 10.0 ** np.arange(-330, 309)
    return np.concatenate([
        [0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 5e-324, -5e-324, 2.2250738585072014e-308,
         1.7976931348623157e308, 1e16, 1e17, 99999999999999999.0, 9999999999999999.0, 1e-4,
         1e-5, 0.1, 0.5, 2.0 ** 60, 2.0 ** 57 + 2, 123456789012345678.0],
        p, np.nextafter(p, 0), np.nextafter(p, np.inf), np.arange(-4096, 4096) / 64.0,
        np.arange(-3000, 3000) * 0.001])


def test_the_csv_writer_writes_the_bytes_of_percent_17g():
    """`csv_format.write_rows` writes exactly ``numpy.savetxt(fmt="%.17g", delimiter=",")``'s
    text (Python's correctly rounded 17 digits, "nan" for a NaN of either sign) for random bit
    patterns (every exponent), random values of every scale, large integers and the edge
    values; whatever the array's layout (a result keeps a row per column); and its fallback
    without the C library writes the same bytes."""
    rng = np.random.default_rng(20261220)
    values = np.concatenate([
        rng.integers(0, 2 ** 64, 300_000, dtype=np.uint64).view(np.float64),
        (rng.random(200_000) - 0.5) * 10.0 ** rng.integers(-40, 40, 200_000),
        rng.integers(-10 ** 18, 10 ** 18, 50_000).astype(np.float64), _edge_values()])
    values = values[: values.size // 7 * 7].reshape(-1, 7)
    assert csv_format.library() is not None          # a compiler is there (the FMUs need one)
    want = _savetxt(values)
    for layout in (values, np.asfortranarray(values), values[:, ::-1][:, ::-1]):
        f = io.BytesIO()
        csv_format.write_rows(f, layout)
        assert f.getvalue() == want
    one = [csv_format.format_value(x) for x in _edge_values()]
    assert one == ["%.17g" % x for x in _edge_values()]
    csv_format._library[:] = [None]                  # the Python fallback
    try:
        f = io.BytesIO()
        csv_format.write_rows(f, values[:5000])
        assert f.getvalue() == _savetxt(values[:5000])
    finally:
        csv_format._library.clear()


def test_result_to_csv_is_the_savetxt_text(tmp_path):
    """`Result.to_csv`: the header line, then the rows as ``savetxt`` writes them (an empty
    result: the header alone)."""
    data = np.column_stack([np.arange(5) * 1e-4, np.sin(np.arange(5)), [np.nan] * 5])
    r = Result(("time", "a", "b"), data, "complete", "", 4e-4, 4)
    r.to_csv(tmp_path / "r.csv")
    assert (tmp_path / "r.csv").read_bytes() == b"time,a,b\n" + _savetxt(data)
    empty = Result(("time", "a"), np.empty((0, 2)), "failed", "x", 0.0, 0)
    empty.to_csv(tmp_path / "e.csv")
    assert (tmp_path / "e.csv").read_bytes() == b"time,a\n"


def _pyarrow():
    try:
        import pyarrow.parquet as pq
    except ModuleNotFoundError:
        if os.environ.get("CI"):
            raise
        pytest.skip("pyarrow is not installed (the optional extra wavecosim[parquet])")
    return pq


def test_a_parquet_table_holds_the_columns_exactly(tmp_path):
    """`Result.to_parquet`: the same column names in order, each float64 column bit for bit
    (NaN, -0.0 and infinities included), typed columns in their own types."""
    pq = _pyarrow()
    rng = np.random.default_rng(3)
    data = rng.integers(0, 2 ** 64, (400, 3), dtype=np.uint64).view(np.float64)
    data[:4, 1] = [np.nan, -0.0, np.inf, -np.inf]
    typed = {"n": np.arange(400, dtype=np.int64), "ok": np.arange(400) % 2 == 0,
             "s": np.array([f"v{i}" for i in range(400)], dtype=object)}
    cols = ("time", "x", "y", "n", "ok", "s")
    full = np.column_stack([data, typed["n"], typed["ok"], np.full(400, np.nan)])
    r = Result(cols, full, "complete", "", 1.0, 399, typed=typed,
               types={"n": "Int64", "ok": "Boolean", "s": "String"})
    r.to_parquet(tmp_path / "r.parquet")
    table = pq.read_table(tmp_path / "r.parquet")
    assert table.column_names == list(cols)
    for j, name in enumerate(cols[:3]):
        got = table.column(name).to_numpy()
        assert got.dtype == np.float64 and np.array_equal(got.view(np.uint64),
                                                          data[:, j].view(np.uint64))
    assert table.column("n").to_pylist() == list(range(400))
    assert table.column("ok").to_pylist() == [i % 2 == 0 for i in range(400)]
    assert table.column("s").to_pylist()[:2] == ["v0", "v1"]


def test_run_with_figures_none_draws_nothing_and_imports_no_matplotlib(tmp_path, compiled_dir):
    """``run fig13 --figures none --results csv,parquet``: the CSV (the same bytes as a run
    with figures), the JSON and the Parquet table (when pyarrow is there), no PNG and no
    animation; matplotlib is not imported."""
    code = ("import sys; from wavecosim.cosim.app.cli.cli import main; "
            "code = main(sys.argv[1:]); print('matplotlib' in sys.modules); sys.exit(code)")
    common = ["run", "fig13", "--set", "stop=0.05", "--fmus", str(compiled_dir), "--quiet"]
    try:
        import pyarrow  # noqa: F401
        results = ["--results", "csv,parquet"]
    except ModuleNotFoundError:
        results = []
    none = subprocess.run([sys.executable, "-c", code, *common, "--out", str(tmp_path / "n"),
                           "--figures", "none", *results], capture_output=True, text=True,
                          timeout=300)
    assert none.returncode == 0, none.stderr
    assert none.stdout.split() == ["False"]
    names = sorted(p.name for p in (tmp_path / "n").iterdir())
    assert names == ["fig13.csv", "fig13.json"] + (["fig13.parquet"] if results else [])
    full = subprocess.run([sys.executable, "-c", code, *common, "--out", str(tmp_path / "a")],
                          capture_output=True, text=True, timeout=300)
    assert full.returncode == 0 and full.stdout.split() == ["True"]
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == [
        "fig13.arm.html", "fig13.csv", "fig13.json", "fig13.png"]
    csvs = [(tmp_path / d / "fig13.csv").read_bytes() for d in ("a", "n")]
    assert csvs[0] == csvs[1]


def test_parquet_without_pyarrow_is_refused_naming_the_extra(tmp_path, monkeypatch, capsys):
    """Without pyarrow, `Result.to_parquet` raises ModuleNotFoundError naming the extra, and
    ``run`` and ``reproduce --results parquet`` stop before anything runs: one line naming
    it, exit 2, nothing written."""
    from wavecosim.cosim.app.cli.cli import main
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    r = Result(("time",), np.zeros((1, 1)), "complete", "", 0.0, 0)
    with pytest.raises(ModuleNotFoundError, match=r"wavecosim\[parquet\]"):
        r.to_parquet(tmp_path / "r.parquet")
    for command in ("run", "reproduce"):
        args = [command, *(["fig13"] if command == "run" else []), "--results", "csv,parquet",
                "--out", str(tmp_path / command)]
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--results parquet needs pyarrow" in err[0]
        assert "wavecosim[parquet]" in err[0] and not (tmp_path / command).exists()


def test_a_reproduce_worker_returns_no_table(tmp_path, compiled_dir):
    """`runs._reproduce_one` draws its run's figures (and its scenario's paper figures) where
    it ran and returns a brief, the metrics and the animation's motion: no `Result`, a few
    kilobytes to pickle back, not the run's table (megabytes)."""
    from wavecosim.cosim.app.cli.runs import RunBrief, _reproduce_one
    done = _reproduce_one("wave-no-virtual-inertia", {"stop": 0.05}, "fmu", str(compiled_dir),
                          str(tmp_path), True)
    brief = done[0]
    assert isinstance(brief, RunBrief) and not any(isinstance(d, Result) for d in done)
    assert brief.status == "complete" and brief.rows == len(brief) == 501
    assert [n for n, _ in brief.figures] == [13, 14]
    assert all(p.is_file() for _, p in brief.figures)
    table = (tmp_path / "wave-no-virtual-inertia.csv").stat().st_size
    assert len(pickle.dumps(done)) < table / 4
    none = _reproduce_one("wave-no-virtual-inertia", {"stop": 0.05}, "fmu", str(compiled_dir),
                          str(tmp_path / "none"), True, "none")
    assert none[0].figures == () and none[4] is None
    assert sorted(p.name for p in (tmp_path / "none").iterdir()) == [
        "wave-no-virtual-inertia.csv", "wave-no-virtual-inertia.json"]


def test_the_bench_cli_section_reports_phases_that_add_up(tmp_path, compiled_dir):
    """`bench_cli.phases` (0.05 s simulated, one run): every phase of the run measured (none
    negative), the phases adding up to the phases process's whole time, the ``--figures none``
    process and a bare interpreter timed; its report lines show each phase's median."""
    cli = bench_cli.phases(compiled_dir, 1, tmp_path, stop=0.05)
    (run,) = cli["runs"]
    assert set(run) == {*bench_cli.PHASES, "whole"}
    assert all(run[p] >= 0.0 for p in bench_cli.PHASES)
    assert sum(run[p] for p in bench_cli.PHASES) == pytest.approx(run["whole"], rel=1e-9)
    assert cli["median_s"] == run and cli["figures_none_median_s"] == cli["figures_none_s"][0]
    assert cli["modules_imported"] > 100 and cli["bare_interpreter_median_s"] > 0
    (line,) = bench_cli.report_lines(cli, None, None)
    assert f"steps {run['steps']:.3f}" in line and f"figures {run['figures']:.3f}" in line


def test_the_bench_cli_targets_are_ratios_of_its_timings():
    """`bench_cli.targets` from given timings: the whole ``--figures none`` process over the
    interpreter and imports plus 3x the steps (limit 1), the writing over the steps (limit 2),
    and reproduce's planar time in yardstick runs against half the 19.6 s of 2026-12-19 in
    that day's yardstick runs (0.068 s: 288 runs, limit 144); without the long stage the
    reproduce target is left out, without the section every one."""
    median = dict(zip(bench_cli.PHASES, (0.4, 0.1, 0.05, 0.08, 1.2, 0.05)), whole=1.88)
    cli = {"repeat": 1, "median_s": median, "figures_none_median_s": 0.7,
           "bare_interpreter_median_s": 0.02}
    long = {"reproduce_s": 9.0, "reproduce_spatial_s": 12.0, "reproduce_all_s": 19.0}
    rows = []
    bench_cli.targets(cli, long, 0.05, lambda *a: rows.append((a[0], a[1](), a[2], a[3])))
    assert [(v, limit, better) for _, v, limit, better in rows] == [
        (pytest.approx(0.7 / (0.4 + 3 * 0.05)), 1.0, "lower"),
        (pytest.approx(0.08 / 0.05), 2.0, "lower"),
        (pytest.approx(9.0 / 0.05), pytest.approx(19.6 / 0.068 / 2), "lower")]
    assert "2026-12-19 (19.6 s = 288 yardstick runs of 0.068 s)" in rows[2][0]
    lines = bench_cli.report_lines(cli, long, 0.05)
    assert lines[1] == "reproduce in yardstick runs (0.0500 s): planar 180, spatial 240, all 380"
    rows.clear()
    bench_cli.targets(cli, None, 0.05, lambda *a: rows.append(a))
    assert len(rows) == 2
    rows.clear()
    bench_cli.targets(None, long, 0.05, lambda *a: rows.append(a))
    assert rows == [] and bench_cli.report_lines(None, long, 0.05) == []

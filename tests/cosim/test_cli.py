"""The `wavecosim` command line, exercised through a subprocess, and the example scenario files."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wavecosim.cosim.app.system.scenarios import run_scenario
from wavecosim.fmus.build import FMUS

ROOT = Path(__file__).resolve().parents[2]


def wavecosim(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "wavecosim", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_console_script_is_installed():
    """`pip install` of the repo provides a `wavecosim` script next to the interpreter."""
    script = Path(sys.executable).parent / "wavecosim"
    assert script.exists()
    out = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and "run" in out.stdout and "scenarios" in out.stdout


# --help of every sub-command: tests/cosim/test_cli_help.py (derived from the parser).


def test_scenarios_lists_every_paper_figure():
    out = wavecosim("scenarios")
    assert out.returncode == 0
    for fig in ("fig7", "fig8", "fig9", "fig10", "fig13"):
        assert fig in out.stdout
    assert "Fig. 13" in out.stdout


def test_parameters_lists_every_declared_parameter_with_unit_and_range():
    from wavecosim.cosim.app.system.scenarios import SCENARIO_PARAMETERS
    out = wavecosim("parameters")
    assert out.returncode == 0
    for p in SCENARIO_PARAMETERS:
        assert f"  {p.name}" in out.stdout
    assert "b [Nms/rad]: wave impedance (default 10; 0 < b <= 1e+06)" in out.stdout


def test_run_writes_csv_and_json_equal_to_the_library_run(tmp_path, fmu_dir):
    """`run fig13 --out DIR` (FMU backend, the default) writes DIR/fig13.csv (time first,
    required columns) equal to the library's in-process run bit for bit, and DIR/fig13.json
    with t_end = stop and the verdict: 0.05 s is shorter than the final window of rest, so not
    converged and not stable."""
    out = wavecosim("run", "fig13", "--out", tmp_path, "--set", "stop=0.05", "--fmus", fmu_dir)
    assert out.returncode == 0, out.stderr
    header, data = read_csv(tmp_path / "fig13.csv")
    assert header[0] == "time"
    for col in ("q[1]", "q[2]", "q[3]", "e_true.x", "e_true.y", "e_true.phi", "qv[1]", "e_fig.x",
                "e_fig.y", "e_fig.phi", "e_ctrl.x", "e_ctrl.y", "e_ctrl.phi", "E_channel"):
        assert col in header
    ref = run_scenario("fig13", {"stop": 0.05})
    assert header == list(ref.columns)
    assert np.array_equal(data, ref.data)
    meta = json.loads((tmp_path / "fig13.json").read_text())
    assert meta["t_end"] == pytest.approx(0.05, abs=1e-15) and meta["complete"] is True
    assert (meta["verdict"], meta["stable"]) == ("not-converged", False)
    assert meta["evidence"]["full_window"] is False
    assert meta["metrics"]["verdict"] == "not-converged"
    assert meta["parameters"]["T_d"] == 0.006 and meta["backend"] == "fmu"
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def test_set_changes_the_result(tmp_path):
    """--set T_d=0.02 --set b=50 changes the trajectory and lands in the JSON."""
    a = wavecosim("run", "fig13", "--out", tmp_path / "a", "--set", "stop=0.1", "--backend",
                  "inprocess")
    b = wavecosim("run", "fig13", "--out", tmp_path / "b", "--set", "stop=0.1", "--set",
                  "T_d=0.02", "--set", "b=50", "--backend", "inprocess")
    assert a.returncode == 0 and b.returncode == 0
    ha, da = read_csv(tmp_path / "a" / "fig13.csv")
    hb, db = read_csv(tmp_path / "b" / "fig13.csv")
    col = ha.index("q[1]")
    assert np.max(np.abs(da[:, col] - db[:, col])) > 1e-4
    meta = json.loads((tmp_path / "b" / "fig13.json").read_text())
    assert meta["parameters"]["T_d"] == 0.02 and meta["parameters"]["b"] == 50


def test_unstable_run_is_a_result(tmp_path, fmu_dir):
    """fig8 diverges: exit 0, JSON verdict diverged, stable = false with t_end < 0.5 and no
    step-response metrics, rows kept up to there; the summary line says diverged."""
    out = wavecosim("run", "fig8", "--out", tmp_path, "--fmus", fmu_dir)
    assert out.returncode == 0, out.stderr
    meta = json.loads((tmp_path / "fig8.json").read_text())
    assert meta["stable"] is False and meta["t_end"] < 0.5
    assert meta["verdict"] == "diverged" and meta["evidence"] is None
    assert meta["metrics"]["diverged_at"] == meta["t_end"]
    assert meta["metrics"]["settling_time_x"] is None and meta["metrics"]["steady_state"] is None
    assert out.stdout.startswith(f"fig8: diverged at t = {meta['t_end']:.6g} s;")
    _, data = read_csv(tmp_path / "fig8.csv")
    assert data.shape[0] == meta["steps"]


def test_limit_cycle_is_not_converged_with_its_amplitude_and_period(tmp_path, fmu_dir):
    """Law (3) on C#1 at T_d = 4.5 ms for 8 s completes without tripping a limit, but the tip
    swings in a limit cycle to the end: not converged, sustained (|rate| < 0.01 1/s), never
    stable. Its amplitude in y is within 20 % of sqrt(2) times the standard deviation of
    e_true.y over the last 2 s of the CSV, its period within 10 % of the dominant FFT period of
    e_true.y over 4-8 s; the summary line says so."""
    out = wavecosim("run", "fig8", "--set", "T_d=0.0045", "--set", "stop=8", "--out", tmp_path,
                    "--fmus", fmu_dir)
    assert out.returncode == 0, out.stderr
    meta = json.loads((tmp_path / "fig8.json").read_text())
    assert meta["status"] == "complete" and meta["t_end"] == pytest.approx(8)
    assert (meta["verdict"], meta["stable"]) == ("not-converged", False)
    ev = meta["evidence"]
    assert ev["trend"] == "sustained" and abs(ev["envelope_rate"]) < 0.01
    assert meta["metrics"]["settling_time_x"] is None and meta["metrics"]["steady_state"] is None
    header, data = read_csv(tmp_path / "fig8.csv")
    t, y = data[:, 0], data[:, header.index("e_true.y")]
    last = t >= t[-1] - 2
    measured = math.sqrt(2) * y[last].std()
    assert 0.25 < measured < 0.4                          # the "about 0.35 m" of the issue
    assert ev["amplitude"]["y"] == pytest.approx(measured, rel=0.2)
    late = t >= 4
    spectrum = np.abs(np.fft.rfft(y[late] - y[late].mean()))
    freq = np.fft.rfftfreq(int(late.sum()), t[1] - t[0])
    fft_period = 1 / freq[1 + np.argmax(spectrum[1:])]
    assert ev["period"] == pytest.approx(fft_period, rel=0.1)
    assert out.stdout.startswith("fig8: not converged at t = 8 s: sustained oscillation, period ")


def test_run_cut_short_while_settling_is_decaying_at_the_fitted_rate(tmp_path, fmu_dir):
    """fig13 stopped at 0.3 s is still settling: not converged, decaying along e_true.x with
    the rate of a straight-line fit of log|e_x - e_x(end of the full 1.5 s run)| over the
    same window, to 5 % (about -11 1/s)."""
    out = wavecosim("run", "fig13", "--set", "stop=0.3", "--out", tmp_path, "--fmus", fmu_dir)
    assert out.returncode == 0, out.stderr
    ev = json.loads((tmp_path / "fig13.json").read_text())["evidence"]
    assert ev["trend"] == "decaying" and ev["axis"] == "x" and ev["full_window"]
    rest = run_scenario("fig13").column("e_true.x")[-1]
    header, data = read_csv(tmp_path / "fig13.csv")
    t, ex = data[:, 0], data[:, header.index("e_true.x")]
    inside = (t >= ev["fit_window"][0]) & (t <= ev["fit_window"][1])
    slope = np.polyfit(t[inside], np.log(np.abs(ex[inside] - rest)), 1)[0]
    assert -12 < slope < -10
    assert ev["envelope_rate"] == pytest.approx(slope, rel=0.05)
    said = f"error envelope still decaying at {ev['envelope_rate']:+.3g} 1/s (from x)"
    assert said in out.stdout


@pytest.mark.parametrize("args, message", [
    (["run", "fig31"], "unknown scenario 'fig31'; did you mean"),
    (["run", "fig13", "--set", "T_D=0.01"], "unknown scenario parameter 'T_D'; closest: T_d"),
    (["run", "fig13", "--set", "b=-1"], "parameter 'b' (wave impedance) = -1"),
    (["run", "fig13", "--set", "T_d=0.00625"], "is not a whole number of sample periods"),
    (["run", "fig13", "--set", "b"], "--set expects name=value"),
    (["run", "missing.toml"], "missing.toml"),
    (["run", "fig13", "--fmus", "nowhere"], "FMU nowhere/plant.fmu not found: build the FMUs "
                                            "with `wavecosim build --out nowhere`"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    out = wavecosim(*args, "--out", tmp_path, cwd=tmp_path)
    assert out.returncode == 2
    assert message in out.stderr
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_debug_shows_the_traceback(tmp_path):
    out = wavecosim("--debug", "run", "fig31", "--out", tmp_path)
    assert out.returncode != 0 and "Traceback" in out.stderr


@pytest.mark.parametrize("backend", ["inprocess", "fmu"])
def test_failing_component_keeps_results_and_exits_1(tmp_path, fmu_dir, backend):
    """qbar_max_iter = 1 makes C#1 fail in its first step after the target moves: exit 1,
    message naming the component and time (and, through the FMU, its logged reason), CSV and
    JSON written with complete = false."""
    out = wavecosim("run", "fig13", "--out", tmp_path, "--set", "qbar_max_iter=1",
                    "--set", "stop=0.01", "--backend", backend, "--fmus", fmu_dir)
    assert out.returncode == 1
    assert "component 'c1' failed at t=0 s" in out.stderr and "did not converge" in out.stderr
    meta = json.loads((tmp_path / "fig13.json").read_text())
    assert meta["complete"] is False and meta["status"] == "failed"
    assert (tmp_path / "fig13.csv").exists()


def test_malformed_scenario_file_names_line_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nbase = "fig13"\n[parameters]\nT_d = = 1\n')
    out = wavecosim("run", bad, "--out", tmp_path)
    assert out.returncode == 2 and "line 4" in out.stderr
    bad.write_text('[scenario]\nbase = "fig13"\n[parameters]\nbb = 1\n')
    out = wavecosim("run", bad, "--out", tmp_path)
    assert out.returncode == 2 and "unknown scenario parameter 'bb'" in out.stderr


@pytest.mark.parametrize("backend", ["inprocess", "fmu"])
def test_explicit_system_file_equals_named_scenario(tmp_path, fmu_dir, backend):
    """examples/wave-explicit.toml (the Section VI system written out) gives the same q as the
    named scenario fig13 bit for bit, with in-process components and with FMUs; judged on its
    plant's tip pose and joint speeds, its verdict is that of fig13 (converged by 1 s), with the
    same spreads (to 1e-6) and joint speeds."""
    from wavecosim.cosim.app.system.scenarios import build
    out = wavecosim("run", ROOT / "examples" / "wave-explicit.toml", "--out", tmp_path,
                    "--backend", backend, "--fmus", fmu_dir)
    assert out.returncode == 0, out.stderr
    header, data = read_csv(tmp_path / "wave-explicit.csv")
    ref = run_scenario("fig13", {"stop": 1.0})
    for i in (1, 2, 3):
        assert np.array_equal(data[:, header.index(f"plant.q[{i}]")], ref.column(f"q[{i}]"))
    meta = json.loads((tmp_path / "wave-explicit.json").read_text())
    named = build("fig13", {"stop": 1.0}, backend="inprocess").metrics(ref)
    assert (meta["verdict"], meta["stable"]) == (named["verdict"], True) == ("converged", True)
    for a in ("x", "y", "phi"):
        assert meta["evidence"]["error_spread"][a] == pytest.approx(
            named["evidence"]["error_spread"][a], rel=1e-6)
    assert meta["evidence"]["max_speed"] == named["evidence"]["max_speed"]


def test_example_file_with_a_base_runs(tmp_path, fmu_dir):
    """examples/long-delay.toml converges with T_d = 20 ms by its stop time (1.5 s)."""
    out = wavecosim("run", ROOT / "examples" / "long-delay.toml", "--out", tmp_path,
                    "--fmus", fmu_dir)
    assert out.returncode == 0, out.stderr
    meta = json.loads((tmp_path / "long-delay.json").read_text())
    assert meta["verdict"] == "converged" and meta["stable"] is True
    assert meta["parameters"]["T_d"] == 0.02 and meta["t_end"] == pytest.approx(1.5)


def test_run_writes_a_png_and_metrics_and_versions(tmp_path, fmu_dir):
    """run fig13 writes the three files; the PNG is a real image (PNG signature, > 10 kB);
    the JSON carries the metrics of run_metrics and the versions of the tools."""
    out = wavecosim("run", "fig13", "--out", tmp_path, "--set", "stop=1", "--fmus", fmu_dir)
    assert out.returncode == 0, out.stderr
    png = (tmp_path / "fig13.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    meta = json.loads((tmp_path / "fig13.json").read_text())
    m = meta["metrics"]
    assert m["verdict"] == "converged" and m["stable"] is True and 0.2 < m["settling_time_x"] < 0.5
    assert m["min_channel_energy"] > 0 and abs(m["qv_minus_q2_ratio"] - 1) < 0.01
    assert meta["versions"]["fmpy"] and meta["versions"]["pythonfmu"].startswith("0.7")
    assert meta["wall_time"] > 0
    assert "\r" not in out.stderr          # no progress bar when stderr is not a terminal


def test_reproduce_writes_every_figure_and_a_self_contained_report(tmp_path, fmu_dir):
    """reproduce (short stop time) writes fig7.png ... fig14.png, metrics.csv/.md and a
    report.html that parses as HTML and embeds all eight figures as data URIs."""
    from html.parser import HTMLParser
    out = wavecosim("reproduce", "--scenarios", "planar", "--out", tmp_path, "--set", "stop=0.05",
                    "--fmus", fmu_dir)
    assert out.returncode == 0, out.stderr
    for n in range(7, 15):
        assert (tmp_path / f"fig{n}.png").read_bytes()[:4] == b"\x89PNG"

    class Collect(HTMLParser):
        def __init__(self):
            super().__init__()
            self.images, self.headings, self.stack = [], [], []

        def handle_starttag(self, tag, attrs):
            if tag not in ("meta", "img", "br", "hr", "link", "input"):   # void elements
                self.stack.append(tag)
            if tag == "img":
                self.images.append(dict(attrs)["src"])

        def handle_endtag(self, tag):
            assert self.stack and self.stack[-1] == tag, f"unbalanced </{tag}>"
            self.stack.pop()

        def handle_data(self, data):
            if self.stack and self.stack[-1] == "h2":
                self.headings.append(data)

    page = Collect()
    page.feed((tmp_path / "report.html").read_text())
    # the paper's 8 figures, the contact force beside the tip error of the 16 wall runs, the
    # energies beside it of the 20 network runs
    assert len(page.images) == 8 + 16 + 20 and all(s.startswith("data:image/png;base64,")
                                              for s in page.images)
    assert [f"Fig. {n}" for n in range(7, 15)] == [h for h in page.headings if h.startswith("Fig.")]
    assert "Contact with the world: walls" in page.headings
    assert "Imperfect networks between the computers" in page.headings
    rows = (tmp_path / "metrics.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 7 + 16 + 20 and rows[0].startswith("scenario,verdict,diverged_at,")
    assert "stable,trend,envelope_rate,period,amplitude_x" in rows[0]


def test_validate_lists_problems_and_exits_nonzero(tmp_path, fmu_dir):
    """validate: 0 for the built FMUs; for an FMU whose model description is broken it prints
    the problem and exits with the number of problems."""
    import zipfile
    good = wavecosim("validate", "--fmus", fmu_dir)
    assert good.returncode == 0 and good.stdout.count(": valid") == len(FMUS) == 8
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(Path(fmu_dir) / "c2.fmu") as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'initial="calculated"', b'initial="exact"', 1)
            dst.writestr(item, data)
    out = wavecosim("validate", bad, Path(fmu_dir) / "c1.fmu")
    assert out.returncode >= 1 and "bad.fmu:" in out.stderr
    missing = wavecosim("validate", tmp_path / "none.fmu")
    assert missing.returncode == 1 and "not found (build the FMUs with `wavecosim build`)" in missing.stderr


def test_validate_refuses_a_file_that_is_not_an_fmu(tmp_path, fmu_dir):
    """A file that is no zip archive, and a zip archive without a model description: one line
    on stderr naming the file and what it is not, exit code 2, no traceback, and no verdict
    printed for the good FMU given with it."""
    text = tmp_path / "notes.fmu"
    text.write_text("not an archive\n")
    import zipfile
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("readme.txt", "no model description")
    for bad, says in ((text, "is not a readable zip archive"),
                      (empty, "is not an FMU: the archive has no modelDescription.xml")):
        out = wavecosim("validate", Path(fmu_dir) / "c1.fmu", bad)
        assert out.returncode == 2, out.stderr
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("wavecosim: error: ")
        assert str(bad) in lines[0] and says in lines[0]
        assert out.stdout == ""


@pytest.mark.parametrize("umask", [0o022, 0o002])
def test_output_files_get_the_permissions_of_the_umask(tmp_path, umask):
    """Result files (CSV, JSON, PNG, animation) are created 0666 less the umask, as any program's files
    (0644 with umask 022, 0664 with 002), not the 0600 of a temporary file."""
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-c", f"import os, sys; os.umask({umask}); from wavecosim.cosim.app.cli.cli "
         "import main; sys.exit(main(sys.argv[1:]))", "run", "fig7", "--backend", "inprocess",
         "--set", "stop=0.01", "--out", str(out), "--quiet"],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    modes = {f.name: f.stat().st_mode & 0o777 for f in out.iterdir()}
    assert modes == dict.fromkeys(["fig7.csv", "fig7.json", "fig7.png", "fig7.arm.html"],
                                  0o666 & ~umask)


def test_reproduce_on_worker_processes_equals_one_after_the_other(tmp_path, fmu_dir):
    """reproduce --jobs 2 (its default here: one per core) and --jobs 1 write the same files
    byte for byte: every run's CSV, JSON but its wall time, PNG and animation, the paper's
    figures and metrics.csv (short stop time)."""
    outs = {}
    for jobs in ("1", "2"):
        outs[jobs] = tmp_path / f"jobs{jobs}"
        done = wavecosim("reproduce", "--scenarios", "planar", "--out", outs[jobs], "--set",
                         "stop=0.05", "--fmus",
                         fmu_dir, "--jobs", jobs, "--quiet")
        assert done.returncode == 0, done.stderr
    names = sorted(p.name for p in outs["1"].iterdir() if p.name != "report.html")
    assert names == sorted(p.name for p in outs["2"].iterdir() if p.name != "report.html")
    assert len([n for n in names if n.endswith(".csv")]) == 1 + 43    # metrics.csv + 43 runs
    for name in names:
        a, b = (outs[j] / name for j in ("1", "2"))
        if name.endswith(".json"):
            ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
            ja.pop("wall_time"), jb.pop("wall_time")
            assert ja == jb, name
        else:
            assert a.read_bytes() == b.read_bytes(), name


def test_a_closed_pipe_ends_the_command_quietly(monkeypatch, capsys):
    """`wavecosim scenarios | head -1`: when the reader has gone, the command stops with 141
    (128 + SIGPIPE) and no error message, instead of "wavecosim: error: Broken pipe"."""
    import io
    from wavecosim.cosim.app.cli.cli import main
    r, w = os.pipe()
    os.close(r)                                   # the reader is gone
    out = io.TextIOWrapper(os.fdopen(w, "wb", buffering=0), write_through=True)
    monkeypatch.setattr(sys, "stdout", out)
    assert main(["scenarios"]) == 141
    assert capsys.readouterr().err == ""


def test_reproduce_refuses_a_number_of_jobs_below_one(tmp_path):
    """reproduce --jobs 0: exit 2, naming the option and what it expects; nothing written."""
    out = wavecosim("reproduce", "--jobs", "0", "--out", tmp_path / "out")
    assert out.returncode == 2
    assert "argument --jobs: expected a number of processes > 0, got '0'" in out.stderr
    assert not (tmp_path / "out").exists()


def test_flavour_picks_the_fmus_and_refuses_a_folder_of_the_other(tmp_path, fmu_dir,
                                                                  compiled_dir):
    """``--flavour`` with ``--fmus``: FMUs of that flavour run (0.02 s of fig13, the two
    flavours' CSVs identical byte for byte); a folder of the other flavour is refused, exit 2,
    in one line naming the FMU, both flavours and the command that builds the asked one."""
    runs = {}
    for flavour, folder in (("python", fmu_dir), ("compiled", compiled_dir)):
        out = wavecosim("run", "fig13", "--flavour", flavour, "--fmus", folder, "--set",
                        "stop=0.02", "--quiet", "--out", tmp_path / flavour)
        assert out.returncode == 0 and out.stderr == "", out.stderr
        runs[flavour] = (tmp_path / flavour / "fig13.csv").read_bytes()
    assert runs["python"] == runs["compiled"]
    bad = wavecosim("run", "fig13", "--flavour", "python", "--fmus", compiled_dir, "--set",
                    "stop=0.02", "--quiet", "--out", tmp_path / "bad")
    assert bad.returncode == 2
    (line,) = bad.stderr.splitlines()
    assert line.startswith("wavecosim: error: FMU ") and "is of the compiled flavour, the run " \
        "asks for --flavour python" in line and "--flavour python`" in line

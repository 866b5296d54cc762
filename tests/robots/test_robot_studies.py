"""The studies on spatial robots: the linearization agrees with the runs, the animation of a
result file (SPEC sections 10 and 11)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from PIL import Image

from wavecosim.cosim.app.studies.stability import unstable_mode_count
from wavecosim.cosim.app.system.scenarios import build


def test_law_3_on_c2_grows_where_its_run_diverges_and_on_c1_does_not():
    """Mobile manipulator, law (3) at T_d = 6 ms: linearized about the rest at the target, the
    placement "on C#1" has no growing mode (its 4 neutral null-space modes, |lambda| = 1, are
    not counted) and "on C#2" has growing ones; the run of "on C#2" diverges (a joint spins
    past 1000 rad/s) within 0.1 s, as the linearization predicts."""
    name = "mobile-manipulator-reference-law-on-c1"
    on_c1, _ = unstable_mode_count(name, {"placement": "law_on_c1"})
    on_c2, _ = unstable_mode_count(name, {"placement": "law_on_c2"})
    assert on_c1 == 0
    assert on_c2 > 0
    built = build("mobile-manipulator-reference-law-on-c2", {"stop": 0.2}, backend="inprocess")
    result = built.execution().run()
    assert result.status == "unstable" and result.t_end < 0.1, (result.status, result.t_end)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "wavecosim", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_a_spatial_result_animates_to_a_gif_and_a_page(tmp_path):
    """`run` of a spatial scenario writes its figure and 3-D page; `animate` of its CSV writes
    a GIF of 0.3 s at 0.1 simulated s per s and 20 fps (61 frames: the end included) and an
    HTML page of the robot (the spatial player, no planar arm)."""
    done = _cli("run", "mobile-manipulator-wave-no-virtual-inertia", "--backend", "inprocess",
                "--set", "stop=0.3", "--set", "record_every=10", "--no-linear-check",
                "--out", str(tmp_path), "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    csv = tmp_path / "mobile-manipulator-wave-no-virtual-inertia.csv"
    assert csv.with_suffix(".png").is_file()
    page = tmp_path / "mobile-manipulator-wave-no-virtual-inertia.arm.html"
    assert "wavecosim-robot3d" in page.read_text()
    gif = tmp_path / "mm.gif"
    done = _cli("animate", str(csv), "--out", str(gif), "--speed", "0.1", "--quiet",
                cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with Image.open(gif) as image:
        assert image.n_frames == 61
    html = tmp_path / "mm.html"
    done = _cli("animate", str(csv), "--out", str(html), "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    text = html.read_text()
    assert "wavecosim-robot3d" in text and "arm-data" not in text
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_a_spatial_sweep_gives_the_verdicts_of_direct_runs(robot_fmus, tmp_path):
    """`sweep` of the mobile manipulator through its compiled FMUs (the session's), a 2 x 2 grid of T_d (2, 6 ms) and placement (law (3) on C#1, on C#2), 0.3 s: on
    C#1 the run has not yet converged but its error envelope decays (at -3 to -10 1/s); on C#2 it
    diverges within 0.1 s. Each row equals the in-process run of its point: status, verdict,
    trend and t_end exactly, the envelope's rate to 1e-9 1/s (the backends agree bit for bit)."""
    from wavecosim.cosim.app.studies.sweep import read_rows, sweep
    folder = robot_fmus("mobile-manipulator", "compiled")
    name = "mobile-manipulator-reference-law-on-c1"
    summary = sweep(name, [("T_d", [0.002, 0.006]), ("placement", ["law_on_c1", "law_on_c2"])],
                    tmp_path / "sweep", fixed={"stop": 0.3}, workers=0, fmu_dir=folder,
                    quiet=True, plots=False)
    assert (summary["rows"], summary["not_converged"], summary["diverged"]) == (4, 2, 2)
    rows = [{**r, "T_d": float(r["T_d"]), "t_end": float(r["t_end"]),
             "envelope_rate": float(r["envelope_rate"]) if r["envelope_rate"] else None,
             "trend": r["trend"] or None}
            for r in read_rows(tmp_path / "sweep" / "sweep.csv")]
    assert [(r["T_d"], r["placement"]) for r in rows] == [
        (0.002, "law_on_c1"), (0.002, "law_on_c2"), (0.006, "law_on_c1"), (0.006, "law_on_c2")]
    for row in rows:
        built = build(name, {"stop": 0.3, "T_d": row["T_d"], "placement": row["placement"]},
                      backend="inprocess")
        result = built.execution().run()
        m = built.metrics(result)
        evidence = m["evidence"] or {}
        assert (row["status"], row["verdict"], row["trend"]) == \
            (result.status, m["verdict"], evidence.get("trend"))
        assert row["t_end"] == pytest.approx(float(result.t_end), abs=1e-12)
        if row["placement"] == "law_on_c1":
            assert (row["verdict"], row["trend"]) == ("not-converged", "decaying")
            assert row["envelope_rate"] == pytest.approx(evidence["envelope_rate"], abs=1e-9)
            assert -10.0 < row["envelope_rate"] < -3.0
        else:
            assert row["verdict"] == "diverged" and row["t_end"] < 0.1


def _slow_mode_rates(name, overrides, steps=3000, scale=1e-6):
    """The growth rate (1/s) of the largest non-neutral mode of the linearized scenario, and
    that of the nonlinear co-simulation started at the rest state displaced by ``scale``
    along that mode: the slope of log |u . (x_k - x*)| (``u`` its left eigenvector: the
    neutral modes next to it, and every other mode, drop out) over ``steps`` macro steps."""
    import numpy as np
    from scipy.linalg import eig
    from wavecosim.cosim.app.studies.stability import _at_rest, _rest
    from wavecosim.cosim.linearize import NEUTRAL_TOL, jacobian
    with _at_rest(name, overrides, "target", "inprocess", None) as (phi, x0):
        x = _rest(phi, x0, phi.retry)
        w, left, right = eig(jacobian(phi, x).toarray(), left=True)
        modes = np.flatnonzero(np.abs(np.abs(w) - 1) > NEUTRAL_TOL)
        j = modes[np.argmax(np.abs(w[modes]))]
        assert abs(w[j].imag) < 1e-12                     # a real mode: no oscillation
        v, u = right[:, j].real, left[:, j].real
        ex, algorithm = phi.execution, phi.execution.algorithm
        ex.restore(phi._base)
        algorithm.set_state_vector(x + scale * v / np.max(np.abs(v)))
        y = []
        for k in range(steps):
            ex.advance(1)
            if k % 100 == 99:
                y.append(u @ (np.array(algorithm.state_vector()) - x))
    t = np.arange(1, len(y) + 1) * 100 * phi.step
    return float(np.log(abs(w[j])) / phi.step), float(np.polyfit(t, np.log(np.abs(y)), 1)[0])


def test_law_3_on_c1_critical_delay_of_the_upper_body_linearized_and_run():
    """The upper body, law (3) on C#1: the scan's count (growth faster than 0.1 1/s, the
    circle |z| = 1 + 1e-5) has no growing mode at 9.3 ms and one at 9.4 ms, as the scan
    `critical-delay upper-body-reference-law-on-c1 --placement law_on_c1 --every 10` finds.
    That mode is real (the self-motion of the redundant robot, slower than any other): it
    crosses |lambda| = 1 between 8.8 and 9.0 ms, and the nonlinear co-simulation started at
    rest plus 1e-6 along it decays at 8.8 ms and grows at 9.0 ms, at the linearization's
    rates (-0.0214 and +0.0262 1/s) to 10 %: the runs either side of the crossing. (The
    scenario's own 8 s runs do not see so slow a mode: they converge to 20 ms.)"""
    name = "upper-body-reference-law-on-c1"
    below, _ = unstable_mode_count(name, {"placement": "law_on_c1", "T_d": 0.0093})
    above, _ = unstable_mode_count(name, {"placement": "law_on_c1", "T_d": 0.0094})
    assert (below, above) == (0, 1)
    for T_d, predicted in ((0.0088, -0.0214), (0.009, 0.0262)):
        lin, run = _slow_mode_rates(name, {"placement": "law_on_c1", "T_d": T_d})
        assert lin == pytest.approx(predicted, abs=5e-4)
        assert run == pytest.approx(lin, rel=0.10), (T_d, lin, run)


@pytest.mark.soak
def test_the_scan_finds_the_upper_bodys_critical_delays_over_0_to_50_ms(tmp_path):
    """`critical-delay upper-body-reference-law-on-c1 --every 10 --linear-only` over 0-50 ms
    (every 1 ms, then each 0.1 ms of the bracket; about 15 minutes on one core): law (3) on C#1
    converges at every delay linearized up to 9.3 ms and grows from 9.4 ms at every one to 50
    ms; "cross" converges at every one; on C#2 it converges to 0.5 ms and grows from 0.6 ms.
    Run with `pytest -m soak -k upper_bodys_critical`."""
    import json
    done = subprocess.run([sys.executable, "-m", "wavecosim", "critical-delay",
                           "upper-body-reference-law-on-c1", "--every", "10", "--linear-only",
                           "--workers", "0", "--out", str(tmp_path), "--quiet"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=3600)
    assert done.returncode == 0, done.stderr
    scans = {s["placement"]: s for s in
             json.loads((tmp_path / "critical_delay.json").read_text())["linearized"]}
    assert scans["law_on_c1"]["critical"] == pytest.approx(0.0094)
    assert scans["law_on_c1"]["unstable_intervals"] == [[pytest.approx(0.0094), 0.05]]
    assert scans["cross"]["critical"] is None and not scans["cross"]["errors"]
    assert scans["law_on_c2"]["critical"] == pytest.approx(0.0006)


@pytest.mark.soak
def test_the_upper_bodys_wave_loop_is_linearized_about_its_sagging_rest():
    """The upper body's Section VI loop rests 0.09 rad below the target on its spine: Newton
    from the guess at the target fails, and starts again from the run's state after 4 s
    (`stability.RETRY_SETTLE`), where it finds the rest; no mode grows faster than 0.1 1/s
    at 6 ms. About a minute and a half."""
    count, (rest, _) = unstable_mode_count("upper-body-wave-no-virtual-inertia", {})
    assert count == 0 and len(rest) > 0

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

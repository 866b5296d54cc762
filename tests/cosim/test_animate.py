"""The arm animations as a user sees them: pages opened in headless Chromium and screenshots
checked pixel by pixel against the recorded joints, GIF frames read back, bad input refused.

The drawn tip, base joint and target are found by their marker colours (`animate.MARKERS`);
where they should be comes from the recorded joint angles through the plant's kinematics and
the view stored in the page (scale, origin). Chromium is required in CI (`.ci/run` installs
it); elsewhere its tests are skipped, with the reason in pytest's summary.
"""

import json
import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from wavecosim.cosim.app.report.animate import MARKERS
from wavecosim.cosim.app.report.arm_motion import frame_times
from wavecosim.plant import PlanarArm

#: Pixel tolerances: Chromium draws the markers where told to within rounding (positions are
#: stored to 0.1 mm, 0.05 px here); matplotlib snaps markers to whole pixels and the GIF's
#: palette moves edge colours, hence its wider tolerance.
HTML_PX = 1.0
GIF_PX = 2.0
ARM = PlanarArm()


def wavecosim(*args, env=None):
    return subprocess.run([sys.executable, "-m", "wavecosim", *map(str, args)],
                          capture_output=True, text=True, timeout=300, env=env)


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, k] for k, c in enumerate(header)}


def recorded(columns, t):
    """The recorded row at time ``t`` (to 10 us): (q, tip (x, y), e_true (x, y, phi))."""
    k = int(np.argmin(np.abs(columns["time"] - t)))
    assert abs(columns["time"][k] - t) < 1e-5
    q = [columns[f"q[{i}]"][k] for i in (1, 2, 3)]
    e = [columns[f"e_true.{a}"][k] for a in ("x", "y", "phi")]
    return q, ARM.forward_kinematics(q)[:2], e


def page_data(html_text):
    """The data of every animation of a page, in page order."""
    return [json.loads(m) for m in re.findall(
        r'<script type="application/json" class="arm-data">(.*?)</script>', html_text, re.S)]


def near(image, colour, tol):
    """The pixels of ``image`` within ``tol`` of ``colour`` in every channel (compared in
    uint8: no wide copy of a large screenshot)."""
    mask = np.ones(image.shape[:2], bool)
    for c in range(3):
        channel = image[..., c]
        mask &= (channel >= max(colour[c] - tol, 0)) & (channel <= min(colour[c] + tol, 255))
    return mask


def clusters(points, min_area=25):
    """Centroids ``(x, y)`` (pixel-centre coordinates) and sizes of the 4-connected groups of
    pixel ``points`` (N x 2: x, y) of at least ``min_area`` pixels, largest first."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    if not len(points):
        return []
    pairs = cKDTree(points).query_pairs(1.0, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                       shape=(len(points), len(points)))
    _, labels = connected_components(graph, directed=False)
    found = []
    for k in np.unique(labels):
        group = points[labels == k]
        if len(group) >= min_area:
            found.append((group[:, 0].mean() + 0.5, group[:, 1].mean() + 0.5, len(group)))
    return sorted(found, key=lambda b: -b[2])


def blobs(image, colour, tol=12, min_area=25):
    """The regions of ``image`` (RGB array) within ``tol`` of ``colour``: `clusters`."""
    ys, xs = np.nonzero(near(image, colour, tol))
    return clusters(np.column_stack([xs, ys]), min_area)


#: Run in a child process: the pixels of each colour in a screenshot, as JSON.
_PIXELS = """
import json, sys
import numpy as np
from PIL import Image
colours, tol = json.loads(sys.argv[2]), int(sys.argv[3])
image = np.asarray(Image.open(sys.argv[1]).convert("RGB"))
out = {}
for name, colour in colours.items():
    mask = np.ones(image.shape[:2], bool)
    for c in range(3):
        channel = image[..., c]
        mask &= (channel >= max(colour[c] - tol, 0)) & (channel <= min(colour[c] + tol, 255))
    ys, xs = np.nonzero(mask)
    out[name] = [xs.tolist(), ys.tolist()]
print(json.dumps(out))
"""


def page_blobs(path, colours, tol=12):
    """`blobs` of each of ``colours`` (name -> RGB) in a tall screenshot, whose pixels are read
    by a child process: this one stays small (its peak memory is the floor of the peak of every
    process it starts later, which the soak test's memory bound measures)."""
    out = subprocess.run([sys.executable, "-c", _PIXELS, str(path), json.dumps(colours),
                          str(tol)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return {name: clusters(np.column_stack(xy)) if xy[0] else []
            for name, xy in json.loads(out.stdout).items()}


def load(path):
    from PIL import Image
    return np.asarray(Image.open(path).convert("RGB"))


@pytest.fixture(scope="module")
def chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed; CI needs it (.ci/run: apt-get install "
                        "chromium)")
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    return exe


def browse(chromium, tmp_path, url, *, screenshot=None, size=(1000, 520), dump=False,
           read=True):
    """Load ``url`` headless (virtual time: a played animation runs to its end); return the
    screenshot as an RGB array (``read``), or the DOM after the scripts ran."""
    args = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--hide-scrollbars", f"--user-data-dir={tmp_path / 'chromium'}",
            "--virtual-time-budget=5000", f"--window-size={size[0]},{size[1]}"]
    if dump:
        out = subprocess.run([*args, "--dump-dom", url], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, out.stderr
        return out.stdout
    shot = tmp_path / (screenshot or "shot.png")
    out = subprocess.run([*args, f"--screenshot={shot}", url], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0 and shot.exists(), out.stderr
    return load(shot) if read else None


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Fig. 8 (diverges at 0.29 s) and Fig. 13 cut to 0.4 s, run in-process by the CLI."""
    out = tmp_path_factory.mktemp("runs")
    for args in (["fig8"], ["fig13", "--set", "stop=0.4"]):
        done = wavecosim("run", *args, "--backend", "inprocess", "--out", out, "--quiet")
        assert done.returncode == 0, done.stderr
    return out


def expected_pixel(view, base_px, xy):
    return (base_px[0] + view["scale"] * xy[0], base_px[1] - view["scale"] * xy[1])


def assert_at(found, expected, tol, what):
    assert math.dist(found[:2], expected) <= tol, (f"{what} drawn at {found[:2]}, expected "
                                                   f"{expected}")


def test_run_writes_an_animation_of_the_recorded_joints(runs):
    """run writes DIR/<name>.arm.html beside the CSV: one self-contained page (no external
    resource) whose frames are the recorded rows, the last row included, at most 300."""
    for name, rows_end in (("fig8", None), ("fig13", 0.4)):
        page = (runs / f"{name}.arm.html").read_text()
        assert not re.search(r'(src|href)="(http|//)', page) and "<script src" not in page
        (data,) = page_data(page)
        panel = data["panels"][0]
        columns = read_csv(runs / f"{name}.csv")
        assert len(panel["time"]) <= 300 and panel["time"][0] == 0.0
        assert panel["time"][-1] == pytest.approx(columns["time"][-1], abs=1e-5)
        for k in (0, len(panel["time"]) // 2, -1):
            _, tip, _ = recorded(columns, panel["time"][k])
            assert math.dist(panel["joints"][k][-2:], tip) < 1e-4     # stored to 0.1 mm
        assert (panel["virtual"] is None) == (name == "fig8")


def test_prefixed_columns_of_a_system_written_out_give_the_same_motion(runs):
    """A table whose columns carry component prefixes and no e_true (a system written out
    component by component, an SSP run: plant.q[i], c1.qv[1], c1.e_ctrl.*) gives the same arm,
    virtual arm and, from f(q1, q_v) + e_ctrl, the same target as the named run (1e-12 m),
    but at the stop row: there e_ctrl and q_v are C#1's last sample (held) while q1 is the
    plant's at t = stop, one sample later, so the target found is off by the arm's motion in
    one sample (here 3.4e-6 m; 1e-5 m allowed)."""
    from wavecosim.cosim.app.report.arm_motion import arm_motion
    columns = read_csv(runs / "fig13.csv")
    renamed = {"time": columns["time"],
               **{f"plant.q[{i}]": columns[f"q[{i}]"] for i in (1, 2, 3)},
               "c1.qv[1]": columns["qv[1]"],
               **{f"c1.e_ctrl.{a}": columns[f"e_ctrl.{a}"] for a in ("x", "y", "phi")}}
    named, written_out = arm_motion(columns, arm=ARM), arm_motion(renamed, arm=ARM)
    assert np.array_equal(named.joints, written_out.joints)
    assert np.array_equal(named.virtual, written_out.virtual)
    assert np.max(np.abs(named.target[:-1] - written_out.target[:-1])) < 1e-12
    assert np.max(np.abs(named.target[-1] - written_out.target[-1])) < 1e-5


def test_frame_times_of_a_video():
    """A video shows ceil(duration / every) + 1 frames, the end included."""
    assert len(frame_times(0.0, 0.2936, 0.05)) == 7
    assert frame_times(0.0, 0.2936, 0.05)[-1] == 0.2936
    assert len(frame_times(0.0, 0.3, 0.05)) == 7            # a whole number of intervals


def test_html_frame_in_chromium_shows_the_arm_at_the_recorded_pose(chromium, runs, tmp_path):
    """fig13.arm.html?t=T (T a frame time) in Chromium: base joint at the view's origin, tip
    and target cross where the recorded joints and target put them, each within 1 px; the
    page's readout shows that time and the recorded tip error to 0.01 mm."""
    page = runs / "fig13.arm.html"
    (data,) = page_data(page.read_text())
    view, times = data["view"], data["panels"][0]["time"]
    t = times[len(times) // 8]                               # early: tip far from target
    image = browse(chromium, tmp_path, f"{page.as_uri()}?t={t}")
    canvas = image[:view["height"], :view["width"]]
    (base, *_), (tip, *_), (target, *_) = (blobs(canvas, MARKERS[k]) for k in
                                           ("base", "tip", "target"))
    assert_at(base, tuple(view["origin"]), HTML_PX, "base")
    columns = read_csv(runs / "fig13.csv")
    _, tip_xy, e = recorded(columns, t)
    assert_at(tip, expected_pixel(view, base, tip_xy), HTML_PX, "tip")
    target_xy = (tip_xy[0] + e[0], tip_xy[1] + e[1])
    assert math.dist(tip_xy, target_xy) * view["scale"] > 25          # apart on the screen
    assert_at(target, expected_pixel(view, base, target_xy), HTML_PX, "target")
    dom = browse(chromium, tmp_path, f"{page.as_uri()}?t={t}", dump=True)
    shown = re.search(r'class="readout">t = ([0-9.]+) s, tip error ([0-9.]+) mm', dom)
    assert float(shown[1]) == pytest.approx(t, abs=1e-4)
    assert float(shown[2]) == pytest.approx(1e3 * math.hypot(e[0], e[1]), abs=0.006)


def test_played_to_the_end_fig8_shows_the_diverged_arm(chromium, runs, tmp_path):
    """fig8.arm.html?play&speed=1 plays (in virtual time) to its end and stops there: the tip
    is drawn at the last recorded pose (within 1 px), over 0.5 m from the target, and the
    readout shows the last time."""
    page = runs / "fig8.arm.html"
    (data,) = page_data(page.read_text())
    view, panel = data["view"], data["panels"][0]
    image = browse(chromium, tmp_path, f"{page.as_uri()}?play&speed=1")
    canvas = image[:view["height"], :view["width"]]
    (base, *_), (tip, *_) = blobs(canvas, MARKERS["base"]), blobs(canvas, MARKERS["tip"])
    columns = read_csv(runs / "fig8.csv")
    _, tip_xy, e = recorded(columns, panel["time"][-1])
    assert_at(tip, expected_pixel(view, base, tip_xy), HTML_PX, "tip")
    assert math.hypot(e[0], e[1]) > 0.5
    dom = browse(chromium, tmp_path, f"{page.as_uri()}?play&speed=1", dump=True)
    assert f'class="readout">t = {panel["time"][-1]:.4f} s' in dom and ">Play</button>" in dom


def test_compare_draws_both_runs_in_step_at_one_scale(chromium, runs, tmp_path):
    """animate --compare fig8 fig13 --out cmp.html: two panels, one view; at t = 0.25 each
    panel's tip is at its own run's recorded tip at the same frame time (within 1 px)."""
    out = wavecosim("animate", "--compare", runs / "fig8.csv", runs / "fig13.csv", "--out",
                    tmp_path / "cmp.html")
    assert out.returncode == 0, out.stderr
    (data,) = page_data((tmp_path / "cmp.html").read_text())
    view = data["view"]
    image = browse(chromium, tmp_path, f"{(tmp_path / 'cmp.html').as_uri()}?t=0.25")
    for k, name in enumerate(("fig8", "fig13")):
        canvas = image[:view["height"], k * view["width"]:(k + 1) * view["width"]]
        times = np.array(data["panels"][k]["time"])
        t = times[times <= 0.25 + 1e-9][-1]
        _, tip_xy, _ = recorded(read_csv(runs / f"{name}.csv"), t)
        (base, *_), (tip, *_) = blobs(canvas, MARKERS["base"]), blobs(canvas, MARKERS["tip"])
        assert_at(base, tuple(view["origin"]), HTML_PX, f"{name} base")
        assert_at(tip, expected_pixel(view, base, tip_xy), HTML_PX, f"{name} tip")


def test_wall_and_contact_force_are_drawn(chromium, tmp_path):
    """A synthetic result with F_ext columns and a wall in its JSON: the wall is a grey line
    at its x (within 1.5 px) and the force a purple arrow from the tip along -x, 0.15 m long
    at the peak force (its far end within 3 px), at the tip's height (within 1 px)."""
    q0 = list(ARM_Q0)
    tip = ARM.forward_kinematics(q0)
    wall_x = tip[0] + 0.002
    t = np.linspace(0.0, 0.1, 11)
    cols = {"time": t, **{f"q[{i + 1}]": np.full(11, q0[i]) for i in range(3)},
            **{f"e_true.{a}": np.zeros(11) for a in ("x", "y", "phi")},
            "F_ext.x": -np.linspace(0.0, 20.0, 11), "F_ext.y": np.zeros(11),
            "F_ext.phi": np.zeros(11)}
    csv = tmp_path / "wall.csv"
    csv.write_text(",".join(cols) + "\n" + "\n".join(
        ",".join(repr(float(cols[c][k])) for c in cols) for k in range(11)) + "\n")
    csv.with_suffix(".json").write_text(json.dumps({"verdict": "converged", "environment": [
        {"kind": "wall", "point": [wall_x, 0.0], "normal": [-1.0, 0.0]}]}))
    assert wavecosim("animate", csv, "--out", tmp_path / "wall.html").returncode == 0
    (data,) = page_data((tmp_path / "wall.html").read_text())
    view = data["view"]
    image = browse(chromium, tmp_path, f"{(tmp_path / 'wall.html').as_uri()}?t=0.1")
    canvas = image[:view["height"], :view["width"]]
    (base, *_) = blobs(canvas, MARKERS["base"])
    tip_px = expected_pixel(view, base, tip[:2])
    wall = near(canvas, (0x8a, 0x8a, 0x8a), 6)
    line = np.nonzero(wall.sum(axis=0) > view["height"] / 2)[0]   # columns grey top to bottom
    assert 1 <= len(line) <= 4
    assert abs(line.mean() + 0.5 - expected_pixel(view, base, (wall_x, 0))[0]) <= 1.5
    purple = near(canvas, (150, 0, 150), 12)
    ys, xs = np.nonzero(purple)
    assert abs(xs.min() - (tip_px[0] - 0.15 * view["scale"] - 9)) <= 3
    assert xs.max() < tip_px[0] and abs(ys.mean() + 0.5 - tip_px[1]) <= 1.0


ARM_Q0 = (75 * math.pi / 180, -90 * math.pi / 180, -45 * math.pi / 180)


def test_report_shows_a_working_animation_of_every_scenario(chromium, tmp_path):
    """reproduce (in-process, 0.3 s): report.html?t=0.2 holds one animation per scenario (the
    paper's, then the walls and the networks), in order; in Chromium (one screenshot of the whole page), each
    shows its tip where that run's recorded joints put it at the frame shown (within 1 px);
    each player started (data-ready) and shows that time."""
    from wavecosim.cosim.app.system.scenarios import ALL_SCENARIOS
    out = wavecosim("reproduce", "--scenarios", "planar", "--backend", "inprocess", "--set", "stop=0.3", "--out",
                    tmp_path, "--quiet")
    assert out.returncode == 0, out.stderr
    report = tmp_path / "report.html"
    widgets = page_data(report.read_text())
    assert [w["panels"][0]["title"] for w in widgets] == [s.name for s in ALL_SCENARIOS]
    # the whole page in one screenshot (about 50,000 px tall with every scenario)
    browse(chromium, tmp_path, f"{report.as_uri()}?t=0.2", size=(1100, 60000),
           screenshot="report.png", read=False)
    found = page_blobs(tmp_path / "report.png", {k: MARKERS[k] for k in ("base", "tip")})
    bases = sorted(found["base"], key=lambda b: b[1])
    assert len(bases) == len(ALL_SCENARIOS)
    shown = []
    for scenario, data, base in zip(ALL_SCENARIOS, widgets, bases):
        view, times = data["view"], np.array(data["panels"][0]["time"])
        t = times[times <= 0.2 + 1e-9][-1]         # law (3) on C#2 diverged at 0.027 s
        shown.append(f"{t:.4f}")
        _, tip_xy, _ = recorded(read_csv(tmp_path / f"{scenario.name}.csv"), t)
        want = expected_pixel(view, base, tip_xy)
        nearest = min(found["tip"], key=lambda b: math.dist(b[:2], want))
        assert_at(nearest, want, HTML_PX, f"{scenario.name} tip")
    dom = browse(chromium, tmp_path, f"{report.as_uri()}?t=0.2", dump=True)
    assert dom.count('data-ready="1"') == len(ALL_SCENARIOS)
    assert re.findall(r'class="readout">t = ([0-9.]+) s', dom) == shown


def test_gif_of_fig8_frames_and_first_and_last_pose(runs, tmp_path):
    """animate fig8.csv --fps 10 --speed 0.5: ceil(t_end / 0.05) + 1 frames, 100 ms each; the
    first frame's tip at the start pose, the last frame's at the diverged end pose (each within
    2 px), over 100 px apart: the divergence is visible."""
    from PIL import Image

    from wavecosim.cosim.app.report.animate import file_motion
    from wavecosim.cosim.app.report.arm_motion import fit_view
    gif = tmp_path / "fig8.gif"
    out = wavecosim("animate", runs / "fig8.csv", "--fps", 10, "--speed", 0.5, "--out", gif)
    assert out.returncode == 0, out.stderr
    columns = read_csv(runs / "fig8.csv")
    t_end = columns["time"][-1]
    view = fit_view([file_motion(runs / "fig8.csv", every=0.05)])
    im = Image.open(gif)
    assert im.n_frames == math.ceil(t_end / 0.05 - 1e-9) + 1 == 7
    assert im.info["duration"] == 100
    drawn = []
    for frame, t in ((0, 0.0), (im.n_frames - 1, t_end)):
        im.seek(frame)
        image = np.asarray(im.convert("RGB"))
        assert image.shape == (view.height, view.width, 3)
        (tip, *_) = blobs(image, MARKERS["tip"], tol=30)
        _, tip_xy, _ = recorded(columns, t)
        assert_at(tip, tuple(float(v) for v in view.pixel(*tip_xy)), GIF_PX, f"tip at {t}")
        drawn.append(tip)
    assert math.dist(drawn[0][:2], drawn[1][:2]) > 100


def test_mp4_where_ffmpeg_exists(runs, tmp_path):
    """With ffmpeg, --out x.mp4 writes an MP4 (an ISO media file: 'ftyp' at byte 4). CI
    installs ffmpeg (.ci/run) and fails here without it; elsewhere it is skipped."""
    if shutil.which("ffmpeg") is None:
        if os.environ.get("CI"):
            pytest.fail("ffmpeg is not installed; CI needs it (.ci/run: apt-get install ffmpeg)")
        pytest.skip("ffmpeg is not installed (Debian: apt-get install ffmpeg)")
    out = wavecosim("animate", runs / "fig8.csv", "--out", tmp_path / "fig8.mp4")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "fig8.mp4").read_bytes()[4:8] == b"ftyp"


@pytest.mark.parametrize("content, args, message", [
    (None, [], "missing.csv: no such result file"),
    ("time,a,b\n0,1,2\n", [], "has no joint columns q[1], q[2], ... (columns: time, a, b)"),
    ("time,q[1],q[3]\n0,1,2\n", [], "has no column q[2]"),
    ("time,q[1],q[2],q[3]\n", [], "has no rows"),
    ("", [], "empty file, expected a result table"),
    ("time,q[1],q[2]\n0,1,2\n", [], "has 2 joints but the link lengths are [0.5, 0.5, 0.3]"),
    ("time,q[1],q[2],q[3]\n0,1,2,3\n", ["--out", "x.mp4"], "writing an MP4 needs ffmpeg"),
    ("time,q[1],q[2],q[3]\n0,1,2,3\n", ["--out", "x.png"], "unknown format '.png'"),
])
def test_bad_input_is_one_line_naming_what_is_missing_and_exit_2(tmp_path, content, args,
                                                                 message):
    """Each refusal: exit 2, one line on stderr naming the file and what it lacks (an MP4
    without ffmpeg: PATH has none here), nothing written."""
    csv = tmp_path / "missing.csv"
    if content is not None:
        csv.write_text(content)
    env = {**os.environ, "PATH": str(tmp_path)}          # no ffmpeg on it
    out = wavecosim("animate", csv, *[tmp_path / a if a.startswith("x.") else a for a in args],
                    env=env)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == (["missing.csv"] if content is not None
                                                          else [])


def test_a_wall_run_draws_its_wall_and_the_contact_force(tmp_path):
    """A wall scenario's run (stiff wall, Section VI, 0.3 s in-process) writes the wall into
    its JSON ("environment": the wall through x(q0) + 0.08 m, normal -x) and its animation
    carries that wall and the recorded contact force: the force column's largest |F_ext.x|
    is the run's (above 10 N: the tip reached the wall)."""
    from wavecosim.cosim.app.system.contact import WALL_X
    out = wavecosim("run", "stiff-wall-wave-no-virtual-inertia", "--backend", "inprocess",
                    "--set", "stop=0.3", "--out", tmp_path, "--quiet", "--no-linear-check")
    assert out.returncode == 0, out.stderr
    name = "stiff-wall-wave-no-virtual-inertia"
    (wall,) = json.loads((tmp_path / f"{name}.json").read_text())["environment"]
    assert wall["kind"] == "wall" and wall["normal"] == [-1.0, 0.0]
    assert wall["point"][0] == pytest.approx(WALL_X, abs=1e-12)
    (data,) = page_data((tmp_path / f"{name}.arm.html").read_text())
    (drawn,) = data["panels"][0]["environment"]
    assert drawn["kind"] == "wall" and drawn["point"][0] == pytest.approx(WALL_X, abs=1e-4)
    columns = read_csv(tmp_path / f"{name}.csv")
    assert np.max(np.abs(columns["F_ext.x"])) > 10.0


def _planar_chain(lengths, q):
    """Base, joints and tip of a planar chain (relative angles), written out here: the
    positions the page must store."""
    points, x, y, angle = [(0.0, 0.0)], 0.0, 0.0, 0.0
    for l, qi in zip(lengths, q):
        angle += qi
        x, y = x + l * math.cos(angle), y + l * math.sin(angle)
        points.append((x, y))
    return points


@pytest.mark.parametrize("joints, lengths, json_l", [
    (2, (0.4, 0.25), None),              # no JSON, and not the default robot's 3 links
    (3, (0.6, 0.4, 0.2), [0.5, 0.5, 0.3]),   # --lengths over the JSON's own
])
def test_lengths_give_the_arm_its_links(tmp_path, capsys, joints, lengths, json_l):
    """``animate RESULT.csv --lengths L1,L2,... --out arm.html``: the page draws the recorded
    joint angles with those link lengths, for a result without a JSON (here 2 joints, which the
    default robot could not draw) and over the lengths a JSON beside the CSV names: every
    frame's base, joints and tip at the positions of that chain (written out in the test), to
    the 0.1 mm the page stores them to."""
    from wavecosim.cosim.app.cli.cli import main
    t = np.linspace(0.0, 0.2, 21)
    q = np.array([0.3 + 2.0 * t + 0.5 * i * np.sin(7 * t) for i in range(joints)]).T
    csv = tmp_path / "arm.csv"
    header = ",".join(["time"] + [f"q[{i + 1}]" for i in range(joints)])
    np.savetxt(csv, np.column_stack([t, q]), delimiter=",", header=header, comments="")
    if json_l is not None:
        csv.with_suffix(".json").write_text(json.dumps({"parameters": {"l": json_l}}))
    page = tmp_path / "arm.html"
    code = main(["animate", str(csv), "--lengths", ",".join(map(str, lengths)),
                 "--out", str(page)])
    assert code == 0, capsys.readouterr().err
    assert f"wrote {page} (21 frames in all)" in capsys.readouterr().out
    (data,) = page_data(page.read_text())
    panel = data["panels"][0]
    assert panel["time"] == pytest.approx(t.tolist(), abs=1e-9)
    for k in range(len(t)):
        expected = [c for point in _planar_chain(lengths, q[k]) for c in point]
        assert panel["joints"][k] == pytest.approx(expected, abs=0.6e-4), k

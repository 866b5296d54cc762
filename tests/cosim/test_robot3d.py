"""The 3-D animation of a spatial robot as a user sees it: pages opened in headless Chromium,
driven over the DevTools protocol (real drag and wheel events, every network request and
console message recorded), the drawn markers found in screenshots where the page's camera, in
Python, puts the recorded points; GIF frames read back; bad input refused.

The robots are made here with numpy (a 4-joint chain swinging, an upper body with two arms):
the module animates world positions, whatever computed them. Chromium and ffmpeg are required
in CI (`.ci/run` installs them; with $CI set their tests fail without them); elsewhere those
tests are skipped, with the reason in pytest's summary.
"""

import base64
import json
import math
import os
import re
import select
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from wavecosim.cosim.app.report import robot3d
from wavecosim.cosim.app.report.robot3d import (BOTTOM, MARKERS, ORBIT, PAD, PANEL, TOP, ZOOM,
                                                Camera, Plane, RobotMotion3D, frame_rows,
                                                robot_motion_fragment, robot_motion_html,
                                                robot_player_script, unpack,
                                                write_robot_motion_html)
from wavecosim.cosim.errors import ConfigurationError

#: Pixel tolerances: Chromium draws a marker where told to within rounding (positions stored to
#: 0.1 mm, well under 0.1 px here); matplotlib snaps to pixels and the GIF's palette moves edge
#: colours, hence the wider tolerance for the video.
HTML_PX = 1.0
GIF_PX = 2.0


# ---- the robots of the tests ---------------------------------------------------------------

def rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def chain_points(q) -> np.ndarray:
    """A 4-joint chain: a yaw joint at the origin, a 0.3 m column, three pitch joints with
    links of 0.35, 0.3 and 0.2 m; its 4 joint origins, then the tip."""
    R, p = rot("z", q[0]), np.zeros(3)
    points = [p]
    p = p + R @ [0, 0, 0.3]
    points.append(p)
    for qi, length in zip(q[1:], (0.35, 0.3, 0.2), strict=True):
        R = R @ rot("y", qi)
        p = p + R @ [length, 0, 0]
        points.append(p)
    return np.array(points)


def chain(samples=1000, duration=2.0, *, title="4-joint chain", virtual=False, force=False,
          target=True, offset=(0.0, 0.0, 0.0)):
    """The chain swinging for ``duration`` s; its virtual configuration has joints 3 and 4
    0.2 s late (C#2's joints, as C#1 believes them); a constant target near its end pose; a
    force pushing the tip back along -x, growing to 30 N."""
    t = np.linspace(0.0, duration, samples)

    def q(tt):
        return np.array([0.9 * math.sin(1.5 * tt), -0.5 + 0.3 * math.sin(2 * tt),
                         0.8 + 0.4 * math.sin(2.5 * tt), 0.5 * math.sin(3 * tt)])

    points = np.array([chain_points(q(tt)) for tt in t]) + np.asarray(offset)
    ghost = None
    if virtual:
        ghost = []
        for tt in t:
            qv = q(tt)
            qv[2:] = q(max(tt - 0.2, 0.0))[2:]
            ghost.append(chain_points(qv))
        ghost = np.array(ghost) + np.asarray(offset)
    F = None
    if force:
        F = np.zeros((samples, 3))
        F[:, 0] = -30.0 * t / duration
    return RobotMotion3D(time=t, points=points, parents=(-1, 0, 1, 2, 3), virtual=ghost,
                         labels=("q1", "q2", "q3", "q4", "tip"),
                         target=points[-1, -1] + [0.05, 0.0, 0.08] if target else None,
                         force=F, title=title)


def upper_body(samples=200, duration=1.0, title="upper body"):
    """A tree with two branches: a pelvis fixed 0.9 m above the ground (the root), a chest on
    a yaw joint, two arms (shoulder, elbow, hand); the right hand is the tip."""
    t = np.linspace(0.0, duration, samples)
    frames = []
    for tt in t:
        R = rot("z", 0.4 * math.sin(2 * tt))
        pelvis = np.array([0.0, 0.0, 0.9])
        chest = pelvis + R @ [0, 0, 0.45]
        pts = [pelvis, chest]
        for side, swing in ((1, 0.6 * math.sin(3 * tt)), (-1, -0.8 * math.sin(2.5 * tt))):
            shoulder = chest + R @ [0, 0.2 * side, 0]
            Ra = R @ rot("y", 0.3 + swing)
            elbow = shoulder + Ra @ [0.3, 0, 0]
            hand = elbow + Ra @ rot("y", -0.6) @ [0.28, 0, 0]
            pts += [shoulder, elbow, hand]
        frames.append(pts)
    return RobotMotion3D(time=t, points=np.array(frames), parents=(-1, 0, 1, 2, 3, 1, 5, 6),
                         virtual=None, labels=("waist", "chest", "l_shoulder", "l_elbow",
                                               "l_hand", "r_shoulder", "r_elbow", "tip"),
                         target=None, force=None, title=title)


# ---- reading pages and pictures ------------------------------------------------------------

def page_data(text: str) -> list[dict]:
    """The data of every animation of a page, in page order."""
    return [json.loads(m) for m in re.findall(
        r'<script type="application/json" class="robot3d-data">(.*?)</script>', text, re.S)]


def camera_of(data: dict) -> Camera:
    c = data["camera"]
    return Camera(tuple(c["target"]), c["azimuth"], c["elevation"], c["distance"], c["focal"],
                  tuple(c["centre"]))


def near(image, colour, tol):
    mask = np.ones(image.shape[:2], bool)
    for c in range(3):
        channel = image[..., c].astype(int)
        mask &= np.abs(channel - colour[c]) <= tol
    return mask


def blobs(image, colour, tol=12, min_area=20):
    """Centroids ``(x, y)`` (pixel-centre coordinates) and sizes of the connected regions of
    ``image`` within ``tol`` of ``colour``, largest first."""
    from scipy import ndimage
    labels, count = ndimage.label(near(image, colour, tol))
    found = []
    for k in range(1, count + 1):
        ys, xs = np.nonzero(labels == k)
        if len(xs) >= min_area:
            found.append((xs.mean() + 0.5, ys.mean() + 0.5, len(xs)))
    return sorted(found, key=lambda b: -b[2])


def png(data: bytes) -> np.ndarray:
    import io

    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def assert_at(found, expected, tol, what):
    assert math.dist(found[:2], expected) <= tol, (f"{what} drawn at {found[:2]}, expected at "
                                                   f"{tuple(expected)}")


# ---- Chromium over the DevTools protocol ---------------------------------------------------

@pytest.fixture(scope="module")
def chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed; CI needs it (.ci/run: apt-get install "
                        "chromium)")
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    return exe


def require_ffmpeg():
    if shutil.which("ffmpeg") is None:
        if os.environ.get("CI"):
            pytest.fail("ffmpeg is not installed; CI needs it (.ci/run: apt-get install ffmpeg)")
        pytest.skip("ffmpeg is not installed (Debian: apt-get install ffmpeg)")


#: Run in the child: the pipe ends given put on file descriptors 3 (Chromium reads) and 4
#: (Chromium writes), then Chromium in its place.
_ON_FDS_3_AND_4 = """
import fcntl, os, sys
ends = [fcntl.fcntl(int(fd), fcntl.F_DUPFD, 10) for fd in sys.argv[1:3]]
for target, fd in zip((3, 4), ends):
    os.dup2(fd, target)
os.execv(sys.argv[3], sys.argv[3:])
"""


class Browser:
    """One headless Chromium tab driven over the DevTools protocol on a pipe
    (``--remote-debugging-pipe``: JSON messages ended by NUL on file descriptors 3 and 4, the
    standard library only). Every host name resolves nowhere (``--host-resolver-rules``), and
    every request, console message and uncaught exception of the page is recorded."""

    def __init__(self, exe, folder, size=(1200, 780)):
        to_chromium, self._out = os.pipe()
        self._in, from_chromium = os.pipe()
        self.log = open(folder / "chromium.log", "w")
        args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe",
                "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--disable-default-apps",
                "--hide-scrollbars", "--host-resolver-rules=MAP * ~NOTFOUND",
                f"--user-data-dir={folder / 'chromium-profile'}",
                f"--window-size={size[0]},{size[1]}", "about:blank"]
        self.proc = subprocess.Popen([sys.executable, "-c", _ON_FDS_3_AND_4, str(to_chromium),
                                      str(from_chromium), *args],
                                     pass_fds=(to_chromium, from_chromium),
                                     stdout=subprocess.DEVNULL, stderr=self.log)
        os.close(to_chromium)
        os.close(from_chromium)
        self._buffer, self._id, self.events = b"", 0, []
        self.session = None
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = self.send("Target.attachToTarget", {"targetId": target,
                                                           "flatten": True})["sessionId"]
        for domain in ("Page", "Network", "Runtime", "Log"):
            self.send(f"{domain}.enable")
        self.send("Emulation.setDeviceMetricsOverride", {"width": size[0], "height": size[1],
                                                         "deviceScaleFactor": 1,
                                                         "mobile": False})

    def send(self, method, params=None, timeout=30.0):
        self._id += 1
        message = {"id": self._id, "method": method, "params": params or {}}
        if self.session and not method.startswith(("Target.", "Browser.")):
            message["sessionId"] = self.session
        os.write(self._out, json.dumps(message).encode() + b"\0")
        end = time.monotonic() + timeout
        while True:
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._id:
                    assert "error" not in reply, f"{method}: {reply['error']}"
                    return reply["result"]
                if "method" in reply:
                    self.events.append(reply)
            ready, _, _ = select.select([self._in], [], [], max(0.0, end - time.monotonic()))
            assert ready, f"Chromium did not answer {method} within {timeout} s"
            chunk = os.read(self._in, 1 << 20)
            assert chunk, "Chromium closed the DevTools pipe"
            self._buffer += chunk

    def eval(self, expression):
        out = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                             "awaitPromise": True})
        assert "exceptionDetails" not in out, out["exceptionDetails"]
        return out["result"].get("value")

    def open(self, url, players=1):
        """Load ``url`` and wait until its ``players`` animations are set up."""
        self.events.clear()
        self.send("Page.navigate", {"url": url})
        end = time.monotonic() + 20
        while time.monotonic() < end:
            ready = self.eval("document.readyState === 'complete' ? "
                              "document.querySelectorAll('.wavecosim-robot3d[data-ready]')"
                              ".length : -1")
            if ready == players:
                return
            time.sleep(0.05)
        raise AssertionError(f"{url}: {players} animation(s) not ready after 20 s")

    def screenshot(self) -> np.ndarray:
        return png(base64.b64decode(self.send("Page.captureScreenshot",
                                              {"format": "png"})["data"]))

    def canvas(self, player=0):
        """The top left corner of a player's drawing (inside its canvas' border), page px."""
        return tuple(self.eval(
            f"(function () {{ var c = window.__robot3d[{player}].root.querySelector('canvas');"
            f" var r = c.getBoundingClientRect();"
            f" return [r.left + c.clientLeft, r.top + c.clientTop]; }})()"))

    def centre_of(self, selector, player=0):
        return tuple(self.eval(
            f"(function () {{ var e = window.__robot3d[{player}].root.querySelector("
            f"{json.dumps(selector)}); var r = e.getBoundingClientRect();"
            f" return [r.left + r.width / 2, r.top + r.height / 2]; }})()"))

    def mouse(self, kind, x, y, **kw):
        self.send("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, **kw})

    def drag(self, x, y, dx, dy, steps=4, modifiers=0):
        self.mouse("mousePressed", x, y, button="left", buttons=1, clickCount=1,
                   modifiers=modifiers)
        for k in range(1, steps + 1):
            self.mouse("mouseMoved", x + dx * k / steps, y + dy * k / steps, button="left",
                       buttons=1, modifiers=modifiers)
        self.mouse("mouseReleased", x + dx, y + dy, button="left", buttons=0, clickCount=1,
                   modifiers=modifiers)

    def click(self, x, y):
        self.mouse("mousePressed", x, y, button="left", buttons=1, clickCount=1)
        self.mouse("mouseReleased", x, y, button="left", buttons=0, clickCount=1)

    def wheel(self, x, y, delta_y):
        self.mouse("mouseWheel", x, y, deltaX=0, deltaY=delta_y)

    def requests(self) -> list[str]:
        return [e["params"]["request"]["url"] for e in self.events
                if e["method"] == "Network.requestWillBeSent"]

    def errors(self) -> list[str]:
        """Uncaught exceptions, console errors and warnings, and the browser's own error log
        entries (a failed load among them) of the page."""
        out = []
        for e in self.events:
            p = e["params"]
            if e["method"] == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                out.append(d.get("exception", {}).get("description") or d["text"])
            elif e["method"] == "Runtime.consoleAPICalled" and p["type"] in ("error", "assert",
                                                                             "warning"):
                out.append(" ".join(str(a.get("value", a.get("description"))) for a in p["args"]))
            elif e["method"] == "Log.entryAdded" and p["entry"]["level"] in ("error", "warning"):
                out.append(p["entry"]["text"])
        return out

    def close(self):
        try:
            self.send("Browser.close", timeout=10)
        except (AssertionError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        os.close(self._in)
        os.close(self._out)
        self.log.close()


@pytest.fixture
def browser(chromium, tmp_path):
    b = Browser(chromium, tmp_path)
    yield b
    b.close()


def player(browser, k=0):
    """``(camera, projected, drawn, time)`` of player k, from its test hook."""
    return browser.eval(f"(function () {{ var p = window.__robot3d[{k}]; return {{camera: "
                        f"p.camera(), projected: p.projected(), drawn: p.drawn(), time: "
                        f"p.time(), playing: p.playing()}}; }})()")


def python_view(motions, walls=(), **kw):
    """The runs as the page keeps them (frames selected) and the page's scene, in Python."""
    return robot3d.page_scene(motions, walls, **kw)


def markers_in(image, x0, y0, k, colour, **kw):
    """`blobs` of ``colour`` in panel k of the canvas whose drawing starts at page pixel
    (x0, y0) of the screenshot, in the canvas' own coordinates."""
    W, H = PANEL
    left, top = int(math.floor(x0 + k * W)), int(math.floor(y0))
    found = blobs(image[top:top + H, left:left + W], colour, **kw)
    return [(x + left - x0, y + top - y0, n) for x, y, n in found]


# ---- the page: contents -------------------------------------------------------------------

def test_frames_kept_are_at_most_frames_with_the_first_and_last():
    """frame_rows keeps every k-th sample and the last, never more than asked, the first and
    last always; a short motion keeps every sample."""
    for count, frames in ((1000, 300), (301, 300), (300, 300), (2, 2), (5000, 2), (7, 3)):
        rows = frame_rows(count, frames)
        assert len(rows) <= frames and rows[0] == 0 and rows[-1] == count - 1
        assert np.all(np.diff(rows) > 0)
    assert list(frame_rows(50, 300)) == list(range(50))
    assert list(frame_rows(1, 300)) == [0]


def test_page_stores_the_selected_frames_to_a_tenth_of_a_millimetre():
    """A page of a 1000-sample run holds at most 300 frames (the first and last sample among
    them), at the times of the samples kept (to 1 us), every point, virtual point, target and
    force within half a step (0.05 mm, 0.5 mN) of the given value."""
    m = chain(virtual=True, force=True)
    (data,) = page_data(robot_motion_html([m]))
    (run,) = data["runs"]
    rows = frame_rows(len(m.time), 300)
    assert len(run["time"]) == len(rows) <= 300
    assert run["time"][0] == 0.0 and run["time"][-1] == pytest.approx(m.time[-1], abs=1e-9)
    assert run["time"] == pytest.approx(m.time[rows].tolist(), abs=1e-6)
    K = len(m.labels)
    assert run["points"]["s"] == 1e-4
    assert np.max(np.abs(unpack(run["points"], (len(rows), K, 3)) - m.points[rows])) <= 5.01e-5
    assert np.max(np.abs(unpack(run["virtual"], (len(rows), K, 3)) - m.virtual[rows])) <= 5.01e-5
    assert np.max(np.abs(unpack(run["target"]) - m.target)) <= 5.01e-5     # constant: one row
    assert np.max(np.abs(unpack(run["force"]) - m.force[rows])) <= 5.01e-4
    assert run["parents"] == [-1, 0, 1, 2, 3] and run["labels"] == list(m.labels)


def test_page_size_of_two_runs_of_ten_joints_over_300_frames(capsys):
    """2 runs x 10 joints (11 points with the tip) x 300 frames, each with its virtual
    configuration and a force: under 150 kB in all (the player included), less than half the
    same positions would take as JSON numbers to 0.1 mm."""
    rng = np.random.default_rng(1)
    T, K = 300, 11
    runs = []
    for k in range(2):
        walk = np.cumsum(rng.normal(0, 0.004, (T, K, 3)), axis=0) + np.linspace(0, 1.2, K)[:, None]
        runs.append(RobotMotion3D(np.linspace(0, 3, T), walk, (-1, *range(K - 1)), walk + 0.01,
                                  tuple(f"q{i}" for i in range(1, K)) + ("tip",), walk[-1, -1],
                                  rng.normal(0, 20, (T, 3)), f"run {k}"))
    page = robot_motion_html(runs).encode()
    as_json = sum(len(json.dumps(np.round(a, 4).tolist())) for r in runs
                  for a in (r.points, r.virtual))
    with capsys.disabled():
        print(f"\n  page of 2 runs x 10 joints x 300 frames: {len(page) / 1000:.1f} kB "
              f"(positions as JSON numbers alone: {as_json / 1000:.1f} kB)")
    assert len(page) < 150_000
    positions = sum(len(d["runs"][k][f]["b"]) for d in page_data(page.decode())
                    for k in range(2) for f in ("points", "virtual"))
    assert positions < as_json / 2


def test_start_view_fits_every_frame_of_every_run_inside_the_panel():
    """The page's start camera is the one Python fits; every stored point of every frame
    (real, virtual, target, the force arrow's end) of both runs is drawn inside the panel less
    its text bands and padding, and what the camera was fitted to (the motion's box, the
    grid, the axes) touches that free area's edge (within 1 px) on one side at least: the
    motion is drawn as large as it fits."""
    motions = [chain(virtual=True, force=True), upper_body()]
    (data,) = page_data(robot_motion_html(motions))
    runs, walls, sc = python_view(motions)
    cam = camera_of(data)
    assert cam == sc.camera
    W, H = data["panel"]
    pts = []
    for run in data["runs"]:
        T, K = len(run["time"]), len(run["labels"])
        real = unpack(run["points"], (T, K, 3))
        pts.append(real.reshape(-1, 3))
        for field in ("target", "virtual"):
            if run[field]:
                pts.append(unpack(run[field]))
        if run["force"]:
            pts.append(real[:, -1] + unpack(run["force"]) / data["scene"]["newtons_per_metre"])

    def slack(points):
        px, depth = cam.project(points)
        assert np.all(depth > 0)
        return (px[:, 0].min() - PAD, W - PAD - px[:, 0].max(), px[:, 1].min() - TOP - PAD,
                H - BOTTOM - PAD - px[:, 1].max())

    assert min(slack(np.concatenate(pts))) >= -0.5
    fitted = slack(sc.fitted)
    assert min(fitted) >= -1e-6 and min(fitted) < 1.0, fitted


# ---- the page in Chromium -----------------------------------------------------------------

def test_page_loads_without_any_request_leaving_it_and_without_errors(browser, tmp_path):
    """A page with everything (2 runs, ghosts, targets, forces, a wall) has no URL in it (no
    http(s), no src or href attribute, no CSS url()); in Chromium (every host name mapped to
    nowhere) the only request is the page itself, and there is no console error or warning and
    no uncaught exception. The same checks catch an image from the network and a failing
    script injected into a copy of the page: they are not blind."""
    page = tmp_path / "robot.html"
    motions = [chain(virtual=True, force=True), chain(title="other", offset=(0, 0.5, 0))]
    write_robot_motion_html(page, motions, [Plane((0.9, 0, 0), (-1, 0, 0))], title="robot")
    text = page.read_text()
    assert not re.search(r"https?:", text, re.I)
    assert not re.search(r"\b(src|href)\s*=|url\(|@import", text, re.I)
    browser.open(page.as_uri())
    assert browser.requests() == [page.as_uri()]
    assert browser.errors() == []
    assert browser.eval("window.__robot3d.length") == 1
    bad = tmp_path / "bad.html"
    bad.write_text(text.replace("<body", '<img src="https://example.invalid/x.png">'
                                '<script>notDefinedAnywhere();</script><body', 1))
    browser.open(bad.as_uri())
    assert "https://example.invalid/x.png" in browser.requests()
    assert any("notDefinedAnywhere" in e for e in browser.errors())


def test_drawn_robot_is_at_the_recorded_pose(browser, tmp_path):
    """Two runs side by side (the chain, the two-armed tree) at ?t=T, T a frame time of the
    chain: the player's projected points are Python's projection of the recorded points at the
    frame shown (each run its own last frame at or before T) through the page's camera, within
    0.05 px; in the screenshot each panel's tip marker (red) and base marker (blue) are there
    within 1 px, and the chain's target cross (green) too; the readout shows both times."""
    motions = [chain(), upper_body()]
    page = tmp_path / "pose.html"
    write_robot_motion_html(page, motions)
    (data,) = page_data(page.read_text())
    runs, _, sc = python_view(motions)
    t = data["runs"][0]["time"][120]
    browser.open(f"{page.as_uri()}?t={t}")
    state = player(browser)
    x0, y0 = browser.canvas()
    image = browser.screenshot()
    W = data["panel"][0]
    for k, (r, shown) in enumerate(zip(runs, state["projected"], strict=True)):
        i = int(np.searchsorted(r.time, t + 1e-9, side="right") - 1)
        assert shown["frame"] == i and shown["panel"] == k
        want, _ = sc.camera.project(r.points[i])
        want = want + [k * W, 0]                    # canvas px: panel k starts at k W
        assert np.max(np.abs(np.array(shown["points"])[:, :2] - want)) < 0.05
        (tip, *_) = markers_in(image, x0, y0, k, MARKERS["tip"])
        assert_at(tip, want[-1], HTML_PX, f"{r.title} tip")
        root = r.parents.index(-1)
        (base, *_) = markers_in(image, x0, y0, k, MARKERS["base"])
        assert_at(base, want[root], HTML_PX, f"{r.title} base")
        if r.target is not None:
            (target, *_) = markers_in(image, x0, y0, k, MARKERS["target"], min_area=10)
            gp = sc.camera.project(r.target[0])[0] + [k * W, 0]
            assert math.dist(gp, want[-1]) > 20        # apart on the screen
            assert_at(target, gp, HTML_PX, "target")
    readout = browser.eval("window.__robot3d[0].root.querySelector('.readout').textContent")
    assert readout.startswith(f"4-joint chain: t = {t:.4f} s, tip error ")
    assert f"| upper body: t = {runs[1].time[state['projected'][1]['frame']]:.4f} s" in readout
    assert browser.errors() == []


def test_orbit_zoom_pan_and_reset(browser, tmp_path):
    """Dragging the canvas 120 px right and 40 px down turns the camera by -120 ORBIT rad of
    azimuth and +40 ORBIT of elevation; the wheel (deltaY -400) brings it closer by
    exp(-400 ZOOM); a shift-drag moves the point looked at across the screen by the drag; each
    time the projected points are Python's projection through the moved camera (0.05 px) and
    have moved (the tip by over 20 px; zooming in spreads the robot). Reset view returns to
    the start camera, and the picture is the start picture again, pixel for pixel."""
    m = chain(virtual=True)
    page = tmp_path / "orbit.html"
    write_robot_motion_html(page, [m])
    runs, _, sc = python_view([m])
    r = runs[0]
    browser.open(f"{page.as_uri()}?t=0.8")
    start = player(browser)
    i = start["projected"][0]["frame"]
    first = browser.screenshot()
    x0, y0 = browser.canvas()
    cx, cy = x0 + PANEL[0] / 2, y0 + PANEL[1] / 2

    def check(cam, what):
        state = player(browser)
        got = state["camera"]
        assert got["azimuth"] == pytest.approx(cam.azimuth, abs=1e-9), what
        assert got["elevation"] == pytest.approx(cam.elevation, abs=1e-9), what
        assert got["distance"] == pytest.approx(cam.distance, rel=1e-9), what
        assert got["target"] == pytest.approx(list(cam.target), abs=1e-9), what
        want, _ = cam.project(r.points[i])
        shown = np.array(state["projected"][0]["points"])[:, :2]
        assert np.max(np.abs(shown - want)) < 0.05, what
        return shown

    before = check(sc.camera, "start")
    browser.drag(cx, cy, 120, 40)
    turned = sc.camera.moved(azimuth=sc.camera.azimuth - 120 * ORBIT,
                             elevation=sc.camera.elevation + 40 * ORBIT)
    after = check(turned, "orbit")
    assert math.dist(before[-1], after[-1]) > 20
    browser.wheel(cx, cy, -400)
    closer = turned.moved(distance=turned.distance * math.exp(-400 * ZOOM))
    zoomed = check(closer, "zoom")
    spread = lambda p: np.max(np.linalg.norm(p - p.mean(axis=0), axis=1))   # noqa: E731
    assert spread(zoomed) > 1.3 * spread(after)
    browser.drag(cx, cy, 50, -30, modifiers=8)          # shift: pan
    _, u, v, _ = closer.basis()
    moved = closer.moved(target=tuple(np.asarray(closer.target)
                                      + (-50 * u - 30 * v) * closer.distance / closer.focal))
    panned = check(moved, "pan")
    assert np.all((panned - zoomed)[:, 0] > 20) and np.all((panned - zoomed)[:, 1] < -10)
    browser.click(*browser.centre_of("button.reset"))
    check(sc.camera, "reset")
    canvas = (slice(int(y0), int(y0) + PANEL[1]), slice(int(x0), int(x0) + PANEL[0]))
    assert np.array_equal(browser.screenshot()[canvas], first[canvas])
    assert browser.errors() == []


def test_play_pause_slider_and_speed(browser, tmp_path):
    """Play runs the time forward (button: Pause), Pause stops it (button: Play, the time
    stays); the slider shows the frame at its time; at speed 2x the run plays to its end and
    stops there, showing the last frame."""
    m = chain(samples=400, duration=1.0)
    page = tmp_path / "play.html"
    write_robot_motion_html(page, [m])
    browser.open(page.as_uri())
    play = browser.centre_of("button.play")
    assert player(browser)["time"] == 0.0
    browser.click(*play)
    time.sleep(0.8)
    state = player(browser)
    assert state["playing"] and state["time"] > 0.0
    assert browser.eval("window.__robot3d[0].root.querySelector('button.play')"
                        ".textContent") == "Pause"
    browser.click(*play)
    paused = player(browser)["time"]
    time.sleep(0.3)
    state = player(browser)
    assert not state["playing"] and state["time"] == paused
    browser.eval("(function () { var s = window.__robot3d[0].root.querySelector('input.time');"
                 " s.value = 0.5; s.dispatchEvent(new Event('input')); })()")
    state = player(browser)
    rows = frame_rows(len(m.time), 300)
    times = m.time[rows]
    assert state["time"] == 0.5
    assert state["projected"][0]["frame"] == int(np.searchsorted(np.round(times, 6), 0.5 + 1e-9,
                                                                 side="right") - 1)
    browser.eval("(function () { var s = window.__robot3d[0].root.querySelector('select.speed');"
                 " s.value = '2'; s.dispatchEvent(new Event('change')); })()")
    browser.click(*play)
    end = time.monotonic() + 5
    while player(browser)["playing"] and time.monotonic() < end:
        time.sleep(0.05)
    state = player(browser)
    assert not state["playing"] and state["time"] == pytest.approx(m.time[-1])
    assert state["projected"][0]["frame"] == len(rows) - 1
    assert browser.errors() == []


def test_wall_and_force_arrow_are_drawn_when_given_and_absent_when_not(browser, tmp_path):
    """With a wall and a contact force: the player drew one wall and one force arrow, the
    arrow (purple) ends where tip + F / (the legend's N per m) projects (its farthest pixel
    within 2 px of there), and the
    background inside the wall's projected rectangle is tinted by the wall's fill (20 % of
    the 135 levels from white to its red); the legend names the wall and the scale. The same
    motion without them, seen through the same camera: nothing drawn, not a purple pixel, that
    background white, neither in the legend. The start view sees the wall from its free
    side."""
    from scipy import ndimage
    from matplotlib.path import Path as Polygon
    wall = Plane((0.95, 0.0, 0.0), (-1.0, 0.0, 0.0))
    forced, free = chain(force=True), chain()
    runs, _, sc = python_view([forced], [wall])
    assert (sc.camera.basis()[0] - np.asarray(wall.point)) @ np.asarray(wall.normal) > 0
    pages = {"wall": (tmp_path / "wall.html", [forced], [wall]),
             "free": (tmp_path / "free.html", [free], [])}
    shots = {}
    for name, (page, motions, walls) in pages.items():
        write_robot_motion_html(page, motions, walls)
        browser.open(f"{page.as_uri()}?t={forced.time[-1]}")
        browser.eval(f"window.__robot3d[0].setCamera({json.dumps(sc.camera.to_json())})")
        x0, y0 = browser.canvas()
        image = browser.screenshot()
        legend = re.search(r'<div class="legend">(.*?)</div>', page.read_text())[1]
        shots[name] = (image[int(y0):int(y0) + PANEL[1], int(x0):int(x0) + PANEL[0]],
                       player(browser), legend, (x0 - int(x0), y0 - int(y0)))
    image, state, text, off = shots["wall"]
    npm = sc.newtons_per_metre
    assert state["drawn"]["walls"] == 1 and state["drawn"]["force"] == 1
    assert "> wall</span>" in text and f"force on the tip, {npm:g} N per m" in text
    r = runs[0]
    (tip, end), _ = sc.camera.project(np.array([r.points[-1, -1],
                                                r.points[-1, -1] + r.force[-1] / npm]))
    assert math.dist(tip, end) > 30
    assert near(image, MARKERS["force"], 12).sum() > 50
    # the arrow's pixels, its antialiased apex included: purple over white keeps red = blue
    # and takes green down (here by 60 levels at least: 40 % cover)
    rgb = image.astype(int)
    ys, xs = np.nonzero((np.abs(rgb[..., 0] - rgb[..., 2]) <= 12) & (rgb[..., 0] - rgb[..., 1]
                                                                     >= 60))
    xs, ys = xs + 0.5 + off[0], ys + 0.5 + off[1]
    far = np.argmax(np.hypot(xs - tip[0], ys - tip[1]))
    assert math.dist((xs[far], ys[far]), end) <= 2.0
    free_image, free_state, free_text, _ = shots["free"]
    assert free_state["drawn"]["walls"] == 0 and free_state["drawn"]["force"] == 0
    assert "> wall</span>" not in free_text and "N per m" not in free_text
    assert near(free_image, MARKERS["force"], 12).sum() == 0
    corners, _ = sc.camera.project(sc.walls[0])
    yy, xx = np.mgrid[0:PANEL[1], 0:PANEL[0]]
    inside = Polygon(corners).contains_points(np.column_stack(
        [xx.ravel() + 0.5 + off[0], yy.ravel() + 0.5 + off[1]])).reshape(xx.shape)
    inside = ndimage.binary_erosion(inside, iterations=3)      # not its outline
    white = inside & np.all(free_image == 255, axis=-1)
    assert white.sum() > 2000
    tint = free_image[white][:, 0].astype(int) - image[white][:, 0].astype(int)
    assert np.median(tint) == pytest.approx(0.2 * (255 - 120), abs=2)
    assert browser.errors() == []


def test_several_animations_on_one_page_and_the_overlay(browser, tmp_path):
    """Two fragments on one page, the player's script included twice: two players, each set
    up once, each drawing its own motion through its own camera; the only ids are the two
    given. The overlay layout draws both runs of a fragment in one panel, in two colours."""
    a, b = chain(), upper_body()
    c = chain(title="shifted", offset=(0.0, 0.4, 0.0))
    page = tmp_path / "two.html"
    body = (robot_motion_fragment([a], element_id="robot-a", title="A")
            + robot_motion_fragment([b, c], element_id="robot-b", layout="overlay")
            + robot_player_script() + robot_player_script())
    page.write_text(f"<!DOCTYPE html><html><head><meta charset='utf-8'></head><body>{body}"
                    "</body></html>")
    assert re.findall(r'\bid="([^"]+)"', body) == ["robot-a", "robot-b"]
    datas = page_data(body)
    assert [len(d["runs"]) for d in datas] == [1, 2]
    assert datas[1]["runs"][0]["colour"] != datas[1]["runs"][1]["colour"]
    browser.open(page.as_uri(), players=2)
    assert browser.eval("window.__robot3d.length") == 2
    assert browser.eval("document.querySelectorAll('canvas')[1].width") == PANEL[0]   # 1 panel
    for k, (motions, layout) in enumerate((([a], "side"), ([b, c], "overlay"))):
        runs, _, sc = python_view(motions, layout=layout)
        state = player(browser, k)
        for r, shown in zip(runs, state["projected"], strict=True):
            assert shown["panel"] == 0
            want, _ = sc.camera.project(r.points[shown["frame"]])
            assert np.max(np.abs(np.array(shown["points"])[:, :2] - want)) < 0.05
    assert browser.errors() == []


# ---- GIF and MP4 ---------------------------------------------------------------------------

def test_gif_frames_and_the_robot_at_its_first_and_last_pose(tmp_path):
    """A 1 s run at 10 fps and 0.5 s per second of video: ceil(1 / 0.05) + 1 = 21 frames of
    100 ms, each the panel plus the legend band; the first frame's tip marker where the page's
    start camera puts the first sample's tip, the last frame's at the last sample's (within
    2 px), over 30 px apart, so the two frames differ around both, while the legend is the
    same in both (but for the GIF's palette, each frame's own: a mean difference under 2
    levels)."""
    from PIL import Image

    from wavecosim.cosim.app.report.robot3d_video import (LEGEND_BAND, video_scene,
                                                          write_robot_video)
    m = chain(samples=500, duration=1.0, virtual=True, force=True)
    gif = tmp_path / "chain.gif"
    path, count = write_robot_video(gif, [m], [Plane((0.95, 0, 0), (-1, 0, 0))], fps=10,
                                    speed=0.5)
    assert path == gif and count == 21
    runs, _, sc = video_scene([m], [Plane((0.95, 0, 0), (-1, 0, 0))])
    im = Image.open(gif)
    assert im.n_frames == 21 and im.info["duration"] == 100
    drawn, images = [], []
    for frame, sample in ((0, 0), (im.n_frames - 1, -1)):
        im.seek(frame)
        image = np.asarray(im.convert("RGB"))
        assert image.shape == (PANEL[1] + LEGEND_BAND, PANEL[0], 3)
        (tip, *_) = blobs(image[:PANEL[1]], MARKERS["tip"], tol=30)
        (want,), _ = sc.camera.project(m.points[sample, -1][None, :])
        assert_at(tip, want, GIF_PX, f"tip of frame {frame}")
        drawn.append(tip)
        images.append(image.astype(int))
    assert math.dist(drawn[0][:2], drawn[1][:2]) > 30
    for x, y, _ in drawn:
        box = (slice(int(y) - 5, int(y) + 5), slice(int(x) - 5, int(x) + 5))
        assert np.abs(images[0][box] - images[1][box]).max() > 100
    legend = np.abs(images[0][PANEL[1]:] - images[1][PANEL[1]:])   # each frame its palette
    assert legend.mean() < 2.0


def test_mp4_where_ffmpeg_exists(tmp_path):
    """With ffmpeg, a .mp4 is an ISO media file ('ftyp' at byte 4) of the frames the video
    has (ffprobe counts them where it is installed). CI installs ffmpeg (.ci/run) and fails
    here without it; elsewhere it is skipped."""
    require_ffmpeg()
    from wavecosim.cosim.app.report.robot3d_video import write_robot_video
    mp4 = tmp_path / "body.mp4"
    _, count = write_robot_video(mp4, [upper_body(), chain(duration=1.0)], fps=10, speed=0.5)
    assert mp4.read_bytes()[4:8] == b"ftyp"
    assert count == 21
    if shutil.which("ffprobe"):
        out = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams",
                              "v:0", "-show_entries", "stream=nb_read_frames,width,height",
                              "-of", "json", str(mp4)], capture_output=True, text=True,
                             timeout=60)
        stream = json.loads(out.stdout)["streams"][0]
        assert int(stream["nb_read_frames"]) == count and stream["width"] == 2 * PANEL[0]


def test_mp4_without_ffmpeg_is_refused_naming_it(tmp_path, monkeypatch):
    """Without ffmpeg on PATH an MP4 is refused, naming the file and ffmpeg; nothing is
    written."""
    from wavecosim.cosim.app.report.robot3d_video import write_robot_video
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ConfigurationError, match=r"x\.mp4: writing an MP4 needs ffmpeg"):
        write_robot_video(tmp_path / "x.mp4", [chain(samples=10)])
    assert list(tmp_path.iterdir()) == []


# ---- bad input ----------------------------------------------------------------------------

def _good(**changes):
    m = chain(samples=10, duration=0.1, virtual=True, force=True)
    fields = {f: getattr(m, f) for f in ("time", "points", "parents", "virtual", "labels",
                                          "target", "force", "title")}
    fields["title"] = ""
    return RobotMotion3D(**{**fields, **changes})


_P = _good().points


@pytest.mark.parametrize("motions, walls, options, message", [
    ([_good(points=_P[:9])], (), {},
     "motion 0: points has shape (9, 5, 3), expected (T, K, 3) with T = 10 (time has shape "
     "(10,))"),
    ([_good(points=_P[..., :2])], (), {}, "motion 0: points has shape (10, 5, 2), expected"),
    ([_good(virtual=_P[:, :4])], (), {},
     "motion 0: virtual has shape (10, 4, 3) but points has shape (10, 5, 3)"),
    ([_good(labels=("a", "b", "c", "tip"))], (), {},
     "motion 0: labels has 4 names but points has K = 5 per frame (shape (10, 5, 3))"),
    ([_good(target=np.zeros(2))], (), {},
     "motion 0: target has shape (2,), expected (3,) or (T, 3) = (10, 3)"),
    ([_good(force=np.zeros((9, 3)))], (), {},
     "motion 0: force has shape (9, 3), expected (T, 3) = (10, 3)"),
    ([_good(parents=(-1, 0, 3, 4, 2))], (), {},
     "motion 0: parents (-1, 0, 3, 4, 2) do not form a tree: the points 2 -> 3 -> 4 -> 2 hang "
     "from each other in a cycle"),
    ([_good(points=_P[:, :2], virtual=None, labels=("a", "tip"), parents=(1, 0))], (), {},
     "motion 0: parents (1, 0) do not form a tree: the points 0 -> 1 -> 0"),
    ([_good(parents=(-1, 0, 1, 2, 7))], (), {},
     "motion 0: parents[4] = 7 is not a point index (-1 for a root, else 0..4)"),
    ([_good(parents=(-1, 1, 1, 2, 3))], (), {},
     "motion 0: parents[1] = 1: a point cannot hang from itself"),
    ([_good(parents=(-1, 0, 1))], (), {},
     "motion 0: parents has 3 entries but points has K = 5 per frame"),
    ([_good(), _good(time=np.zeros(0), points=np.zeros((0, 5, 3)), virtual=None, force=None,
                     title="empty")], (), {},
     "motion 1 ('empty'): time has shape (0,): an empty motion, nothing to animate"),
    ([], (), {}, "motions: an empty sequence, nothing to animate"),
    ([_good(points=np.zeros((10, 0, 3)), virtual=None, parents=(), labels=())], (), {},
     "motion 0: points has shape (10, 0, 3): no points (K = 0)"),
    ([_good(points=np.where(np.arange(150).reshape(10, 5, 3) == 3 * 5 * 3 + 2 * 3 + 1, np.nan,
                            _P))], (), {},
     "motion 0: points (shape (10, 5, 3)) has 1 non-finite value(s), the first at index "
     "[3, 2, 1]"),
    ([_good(time=np.linspace(0.1, 0, 10))], (), {}, "motion 0: time decreases at sample 1"),
    ([_good()], [Plane((1, 0, 0), (0, 0, 0))], {},
     "walls[0]: point (1.0, 0.0, 0.0) with normal (0.0, 0.0, 0.0): no plane"),
    ([_good()], [Plane((1, 0), (1, 0))], {},
     "walls[0]: point has shape (2,) and normal (2,), expected (3,) each"),
    ([_good()], (), {"frames": 1}, "frames = 1: expected a whole number >= 2"),
    ([_good()], (), {"layout": "grid"}, "layout = 'grid': expected 'side' or 'overlay'"),
])
def test_bad_input_is_refused_naming_the_field_and_the_shapes(tmp_path, motions, walls,
                                                              options, message):
    """Each refusal is a ConfigurationError whose message names the motion, the field and the
    shapes found and expected; the page and the GIF are not written (nothing in the folder)."""
    from wavecosim.cosim.app.report.robot3d_video import write_robot_video
    with pytest.raises(ConfigurationError) as caught:
        write_robot_motion_html(tmp_path / "x.html", motions, walls, **options)
    assert message in str(caught.value)
    video = {k: v for k, v in options.items() if k != "frames"}
    if "frames" not in options:
        with pytest.raises(ConfigurationError) as caught:
            write_robot_video(tmp_path / "x.gif", motions, walls, **video)
        assert message in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def test_unknown_video_format_is_refused(tmp_path):
    """A video path ending neither in .gif nor .mp4 is refused, naming the file and both."""
    from wavecosim.cosim.app.report.robot3d_video import write_robot_video
    with pytest.raises(ConfigurationError, match=r"x\.png: unknown video format '\.png', "
                                                 r"expected \.gif or \.mp4"):
        write_robot_video(tmp_path / "x.png", [chain(samples=10)])


# ---- the report of reproduce ---------------------------------------------------------------

def test_reproduce_reports_each_spatial_robot_with_its_figures_and_3d_runs(robot_fmus, browser,
                                                                           tmp_path):
    """reproduce --scenarios spatial --atlas through the compiled FMUs (0.05 s each, FMUs built
    beside --fmus ROOT as reproduce lays them out): the 14 spatial runs in metrics.csv; the
    three stability atlases (3 x 3 each) with their maps embedded; the report's
    section per robot with a row per run whose final position and orientation errors are the
    CSV's last row (|e_true.x,y,z| in mm, |e_true.rx,ry,rz| in mrad, to the 4 digits shown),
    each run's figure embedded and its 3-D animation (its own element id, the run's recorded
    time span: its CSV's); in Chromium all 14 players start, no request leaves the page, no error."""
    from wavecosim.cosim.app.system.scenarios import SPATIAL_SCENARIOS
    for robot in ("mobile-manipulator", "upper-body"):
        robot_fmus(robot, "compiled")
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "wavecosim", "reproduce", "--scenarios",
                           "spatial", "--fmus", str(robot_fmus.root("compiled")), "--flavour",
                           "compiled", "--set", "stop=0.05", "--atlas", "--out", str(out),
                           "--quiet"],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    names = [s.name for s in SPATIAL_SCENARIOS]
    rows = (out / "metrics.csv").read_text().strip().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == names
    page = (out / "report.html").read_text()
    assert re.findall(r'<h3 id="robot-([^"]+)">', page) == ["mobile-manipulator", "upper-body"]
    assert "<h2>The arm, moving</h2>" not in page          # no planar run, no planar section
    # --atlas: the three atlases, their two maps each embedded, their rows beside the report
    atlas = page.split("<h2>Stability atlas</h2>")[1].split("<h2>")[0]
    assert len(re.findall(r"<h3>", atlas)) == 3
    assert len(re.findall(r'<img src="data:image/png;base64,', atlas)) == 6
    for name in ("section-vi", "section-v", "law-on-c1"):
        rows = (out / "atlas" / name / "atlas.csv").read_text().strip().splitlines()
        assert len(rows) == 1 + 9, name                      # the 3 x 3 grids
    table = {name: (pos, rot) for name, pos, rot in re.findall(
        r"<tr><td>([a-z0-9-]+)</td><td>[^<]*</td><td>([^<]*)</td><td>([^<]*)</td>",
        page.split("<h2>Spatial robots</h2>")[1].split("<h2>")[0])}
    assert list(table) == names
    ends = []
    for name in names:
        with open(out / f"{name}.csv") as f:
            header = f.readline().strip().split(",")
        last = np.loadtxt(out / f"{name}.csv", delimiter=",", skiprows=1, ndmin=2)[-1]
        col = {c: last[k] for k, c in enumerate(header)}
        ends.append(col["time"])
        position = 1e3 * math.sqrt(sum(col[f"e_true.{a}"] ** 2 for a in "xyz"))
        angle = 1e3 * math.sqrt(sum(col[f"e_true.{a}"] ** 2 for a in ("rx", "ry", "rz")))
        assert table[name] == (f"{position:.4g}", f"{angle:.4g}"), name
        assert f'alt="{name}.png"' in page
        assert f'id="robot3d-{name}"' in page
    datas = page_data(page)
    assert len(datas) == len(names)
    for data, end in zip(datas, ends):
        assert data["t0"] == 0.0 and abs(data["t1"] - end) < 1e-9
    browser.open((out / "report.html").as_uri(), players=len(names))
    assert browser.eval("window.__robot3d.length") == len(names)
    # the page and its embedded figures (data: URIs), nothing else
    assert [u for u in browser.requests() if not u.startswith("data:image/png;base64,")] == \
        [(out / "report.html").as_uri()]
    assert browser.errors() == []

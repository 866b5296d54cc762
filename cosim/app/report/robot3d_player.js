// wavecosim: the player of the 3-D robot animations (cosim/app/report/robot3d.py writes the
// data). Every element with class "wavecosim-robot3d" holds a <canvas>, the controls and its
// data as JSON in a script element of class "robot3d-data". No network, no libraries.
// The page's query sets the start: ?t=0.25 shows that time, paused; ?play plays from the
// start; ?speed=1 sets the speed (simulated seconds per second).
// window.__robot3d lists the players of the page (for tests and for a page's own script):
// camera(), setCamera(c), startCamera(), seek(t), time(), playing(), projected(), drawn().
(function () {
  "use strict";
  // The marker colours are unique on the canvas: tests find the drawn tip, base, target and
  // force arrow by them. Keep them in step with robot3d.MARKERS.
  var C = {
    background: "#ffffff", grid: "#e3e6ea", gridOrigin: "#c8cdd3",
    axes: ["rgb(192,48,48)", "rgb(46,139,46)", "rgb(48,80,200)"],
    joint: "#f4f6f8", tip: "rgb(220,0,0)", base: "rgb(0,102,204)", target: "rgb(0,150,0)",
    targetPath: "rgba(0,150,0,0.35)", force: "rgb(150,0,150)",
    trace: "rgba(255,140,0,0.85)", ghost: "rgba(40,100,240,0.7)",
    wallFill: "rgba(120,130,150,0.2)", wallEdge: "rgba(80,90,110,0.8)",
    pedestal: "#b9c0c8", text: "#222222", label: "#34404c", muted: "#6b7480",
    separator: "#cccccc"
  };
  var LIMIT = 89 * Math.PI / 180;          // the camera's elevation stays within +-89 deg
  var TOP_BAND = 40;                       // [px] no joint name over a panel's title and time
  var players = window.__robot3d = window.__robot3d || [];

  function unpack(p) {     // robot3d.pack: little-endian int16 in base64, o + s * q
    if (!p) { return null; }
    var bin = window.atob(p.b), n = bin.length >> 1, out = new Float64Array(n);
    for (var i = 0; i < n; i++) {
      var q = bin.charCodeAt(2 * i) | (bin.charCodeAt(2 * i + 1) << 8);
      if (q & 0x8000) { q -= 0x10000; }
      out[i] = p.o[i % 3] + p.s * q;
    }
    return out;
  }

  function frameAt(times, t) {   // the last frame at or before t (the first before any)
    var lo = 0, hi = times.length - 1;
    if (t < times[0]) { return 0; }
    while (lo < hi) {
      var mid = (lo + hi + 1) >> 1;
      if (times[mid] <= t + 1e-9) { lo = mid; } else { hi = mid - 1; }
    }
    return lo;
  }

  function clamp(x, a, b) { return Math.max(a, Math.min(b, x)); }

  function copyCamera(c) {
    return { target: c.target.slice(), azimuth: c.azimuth, elevation: c.elevation,
             distance: c.distance, focal: c.focal, centre: c.centre.slice() };
  }

  function basis(cam) {          // robot3d.Camera.basis: eye, right, up, forward
    var ca = Math.cos(cam.azimuth), sa = Math.sin(cam.azimuth);
    var ce = Math.cos(cam.elevation), se = Math.sin(cam.elevation);
    var back = [ce * ca, ce * sa, se];
    return {
      eye: [cam.target[0] + cam.distance * back[0], cam.target[1] + cam.distance * back[1],
            cam.target[2] + cam.distance * back[2]],
      u: [-sa, ca, 0], v: [-se * ca, -se * sa, ce], w: [-back[0], -back[1], -back[2]],
      f: cam.focal, c: cam.centre, near: 0.02 * cam.distance
    };
  }

  function toCamera(B, p) {      // world point to camera coordinates (right, up, depth)
    var rx = p[0] - B.eye[0], ry = p[1] - B.eye[1], rz = p[2] - B.eye[2];
    return [rx * B.u[0] + ry * B.u[1] + rz * B.u[2], rx * B.v[0] + ry * B.v[1] + rz * B.v[2],
            rx * B.w[0] + ry * B.w[1] + rz * B.w[2]];
  }

  function toScreen(B, c) { return [B.c[0] + B.f * c[0] / c[2], B.c[1] - B.f * c[1] / c[2], c[2]]; }

  function project(B, p) { return toScreen(B, toCamera(B, p)); }

  function clipped(B, a, b) {    // the segment a-b on the screen, cut at the near plane
    var p = toCamera(B, a), q = toCamera(B, b);
    if (p[2] < B.near && q[2] < B.near) { return null; }
    if (p[2] < B.near || q[2] < B.near) {
      var s = (B.near - p[2]) / (q[2] - p[2]), m = [p[0] + s * (q[0] - p[0]),
        p[1] + s * (q[1] - p[1]), B.near];
      if (p[2] < B.near) { p = m; } else { q = m; }
    }
    return [toScreen(B, p), toScreen(B, q)];
  }

  function rgba(hex, alpha) {
    var n = parseInt(hex.slice(1), 16);
    return "rgba(" + (n >> 16) + "," + ((n >> 8) & 255) + "," + (n & 255) + "," + alpha + ")";
  }

  function decode(r) {
    return { title: r.title, labels: r.labels, parents: r.parents, colour: r.colour,
             K: r.labels.length, time: r.time, pts: unpack(r.points), virt: unpack(r.virtual),
             target: unpack(r.target), force: unpack(r.force) };
  }

  function at(arr, K, i, k) { var o = 3 * (i * K + k); return [arr[o], arr[o + 1], arr[o + 2]]; }

  function setup(root) {
    if (root.getAttribute("data-ready")) { return; }
    var data = JSON.parse(root.querySelector("script.robot3d-data").textContent);
    var canvas = root.querySelector("canvas"), ctx = canvas.getContext("2d");
    var slider = root.querySelector("input.time"), button = root.querySelector("button.play");
    var speedSelect = root.querySelector("select.speed"), readout = root.querySelector(".readout");
    var reset = root.querySelector("button.reset"), names = root.querySelector("input.names");
    var W = data.panel[0], H = data.panel[1], S = data.scene, overlay = data.layout === "overlay";
    var runs = data.runs.map(decode);
    var panels = overlay ? [runs.map(function (_, i) { return i; })]
                         : runs.map(function (_, i) { return [i]; });
    var dpr = window.devicePixelRatio || 1;
    canvas.width = Math.round(W * panels.length * dpr); canvas.height = Math.round(H * dpr);
    var start = copyCamera(data.camera), cam = copyCamera(data.camera);
    var query = new URLSearchParams(window.location.search);
    var t = data.t0, playing = false, last = null, speed = data.speed, info = [], drawn = {};
    if (query.has("speed") && parseFloat(query.get("speed")) > 0) {
      speed = parseFloat(query.get("speed"));
    }
    var option = Array.prototype.find.call(speedSelect.options, function (o) {
      return parseFloat(o.value) === speed;
    });
    if (!option) {
      option = document.createElement("option");
      option.value = String(speed); option.textContent = speed + "\u00d7";
      speedSelect.appendChild(option);
    }
    speedSelect.value = option.value;

    function stroke3(B, a, b, colour, width) {
      var s = clipped(B, a, b);
      if (!s) { return; }
      ctx.strokeStyle = colour; ctx.lineWidth = width;
      ctx.beginPath(); ctx.moveTo(s[0][0], s[0][1]); ctx.lineTo(s[1][0], s[1][1]); ctx.stroke();
    }

    function disc(p, r, fill, stroke, width) {
      ctx.beginPath(); ctx.arc(p[0], p[1], r, 0, 2 * Math.PI);
      if (fill) { ctx.fillStyle = fill; ctx.fill(); }
      if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = width || 1.5; ctx.stroke(); }
    }

    function grid(B) {
      var g = S.grid, e = g.extent, st = g.step, i;
      var nx = Math.round((e[1] - e[0]) / st), ny = Math.round((e[3] - e[2]) / st);
      for (i = 0; i <= nx; i++) {
        var x = e[0] + i * st;
        stroke3(B, [x, e[2], 0], [x, e[3], 0], Math.abs(x) < st / 2 ? C.gridOrigin : C.grid, 1);
      }
      for (i = 0; i <= ny; i++) {
        var y = e[2] + i * st;
        stroke3(B, [e[0], y, 0], [e[1], y, 0], Math.abs(y) < st / 2 ? C.gridOrigin : C.grid, 1);
      }
    }

    function axes(B) {
      var L = S.axes, o = project(B, [0, 0, 0]);
      ctx.font = "bold 12px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
      for (var a = 0; a < 3; a++) {
        var end = [0, 0, 0]; end[a] = L;
        stroke3(B, [0, 0, 0], end, C.axes[a], 2);
        var lab = end.slice(); lab[a] = 1.18 * L;
        var p = project(B, lab);
        if (p[2] > B.near && o[2] > B.near) {
          ctx.fillStyle = C.axes[a]; ctx.fillText("xyz"[a], p[0], p[1]);
        }
      }
      ctx.textAlign = "left"; ctx.textBaseline = "alphabetic";
    }

    function wall(B, w) {
      var ps = w.corners.map(function (c) { return project(B, c); });
      if (ps.some(function (p) { return p[2] < B.near; })) { return false; }
      ctx.beginPath();
      ps.forEach(function (p, j) {
        if (j) { ctx.lineTo(p[0], p[1]); } else { ctx.moveTo(p[0], p[1]); }
      });
      ctx.closePath(); ctx.fillStyle = C.wallFill; ctx.fill();
      ctx.strokeStyle = C.wallEdge; ctx.lineWidth = 1.5; ctx.stroke();
      return true;
    }

    function facing(B, w) {      // the eye on the wall's free side
      return (B.eye[0] - w.point[0]) * w.normal[0] + (B.eye[1] - w.point[1]) * w.normal[1] +
             (B.eye[2] - w.point[2]) * w.normal[2] > 0;
    }

    function arrow(p, q, colour) {
      var dx = q[0] - p[0], dy = q[1] - p[1], len = Math.hypot(dx, dy);
      if (len < 2) { return false; }
      var ux = dx / len, uy = dy / len, head = Math.min(11, 0.6 * len + 4);
      var e = [q[0] - head * ux, q[1] - head * uy];
      ctx.strokeStyle = colour; ctx.fillStyle = colour; ctx.lineWidth = 3; ctx.lineCap = "butt";
      ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(e[0], e[1]); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(q[0], q[1]);
      ctx.lineTo(e[0] - 5 * uy, e[1] + 5 * ux); ctx.lineTo(e[0] + 5 * uy, e[1] - 5 * ux);
      ctx.closePath(); ctx.fill();
      return true;
    }

    // joint names: those drawn at one place together; the tip's and the roots' first, each
    // where it covers no name placed before it (else left out)
    function labels(R, pp) {
      ctx.font = "11px sans-serif"; ctx.lineJoin = "round";
      var used = [], placed = [], order = [R.K - 1], k, j;
      for (k = 0; k < R.K - 1; k++) { if (R.parents[k] < 0) { order.push(k); } }
      for (k = 0; k < R.K - 1; k++) { if (R.parents[k] >= 0) { order.push(k); } }
      order.forEach(function (k) {
        if (used[k] || pp[k][2] <= 0) { return; }
        used[k] = true;
        var group = [R.labels[k]];
        for (j = 0; j < R.K; j++) {
          if (!used[j] && Math.hypot(pp[j][0] - pp[k][0], pp[j][1] - pp[k][1]) < 6) {
            used[j] = true; group.push(R.labels[j]);
          }
        }
        var text = group.join(", "), w = ctx.measureText(text).width, h = 12;
        var spots = [[8, -6], [8, 15], [-8 - w, -6], [-8 - w, 15], [8, -19], [-8 - w, -19]];
        for (var s = 0; s < spots.length; s++) {
          var x = pp[k][0] + spots[s][0], y = pp[k][1] + spots[s][1];
          var box = [x - 2, y - h + 2, x + w + 2, y + 3];
          var clash = placed.some(function (b) {
            return box[0] < b[2] && b[0] < box[2] && box[1] < b[3] && b[1] < box[3];
          });
          if (!clash && box[0] >= 0 && box[2] <= W && box[1] >= TOP_BAND && box[3] <= H) {
            placed.push(box);
            ctx.strokeStyle = "rgba(255,255,255,0.85)"; ctx.lineWidth = 3;
            ctx.strokeText(text, x, y);
            ctx.fillStyle = C.label; ctx.fillText(text, x, y);
            return;
          }
        }
      });
    }

    function panel(k, list) {
      var B = basis(cam), ox = k * W, late = [], count = { walls: 0, force: 0, ghosts: 0,
        targets: 0, segments: 0 };
      ctx.save(); ctx.translate(ox, 0);
      ctx.beginPath(); ctx.rect(0, 0, W, H); ctx.clip();
      grid(B); axes(B);
      S.walls.forEach(function (w) {
        if (facing(B, w)) { count.walls += wall(B, w) ? 1 : 0; } else { late.push(w); }
      });
      var prims = [], frames = list.map(function (r) {
        var R = runs[r], i = frameAt(R.time, t), pp = [];
        for (var j = 0; j < R.K; j++) { pp.push(project(B, at(R.pts, R.K, i, j))); }
        return { R: R, r: r, i: i, pp: pp };
      });
      frames.forEach(function (F) {   // pedestals under the roots, the tip's path so far
        var R = F.R, n = R.K - 1;
        R.parents.forEach(function (p, j) {
          if (p >= 0) { return; }
          var q = at(R.pts, R.K, F.i, j);
          if (q[2] > 1e-3) { stroke3(B, [q[0], q[1], 0], q, C.pedestal, 4); }
        });
        ctx.strokeStyle = overlay ? rgba(R.colour, 0.6) : C.trace; ctx.lineWidth = 1.5;
        ctx.beginPath();
        var open = false;
        for (var i = 0; i <= F.i; i++) {
          var s = project(B, at(R.pts, R.K, i, n));
          if (s[2] < B.near) { open = false; continue; }
          if (open) { ctx.lineTo(s[0], s[1]); } else { ctx.moveTo(s[0], s[1]); open = true; }
        }
        ctx.stroke();
        if (R.target && R.target.length > 3) {   // a moving target: its whole path, faint
          ctx.strokeStyle = C.targetPath; ctx.lineWidth = 1.5; ctx.beginPath();
          for (var m = 0; m < R.target.length / 3; m++) {
            var g = project(B, [R.target[3 * m], R.target[3 * m + 1], R.target[3 * m + 2]]);
            if (m) { ctx.lineTo(g[0], g[1]); } else { ctx.moveTo(g[0], g[1]); }
          }
          ctx.stroke();
        }
      });
      frames.forEach(function (F) {   // the real robot: links and joints, sorted by depth
        var R = F.R, pp = F.pp;
        for (var j = 0; j < R.K; j++) {
          var p = R.parents[j];
          if (p >= 0) {
            var a = at(R.pts, R.K, F.i, p), b = at(R.pts, R.K, F.i, j);
            var s = clipped(B, a, b);
            if (s) {
              var depth = (s[0][2] + s[1][2]) / 2;
              prims.push({ z: depth, seg: s, colour: R.colour,
                           w: clamp(2 * B.f * S.radius / depth, 2.5, 18) });
            }
          }
          if (pp[j][2] > B.near && R.parents[j] >= 0 && j !== R.K - 1) {
            prims.push({ z: pp[j][2] - 1e-6, disc: pp[j], colour: R.colour,
                         r: clamp(1.35 * B.f * S.radius / pp[j][2], 3, 11) });
          }
        }
      });
      prims.sort(function (a, b) { return b.z - a.z; });
      ctx.lineCap = "round";
      prims.forEach(function (q) {
        if (q.seg) {
          var a = q.seg[0], b = q.seg[1];
          ctx.strokeStyle = q.colour; ctx.lineWidth = q.w;
          ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
          ctx.strokeStyle = "rgba(255,255,255,0.2)"; ctx.lineWidth = 0.3 * q.w;
          ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
          count.segments += 1;
        } else {
          disc(q.disc, q.r, C.joint, q.colour, 1.5);
        }
      });
      ctx.lineCap = "butt";
      frames.forEach(function (F) {   // the virtual configuration C#1 believes in, dashed,
        var R = F.R, j;               // where it departs from the real robot (robot3d.GHOST)
        F.vv = null;
        if (!R.virt) { return; }
        var colour = overlay ? rgba(R.colour, 0.55) : C.ghost, apart = [];
        for (j = 0; j < R.K; j++) {
          var a = at(R.virt, R.K, F.i, j), b = at(R.pts, R.K, F.i, j);
          apart.push(Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]) > data.ghost);
        }
        ctx.setLineDash([6, 4]);
        F.vv = [];
        for (j = 0; j < R.K; j++) {
          var p = R.parents[j], v = at(R.virt, R.K, F.i, j);
          F.vv.push(project(B, v));
          if (p >= 0 && (apart[j] || apart[p])) {
            stroke3(B, at(R.virt, R.K, F.i, p), v, colour, 2.5);
            count.ghosts += 1;
          }
        }
        ctx.setLineDash([]);
        F.vv.forEach(function (q, m) {
          if (apart[m] && q[2] > B.near) { disc(q, 3, null, colour, 1.5); }
        });
      });
      frames.forEach(function (F) {   // the target, the contact force
        var R = F.R, n = R.K - 1;
        F.target = F.forceEnd = null;
        if (R.target) {
          var rows = R.target.length / 3, m = rows === 1 ? 0 : F.i;
          var g = project(B, [R.target[3 * m], R.target[3 * m + 1], R.target[3 * m + 2]]);
          if (g[2] > B.near) {
            ctx.strokeStyle = C.target; ctx.lineWidth = 2.5;
            ctx.beginPath(); ctx.moveTo(g[0] - 9, g[1]); ctx.lineTo(g[0] + 9, g[1]);
            ctx.moveTo(g[0], g[1] - 9); ctx.lineTo(g[0], g[1] + 9); ctx.stroke();
            disc(g, 5, null, C.target, 1.5);
            count.targets += 1;
          }
          F.target = g;
        }
        if (R.force && S.newtons_per_metre > 0) {
          var tip = at(R.pts, R.K, F.i, n), f = at(R.force, 1, F.i, 0), s = S.newtons_per_metre;
          var seg = clipped(B, tip, [tip[0] + f[0] / s, tip[1] + f[1] / s, tip[2] + f[2] / s]);
          if (seg && arrow(seg[0], seg[1], C.force)) { count.force += 1; }
          F.forceEnd = seg ? seg[1] : null;
        }
      });
      late.forEach(function (w) { count.walls += wall(B, w) ? 1 : 0; });   // seen from behind
      if (names.checked && frames.length) { labels(frames[0].R, frames[0].pp); }
      frames.forEach(function (F) {   // markers on top: the roots (base) and the tip
        var R = F.R;
        R.parents.forEach(function (p, j) {
          if (p < 0 && F.pp[j][2] > B.near) { disc(F.pp[j], 6, C.base); }
        });
        var tip = F.pp[R.K - 1];
        if (tip[2] > B.near) { disc(tip, 5.5, C.tip, overlay ? R.colour : null, 1.5); }
      });
      var texts = frames.map(function (F) { return status(F); });
      ctx.fillStyle = C.text; ctx.font = "bold 13px sans-serif";
      ctx.fillText(overlay ? list.map(function (r) { return runs[r].title; }).join(" vs ")
                           : runs[list[0]].title, 8, 17);
      ctx.font = "12px monospace";
      if (overlay) {
        ctx.fillText("t = " + t.toFixed(4) + " s", 8, 35);
        ctx.textAlign = "right";
        frames.forEach(function (F, j) {
          ctx.fillStyle = F.R.colour; ctx.fillText(texts[j].detail, W - 8, 17 + 15 * j);
        });
        ctx.textAlign = "left";
      } else {
        ctx.fillText(texts[0].time + (texts[0].detail ? "   " + texts[0].detail : ""), 8, 35);
      }
      ctx.fillStyle = C.muted; ctx.font = "11px sans-serif";
      ctx.fillText("grid " + S.grid.step + " m" + (S.newtons_per_metre > 0 ? "   force arrow " +
                   S.newtons_per_metre + " N per m" : ""), 8, H - 7);
      ctx.restore();
      frames.forEach(function (F) {
        info[F.r] = {
          run: F.r, frame: F.i, time: F.R.time[F.i], panel: k,
          points: F.pp.map(function (p) { return [p[0] + ox, p[1], p[2]]; }),
          virtual: F.vv && F.vv.map(function (p) { return [p[0] + ox, p[1], p[2]]; }),
          target: F.target && [F.target[0] + ox, F.target[1]],
          forceEnd: F.forceEnd && [F.forceEnd[0] + ox, F.forceEnd[1]]
        };
      });
      Object.keys(count).forEach(function (key) { drawn[key] = (drawn[key] || 0) + count[key]; });
      return texts.map(function (x) { return x.text; });
    }

    function status(F) {       // the time, the tip's distance to the target, the force
      var R = F.R, n = R.K - 1, time = "t = " + R.time[F.i].toFixed(4) + " s", parts = [];
      if (R.target) {
        var rows = R.target.length / 3, m = rows === 1 ? 0 : F.i, p = at(R.pts, R.K, F.i, n);
        var e = Math.hypot(R.target[3 * m] - p[0], R.target[3 * m + 1] - p[1],
                           R.target[3 * m + 2] - p[2]);
        parts.push("tip error " + (1000 * e).toFixed(1) + " mm");
      }
      if (R.force) {
        var f = at(R.force, 1, F.i, 0);
        parts.push("|F| " + Math.hypot(f[0], f[1], f[2]).toFixed(1) + " N");
      }
      var detail = (overlay ? R.title + ": " : "") + parts.join(", ");
      return { time: time, detail: parts.length ? detail : (overlay ? R.title : ""),
               text: (runs.length > 1 ? R.title + ": " : "") + [time].concat(parts).join(", ") };
    }

    function draw() {
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      ctx.fillStyle = C.background; ctx.fillRect(0, 0, W * panels.length, H);
      drawn = {};
      var texts = [];
      panels.forEach(function (list, k) { texts = texts.concat(panel(k, list)); });
      ctx.strokeStyle = C.separator; ctx.lineWidth = 1;
      for (var k = 1; k < panels.length; k++) {
        ctx.beginPath(); ctx.moveTo(k * W + 0.5, 0); ctx.lineTo(k * W + 0.5, H); ctx.stroke();
      }
      readout.textContent = texts.join(" | ");
      slider.value = t;
    }

    // a timer, not requestAnimationFrame: a headless browser's virtual time drives timers
    function tick() {
      if (!playing) { return; }
      var now = window.performance.now();
      if (last !== null) { t = Math.min(data.t1, t + speed * (now - last) / 1000); }
      last = now;
      if (t >= data.t1) { pause(); } else { window.setTimeout(tick, 1000 / 60); }
      draw();
    }

    function play() {
      if (t >= data.t1) { t = data.t0; }
      playing = true; last = null; button.textContent = "Pause";
      tick();
    }

    function pause() { playing = false; button.textContent = "Play"; }

    // the view: drag orbits, shift- or right-drag pans, the wheel or two fingers zoom
    var pointers = {}, mode = "orbit";
    function orbit(dx, dy) {
      cam.azimuth -= data.orbit * dx;
      cam.elevation = clamp(cam.elevation + data.orbit * dy, -LIMIT, LIMIT);
    }
    function pan(dx, dy) {
      var B = basis(cam), s = cam.distance / cam.focal;
      for (var i = 0; i < 3; i++) { cam.target[i] += (-dx * B.u[i] + dy * B.v[i]) * s; }
    }
    function zoom(factor) {
      cam.distance = clamp(cam.distance * factor, 0.05 * start.distance, 20 * start.distance);
    }
    canvas.addEventListener("pointerdown", function (e) {
      if (canvas.setPointerCapture) { canvas.setPointerCapture(e.pointerId); }
      pointers[e.pointerId] = [e.clientX, e.clientY];
      mode = (e.button === 2 || e.shiftKey) ? "pan" : "orbit";
      canvas.style.cursor = "grabbing";
      e.preventDefault();
    });
    canvas.addEventListener("pointermove", function (e) {
      var p = pointers[e.pointerId];
      if (!p) { return; }
      var ids = Object.keys(pointers);
      if (ids.length === 1) {
        if (mode === "pan") { pan(e.clientX - p[0], e.clientY - p[1]); }
        else { orbit(e.clientX - p[0], e.clientY - p[1]); }
      } else if (ids.length === 2) {
        var o = pointers[String(ids[0]) === String(e.pointerId) ? ids[1] : ids[0]];
        var before = Math.hypot(p[0] - o[0], p[1] - o[1]);
        var after = Math.hypot(e.clientX - o[0], e.clientY - o[1]);
        if (before > 0 && after > 0) { zoom(before / after); }
      }
      pointers[e.pointerId] = [e.clientX, e.clientY];
      draw();
    });
    function release(e) { delete pointers[e.pointerId]; canvas.style.cursor = ""; }
    canvas.addEventListener("pointerup", release);
    canvas.addEventListener("pointercancel", release);
    canvas.addEventListener("contextmenu", function (e) { e.preventDefault(); });
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      var d = e.deltaY * (e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? H : 1);
      zoom(Math.exp(data.zoom * d));
      draw();
    }, { passive: false });
    reset.addEventListener("click", function () { cam = copyCamera(start); draw(); });
    names.addEventListener("change", draw);

    slider.min = data.t0; slider.max = data.t1; slider.step = "any";
    button.addEventListener("click", function () { if (playing) { pause(); } else { play(); } });
    slider.addEventListener("input", function () {
      pause(); t = parseFloat(slider.value); draw();
    });
    speedSelect.addEventListener("change", function () { speed = parseFloat(speedSelect.value); });
    if (query.has("t")) { t = clamp(parseFloat(query.get("t")), data.t0, data.t1); }

    players.push({
      root: root,
      camera: function () { return copyCamera(cam); },
      startCamera: function () { return copyCamera(start); },
      setCamera: function (c) { cam = copyCamera(c); draw(); },
      seek: function (x) { pause(); t = clamp(x, data.t0, data.t1); draw(); },
      time: function () { return t; },
      playing: function () { return playing; },
      speed: function () { return speed; },
      projected: function () { return info.slice(); },
      drawn: function () { return JSON.parse(JSON.stringify(drawn)); }
    });
    draw();
    root.setAttribute("data-ready", "1");
    if (query.has("play")) { play(); }
  }

  document.querySelectorAll(".wavecosim-robot3d").forEach(setup);
})();

// wavecosim: the player of the arm animations (cosim/app/report/animate.py writes the data).
// Every element with class "wavecosim-arm" holds a <canvas>, the controls and its data as
// JSON in a script element of class "arm-data". No network, no libraries.
// The page's query sets the start: ?t=0.25 shows that time, paused; ?play plays from the
// start; ?speed=1 sets the speed (simulated seconds per second).
(function () {
  "use strict";
  // The marker colours are unique on the canvas: tests find the drawn tip, base and target
  // by them. Keep them in step with animate.MARKERS.
  var C = {
    link: "#3a3a3a", joint: "#ffffff", base: "rgb(0,102,204)", tip: "rgb(220,0,0)",
    target: "rgb(0,150,0)", angle: "rgba(0,150,0,0.55)", trace: "rgba(255,140,0,0.8)",
    virtual: "rgba(40,100,240,0.6)",
    force: "rgb(150,0,150)", wall: "#8a8a8a", text: "#222222", note: "#a00000"
  };

  function frameAt(times, t) {   // the last frame at or before t (the first before any)
    var lo = 0, hi = times.length - 1;
    if (t < times[0]) { return 0; }
    while (lo < hi) {
      var mid = (lo + hi + 1) >> 1;
      if (times[mid] <= t + 1e-9) { lo = mid; } else { hi = mid - 1; }
    }
    return lo;
  }

  // a series that does not change is stored as one row (animate.motion_data)
  function row(series, i) { return series.length === 1 ? series[0] : series[i]; }

  function fmt(x, digits) { return " " + x.toFixed(digits); }

  function setup(root) {
    var data = JSON.parse(root.querySelector("script.arm-data").textContent);
    var canvas = root.querySelector("canvas"), ctx = canvas.getContext("2d");
    var slider = root.querySelector("input.time"), button = root.querySelector("button.play");
    var speedSelect = root.querySelector("select.speed"), readout = root.querySelector(".readout");
    var v = data.view, query = new URLSearchParams(window.location.search);
    var t = data.t0, playing = false, last = null, speed = data.speed;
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

    function px(k, x, y) {   // world [m] to canvas pixels of panel k (animate.View)
      return [k * v.width + v.origin[0] + v.scale * x, v.origin[1] - v.scale * y];
    }

    function polyline(k, flat, close) {
      ctx.beginPath();
      for (var j = 0; j < flat.length; j += 2) {
        var p = px(k, flat[j], flat[j + 1]);
        if (j === 0) { ctx.moveTo(p[0], p[1]); } else { ctx.lineTo(p[0], p[1]); }
      }
      if (close) { ctx.closePath(); }
    }

    function disc(p, r, fill, stroke) {
      ctx.beginPath(); ctx.arc(p[0], p[1], r, 0, 2 * Math.PI);
      ctx.fillStyle = fill; ctx.fill();
      if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = 1.5; ctx.stroke(); }
    }

    function environment(k, env) {
      env.forEach(function (e) {
        if (e.kind === "wall") {
          var tx = -e.normal[1], ty = e.normal[0], L = 4;
          var a = px(k, e.point[0] - L * tx, e.point[1] - L * ty);
          var b = px(k, e.point[0] + L * tx, e.point[1] + L * ty);
          ctx.strokeStyle = C.wall; ctx.lineWidth = 3;
          ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
          ctx.lineWidth = 1;        // hatching on the solid side (against the normal)
          for (var s = -L; s <= L; s += 0.03) {
            var p = px(k, e.point[0] + s * tx, e.point[1] + s * ty);
            var q = px(k, e.point[0] + s * tx - 0.025 * (e.normal[0] + tx),
                       e.point[1] + s * ty - 0.025 * (e.normal[1] + ty));
            ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
          }
        } else if (e.kind === "anchor") {
          var c = px(k, e.point[0], e.point[1]);
          ctx.fillStyle = C.wall; ctx.fillRect(c[0] - 6, c[1] - 6, 12, 12);
        }
      });
    }

    function panel(k, P) {
      var i = frameAt(P.time, t), joints = P.joints[i], n = joints.length;
      ctx.save();
      ctx.beginPath(); ctx.rect(k * v.width, 0, v.width, v.height); ctx.clip();
      environment(k, P.environment);
      P.environment.forEach(function (e) {   // the anchor's spring, to the tip
        if (e.kind !== "anchor") { return; }
        ctx.setLineDash([4, 3]); ctx.strokeStyle = C.wall; ctx.lineWidth = 1.5;
        polyline(k, [e.point[0], e.point[1], joints[n - 2], joints[n - 1]]); ctx.stroke();
        ctx.setLineDash([]);
      });
      var trace = [];                             // the tip's path so far
      for (var j = 0; j <= i; j++) { trace.push(P.joints[j][n - 2], P.joints[j][n - 1]); }
      ctx.strokeStyle = C.trace; ctx.lineWidth = 1.5; polyline(k, trace); ctx.stroke();
      if (P.target) {                             // target pose: a cross and its angle
        var r = row(P.target, i), c = px(k, r[0], r[1]), L = 0.07 * v.scale;
        ctx.strokeStyle = C.target; ctx.lineWidth = 2.5;
        ctx.beginPath(); ctx.moveTo(c[0] - 8, c[1]); ctx.lineTo(c[0] + 8, c[1]);
        ctx.moveTo(c[0], c[1] - 8); ctx.lineTo(c[0], c[1] + 8); ctx.stroke();
        ctx.strokeStyle = C.angle; ctx.lineWidth = 1.5; ctx.beginPath(); ctx.moveTo(c[0], c[1]);
        ctx.lineTo(c[0] + L * Math.cos(r[2]), c[1] - L * Math.sin(r[2])); ctx.stroke();
      }
      var base = px(k, 0, 0);                     // a pedestal under the base joint
      ctx.fillStyle = "#c8c8c8";
      ctx.beginPath(); ctx.moveTo(base[0], base[1]); ctx.lineTo(base[0] - 14, base[1] + 20);
      ctx.lineTo(base[0] + 14, base[1] + 20); ctx.closePath(); ctx.fill();
      ctx.strokeStyle = C.link; ctx.lineWidth = 6; ctx.lineCap = "round";
      polyline(k, joints); ctx.stroke(); ctx.lineCap = "butt";
      for (var a = 2; a < n - 2; a += 2) {
        disc(px(k, joints[a], joints[a + 1]), 5, C.joint, C.link);
      }
      if (P.virtual) {       // the arm C#1 believes in (q_v for q2): faint, dashed, on top
        var w = row(P.virtual, i);
        ctx.setLineDash([7, 5]); ctx.strokeStyle = C.virtual; ctx.lineWidth = 2.5;
        polyline(k, w); ctx.stroke(); ctx.setLineDash([]);
        for (var m = 2; m < w.length - 2; m += 2) { disc(px(k, w[m], w[m + 1]), 3, C.virtual); }
      }
      disc(base, 6, C.base);
      var tip = px(k, joints[n - 2], joints[n - 1]);
      if (P.force) {                              // contact force on the tip
        var f = row(P.force, i), s = P.force_scale * v.scale, fx = f[0] * s, fy = -f[1] * s;
        var len = Math.hypot(fx, fy);
        if (len > 2) {
          var ux = fx / len, uy = fy / len, e = [tip[0] + fx, tip[1] + fy];
          ctx.strokeStyle = C.force; ctx.fillStyle = C.force; ctx.lineWidth = 3;
          ctx.beginPath(); ctx.moveTo(tip[0], tip[1]); ctx.lineTo(e[0], e[1]); ctx.stroke();
          ctx.beginPath(); ctx.moveTo(e[0] + 9 * ux, e[1] + 9 * uy);
          ctx.lineTo(e[0] - 5 * uy, e[1] + 5 * ux); ctx.lineTo(e[0] + 5 * uy, e[1] - 5 * ux);
          ctx.closePath(); ctx.fill();
        }
      }
      disc(tip, 5, C.tip);
      ctx.fillStyle = C.text; ctx.font = "bold 13px sans-serif";
      ctx.fillText(P.title, k * v.width + 8, 17);
      ctx.font = "12px monospace";
      ctx.fillText("t = " + P.time[i].toFixed(4) + " s", k * v.width + 8, 34);
      if (P.error) {
        var e3 = row(P.error, i);
        ctx.fillText("tip error " + (1000 * Math.hypot(e3[0], e3[1])).toFixed(2) + " mm (x" +
                     fmt(1000 * e3[0], 2) + ", y" + fmt(1000 * e3[1], 2) + "), phi" +
                     fmt(e3[2], 4) + " rad", k * v.width + 8, 50);
      }
      if (P.note && t >= P.t_end - 1e-9) {
        ctx.fillStyle = C.note; ctx.fillText(P.note, k * v.width + 8, v.height - 8);
      }
      ctx.restore();
      return "t = " + P.time[i].toFixed(4) + " s" + (P.error ? ", tip error " +
        (1000 * Math.hypot(row(P.error, i)[0], row(P.error, i)[1])).toFixed(2) + " mm" : "");
    }

    function draw() {
      ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, canvas.width, canvas.height);
      var texts = data.panels.map(function (P, k) {
        return (data.panels.length > 1 ? P.title + ": " : "") + panel(k, P);
      });
      if (data.panels.length > 1) {
        ctx.strokeStyle = "#cccccc"; ctx.lineWidth = 1;
        for (var k = 1; k < data.panels.length; k++) {
          ctx.beginPath(); ctx.moveTo(k * v.width + 0.5, 0);
          ctx.lineTo(k * v.width + 0.5, v.height); ctx.stroke();
        }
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

    slider.min = data.t0; slider.max = data.t1; slider.step = "any";
    button.addEventListener("click", function () { if (playing) { pause(); } else { play(); } });
    slider.addEventListener("input", function () {
      pause(); t = parseFloat(slider.value); draw();
    });
    speedSelect.addEventListener("change", function () { speed = parseFloat(speedSelect.value); });
    if (query.has("t")) { t = Math.max(data.t0, Math.min(data.t1, parseFloat(query.get("t")))); }
    draw();
    root.setAttribute("data-ready", "1");
    if (query.has("play")) { play(); }
  }

  document.querySelectorAll(".wavecosim-arm").forEach(setup);
})();

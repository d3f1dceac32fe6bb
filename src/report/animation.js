// squeal report: the pad on the disc, drawn from the embedded run data (no network, no
// external files). Errors are collected into #errors by the handler installed in <head>.
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("run-data").textContent);
  var canvas = document.getElementById("pad-canvas");
  var ctx = canvas.getContext("2d");
  var slider = document.getElementById("time-slider");
  var play = document.getElementById("play");
  var speed = document.getElementById("speed");
  var frameOut = document.getElementById("frame");
  var drawnOut = document.getElementById("frames-drawn");
  var viewSel = document.getElementById("view");
  var modeOut = document.getElementById("mode-frames");
  var nb = D.bodies.length, nc = D.contacts.length, nrun = D.t.length;
  var F = D.exaggeration;
  // The dominant mode (optional): its poses about the equilibrium, already scaled.
  var M = D.mode || null;
  var nmode = M ? M.dq.length / (3 * nb) : 0;
  var view = "run", nf = nrun, modeDrawn = 0;
  slider.max = String(Math.max(nf - 1, 0));

  function pose(b, f) {
    if (view === "mode") {
      var k = 3 * (nb * f + b);
      return [M.rest[3 * b] + M.dq[k], M.rest[3 * b + 1] + M.dq[k + 1], M.rest[3 * b + 2] + M.dq[k + 2]];
    }
    var r = D.bodies[b].rest, k2 = 3 * (nb * f + b);
    return [r[0] + F * D.dq[k2], r[1] + F * D.dq[k2 + 1], r[2] + F * D.dq[k2 + 2]];
  }
  function force(f, j) { return view === "mode" ? M.n[j] : D.n[nc * f + j]; }
  function world(p, q) {
    var c = Math.cos(p[2]), s = Math.sin(p[2]);
    return [p[0] + c * q[0] - s * q[1], p[1] + s * q[0] + c * q[1]];
  }

  // World box: bodies at rest, anchors, disc faces; then a margin.
  var lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
  function grow(p) {
    lo[0] = Math.min(lo[0], p[0]); lo[1] = Math.min(lo[1], p[1]);
    hi[0] = Math.max(hi[0], p[0]); hi[1] = Math.max(hi[1], p[1]);
  }
  D.bodies.forEach(function (b) {
    [[-1, -1], [1, -1], [1, 1], [-1, 1]].forEach(function (c) {
      grow(world(b.rest, [c[0] * b.hw, c[1] * b.hh]));
    });
  });
  D.springs.forEach(function (s) { if (s.anchor.ground) grow(s.anchor.ground); });
  D.contacts.forEach(function (c) { grow([lo[0], c.level]); });
  var span = Math.max(hi[0] - lo[0], hi[1] - lo[1]);
  var disc = 0.12 * span;
  lo = [lo[0] - 0.08 * span, lo[1] - disc - 0.04 * span];
  hi = [hi[0] + 0.08 * span, hi[1] + disc + 0.04 * span];
  var scale = Math.min(canvas.width / (hi[0] - lo[0]), canvas.height / (hi[1] - lo[1]));
  var ox = (canvas.width - scale * (hi[0] - lo[0])) / 2, oy = (canvas.height - scale * (hi[1] - lo[1])) / 2;
  function px(p) { return [ox + scale * (p[0] - lo[0]), canvas.height - oy - scale * (p[1] - lo[1])]; }

  function zigzag(a, b, turns, width) {
    var dx = b[0] - a[0], dy = b[1] - a[1], l = Math.hypot(dx, dy) || 1;
    var nx = -dy / l, ny = dx / l;
    ctx.beginPath(); ctx.moveTo(a[0], a[1]);
    var n = 2 * turns;
    for (var i = 1; i < n; i++) {
      var u = (i + 0.5) / (n + 1), side = i % 2 ? 1 : -1;
      ctx.lineTo(a[0] + u * dx + side * width * nx, a[1] + u * dy + side * width * ny);
    }
    ctx.lineTo(b[0], b[1]); ctx.stroke();
  }

  var drawn = 0, current = 0, timer = null;
  function draw(f) {
    ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    // Disc faces: the disc lies on the side a face's normal points away from.
    D.contacts.forEach(function (c) {
      var a = px([lo[0], c.level]), b = px([hi[0], c.level - c.normal * disc]);
      ctx.fillStyle = "#d9d9d9"; ctx.fillRect(a[0], Math.min(a[1], b[1]), b[0] - a[0], Math.abs(b[1] - a[1]));
      ctx.strokeStyle = "#555555"; ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], a[1]); ctx.stroke();
    });
    var poses = [];
    for (var b = 0; b < nb; b++) poses.push(pose(b, f));
    // Bodies first, the largest first: a caliper is drawn behind its pads, and the springs
    // and contacts over both.
    var order = D.bodies.map(function (bd, i) { return i; });
    order.sort(function (a, b) { return D.bodies[b].hw * D.bodies[b].hh - D.bodies[a].hw * D.bodies[a].hh || a - b; });
    order.forEach(function (i, rank) {
      var bd = D.bodies[i];
      ctx.beginPath();
      [[-1, -1], [1, -1], [1, 1], [-1, 1]].forEach(function (c, k) {
        var q = px(world(poses[i], [c[0] * bd.hw, c[1] * bd.hh]));
        if (k === 0) ctx.moveTo(q[0], q[1]); else ctx.lineTo(q[0], q[1]);
      });
      ctx.closePath();
      ctx.fillStyle = nb > 1 && rank === 0 ? "rgba(180,180,180,0.35)" : "rgba(204,121,167,0.55)";
      ctx.fill();
      ctx.strokeStyle = "#333333"; ctx.lineWidth = 1.5; ctx.stroke();
      var c0 = px(poses[i]);
      ctx.fillStyle = "#333333"; ctx.font = "12px sans-serif";
      if (nb > 1) ctx.fillText(bd.name, c0[0] - 3 * bd.name.length, c0[1] + 4);
    });
    // Support springs.
    ctx.strokeStyle = "#0072b2"; ctx.lineWidth = 1.5;
    D.springs.forEach(function (s) {
      var p = px(world(poses[s.body], s.point));
      var a = s.anchor.ground ? px(s.anchor.ground) : px(world(poses[s.anchor.body], s.anchor.point));
      ctx.strokeStyle = "#0072b2";
      zigzag(a, p, 6, 5);
      ctx.fillStyle = "#0072b2"; ctx.fillRect(a[0] - 4, a[1] - 4, 8, 8);
    });
    // Contact springs: green while in contact, red (dashed) once contact is lost; each
    // numbered, its force listed top left (labels beside the springs overlap on a caliper).
    var lost = 0;
    D.contacts.forEach(function (c, j) {
      var n = force(f, j), on = n > D.threshold;
      if (!on) lost++;
      var p = world(poses[c.body], c.point);
      var a = px(p), b = px([p[0], c.level]);
      ctx.strokeStyle = on ? "#009e73" : "#d55e00"; ctx.lineWidth = on ? 2.5 : 1.5;
      ctx.setLineDash(on ? [] : [4, 3]);
      zigzag(a, b, 3, 4); ctx.setLineDash([]);
      ctx.fillStyle = ctx.strokeStyle;
      ctx.beginPath(); ctx.arc(b[0], b[1], 4, 0, 2 * Math.PI); ctx.fill();
      ctx.font = "12px sans-serif";
      ctx.fillText(String(j + 1), (a[0] + b[0]) / 2 + 8, (a[1] + b[1]) / 2 + 4);
      ctx.fillText((j + 1) + " " + c.name + " N/P0 = " + (Math.abs(n) < 5e-4 ? 0 : n).toFixed(3), 10, 40 + 16 * j);
    });
    ctx.fillStyle = "#000000"; ctx.font = "14px sans-serif";
    if (view === "mode") {
      ctx.fillText("mode " + (M.index + 1) + ": " + M.frequency_hz.toFixed(1) + " Hz, growth " + M.growth_rate.toPrecision(4) +
        " 1/s" + (nmode > 1 ? ", phase " + (360 * f / nmode).toFixed(0) + " deg" : ", static displacement (real mode)") +
        "; shape x " + M.amplitude.toPrecision(3) + " about the equilibrium", 10, 20);
      modeDrawn++;
      modeOut.textContent = String(modeDrawn);
    } else {
      ctx.fillText("t = " + (1e3 * D.t[f]).toFixed(3) + " ms   displacements x " + F +
        "   disc speed " + D.disc_speed + " m/s \u2192   contacts lost: " + lost, 10, 20);
    }
    slider.value = String(f);
    frameOut.textContent = String(f);
    drawn++;
    drawnOut.textContent = String(drawn);
  }

  function tick() {
    current += parseInt(speed.value, 10);
    if (current >= nf) current = 0;
    draw(current);
  }
  function setPlaying(on) {
    if (on && timer === null) timer = setInterval(tick, 33);
    if (!on && timer !== null) { clearInterval(timer); timer = null; }
    play.textContent = on ? "pause" : "play";
  }
  play.addEventListener("click", function () { setPlaying(timer === null); });
  viewSel.addEventListener("change", function () {
    view = viewSel.value === "mode" && M ? "mode" : "run";
    nf = view === "mode" ? nmode : nrun;
    slider.max = String(Math.max(nf - 1, 0));
    current = 0;
    if (nf > 0) draw(0);
  });
  slider.addEventListener("input", function () { current = parseInt(slider.value, 10); draw(current); });
  // A link to a moment: report.html#frame=N opens paused at frame N.
  var m = /frame=(\d+)/.exec(window.location.hash);
  // report.html#mode opens with the mode shown (a link to the mode's animation).
  if (M && /mode/.test(window.location.hash)) {
    viewSel.value = "mode"; view = "mode"; nf = nmode;
    slider.max = String(Math.max(nf - 1, 0));
  }
  if (nf > 0 && m) {
    current = Math.min(parseInt(m[1], 10), nf - 1);
    draw(current);
    setPlaying(false);
  } else if (nf > 0) {
    draw(0);
    setPlaying(true);
  }
})();

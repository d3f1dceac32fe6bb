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
  var nb = D.bodies.length, nc = D.contacts.length, nf = D.t.length;
  var F = D.exaggeration;
  slider.max = String(Math.max(nf - 1, 0));

  function pose(b, f) {
    var r = D.bodies[b].rest, k = 3 * (nb * f + b);
    return [r[0] + F * D.dq[k], r[1] + F * D.dq[k + 1], r[2] + F * D.dq[k + 2]];
  }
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
    // Support springs.
    ctx.strokeStyle = "#0072b2"; ctx.lineWidth = 1.5;
    D.springs.forEach(function (s) {
      var p = px(world(poses[s.body], s.point));
      var a = s.anchor.ground ? px(s.anchor.ground) : px(world(poses[s.anchor.body], s.anchor.point));
      zigzag(a, p, 6, 5);
      ctx.fillStyle = "#0072b2"; ctx.fillRect(a[0] - 4, a[1] - 4, 8, 8);
    });
    // Contact springs: green while in contact, red (dashed) once contact is lost.
    var lost = 0;
    D.contacts.forEach(function (c, j) {
      var n = D.n[nc * f + j], on = n > D.threshold;
      if (!on) lost++;
      var p = world(poses[c.body], c.point);
      var a = px(p), b = px([p[0], c.level]);
      ctx.strokeStyle = on ? "#009e73" : "#d55e00"; ctx.lineWidth = on ? 2.5 : 1.5;
      ctx.setLineDash(on ? [] : [4, 3]);
      zigzag(a, b, 3, 4); ctx.setLineDash([]);
      ctx.fillStyle = ctx.strokeStyle;
      ctx.beginPath(); ctx.arc(b[0], b[1], 4, 0, 2 * Math.PI); ctx.fill();
      ctx.font = "13px sans-serif";
      ctx.fillText(c.name + " N/P0 = " + (Math.abs(n) < 5e-4 ? 0 : n).toFixed(3), a[0] + 6, a[1] + (c.normal > 0 ? 18 : -10));
    });
    // Bodies.
    D.bodies.forEach(function (bd, i) {
      ctx.beginPath();
      [[-1, -1], [1, -1], [1, 1], [-1, 1]].forEach(function (c, k) {
        var q = px(world(poses[i], [c[0] * bd.hw, c[1] * bd.hh]));
        if (k === 0) ctx.moveTo(q[0], q[1]); else ctx.lineTo(q[0], q[1]);
      });
      ctx.closePath();
      ctx.fillStyle = "rgba(204,121,167,0.55)"; ctx.fill();
      ctx.strokeStyle = "#333333"; ctx.lineWidth = 1.5; ctx.stroke();
    });
    ctx.fillStyle = "#000000"; ctx.font = "14px sans-serif";
    ctx.fillText("t = " + (1e3 * D.t[f]).toFixed(3) + " ms   displacements x " + F +
      "   disc speed " + D.disc_speed + " m/s \u2192   contacts lost: " + lost, 10, 20);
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
  slider.addEventListener("input", function () { current = parseInt(slider.value, 10); draw(current); });
  // A link to a moment: report.html#frame=N opens paused at frame N.
  var m = /frame=(\d+)/.exec(window.location.hash);
  if (nf > 0 && m) {
    current = Math.min(parseInt(m[1], 10), nf - 1);
    draw(current);
    setPlaying(false);
  } else if (nf > 0) {
    draw(0);
    setPlaying(true);
  }
})();

// A small scrolling line plot on a <canvas> (ours; no third-party code): points [t, y] over
// the last `span` seconds, autoscaled y with a zero line and tick labels.
"use strict";
class ScrollPlot {
  constructor(canvas, { span = 10, label = "", unit = "" } = {}) {
    this.c = canvas; this.ctx = canvas.getContext("2d"); this.span = span;
    this.label = label; this.unit = unit; this.pts = [];
  }
  push(points) {
    for (const p of points) this.pts.push(p);
    if (this.pts.length) {
      const t1 = this.pts[this.pts.length - 1][0];
      let i = 0;
      while (i < this.pts.length && this.pts[i][0] < t1 - this.span) i++;
      if (i) this.pts.splice(0, i);
    }
  }
  draw(mean) {
    const { ctx, c } = this, w = c.width, h = c.height, L = 50, R = 8, T = 10, B = 22;
    ctx.clearRect(0, 0, w, h);
    ctx.font = "11px sans-serif"; ctx.fillStyle = "#333"; ctx.strokeStyle = "#ccc";
    ctx.strokeRect(L, T, w - L - R, h - T - B);
    if (!this.pts.length) { ctx.fillText("no samples yet", L + 10, T + 20); return; }
    const t1 = this.pts[this.pts.length - 1][0], t0 = t1 - this.span;
    let lo = Math.min(0, ...this.pts.map(p => p[1])), hi = Math.max(0, ...this.pts.map(p => p[1]));
    if (hi - lo < 1e-6) { hi += 1e-3; lo -= 1e-3; }
    const pad = 0.05 * (hi - lo); lo -= pad; hi += pad;
    const X = t => L + (t - t0) / this.span * (w - L - R), Y = y => T + (hi - y) / (hi - lo) * (h - T - B);
    ctx.textAlign = "right";
    for (let k = 0; k <= 4; k++) {
      const y = lo + (hi - lo) * k / 4;
      ctx.fillText((y * 1000).toFixed(1), L - 4, Y(y) + 4);
      ctx.beginPath(); ctx.moveTo(L, Y(y)); ctx.lineTo(w - R, Y(y)); ctx.strokeStyle = "#eee"; ctx.stroke();
    }
    ctx.textAlign = "left"; ctx.fillText(`${this.label} [m${this.unit}], last ${this.span} s`, L + 4, h - 6);
    ctx.beginPath(); ctx.strokeStyle = "#999"; ctx.moveTo(L, Y(0)); ctx.lineTo(w - R, Y(0)); ctx.stroke();
    ctx.beginPath(); ctx.strokeStyle = "#06c"; ctx.lineWidth = 1.5;
    this.pts.forEach((p, i) => (i ? ctx.lineTo(X(p[0]), Y(p[1])) : ctx.moveTo(X(p[0]), Y(p[1]))));
    ctx.stroke(); ctx.lineWidth = 1;
    if (mean !== null && mean !== undefined) {
      ctx.beginPath(); ctx.strokeStyle = "#e65100"; ctx.setLineDash([5, 4]);
      ctx.moveTo(L, Y(mean)); ctx.lineTo(w - R, Y(mean)); ctx.stroke(); ctx.setLineDash([]);
    }
  }
}
window.ScrollPlot = ScrollPlot;

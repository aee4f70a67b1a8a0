// The console's mission panel: load an events TOML (its text goes to the host, which checks it),
// preview the predicted path (`featherstar device mission --dry-run`), run, pause / resume, abort.
// Uses app.js's command() and $(); draws the host's state, checks nothing itself.
"use strict";

$("#mission-load").addEventListener("click", async () => {
  const f = $("#mission-file").files[0];
  if (!f) { showMessage("mission load refused: choose an events file first", true); return; }
  const fields = { toml: await f.text(), name: f.name, stroke: { preset: Number($("#mission-preset").value) },
    layers_on: [1, 2].filter(n => $(`#mission-layer${n}`).checked) };
  if ($("#mission-duration").value !== "") fields.duration_s = num($("#mission-duration"));
  command("mission_load", fields, `load mission ${f.name}`);
});
$("#mission-preview").addEventListener("click", () => command(
  "mission_preview", {feathers: $("#mission-preview-feathers").value}, "mission preview"));
$("#mission-run").addEventListener("click", () => command("mission_run", {}, "run mission"));
$("#mission-pause").addEventListener("click", () => {
  const paused = state && state.mission && state.mission.state === "paused";
  command(paused ? "mission_resume" : "mission_pause", {}, paused ? "resume mission" : "pause mission");
});
$("#mission-abort").addEventListener("click", () => command("mission_abort", {}, "abort mission"));

let drawnPath = null;

function drawPath(m) {
  const path = m.preview.path_t_xyz_m, key = path ? JSON.stringify([path.length, path[path.length - 1]]) : "";
  const cv = $("#mission-path"), g = cv.getContext("2d");
  if (key === drawnPath && m.state !== "running") return;
  drawnPath = key;
  g.clearRect(0, 0, cv.width, cv.height);
  g.fillStyle = "#666"; g.font = "12px system-ui";
  if (!path) {
    g.fillText({ running: "computing the predicted path…", error: "preview failed: " + m.preview.error }[m.preview.state]
      || "Preview draws the predicted path (x right, y up)", 10, 20);
    return;
  }
  const xs = path.map(p => p[1]), ys = path.map(p => p[2]);
  const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  const span = Math.max(x1 - x0, y1 - y0, 0.01), pad = 24;
  const sc = Math.min(cv.width, cv.height) - 2 * pad;
  const X = x => pad + (x - x0) / span * sc, Y = y => cv.height - pad - (y - y0) / span * sc;
  g.strokeStyle = "#06c"; g.lineWidth = 2; g.beginPath();
  path.forEach((p, i) => (i ? g.lineTo(X(p[1]), Y(p[2])) : g.moveTo(X(p[1]), Y(p[2]))));
  g.stroke();
  for (const e of m.planned) {  // event markers at the predicted position of their time
    const p = path.reduce((a, b) => (Math.abs(b[0] - e.time_s) < Math.abs(a[0] - e.time_s) ? b : a));
    g.fillStyle = e.kind === "detach" ? "#c60" : "#393";
    g.beginPath(); g.arc(X(p[1]), Y(p[2]), 4, 0, 2 * Math.PI); g.fill();
  }
  g.fillStyle = "#333";
  g.fillText(`start (${path[0][1].toFixed(2)}, ${path[0][2].toFixed(2)}) m; scale ${span.toFixed(2)} m across`, 8, 14);
}

function renderMission(s) {
  const m = s.mission; if (!m) return;
  const badge = $("#mission-state");
  badge.textContent = m.state + (m.stopped && m.state === "done" ? ` (${m.stopped})` : "");
  badge.className = "badge " + ({ running: "ok", paused: "warn", error: "bad" }[m.state] || "");
  const control = s.role === "controller", active = m.state === "running" || m.state === "paused";
  $("#mission-load").disabled = !control || active;
  $("#mission-preview").disabled = !control || m.state === "none" || m.preview.state === "running";
  $("#mission-run").disabled = !control || m.state === "none" || active || s.estop;
  $("#mission-pause").disabled = !control || !active;
  $("#mission-pause").textContent = m.state === "paused" ? "Resume" : "Pause";
  $("#mission-abort").disabled = !control || !active;
  $("#mission-clock").textContent = m.elapsed_s === null ? (m.name ? `${m.name}, ${m.duration_s} s` : "")
    : `${m.elapsed_s.toFixed(1)} / ${m.duration_s} s`;
  const sum = m.preview.summary;
  $("#mission-summary").textContent = m.error ? `mission error: ${m.error}` : m.abort_reason ? `aborted: ${m.abort_reason}`
    : sum ? `predicted: mean speed ${sum.mean_speed_m_s.toFixed(3)} m/s, heading change ${sum.heading_change_deg.toFixed(1)} deg` : "";
  drawPath(m);
  const tb = $("#mission-events"), rows = m.planned.map((e, i) => {
    const x = m.executed[i];
    return [e.time_s.toFixed(2), `${e.kind} ${e.layer}${e.slot ? ":" + e.slot : ""}`, x ? x.executed_s.toFixed(3) : "",
      x ? x.reply : ""];
  });
  const text = JSON.stringify(rows);
  if (tb.dataset.rows === text) return;
  tb.dataset.rows = text; tb.innerHTML = "";
  for (const r of rows) {
    const tr = document.createElement("tr");
    for (const v of r) { const td = document.createElement("td"); td.textContent = v; tr.appendChild(td); }
    tb.appendChild(tr);
  }
}
window.renderMission = renderMission;

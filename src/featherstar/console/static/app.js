// The console page: a thin view of the host's session. It draws the state the host pushes over
// the websocket and sends commands; every check happens on the host, which answers with a reason.
"use strict";
const $ = sel => document.querySelector(sel);
const token = new URLSearchParams(location.search).get("token");
let ws = null, hello = null, state = null, nextId = 1, selected = null, arming = null;
const pending = new Map();
const plot = new ScrollPlot($("#thrust"), { span: 10, label: "thrust", unit: "N" });

function connect() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  ws = new WebSocket(`${proto}//${location.host}/ws` + (token ? `?token=${encodeURIComponent(token)}` : ""));
  ws.onmessage = ev => onMessage(JSON.parse(ev.data));
  ws.onclose = () => {
    $("#link-state").textContent = "page disconnected: reconnecting"; $("#link-state").className = "badge bad";
    setTimeout(connect, 1000);
  };
}

function send(type, fields = {}) {
  if (!ws || ws.readyState !== WebSocket.OPEN) { showMessage("not connected to the console", true); return null; }
  const id = nextId++;
  ws.send(JSON.stringify({ type, id, ...fields }));
  return new Promise(resolve => pending.set(id, resolve));
}

function showMessage(text, error) {
  const m = $("#message"); m.textContent = text; m.className = error ? "error" : "ok";
}

async function command(type, fields = {}, what = type) {
  const r = await send(type, fields);
  if (!r) return null;
  if (r.ok) showMessage(`${what}: OK`, false);
  else showMessage(`${what} refused${r.by === "board" ? " by the board" : ""}: ${r.error}`, true);
  return r;
}

function onMessage(msg) {
  if (msg.type === "hello") { hello = msg; buildTopView(msg.layout); buildLayers(); return; }
  if (msg.type === "reply") {
    const done = pending.get(msg.id); pending.delete(msg.id); if (done) done(msg); return;
  }
  if (msg.type === "state") { state = msg; render(msg); if (window.renderMission) renderMission(msg); }
}

// ---- top view -----------------------------------------------------------------------------
function buildTopView(layout) {
  const svg = $("#topview"); svg.innerHTML = "";
  const ns = "http://www.w3.org/2000/svg";
  const body = document.createElementNS(ns, "circle");
  body.setAttribute("r", 30); body.setAttribute("fill", "#e8eef5"); body.setAttribute("stroke", "#789");
  svg.appendChild(body);
  layout.forEach((angles, li) => {
    const radius = li === 0 ? 52 : 88;
    angles.forEach((deg, si) => {
      const a = deg * Math.PI / 180, x = radius * Math.cos(a), y = -radius * Math.sin(a);
      const g = document.createElementNS(ns, "g");
      const c = document.createElementNS(ns, "circle");
      c.setAttribute("cx", x); c.setAttribute("cy", y); c.setAttribute("r", 13);
      c.setAttribute("class", "slot attached"); c.id = `slot-${li + 1}-${si + 1}`;
      c.dataset.layer = li + 1; c.dataset.slot = si + 1; c.dataset.state = "attached";
      const t = document.createElementNS(ns, "text");
      t.setAttribute("x", x); t.setAttribute("y", y + 4); t.setAttribute("text-anchor", "middle");
      t.setAttribute("font-size", "10"); t.setAttribute("pointer-events", "none"); t.textContent = `${li + 1}:${si + 1}`;
      c.addEventListener("click", () => select(li + 1, si + 1));
      g.appendChild(c); g.appendChild(t); svg.appendChild(g);
    });
  });
}

function select(layer, slot) {
  selected = { layer, slot };
  $("#selected").textContent = `${layer}:${slot}`;
  document.querySelectorAll(".slot.selected").forEach(e => e.classList.remove("selected"));
  $(`#slot-${layer}-${slot}`).classList.add("selected");
  if (state) render(state);
}

$("#arm").addEventListener("click", async () => {
  if (!selected) return;
  const r = await command("arm", selected, `ARM ${selected.layer}:${selected.slot}`);
  if (r && r.ok) arming = { layer: r.layer, slot: r.slot, code: r.confirm_code };
});
$("#fire").addEventListener("click", () => {
  if (!arming) { showMessage("FIRE refused: not armed (ARM the slot first)", true); return; }
  $("#confirm-text").textContent = `Fire the solenoid of layer ${arming.layer} slot ${arming.slot}?`;
  $("#confirm").showModal();
});
$("#refit").addEventListener("click", async () => {
  if (!selected) return;
  await command("refit", selected, `REFIT ${selected.layer}:${selected.slot}`);
});
$("#confirm").addEventListener("close", async () => {
  if ($("#confirm").returnValue !== "fire" || !arming) return;
  const a = arming; arming = null;
  const pulse = $("#pulse-ms").value;
  const fields = { layer: a.layer, slot: a.slot, confirm_code: a.code };
  if (pulse !== "") fields.pulse_ms = Number(pulse);
  await command("fire", fields, `FIRE ${a.layer}:${a.slot}`);
});

// ---- strokes ------------------------------------------------------------------------------
function num(input) { return input.value === "" || isNaN(Number(input.value)) ? input.value : Number(input.value); }

function buildLayers() {
  const box = $("#layers"); box.innerHTML = "";
  for (const n of [1, 2]) {
    const f = $("#layer-template").content.firstElementChild.cloneNode(true);
    f.id = `layer${n}`; f.querySelector(".n").textContent = n;
    for (const cls of ["preset", "rise", "fall", "hold", "amplitude", "shape", "set", "start", "stop", "running"])
      f.querySelector("." + cls).id = `layer${n}-${cls}`;
    const preset = f.querySelector(".preset");
    preset.addEventListener("change", () => fillPreset(n));
    f.querySelector(".set").addEventListener("click", () => {
      const fields = { layer: n, amplitude_deg: num(f.querySelector(".amplitude")), shape: f.querySelector(".shape").value };
      if (preset.value === "custom") {
        fields.rise_s = num(f.querySelector(".rise")); fields.fall_s = num(f.querySelector(".fall"));
        fields.hold_s = num(f.querySelector(".hold"));
      } else fields.preset = Number(preset.value);
      command("set_stroke", fields, `set stroke of layer ${n}`);
    });
    f.querySelector(".start").addEventListener("click", () => command("start", { layers: [n] }, `start layer ${n}`));
    f.querySelector(".stop").addEventListener("click", () => command("stop", { layers: [n] }, `stop layer ${n}`));
    box.appendChild(f);
  }
}

function fillPreset(n) {
  const f = $(`#layer${n}`), p = f.querySelector(".preset").value;
  const custom = p === "custom";
  for (const cls of ["rise", "fall", "hold"]) f.querySelector("." + cls).disabled = !custom;
  if (!custom && state && state.presets[p]) {
    f.querySelector(".rise").value = state.presets[p].rise_s;
    f.querySelector(".fall").value = state.presets[p].fall_s;
    f.querySelector(".hold").value = state.presets[p].hold_s;
  }
}

$("#start-both").addEventListener("click", () => command("start", { layers: [1, 2] }, "start both layers"));
$("#stop-both").addEventListener("click", () => command("stop", {}, "stop both layers"));
$("#estop").addEventListener("click", () => { arming = null; command("estop", {}, "EMERGENCY STOP"); });
$("#clear-estop").addEventListener("click", () => command("clear_estop", {}, "clear emergency stop"));
$("#take-control").addEventListener("click", () => command("take_control", {}, "take control"));

// ---- rendering ----------------------------------------------------------------------------
function fmtTime(t) { const d = new Date(t * 1000); return d.toLocaleTimeString() + "." + String(d.getMilliseconds()).padStart(3, "0"); }

function render(s) {
  document.body.classList.toggle("viewer", s.role !== "controller");
  $("#role").textContent = s.role === "controller" ? "you control the robot" : "read-only (another page controls)";
  if (!s.controlled) $("#role").textContent = "read-only (no page controls)";
  $("#role").className = "badge " + (s.role === "controller" ? "ok" : "warn");
  $("#take-control").hidden = s.role === "controller";
  const L = s.link, ls = $("#link-state");
  ls.textContent = L.state; ls.className = "badge " + ({ connected: "ok", silent: "warn" }[L.state] || "bad");
  $("#link-port").textContent = L.port;
  $("#link-firmware").textContent = L.firmware ? `fw ${L.firmware} proto ${L.protocol}${L.rig ? " rig" : ""}` : "?";
  $("#link-age").textContent = L.heartbeat_age_s === null ? "-" : `${(L.heartbeat_age_s * 1000).toFixed(0)} ms`;
  $("#link-watchdog").textContent = (L.watchdog_tripped ? "TRIPPED" : "ok") + ` (${L.watchdog_ms} ms, trips ${L.watchdog_trips ?? "-"})`;
  $("#link-resets").textContent = L.resets;
  $("#estop-banner").hidden = !s.estop;
  s.slots.forEach((row, li) => row.forEach(sl => {
    const c = $(`#slot-${li + 1}-${sl.slot}`); if (!c) return;
    c.dataset.state = sl.state;
    c.setAttribute("class", `slot ${sl.state}` + (selected && selected.layer === li + 1 && selected.slot === sl.slot ? " selected" : ""));
  }));
  const a = s.armed;
  if (!a || (arming && (a.layer !== arming.layer || a.slot !== arming.slot))) arming = null;
  $("#arm-window").textContent = a ? `armed ${a.layer}:${a.slot}: ${a.window_left_s.toFixed(1)} s left` : "";
  const control = s.role === "controller";
  $("#arm").disabled = !control || !selected;
  $("#fire").disabled = !control || !arming;
  const cell = selected && $(`#slot-${selected.layer}-${selected.slot}`);
  $("#refit").disabled = !control || !cell || !cell.classList.contains("detached");
  for (const l of s.layers) {
    const f = $(`#layer${l.layer}`); if (!f) continue;
    const r = f.querySelector(".running"); r.textContent = l.running ? "running" : "stopped";
    r.className = "running badge " + (l.running ? "ok" : "");
    f.querySelector(".cycle").textContent = l.cycle ?? "-";
    f.querySelector(".angle").textContent = l.angle_deg === null ? "-" : l.angle_deg.toFixed(1);
    f.querySelector(".pulse").textContent = l.pulse_us ?? "-";
    const st = l.stroke;
    f.querySelector(".stroke-text").textContent = !st ? "none" :
      `${st.preset ? "controller " + st.preset + ": " : ""}${st.rise_s}/${st.fall_s}/${st.hold_s} s, ${st.amplitude_deg.toFixed(0)} deg ${st.shape}` +
      (st.on_board ? "" : " (lost at a board reset: set it again)");
    const p = f.querySelector(".preset");
    if (p.value !== "custom") fillPreset(l.layer);
  }
  if (s.rig) {
    $("#rig").hidden = false; plot.push(s.samples || []); plot.draw(s.rig.cycle_mean_N);
    $("#cycle-mean").textContent = s.rig.cycle_mean_N === null ? "-" : `${(s.rig.cycle_mean_N * 1000).toFixed(2)} mN (cycle ${s.rig.cycle})`;
  }
  const tb = $("#log");
  for (const e of s.log || []) {
    const tr = document.createElement("tr"); tr.className = e.kind;
    for (const v of [fmtTime(e.t), e.board_ms ?? "", e.kind, e.text]) {
      const td = document.createElement("td"); td.textContent = v; tr.appendChild(td);
    }
    tb.insertBefore(tr, tb.firstChild);
  }
  while (tb.children.length > 500) tb.removeChild(tb.lastChild);
}

setInterval(() => { if (ws && ws.readyState === WebSocket.OPEN) ws.send('{"type":"heartbeat"}'); }, 200);
connect();

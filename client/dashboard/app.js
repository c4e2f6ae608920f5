// capture dashboard: plain JS, no external assets. Data arrive as
// Server-Sent Events from capture-dashboard, which reads the DDS topics.
// Every string from the stream or the API is text, never markup: the DOM is
// built with createElement and textContent, never innerHTML (and the
// dashboard's Content-Security-Policy forbids inline script).
"use strict";
const runs = new Map();          // id -> {state, scenario, captured, ...}
const params = new URLSearchParams(location.search);
let selected = params.get("run");
// With tokens, the page was opened as /?token=...: the dashboard answered with an
// HttpOnly cookie that every later request (app.js, /api, /events) carries.
// The token leaves the address bar (history, screenshots).
if (params.has("token")) {
  params.delete("token");
  history.replaceState(null, "", "?" + params.toString());
}
let geometry = null;             // {mount:[x,y], lengths:[...]} of the selected run
const torque = [], error = [], eePath = [];
let lastSample = null;

function el(id) { return document.getElementById(id); }

function renderRuns() {
  const body = el("runs");
  body.replaceChildren();
  [...runs.values()].sort((a, b) => (b.seq || 0) - (a.seq || 0)).forEach(r => {
    const tr = document.createElement("tr");
    tr.className = "run" + (r.id === selected ? " selected" : "");
    tr.dataset.id = r.id;
    for (const [text, cls] of [[String(r.id).slice(0, 8)], [r.scenario || ""], [r.state, "state-" + r.state],
                               [r.captured ? (r.capture_lost_time > 0 ? "lost" : r.held ? "held" : "yes") : ""]]) {
      const td = document.createElement("td");
      td.textContent = text;
      if (cls) td.className = cls;
      tr.appendChild(td);
    }
    tr.onclick = () => select(r.id);
    body.appendChild(tr);
  });
}

async function select(id) {
  selected = id;
  torque.length = 0; error.length = 0; eePath.length = 0; lastSample = null; geometry = null;
  el("torque").dataset.points = "0"; el("error").dataset.points = "0"; el("arm").dataset.frames = "0";
  el("summary-text").textContent = "the run has not ended"; el("summary-text").dataset.final = "false";
  history.replaceState(null, "", "?run=" + encodeURIComponent(id));
  renderRuns();
  el("title").textContent = "runs/" + id;
  try {
    const r = await (await fetch("/api/runs/" + encodeURIComponent(id))).json();
    geometry = r.geometry || null;
    (r.history || []).forEach(p => { torque.push([p[0], p[1]]); error.push([p[0], p[2]]); eePath.push([p[3], p[4]]); });
    if (r.last) onSample(r.last);
    if (r.update) onUpdate(r.update);
  } catch (e) { /* the stream fills in */ }
  draw();
}

function onUpdate(u) {
  const r = runs.get(u.id) || {id: u.id};
  Object.assign(r, u);
  runs.set(u.id, r);
  renderRuns();
  if (u.id === selected && ["DONE", "FAILED", "CANCELLED"].includes(u.state)) {
    el("summary-text").textContent =
      `state: ${u.state}\ncaptured: ${u.captured}\ncapture time: ${u.capture_time} s\n` +
      (u.captured ? (u.capture_lost_time > 0 ? `held: false (capture lost at ${u.capture_lost_time} s)\n` : `held: ${u.held}\n`) : "") +
      `max |reaction torque|: ${u.max_abs_reaction_torque} N m\nbase attitude drift: ${u.base_attitude_drift} rad\n` +
      (u.failure ? `failure: ${u.failure}\n` : "");
    el("summary-text").dataset.final = "true";
    el("summary-text").dataset.state = u.state;
  }
}

let fetchingGeometry = false;
async function ensureGeometry(id) {
  if (geometry || fetchingGeometry) return;
  fetchingGeometry = true;
  try { const r = await (await fetch("/api/runs/" + encodeURIComponent(id))).json(); if (id === selected) geometry = r.geometry || null; }
  catch (e) { } finally { fetchingGeometry = false; }
}

function onSample(s) {
  if (s.id !== selected) return;
  if (!geometry) ensureGeometry(s.id);
  lastSample = s;
  torque.push([s.t, s.reaction_torque]);
  error.push([s.t, s.err_pos]);
  eePath.push([s.ee[0], s.ee[1]]);
  for (const a of [torque, error, eePath]) if (a.length > 3000) a.shift();
  el("phase").textContent = s.phase;
  el("time").textContent = s.t.toFixed(3);
  el("torque").dataset.points = String(torque.length);
  el("error").dataset.points = String(error.length);
  // Draw as data arrive (timers are throttled in background tabs), at most every 50 ms.
  const now = performance.now();
  if (now - lastDraw > 50) { lastDraw = now; draw(); }
}
let lastDraw = 0;

function chart(canvas, data, log) {
  const c = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  c.clearRect(0, 0, w, h);
  if (data.length < 2) return;
  const ys = data.map(p => log ? Math.log10(Math.max(p[1], 1e-12)) : p[1]);
  const t0 = data[0][0], t1 = data[data.length - 1][0] || t0 + 1;
  let lo = Math.min(...ys), hi = Math.max(...ys);
  if (hi - lo < 1e-30) { hi += 1; lo -= 1; }
  const X = t => 40 + (w - 50) * (t - t0) / Math.max(t1 - t0, 1e-9), Y = y => h - 20 - (h - 30) * (y - lo) / (hi - lo);
  c.strokeStyle = "#ccc"; c.beginPath(); c.moveTo(40, 10); c.lineTo(40, h - 20); c.lineTo(w - 10, h - 20); c.stroke();
  c.fillStyle = "#555"; c.font = "10px sans-serif";
  c.fillText((log ? "1e" + hi.toFixed(1) : hi.toExponential(2)), 2, 14);
  c.fillText((log ? "1e" + lo.toFixed(1) : lo.toExponential(2)), 2, h - 22);
  c.fillText(t0.toFixed(1) + " s", 40, h - 6); c.fillText(t1.toFixed(1) + " s", w - 50, h - 6);
  c.strokeStyle = "#7b2ff7"; c.lineWidth = 1.5; c.beginPath();
  data.forEach((p, i) => { const x = X(p[0]), y = Y(ys[i]); i ? c.lineTo(x, y) : c.moveTo(x, y); });
  c.stroke();
}

function drawArm() {
  const canvas = el("arm"), c = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  c.clearRect(0, 0, w, h);
  if (!lastSample || !geometry) return;
  const s = lastSample, reach = geometry.lengths.reduce((a, b) => a + b, 0) + Math.hypot(...geometry.mount);
  // Centred between the base and the target, the arm's reach filling the view.
  const mx = (s.base[0] + s.target[0]) / 2, my = (s.base[1] + s.target[1]) / 2;
  const scale = Math.min(w, h) / (1.3 * reach), cx = w / 2 - mx * scale, cy = h / 2 + my * scale;
  const P = (x, y) => [cx + x * scale, cy - y * scale];
  const th = s.base[2], m = geometry.mount, r = Math.max(0.1, Math.hypot(m[0], m[1]));
  c.strokeStyle = "#888"; c.beginPath();
  for (let k = 0; k <= 4; k++) {
    const a = th + Math.PI / 4 + k * Math.PI / 2, p = P(s.base[0] + r * Math.SQRT2 * Math.cos(a), s.base[1] + r * Math.SQRT2 * Math.sin(a));
    k ? c.lineTo(...p) : c.moveTo(...p);
  }
  c.stroke();
  let x = s.base[0] + Math.cos(th) * m[0] - Math.sin(th) * m[1], y = s.base[1] + Math.sin(th) * m[0] + Math.cos(th) * m[1], phi = th;
  c.strokeStyle = "#1f77b4"; c.lineWidth = 4; c.beginPath(); c.moveTo(...P(x, y));
  geometry.lengths.forEach((L, i) => { phi += s.q[i]; x += L * Math.cos(phi); y += L * Math.sin(phi); c.lineTo(...P(x, y)); });
  c.stroke(); c.lineWidth = 1;
  c.strokeStyle = "#2ca02c"; c.beginPath();
  eePath.forEach((p, i) => i ? c.lineTo(...P(p[0], p[1])) : c.moveTo(...P(p[0], p[1])));
  c.stroke();
  c.fillStyle = "#d62728"; c.beginPath(); c.arc(...P(s.target[0], s.target[1]), 6, 0, 2 * Math.PI); c.fill();
  canvas.dataset.frames = String(Number(canvas.dataset.frames) + 1);
}

function draw() {
  for (const f of [() => chart(el("torque"), torque, false), () => chart(el("error"), error, true), drawArm]) {
    try { f(); } catch (e) { el("conn").textContent = "(draw error: " + e.message + ")"; }
  }
}

// Catch up with what happened while the stream was not connected (page load,
// reconnects): the latest update of the selected run, from the dashboard's state.
async function refresh() {
  if (!selected || el("summary-text").dataset.final === "true") return;
  try { const r = await (await fetch("/api/runs/" + encodeURIComponent(selected))).json(); if (r.update) onUpdate(r.update); }
  catch (e) { }
}

function connect() {
  const es = new EventSource("/events");
  es.onopen = () => { el("conn").textContent = "(connected)"; refresh(); };
  es.onerror = () => { el("conn").textContent = "(reconnecting...)"; };
  es.addEventListener("run", e => onUpdate(JSON.parse(e.data)));
  es.addEventListener("state", e => onSample(JSON.parse(e.data)));
}

(async () => {
  try { (await (await fetch("/api/runs")).json()).forEach(r => runs.set(r.id, r)); } catch (e) { }
  renderRuns();
  if (selected) await select(selected);
  connect();
  setInterval(draw, 100);
  setInterval(refresh, 2000);
})();

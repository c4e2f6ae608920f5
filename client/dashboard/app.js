// capture dashboard: plain JS and three.js (Debian's libjs-three, served by
// capture-dashboard itself: nothing is fetched from the internet). Data arrive
// as Server-Sent Events from capture-dashboard, which reads the DDS topics; a
// finished run is loaded whole from /api/runs/<id>/trajectory (GetRunResult).
// Every string from the stream or the API is text, never markup: the DOM is
// built with createElement and textContent, never innerHTML (and the
// dashboard's Content-Security-Policy forbids inline script).
"use strict";
const runs = new Map();          // id -> {state, scenario, captured, ...}
const params = new URLSearchParams(location.search);
let selected = params.get("run");
let follow = !selected;          // no run asked for: show the newest, and follow new ones
// With tokens, the page was opened as /?token=...: the dashboard answered with an
// HttpOnly cookie that every later request (app.js, /api, /events) carries.
// The token leaves the address bar (history, screenshots).
if (params.has("token")) {
  params.delete("token");
  history.replaceState(null, "", "?" + params.toString());
}
let geometry = null;   // planar {mount:[x,y], lengths:[...]} or spatial {spatial:true, parent, base_box}
// Live series of the selected run: [t, value] pairs, and paths of [x, y(, z)].
const torque = [], error = [], moment = [[], [], [], []], eePath = [], targetPath = [];
let lastSample = null;
let traj = null;       // the finished run whole: {columns, rows, frames?, col: name -> index}
let cursor = -1;       // row of traj shown (the time slider)

function el(id) { return document.getElementById(id); }
const ENDED = ["DONE", "FAILED", "CANCELLED"];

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
      td.title = text;
      if (cls) td.className = cls;
      tr.appendChild(td);
    }
    tr.onclick = () => { follow = false; select(r.id); };
    body.appendChild(tr);
  });
}

function isSpatial() { return !!(geometry && geometry.spatial) || !!(traj && traj.kind === "spatial") ||
                              !!(lastSample && lastSample.spatial); }

function clearRun() {
  torque.length = 0; error.length = 0; eePath.length = 0; targetPath.length = 0;
  moment.forEach(m => m.length = 0);
  lastSample = null; geometry = null; traj = null; cursor = -1; fitted = false;
  el("torque").dataset.points = "0"; el("error").dataset.points = "0";
  el("arm").dataset.frames = "0"; el("arm3d").dataset.frames = "0";
  el("summary-text").textContent = "the run has not ended"; el("summary-text").dataset.final = "false";
  el("replay").classList.add("hidden"); el("mode").textContent = "";
}

async function select(id) {
  closeMap();
  selected = id;
  clearRun();
  history.replaceState(null, "", "?run=" + encodeURIComponent(id));
  renderRuns();
  el("title").textContent = "runs/" + id;
  try {
    const r = await (await fetch("/api/runs/" + encodeURIComponent(id))).json();
    if (id !== selected) return;
    geometry = r.geometry || geometry;  // a lookup sent meanwhile (ensureGeometry) may have brought it
    // History points: [t, T or |M|, |e|, ee x, y, z, M x, y, z, target x, y, z] (view_json.h HistoryPoint).
    const sp = !!(r.last && r.last.spatial);
    (r.history || []).forEach(p => {
      torque.push([p[0], p[1]]); error.push([p[0], p[2]]);
      if (sp) {
        for (let k = 0; k < 3; k++) moment[k].push([p[0], p[6 + k]]);
        moment[3].push([p[0], p[1]]);
        eePath.push([p[3], p[4], p[5]]); targetPath.push([p[9], p[10], p[11]]);
      } else { eePath.push([p[3], p[4]]); targetPath.push([p[9], p[10]]); }
    });
    if (r.last) onSample(r.last);
    if (r.update) onUpdate(r.update);
  } catch (e) { /* the stream fills in */ }
  const r = runs.get(id);
  if (r && ENDED.includes(r.state)) await loadTrajectory(id);
  setView();
  draw();
}

// A finished run whole: every chart from t = 0, the paths, the slider replays the arm.
let loading = null;
async function loadTrajectory(id) {
  if (traj || loading === id) return;
  loading = id;
  try {
    for (let attempt = 0; attempt < 5 && id === selected && !traj; attempt++) {
      const res = await fetch("/api/runs/" + encodeURIComponent(id) + "/trajectory");
      if (res.status === 429 || res.status === 502) { await new Promise(f => setTimeout(f, 500)); continue; }
      if (!res.ok) break;
      const t = await res.json();
      if (id !== selected || !t.rows) break;
      t.col = {};
      t.columns.forEach((c, i) => { t.col[c] = i; });
      traj = t;
    }
  } catch (e) { el("conn").textContent = "(trajectory: " + e.message + ")"; }
  finally { loading = null; }
  if (!traj) return;
  cursor = traj.rows.length - 1;
  const s = el("slider");
  s.max = String(traj.rows.length - 1); s.value = String(cursor);
  el("replay").classList.remove("hidden");
  el("mode").textContent = `(whole run: ${traj.rows_total} rows, ${traj.rows.length} drawn)`;
  el("torque").dataset.points = String(traj.rows.length);
  el("error").dataset.points = String(traj.rows.length);
  setView();
  draw();
}

function onUpdate(u) {
  const r = runs.get(u.id) || {id: u.id};
  const fresh = !runs.has(u.id);
  // An ended run never goes back: an update of its running days that arrives
  // late (queued behind samples, or answered by a lookup sent earlier) must
  // not undo the end the table and the summary already show.
  if (ENDED.includes(r.state) && !ENDED.includes(u.state)) return;
  Object.assign(r, u);
  runs.set(u.id, r);
  renderRuns();
  if (follow && fresh && !ENDED.includes(u.state) && u.id !== selected) { select(u.id); return; }
  if (u.id === selected && ENDED.includes(u.state)) {
    el("summary-text").textContent =
      `state: ${u.state}\ncaptured: ${u.captured}\ncapture time: ${u.capture_time} s\n` +
      (u.captured ? (u.capture_lost_time > 0 ? `held: false (capture lost at ${u.capture_lost_time} s)\n` : `held: ${u.held}\n`) : "") +
      `max |reaction torque|: ${u.max_abs_reaction_torque} N m\nbase attitude drift: ${u.base_attitude_drift} rad\n` +
      (u.failure ? `failure: ${u.failure}\n` : "");
    el("summary-text").dataset.final = "true";
    el("summary-text").dataset.state = u.state;
    if (!traj) setTimeout(() => loadTrajectory(u.id), 200);  // the server stores the result as the run ends
  }
}

let fetchingGeometry = false;
async function ensureGeometry(id) {
  if (geometry || fetchingGeometry) return;
  fetchingGeometry = true;
  try { const r = await (await fetch("/api/runs/" + encodeURIComponent(id))).json(); if (id === selected) geometry = r.geometry || geometry; setView(); }
  catch (e) { } finally { fetchingGeometry = false; }
}

function onSample(s) {
  if (s.id !== selected || traj) return;
  if (!geometry) ensureGeometry(s.id);
  lastSample = s;
  if (s.spatial) {  // reaction moment [N m]: three components and the norm
    const m = s.reaction_moment || [0, 0, 0];
    m.forEach((v, k) => moment[k].push([s.t, v]));
    moment[3].push([s.t, Math.hypot(...m)]);
    torque.push([s.t, Math.hypot(...m)]);
  } else {
    torque.push([s.t, s.reaction_torque]);
  }
  error.push([s.t, s.err_pos]);
  eePath.push(s.ee.slice());
  if (s.target) targetPath.push(s.target.slice());
  for (const a of [torque, error, eePath, targetPath, ...moment]) if (a.length > 3000) a.shift();
  el("phase").textContent = s.phase;
  el("time").textContent = s.t.toFixed(3);
  el("torque").dataset.points = String(torque.length);
  el("error").dataset.points = String(error.length);
  // Draw as data arrive (timers are throttled in background tabs), at most every 50 ms.
  const now = performance.now();
  if (now - lastDraw > 50) { lastDraw = now; draw(); }
}
let lastDraw = 0;

// ---- charts ---------------------------------------------------------------

// Round steps (1, 2, 5 x 10^k) giving about n ticks over [lo, hi].
function niceTicks(lo, hi, n) {
  const raw = (hi - lo) / Math.max(n, 1), p = Math.pow(10, Math.floor(Math.log10(raw))), f = raw / p;
  const step = (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p, out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}
function fmt(v) {
  const a = Math.abs(v);
  return a === 0 ? "0" : a >= 1e4 || a < 1e-3 ? v.toExponential(0) : String(Number(v.toPrecision(3)));
}

// series: [{data: [[t, y]...], color, name}]; opts: {log, unit, cursorT}.
function chart(canvas, series, opts) {
  const c = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  c.clearRect(0, 0, w, h);
  const all = series.filter(s => s.data.length >= 2);
  if (!all.length) return;
  const L = 52, R = 8, T = 8, B = 30;
  const val = y => opts.log ? Math.log10(Math.max(y, 1e-15)) : y;
  let t0 = Infinity, t1 = -Infinity, lo = Infinity, hi = -Infinity;
  for (const s of all) for (const p of s.data) {
    t0 = Math.min(t0, p[0]); t1 = Math.max(t1, p[0]);
    const v = val(p[1]); if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  }
  if (!(t1 > t0)) t1 = t0 + 1;
  let yt;
  if (opts.log) {  // whole decades, ticks labelled 1e-3, 1e-2, ...
    lo = Math.floor(lo); hi = Math.ceil(hi); if (hi <= lo) hi = lo + 1;
    const step = Math.max(1, Math.ceil((hi - lo) / 6));
    yt = []; for (let d = lo; d <= hi; d += step) yt.push(d);
  } else {
    if (hi - lo < 1e-12 * Math.max(1, Math.abs(hi))) { const m = Math.max(Math.abs(hi), 1e-12); hi += m; lo -= m; }
    const pad = 0.05 * (hi - lo); lo -= pad; hi += pad;
    yt = niceTicks(lo, hi, 5);
  }
  const X = t => L + (w - L - R) * (t - t0) / (t1 - t0), Y = y => h - B - (h - B - T) * (y - lo) / (hi - lo);
  c.font = "10px sans-serif"; c.lineWidth = 1;
  c.strokeStyle = "#eee"; c.fillStyle = "#555"; c.textAlign = "right"; c.textBaseline = "middle";
  for (const y of yt) {
    const py = Y(y); c.beginPath(); c.moveTo(L, py); c.lineTo(w - R, py); c.stroke();
    c.fillText(opts.log ? "1e" + y : fmt(y), L - 4, py);
  }
  c.textAlign = "center"; c.textBaseline = "top";
  for (const t of niceTicks(t0, t1, 6)) {
    const px = X(t); c.beginPath(); c.moveTo(px, T); c.lineTo(px, h - B); c.stroke(); c.fillText(fmt(t), px, h - B + 3);
  }
  c.strokeStyle = "#999"; c.beginPath(); c.moveTo(L, T); c.lineTo(L, h - B); c.lineTo(w - R, h - B); c.stroke();
  c.fillText("t [s]", (L + w) / 2, h - 12);
  c.save(); c.translate(10, (T + h - B) / 2); c.rotate(-Math.PI / 2); c.textBaseline = "middle"; c.fillText(opts.unit, 0, 0); c.restore();
  c.save(); c.beginPath(); c.rect(L, T, w - L - R, h - B - T); c.clip();
  for (const s of all) {
    c.strokeStyle = s.color; c.lineWidth = 1.5; c.beginPath();
    let pen = false;
    for (const p of s.data) {
      const v = val(p[1]); if (!Number.isFinite(v)) { pen = false; continue; }
      pen ? c.lineTo(X(p[0]), Y(v)) : c.moveTo(X(p[0]), Y(v)); pen = true;
    }
    c.stroke();
  }
  if (opts.cursorT !== undefined) {
    c.strokeStyle = "#d62728"; c.setLineDash([4, 3]); c.beginPath(); c.moveTo(X(opts.cursorT), T); c.lineTo(X(opts.cursorT), h - B); c.stroke();
    c.setLineDash([]);
  }
  c.restore();
  if (series.length > 1) {  // legend
    c.textAlign = "left"; c.textBaseline = "top"; let x = L + 6;
    for (const s of series) { c.fillStyle = s.color; c.fillRect(x, T + 3, 10, 3); c.fillStyle = "#333"; c.fillText(s.name, x + 13, T); x += 16 + c.measureText(s.name).width + 8; }
  }
}

// A column of the trajectory as [t, value] pairs (fn: value from the row).
function column(fn) { return traj.rows.map(r => [r[0], fn(r)]); }
function tcol(name) { const i = traj.col[name]; return i === undefined ? null : r => r[i]; }

function drawCharts() {
  const spatial = isSpatial(), cursorT = traj && cursor >= 0 ? traj.rows[cursor][0] : undefined;
  const colors = ["#1f77b4", "#2ca02c", "#ff7f0e", "#222"];
  let tq, er;
  if (traj) {
    er = [{data: column(tcol("err_pos") || (() => NaN)), color: "#7b2ff7", name: "|e|"}];
    if (spatial) {
      const f = ["reaction_tx", "reaction_ty", "reaction_tz"].map(tcol);
      tq = ["Tx", "Ty", "Tz"].map((n, k) => ({data: column(f[k] || (() => NaN)), color: colors[k], name: n}));
      tq.push({data: column(r => Math.hypot(...f.map(g => g ? g(r) : 0))), color: colors[3], name: "|T|"});
    } else {
      tq = [{data: column(tcol("reaction_torque") || (() => NaN)), color: "#7b2ff7", name: "T"}];
    }
  } else {
    er = [{data: error, color: "#7b2ff7", name: "|e|"}];
    tq = spatial ? ["Tx", "Ty", "Tz", "|T|"].map((n, k) => ({data: moment[k], color: colors[k], name: n}))
                 : [{data: torque, color: "#7b2ff7", name: "T"}];
  }
  el("torque-label").textContent = spatial ? "Reaction moment on the base, world axes, and its norm [N m] against time t [s]"
                                           : "Reaction torque on the base T [N m] against time t [s]";
  chart(el("torque"), tq, {log: false, unit: "[N m]", cursorT});
  chart(el("error"), er, {log: true, unit: "|e| [m]", cursorT});
}

// The state at the slider (a finished run) or the last sample (live).
function shownState() {
  if (traj && cursor >= 0) {
    const r = traj.rows[cursor], g = n => { const i = traj.col[n]; return i === undefined ? 0 : r[i]; };
    const n = Object.keys(traj.col).filter(c => /^q\d+$/.test(c)).length, q = [];
    for (let i = 1; i <= n; i++) q.push(g("q" + i));
    if (traj.kind === "spatial")
      return {t: r[0], q, ee: [g("ee_x"), g("ee_y"), g("ee_z")], target: [g("target_x"), g("target_y"), g("target_z")],
              target_quat: traj.col.target_qw !== undefined ? [g("target_qw"), g("target_qx"), g("target_qy"), g("target_qz")] : null,
              frames: traj.frames ? traj.frames[cursor] : null};
    return {t: r[0], base: [g("base_x"), g("base_y"), g("base_theta")], q, ee: [g("ee_x"), g("ee_y")], target: [g("target_x"), g("target_y")]};
  }
  return lastSample;
}
function paths() {
  if (!traj) return {ee: eePath, target: targetPath};
  const pick = names => { const ix = names.map(n => traj.col[n]); return ix.every(i => i !== undefined) ? traj.rows.map(r => ix.map(i => r[i])) : []; };
  return traj.kind === "spatial" ? {ee: pick(["ee_x", "ee_y", "ee_z"]), target: pick(["target_x", "target_y", "target_z"])}
                                 : {ee: pick(["ee_x", "ee_y"]), target: pick(["target_x", "target_y"])};
}

// ---- the planar arm (2D canvas) -------------------------------------------

function drawArm() {
  const canvas = el("arm"), c = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  c.clearRect(0, 0, w, h);
  const s = shownState();
  if (!s || !geometry || !geometry.lengths) return;
  const reach = geometry.lengths.reduce((a, b) => a + b, 0) + Math.hypot(...geometry.mount);
  // Centred between the base and the target, the arm's reach filling the view.
  const mx = (s.base[0] + s.target[0]) / 2, my = (s.base[1] + s.target[1]) / 2;
  const scale = Math.min(w, h) / (1.3 * reach), cx = w / 2 - mx * scale, cy = h / 2 + my * scale;
  const P = (x, y) => [cx + x * scale, cy - y * scale];
  // Scale bar and axes [m].
  c.strokeStyle = "#999"; c.fillStyle = "#555"; c.font = "11px sans-serif"; c.lineWidth = 1;
  const bar = Math.pow(10, Math.floor(Math.log10(reach / 2)));
  c.beginPath(); c.moveTo(12, h - 14); c.lineTo(12 + bar * scale, h - 14); c.stroke(); c.fillText(fmt(bar) + " m", 14, h - 20);
  c.beginPath(); c.moveTo(w - 60, h - 14); c.lineTo(w - 30, h - 14); c.moveTo(w - 60, h - 14); c.lineTo(w - 60, h - 44); c.stroke();
  c.fillText("x", w - 26, h - 10); c.fillText("y", w - 64, h - 48);
  const th = s.base[2], m = geometry.mount, r = Math.max(0.1, Math.hypot(m[0], m[1]));
  c.strokeStyle = "#888"; c.beginPath();
  for (let k = 0; k <= 4; k++) {
    const a = th + Math.PI / 4 + k * Math.PI / 2, p = P(s.base[0] + r * Math.SQRT2 * Math.cos(a), s.base[1] + r * Math.SQRT2 * Math.sin(a));
    k ? c.lineTo(...p) : c.moveTo(...p);
  }
  c.stroke();
  const pa = paths();
  c.strokeStyle = "#e3a0a0"; c.beginPath();
  pa.target.forEach((p, i) => i ? c.lineTo(...P(p[0], p[1])) : c.moveTo(...P(p[0], p[1])));
  c.stroke();
  let x = s.base[0] + Math.cos(th) * m[0] - Math.sin(th) * m[1], y = s.base[1] + Math.sin(th) * m[0] + Math.cos(th) * m[1], phi = th;
  c.strokeStyle = "#1f77b4"; c.lineWidth = 4; c.beginPath(); c.moveTo(...P(x, y));
  geometry.lengths.forEach((L, i) => { phi += s.q[i]; x += L * Math.cos(phi); y += L * Math.sin(phi); c.lineTo(...P(x, y)); });
  c.stroke(); c.lineWidth = 1;
  c.strokeStyle = "#2ca02c"; c.beginPath();
  pa.ee.forEach((p, i) => i ? c.lineTo(...P(p[0], p[1])) : c.moveTo(...P(p[0], p[1])));
  c.stroke();
  c.fillStyle = "#d62728"; c.beginPath(); c.arc(...P(s.target[0], s.target[1]), 6, 0, 2 * Math.PI); c.fill();
  canvas.dataset.frames = String(Number(canvas.dataset.frames) + 1);
}

// ---- the spatial arm (three.js, WebGL) ------------------------------------

let three = null, fitted = false;
function initThree() {
  if (three || typeof THREE === "undefined") return three;
  const canvas = el("arm3d");
  const renderer = new THREE.WebGLRenderer({canvas, antialias: true, preserveDrawingBuffer: true});
  renderer.setSize(canvas.width, canvas.height, false);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f6fa);
  const camera = new THREE.PerspectiveCamera(40, canvas.width / canvas.height, 0.01, 1000);
  camera.up.set(0, 0, 1);  // z up, as the scenarios' world frame
  camera.position.set(3, -4, 2.5);
  const controls = new THREE.OrbitControls(camera, canvas);  // orbit (left), zoom (wheel), pan (right)
  controls.addEventListener("change", () => renderer.render(scene, camera));
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const sun = new THREE.DirectionalLight(0xffffff, 0.7); sun.position.set(3, -2, 5); scene.add(sun);
  const mat = c => new THREE.MeshLambertMaterial({color: c});
  const group = new THREE.Group(); scene.add(group);
  const axes = new THREE.AxesHelper(0.5); scene.add(axes);  // world x red, y green, z blue
  const line = c => { const g = new THREE.BufferGeometry(); const l = new THREE.Line(g, new THREE.LineBasicMaterial({color: c})); scene.add(l); return l; };
  three = {renderer, scene, camera, controls, group, axes, mat, eeLine: line(0x2ca02c), targetLine: line(0xd62728),
           base: null, links: [], joints: [], ee: null, target: null, grasp: null, built: null};
  return three;
}

function setLine(l, pts) {
  const a = new Float32Array(pts.length * 3);
  pts.forEach((p, i) => { a[3 * i] = p[0]; a[3 * i + 1] = p[1]; a[3 * i + 2] = p[2] || 0; });
  l.geometry.setAttribute("position", new THREE.BufferAttribute(a, 3));
  l.geometry.computeBoundingSphere();
}

// The meshes of a robot: its base box (from the inertia) and one capsule per link.
function buildRobot(T, g, scale) {
  T.group.clear ? T.group.clear() : T.group.children.slice().forEach(c => T.group.remove(c));
  const bb = g.base_box || {size: [0.5, 0.5, 0.5], center: [0, 0, 0], quat: [1, 0, 0, 0]};
  const box = new THREE.Mesh(new THREE.BoxGeometry(...bb.size), T.mat(0x9aa4b1));
  box.position.set(...bb.center); box.quaternion.set(bb.quat[1], bb.quat[2], bb.quat[3], bb.quat[0]);
  T.base = new THREE.Group(); T.base.add(box); T.group.add(T.base);
  const r = 0.02 * scale;
  T.links = []; T.joints = [];
  const n = (g.parent || []).length;
  for (let i = 1; i < n + 1; i++) {  // link i: from its parent's joint frame to its own (i < n), the last to the ee
    const m = new THREE.Mesh(new THREE.CylinderGeometry(r, r, 1, 12), T.mat(0x1f77b4)); T.group.add(m); T.links.push(m);
    if (i === n) continue;  // the last capsule ends at the end-effector, not a joint
    const j = new THREE.Mesh(new THREE.SphereGeometry(r * 1.5, 12, 8), T.mat(0x164f7a)); T.group.add(j); T.joints.push(j);
  }
  T.ee = new THREE.Mesh(new THREE.SphereGeometry(r * 1.4, 12, 8), T.mat(0x2ca02c)); T.group.add(T.ee);
  T.target = new THREE.Mesh(new THREE.BoxGeometry(6 * r, 6 * r, 6 * r), new THREE.MeshLambertMaterial({color: 0xd62728, transparent: true, opacity: 0.45}));
  T.group.add(T.target);
  T.grasp = new THREE.Mesh(new THREE.SphereGeometry(r * 1.6, 12, 8), T.mat(0xffb000)); T.group.add(T.grasp);
  T.built = g;
}

function placeCapsule(m, a, b) {
  const A = new THREE.Vector3(...a), B = new THREE.Vector3(...b), d = B.clone().sub(A), len = d.length();
  m.visible = len > 1e-9;
  if (!m.visible) return;
  m.position.copy(A).add(B).multiplyScalar(0.5);
  m.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.normalize());
  m.scale.set(1, len, 1);
}

function drawArm3d() {
  const s = shownState(), T = initThree();
  if (!T || !s || !s.frames) return;
  // The robot from GetRun's URDF (base box from its inertia); live frames alone give the tree, not the box.
  if (!(geometry && geometry.parent) && s.parent) geometry = {spatial: true, parent: s.parent};
  if (!geometry || !geometry.parent || s.frames.length < 7 * geometry.parent.length) return;
  const f = s.frames, nb = geometry.parent.length, P = i => [f[7 * i], f[7 * i + 1], f[7 * i + 2]];
  const pa = paths();
  if (T.built !== geometry || !fitted) {
    // Scale and camera from the whole scene: the frames, the paths and the base box.
    const pts = [];
    for (let i = 0; i < nb; i++) pts.push(P(i));
    pts.push(...pa.ee, ...pa.target);
    const lo = [0, 1, 2].map(k => Math.min(...pts.map(p => p[k]))), hi = [0, 1, 2].map(k => Math.max(...pts.map(p => p[k])));
    const bb = (geometry.base_box || {size: [0, 0, 0]}).size;
    const size = Math.max(...[0, 1, 2].map(k => hi[k] - lo[k]), ...bb, 0.1);
    buildRobot(T, geometry, size);
    const c = lo.map((v, k) => (v + hi[k]) / 2);
    T.controls.target.set(...c);
    T.camera.position.set(c[0] + 1.3 * size, c[1] - 1.9 * size, c[2] + 1.1 * size);
    T.camera.near = size / 100; T.camera.far = size * 100; T.camera.updateProjectionMatrix();
    T.axes.scale.setScalar(size / 3);
    T.controls.update();
    fitted = true;
  }
  T.base.position.set(...P(0)); T.base.quaternion.set(f[4], f[5], f[6], f[3]);
  // Bodies 1..n: a capsule from the parent's frame origin to the body's; the last body also to the ee.
  for (let i = 1; i < nb; i++) {
    placeCapsule(T.links[i - 1], P(geometry.parent[i]), P(i));
    T.joints[i - 1].position.set(...P(i));
  }
  if (nb > 1) placeCapsule(T.links[nb - 1], P(nb - 1), s.ee);
  T.ee.position.set(...s.ee);
  T.grasp.position.set(...s.target); T.target.position.set(...s.target);
  if (s.target_quat) T.target.quaternion.set(s.target_quat[1], s.target_quat[2], s.target_quat[3], s.target_quat[0]);
  setLine(T.eeLine, pa.ee); setLine(T.targetLine, pa.target);
  T.renderer.render(T.scene, T.camera);
  el("arm3d").dataset.frames = String(Number(el("arm3d").dataset.frames) + 1);
}

function setView() {
  const spatial = isSpatial();
  el("arm").classList.toggle("hidden", spatial);
  el("arm3d").classList.toggle("hidden", !spatial);
  el("legend").textContent = spatial
    ? "3D: base box from its inertia (grey), links between joint frames (blue), end-effector (green) and its path, " +
      "target (red box) with its grasp point (orange) and path (red); world axes x red, y green, z blue [m]. " +
      "Drag to orbit, wheel to zoom, right-drag to pan."
    : "Arm (blue), base outline (grey), target (red) and its path (red, thin), end-effector path (green); x right, y up [m], equal scale.";
}

function draw() {
  if (traj && cursor >= 0) {
    const r = traj.rows[cursor];
    el("time").textContent = r[0].toFixed(3); el("slider-t").textContent = r[0].toFixed(2) + " s";
    const s = traj.col.s !== undefined ? r[traj.col.s] : null;
    el("phase").textContent = s === null ? "-" : (cursor === traj.rows.length - 1 ? "end" : "replay") + ` (s = ${s.toFixed(3)})`;
  }
  for (const f of [drawCharts, () => isSpatial() ? drawArm3d() : drawArm()]) {
    try { f(); } catch (e) { el("conn").textContent = "(draw error: " + e.message + ")"; }
  }
}

// The time slider, and play: the arm replayed at the run's own pace.
let playing = null;
el("slider").addEventListener("input", () => { cursor = Number(el("slider").value); draw(); });
el("play").addEventListener("click", () => {
  if (playing) { clearInterval(playing); playing = null; el("play").textContent = "play"; return; }
  if (!traj) return;
  if (cursor >= traj.rows.length - 1) cursor = 0;
  let wall = performance.now(), t = traj.rows[cursor][0];
  el("play").textContent = "pause";
  playing = setInterval(() => {
    const now = performance.now(); t += (now - wall) / 1000; wall = now;
    while (cursor < traj.rows.length - 1 && traj.rows[cursor + 1][0] <= t) cursor++;
    el("slider").value = String(cursor); draw();
    if (cursor >= traj.rows.length - 1) { clearInterval(playing); playing = null; el("play").textContent = "play"; }
  }, 40);
});

// Catch up with what happened while the stream was not connected (page load,
// reconnects): the latest update of the selected run, from the dashboard's state.
async function refresh() {
  if (!selected) return;
  const known = runs.get(selected);
  if (el("summary-text").dataset.final === "true" && known && ENDED.includes(known.state)) return;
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


// ------------------------------------------------------------------ map campaigns
// A finished map campaign (a sweep with `map`, docs/maps.md) as heat maps: one panel per solver,
// the figure chosen in #map-figure, the arm, the reach, the base, the scenario's target and the
// reactionless region's edges drawn over it, as capture-sim map draws its PNGs.
let mapData = null, mapSelected = params.get("map");
const sweeps = new Map();
const MAP_CATEGORY = ["#bdbdbd", "#fdae61", "#1a9641", "#d7191c"];
const MAP_CATEGORY_NAMES = ["not captured", "captured, not held", "captured and held", "failed / invalid / not run"];
const VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
const DIVERGING = [[26, 150, 65], [255, 255, 191], [215, 25, 28]];

function ramp(stops, u) {
  u = Math.min(1, Math.max(0, u)) * (stops.length - 1);
  const i = Math.min(stops.length - 2, Math.floor(u)), f = u - i;
  const c = stops[i].map((a, k) => Math.round(a + f * (stops[i + 1][k] - a)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

function renderSweeps() {
  const body = el("sweeps");
  body.replaceChildren();
  for (const w of sweeps.values()) {
    const tr = document.createElement("tr");
    tr.className = "run" + (w.id === mapSelected ? " selected" : "");
    tr.dataset.id = w.id;
    for (const [text, cls] of [[String(w.id).slice(0, 8)], [w.scenario || ""], [w.state, "state-" + w.state], [String(w.points)]]) {
      const td = document.createElement("td");
      td.textContent = text; td.title = text;
      if (cls) td.className = cls;
      tr.appendChild(td);
    }
    tr.onclick = () => { follow = false; selectMap(w.id); };
    body.appendChild(tr);
  }
}

async function loadSweeps() {
  try {
    const res = await fetch("/api/sweeps");
    const j = await res.json();
    if (!res.ok) { el("sweeps-note").textContent = j.error || ("HTTP " + res.status); return; }
    sweeps.clear();
    j.forEach(w => sweeps.set(w.id, w));
    el("sweeps-note").textContent = sweeps.size ? "" : "no sweeps on the server";
    renderSweeps();
  } catch (e) { }
}

function closeMap() {
  mapSelected = null; mapData = null;
  el("mapview").classList.add("hidden"); el("runview").classList.remove("hidden");
  el("map").dataset.cells = "0";
  renderSweeps();
}

async function selectMap(id) {
  mapSelected = id; mapData = null; selected = null;
  history.replaceState(null, "", "?map=" + encodeURIComponent(id));
  renderRuns(); renderSweeps();
  el("runview").classList.add("hidden"); el("mapview").classList.remove("hidden");
  el("title").textContent = "sweeps/" + id;
  el("map-note").textContent = "loading...";
  el("map").dataset.cells = "0";
  el("map").getContext("2d").clearRect(0, 0, el("map").width, el("map").height);
  try {
    const res = await fetch("/api/sweeps/" + encodeURIComponent(id) + "/map");
    const j = await res.json();
    if (id !== mapSelected) return;
    if (!res.ok) { el("map-note").textContent = j.error || ("HTTP " + res.status); return; }
    mapData = j;
    el("title").textContent = "sweeps/" + id + ": map of " + j.scenario;
    el("map-note").textContent = `${j.xs.length} x ${j.ys.length} cells, plane ${j.plane}` +
      (j.missing ? `, ${j.missing} runs missing` : "") + (j.state !== "DONE" ? ` (${j.state})` : "");
    drawMap();
  } catch (e) { el("map-note").textContent = "cannot load the map: " + e.message; }
}

function drawMap() {
  const m = mapData, cv = el("map"), g = cv.getContext("2d");
  g.clearRect(0, 0, cv.width, cv.height);
  if (!m) return;
  const fig = el("map-figure").value, nx = m.xs.length, ny = m.ys.length, ns = m.solvers.length;
  const hx = (m.xs[nx - 1] - m.xs[0]) / (nx - 1) / 2, hy = (m.ys[ny - 1] - m.ys[0]) / (ny - 1) / 2;
  let xlo = m.xs[0] - hx, xhi = m.xs[nx - 1] + hx, ylo = m.ys[0] - hy, yhi = m.ys[ny - 1] + hy;
  for (const p of [m.base, m.target, ...m.arm]) {
    xlo = Math.min(xlo, p[0]); xhi = Math.max(xhi, p[0]); ylo = Math.min(ylo, p[1]); yhi = Math.max(yhi, p[1]);
  }
  const pad = 0.04 * Math.max(xhi - xlo, yhi - ylo);
  xlo -= pad; xhi += pad; ylo -= pad; yhi += pad;
  // One colour scale across the panels (as the PNGs).
  let lo = Infinity, hi = -Infinity;
  for (const c of m.cells) for (const v of c[fig]) if (v !== null && (fig !== "reaction_torque" || v > 0)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  const log = fig === "reaction_torque";
  if (log && isFinite(lo)) { lo = Math.log10(lo); hi = Math.log10(hi); }
  if (fig === "joint_rate") { lo = 0; hi = 2; }
  if (fig === "reaction_sigma" && isFinite(lo)) lo = Math.min(lo, 0);
  if (!(hi > lo)) hi = lo + 1;
  const colour = v => {
    if (v === null) return null;
    if (fig === "captured") return MAP_CATEGORY[v] || "#000";
    if (log) v = v > 0 ? Math.log10(v) : lo;
    return ramp(fig === "joint_rate" ? DIVERGING : VIRIDIS, (v - lo) / (hi - lo));
  };
  const W = cv.width / ns, top = 26, bottom = 30, side = 34;
  const scale = Math.min((W - 2 * side) / (xhi - xlo), (cv.height - top - bottom) / (yhi - ylo));
  let drawn = 0;
  m.solvers.forEach((name, j) => {
    const ox = j * W + side + ((W - 2 * side) - scale * (xhi - xlo)) / 2, oy = top + scale * (yhi - ylo);
    const X = x => ox + (x - xlo) * scale, Y = y => oy - (y - ylo) * scale;
    g.save();
    g.strokeStyle = "#999"; g.lineWidth = 1; g.strokeRect(X(xlo), Y(yhi), scale * (xhi - xlo), scale * (yhi - ylo));
    g.beginPath(); g.rect(X(xlo), Y(yhi), scale * (xhi - xlo), scale * (yhi - ylo)); g.clip();
    const vals = m.cells[j][fig];
    for (let ix = 0; ix < nx; ix++) for (let iy = 0; iy < ny; iy++) {
      const c = colour(vals[ix * ny + iy]);
      if (!c) continue;
      g.fillStyle = c;
      g.fillRect(X(m.xs[ix] - hx), Y(m.ys[iy] + hy), 2 * hx * scale + 0.5, 2 * hy * scale + 0.5);
      drawn++;
    }
    // The reactionless region's edges (magenta), of the region solver.
    const rs = m.region_solver === null ? -1 : m.solvers.indexOf(m.region_solver);
    if (rs >= 0) {
      const inside = (ix, iy) => ix >= 0 && ix < nx && iy >= 0 && iy < ny && m.cells[rs].reactionless[ix * ny + iy];
      g.strokeStyle = "#ff00ff"; g.lineWidth = 2; g.beginPath();
      for (let ix = -1; ix < nx; ix++) for (let iy = 0; iy < ny; iy++) if (inside(ix, iy) !== inside(ix + 1, iy)) {
        const x = ix < 0 ? m.xs[0] - hx : m.xs[ix] + hx;
        g.moveTo(X(x), Y(m.ys[iy] - hy)); g.lineTo(X(x), Y(m.ys[iy] + hy));
      }
      for (let iy = -1; iy < ny; iy++) for (let ix = 0; ix < nx; ix++) if (inside(ix, iy) !== inside(ix, iy + 1)) {
        const y = iy < 0 ? m.ys[0] - hy : m.ys[iy] + hy;
        g.moveTo(X(m.xs[ix] - hx), Y(y)); g.lineTo(X(m.xs[ix] + hx), Y(y));
      }
      g.stroke();
    }
    // The reach at t = 0 (blue dashes), the arm at t = 0 (dark chain), the base and the target.
    g.setLineDash([6, 4]); g.strokeStyle = "#0072b2"; g.lineWidth = 1.5;
    for (const line of m.reach) { g.beginPath(); line.forEach((p, k) => k ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))); g.stroke(); }
    g.setLineDash([]);
    for (const [w, c] of [[4, "#fff"], [2, "#303030"]]) {
      g.strokeStyle = c; g.lineWidth = w; g.beginPath();
      m.arm.forEach((p, k) => k ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))); g.stroke();
    }
    g.fillStyle = "#000"; g.strokeStyle = "#000"; g.lineWidth = 2;
    g.beginPath(); g.arc(X(m.target[0]), Y(m.target[1]), 5, 0, 2 * Math.PI); g.stroke();
    g.font = "16px sans-serif"; g.textAlign = "center"; g.textBaseline = "middle"; g.fillText("*", X(m.base[0]), Y(m.base[1]) + 3);
    g.restore();
    g.fillStyle = "#222"; g.font = "13px sans-serif"; g.textAlign = "center"; g.textBaseline = "alphabetic";
    g.fillText(name, j * W + W / 2, 16);
    g.font = "11px sans-serif";
    g.fillText(`target ${m.axes[0]} at t = 0 [m]: ${fmt(xlo)} .. ${fmt(xhi)}`, j * W + W / 2, cv.height - 10);
  });
  cv.dataset.cells = String(drawn); cv.dataset.figure = fig;
  el("map-legend").textContent = (fig === "captured"
    ? MAP_CATEGORY_NAMES.map((n, k) => `${["grey", "orange", "green", "red"][k]}: ${n}`).join(", ")
    : `${el("map-figure").selectedOptions[0].textContent}: ${log ? "10^" + fmt(lo) : fmt(lo)} (` +
      (fig === "joint_rate" ? "green" : "dark violet") + `) to ${log ? "10^" + fmt(hi) : fmt(hi)} (` +
      (fig === "joint_rate" ? "red, >= 2" : "yellow") + "); blank: not drawn (no value, or the run did not complete)") +
    `. Magenta: edges of the ${m.region_solver || "-"} reactionless region (peak |T| <= ${m.threshold} N m); ` +
    `dark chain: the arm at t = 0; blue dashes: the free-floating reach at t = 0; *: base; o: the scenario's target. ` +
    `x: target ${m.axes[0]}, y: target ${m.axes[1]} at t = 0 [m], equal scale.`;
}
el("map-figure").addEventListener("change", drawMap);

(async () => {
  try { (await (await fetch("/api/runs")).json()).forEach(r => runs.set(r.id, r)); } catch (e) { }
  await loadSweeps();
  setInterval(loadSweeps, 5000);
  if (mapSelected) { selectMap(mapSelected); selected = null; follow = false; }
  renderRuns();
  if (!selected && !mapSelected && runs.size)  // the newest run by default
    selected = [...runs.values()].sort((a, b) => (b.seq || 0) - (a.seq || 0))[0].id;
  if (selected && !mapSelected) await select(selected);
  connect();
  setInterval(() => { if (!traj) draw(); }, 100);
  setInterval(refresh, 2000);
})();

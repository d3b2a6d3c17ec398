// marg-recv live view: the selected node's body turning with its quaternion (three.js), its
// Euler angles as rolling plots, the link statistics, and with marg-recv --body the skeleton
// view (segments, joint angles as readouts and 10 s plots, the guided pose step); fed by
// /events (Server-Sent Events).
// Test hooks: ?frames=N / ?stats=N close the event stream after N sample / stats events (a
// page with an open stream never lets headless Chromium's virtual time run); ?node=ID
// preselects a node; ?cal=auto&calstops=T1,T2,... runs the calibration panel by itself:
// start on the first sample, stop once the node's time reaches T1 s, start again, stop at
// T2, ..., and close the event stream after the last result (the buttons' own code paths);
// ?bodycal=auto&bodyin=S presses the skeleton view's "calibrate now" (a window S s on) once a
// pose is accepted, and closes the event stream once that window is decided.
import * as THREE from '/three/build/three.module.js';

const params = new URLSearchParams(location.search);
const stopAfter = Number(params.get('frames') || 0);
const stopAfterStats = Number(params.get('stats') || 0);
let statsSeen = 0;
const STOPPED_AFTER_MS = 1000;
const PLOT_S = 10;

const $ = (id) => document.getElementById(id);
const nodes = new Map();  // id → {last, history: [{t, r, p, y}], stats, seenAt}
let selected = params.get('node') !== null ? Number(params.get('node')) : null;
let samplesSeen = 0;
let linkDown = false;

// Our quaternion rotates the sensor frame into earth NWU (x north, y west, z up). three.js
// has y up: map earth x→−z, y→−x, z→y (a proper rotation), so q's vector part maps the same.
function toThree(q) { return new THREE.Quaternion(-q[2], q[3], -q[1], q[0]); }
const nwu = (x, y, z) => new THREE.Vector3(-y, z, -x);

function euler(q) {
  const [w, x, y, z] = q;
  const sinp = Math.max(-1, Math.min(1, 2 * (w * y - x * z)));
  const d = 180 / Math.PI;
  return [Math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)) * d, Math.asin(sinp) * d,
          Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) * d];
}

// ---- 3D view ----
let renderer = null, scene, camera, body;
function setup3d() {
  const el = $('view');
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    el.textContent = '3D view needs WebGL: ' + e.message;
    return;
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(el.clientWidth, el.clientHeight);
  el.appendChild(renderer.domElement);
  scene = new THREE.Scene();
  camera = new THREE.PerspectiveCamera(45, el.clientWidth / el.clientHeight, 0.1, 100);
  camera.position.copy(nwu(-5.5, -4, 3.5));  // south-east of the body, above it
  camera.lookAt(0, 0, 0);
  scene.add(new THREE.AmbientLight(0xffffff, 0.45));
  const sun = new THREE.DirectionalLight(0xffffff, 0.8);
  sun.position.set(3, 6, 4);
  scene.add(sun);
  const grid = new THREE.GridHelper(8, 8, 0x445066, 0x2a3140);
  grid.position.y = -1.2;
  scene.add(grid);
  const north = new THREE.ArrowHelper(nwu(1, 0, 0), nwu(0, 0, -1.2), 4.2, 0xdddddd, 0.3, 0.18);
  scene.add(north);
  for (const [txt, pos] of [['N', nwu(4.6, 0, -1.2)], ['W', nwu(0, 4.6, -1.2)]]) scene.add(label(txt, pos));
  // The node: a board 3 × 2 × 0.5 along sensor x, y, z, and its axes.
  body = new THREE.Group();
  const board = new THREE.Mesh(new THREE.BoxGeometry(2, 0.5, 3),  // three's x, y, z = sensor y, z, x
    new THREE.MeshLambertMaterial({ color: 0x3d8f7a }));
  body.add(board);
  const mark = new THREE.Mesh(new THREE.BoxGeometry(0.8, 0.08, 0.8), new THREE.MeshLambertMaterial({ color: 0xe0c050 }));
  mark.position.copy(nwu(0.9, 0, 0.29));  // a "chip" towards +x on the top face
  body.add(mark);
  for (const [dir, color] of [[nwu(1, 0, 0), 0xff5a5a], [nwu(0, 1, 0), 0x5ad15a], [nwu(0, 0, 1), 0x5a9bff]])
    body.add(new THREE.ArrowHelper(dir, new THREE.Vector3(0, 0, 0), 2.4, color, 0.35, 0.2));
  scene.add(body);
  window.addEventListener('resize', () => {
    renderer.setSize(el.clientWidth, el.clientHeight);
    camera.aspect = el.clientWidth / el.clientHeight;
    camera.updateProjectionMatrix();
  });
}

function label(text, pos) {
  const c = document.createElement('canvas');
  c.width = c.height = 64;
  const g = c.getContext('2d');
  g.fillStyle = '#dddddd';
  g.font = 'bold 44px sans-serif';
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  g.fillText(text, 32, 34);
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(c) }));
  s.position.copy(pos);
  s.scale.set(0.6, 0.6, 0.6);
  return s;
}

function render3d() {
  if (!renderer) return;
  const n = nodes.get(selected);
  if (n && n.last) body.quaternion.copy(toThree(n.last.q));
  renderer.render(scene, camera);
}

// ---- plot ----
function drawPlot() {
  const c = $('plot');
  const w = c.clientWidth || c.width, h = c.clientHeight || c.height;
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  const g = c.getContext('2d');
  g.clearRect(0, 0, w, h);
  g.strokeStyle = '#2c3340';
  g.lineWidth = 1;
  g.fillStyle = '#6b7585';
  g.font = '11px sans-serif';
  for (const deg of [-180, -90, 0, 90, 180]) {
    const y = h / 2 - (deg / 180) * (h / 2 - 4);
    g.beginPath(); g.moveTo(0, y); g.lineTo(w, y); g.stroke();
    g.fillText(deg + '°', 4, Math.min(h - 3, Math.max(11, y - 3)));
  }
  const n = nodes.get(selected);
  if (!n || n.history.length < 2) return;
  const tEnd = n.history[n.history.length - 1].t;
  const colors = ['#ff5a5a', '#5ad15a', '#5a9bff'];
  for (let k = 0; k < 3; ++k) {
    g.strokeStyle = colors[k];
    g.lineWidth = 1.5;
    g.beginPath();
    let prev = null;
    for (const p of n.history) {
      const x = w - ((tEnd - p.t) / PLOT_S) * w;
      const y = h / 2 - (p.e[k] / 180) * (h / 2 - 4);
      // Angles wrap at ±180°: break the line there instead of drawing across the plot.
      if (prev === null || Math.abs(p.e[k] - prev) > 180) g.moveTo(x, y); else g.lineTo(x, y);
      prev = p.e[k];
    }
    g.stroke();
  }
}

// ---- readouts ----
const FLAG_NAMES = [[1 << 0, 'acc rejected'], [1 << 1, 'mag rejected'], [1 << 6, 'mag stale'],
  [1 << 11, 'at rest'], [1 << 16, 'not initialised'], [1 << 19, 'mag absent'], [1 << 20, 'self-test failed'],
  [1 << 21, 'uncalibrated'], [1 << 22, 'recovered'], [1 << 24, 'stuck']];

function showSample(s) {
  const r = $('readout');
  const q = s.q.map((v) => v.toFixed(4));
  r.dataset.node = s.node;
  r.dataset.seq = s.seq;
  r.dataset.frames = s.frames;
  [r.dataset.qw, r.dataset.qx, r.dataset.qy, r.dataset.qz] = s.q.map(String);
  $('r-node').textContent = s.node;
  $('r-seq').textContent = s.seq;
  $('r-t').textContent = s.t.toFixed(3);
  $('r-q').textContent = q.join(' ');
  $('r-euler').textContent = euler(s.q).map((v) => v.toFixed(1)).join(' / ');
  const names = FLAG_NAMES.filter(([b]) => (s.flags >>> 0) & b).map(([, n]) => n);
  $('r-flags').textContent = '0x' + (s.flags >>> 0).toString(16).padStart(8, '0') + (names.length ? ' ' + names.join(', ') : '');
  $('r-frames').textContent = s.frames;
}

function node(id) {
  if (!nodes.has(id)) {
    nodes.set(id, { last: null, history: [], stats: null, seenAt: 0 });
    const opt = document.createElement('option');
    opt.value = id;
    opt.textContent = 'node ' + id;
    const sel = $('node-select');
    if (sel.options.length === 1 && sel.options[0].value === '') sel.remove(0);
    sel.appendChild(opt);
    if (selected === null) selected = id;
    sel.value = String(selected);
  }
  return nodes.get(id);
}

function onSample(s) {
  const n = node(s.node);
  n.last = s;
  n.seenAt = performance.now();
  n.history.push({ t: s.t, e: euler(s.q) });
  while (n.history.length > 2 && n.history[0].t < s.t - PLOT_S) n.history.shift();
  if (s.node === selected) showSample(s);
  if (calAuto && !calStarted && s.node === selected && calStops.length) {
    calStarted = true;
    calPost('start');
  }
  const c = cal.get(selected);
  if (calAuto && c && c.state === 'running' && !calStopSent && s.node === selected && calStep < calStops.length &&
      s.t >= calStops[calStep]) {
    calStopSent = true;
    calPost('stop');
  }
}

function cell(tr, v) { const td = document.createElement('td'); td.textContent = v; tr.appendChild(td); }

function onStats(st) {
  const nb = $('nodes').tBodies[0];
  nb.replaceChildren();
  for (const ns of st.nodes) {
    const n = node(ns.id);
    n.stats = ns;
    if (!n.last && ns.last) n.last = ns.last;  // a page opened after the stream: last known state
    if (!n.seenAt && ns.age < STOPPED_AFTER_MS / 1000) n.seenAt = performance.now() - ns.age * 1000;
    const tr = document.createElement('tr');
    tr.dataset.node = ns.id;
    if (ns.id === selected) tr.className = 'selected';
    for (const v of [ns.id, ns.link, ns.frames, ns.rate.toFixed(1), ns.gaps, ns.lost, ns.out_of_order, ns.age.toFixed(1)]) cell(tr, v);
    tr.addEventListener('click', () => select(ns.id));
    nb.appendChild(tr);
  }
  const lb = $('links').tBodies[0];
  lb.replaceChildren();
  for (const l of st.links) {
    const tr = document.createElement('tr');
    for (const v of [l.name, l.open ? 'yes' : 'no', l.bytes, l.frames, l.crc_errors, l.malformed, l.bad_version, l.resyncs]) cell(tr, v);
    lb.appendChild(tr);
  }
  showBodyNodes();
  const n = nodes.get(selected);
  if (n && n.stats) {
    $('r-rate').textContent = n.stats.rate.toFixed(1);
    $('r-gaps').textContent = n.stats.gaps + ' / ' + n.stats.lost;
    if (!n.seenAt && n.last) showSample(n.last);
  }
}

function select(id) {
  selected = id;
  $('node-select').value = String(id);
  const n = nodes.get(id);
  if (n && n.last) showSample(n.last);
  if (cal.has(id)) onCal(cal.get(id));
}
$('node-select').addEventListener('change', (e) => select(Number(e.target.value)));

function updateStatus() {
  const s = $('status');
  const n = nodes.get(selected);
  let state = 'waiting', text = 'waiting for frames';
  if (n && n.seenAt) {
    const age = performance.now() - n.seenAt;
    state = age > STOPPED_AFTER_MS ? 'stopped' : 'live';
    text = state === 'live' ? 'live' : 'stream stopped (' + (age / 1000).toFixed(1) + ' s without a frame)';
  } else if (n && n.last) {
    state = 'stopped';
    text = 'stream stopped';
  }
  if (linkDown && state !== 'stopped') { state = 'stopped'; text = 'receiver not reachable'; }
  s.dataset.state = state;
  s.textContent = text;
  $('stopped-banner').hidden = state !== 'stopped';
}

// ---- calibration panel (marg-recv's MagCalView: the firmware's calib code on the host) ----
let calBins = [];  // the 80 bin centres, from marg-recv (calib::SphereBins::centre)
const cal = new Map();  // node → last cal event
const calAuto = params.get('cal') === 'auto';
const calStops = (params.get('calstops') || '').split(',').filter((x) => x !== '').map(Number);
let calStep = 0, calStopSent = false, calStarted = false;
const calSeen = { coverage: [], missing: [], reports: [], ok: [], last: [], nodeStatus: [], hostFit: [] };

async function calPost(action) {
  if (selected === null) return;
  try {
    const r = await fetch('/api/cal/mag/' + action + '?node=' + selected, { method: 'POST' });
    const j = await r.json();
    if (j.error) $('cal-state').textContent = j.error;
  } catch (e) {
    $('cal-state').textContent = 'marg-recv not reachable';
  }
}
$('cal-start').addEventListener('click', () => { calStopSent = false; calPost('start'); });
$('cal-stop').addEventListener('click', () => { calStopSent = true; calPost('stop'); });

function onCal(c) {
  cal.set(c.node, c);
  if (c.node !== selected) return;
  const panel = $('cal-panel');
  panel.dataset.state = c.state;
  $('cal-state').textContent = c.state + (c.error ? ': ' + c.error : '');
  $('cal-start').disabled = c.state === 'starting' || c.state === 'stopping';
  $('cal-stop').disabled = !(c.state === 'running' || c.state === 'starting');
  const cov = c.coverage_pct.toFixed(1);
  $('cal-coverage').textContent = cov + ' %';
  $('cal-missing').textContent = c.missing.length ? c.missing.join(', ') : 'none';
  $('cal-points').textContent = c.points + ' / ' + c.samples;
  $('cal-node-status').textContent = c.node_status || '–';
  const rep = $('cal-report');
  rep.textContent = c.report || '–';
  rep.className = c.report ? (c.report_ok ? 'ok' : 'refused') : '';
  $('cal-host-fit').textContent = c.host_fit || '–';
  panel.dataset.coverage = cov;
  panel.dataset.missing = c.missing.join(',');
  panel.dataset.nodeStatus = c.node_status;
  if (c.state === 'running' || c.state === 'starting') {
    if (calSeen.coverage[calSeen.coverage.length - 1] !== cov) calSeen.coverage.push(cov);
    const m = c.missing.join(',');
    if (m && calSeen.missing[calSeen.missing.length - 1] !== m) calSeen.missing.push(m);
  }
  if (c.state === 'done' && calStopSent) {
    calStopSent = false;
    calSeen.reports.push(c.report);
    calSeen.ok.push(c.report_ok ? 'ok' : 'refused');
    calSeen.last.push(cov);
    calSeen.nodeStatus.push(c.node_status);
    calSeen.hostFit.push(c.host_fit);
  }
  panel.dataset.coverageSeen = calSeen.coverage.join(',');
  panel.dataset.missingSeen = calSeen.missing.join(' | ');
  panel.dataset.reports = calSeen.reports.join(' | ');
  panel.dataset.reportOk = calSeen.ok.join(',');
  // Per finished session: the host's last coverage, the node's last status, the host's fit.
  panel.dataset.sessionCoverage = calSeen.last.join(',');
  panel.dataset.sessionNodeStatus = calSeen.nodeStatus.join(' | ');
  panel.dataset.sessionHostFit = calSeen.hostFit.join(' | ');
  if (calAuto) calAutoStep(c);
}

function calAutoStep(c) {
  if (c.state === 'done' && !calStopSent && calSeen.reports.length === calStep + 1) {
    if (++calStep < calStops.length) {
      calPost('start');
    } else {
      es.close();
      document.body.dataset.closed = 'true';
    }
  }
}

function drawCal() {
  const c = cal.get(selected);
  const pc = $('cal-proj'), g = pc.getContext('2d');
  g.clearRect(0, 0, pc.width, pc.height);
  const mc = $('cal-map'), m = mc.getContext('2d');
  m.clearRect(0, 0, mc.width, mc.height);
  const visited = new Set(c ? c.bins : []);
  // Coverage map: longitude across, height (z) up: equal area, as the bins are.
  const mw = mc.width, mh = mc.height, pad = 14;
  m.fillStyle = '#6b7585';
  m.font = '11px sans-serif';
  for (const [t, lon, z] of [['+x', 0, 0], ['-x', Math.PI, 0], ['+y', Math.PI / 2, 0], ['-y', -Math.PI / 2, 0], ['+z', 0, 1], ['-z', 0, -1]]) {
    const x = pad + (lon + Math.PI) / (2 * Math.PI) * (mw - 2 * pad), y = mh / 2 - z * (mh / 2 - pad);
    m.fillText(t, Math.min(mw - 16, x + 3), Math.max(10, Math.min(mh - 2, y - 3)));
  }
  calBins.forEach(([x, y, z], b) => {
    const px = pad + (Math.atan2(y, x) + Math.PI) / (2 * Math.PI) * (mw - 2 * pad), py = mh / 2 - z * (mh / 2 - pad);
    m.fillStyle = visited.has(b) ? '#5ad15a' : '#3a4250';
    m.beginPath(); m.arc(px, py, 6, 0, 2 * Math.PI); m.fill();
  });
  if (!c) return;
  // Three projections of the raw field about the running centre.
  const all = c.trail.concat(c.pts);
  let r = 10;
  for (const p of all) for (let k = 0; k < 3; ++k) r = Math.max(r, Math.abs(p[k] - c.centre[k]) * 1.15);
  const pw = pc.width / 3, ph = pc.height;
  const panes = [[0, 1, 'x', 'y'], [0, 2, 'x', 'z'], [1, 2, 'y', 'z']];
  panes.forEach(([a, b, na, nb], i) => {
    const ox = i * pw + pw / 2, oy = ph / 2, s = (Math.min(pw, ph) / 2 - 8) / r;
    g.strokeStyle = '#2c3340';
    g.beginPath(); g.moveTo(i * pw + 6, oy); g.lineTo((i + 1) * pw - 6, oy); g.moveTo(ox, 6); g.lineTo(ox, ph - 6); g.stroke();
    g.fillStyle = '#6b7585';
    g.fillText(na + '–' + nb + ' (±' + r.toFixed(0) + ' µT)', i * pw + 6, 12);
    g.fillStyle = 'rgba(160,170,185,0.45)';
    for (const p of c.trail) g.fillRect(ox + (p[a] - c.centre[a]) * s - 1, oy - (p[b] - c.centre[b]) * s - 1, 2, 2);
    g.fillStyle = '#5ad15a';
    for (const p of c.pts) g.fillRect(ox + (p[a] - c.centre[a]) * s - 2, oy - (p[b] - c.centre[b]) * s - 2, 4, 4);
  });
}

// ---- skeleton view (marg-recv --body: the body event) ----
let bodyState = null;
const SEG_LEN = 1.0, SEG_W = 0.22;

function rotate(q, v) {  // q ⊗ [0, v] ⊗ q*, q = [w, x, y, z]
  const [w, x, y, z] = q;
  const tx = 2 * (y * v[2] - z * v[1]), ty = 2 * (z * v[0] - x * v[2]), tz = 2 * (x * v[1] - y * v[0]);
  return [v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz), v[2] + w * tz + (x * ty - y * tx)];
}

// Joint-angle plots: the rows of the last PLOT_S seconds, from the bodyhistory event (one per
// 0.1 s) and then each body event's row (the readouts' row), one canvas per column.
let jointRows = [];  // [{t, v: [angle or null per column]}], t increasing
function onBodyHistory(h) {
  if (jointRows.length === 0) jointRows = h.rows.map(([t, ...v]) => ({ t, v }));
}

function addJointRow(b) {
  if (!b.row) return;
  const last = jointRows[jointRows.length - 1];
  if (last && b.row.t <= last.t) return;
  jointRows.push({ t: b.row.t, v: b.row.angles });
  while (jointRows.length > 1 && jointRows[0].t < b.row.t - PLOT_S) jointRows.shift();
}

function jointPlots(columns) {
  const box = $('joint-plots');
  if (box.dataset.cols === columns.join(',')) return;
  box.dataset.cols = columns.join(',');
  box.replaceChildren(...columns.map((c) => {
    const cv = document.createElement('canvas');
    cv.width = 420;
    cv.height = 70;
    cv.dataset.col = c;
    cv.dataset.points = '0';
    return cv;
  }));
}

function drawJointPlots() {
  const box = $('joint-plots');
  const tEnd = jointRows.length ? jointRows[jointRows.length - 1].t : 0;
  for (const [i, cv] of [...box.children].entries()) {
    const g = cv.getContext('2d'), w = cv.width, h = cv.height;
    g.clearRect(0, 0, w, h);
    const pts = jointRows.filter((r) => r.t >= tEnd - PLOT_S && r.v[i] !== null);
    // The scale: what the window shows, at least 10° tall, with a margin.
    let lo = Math.min(...pts.map((r) => r.v[i])), hi = Math.max(...pts.map((r) => r.v[i]));
    if (!pts.length) { lo = -5; hi = 5; }
    if (hi - lo < 10) { const m = (hi + lo) / 2; lo = m - 5; hi = m + 5; }
    const pad = (hi - lo) * 0.08;
    lo -= pad; hi += pad;
    const x = (t) => w - ((tEnd - t) / PLOT_S) * w, y = (v) => h - 3 - ((v - lo) / (hi - lo)) * (h - 6);
    g.fillStyle = '#6b7585';
    g.font = '11px sans-serif';
    g.fillText(cv.dataset.col + '  ' + hi.toFixed(0) + '° … ' + lo.toFixed(0) + '°', 4, 12);
    if (lo < 0 && hi > 0) {
      g.strokeStyle = '#2c3340';
      g.beginPath(); g.moveTo(0, y(0)); g.lineTo(w, y(0)); g.stroke();
    }
    g.strokeStyle = '#f0c040';
    g.lineWidth = 1.5;
    g.beginPath();
    let prev = null;
    for (const r of jointRows) {
      if (r.t < tEnd - PLOT_S) continue;
      // A row without a value (a gap) breaks the line.
      if (r.v[i] === null) { prev = null; continue; }
      if (prev === null) g.moveTo(x(r.t), y(r.v[i])); else g.lineTo(x(r.t), y(r.v[i]));
      prev = r;
    }
    g.stroke();
    cv.dataset.points = String(pts.length);
    cv.dataset.tFirst = pts.length ? pts[0].t.toFixed(6) : '';
    cv.dataset.tLast = pts.length ? pts[pts.length - 1].t.toFixed(6) : '';
    cv.dataset.last = pts.length ? String(pts[pts.length - 1].v[i]) : '';
    cv.dataset.first = pts.length ? String(pts[0].v[i]) : '';
  }
}

// "calibrate now": POST /api/body/calibrate?in=S; the states the step goes through after it.
const bodyCalAuto = params.get('bodycal') === 'auto';
const bodyIn = Number(params.get('bodyin') || 3);
let bodyAsked = null;  // poses decided when "calibrate now" was pressed
const bodySteps = [];
const decided = (b) => b.poses_accepted + b.poses_refused;

async function bodyCalibrate() {
  bodyAsked = bodyState ? decided(bodyState) : 0;
  try {
    const r = await fetch('/api/body/calibrate?in=' + bodyIn, { method: 'POST' });
    const j = await r.json();
    $('body-request').textContent = j.error ? 'not started: ' + j.error : '';
    if (!j.error) {
      bodySteps.length = 0;  // from marg-recv's answer on (it holds the new window)
      onBody(j);
    }
  } catch (e) {
    $('body-request').textContent = 'marg-recv not reachable';
  }
}
$('body-calibrate').addEventListener('click', bodyCalibrate);

function onBody(b) {
  bodyState = b;
  jointPlots(b.columns);
  addJointRow(b);
  if (bodyAsked !== null && bodySteps[bodySteps.length - 1] !== b.state) bodySteps.push(b.state);
  $('body-calibrate').disabled = b.state === 'hold' || b.state === 'checking';
  const panel = $('body-panel');
  panel.hidden = false;
  panel.dataset.state = b.state;
  panel.dataset.rows = b.rows;
  panel.dataset.poses = b.poses_accepted + ',' + b.poses_refused;
  panel.dataset.steps = bodySteps.join(',');
  const step = $('body-step');
  step.dataset.state = b.state;
  step.textContent = b.instruction;
  const jb = $('joints').tBodies[0];
  jb.replaceChildren();
  b.columns.forEach((c, i) => {
    const v = b.row ? b.row.angles[i] : null;
    const tr = document.createElement('tr');
    tr.dataset.col = c;
    tr.dataset.value = v === null ? 'nan' : String(v);
    cell(tr, c);
    cell(tr, v === null ? '–' : v.toFixed(1));
    jb.appendChild(tr);
  });
  panel.dataset.t = b.row ? b.row.t.toFixed(6) : '';
  $('body-t').textContent = b.row ? b.row.t.toFixed(2) : '–';
  showBodyNodes();
  showFunctional(b);
  if (bodyCalAuto && bodyAsked === null && b.state === 'accepted') {
    bodyCalibrate();
  } else if (bodyCalAuto && bodyAsked !== null && decided(b) > bodyAsked && (b.state === 'accepted' || b.state === 'refused')) {
    es.close();
    document.body.dataset.closed = 'true';
  }
}

// The functional step per joint with a flexion window: its window, the flexions counted and the
// largest turn seen in it (marg-recv's live progress), then the step's outcome.
function showFunctional(b) {
  const t = $('body-functional'), fs = b.functional || [];
  t.hidden = fs.length === 0;
  const tb = t.tBodies[0];
  tb.replaceChildren();
  for (const f of fs) {
    const tr = document.createElement('tr');
    tr.dataset.joint = f.joint;
    tr.dataset.flexions = f.flexions;
    tr.dataset.seen = f.seen_deg === null ? '' : String(f.seen_deg);
    tr.dataset.applied = f.applied === null ? '' : String(f.applied);
    const outcome = f.applied === null ? (b.state === 'refused' ? 'refused (above)' : '–')
      : f.applied ? 'axis found: range ' + f.range_deg.toFixed(1) + '°, residual ' + f.residual_dps.toFixed(2) + ' °/s'
      : 'not applied';
    for (const v of [f.joint, f.start_s.toFixed(1) + ' … ' + f.end_s.toFixed(1), f.flexions,
      f.seen_deg === null ? '–' : f.seen_deg.toFixed(0), outcome]) cell(tr, v);
    tb.appendChild(tr);
  }
}

// Per segment: its node's link and alignment, from the receiver's stats (the nodes table's).
function showBodyNodes() {
  if (!bodyState) return;
  const tb = $('body-nodes').tBodies[0];
  tb.replaceChildren();
  for (const s of bodyState.segments) {
    const n = nodes.get(s.node), st = n && n.stats;
    const tr = document.createElement('tr');
    tr.dataset.node = s.node;
    let link = 'no frames', clock = '–';
    tr.dataset.link = st ? st.link : '';
    tr.dataset.live = st ? (st.age < STOPPED_AFTER_MS / 1000 ? 'live' : 'stopped') : 'none';
    tr.dataset.clock = st ? (st.clock.fitted ? 'fitted' : 'offset') : 'none';
    if (st) {
      link = st.link + (tr.dataset.live === 'live' ? ': live' : ': stopped ' + st.age.toFixed(1) + ' s ago');
      clock = st.clock.fitted ? 'clock ' + (st.clock.drift_ppm >= 0 ? '+' : '') + st.clock.drift_ppm.toFixed(1) +
        ' ppm, resid ' + st.clock.resid_ms.toFixed(3) + ' ms' : 'clock offset only';
      if (st.clock.resets) clock += ', ' + st.clock.resets + ' restarts';
    }
    for (const v of [s.name, s.node, link, clock, s.samples + (s.restarts ? ' (' + s.restarts + ' filter restarts)' : ''),
      s.mount_deg === null ? '–' : s.mount_deg.toFixed(1)]) cell(tr, v);
    tb.appendChild(tr);
  }
}

function drawSkeleton() {
  const c = $('skeleton');
  const g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  const b = bodyState;
  if (!b || !b.row) {
    $('body-panel').dataset.drawn = '0';
    return;
  }
  const qs = b.row.q, nseg = b.segments.length;
  // Where each segment hangs from: the root(s) at the origin, a child at its parent's distal end.
  const top = new Array(nseg).fill(null);
  const isChild = new Array(nseg).fill(false);
  for (const j of b.joints) isChild[j.child] = true;
  for (let s = 0; s < nseg; ++s) if (!isChild[s] && qs[s]) top[s] = [0, 0, 0];
  for (let pass = 0; pass < nseg; ++pass)
    for (const j of b.joints)
      if (top[j.child] === null && top[j.parent] !== null && qs[j.parent] && qs[j.child]) {
        const d = rotate(qs[j.parent], [0, -SEG_LEN, 0]);
        top[j.child] = top[j.parent].map((v, k) => v + d[k]);
      }
  // Earth NWU → the subject's frame (forward, left, up) by the pose's heading, then a view from
  // the front right, 35° off the subject's forward axis.
  const h = (b.heading_deg || 0) * Math.PI / 180, a = 35 * Math.PI / 180;
  const view = (p) => {
    const fwd = p[0] * Math.cos(h) + p[1] * Math.sin(h), left = -p[0] * Math.sin(h) + p[1] * Math.cos(h);
    return [left * Math.cos(a) + fwd * Math.sin(a), p[2], fwd * Math.cos(a) - left * Math.sin(a)];
  };
  const scale = c.height / (2.2 + 1.1 * nseg), ox = c.width / 2, oy = c.height * 0.12;
  const px = (v) => [ox + v[0] * scale, oy - v[1] * scale];
  const faces = [];
  let drawn = 0;
  for (let s = 0; s < nseg; ++s) {
    if (top[s] === null) continue;
    ++drawn;
    const corner = (x, y, z) => view(rotate(qs[s], [x, y, z]).map((v, k) => v + top[s][k]));
    const P = [];
    for (const y of [0, -SEG_LEN]) for (const x of [-SEG_W, SEG_W]) for (const z of [-SEG_W, SEG_W]) P.push(corner(x, y, z));
    // Faces by corner index (x, z bits; y the high bit); front (X+) faces lighter.
    for (const [f, tone] of [[[0, 1, 3, 2], 0.55], [[4, 5, 7, 6], 0.55], [[0, 1, 5, 4], 0.7], [[2, 3, 7, 6], 1.0],
      [[0, 2, 6, 4], 0.8], [[1, 3, 7, 5], 0.8]]) {
      const pts = f.map((i) => P[i]);
      faces.push({ pts, depth: pts.reduce((acc, p) => acc + p[2], 0) / 4, tone, s });
    }
  }
  faces.sort((p, q) => p.depth - q.depth);  // farthest first
  for (const f of faces) {
    const hue = (f.s * 67) % 360;
    g.fillStyle = `hsl(${hue}, 45%, ${Math.round(25 + 35 * f.tone)}%)`;
    g.strokeStyle = '#0d1016';
    g.beginPath();
    f.pts.forEach((p, i) => { const [x, y] = px(p); if (i) g.lineTo(x, y); else g.moveTo(x, y); });
    g.closePath(); g.fill(); g.stroke();
  }
  g.fillStyle = '#dddddd';
  g.font = '12px sans-serif';
  for (let s = 0; s < nseg; ++s) {
    if (top[s] === null) continue;
    const mid = view(rotate(qs[s], [0, -SEG_LEN / 2, 0]).map((v, k) => v + top[s][k]));
    const [x, y] = px(mid);
    g.fillText(b.segments[s].name, x + SEG_W * scale + 6, y);
  }
  $('body-panel').dataset.drawn = String(drawn);
}

// ---- feed ----
const es = new EventSource('/events');
es.addEventListener('sample', (e) => {
  onSample(JSON.parse(e.data));
  if (stopAfter > 0 && ++samplesSeen >= stopAfter) {
    es.close();
    document.body.dataset.closed = 'true';
  }
});
es.addEventListener('stats', (e) => {
  onStats(JSON.parse(e.data));
  if (stopAfterStats > 0 && ++statsSeen >= stopAfterStats) {
    es.close();
    document.body.dataset.closed = 'true';
  }
});
es.addEventListener('calbins', (e) => { calBins = JSON.parse(e.data); });
es.addEventListener('cal', (e) => onCal(JSON.parse(e.data)));
es.addEventListener('body', (e) => onBody(JSON.parse(e.data)));
es.addEventListener('bodyhistory', (e) => onBodyHistory(JSON.parse(e.data)));
es.addEventListener('history', (e) => {
  const h = JSON.parse(e.data);
  const n = node(h.node);
  if (n.history.length === 0) n.history = h.samples.map(([t, w, x, y, z]) => ({ t, e: euler([w, x, y, z]) }));
});
es.onopen = () => { linkDown = false; };
es.onerror = () => { linkDown = es.readyState !== EventSource.OPEN; };

setup3d();
setInterval(updateStatus, 100);
function frame() { render3d(); drawPlot(); drawCal(); drawSkeleton(); drawJointPlots(); requestAnimationFrame(frame); }
requestAnimationFrame(frame);

// osteon's operator page: the tables (always) and the 3D view (view3d.js, when WebGL and three.js
// are there), fed by the daemon's WebSocket (/ws: one JSON snapshot per update, server.cpp
// encode()). /api/meta gives what does not change per cycle: names, rest pose, limits, filters.

const FLAG_STALE = 1, FLAG_CLAMPED = 2, FLAG_FAULTED = 4;

const $ = (id) => document.getElementById(id);
let meta = null;
let view = null;           // the 3D view, once loaded
let latest = null;         // the newest snapshot
let updates = 0, updatesT0 = performance.now(), updateRate = 0;

function el(tag, attrs = {}, text = "") {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}

function fmtNs(ns) {
  if (ns < 10e3) return `${ns} ns`;
  if (ns < 10e6) return `${(ns / 1e3).toFixed(1)} us`;
  return `${(ns / 1e6).toFixed(1)} ms`;
}

function boneState(flags) {
  if (flags & FLAG_FAULTED) return "faulted";
  if (flags & FLAG_STALE) return "stale";
  if (flags & FLAG_CLAMPED) return "clamped";
  return "fresh";
}

// ---- the tables, built once from /api/meta ----
function buildTables() {
  $("source").textContent = `${meta.source} (${meta.rate_hz} Hz loop)`;
  $("calibration-file").textContent = meta.calibration_file || "(no [calibration] file: capture disabled)";
  const bones = $("bones").tBodies[0];
  bones.replaceChildren();
  for (const b of meta.bones) {
    const tr = el("tr", {"data-bone": b.name});
    tr.append(el("td", {}, b.name), el("td", {}, b.parent ?? "-"), el("td", {class: "state"}),
              el("td", {class: "pos"}), el("td", {class: "rot"}));
    bones.append(tr);
  }
  const joints = $("joints").tBodies[0];
  joints.replaceChildren();
  for (const d of meta.dofs) {
    const ch = d.inputs.length ? meta.channels[d.inputs[0].channel] : null;
    const tr = el("tr", {"data-joint": d.joint, "data-dof": String(d.dof), "data-angle-deg": ""});
    const limits = d.lower_deg < -1e6 && d.upper_deg > 1e6 ? "none"
                 : `${d.lower_deg.toFixed(1)} .. ${d.upper_deg.toFixed(1)}`;
    tr.append(el("td", {}, d.joint), el("td", {class: "num"}, String(d.dof)), el("td", {}, d.type),
              el("td", {class: "num angle"}), el("td", {}, d.inputs.map((i) => meta.channels[i.channel].name).join(" + ")),
              el("td", {class: "num raw"}), el("td", {class: "num"}, limits),
              el("td", {}, ch ? ch.filter : "-"), el("td", {class: "state"}));
    joints.append(tr);
  }
  const tr = $("transports").tBodies[0];
  tr.replaceChildren();
  meta.transports.forEach((name, i) => {
    const row = el("tr", {"data-transport": String(i)});
    row.append(el("td", {}, String(i)), el("td", {}, name));
    for (const c of ["link", "received", "dropped", "errors", "crc", "counter", "reconnects"])
      row.append(el("td", {class: c === "link" ? c : `num ${c}`}));
    tr.append(row);
  });
}

function setState(td, state) {
  if (td.textContent !== state) {
    td.textContent = state;
    td.className = `state state-${state}`;
  }
}

function renderTables(s) {
  const bones = $("bones").tBodies[0].rows;
  s.bones.forEach((b, i) => {
    const row = bones[i];
    if (!row) return;
    const state = boneState(b[7]);
    setState(row.cells[2], state);
    row.classList.toggle("flagged", state !== "fresh");
    row.cells[3].textContent = `${b[0].toFixed(3)} ${b[1].toFixed(3)} ${b[2].toFixed(3)}`;
    row.cells[4].textContent = `${b[3].toFixed(3)} ${b[4].toFixed(3)} ${b[5].toFixed(3)} ${b[6].toFixed(3)}`;
  });
  const joints = $("joints").tBodies[0].rows;
  meta.dofs.forEach((d, i) => {
    const row = joints[i];
    const deg = s.dof[d.index];
    row.dataset.angleDeg = deg.toFixed(3);
    row.cells[3].textContent = deg.toFixed(2);
    const c = d.inputs.length ? s.channels[d.inputs[0].channel] : null;
    row.cells[5].textContent = c ? String(Math.round(c[0] * 1000) / 1000) : "-";
    // The channel's health first; a fresh one at its limit is clamped.
    let state = c ? c[4] : "fresh";
    const atLimit = deg <= d.lower_deg + 1e-3 || deg >= d.upper_deg - 1e-3;
    if (state === "fresh" && atLimit) state = "clamped";
    setState(row.cells[8], state);
    row.dataset.state = state;
  });
  const trs = $("transports").tBodies[0].rows;
  s.transports.forEach((t, i) => {
    const row = trs[i];
    if (!row) return;
    setState(row.cells[2], t.state);
    row.dataset.state = t.state;
    row.cells[3].textContent = t.received;
    row.cells[4].textContent = t.dropped;
    row.cells[5].textContent = t.errors;
    row.cells[6].textContent = t.crc;
    row.cells[7].textContent = `${t.repeated} repeated, ${t.skipped} skipped`;
    row.cells[8].textContent = t.reconnects;
  });
  const l = s.loop;
  $("loop-rate").textContent = `${l.measured_hz.toFixed(1)} Hz measured (${l.rate_hz} Hz configured)`;
  $("loop-cycles").textContent = l.cycles;
  $("loop-overruns").textContent = l.overruns;
  $("loop-latency").textContent = fmtNs(l.latency_ns);
  $("loop-worst-latency").textContent = fmtNs(l.worst_latency_ns);
  $("loop-worst-cycle").textContent = fmtNs(l.worst_cycle_ns);
  $("loop-updates").textContent = `${updateRate.toFixed(1)} per second; ${s.web.clients} page(s) open`;
  renderHistogram(l.histogram);
  $("summary").textContent = `${s.stale} stale, ${s.faulted} faulted, ${s.clamped} clamped`;
}

function renderHistogram(h) {
  const total = h.reduce((a, b) => a + b, 0);
  const box = $("histogram");
  box.replaceChildren();
  if (!total) return;
  h.forEach((n, k) => {
    if (!n) return;
    const bar = el("div", {class: "bar"});
    bar.style.width = `${Math.max(0.5, (100 * n) / total)}%`;
    box.append(el("span", {}, `${fmtNs(2 ** k)} .. ${fmtNs(2 ** (k + 1))}`), bar, el("span", {class: "n"}, String(n)));
  });
}

// The tables follow the newest snapshot as soon as the page is idle (several messages that came
// in meanwhile: one render); the 3D view draws at its next animation frame.
let renderPending = false;
function scheduleRender() {
  if (renderPending) return;
  renderPending = true;
  setTimeout(() => {
    renderPending = false;
    renderTables(latest);
    if (view) view.update(latest);
  }, 0);
}

// ---- the WebSocket ----
function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { $("connection").textContent = "live"; $("connection").className = "state-fresh"; };
  ws.onclose = () => {
    $("connection").textContent = "offline (reconnecting)";
    $("connection").className = "state-faulted";
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => {
    latest = JSON.parse(ev.data);
    updates++;
    const now = performance.now();
    if (now - updatesT0 >= 1000) {
      updateRate = (1000 * updates) / (now - updatesT0);
      updates = 0;
      updatesT0 = now;
    }
    scheduleRender();
  };
}

// ---- the one action ----
$("capture-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const out = $("capture-result");
  try {
    const r = await fetch("/api/capture-zero", {method: "POST", headers: {"X-Osteon-Token": $("token").value}});
    const body = await r.json();
    out.className = r.ok ? "ok" : "error";
    out.textContent = r.ok ? `zero of ${body.captured} channels written to ${body.file} and applied` : body.error;
    if (r.ok) { meta = await (await fetch("/api/meta")).json(); }
  } catch (e) {
    out.className = "error";
    out.textContent = String(e);
  }
});

async function main() {
  meta = await (await fetch("/api/meta")).json();
  buildTables();
  connect();
  // The 3D view is an extra: without WebGL (or three.js) the tables above are the page.
  try {
    const {View3D} = await import("/view3d.js");
    view = new View3D($("view"), meta);
    $("view-message").remove();
    if (latest) view.update(latest);
  } catch (e) {
    $("view-message").textContent = `3D view unavailable: ${e.message}. The tables show everything.`;
    document.body.dataset.webgl = "unavailable";
  }
}

main();

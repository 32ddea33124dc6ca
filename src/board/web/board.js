// geartwin board: the fleet page and the asset page. Reads /api/* and the live updates of
// /api/events (server-sent events); sends commands to /api/command. No framework, no CDN.
"use strict";

const page = document.body.dataset.page;
const $ = (id) => document.getElementById(id);
const el = (tag, attrs = {}, ...children) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null) e.setAttribute(k, v);
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
};
const fmt = (x, digits = 2) => (x === null || x === undefined || !isFinite(x) ? "—" : Number(x).toFixed(digits));
const words = (s) => String(s || "").replaceAll("_", " ");
const age = (wallNs, nowNs) => {
  if (!wallNs) return "—";
  const s = Math.max(0, Math.round((nowNs - wallNs) / 1e9));
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min`;
  return `${Math.floor(s / 3600)} h ${Math.floor((s % 3600) / 60)} min`;
};
// Stream time: a DAQ's is Unix time, the rig's starts at 0; shown as a date or as seconds.
const isWallTime = (ns) => ns > 1e18;
const streamTime = (ns) => (isWallTime(ns)
  ? new Date(ns / 1e6).toISOString().replace("T", " ").slice(0, 19)
  : `t = ${(ns / 1e9).toFixed(1)} s`);
const logTicks = (u, vals) => vals.map((v) => (v === null || !isFinite(v) ? ""
  : v >= 0.01 && v < 1000 ? String(+v.toPrecision(2)) : v.toExponential(0)));
const css = (name) => getComputedStyle(document.documentElement).getPropertyValue(name).trim();

let me = { name: null, role: "viewer" };

// Replaces the children of `target` only when `signature` differs from the last one drawn
// there: a button under the pointer is not swapped for an equal one at every update (a click
// would land on a detached element). Ages are refreshed in place (`data-since`).
function renderIfChanged(target, signature, build) {
  if (target.dataset.signature === signature) return false;
  target.dataset.signature = signature;
  target.replaceChildren(...build());
  return true;
}
function refreshAges(root, nowNs) {
  for (const e of root.querySelectorAll("[data-since]")) e.textContent = age(Number(e.dataset.since), nowNs);
}

function showWho(who) {
  me = who;
  $("who").textContent = who.name ? `${who.name} · ${who.role}` : `desk · ${who.role}`;
  const field = $("name-field");
  if (field) field.hidden = !(who.name === null && who.role === "operator");
}

function setLink(live) {
  const l = $("link");
  l.textContent = live ? "live" : "reconnecting…";
  l.className = "link " + (live ? "live" : "offline");
}

function live(asset, onUpdate) {
  const url = "/api/events" + (asset ? `?asset=${encodeURIComponent(asset)}` : "");
  const source = new EventSource(url);
  source.addEventListener("open", () => setLink(true));
  source.addEventListener("error", () => setLink(false));
  source.addEventListener("update", (e) => {
    setLink(true);
    onUpdate(JSON.parse(e.data));
  });
}

async function send(command) {
  const result = $("command-result");
  const typed = $("user-name");
  if (typed && typed.value.trim()) command.user = typed.value.trim();
  result.textContent = `sending ${command.action} of ${command.asset} ${command.location}/${command.level}…`;
  const r = await fetch("/api/command", {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify(command),
  });
  const body = await r.json().catch(() => ({}));
  result.textContent = r.ok
    ? `${command.action} of ${command.asset} ${command.location}/${command.level} sent as ${body.sent ? body.sent.user : "?"}`
    : `refused (${r.status}): ${body.error || r.statusText}`;
}

// Buttons of one alarm row: Acknowledge where it waits for it; Shelve (with a reason and a
// time) or Unshelve. Operators only: a viewer sees none.
function actions(row, maxShelveS) {
  const cell = el("div");
  if (me.role !== "operator") return cell;
  const base = { asset: row.asset, location: row.location, level: row.level };
  if (row.needs_acknowledgement) {
    cell.append(el("button", { class: "primary", onclick: () => send({ ...base, action: "acknowledge" }) }, "Acknowledge"), " ");
  }
  if (row.state === "shelved") {
    cell.append(el("button", { onclick: () => send({ ...base, action: "unshelve" }) }, "Unshelve"));
  } else if (row.state !== "out_of_service") {
    cell.append(el("button", { onclick: () => openShelve(cell, base, maxShelveS) }, "Shelve"));
  }
  return cell;
}

function openShelve(cell, base, maxShelveS) {
  if (cell.querySelector(".shelve-form")) return;
  const reason = el("input", { type: "text", placeholder: "reason (required)", maxlength: "500", "aria-label": "shelve reason" });
  const time = el("select", { "aria-label": "shelve time" });
  for (const [label, s] of [["15 min", 900], ["1 h", 3600], ["8 h", 28800], ["24 h", 86400]]) {
    if (s <= maxShelveS) time.append(el("option", { value: String(s) }, label));
  }
  if (!time.options.length) time.append(el("option", { value: String(maxShelveS) }, `${maxShelveS} s`));
  const form = el("form", { class: "shelve-form" }, reason, time,
    el("button", { type: "submit" }, "Confirm shelve"),
    el("button", { type: "button", onclick: () => form.remove() }, "Cancel"));
  form.addEventListener("submit", (e) => {
    e.preventDefault();
    if (!reason.value.trim()) { reason.focus(); return; }
    send({ ...base, action: "shelve", shelve_s: Number(time.value), reason: reason.value.trim() });
    form.remove();
  });
  cell.append(form);
  reason.focus();
}

// ---------- fleet page ----------

function sparkline(values) {
  const ns = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(ns, "svg");
  svg.setAttribute("viewBox", "0 0 100 24");
  svg.setAttribute("width", "100%");
  svg.setAttribute("height", "24");
  svg.setAttribute("role", "img");
  svg.setAttribute("aria-label", "severity trend");
  const max = Math.max(1, ...values.filter((v) => v !== null));
  const pts = values
    .map((v, i) => [v, i])
    .filter(([v]) => v !== null)
    .map(([v, i]) => `${values.length > 1 ? (i / (values.length - 1)) * 100 : 50},${22 - (v / max) * 20}`);
  const line = document.createElementNS(ns, "polyline");
  line.setAttribute("points", pts.length ? pts.join(" ") : "0,22 100,22");
  line.setAttribute("fill", "none");
  line.setAttribute("stroke", css("--measured"));
  line.setAttribute("stroke-width", "1.5");
  svg.append(line);
  return svg;
}

function tile(a, nowNs) {
  const d = a.defect;
  return el("article", { class: `tile ${a.condition}`, "aria-label": a.asset },
    el("div", {}, el("a", { href: `/asset/${encodeURIComponent(a.asset)}` }, a.asset), " ",
      el("span", { class: `badge ${a.condition}` }, a.condition_label)),
    el("dl", {},
      el("dt", {}, "speed"), el("dd", {}, a.pinion_rpm ? `${fmt(a.pinion_rpm, 0)} rpm` : "—"),
      el("dt", {}, "torque"), el("dd", {}, a.pinion_torque_nm ? `${fmt(a.pinion_torque_nm, 0)} N·m` : "—"),
      el("dt", {}, "HI"), el("dd", {}, fmt(a.health_indicator)),
      el("dt", {}, "severity"), el("dd", {}, d && d.location !== "none"
        ? `${d.location} S = ${fmt(d.severity)} [${fmt(d.severity_low)}–${fmt(d.severity_high)}]` : "none"),
      el("dt", {}, "alarm age"), el("dd", { "data-since": a.alarm_since_wall_ns || 0 }, age(a.alarm_since_wall_ns, nowNs)),
      el("dt", {}, "node"), el("dd", {}, a.node || "—")),
    sparkline(a.severity_trend));
}

let fleetChart = null;
function drawFleetTrend(assets, limits) {
  const n = Math.max(0, ...assets.map((a) => a.severity_trend.length));
  const x = Array.from({ length: n }, (_, i) => i - n + 1);
  const series = assets.map((a) => {
    const t = a.severity_trend;
    return Array.from({ length: n }, (_, i) => (i < n - t.length ? null : t[i - (n - t.length)]));
  });
  const palette = ["#1f5fbf", "#d0341b", "#1a8f5a", "#8e44ad", "#ef8f00", "#00838f", "#6d4c41", "#c2185b"];
  const key = assets.map((a) => a.asset).join(",");
  const target = $("fleet-trend");
  if (!fleetChart || fleetChart._key !== key) {
    if (fleetChart) fleetChart.destroy();
    fleetChart = new uPlot({
      width: Math.max(300, target.clientWidth - 10), height: 200,
      scales: { x: { time: false }, y: { range: [0, 1] } },
      axes: [{ label: "window (0 = latest)" }, { label: "S" }],
      series: [{ label: "window" }, ...assets.map((a, i) => ({ label: a.asset, stroke: palette[i % palette.length], spanGaps: true }))],
      hooks: { draw: [limitLines([[limits.pinion.alert, css("--alert")], [limits.pinion.danger, css("--danger")]])] },
    }, [x, ...series], target);
    fleetChart._key = key;
  } else {
    fleetChart.setData([x, ...series]);
  }
}

function alarmRows(fleet) {
  const stateFilter = $("filter-state").value;
  const assetFilter = $("filter-asset").value.trim().toLowerCase();
  const maxShelveS = fleet.max_shelve_s || 3600;
  return fleet.alarms
    .filter((r) => !assetFilter || r.asset.toLowerCase().includes(assetFilter))
    .filter((r) => !stateFilter || (stateFilter === "needs_ack" ? r.needs_acknowledgement : r.state === stateFilter))
    .map((r) => el("tr", { class: r.needs_acknowledgement ? "needs-ack" : "" },
      el("td", {}, el("a", { href: `/asset/${encodeURIComponent(r.asset)}` }, r.asset)),
      el("td", {}, `${r.location} ${r.level}`),
      el("td", {}, words(r.state)),
      el("td", {}, `${fmt(r.severity)} / ${fmt(r.set_limit)}`),
      el("td", { "data-since": r.since_wall_ns }, age(r.since_wall_ns, fleet.now_ns)),
      el("td", {}, r.reason),
      el("td", {}, r.user || ""),
      el("td", {}, actions(r, maxShelveS))));
}

function renderFleet(fleet) {
  showWho(fleet.me);
  $("asset-count").textContent = `(${fleet.assets.length})`;
  $("no-assets").hidden = fleet.assets.length > 0;
  renderIfChanged($("tiles"), JSON.stringify(fleet.assets), () => fleet.assets.map((a) => tile(a, fleet.now_ns)));
  refreshAges($("tiles"), fleet.now_ns);
  drawFleetTrend(fleet.assets, fleet.limits);
  // An open shelve form is not redrawn under the operator's hands.
  if (!document.querySelector("#alarm-rows .shelve-form")) {
    const signature = JSON.stringify([fleet.alarms, me.role, $("filter-state").value, $("filter-asset").value]);
    renderIfChanged($("alarm-rows"), signature, () => alarmRows(fleet));
    $("no-alarms").hidden = $("alarm-rows").children.length > 0;
    refreshAges($("alarm-rows"), fleet.now_ns);
  }
}

async function fleetPage() {
  let latest = null;
  const redraw = () => latest && renderFleet(latest);
  $("filter-state").addEventListener("change", redraw);
  $("filter-asset").addEventListener("input", redraw);
  const r = await fetch("/api/fleet");
  if (r.ok) { latest = await r.json(); renderFleet(latest); }
  live(null, (u) => { latest = u.fleet; renderFleet(latest); });
}

// ---------- asset page ----------

const charts = {};
function chart(id, opts, data) {
  const target = $(id);
  const key = JSON.stringify(opts.series.map((s) => s.label));
  if (charts[id] && charts[id]._key === key) {
    charts[id].setData(data);
    return charts[id];
  }
  if (charts[id]) charts[id].destroy();
  const u = new uPlot({ width: Math.max(300, target.clientWidth - 10), height: 230, ...opts }, data, target);
  u._key = key;
  charts[id] = u;
  return u;
}

function verticalLines(lines) {
  return (u) => {
    const ctx = u.ctx;
    ctx.save();
    ctx.lineWidth = 1;
    for (const l of lines) {
      const x = u.valToPos(l.frequency_hz, "x", true);
      if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) continue;
      ctx.strokeStyle = css(l.family === "mesh" ? "--mesh" : l.family === "pinion" ? "--pinion" : "--wheel");
      ctx.globalAlpha = l.family === "mesh" ? 0.7 : 0.45;
      ctx.setLineDash(l.family === "mesh" ? [] : [3, 3]);
      strokeVertical(u, x);
    }
    ctx.restore();
  };
}

/** One vertical line across the plot at canvas x (the caller sets its colour and dash). */
function strokeVertical(u, x) {
  const ctx = u.ctx;
  ctx.beginPath();
  ctx.moveTo(x, u.bbox.top);
  ctx.lineTo(x, u.bbox.top + u.bbox.height);
  ctx.stroke();
}

function limitLines(limits) {
  return (u) => {
    const ctx = u.ctx;
    ctx.save();
    for (const [v, color] of limits) {
      const y = u.valToPos(v, "y", true);
      ctx.strokeStyle = color;
      ctx.setLineDash([6, 4]);
      ctx.beginPath();
      ctx.moveTo(u.bbox.left, y);
      ctx.lineTo(u.bbox.left + u.bbox.width, y);
      ctx.stroke();
    }
    ctx.restore();
  };
}

function drawTrends(a) {
  const t = a.trend;
  const x = t.map((p) => p.time_ns / 1e9);
  const wall = t.length > 0 && isWallTime(t[0].time_ns);
  const timeAxis = wall ? {} : { label: "stream time (s)" };
  const gear = a.defect && a.defect.location === "wheel" ? "wheel" : "pinion";
  const lim = a.limits[gear];
  chart("severity-chart", {
    scales: { x: { time: wall }, y: { range: [0, Math.max(1, lim.danger * 1.2)] } },
    axes: [timeAxis, { label: "S" }],
    series: [{ label: "time" },
      { label: "pinion S", stroke: css("--pinion"), spanGaps: false },
      { label: "wheel S", stroke: css("--wheel"), spanGaps: false },
      { label: "band low", stroke: "#aab", dash: [2, 3] },
      { label: "band high", stroke: "#aab", dash: [2, 3] }],
    hooks: { draw: [limitLines([[lim.alert, css("--alert")], [lim.danger, css("--danger")]])] },
  }, [x, t.map((p) => p.pinion_severity), t.map((p) => p.wheel_severity), t.map((p) => p.severity_low), t.map((p) => p.severity_high)]);
  const noHi = t.every((p) => p.health_indicator === null);
  $("hi-note").hidden = !noHi;
  chart("hi-chart", {
    scales: { x: { time: wall } },
    axes: [timeAxis, { label: "HI" }],
    series: [{ label: "time" }, { label: "HI", stroke: css("--measured") }],
    hooks: { draw: [limitLines([[1, css("--alert")], [2, css("--danger")]])] },
  }, [x, t.map((p) => p.health_indicator)]);
}

/** S(t) of a fitted law: floor + y⁻¹(a + c·(t − t_ref)), y(d) = d^(1−m)/(1−m) or ln d (m = 1). */
function lawValue(curve, tS) {
  const y = curve.a + curve.c * (tS - curve.t_ref_s);
  const m = curve.exponent;
  if (m === 1) return curve.floor + Math.exp(y);
  const base = (1 - m) * y;
  return base > 0 ? curve.floor + Math.pow(base, 1 / (1 - m)) : null;
}

// The prognosis chart's failure lines, replaced at every update (a uPlot hook is bound once).
let prognosisLines = [];

function failureLines() {
  return (u) => {
    const ctx = u.ctx;
    ctx.save();
    for (const [x, color, dash] of prognosisLines) {
      ctx.strokeStyle = color;
      ctx.setLineDash(dash);
      strokeVertical(u, u.valToPos(x, "x", true));
    }
    ctx.restore();
  };
}

function renderPrognosis(a) {
  const p = a.prognosis;
  const section = $("prognosis");
  section.hidden = !p;
  if (!p) return;
  const wall = isWallTime(p.since_ns);
  const when = (ns) => wall ? new Date(ns / 1e6).toISOString().replace(".000", "") : `${fmt(ns / 1e9, 1)} s (stream time)`;
  const gear = p.component === "pinion" || p.component === "wheel";
  const indicator = gear ? "S" : "HI";
  const text = p.status === "estimate"
    ? `${p.component}: fails (${indicator} = ${fmt(p.failure_threshold)}) in ${fmt(p.rul_s, 0)} s, 90 %: ${fmt(p.rul_low_s, 0)}–${fmt(p.rul_high_s, 0)} s; predicted date ${when(p.failure_ns)}; law ${p.model} (weight ${fmt(p.model_weight)}), first alert ${when(p.alert_since_ns)}`
    : `${p.component}: ${p.note || p.status}`;
  $("prognosis-text").textContent = text;
  const t = a.trend;
  const key = gear ? `${p.component}_severity` : "health_indicator";
  const x = t.map((q) => q.time_ns / 1e9);
  const measured = t.map((q) => q[key]);
  const sinceS = p.since_ns / 1e9;
  const endS = p.rul_high_s != null ? sinceS + p.rul_high_s : sinceS;
  const xs = x.slice();
  const steps = 40;
  for (let k = 1; k <= steps; k++) xs.push(sinceS + (endS - sinceS) * k / steps);
  const fitted = p.curve ? xs.map((s) => {
    const v = lawValue(p.curve, s);
    return v === null || v > 1.5 * p.failure_threshold ? null : v;
  }) : xs.map(() => null);
  prognosisLines = p.rul_s != null ? [[sinceS + p.rul_s, css("--danger"), []],
    [sinceS + p.rul_low_s, css("--danger"), [6, 4]], [sinceS + p.rul_high_s, css("--danger"), [6, 4]]] : [];
  chart("prognosis-chart", {
    scales: { x: { time: wall }, y: { range: [0, Math.max(1, p.failure_threshold * 1.2)] } },
    axes: [wall ? {} : { label: "stream time (s)" }, { label: indicator }],
    series: [{ label: "time" },
      { label: gear ? `${p.component} S` : "asset HI", stroke: css(p.component === "wheel" ? "--wheel" : gear ? "--pinion" : "--measured"), spanGaps: false },
      { label: "fitted law", stroke: css("--measured"), dash: [4, 3], spanGaps: false }],
    hooks: { draw: [limitLines([[p.failure_threshold, css("--danger")]]), failureLines()] },
  }, [xs, measured.concat(new Array(steps).fill(null)), fitted]);
}

function drawSpectrum(view) {
  const s = view.spectrum;
  const floor = (v) => Math.max(v, 1e-6);
  const hasTwin = s.predicted.length === s.measured.length && s.predicted.length > 0;
  const series = [{ label: "Hz" }, { label: "measured", stroke: css("--measured") }];
  const data = [s.frequency_hz, s.measured.map(floor)];
  if (hasTwin) {
    series.push({ label: "twin-predicted", stroke: css("--healthy") });
    data.push(s.predicted.map(floor));
  }
  chart("spectrum-chart", {
    scales: { x: { time: false }, y: { distr: 3 } },
    axes: [{ label: "frequency (Hz)" }, { label: "amplitude (m/s²)", values: logTicks, size: 60 }],
    series,
    hooks: { draw: [verticalLines(view.lines)] },
  }, data);
  chart("residual-chart", {
    scales: { x: { time: false } },
    axes: [{ label: "frequency (Hz)" }, { label: "dB" }],
    series: [{ label: "Hz" }, { label: "residual (dB)", stroke: css("--pinion") }],
    hooks: { draw: [verticalLines(view.lines.filter((l) => l.family === "mesh"))] },
  }, [s.frequency_hz, hasTwin ? s.residual_db : s.frequency_hz.map(() => null)]);
}

// The fault lines of every bearing (fundamental solid, 2× and 3× dashed).
const BEARING_LINES = [["ftf_hz", "#8a6d3b"], ["bpfo_hz", "#c0392b"], ["bpfi_hz", "#2874a6"], ["bsf_hz", "#7d3c98"]];
function bearingMarks(bearings) {
  return (u) => {
    const ctx = u.ctx;
    ctx.save();
    ctx.lineWidth = 1;
    for (const b of bearings) {
      for (const [key, color] of BEARING_LINES) {
        for (const h of [1, 2, 3]) {
          const x = u.valToPos(h * b[key], "x", true);
          if (!isFinite(x) || x < u.bbox.left || x > u.bbox.left + u.bbox.width) continue;
          ctx.strokeStyle = color;
          ctx.globalAlpha = h === 1 ? 0.7 : 0.4;
          ctx.setLineDash(h === 1 ? [] : [3, 3]);
          ctx.beginPath();
          ctx.moveTo(x, u.bbox.top);
          ctx.lineTo(x, u.bbox.top + u.bbox.height);
          ctx.stroke();
        }
      }
    }
    ctx.restore();
  };
}

function alarmWords(alarms) {
  const on = alarms.filter((x) => x.state !== "normal");
  return on.length ? on.map((x) => `${x.level} ${words(x.state)}`).join(", ") : "normal";
}

// A drivetrain asset: its components with HI and alarms, the envelope spectrum with marks.
function renderDrivetrain(a) {
  const dt = a.drivetrain;
  const box = $("drivetrain");
  box.hidden = !dt;
  for (const s of document.querySelectorAll(".twin-only")) s.hidden = !!dt;
  if (!dt) return;
  $("drivetrain-reason").textContent = `${words(dt.verdict)}: ${dt.verdict_reason || ""}`;
  const row = (where, c, details) => el("tr", { class: c.masked ? "masked" : "", "data-component": c.name },
    el("td", {}, where), el("td", {}, c.name), el("td", {}, fmt(c.health_indicator)),
    el("td", {}, alarmWords(c.alarms)), el("td", {}, details + (c.masked ? " (masked: a gear's evidence explains it)" : "")));
  const rows = [];
  for (const st of dt.stages) {
    for (const g of st.gears) rows.push(row(st.name, g, `${g.teeth} teeth, shaft ${g.shaft || "—"} ${fmt(g.shaft_hz)} Hz, mesh ${fmt(st.mesh_frequency_hz, 1)} Hz`));
  }
  for (const b of dt.bearings) rows.push(row(b.shaft, b, `FTF ${fmt(b.ftf_hz)} · BPFO ${fmt(b.bpfo_hz)} · BPFI ${fmt(b.bpfi_hz)} · BSF ${fmt(b.bsf_hz)} Hz`));
  renderIfChanged($("component-rows"), JSON.stringify(rows.map((r) => r.textContent)), () => rows);
  const env = dt.envelope_spectrum;
  if (env) {
    const f = env.amplitudes.map((_, k) => k * env.resolution_hz);
    chart("envelope-chart", {
      scales: { x: { time: false }, y: { distr: 3 } },
      axes: [{ label: "frequency (Hz)" }, { label: `envelope of ${env.channel}`, values: logTicks, size: 60 }],
      series: [{ label: "Hz" }, { label: "envelope", stroke: css("--measured") }],
      hooks: { draw: [bearingMarks(dt.bearings)] },
    }, [f, env.amplitudes.map((v) => Math.max(v, 1e-9))]);
  }
}

function drawCloud(id, measured, healthy) {
  const c = $(id);
  const ctx = c.getContext("2d");
  ctx.clearRect(0, 0, c.width, c.height);
  const all = [...measured.x, ...measured.y, ...healthy.x, ...healthy.y].filter(isFinite);
  const m = all.length ? Math.max(...all.map(Math.abs)) || 1 : 1;
  const pad = 24;
  const sx = (v) => pad + ((v + m) / (2 * m)) * (c.width - 2 * pad);
  const sy = (v) => c.height - pad - ((v + m) / (2 * m)) * (c.height - 2 * pad);
  ctx.strokeStyle = "#d8dde5";
  ctx.strokeRect(pad, pad, c.width - 2 * pad, c.height - 2 * pad);
  ctx.fillStyle = "#5d6878";
  ctx.font = "11px system-ui";
  ctx.fillText(`x(t), ±${m.toPrecision(3)}`, pad, c.height - 6);
  ctx.fillText("x(t + T_m/4)", 4, pad - 8);
  const dots = (pts, color, r) => {
    ctx.fillStyle = color;
    for (let i = 0; i < pts.x.length; i++) {
      ctx.beginPath();
      ctx.arc(sx(pts.x[i]), sy(pts.y[i]), r, 0, 2 * Math.PI);
      ctx.fill();
    }
  };
  dots(healthy, css("--healthy"), 1.6);
  dots(measured, css("--measured"), 1.3);
}

function renderEvidence(a) {
  const box = $("evidence");
  if (box.querySelector(".shelve-form")) return;
  renderIfChanged(box, JSON.stringify([a.evidence, me.role]), () => evidenceItems(a));
}

function evidenceItems(a) {
  const e = a.evidence;
  if (!e) return [el("p", { class: "muted" }, "No alarm is active or waiting for acknowledgement.")];
  const r = e.alarm;
  const items = [];
  const ev = e.evidence || {};
  const flat = (obj, prefix = "") => {
    for (const [k, v] of Object.entries(obj || {})) {
      if (v !== null && typeof v === "object" && !Array.isArray(v)) flat(v, `${prefix}${k}.`);
      else if (typeof v === "number") items.push(el("div", {}, el("span", { class: "muted" }, `${prefix}${k} `), fmt(v, 3)));
    }
  };
  flat(ev.signature_match, "match.");
  flat(ev.features);
  return [
    el("p", {}, el("strong", {}, `${a.asset} ${r.location} ${r.level}: ${words(r.state)}`),
      ` — S = ${fmt(r.severity)} against the limit ${fmt(r.set_limit)}; ${r.reason}`),
    actions(r, a.limits.max_shelve_s),
    el("div", { class: "evidence" }, ...items.slice(0, 60)),
    el("p", { class: "muted" }, `configuration ${ev.config_hash || "?"}, geartwin ${ev.software_version || "?"}`)];
}

function renderAsset(a, nowNs) {
  showWho(a.me);
  document.title = `geartwin board — ${a.asset}`;
  $("asset-name").textContent = a.asset;
  const badge = $("condition");
  badge.textContent = a.condition_label;
  badge.className = `badge ${a.condition}`;
  const d = a.defect;
  const tw = a.twin;
  $("summary").replaceChildren(el("dl", {},
    el("div", {}, el("dt", {}, "node"), el("dd", {}, a.node || "—")),
    el("div", {}, el("dt", {}, "speed"), el("dd", {}, a.pinion_rpm ? `${fmt(a.pinion_rpm, 0)} rpm`
      : a.drivetrain && a.drivetrain.reference_hz ? `${fmt(a.drivetrain.reference_hz * 60, 0)} rpm (${a.drivetrain.reference_shaft})` : "—")),
    el("div", {}, el("dt", {}, "torque"), el("dd", {}, a.pinion_torque_nm ? `${fmt(a.pinion_torque_nm, 0)} N·m` : "—")),
    el("div", {}, el("dt", {}, "severity"), el("dd", {}, d && d.location !== "none" ? `${d.location} S = ${fmt(d.severity)} [${fmt(d.severity_low)}–${fmt(d.severity_high)}]` : "none")),
    el("div", {}, el("dt", {}, "HI"), el("dd", {}, fmt(a.health_indicator))),
    el("div", {}, el("dt", {}, "twin residual"), el("dd", {}, tw ? `${fmt(tw.residual.rms_ratio_db, 1)} dB RMS` : "—")),
    el("div", {}, el("dt", {}, "alarm age"), el("dd", {}, age(a.alarm_since_wall_ns, nowNs))),
    el("div", {}, el("dt", {}, "window"), el("dd", {}, a.window_index ?? "—"))));
  renderEvidence(a);
  renderDrivetrain(a);
  drawTrends(a);
  renderPrognosis(a);
  if (a.view) {
    drawSpectrum(a.view);
    drawCloud("poincare-mesh", a.view.poincare.mesh, a.view.poincare.healthy_mesh);
    drawCloud("poincare-forcing", a.view.poincare.forcing, a.view.poincare.healthy_forcing);
  }
  renderIfChanged($("history-rows"), JSON.stringify(a.events), () => a.events.map((e) => el("tr", {},
    el("td", {}, streamTime(e.time_ns)),
    el("td", {}, `${e.location} ${e.level}`),
    el("td", {}, `${words(e.previous_state)} → ${words(e.state)}`),
    el("td", {}, fmt(e.severity)),
    el("td", {}, e.reason),
    el("td", {}, e.user || ""))));
}

async function assetPage() {
  const name = decodeURIComponent(location.pathname.split("/").pop());
  $("asset-name").textContent = name;
  const link = $("download-link");
  const setLinkHref = () => {
    const m = Math.min(120, Math.max(1, Number($("minutes").value) || 10));
    link.href = `/api/assets/${encodeURIComponent(name)}/recording.mcap?minutes=${m}`;
    link.setAttribute("download", `${name}-last-${m}min.mcap`);
  };
  $("minutes").addEventListener("input", setLinkHref);
  $("download").addEventListener("submit", (e) => e.preventDefault());
  setLinkHref();
  let current = null;
  const r = await fetch(`/api/assets/${encodeURIComponent(name)}`);
  if (r.ok) { current = await r.json(); renderAsset(current, Date.now() * 1e6); }
  else $("summary").textContent = `No data for ${name} yet.`;
  live(name, (u) => {
    if (!u.asset) return;
    // Updates without a new window carry no view: keep the one drawn.
    if (!u.asset.view && current) u.asset.view = current.view;
    current = u.asset;
    renderAsset(current, u.fleet.now_ns);
  });
}

(page === "fleet" ? fleetPage : assetPage)().catch((e) => {
  $("link").textContent = `error: ${e.message}`;
});

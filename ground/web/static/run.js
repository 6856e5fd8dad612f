// The run's page: its summary (summary.json), plots of what the link carried (the station's own
// records), and its recordings opened in rerun's web viewer beside them (/review, in a frame).
"use strict";
const SVG = "http://www.w3.org/2000/svg";
const PLOT = { w: 460, h: 170, left: 54, right: 10, top: 10, bottom: 28 };

function svg(tag, attrs, text) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

// Series [{name, colour, points: [[x, y]], step}] on shared axes, x the mission time.
function plot(id, series, ylabel) {
  const box = document.getElementById(id);
  box.setAttribute("viewBox", `0 0 ${PLOT.w} ${PLOT.h}`);
  const all = series.flatMap((s) => s.points);
  if (!all.length) { box.replaceChildren(svg("text", { x: PLOT.left, y: 40, class: "axis-label" }, "nothing recorded")); return; }
  const xs = all.map((p) => p[0]), ys = all.map((p) => p[1]);
  const x0 = Math.min(...xs), x1 = Math.max(...xs, x0 + 1e-9), y1 = Math.max(...ys, 1e-9);
  const X = (x) => PLOT.left + (x - x0) / (x1 - x0) * (PLOT.w - PLOT.left - PLOT.right);
  const Y = (y) => PLOT.h - PLOT.bottom - y / y1 * (PLOT.h - PLOT.top - PLOT.bottom);
  const parts = [
    svg("line", { x1: PLOT.left, y1: Y(0), x2: PLOT.w - PLOT.right, y2: Y(0), class: "axis" }),
    svg("line", { x1: PLOT.left, y1: Y(0), x2: PLOT.left, y2: PLOT.top, class: "axis" }),
    svg("text", { x: PLOT.left - 4, y: Y(y1) + 4, "text-anchor": "end", class: "axis-label" }, Number(y1.toPrecision(3))),
    svg("text", { x: PLOT.left - 4, y: Y(0), "text-anchor": "end", class: "axis-label" }, "0"),
    svg("text", { x: PLOT.left, y: PLOT.h - 8, class: "axis-label" }, `t=${fmtT(x0)}`),
    svg("text", { x: PLOT.w - PLOT.right, y: PLOT.h - 8, "text-anchor": "end", class: "axis-label" }, `t=${fmtT(x1)} s`),
    svg("text", { x: (PLOT.left + PLOT.w) / 2, y: PLOT.h - 8, "text-anchor": "middle", class: "axis-label" }, ylabel),
  ];
  series.forEach((s, i) => {
    if (!s.points.length) return;
    if (s.step) {
      let d = `M${X(x0)},${Y(0)}`;
      let last = 0;
      for (const [x, y] of s.points) { d += ` L${X(x)},${Y(last)} L${X(x)},${Y(y)}`; last = y; }
      d += ` L${X(x1)},${Y(last)}`;
      parts.push(svg("path", { d, fill: "none", stroke: s.colour, "stroke-width": 1.6, "data-series": s.name }));
    } else {
      for (const [x, y] of s.points) parts.push(svg("circle", { cx: X(x), cy: Y(y), r: 2, fill: s.colour, "data-series": s.name }));
    }
    parts.push(svg("text", { x: PLOT.left + 8, y: PLOT.top + 12 + 13 * i, fill: s.colour, class: "axis-label" }, s.name));
  });
  box.replaceChildren(...parts);
}

function cumulative(rows) {
  let total = 0;
  return rows.map((r) => [r.t, (total += r.bytes)]);
}

function figure(value) {
  if (typeof value === "number") return Number.isInteger(value) ? String(value) : value.toFixed(3);
  return value === null ? "-" : String(value);
}

function renderSummary(run) {
  const rows = [];
  if (run.summary === null) {
    rows.push(el("tr", {}, el("td", { colspan: 2 }, run.summary_problem)));
  } else {
    for (const [k, v] of Object.entries(run.summary)) {
      if (v === null || typeof v !== "object") rows.push(el("tr", {}, el("td", {}, k), el("td", {}, figure(v))));
    }
    const final = run.summary.final_report;
    for (const [k, v] of Object.entries((final && final.figures) || {})) {
      if (v === null || typeof v !== "object") rows.push(el("tr", {}, el("td", {}, `final report: ${k}`), el("td", {}, figure(v))));
    }
  }
  document.getElementById("summary").replaceChildren(...rows);
}

async function load() {
  const run = await getJSON("/api/run");
  document.getElementById("run-dir").textContent = run.run_dir;
  renderSummary(run);
  const files = document.getElementById("recordings");
  if (run.recordings.length) {
    files.replaceChildren(...run.recordings.map((f) => el("div", {}, `${f.name} (${(f.bytes / 1e6).toFixed(2)} MB)`)));
    document.getElementById("open-recordings").disabled = false;
  } else {
    files.textContent = `no .rrd recordings in ${run.run_dir}`;
  }
  plot("plot-bytes", [
    { name: "up (commands and actions)", colour: "#f0c040", points: cumulative(run.up), step: true },
    { name: "down (messages)", colour: "#33b5ff", points: cumulative(run.down), step: true },
  ], "bytes / mission time");
  plot("plot-age", [{ name: "age on arrival", colour: "#e060e0", points: run.down.map((r) => [r.t, r.age]) }],
       "seconds / mission time");
}

document.getElementById("open-recordings").addEventListener("click", () => {
  const frame = document.getElementById("viewer");
  frame.src = "/review";
  frame.hidden = false;
  document.getElementById("viewer-note").hidden = true;
});

load().catch((e) => show(e.message, "error"));

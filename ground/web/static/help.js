// One help request: its picture with the templates drawn, the answers as controls, an adjust by
// nudging (previewed on the picture before sending) and a place by clicking (the proposed pose
// drawn before sending). The geometry is the station's (POST .../preview and .../click).
"use strict";
const hid = decodeURIComponent(location.pathname.split("/").pop());
const AXES = [["dx", "m", "x: out of its front"], ["dy", "m", "y: its left-right"], ["dz", "m", "z: its up"],
  ["droll", "deg", "about its x"], ["dpitch", "deg", "about its y"], ["dyaw", "deg", "about its z"]];
const canvas = document.getElementById("snap");
const ctx = canvas.getContext("2d");
const image = new Image();
let req = null;
let moved = null; // outline of the nudged template
let proposal = null; // {object, position, rpy_deg, outline}
window.r2 = { drawn: null };  // wall time the picture was first drawn with its overlay (benchmark)

function draw() {
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  if (image.complete && image.naturalWidth) ctx.drawImage(image, 0, 0, canvas.width, canvas.height);
  else { ctx.fillStyle = "#222"; ctx.fillRect(0, 0, canvas.width, canvas.height); }
  const lines = (polys, colour, width) => {
    ctx.strokeStyle = colour; ctx.lineWidth = width;
    for (const p of polys) { ctx.beginPath(); p.forEach(([u, v], i) => (i ? ctx.lineTo(u, v) : ctx.moveTo(u, v))); ctx.stroke(); }
  };
  for (const t of req.templates) lines(t.outline, "#33d6ff", 1.5);
  if (moved) lines(moved, "#ffd23f", 2);
  if (proposal) lines(proposal.outline, "#ff4fd8", 2);
}

// The request's state: whether it is still answerable (the controls follow it).
function renderStatus() {
  document.getElementById("title").textContent = `Help request ${req.id}`;
  const status = document.getElementById("status");
  status.textContent = req.pending ? "pending" : (req.answers.map((a) => `${a.name} ${a.id} ${a.status}`).join(", ") || "closed (the mission ended)");
  // an answered request offers nothing more (a page loaded before the answer is refused by the station)
  document.getElementById("adjust-send").disabled = !req.pending;
  document.getElementById("place-send").disabled = !req.pending || proposal === null;
  for (const b of document.querySelectorAll("#answers button")) b.disabled = !req.pending;
}

function renderRequest() {
  const tried = req.tried.map((t) => (typeof t === "object" ? JSON.stringify(t) : String(t)));
  document.getElementById("request").replaceChildren(
    el("div", {}, el("b", {}, "step "), req.element),
    el("div", {}, el("b", {}, "reason "), req.reason),
    el("div", {}, el("b", {}, "asked "), `t=${fmtT(req.t)}, reached the ground t=${fmtT(req.received)}`),
    el("div", {}, el("b", {}, "tried")), el("pre", {}, tried.join("\n") || "-"),
    el("div", {}, el("b", {}, "estimates used")), el("pre", {}, JSON.stringify(req.estimates, null, 1)),
    el("div", {}, el("b", {}, "camera "), req.view ? `${req.view.camera} ${req.view.size.join("x")}` : "no picture"));
  const answers = document.getElementById("answers");
  const offered = new Set(req.responses);
  const controls = ["retry", "skip", "resume", "reset", "abort"].filter((a) => offered.has(a) || (a === "resume" && offered.has("retry")));
  answers.replaceChildren(...controls.map((a) => el("button", { class: a === "abort" ? "danger" : "", id: "answer-" + a,
    onclick: () => answer(a) }, a)));
  const placed = req.templates.filter((t) => t.placed);
  document.getElementById("adjust-panel").hidden = !offered.has("adjust") || !placed.length;
  document.getElementById("place-panel").hidden = !offered.has("place") || !req.templates.length;
  // the object the robot asks about first (the one whose estimate it used), then the others
  const asked = (names) => names.sort((a, b) => (b in req.estimates) - (a in req.estimates));
  fill(document.getElementById("adjust-object"), asked(placed.map((t) => t.object)));
  fill(document.getElementById("place-object"), asked(req.templates.filter((t) => !t.placed).map((t) => t.object)
    .concat(req.templates.filter((t) => t.placed).map((t) => t.object))));
  document.getElementById("limits").textContent =
    `limits: ${(req.limits.offset_m * 100).toFixed(0)} cm of move, ${req.limits.rotation_deg} deg of turn`;
  buildAxes();
  renderStatus();
}

function fill(select, names) {
  const keep = select.value;
  select.replaceChildren(...names.map((n) => el("option", { value: n }, n)));
  if (names.includes(keep)) select.value = keep;
}

function template(obj) { return req.templates.find((t) => t.object === obj); }

function buildAxes() {
  const t = template(document.getElementById("adjust-object").value);
  const box = document.getElementById("axes");
  box.replaceChildren(...AXES.map(([name, unit, help], i) => {
    const limit = unit === "m" ? req.limits.offset_m : req.limits.rotation_deg;
    const step = unit === "m" ? 0.005 : 1;
    const num = el("input", { type: "number", id: "nudge-" + name, step: String(step), min: String(-limit),
      max: String(limit), value: t ? String(t.nudge[i]) : "0", title: `${help}, ${unit}, within +-${limit}` });
    num.addEventListener("input", previewSoon);
    const bump = (d) => { num.value = String(Math.round((Number(num.value) + d) * 1e4) / 1e4); previewSoon(); };
    return el("div", { class: "axis" }, el("span", { title: help }, `${name}`),
      el("button", { onclick: () => bump(-step), id: `nudge-${name}-minus` }, "\u2212"), num,
      el("button", { onclick: () => bump(step), id: `nudge-${name}-plus` }, "+"),
      el("span", { class: "limits" }, `${unit}, \u00b1${limit}`));
  }));
  moved = null;
  draw();
}

function nudge() { return AXES.map(([name]) => Number(document.getElementById("nudge-" + name).value)); }

let timer = null;
function previewSoon() { clearTimeout(timer); timer = setTimeout(preview, 120); }

async function preview() {
  const obj = document.getElementById("adjust-object").value;
  const values = nudge();
  if (values.some((v) => !Number.isFinite(v))) { show("every nudge must be a number", "error"); return null; }
  try {
    const r = await postJSON(`/api/help/${encodeURIComponent(hid)}/preview`, { object: obj, nudge: values });
    moved = r.outline;
    document.getElementById("adjust-offset").textContent =
      `sent as the offset in odom: dx ${r.offset[0]} dy ${r.offset[1]} dz ${r.offset[2]} m, droll ${r.offset[3]} dpitch ${r.offset[4]} dyaw ${r.offset[5]} deg`;
    draw();
    return r;
  } catch (e) { moved = null; draw(); show(`nudge refused: ${e.message}`, "error"); return null; }
}

async function send(action, extra) {
  try {
    const r = await postJSON("/api/act", { action, request: hid, mission: req.mark.mission, ...extra });
    follow(r.id, action).then(load);
    await load();
  } catch (e) {
    show(`${action} refused, nothing was sent: ${e.message}`, "error");
    await refresh();  // what the station knows now (answered meanwhile, the mission ended); the form stays
  }
}

function answer(action) { send(action, {}); }

document.getElementById("adjust-object").onchange = buildAxes;
document.getElementById("adjust-reset").onclick = () => { buildAxes(); for (const [n] of AXES) document.getElementById("nudge-" + n).value = "0"; preview(); };
document.getElementById("adjust-send").onclick = () =>
  send("adjust", { object: document.getElementById("adjust-object").value, nudge: nudge() });

canvas.addEventListener("click", async (ev) => {
  if (document.getElementById("place-panel").hidden) return;
  const box = canvas.getBoundingClientRect();
  const u = ((ev.clientX - box.left) * canvas.width) / box.width;
  const v = ((ev.clientY - box.top) * canvas.height) / box.height;
  const obj = document.getElementById("place-object").value;
  try {
    const r = await postJSON(`/api/help/${encodeURIComponent(hid)}/click`, { object: obj, pixel: [u, v] });
    proposal = { object: obj, ...r };
    document.getElementById("place-pose").textContent =
      `${obj} at (${r.position.join(", ")}) m, rpy (${r.rpy_deg.join(", ")}) deg, on ${r.surface}`;
    document.getElementById("place-send").disabled = !req.pending;
  } catch (e) {
    proposal = null;
    document.getElementById("place-send").disabled = true;
    show(`click refused: ${e.message}`, "error");
  }
  draw();
});
document.getElementById("place-send").onclick = () => {
  if (proposal) send("place", { object: proposal.object, position: proposal.position, rpy_deg: proposal.rpy_deg });
};

async function refresh() {
  try { req = await getJSON(`/api/help/${encodeURIComponent(hid)}`); } catch (e) { return; }
  renderStatus();
}

async function load() {
  try { req = await getJSON(`/api/help/${encodeURIComponent(hid)}`); } catch (e) { show(e.message, "error"); return; }
  renderRequest();
}

(async () => {
  await load();
  if (!req) return;
  if (req.has_image) {
    image.onload = () => { draw(); window.r2.drawn = Date.now() / 1000; };
    image.src = `/api/help/${encodeURIComponent(hid)}/snapshot.jpg`;
  } else { draw(); window.r2.drawn = Date.now() / 1000; }
})();

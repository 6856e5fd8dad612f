// The mission page: the state pushed by /api/stream drawn as it comes; the controls are
// signed actions through the station's console (POST /api/act).
"use strict";
let state = null;
window.r2 = { renders: [] };  // [{row, wall}] when each downlink row was first drawn (benchmark)

function renderTree(tree) {
  const box = document.getElementById("tree");
  if (!tree.nodes.length) { box.textContent = "no tree has come down yet"; return; }
  box.replaceChildren(...tree.nodes.map((n) => el("div",
    { class: `node s-${n.state}` + (n.step ? " step" : ""), "data-path": n.path, "data-state": n.state,
      style: `padding-left:${6 + 16 * n.depth}px` },
    el("span", {}, n.name), " ", el("span", { class: "type" }, `(${n.type})`),
    el("span", { class: "state" }, n.state.replace("_", " ")))));
}

function row(label, value) { return el("tr", {}, el("td", {}, label), el("td", {}, value)); }

function renderLink(l) {
  const pct = (p) => (p === null || p === undefined ? "-" : (100 * p).toFixed(1) + " %");
  const s = (v) => (v === null || v === undefined ? "-" : `${Number(v).toFixed(2)} s`);
  let contact = l.in_outage ? "OUTAGE: nothing heard from flight, probing" : "link up";
  if (l.gap) contact += l.gap.in_gap ? `; planned loss of signal until t=${fmtT(l.gap.contact_at)}`
    : `; next planned loss of signal at t=${fmtT(l.gap.gap_at)}`;
  document.getElementById("link").replaceChildren(
    row("profile", l.profile || "-"),
    row("one-way delay (up / down)", `${s(l.delay_up_s)} / ${s(l.delay_down_s)}`),
    row("round trip measured", s(l.rtt_measured_s)),
    row("loss measured (up / down)", `${pct(l.loss_up)} / ${pct(l.loss_down)}`),
    row("contact", contact),
    row("bundles in flight", l.in_flight ?? "-"),
    row("an answer sent now arrives", `t=${fmtT(l.answer_at)} (in ${s(l.answer_in_s)})`),
    row("bytes up / down", `${l.bytes_up ?? "-"} / ${l.bytes_down ?? "-"}`),
  );
  document.getElementById("clock").textContent = `mission time t=${fmtT(l.now)}`;
}

function renderHelp(help) {
  const box = document.getElementById("help");
  if (!help.length) { box.textContent = "none"; return; }
  box.replaceChildren(...help.slice().reverse().map((h) => el("div", { class: "help-item" + (h.pending ? "" : " closed") },
    el("a", { href: "/help/" + encodeURIComponent(h.id) }, `${h.id}`), ` at ${h.element}: ${h.reason} `,
    el("span", { class: "pill" }, h.pending ? "pending" : (h.answers.map((a) => `${a.name} ${a.status}`).join(", ") || "closed")))));
}

function renderTimeline(items) {
  const box = document.getElementById("timeline");
  box.replaceChildren(...items.slice().reverse().map((e) => el("div", { class: "k-" + e.kind },
    el("span", { class: "t" }, "t=" + fmtT(e.t)), e.text)));
}

let askedTree = false;
async function askTree() {
  try {
    const r = await postJSON("/api/tree", {});
    if (!r.already) follow(r.id, "asked flight for the block tree (one round trip):");
  } catch (e) { show(`asking for the tree refused: ${e.message}`, "error"); }
}

function render(s) {
  const first = state === null || s.last_row !== state.last_row;
  state = s;
  renderTree(s.tree);
  document.getElementById("autonomy").textContent = s.tree.autonomy || "-";
  renderLink(s.link);
  renderHelp(s.help);
  renderTimeline(s.timeline);
  const ended = document.getElementById("ended");
  ended.hidden = !s.mark.ended;
  ended.textContent = s.mark.ended ? `mission ended: ${s.mark.outcome}` : "";
  document.getElementById("ask-tree").hidden = !s.tree.needs_snapshot;
  // the flight sends its tree when asked: ask once when reports come but no tree has
  if (s.tree.needs_snapshot && s.last_row > 0 && !s.mark.ended && !askedTree) { askedTree = true; askTree(); }
  if (first) window.r2.renders.push({ row: s.last_row, wall: Date.now() / 1000 });
}

async function act(action, extra = {}) {
  if (state === null) { show("nothing has come from the station yet", "error"); return; }
  try {
    const r = await postJSON("/api/act", { action, mission: state.mark.mission, ...extra });
    follow(r.id, action);
  } catch (e) { show(`${action} refused: ${e.message}`, "error"); }
}

document.getElementById("ask-tree").onclick = askTree;
document.getElementById("pause").onclick = () => act("pause");
document.getElementById("resume").onclick = () => act("resume");
document.getElementById("abort").onclick = () => { if (confirm("Abort the mission? The robot stops safely.")) act("abort"); };
document.getElementById("set-level").onclick = () => act("autonomy", { level: document.getElementById("level").value });

const source = new EventSource("/api/stream");
source.onmessage = (ev) => render(JSON.parse(ev.data));
source.addEventListener("expired", (ev) => { source.close(); loginLost(JSON.parse(ev.data)); });
source.onerror = () => {
  if (source.readyState === EventSource.CLOSED) getJSON("/api/session").then(() => show("lost the station's stream: reload", "error"), () => {});
};

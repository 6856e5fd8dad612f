// The Block editor: elements of the flight's library as nodes with their params as typed
// fields, subscriptions as edges, laid out in layers from the Block's start. Every change is
// checked by the station (the check of `ground procedure check`); its problems are drawn on
// the node and the field they name. Saving and sending are POSTs the station refuses while a
// problem stands. A built-in mission opens read-only as an example. The Block's own parameters are
// declared beside the library; an element's field takes one as "$name" (offered in its list).
"use strict";
let lib = null;                                // {elements, missions, examples}
const own = { params: {}, children: {}, subscriptions: [] };  // the Block being composed; values as typed text
let shown = own;                               // own, or an example (read-only)
let checkTimer = null;
window.r2 = { checks: 0 };                     // checks answered (the test waits on it)

const isOwn = () => shown === own;
const SELF = "self";

function paramHint(p) {
  let h = p.type;
  if (p.range) h += ` [${p.range[0]}, ${p.range[1]}]`;
  if (p.choices) h += ` one of ${p.choices.join(", ")}`;
  if (p.default !== undefined) h += ` = ${JSON.stringify(p.default)}`;
  if (p.required) h += " (required)";
  return h + (p.doc ? ` - ${p.doc}` : "");
}

function asText(v) { return typeof v === "string" ? v : JSON.stringify(v); }

// ---------------------------------------------------------------- the nodes
function field(path, label, input, hint) {
  return el("div", { class: "field", "data-field": path }, el("label", {}, label), input,
    el("span", { class: "hint" }, hint), el("div", { class: "issue" }));
}

function paramInput(name, pname, spec, value) {
  let input;
  if (spec && (spec.choices || spec.type === "bool")) {
    input = el("select", {}, el("option", { value: "" }, "(default)"),
      ...(spec.choices || ["true", "false"]).map((c) => el("option", { value: asText(c) }, asText(c))));
    if (isOwn()) input.append(...Object.keys(own.params).map((p) => el("option", { value: "$" + p }, "$" + p)));
  } else {
    // text, not a number input: a field may name a Block parameter ("$name", from the list)
    const numeric = spec && (spec.type === "float" || spec.type === "int");
    input = el("input", { type: "text", list: "block-refs", ...(numeric ? { inputmode: "decimal" } : {}) });
    if (spec && spec.default !== undefined) input.placeholder = asText(spec.default);
  }
  input.name = pname;
  input.value = value === undefined ? "" : asText(value);
  if (!isOwn()) { input.disabled = true; return input; }
  input.addEventListener("input", () => {
    const params = own.children[name].params;
    if (input.value === "") delete params[pname]; else params[pname] = input.value;
    scheduleCheck();
  });
  return input;
}

function nodeCard(name, child) {
  const info = lib.elements[child.type];
  const card = el("div", { class: "enode", "data-node": name },
    el("div", { class: "title" }, name, " ", el("span", { class: "type" }, `(${child.type})`)),
    el("div", { class: "issue" }));
  if (isOwn()) {
    card.firstChild.append(el("button", { title: "remove", onclick: () => removeElement(name) }, "x"));
  }
  if (typeof child.params === "string") {  // an example's "$param": a dict handed down whole
    card.append(field(`children.${name}.params`, "params", el("input", { value: child.params, disabled: "" }), "dict"));
  } else {
    const specs = info ? info.params : {};
    const names = [...new Set([...Object.keys(specs), ...Object.keys(child.params || {})])];
    for (const p of names) {
      card.append(field(`children.${name}.params.${p}`, p, paramInput(name, p, specs[p], (child.params || {})[p]),
        specs[p] ? paramHint(specs[p]) : "not a parameter of " + child.type));
    }
  }
  const timeout = el("input", { type: "number", step: "any", min: "0", placeholder: "none" });
  timeout.value = child.timeout === undefined || child.timeout === null ? "" : child.timeout;
  if (isOwn()) timeout.addEventListener("input", () => { own.children[name].timeout = timeout.value; scheduleCheck(); });
  else timeout.disabled = true;
  card.append(field(`children.${name}.timeout`, "timeout", timeout, "s, fails the element after"));
  return card;
}

// ---------------------------------------------------------------- the layout
function layers(block) {
  // a node's layer: its shortest distance from the Block's start along the subscriptions
  const layer = {};
  let frontier = [SELF];
  for (let d = 1; frontier.length; d++) {
    const next = [];
    for (const s of block.subscriptions) {
      if (frontier.includes(s.source) && s.target !== SELF && block.children[s.target] && layer[s.target] === undefined) {
        layer[s.target] = d; next.push(s.target);
      }
    }
    frontier = next;
  }
  for (const n of Object.keys(block.children)) if (layer[n] === undefined) layer[n] = 1;
  return layer;
}

function drawGraph() {
  const block = shown;
  const graph = document.getElementById("graph");
  const layer = layers(block);
  const last = Math.max(0, ...Object.values(layer)) + 1;
  const cards = { "self-in": el("div", { class: "enode self", "data-node": "self-in" }, "self.start"),
    "self-out": el("div", { class: "enode self", "data-node": "self-out" }, "self: " + (block.outcomes || ["succeeded", "failed"]).join(" | ")) };
  for (const [name, child] of Object.entries(block.children)) cards[name] = nodeCard(name, child);
  const svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
  graph.replaceChildren(svg, ...Object.values(cards));
  const colW = 390, gap = 18, first = 250;  // a column of cards, room between for the edges' labels
  const heights = Array(last + 1).fill(10);
  const pos = {};
  const place = (key, col) => {
    const c = cards[key];
    pos[key] = { x: 10 + (col ? first + (col - 1) * colW : 0), y: heights[col], w: c.offsetWidth, h: c.offsetHeight };
    c.style.left = pos[key].x + "px"; c.style.top = pos[key].y + "px";
    heights[col] += c.offsetHeight + gap;
  };
  place("self-in", 0);
  for (const name of Object.keys(block.children).sort((a, b) => layer[a] - layer[b])) place(name, layer[name]);
  place("self-out", last);
  const width = Math.max(...Object.values(pos).map((p) => p.x + p.w)) + 20;
  const height = Math.max(...heights) + 20;
  svg.setAttribute("width", width); svg.setAttribute("height", height);
  graph.style.height = height + "px";
  const outs = {}, ins = {};  // edges leaving / entering each card so far: each its own height
  block.subscriptions.forEach((s, i) => {
    const from = s.source === SELF ? "self-in" : s.source, to = s.target === SELF ? "self-out" : s.target;
    const a = pos[from], b = pos[to];
    if (!a || !b) return;
    outs[from] = (outs[from] || 0) + 1; ins[to] = (ins[to] || 0) + 1;
    const x1 = a.x + a.w, y1 = a.y + Math.min(a.h - 4, 4 + 14 * outs[from]);
    const x2 = b.x, y2 = b.y + Math.min(b.h - 4, 4 + 14 * ins[to]);
    const bend = Math.max(40, Math.abs(x2 - x1) / 2);
    const path = document.createElementNS(svg.namespaceURI, "path");
    path.setAttribute("d", `M${x1},${y1} C${x1 + bend},${y1} ${x2 - bend},${y2} ${x2},${y2}`);
    path.dataset.sub = i;
    const label = document.createElementNS(svg.namespaceURI, "text");
    label.setAttribute("x", x1 + 6); label.setAttribute("y", y1 - 3);
    label.textContent = `${s.event} -> ${s.handler}` + (s.autonomy ? ` @${s.autonomy}` : "");
    svg.append(path, label);
  });
  drawEdgeList();
}

// ---------------------------------------------------------------- the Block's parameters
function declarationText(name, p) {
  const range = p.range && p.range.some((b) => b !== "" && b !== null && b !== undefined) ? ` [${p.range[0]}, ${p.range[1]}]` : "";
  const dflt = p.default === undefined || p.default === "" ? " (required)" : ` = ${asText(p.default)}`;
  return `$${name}: ${p.type}${range}${dflt}` + (p.doc ? ` - ${p.doc}` : "");
}

function drawParams() {
  const params = shown.params || {};
  document.getElementById("block-params").replaceChildren(...Object.entries(params).map(([n, p]) =>
    el("div", { "data-param": n }, declarationText(n, p),
      ...(isOwn() ? [el("button", { title: "remove", onclick: () => { delete own.params[n]; changed(); } }, "x")] : []),
      el("span", { class: "issue" }))));
  document.getElementById("block-refs").replaceChildren(...Object.keys(own.params).map((n) => option("$" + n)));
}

function addParam() {
  const v = (id) => document.getElementById(id).value.trim();
  const name = v("param-name");
  if (!/^[A-Za-z_][A-Za-z0-9_]*$/.test(name)) { show("a Block parameter's name is a word of letters, digits and _", "error"); return; }
  if (own.params[name]) { show(`there is a Block parameter ${name} already: remove it first`, "error"); return; }
  own.params[name] = { type: v("param-type"), default: v("param-default"), range: [v("param-low"), v("param-high")],
    doc: v("param-doc") };
  for (const id of ["param-name", "param-default", "param-low", "param-high", "param-doc"]) document.getElementById(id).value = "";
  changed();
}

function drawEdgeList() {
  document.getElementById("edges").replaceChildren(...shown.subscriptions.map((s, i) => el("div", { "data-sub": i },
    `${s.source}.${s.event} -> ${s.target}.${s.handler}` + (s.autonomy ? ` @${s.autonomy}` : ""),
    ...(isOwn() ? [el("button", { title: "remove", onclick: () => { own.subscriptions.splice(i, 1); changed(); } }, "x")] : []),
    el("span", { class: "issue" }))));
}

// ---------------------------------------------------------------- the forms
function option(value, text = value) { return el("option", { value }, text); }

function fillLibrary() {
  const sel = document.getElementById("element-type");
  const kinds = ["task", "block"].map((k) => el("optgroup", { label: k + "s" },
    ...Object.entries(lib.elements).filter(([, e]) => e.kind === k).map(([n]) => option(n))));
  sel.replaceChildren(...kinds);
  sel.onchange = () => { document.getElementById("element-doc").textContent = lib.elements[sel.value].doc; };
  sel.onchange();
  document.getElementById("example").replaceChildren(...lib.examples.map((m) => option(m, `example: ${m}`)));
}

function fillSubscriptionForm() {
  const names = Object.keys(own.children);
  const src = document.getElementById("sub-source"), tgt = document.getElementById("sub-target");
  const keep = (sel, values) => { const v = sel.value; sel.replaceChildren(...values.map((n) => option(n))); if (values.includes(v)) sel.value = v; };
  keep(src, [SELF, ...names]);
  keep(tgt, [...names, SELF]);
  const events = () => keep(document.getElementById("sub-event"),
    src.value === SELF ? ["start"] : lib.elements[own.children[src.value].type]?.emits || []);
  const handlers = () => keep(document.getElementById("sub-handler"),
    tgt.value === SELF ? ["succeeded", "failed"] : lib.elements[own.children[tgt.value].type]?.accepts || []);
  src.onchange = events; tgt.onchange = handlers;
  events(); handlers();
}

function addElement() {
  const type = document.getElementById("element-type").value;
  const input = document.getElementById("element-name");
  let name = input.value.trim() || type;
  if (!input.value.trim()) for (let i = 2; own.children[name]; i++) name = `${type}_${i}`;
  if (own.children[name]) { show(`there is an element ${name} already: name it otherwise`, "error"); return; }
  own.children[name] = { type, params: {} };
  input.value = "";
  changed();
}

function removeElement(name) {
  delete own.children[name];
  own.subscriptions = own.subscriptions.filter((s) => s.source !== name && s.target !== name);
  changed();
}

function addSubscription() {
  const v = (id) => document.getElementById(id).value;
  if (!v("sub-event") || !v("sub-handler")) { show("choose an event and a handler", "error"); return; }
  own.subscriptions.push({ source: v("sub-source"), event: v("sub-event"), target: v("sub-target"),
    handler: v("sub-handler"), autonomy: v("sub-level") || null });
  changed();
}

function changed() { drawParams(); drawGraph(); fillSubscriptionForm(); scheduleCheck(); }

// ---------------------------------------------------------------- the station's check
function request() {
  return { name: document.getElementById("block-name").value.trim(),
    block: { doc: document.getElementById("block-doc").value, params: own.params, children: own.children,
      subscriptions: own.subscriptions } };
}

function scheduleCheck() { clearTimeout(checkTimer); checkTimer = setTimeout(check, 250); }

function drawIssues(issues) {
  document.querySelectorAll("#graph .bad, #edges .bad").forEach((e) => e.classList.remove("bad"));
  document.querySelectorAll("#graph .issue, #edges .issue").forEach((e) => { e.textContent = ""; });
  const general = [];
  for (const i of issues) {
    const m = /^children\.([^.]+)(?:\.(.*))?$/.exec(i.field);
    const sub = /^subscriptions\[(\d+)\]$/.exec(i.field);
    let box = null;
    if (m) {
      const card = document.querySelector(`#graph .enode[data-node="${CSS.escape(m[1])}"]`);
      if (card) {
        card.classList.add("bad");
        const row = card.querySelector(`.field[data-field="${CSS.escape(i.field)}"]`);
        if (row) row.classList.add("bad");
        box = (row || card).querySelector(".issue");
      }
    } else if (sub) {
      const item = document.querySelector(`#edges [data-sub="${sub[1]}"]`);
      const path = document.querySelector(`#graph path[data-sub="${sub[1]}"]`);
      if (path) path.classList.add("bad");
      if (item) { item.classList.add("bad"); box = item.querySelector(".issue"); }
    }
    if (box) box.textContent += (box.textContent ? "; " : " ") + i.message; else general.push(i);
  }
  document.getElementById("issues").replaceChildren(...(issues.length ? issues.map((i) =>
    el("div", { class: general.includes(i) ? "issue" : "" }, `line ${i.line}: ${i.field || "block"}: ${i.message}`)) : ["none"]));
  const status = document.getElementById("check-status");
  status.textContent = issues.length ? `${issues.length} problem${issues.length > 1 ? "s" : ""}` : "no problems";
  status.className = "pill " + (issues.length ? "s-failed" : "s-succeeded");
}

async function check() {
  if (!isOwn()) return;
  try {
    const r = await postJSON("/api/editor/check", request());
    document.getElementById("yaml").textContent = r.yaml;
    drawIssues(r.issues);
  } catch (e) { show(`check refused: ${e.message}`, "error"); }
  window.r2.checks += 1;
}

async function submit(path, what, extra = {}) {
  clearTimeout(checkTimer);
  try {
    const r = await postJSON(path, { ...request(), ...extra });
    return r;
  } catch (e) {
    show(`${what} refused: ${e.message}`, "error");
    check();
  }
}

async function save() {
  const r = await submit("/api/editor/save", "save", { replace: document.getElementById("replace").checked });
  if (r) { document.getElementById("yaml").textContent = r.yaml; show(`saved ${r.path}`, "info"); }
}

async function send() {
  const r = await submit("/api/editor/send", "send");
  if (r) follow(r.id, `procedure ${request().name} (${r.bytes} bytes):`);
}

// ---------------------------------------------------------------- the examples
async function openExample() {
  const name = document.getElementById("example").value;
  if (!name) return;
  try { shown = await getJSON("/api/editor/example/" + encodeURIComponent(name)); } catch (e) { show(`example refused: ${e.message}`, "error"); return; }
  document.getElementById("graph-title").textContent = `example ${name} (read-only, ${shown.file})`;
  document.getElementById("yaml").textContent = shown.text;
  for (const id of ["save", "send", "check", "add-element", "add-sub", "add-param"]) document.getElementById(id).disabled = true;
  document.getElementById("edit-own").hidden = false;
  drawParams();
  drawGraph();
  drawIssues([]);
  document.getElementById("check-status").textContent = "read-only example";
}

function editOwn() {
  shown = own;
  document.getElementById("graph-title").textContent = "Block";
  for (const id of ["save", "send", "check", "add-element", "add-sub", "add-param"]) document.getElementById(id).disabled = false;
  document.getElementById("edit-own").hidden = true;
  changed();
}

async function askLibrary() {
  try { const r = await postJSON("/api/editor/ask-library", {}); follow(r.id, "asked flight for its library:"); }
  catch (e) { show(`asking for the library refused: ${e.message}`, "error"); }
}

async function start() {
  try { lib = await getJSON("/api/editor/library"); } catch (e) {
    show(`${e.message}; reload when it has come down`, "error");
    document.getElementById("ask-library").hidden = false;
    return;
  }
  fillLibrary();
  changed();
}

document.getElementById("add-element").onclick = addElement;
document.getElementById("add-sub").onclick = addSubscription;
document.getElementById("add-param").onclick = addParam;
document.getElementById("check").onclick = check;
document.getElementById("save").onclick = save;
document.getElementById("send").onclick = send;
document.getElementById("open-example").onclick = openExample;
document.getElementById("edit-own").onclick = editOwn;
document.getElementById("ask-library").onclick = askLibrary;
document.getElementById("block-name").addEventListener("input", scheduleCheck);
document.getElementById("block-doc").addEventListener("input", scheduleCheck);
start();

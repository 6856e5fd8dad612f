// Helpers of every page: JSON calls (actions carry the session's CSRF token) and messages.
"use strict";
let csrf = null;

function show(text, kind = "info") {
  const box = document.getElementById("messages");
  const div = document.createElement("div");
  div.className = "msg " + kind;
  div.textContent = text;
  box.prepend(div);
  while (box.children.length > 4) box.lastChild.remove();
  return div;
}

function loginLost(message) {
  const div = show(message + " ", "error");
  const a = document.createElement("a");
  a.href = "/login?next=" + encodeURIComponent(location.pathname);
  a.textContent = "Log in";
  div.appendChild(a);
}

async function getJSON(path) {
  const r = await fetch(path, { credentials: "same-origin", cache: "no-store" });
  const body = await r.json().catch(() => ({ error: `the station answered ${r.status}` }));
  if (!r.ok) {
    if (r.status === 401) loginLost(body.error);
    throw new Error(body.error || `the station answered ${r.status}`);
  }
  return body;
}

async function postJSON(path, body) {
  if (csrf === null) csrf = (await getJSON("/api/session")).csrf;
  const r = await fetch(path, {
    method: "POST", credentials: "same-origin", cache: "no-store",
    headers: { "Content-Type": "application/json", "X-CSRF-Token": csrf },
    body: JSON.stringify(body),
  });
  const answer = await r.json().catch(() => ({ error: `the station answered ${r.status}` }));
  if (!r.ok) {
    if (r.status === 401) loginLost(answer.error);
    throw new Error(answer.error || `the station answered ${r.status}`);
  }
  return answer;
}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v; else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function fmtT(t) { return t === null || t === undefined ? "-" : Number(t).toFixed(1); }

// Follow a sent action to flight's answer, told on the page.
async function follow(cid, what) {
  const note = show(`${what} ${cid} signed and queued`, "info");
  for (let i = 0; i < 600; i++) {
    await new Promise((r) => setTimeout(r, 500));
    let s;
    try { s = await getJSON("/api/command/" + encodeURIComponent(cid)); } catch (e) { return; }
    note.textContent = `${what} ${cid}: ${s.status}` + (s.code ? ` (${s.code} ${s.detail || ""})` : "");
    if (["accepted", "rejected", "expired"].includes(s.status)) {
      note.className = "msg " + (s.status === "accepted" ? "info" : "error");
      return s;
    }
  }
}

// The run's recordings in rerun's web viewer: the viewer's program and the .rrd files both come
// from this station (same origin, behind its login), nothing from elsewhere.
"use strict";
window.r2viewer = { started: false, error: null, recordings: [], handle: null };

const statusLine = document.getElementById("status");

function failed(error) {
  window.r2viewer.error = String(error && error.message ? error.message : error);
  statusLine.textContent = "the viewer could not open the recordings: " + window.r2viewer.error;
}

// The viewer's own account of what it holds (its Viewer Control state), or null before it started.
// (Viewer Control's GetStateResponse, protobuf-encoded: the recordings, the views, the sources still loading).
window.r2viewer.state = () => {
  const handle = window.r2viewer.handle;
  return handle ? Array.from(handle.viewer_state()) : null;
};

async function openRecordings() {
  const r = await fetch("/api/run", { credentials: "same-origin", cache: "no-store" });
  const run = await r.json().catch(() => ({ error: `the station answered ${r.status}` }));
  if (!r.ok) throw new Error(run.error || `the station answered ${r.status}`);
  if (!run.recordings.length) throw new Error(`no .rrd recordings in ${run.run_dir}`);
  if (typeof wasm_bindgen === "undefined") {  // its program did not load: the station says why
    const r = await fetch("/review/files/re_viewer.js", { credentials: "same-origin", cache: "no-store" });
    const why = await r.json().catch(() => ({ error: `the station answered ${r.status}` }));
    throw new Error(why.error || "the viewer's program did not load");
  }
  statusLine.textContent = "loading the viewer's program…";
  await wasm_bindgen({ module_or_path: "/review/files/re_viewer_bg.wasm" });
  const urls = run.recordings.map((f) => location.origin + f.url);
  window.r2viewer.recordings = urls;
  const handle = new wasm_bindgen.WebHandle({
    url: urls, manifest_url: null, render_backend: null, video_decoder: null, hide_welcome_screen: true,
    check_for_updates_on_startup: false, enable_history: false, notebook: false, persist: false,
    fallback_token: null, theme: "dark",
  });
  window.r2viewer.handle = handle;
  await handle.start(document.getElementById("viewer"));
  if (handle.has_panicked()) throw new Error(handle.panic_message());
  statusLine.hidden = true;
  window.r2viewer.started = true;
}

openRecordings().catch(failed);

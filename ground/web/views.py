"""The station's state as the pages show it, read from the station's database through the
:class:`ground.console.Console` the CLI uses: the block tree with its states, the timeline,
the autonomy level, the link's figures, and the help requests with their pictures' geometry."""

from __future__ import annotations

import json
import math
from typing import Any

from ground.console import Console, ConsoleError
from ground.help import HelpInfo
from ground.web.geometry import offset_nudge, outline
from shared.operator_vocabulary import MAX_OFFSET_M, MAX_ROTATION_DEG, AutonomyLevel
from shared.protocol import CameraView, HelpRequest

__all__ = ["mission_state", "help_state", "help_message", "mission_mark", "link_figures"]

_TIMELINE = ("Event", "HelpRequest", "FinalReport", "Rejection", "TreeSnapshot", "malformed", "expired")
_TIMELINE_ROWS = 200
_PLAN_HORIZON_S = 7 * 24 * 3600.0  # how far ahead the next planned gap is looked for


def mission_mark(console: Console) -> dict[str, Any]:
    """Which mission the ground knows of (its latest tree's epoch: the running Block's start, the
    same in every snapshot of it) and whether it ended (a final report after that Block's first
    snapshot came down; a snapshot asked for afterwards does not reopen it)."""
    conn = console.conn
    row = conn.execute("SELECT json_extract(body, '$.epoch') FROM downlink WHERE type='TreeSnapshot' "
                       "ORDER BY id DESC LIMIT 1").fetchone()
    epoch = row[0] if row else None
    first = conn.execute("SELECT MIN(id) FROM downlink WHERE type='TreeSnapshot' AND json_extract(body, '$.epoch') = ?",
                         (epoch,)).fetchone()[0] if row else None
    final = conn.execute("SELECT id, body FROM downlink WHERE type='FinalReport' ORDER BY id DESC LIMIT 1").fetchone()
    ended = final is not None and (first is None or final[0] > first)
    outcome = json.loads(final[1]).get("outcome") if ended else None
    return {"mission": epoch, "ended": ended, "outcome": outcome}


def _tree(console: Console) -> dict[str, Any]:
    mirror = console.tree()
    nodes = []
    steps = mirror.running_steps()
    for path, n in mirror.nodes.items():
        nodes.append({"path": path, "name": n.name, "type": n.type, "kind": n.kind, "depth": n.depth,
                      "state": n.state.name.lower(), "t": round(n.t, 2), "step": path in steps})
    level = AutonomyLevel(mirror.autonomy).label if mirror.epoch is not None and mirror.autonomy <= 3 else None
    return {"nodes": nodes, "autonomy": level, "needs_snapshot": mirror.needs_snapshot}


def _autonomy_set(console: Console, since: float) -> str | None:
    """The level of the latest autonomy action flight accepted after the tree came down."""
    row = console.conn.execute(
        "SELECT json_extract(args, '$.level') FROM commands WHERE kind='action' AND name='autonomy' AND "
        "status='accepted' AND answered_at >= ? ORDER BY answered_at DESC LIMIT 1", (since,)).fetchone()
    return row[0] if row else None


def _timeline(console: Console) -> list[dict[str, Any]]:
    marks = ",".join("?" * len(_TIMELINE))
    rows = console.conn.execute(
        f"SELECT id, type, created, received_at, body FROM downlink WHERE type IN ({marks}) ORDER BY id DESC LIMIT ?",
        (*_TIMELINE, _TIMELINE_ROWS)).fetchall()
    out = []
    for row_id, kind, created, received, body in reversed(rows):
        b = json.loads(body)
        if kind == "Event":
            data = {k: v for k, v in (b.get("data") or {}).items() if k != "jpeg"}
            text = f"{b.get('element') or 'flight'}: {b.get('name')}" + (f" {data}" if data else "")
        elif kind == "HelpRequest":
            text = f"HELP {b.get('id')} at {b.get('element')}: {b.get('reason')}"
        elif kind == "FinalReport":
            text = f"mission ended: {b.get('outcome')}"
        elif kind == "Rejection":
            text = f"flight refused {b.get('command_id') or 'a command'}: {b.get('code')} {b.get('detail')}"
        elif kind == "TreeSnapshot":
            text = f"block tree ({len(b.get('elements') or [])} elements)"
        else:
            text = kind
        out.append({"id": row_id, "kind": kind, "t": round(created, 2), "received": round(received, 2), "text": text})
    for cid, kind, name, args, issued, status, code in console.conn.execute(
            "SELECT id, kind, name, args, issued_at, status, code FROM commands ORDER BY rowid DESC LIMIT 50"):
        out.append({"id": cid, "kind": "sent", "t": round(issued, 2), "received": round(issued, 2),
                    "text": f"operator {kind} {cid} {name} {args}: {status}" + (f" ({code})" if code else "")})
    out.sort(key=lambda e: e["received"])
    return out[-_TIMELINE_ROWS:]


def _next_gap(console: Console, now: float) -> dict[str, Any] | None:
    plan = console.profile.contact_plan if console.profile else None
    if not plan:
        return None
    end = plan.gap_end(now)
    if end is not None:
        return {"in_gap": True, "contact_at": round(end, 2)}
    starts = [s for g in plan.gaps for s, _ in g.occurrences(now, now + _PLAN_HORIZON_S) if s > now]
    return {"in_gap": False, "gap_at": round(min(starts), 2)} if starts else None


def link_figures(console: Console) -> dict[str, Any]:
    """One-way delay, loss, contact, bundles in flight, when an answer sent now arrives, bytes."""
    now = console.clock.now()
    profile = console.profile
    status = console.status()
    delivery = status["delivery"] or {}
    counters = status["link"] or {}
    nominal_up = profile.up.nominal_delay_s if profile else None
    srtt = delivery.get("srtt") if delivery.get("rtt_samples") else None
    up_delay = nominal_up if nominal_up is not None else (srtt / 2 if srtt else 0.0)
    gap = _next_gap(console, now)
    start = gap["contact_at"] if gap and gap.get("in_gap") else now
    down_bytes = console.conn.execute("SELECT COALESCE(SUM(size), 0) FROM downlink").fetchone()[0]
    up_bytes = sum(int(delivery.get(k, 0)) for k in (
        "payload_bytes", "overhead_bytes", "redundancy_bytes", "retransmission_bytes", "ack_bytes",
        "seal_overhead_bytes"))

    def num(v: Any, nd: int = 3) -> float | None:
        return round(float(v), nd) if isinstance(v, (int, float)) and math.isfinite(v) else None

    return {
        "now": round(now, 2), "profile": profile.name if profile else None,
        "delay_up_s": num(nominal_up), "delay_down_s": num(profile.down.nominal_delay_s if profile else None),
        "rtt_measured_s": num(srtt), "loss_up": num(delivery.get("loss_out")), "loss_down": num(delivery.get("loss_in")),
        "in_outage": bool(delivery.get("in_outage")), "gap": gap,
        "in_flight": delivery.get("pending"), "answer_at": round(start + up_delay, 2),
        "answer_in_s": round(start + up_delay - now, 2),
        "bytes_up": up_bytes or counters.get("up", {}).get("bytes_sent"), "bytes_down": down_bytes,
        "emulator": {d: {k: counters[d].get(k) for k in ("bytes_sent", "sent", "dropped", "in_outage")}
                     for d in ("up", "down") if isinstance(counters.get(d), dict)},
        "stats_age_s": num(now - delivery["t"], 1) if isinstance(delivery.get("t"), (int, float)) else None,
    }


def _help_summary(h: HelpInfo) -> dict[str, Any]:
    return {"id": h.id, "element": h.element, "reason": h.reason, "pending": h.pending, "t": round(h.t, 2),
            "received": round(h.received_at, 2), "responses": h.responses,
            "answers": h.answers, "closed_by_final": h.closed_by_final}


def mission_state(console: Console) -> dict[str, Any]:
    tree = _tree(console)
    snap_at = console.conn.execute(
        "SELECT MAX(received_at) FROM downlink WHERE type='TreeSnapshot'").fetchone()[0]
    if snap_at is not None:
        tree["autonomy"] = _autonomy_set(console, snap_at) or tree["autonomy"]
    last = console.conn.execute("SELECT MAX(id) FROM downlink").fetchone()[0] or 0
    return {"tree": tree, "timeline": _timeline(console), "link": link_figures(console),
            "help": [_help_summary(h) for h in console.help_requests(pending_only=False)],
            "mark": mission_mark(console), "last_row": last}


def help_message(console: Console, request_id: str) -> tuple[HelpInfo, HelpRequest]:
    infos = {h.id: h for h in console.help_requests(pending_only=False)}
    if request_id not in infos:
        raise ConsoleError(f"no help request {request_id!r} came down (have {sorted(infos) or 'none'})")
    info = infos[request_id]
    message = console.message(info.row)
    if not isinstance(message, HelpRequest):
        raise ConsoleError(f"downlinked message #{info.row} is no help request")
    return info, message


def help_state(console: Console, request_id: str) -> dict[str, Any]:
    """A help request with what the page draws: each template's outline and its offset as a
    nudge in the object's frame, and the limits of a correction."""
    info, message = help_message(console, request_id)
    view: CameraView | None = message.view
    templates = []
    for tv in (view.templates if view else []):
        templates.append({"object": tv.object, "template": tv.template, "placed": tv.pose is not None,
                          "offset": tv.offset, "nudge": [round(v, 4) for v in offset_nudge(tv)],
                          "outline": outline(view, tv)})
    return {
        **_help_summary(info), "context": info.context, "tried": info.tried, "estimates": info.estimates,
        "has_image": message.jpeg is not None,
        "view": {"camera": view.camera, "size": view.size} if view else None, "templates": templates,
        "limits": {"offset_m": MAX_OFFSET_M, "rotation_deg": MAX_ROTATION_DEG},
        "mark": mission_mark(console),
    }

"""The ground's rerun recording: every kind of message it logs, and the file passes
``rerun rrd verify``; a restarted station never overwrites the recording so far."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from ground.recording import GroundRecorder, recording_path
from shared.protocol import Ack, Event, FinalReport, HelpRequest, Rejection, decode
from shared.states import ElementState as S
from shared.states import element_id
from shared.tree_mirror import encode_change, snapshot_message


def _jpeg() -> bytes:
    import cv2
    import numpy as np

    ok, data = cv2.imencode(".jpg", np.full((48, 64, 3), 128, np.uint8))
    assert ok
    return data.tobytes()


def test_ground_recording_has_every_kind_and_verifies(tmp_path):
    rec = GroundRecorder(tmp_path, "run-42")
    jpeg = _jpeg()
    rec.sent(1.0, "command", "remove-ctb", "op.1", {}, 75)
    rec.received(3.6, Ack("op.1", 2.3), created=2.3, size=17, kind="Ack")
    rec.received(3.7, decode(encode_change(element_id("m"), S.RUNNING, 2.3, 2.3, 0)), created=2.3, size=19,
                 kind="StateReport")  # before any snapshot: logged, not mirrored
    rec.received(3.8, snapshot_message(2.3, 2, 0, [("m", "remove_ctb", "block", 1), ("m.a", "x", "task", 0)], [],
                                       t=2.4), created=2.4, size=80, kind="TreeSnapshot")
    rec.received(5.0, decode(encode_change(element_id("m.a"), S.SUCCEEDED, 3.7, 2.3, 1)), created=3.7, size=19,
                 kind="StateReport")
    rec.received(6.0, HelpRequest("h1", "m.a", "missed", {"estimates": {}}, ["retry"], jpeg, 4.7), created=4.7,
                 size=len(jpeg) + 60, kind="HelpRequest")
    rec.sent(8.0, "action", "retry", "op.2", {"request": "h1"}, 90)
    rec.received(9.0, Rejection("op.9", "replay", "seq used", 7.7), created=7.7, size=30, kind="Rejection")
    rec.received(9.5, Event("", "snapshot", 8.2, {"camera": "head_left", "jpeg": jpeg}), created=8.2, size=900,
                 kind="Event")
    rec.received(10.0, None, created=9.0, size=5, kind="malformed")
    rec.counters(10.5, {"up": {"sent": 3, "bytes_sent": 300}, "down": {"sent": 9, "bytes_sent": 4000, "queued": 0}})
    rec.received(12.0, FinalReport("succeeded", 10.7, {"help_requests": 1}), created=10.7, size=40, kind="FinalReport")
    rec.close()
    assert rec.path == tmp_path / "ground.rrd"
    exe = Path(sys.executable).with_name("rerun")
    res = subprocess.run([str(exe), "rrd", "verify", str(rec.path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    printed = subprocess.run([str(exe), "rrd", "print", str(rec.path)], capture_output=True, text=True, timeout=120)
    text = printed.stdout
    assert '"run-42"' in text  # the run id is the recording id
    assert "Blueprint" in text and '"r2"' in text and "ViewportBlueprint" in text  # the review layout, one app
    for entity in ("operator/commands", "operator/actions", "link/acks", "link/rejections", "tree/reports",
                   "tree/graph", "help/requests", "help/snapshot", "snapshots/head_left", "downlink/final",
                   "downlink/malformed", "link/up/bytes_sent", "link/down/bytes_sent", "downlink/age_s/StateReport"):
        assert entity in text, entity
    # a second station of the same run writes beside it
    assert recording_path(tmp_path) == tmp_path / "ground-1.rrd"

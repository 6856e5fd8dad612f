"""What the ground believes: only authentic downlink is stored and shown, and a refused copy of
a command never changes what the ground says of the genuine one."""

from __future__ import annotations

import pytest

from ground.records import create_tables
from ground.station import record_downlink
from scenarios.bench._linksim import LinkSim, direction
from shared.bundle import DataBundle, encode_bundle
from shared.delivery import PRIORITY_CONTROL
from shared.link_profile import LinkProfile
from shared.protocol import Ack, FinalReport, HelpRequest, Rejection, encode
from tests.ground.helpers import GroundDB


def test_forged_final_report_and_help_request_are_refused_before_anything_is_stored(tmp_path):
    d = direction(0.0)
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path / "real")
    intruder = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path / "intruder")  # same key id, its own secret
    conn = sim.ground.store.conn
    with sim.ground.store.transaction():
        create_tables(conn)
    forged_final = encode(FinalReport("succeeded", 50.0, {"mode": "full"}))
    forged_help = encode(HelpRequest("h9", "remove_ctb", "unexpected_force", {}, ["abort"], b"", 40.0))
    for seq, payload in ((1, forged_final), (2, forged_help)):
        bundle = encode_bundle(DataBundle("f", 2, seq, 1000.0, 3600, 2, payload))
        sim.ground.receive(bundle)  # plaintext
        sim.ground.receive(intruder.flight.seal.seal(bundle))  # sealed, with the wrong secret
    sim.ground.service()
    final = encode(FinalReport("failed", 60.0, {"mode": "full"}))
    sim.flight.send(final, stream=PRIORITY_CONTROL, priority=PRIORITY_CONTROL)  # the flight's stream per priority
    handler = {"g": lambda row: record_downlink(conn, row)}
    sim.run_until(lambda: conn.execute("SELECT COUNT(*) FROM downlink").fetchone()[0] >= 1, 10.0, handler)
    sim.run_until(lambda: False, 1.0, handler)
    rows = conn.execute("SELECT type, body FROM downlink").fetchall()
    assert len(rows) == 1 and rows[0][0] == "FinalReport" and '"failed"' in rows[0][1]
    assert conn.execute("SELECT COUNT(*) FROM rx_buffer").fetchone()[0] == 0
    stats = sim.ground.stats()
    assert (stats["refused_not_sealed"], stats["refused_forged"]) == (2, 2)


@pytest.mark.parametrize("first", ["accepted", "delivered"])
def test_a_refused_replay_never_changes_the_genuine_commands_status(tmp_path, first):
    db = GroundDB(tmp_path)
    cid = db.console().send("ping")
    db.store.conn.execute("UPDATE commands SET status='delivered' WHERE id=?", (cid,))
    if first == "accepted":
        db.down(Ack(cid, 99.0), stream=2)
    db.down(Rejection(cid, "replay", "sequence 1 already used", 99.5), stream=2)
    assert db.console().command(cid).status == first
    db.down(Rejection(cid, "expired", "a late copy", 99.6), stream=2)
    assert db.console().command(cid).status == ("accepted" if first == "accepted" else "rejected")
    kinds = [r["body"]["code"] for r in db.console().downlink(kind="Rejection")]
    assert kinds == ["replay", "expired"]  # recorded all the same

"""``ground web`` in a real browser (Debian's headless Chromium driven by Playwright): the
station's database fed with a mission that asked for help (the flight's own help requests from
a rendered world with the restraint's marker 2 cm low), served in this process over the real
Console. The pages must show the tree live, draw the robot's templates on the snapshot, send
a nudge and a click as signed actions the board verifies, refuse bad input on the page with
nothing sent, and open a finished run's recordings in rerun's web viewer, served by the station.
Screenshots of each page go to the test's folder."""

from __future__ import annotations

import dataclasses
import json
import urllib.error
import urllib.request
import zlib
from pathlib import Path

import cv2
import mujoco
import numpy as np
import playwright.sync_api as playwright_api
import pytest
import yaml
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

import flight.task_library  # noqa: F401  (the flight's library, for the manifest it sends down)
from flight.task_library import MISSION_FILE
from flight.taskforce import REGISTRY
from flight.taskforce.manifest import library_manifest
from flight.recording import FlightRecorder
from flight.robot.interface import JointState
from flight.robot.sim.model import robot_mjcf
from ground.recording import GroundRecorder
from ground.cli import app as cli
from ground.web import editor
from ground.web.access import AccessError, check_bind
from ground.web.geometry import project, template_pose
from ground.web.views import mission_mark
from shared.auth import Verifier, load_keys
from shared.procedure import check_procedure, parse_procedure
from shared.protocol import Ack, Command, Event, FinalReport, OperatorAction, decode
from shared.states import ElementState as S
from shared.tree_mirror import TreeMirror
from scenarios.bench._help_scene import HelpScene, help_scene, mission_tree
from tests.ground.helpers import GroundDB
from tests.ground.web_station import (CHROMIUM_ARGS, TOKEN, Mission, Served, asking_for_help, chromium, login, lunar,
                                      serve)

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE_RGB = (0x33, 0xD6, 0xFF)  # the page's colour of the robot's templates


@pytest.fixture(scope="module")
def scene() -> HelpScene:
    return help_scene()


@pytest.fixture(scope="module")
def browser():
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def station(tmp_path, scene):
    db = GroundDB(tmp_path, now=90.0)
    lunar(db)
    mission = asking_for_help(db, scene.adjust)
    served = serve(db.run_dir, db.console())
    yield db, mission, served
    served.stop()


def _commands(db: GroundDB) -> list[tuple]:
    return db.store.conn.execute("SELECT id, kind, name, args, payload FROM commands ORDER BY rowid").fetchall()


def _board_accepts(db: GroundDB, payload: bytes) -> OperatorAction:
    """What the flight does first with an uplinked action: decode it and verify its MAC."""
    message = decode(payload)
    assert isinstance(message, OperatorAction)
    Verifier(load_keys(db.keys)).verify(message, message.issued_at + 1.0)
    return message


def _canvas_rgb(page, u: float, v: float) -> tuple[int, int, int]:
    return tuple(page.evaluate(
        "([u, v]) => Array.from(document.getElementById('snap').getContext('2d').getImageData(u, v, 1, 1).data)",
        [round(u), round(v)])[:3])


def _marker_px(jpeg: bytes, marker_id: int) -> np.ndarray:
    """The middle of a marker as OpenCV finds it in the snapshot."""
    image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_GRAYSCALE)
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    corners, ids, _ = detector.detectMarkers(image)
    return corners[list(ids.flatten()).index(marker_id)][0].mean(axis=0)


def _marker_in_odom(tv, marker_id: int) -> np.ndarray:  # noqa: ANN001 - a TemplateView
    """Where the template puts a marker's middle (the object dictionary's object_in_marker, inverted)."""
    objects = yaml.safe_load((ROOT / "ops" / "objects.yaml").read_text())["objects"]
    marker = next(m for m in objects[tv.object]["markers"] if m["id"] == marker_id)["object_in_marker"]
    rotation = Rotation.from_euler("xyz", marker["rpy_deg"], degrees=True)
    position, turn = template_pose(tv)
    return position + turn.apply(-rotation.inv().apply(marker["position"]))


def _housing_px(outline: list) -> np.ndarray:
    """The middle of the drawn housing (the template's first shape: its box's 12 edges)."""
    return np.mean([p for poly in outline[:12] for p in poly], axis=0)


def test_the_mission_page_mirrors_the_tree_and_the_link_live(browser, station, scene, tmp_path):
    db, mission, served = station
    page = login(browser, served)
    node = page.locator('[data-path="remove_ctb.press_buckle"]')
    node.wait_for()
    assert node.get_attribute("data-state") == "waiting_operator"
    assert "step" in node.get_attribute("class")  # the running step highlighted
    assert page.locator('[data-path="remove_ctb.approach"]').get_attribute("data-state") == "succeeded"
    assert page.locator(".node").count() == len(mission_tree()[0])  # the whole remove-ctb Block
    assert page.locator("#autonomy").inner_text() == "high"
    link = page.locator("#link").inner_text()
    assert "lunar" in link and "1.28 s / 1.28 s" in link and "1.0 %" in link
    assert "HELP h1" in page.locator("#timeline").inner_text()
    page.screenshot(path=str(tmp_path / "mission.png"))
    # a change that reaches the ground is drawn without a reload
    mission.state("remove_ctb.press_buckle", S.RUNNING, 95.0)
    page.wait_for_function(
        "() => document.querySelector('[data-path=\"remove_ctb.press_buckle\"]').dataset.state === 'running'",
        timeout=5000)


def test_help_shows_the_templates_and_a_nudge_goes_up_signed(browser, station, scene, tmp_path):
    db, mission, served = station
    page = login(browser, served, "/help/h1")
    page.wait_for_function("() => window.r2.drawn !== null")
    info = json.loads(page.evaluate("() => JSON.stringify(req)"))
    assert "tactile search" in page.locator("#request").inner_text()
    restraint = next(t for t in info["templates"] if t["object"] == "restraint")
    # the robot's template is drawn on the picture, where the projection puts it
    u, v = restraint["outline"][0][0]
    assert max(abs(a - b) for a, b in zip(_canvas_rgb(page, u, v), TEMPLATE_RGB)) < 40
    # the drawing agrees with the picture: the bag's marker 7 where the camera saw it
    seen = _marker_px(scene.adjust.jpeg, 7)
    ctb = next(t for t in scene.adjust.view.templates if t.object == "ctb")
    drawn = project(scene.adjust.view, np.asarray([_marker_in_odom(ctb, 7)]))[0][0]
    assert np.linalg.norm(drawn - seen) < 4.0, (drawn, seen)
    # it is 2 cm below the buckle the camera saw: raise it 2 cm in the object's frame
    truth = scene.oracle.object_pose("restraint")
    true_px = project(scene.adjust.view, np.asarray([truth.position]))[0][0]
    before = np.linalg.norm(_housing_px(restraint["outline"]) - true_px)
    page.click("#nudge-dy-plus")  # the object's y is odom's -y: the buckle faces the robot
    page.wait_for_function("() => document.getElementById('adjust-offset').textContent.includes('dy -0.005 dz 0 ')")
    page.click("#nudge-dy-minus")
    for _ in range(4):
        page.click("#nudge-dz-plus")  # 5 mm each
    page.wait_for_function("() => document.getElementById('adjust-offset').textContent.includes('dz 0.02')")
    moved = page.evaluate("() => moved")
    after = np.linalg.norm(_housing_px(moved) - true_px)
    assert before > 5 and after < before / 3, (before, after)  # the redrawn template sits on the buckle
    page.screenshot(path=str(tmp_path / "help-adjust.png"))
    page.click("#adjust-send")
    page.wait_for_function("() => document.getElementById('status').textContent.includes('adjust')")
    (cid, kind, name, args, payload), = _commands(db)
    assert (kind, name, json.loads(args)["request"]) == ("action", "adjust", "h1")
    action = _board_accepts(db, payload)
    tv = next(t for t in scene.adjust.view.templates if t.object == "restraint")
    moved_to = template_pose(tv, [action.params[k] for k in ("dx", "dy", "dz", "droll", "dpitch", "dyaw")])[0]
    assert np.linalg.norm(moved_to - truth.position) < 0.005  # the offset the board gets puts it on the buckle
    # the board accepts, the robot resumes and succeeds: the mission page shows it
    db.down(Ack(cid, 92.0))
    mission.state("remove_ctb.press_buckle", S.RUNNING, 93.0)
    mission.state("remove_ctb.press_buckle", S.SUCCEEDED, 110.0)
    page.goto(served.url + "/")
    page.wait_for_function(
        "() => document.querySelector('[data-path=\"remove_ctb.press_buckle\"]')?.dataset.state === 'succeeded'")
    assert "accepted" in page.locator("#help").inner_text()
    page.screenshot(path=str(tmp_path / "mission-resumed.png"))


def test_place_by_clicking_lands_on_the_object(browser, station, scene, tmp_path):
    db, mission, served = station
    mission.down(scene.place)
    page = login(browser, served, "/help/h2")
    page.wait_for_function("() => window.r2.drawn !== null")
    page.select_option("#place-object", "restraint")
    truth = scene.oracle.object_pose("restraint")
    front = truth.position + Rotation.from_quat([*truth.quaternion[1:], truth.quaternion[0]]).apply([0.015, 0, 0])
    (u, v), = project(scene.place.view, np.asarray([front]))[0]
    box = page.locator("#snap").bounding_box()
    page.mouse.click(box["x"] + u * box["width"] / 640, box["y"] + v * box["height"] / 480)
    page.wait_for_function("() => !document.getElementById('place-send').disabled")
    assert "on ctb" in page.locator("#place-pose").inner_text()
    page.screenshot(path=str(tmp_path / "help-place.png"))
    page.click("#place-send")
    page.wait_for_function("() => document.getElementById('status').textContent.includes('place')")
    (cid, kind, name, args, payload), = _commands(db)
    action = _board_accepts(db, payload)
    assert action.action == "place" and action.request == "h2" and action.params["object"] == "restraint"
    assert np.linalg.norm(np.asarray(action.params["position"]) - truth.position) < 0.01
    assert abs(((action.params["rpy_deg"][2] - 180.0) + 180) % 360 - 180) < 3.0


def _refused(page, text: str) -> None:
    page.wait_for_function("(t) => document.getElementById('messages').textContent.includes(t)", arg=text)


def test_bad_input_is_refused_on_the_page_and_nothing_is_sent(browser, station, scene, tmp_path):
    db, mission, served = station
    mission.down(scene.place)
    page = login(browser, served, "/help/h1")
    page.wait_for_function("() => window.r2.drawn !== null")
    page.fill("#nudge-dz", "0.5")  # metres where centimetres were meant
    page.click("#adjust-send")
    _refused(page, "dz: must be in [-0.1, 0.1] m, got 0.5")
    page.fill("#nudge-dz", "0.08")
    page.fill("#nudge-dy", "0.08")  # each axis within, the whole move not
    page.click("#adjust-send")
    _refused(page, "cm long, beyond the 10 cm")
    # a request whose camera looked up over the rack: a click there meets no known surface
    view = scene.place.view
    mission.down(dataclasses.replace(scene.place, id="h3", view=view._replace(pose=[*view.pose[:3], 1.0, 0, 0, 0])))
    page.goto(served.url + "/help/h3")
    page.wait_for_function("() => window.r2.drawn !== null")
    box = page.locator("#snap").bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    _refused(page, "hits no known surface")
    assert page.locator("#place-send").is_disabled()
    # a page of the mission before: the station has the tree of a new one since (the same
    # Block's tree sent again when asked is no new mission)
    page.goto(served.url + "/help/h2")
    page.wait_for_function("() => window.r2.drawn !== null")
    mission.snapshot()
    assert mission_mark(db.console())["mission"] == page.evaluate("() => req.mark.mission")
    mission.snapshot(epoch=200.0)
    page.click("#answer-retry")
    _refused(page, "the page shows an earlier mission")
    assert _commands(db) == []
    # an answered request: answered from the CLI while the page was open, the page's retry is refused
    page.goto(served.url + "/help/h1")
    page.wait_for_function("() => window.r2.drawn !== null")
    served.console.retry(request="h1")
    page.click("#answer-retry")
    _refused(page, "no longer pending")
    page.wait_for_function("() => document.getElementById('answer-skip').disabled")  # told, it offers nothing more
    page.screenshot(path=str(tmp_path / "help-refused.png"))
    # a page left open while the mission ended
    page.goto(served.url + "/")
    page.locator('[data-path="remove_ctb"]').wait_for()
    mission.down(FinalReport("succeeded", 120.0, {}))
    page.wait_for_function("() => !document.getElementById('ended').hidden")
    mission.snapshot(epoch=200.0)  # the ended Block's tree, asked for afterwards: still ended
    page.click("#pause")
    _refused(page, "the mission has ended (succeeded): nothing was sent")
    assert [row[2] for row in _commands(db)] == ["retry"]


def test_the_page_asks_for_the_tree_once_and_an_expired_login_is_refused(browser, tmp_path, scene):
    db = GroundDB(tmp_path, now=90.0)
    Mission(db).state("remove_ctb", S.RUNNING, 10.0)  # reports come, the tree (sent when asked) has not
    hours = [0.0]
    served = serve(db.run_dir, db.console(), session_clock=lambda: hours[0] * 3600.0)
    try:
        page = login(browser, served)
        page.wait_for_function("() => document.getElementById('messages').textContent.includes('block tree')")
        page.reload()
        page.wait_for_function("() => !document.getElementById('ask-tree').hidden")
        (cid, kind, name, args, payload), = _commands(db)  # asked once: the first is still on its way
        assert (kind, name) == ("command", "tree") and decode(payload).mac
        hours[0] += 1.01  # the login's hour is over
        page.click("#pause")
        _refused(page, "the login has expired: log in again")
        assert len(_commands(db)) == 1
    finally:
        served.stop()


def _subscribe(page, source: str, event: str, target: str, handler: str) -> None:
    for sel, value in (("#sub-source", source), ("#sub-event", event), ("#sub-target", target), ("#sub-handler", handler)):
        page.select_option(sel, value)
    page.click("#add-sub")


def test_the_editor_builds_a_block_checks_it_on_the_field_saves_and_sends_it(browser, tmp_path):
    db = GroundDB(tmp_path, now=90.0)
    manifest = library_manifest(REGISTRY)
    db.down(Event("", "library", 80.0, {"manifest": manifest.encode(), "missions": ["remove_ctb"]}))
    served = serve(db.run_dir, db.console())
    try:
        page = login(browser, served, "/editor")
        page.wait_for_function("() => window.r2.checks > 0")
        page.select_option("#element-type", "wait")
        page.fill("#element-name", "pause")
        page.click("#add-element")
        _subscribe(page, "self", "start", "pause", "start")
        _subscribe(page, "pause", "done", "self", "succeeded")
        duration = page.locator('[data-field="children.pause.params.duration"]')
        assert "float [0, 86400] = 1" in duration.locator(".hint").inner_text()  # the manifest's type, range, default
        duration.locator("input").fill("100000")  # a day is 86400 s
        page.wait_for_function("() => document.querySelector('[data-field=\"children.pause.params.duration\"]')"
                               ".classList.contains('bad')")
        assert "must be in [0, 86400], got 100000" in duration.locator(".issue").inner_text()
        assert "bad" in page.locator('[data-node="pause"]').get_attribute("class")
        page.screenshot(path=str(tmp_path / "editor-error.png"))
        page.click("#save")
        _refused(page, "1 problem in the block: nothing was saved")
        page.click("#send")
        _refused(page, "1 problem in the block: nothing was sent")
        duration.locator("input").fill("5")
        page.wait_for_function("() => document.getElementById('check-status').textContent === 'no problems'")
        assert "bad" not in duration.get_attribute("class")
        # a parameter of the Block itself, which the element's field names: its default out of its range first
        for field, value in (("#param-name", "pause_s"), ("#param-default", "90"), ("#param-low", "0"),
                             ("#param-high", "60"), ("#param-doc", "how long to pause")):
            page.fill(field, value)
        page.click("#add-param")
        assert page.locator('[data-param="pause_s"]').inner_text().startswith("$pause_s: float [0, 60] = 90")
        page.wait_for_function("() => document.getElementById('check-status').textContent === '1 problem'")
        assert "bad parameter declaration" in page.locator("#issues").inner_text()
        assert "must be in [0, 60], got 90" in page.locator("#issues").inner_text()
        page.locator('[data-param="pause_s"] button').click()
        for field, value in (("#param-name", "pause_s"), ("#param-default", "5"), ("#param-low", "0"),
                             ("#param-high", "60")):
            page.fill(field, value)
        page.click("#add-param")
        duration.locator("input").fill("$pause_s")  # offered in the field's list
        assert page.locator('#block-refs option[value="$pause_s"]').count() == 1
        page.wait_for_function("() => document.getElementById('check-status').textContent === 'no problems'"
                               " && document.getElementById('yaml').textContent.includes('$pause_s')")
        page.fill("#block-name", "../pause")
        page.click("#save")
        _refused(page, "save refused: the procedure's name '../pause' must be a word")
        assert not (tmp_path / "procedures").exists() or not list((tmp_path / "procedures").iterdir())
        page.fill("#block-name", "short_pause")
        page.click("#save")
        page.wait_for_function("() => document.getElementById('messages').textContent.includes('saved ')")
        path = tmp_path / "procedures" / "short_pause.yaml"
        text = path.read_text()
        doc = parse_procedure(text, str(path), "short_pause")
        assert check_procedure(doc, manifest) == []
        assert doc.children["pause"].type == "wait" and doc.children["pause"].params == {"duration": "$pause_s"}
        [pause_s] = doc.params
        assert (pause_s.name, pause_s.type, pause_s.default, pause_s.range) == ("pause_s", float, 5.0, (0.0, 60.0))
        assert [(s.source, s.event, s.target, s.handler) for s in doc.subscriptions] == [
            ("self", "start", "pause", "start"), ("pause", "done", "self", "succeeded")]
        assert _commands(db) == []  # nothing went up while a problem stood
        page.click("#send")
        page.wait_for_function("() => document.getElementById('messages').textContent.includes('procedure short_pause')")
        (cid, kind, name, args, payload), = _commands(db)
        command = decode(payload)
        assert isinstance(command, Command) and command.name == "procedure" and command.args["name"] == "short_pause"
        Verifier(load_keys(db.keys)).verify(command, command.issued_at + 1.0)
        assert zlib.decompress(command.args["data"]).decode() == text  # the saved Block, as the CLI packs it
        # the built-in mission, read-only
        page.click("#open-example")
        press = page.locator('[data-node="press_buckle"]')
        press.wait_for()
        assert press.locator('[data-field="children.press_buckle.params.plan_type"] input').is_disabled()
        assert page.locator("#save").is_disabled() and page.locator("#add-param").is_disabled()
        assert page.locator('[data-param="search_budget_s"]').inner_text().startswith("$search_budget_s: float [10, 600] = 150")
        assert page.locator("#yaml").inner_text().strip() == MISSION_FILE.read_text().strip()
    finally:
        served.stop()


def test_the_editor_writes_only_a_named_file_under_the_run_folder(tmp_path):
    manifest = library_manifest(REGISTRY)
    with pytest.raises(editor.EditorError, match="must be a word"):
        editor.save(tmp_path, "../x", "outcomes: [succeeded]\n", replace=True)
    assert editor.save(tmp_path, "x", "a: 1\n", replace=False).read_text() == "a: 1\n"
    with pytest.raises(editor.EditorError, match="exists: tick 'replace'"):
        editor.save(tmp_path, "x", "a: 2\n", replace=False)
    assert (tmp_path / "procedures" / "x.yaml").read_text() == "a: 1\n"
    run, outside = tmp_path / "run", tmp_path / "elsewhere"
    run.mkdir(), outside.mkdir()
    (run / "procedures").symlink_to(outside)
    with pytest.raises(editor.EditorError, match="leads out of the run folder"):
        editor.save(run, "x", "a: 1\n", replace=True)
    assert list(outside.iterdir()) == []
    with pytest.raises(editor.EditorError, match="subscription must be"):
        editor.compose({"children": {}, "subscriptions": [{"source": "self"}]}, manifest)
    with pytest.raises(editor.EditorError, match="no mission the flight listed"):
        editor.example("../../ops/map", ["remove_ctb"])
    unknown = editor.compose({"children": {"w": {"type": "waitt", "params": {"duration": "5"}}}}, manifest)
    assert [i["field"] for i in editor.check_text(unknown, "b", manifest)] == ["children.w.type"]


def _post(url: str, body: dict, headers: dict[str, str]) -> tuple[int, dict]:
    request = urllib.request.Request(url, json.dumps(body).encode(), {"Content-Type": "application/json", **headers})
    try:
        with urllib.request.urlopen(request, timeout=5) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_actions_need_a_login_a_csrf_token_and_this_origin(station):
    db, mission, served = station
    act = {"action": "pause", "mission": 10.0}
    assert _post(served.url + "/api/act", act, {})[0] == 401
    session = served.sessions.login(TOKEN)
    cookie = {"Cookie": f"r2_session={session.id}"}
    status, body = _post(served.url + "/api/act", act, cookie)
    assert status == 403 and "CSRF" in body["error"]
    status, body = _post(served.url + "/api/act", act, {**cookie, "X-CSRF-Token": session.csrf,
                                                        "Origin": "http://evil.example"})
    assert status == 403 and "another site" in body["error"]
    assert _commands(db) == []
    with pytest.raises(AccessError, match="wrong login token"):
        served.sessions.login("guess")
    # the run's recordings and the viewer's program: only for a login (the .rrd by its session's key)
    for path in ("/run/recordings/0123456789abcdef0123456789abcdef/ground.rrd", "/review/files/re_viewer.js"):
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(served.url + path, timeout=5)
        assert refused.value.code == 401
    key = served.sessions.file_key(session)
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(f"{served.url}/run/recordings/{key}/ground.db", timeout=5)
    assert refused.value.code == 404  # nothing of the run folder but its recordings


def test_ground_web_listens_beyond_loopback_only_with_tls(tmp_path):
    check_bind("127.0.0.1", None, None)
    check_bind("::1", None, None)
    with pytest.raises(AccessError, match="without TLS"):
        check_bind("0.0.0.0", None, None)
    db = GroundDB(tmp_path)
    result = CliRunner().invoke(cli, ["web", "--run-dir", str(tmp_path), "--keys", str(db.keys), "--host", "10.0.0.1"])
    assert result.exit_code == 2 and "refusing to listen on 10.0.0.1 without TLS" in _words(result.output)
    result = CliRunner().invoke(cli, ["web", "--run-dir", str(tmp_path), "--keys", str(db.keys)])
    assert result.exit_code == 2 and "run `ground keys web-token`" in _words(result.output)
    assert CliRunner().invoke(cli, ["keys", "web-token", "--keys", str(db.keys)]).exit_code == 0
    assert (db.keys / "web.token").stat().st_mode & 0o777 == 0o600
    result = CliRunner().invoke(cli, ["keys", "web-token", "--keys", str(db.keys)])
    assert result.exit_code == 2 and "exists" in result.output


def _words(text: str) -> str:
    return " ".join(text.split())  # rich wraps long lines


def _finished_run(db: GroundDB) -> str:
    """A finished run's folder as the harness leaves it: the station's records of the pass, its
    summary, and both recordings written by the project's own recorders (the robot's body posed
    by its encoders, the block tree; the ground's view of the downlink)."""
    mission = Mission(db)
    mission.snapshot()
    for i, step in enumerate(("move_to_rack", "look", "approach", "press_buckle")):
        mission.state(f"remove_ctb.{step}", S.RUNNING, 11.0 + 10 * i)
        mission.state(f"remove_ctb.{step}", S.SUCCEEDED, 19.0 + 10 * i)
    mission.down(FinalReport("succeeded", 60.0, {"compute_s": 4.2}))
    run_id = "web-review"
    rows = db.store.conn.execute("SELECT type, created, received_at, payload FROM downlink ORDER BY id").fetchall()
    model = mujoco.MjModel.from_xml_string(robot_mjcf())
    names = tuple(model.joint(j).name for j in range(model.njnt))
    flight = FlightRecorder(db.run_dir, run_id, model)
    tree = TreeMirror()
    for kind, created, _, payload in rows:  # the block tree as the board had it, each change at its time
        if kind in ("TreeSnapshot", "StateReport"):
            tree.apply(decode(payload))
            flight.block_graph(created, tree.graph())
    for t in np.linspace(10.0, 60.0, 6):  # the right arm raised through the pass
        q = np.zeros(len(names))
        q[names.index("r_joint1")] = -0.3 * (t - 10.0) / 50.0
        flight.robot_state(JointState(names, q, np.zeros_like(q), np.zeros_like(q), float(t)))
    flight.close()
    ground = GroundRecorder(db.run_dir, run_id)
    for kind, created, received, payload in rows:
        ground.received(received, decode(payload) if payload else None, created=created, size=len(payload or b""),
                        kind=kind)
    ground.close()
    (db.run_dir / "summary.json").write_text(json.dumps({
        "run_id": run_id, "mission": "remove-ctb", "link": "lunar", "outcome": "success", "help_requests": 0,
        "sim_time_s": 60.0, "bytes_up": 0, "bytes_down": 1234, "final_report": {"figures": {"compute_s": 4.2}}}))
    return run_id


def _viewer_state(frame) -> bytes:  # noqa: ANN001 - a Playwright Frame
    """The viewer's own account of itself (Viewer Control's GetStateResponse, protobuf: its
    recordings, its views by name, and the data sources still loading, each as plain text)."""
    return bytes(frame.evaluate("() => window.r2viewer.state()") or [])


def test_a_finished_runs_recordings_open_in_the_web_viewer_beside_its_summary(browser, tmp_path):
    db = GroundDB(tmp_path, now=130.0)
    lunar(db)
    run_id = _finished_run(db)
    served = serve(db.run_dir, db.console())
    try:
        page = login(browser, served, "/run", viewport=(1280, 760))  # rerun draws in software here: fewer pixels
        elsewhere, rrd = [], {}
        page.context.on("request", lambda r: None if r.url.startswith(served.url) else elsewhere.append(r.url))
        # the response, not the request's end: the viewer reads a file as a stream and may end
        # the event for its body late or never once it has what it needs
        page.context.on("response", lambda r: rrd.__setitem__(r.url.rsplit("/", 1)[1], r.status)
                        if r.url.endswith(".rrd") else None)
        page.wait_for_function("() => !document.getElementById('open-recordings').disabled")
        summary = page.locator("#summary").inner_text()
        assert "outcome\tsuccess" in summary and "final report: compute_s\t4.200" in summary
        assert page.locator('#plot-bytes path[data-series="down (messages)"]').count() == 1
        assert page.locator('#plot-age circle').count() == len(db.store.conn.execute("SELECT id FROM downlink").fetchall())
        page.click("#open-recordings")
        frame = page.locator("#viewer").element_handle().content_frame()
        frame.wait_for_function("() => window.r2viewer && (window.r2viewer.started || window.r2viewer.error)")
        assert frame.evaluate("() => window.r2viewer.error") is None
        # both files fetched from the station and ingested: no data source is left loading
        frame.wait_for_function("() => !new TextDecoder().decode(new Uint8Array(window.r2viewer.state()))"
                                ".includes('Waiting for data')", polling=500)
        for _ in range(50):  # the requests' events reach this side while it waits on the page
            if len(rrd) == 2:
                break
            page.wait_for_timeout(200)
        assert rrd == {"flight.rrd": 200, "ground.rrd": 200}
        state = _viewer_state(frame)
        assert f"Recording:r2:{run_id}".encode() in state  # flight's and ground's, one recording
        for view in (b"robot, templates and plans", b"block tree", b"help requests and operator actions"):
            assert view in state  # the review blueprint's layout, not rerun's default
        assert elsewhere == []  # nothing fetched from beyond the station (rerun's analytics refused by its CSP)
        page.wait_for_timeout(1000)  # a few frames to draw what came in last
        page.screenshot(path=str(tmp_path / "run-review.png"))
        shot = cv2.imdecode(np.frombuffer(page.locator("#viewer").screenshot(), np.uint8), cv2.IMREAD_COLOR)
        b, g, r = (shot[..., i].astype(int) for i in range(3))
        h, w = b.shape
        left, top = np.zeros_like(b, bool), np.zeros_like(b, bool)
        left[: int(0.58 * h), : int(0.58 * w)] = True  # the 3D view (the blueprint's top left)
        top[: int(0.5 * h), int(0.62 * w):] = True  # the block tree (top right)
        torso = (r > 150) & (g > 120) & (b < 140) & (r - b > 50)  # the robot's torso, shaded from (242, 217, 140)
        succeeded = (g > 120) & (g - r > 40) & (g - b > 30)  # the tree's succeeded steps, labelled in green
        assert (torso & left).sum() > 200, (torso & left).sum()
        assert (succeeded & top).sum() > 20, (succeeded & top).sum()
    finally:
        served.stop()

"""``ground web``: the station in a browser, over the station's database and the same
:class:`ground.console.Console` the CLI and the scripted operator use, so an action from a page
is checked, signed and sent exactly as from the command line.

Pages (plain HTML and JavaScript, served from ``ground/web/static``, nothing from elsewhere):
``/`` the mission, ``/help/<id>`` one help request, ``/editor`` the Block editor, ``/run`` the run's review (its
summary, plots and recordings in rerun's web viewer, ``/review``), ``/login``. The JSON API under ``/api``
feeds them; ``/api/stream`` pushes the mission's state as server-sent events when it changes.
Every POST but the login needs the session's CSRF token (header ``X-CSRF-Token``)."""

from __future__ import annotations

import asyncio
import json
import threading
import time
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np
from scipy.spatial.transform import Rotation
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, RedirectResponse, Response, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from ground.actions import OFFSET_AXES, offsets
from ground.console import Console, ConsoleError
from ground.procedures import pack
from ground.web import editor
from ground.web.access import AccessError, Session, Sessions
from ground.web.geometry import GeometryError, Surface, click_place, nudge_offset, outline
from ground.web.review import ViewerAssets, ViewerError, recording_file, run_review
from ground.web.views import help_message, help_state, mission_mark, mission_state
from shared import values
from shared.errors import FieldError
from shared.operator_vocabulary import MAX_OFFSET_M, MAX_ROTATION_DEG, Action

__all__ = ["make_app", "COOKIE"]

STATIC = Path(__file__).resolve().parent / "static"
COOKIE = "r2_session"
_STREAM_POLL_S = 0.1  # how often the stream looks for changes (bounds the page's lag behind the ground)
_STREAM_REFRESH_S = 1.0  # the state is sent again at least this often (the link's figures move with the clock)
# rerun's viewer would fetch from the internet (its usage analytics): the browser lets it reach this station only
_VIEWER_CSP = ("default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; style-src 'self' 'unsafe-inline'; "
               "img-src 'self' data: blob:; worker-src 'self' blob:; connect-src 'self'")
_CONTROLS = {Action.RETRY, Action.SKIP, Action.RESUME, Action.RESET, Action.ABORT, Action.PAUSE}


class Refused(Exception):
    """An action or a request the page made that is refused; nothing was sent."""

    def __init__(self, message: str, status: int = 400, issues: list[dict[str, Any]] | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.issues = issues  # a composed Block's problems, each drawn on its node and field


def _nudge(body: dict[str, Any]) -> list[float]:
    """The nudge of the form (object frame), each axis within the correction's limits."""
    return list(offsets(dict(zip(OFFSET_AXES, values.numbers(body.get("nudge"), "nudge", 6)))).values())


def _offset_within(offset: list[float]) -> None:
    """The flight's own rule (length and angle of the whole offset), told before signing."""
    length = float(np.linalg.norm(offset[:3]))
    angle = float(np.rad2deg(Rotation.from_euler("xyz", offset[3:], degrees=True).magnitude()))
    if length > MAX_OFFSET_M + 1e-9:
        raise Refused(f"the move is {length * 100:.1f} cm long, beyond the {MAX_OFFSET_M * 100:g} cm an adjust may "
                      "move a template (place it instead)")
    if angle > MAX_ROTATION_DEG + 1e-9:
        raise Refused(f"the turn is {angle:.1f} deg, beyond the {MAX_ROTATION_DEG:g} deg an adjust may turn a template")


def make_app(console: Console, sessions: Sessions, surfaces: list[Surface], *, secure_cookie: bool = False,
             viewer: ViewerAssets | None = None) -> Starlette:
    """The web app over one console (its calls serialised by a lock: one SQLite connection).
    The viewer's server (``viewer``, started on first use) stops when the app does."""
    viewer = viewer or ViewerAssets()
    lock = threading.Lock()
    sent = [0]  # actions this app sent (its own writes do not change the database's data_version)

    def locked(fn: Callable[[], Any]) -> Any:
        with lock:
            return fn()

    async def run(fn: Callable[[], Any]) -> Any:
        return await asyncio.to_thread(locked, fn)

    def session_of(request: Request) -> Session:
        try:
            return sessions.get(request.cookies.get(COOKIE))
        except AccessError as exc:
            raise Refused(str(exc), 401) from None

    def check_post(request: Request) -> Session:
        session = session_of(request)
        origin = request.headers.get("origin")
        if origin is not None and origin != f"{request.url.scheme}://{request.url.netloc}":
            raise Refused(f"an action from another site ({origin}) is refused", 403)
        try:
            sessions.check_csrf(session, request.headers.get("x-csrf-token"))
        except AccessError as exc:
            raise Refused(str(exc), 403) from None
        return session

    async def body_of(request: Request) -> dict[str, Any]:
        try:
            body = await request.json()
        except (ValueError, UnicodeDecodeError):
            raise Refused("the request is not JSON") from None
        if not isinstance(body, dict):
            raise Refused("the request is not a JSON object")
        return body

    def api(handler: Callable[..., Any]) -> Callable[[Request], Any]:
        async def endpoint(request: Request) -> Response:
            try:
                return JSONResponse(await handler(request))
            except Refused as exc:
                return JSONResponse({"error": str(exc), "login": exc.status == 401,
                                     **({"issues": exc.issues} if exc.issues is not None else {})},
                                    status_code=exc.status)
            except (ConsoleError, FieldError, GeometryError, editor.EditorError) as exc:
                return JSONResponse({"error": str(exc)}, status_code=400)
        return endpoint

    def page(name: str, headers: dict[str, str] | None = None) -> Callable[[Request], Any]:
        async def endpoint(request: Request) -> Response:
            try:
                session_of(request)
            except Refused:
                return RedirectResponse(f"/login?next={_quote(request.url.path)}", status_code=303)
            return FileResponse(STATIC / name, headers={"Cache-Control": "no-store", **(headers or {})})
        return endpoint

    # ------------------------------------------------------------ login
    async def login_page(request: Request) -> Response:
        return FileResponse(STATIC / "login.html", headers={"Cache-Control": "no-store"})

    async def login(request: Request) -> Response:
        form = await request.form()
        nxt = str(form.get("next") or "/")
        nxt = nxt if nxt.startswith("/") and not nxt.startswith("//") else "/"
        try:
            s = sessions.login(str(form.get("token") or ""))
        except AccessError as exc:
            return RedirectResponse(f"/login?error={_quote(str(exc))}&next={_quote(nxt)}", status_code=303)
        response = RedirectResponse(nxt, status_code=303)
        response.set_cookie(COOKIE, s.id, max_age=int(sessions.lifetime_s), httponly=True, samesite="strict",
                            secure=secure_cookie, path="/")
        return response

    async def logout(request: Request) -> Response:
        check_post(request)
        sessions.logout(request.cookies.get(COOKIE))
        response = JSONResponse({"ok": True})
        response.delete_cookie(COOKIE, path="/")
        return response

    async def session_info(request: Request) -> dict[str, Any]:
        s = session_of(request)
        return {"csrf": s.csrf}

    # ------------------------------------------------------------ reading
    async def mission(request: Request) -> dict[str, Any]:
        session_of(request)
        return await run(lambda: mission_state(console))

    async def stream(request: Request) -> Response:
        sid = request.cookies.get(COOKIE)
        try:
            session_of(request)
        except Refused as exc:
            return JSONResponse({"error": str(exc), "login": True}, status_code=401)

        async def events() -> Any:
            last, seen, computed = None, None, 0.0
            while not await request.is_disconnected():
                try:
                    sessions.get(sid)
                except AccessError as exc:
                    yield f"event: expired\ndata: {json.dumps(str(exc))}\n\n"
                    return
                # the state is read again when the database changed (another connection committed,
                # or this page sent something) and once a second for the clock's figures
                version = (await run(lambda: console.conn.execute("PRAGMA data_version").fetchone()[0]), sent[0])
                now = time.monotonic()
                if version != seen or now - computed >= _STREAM_REFRESH_S:
                    seen, computed = version, now
                    text = json.dumps(await run(lambda: mission_state(console)))
                    if text != last:
                        last = text
                        yield f"data: {text}\n\n"
                await asyncio.sleep(_STREAM_POLL_S)

        return StreamingResponse(events(), media_type="text/event-stream", headers={"Cache-Control": "no-store"})

    async def help_json(request: Request) -> dict[str, Any]:
        session_of(request)
        return await run(lambda: help_state(console, request.path_params["hid"]))

    async def snapshot(request: Request) -> Response:
        try:
            session_of(request)
            _, message = await run(lambda: help_message(console, request.path_params["hid"]))
        except (Refused, ConsoleError) as exc:
            return JSONResponse({"error": str(exc)}, status_code=404)
        if message.jpeg is None:
            return JSONResponse({"error": "this help request came without a picture"}, status_code=404)
        return Response(message.jpeg, media_type="image/jpeg", headers={"Cache-Control": "no-store"})

    def template_of(hid: str, obj: Any) -> tuple[Any, Any]:
        _, message = help_message(console, hid)
        if message.view is None:
            raise Refused(f"help request {hid} came without a camera view: use the CLI's adjust/place")
        tv = next((t for t in message.view.templates if t.object == obj), None)
        if tv is None:
            raise Refused(f"no template of {obj!r} came with help request {hid}")
        return message.view, tv

    async def preview(request: Request) -> dict[str, Any]:
        """The template moved by a nudge, drawn and as the offset that would be sent (nothing is sent)."""
        check_post(request)
        body = await body_of(request)
        nudge = _nudge(body)

        def do() -> dict[str, Any]:
            view, tv = template_of(request.path_params["hid"], body.get("object"))
            offset = nudge_offset(tv, nudge)
            _offset_within(offset)
            return {"offset": [round(v, 4) for v in offset], "outline": outline(view, tv, offset)}
        return await run(do)

    async def click(request: Request) -> dict[str, Any]:
        """The pose a click on the picture proposes for an object, drawn (nothing is sent)."""
        check_post(request)
        body = await body_of(request)
        u, v = values.numbers(body.get("pixel"), "pixel", 2)

        def do() -> dict[str, Any]:
            view, tv = template_of(request.path_params["hid"], body.get("object"))
            placed = click_place(view, tv.object, u, v, surfaces)
            moved = tv._replace(pose=[*placed.position, *_quat(placed.rpy_deg)], offset=[0.0] * 6)
            return {"position": placed.position, "rpy_deg": placed.rpy_deg, "surface": placed.surface,
                    "outline": outline(view, moved)}
        return await run(do)

    # ------------------------------------------------------------ acting
    async def act(request: Request) -> dict[str, Any]:
        check_post(request)
        body = await body_of(request)
        try:
            action = Action(body.get("action"))
        except ValueError:
            raise Refused(f"unknown action {body.get('action')!r}") from None
        hid = body.get("request") or ""
        target = body.get("target") or ""
        if not isinstance(hid, str) or not isinstance(target, str):
            raise Refused("request and target must be text")

        def do() -> dict[str, Any]:
            mark = mission_mark(console)
            seen = body.get("mission")  # None: the page saw no tree yet
            if seen is not None and seen != mark["mission"]:
                raise Refused("the page shows an earlier mission than the station knows: reload it (nothing was sent)")
            if mark["ended"]:
                raise Refused(f"the mission has ended ({mark['outcome']}): nothing was sent")
            if action in _CONTROLS:
                method = getattr(console, action.value)
                cid = method(request=hid) if action == Action.RESET else method(target, request=hid)
            elif action == Action.ADJUST:
                _, tv = template_of(hid, body.get("object"))
                offset = nudge_offset(tv, _nudge(body))
                _offset_within(offset)
                cid = console.adjust(tv.object, request=hid, **dict(zip(OFFSET_AXES, offset)))
            elif action == Action.PLACE:
                cid = console.place(str(body.get("object")), body.get("position"), body.get("rpy_deg"), request=hid)
            else:  # autonomy
                cid = console.autonomy(str(body.get("level")))
            sent[0] += 1
            return {"id": cid, "status": console.command(cid).status}
        return await run(do)

    async def ask_tree(request: Request) -> dict[str, Any]:
        """Ask flight for the block tree (the `tree` command), unless such a request is on its way."""
        check_post(request)

        def do() -> dict[str, Any]:
            pending = [c for c in console.pending() if c.name == "tree"]
            if pending:
                cid = pending[0].id
            else:
                cid = console.request_tree()
                sent[0] += 1
            return {"id": cid, "status": console.command(cid).status, "already": bool(pending)}
        return await run(do)

    # ------------------------------------------------------------ the Block editor
    async def library(request: Request) -> dict[str, Any]:
        session_of(request)
        manifest, missions = await run(lambda: editor.library(console))
        return {"elements": {n: e.to_dict() for n, e in sorted(manifest.elements.items())}, "missions": missions,
                "examples": [m for m in missions if (editor.EXAMPLES / f"{m}.yaml").is_file()]}

    async def example(request: Request) -> dict[str, Any]:
        session_of(request)
        _, missions = await run(lambda: editor.library(console))
        return editor.example(request.path_params["name"], missions)

    async def composed(request: Request, what: str) -> tuple[dict[str, Any], str, str, list[dict[str, Any]]]:
        """The page's request, its Block's name, YAML and problems; if the Block is to be ``what``
        (saved, sent), a refusal naming every problem."""
        check_post(request)
        body = await body_of(request)
        name = editor.procedure_name(body.get("name"))
        manifest, _ = await run(lambda: editor.library(console))
        text = editor.compose(body.get("block"), manifest)
        issues = editor.check_text(text, name, manifest)
        if what and issues:
            raise Refused(f"{len(issues)} problem{'s' * (len(issues) > 1)} in the block: nothing was {what}", 400, issues)
        if what == "sent" and name in manifest.elements:
            raise Refused(f"{name!r} is part of the flight's library: choose another name (nothing was sent)")
        return body, name, text, issues

    async def check_block(request: Request) -> dict[str, Any]:
        _, _, text, issues = await composed(request, "")
        return {"yaml": text, "issues": issues}

    async def save_block(request: Request) -> dict[str, Any]:
        body, name, text, _ = await composed(request, "saved")
        path = await run(lambda: editor.save(console.run_dir, name, text, replace=body.get("replace") is True))
        return {"yaml": text, "path": str(path)}

    async def send_block(request: Request) -> dict[str, Any]:
        """Uplink the Block as a procedure, checked, deflated and signed as `ground procedure send` does."""
        _, name, text, _ = await composed(request, "sent")
        try:
            data = pack(text)
        except ValueError as exc:
            raise Refused(f"{exc} (nothing was sent)") from None

        def do() -> dict[str, Any]:
            cid = console.send("procedure", {"name": name, "data": data})
            sent[0] += 1
            return {"id": cid, "status": console.command(cid).status, "bytes": len(data)}
        return await run(do)

    async def ask_library(request: Request) -> dict[str, Any]:
        check_post(request)

        def do() -> dict[str, Any]:
            cid = console.send("library", {})
            sent[0] += 1
            return {"id": cid, "status": console.command(cid).status}
        return await run(do)

    async def command(request: Request) -> dict[str, Any]:
        session_of(request)
        status = await run(lambda: console.command(request.path_params["cid"]))
        return {f: getattr(status, f) for f in status.__dataclass_fields__}

    # ------------------------------------------------------------ the run's review
    async def run_json(request: Request) -> dict[str, Any]:
        key = sessions.file_key(session_of(request))
        review = await run(lambda: run_review(console))
        for f in review["recordings"]:
            f["url"] = f"/run/recordings/{key}/{_quote(f['name'])}"
        return review

    async def recording(request: Request) -> Response:
        """One of the run's .rrd files, for the web viewer, which fetches without the session's
        cookie: the URL's key (:meth:`Sessions.file_key`) stands for the login."""
        try:
            sessions.by_file_key(request.path_params["key"])
            path = recording_file(Path(console.run_dir), request.path_params["name"])
        except AccessError as exc:
            return JSONResponse({"error": str(exc), "login": True}, status_code=401)
        except ViewerError as exc:
            return JSONResponse({"error": str(exc)}, status_code=404)
        return FileResponse(path, media_type="application/octet-stream", headers={"Cache-Control": "no-store"})

    async def viewer_file(request: Request) -> Response:
        """The web viewer's program (from rerun's own server on loopback, see ground.web.review)."""
        try:
            session_of(request)
            body, media_type = await asyncio.to_thread(viewer.file, request.path_params["name"])
        except Refused as exc:
            return JSONResponse({"error": str(exc), "login": True}, status_code=401)
        except ViewerError as exc:
            return JSONResponse({"error": str(exc)}, status_code=404)
        return Response(body, media_type=media_type, headers={"Cache-Control": "private, max-age=3600"})

    @asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        try:
            yield
        finally:
            await asyncio.to_thread(viewer.stop)

    routes = [
        Route("/", page("mission.html")),
        Route("/run", page("run.html")),
        Route("/review", page("viewer.html", {"Content-Security-Policy": _VIEWER_CSP})),
        Route("/api/run", api(run_json)),
        Route("/run/recordings/{key}/{name}", recording),
        Route("/review/files/{name}", viewer_file),
        Route("/help/{hid}", page("help.html")),
        Route("/editor", page("editor.html")),
        Route("/login", login_page, methods=["GET"]),
        Route("/login", login, methods=["POST"]),
        Route("/api/logout", logout, methods=["POST"]),
        Route("/api/session", api(session_info)),
        Route("/api/mission", api(mission)),
        Route("/api/stream", stream),
        Route("/api/help/{hid}", api(help_json)),
        Route("/api/help/{hid}/snapshot.jpg", snapshot),
        Route("/api/help/{hid}/preview", api(preview), methods=["POST"]),
        Route("/api/help/{hid}/click", api(click), methods=["POST"]),
        Route("/api/act", api(act), methods=["POST"]),
        Route("/api/tree", api(ask_tree), methods=["POST"]),
        Route("/api/command/{cid}", api(command)),
        Route("/api/editor/library", api(library)),
        Route("/api/editor/example/{name}", api(example)),
        Route("/api/editor/check", api(check_block), methods=["POST"]),
        Route("/api/editor/save", api(save_block), methods=["POST"]),
        Route("/api/editor/send", api(send_block), methods=["POST"]),
        Route("/api/editor/ask-library", api(ask_library), methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC)),
    ]
    return Starlette(routes=routes, lifespan=lifespan)


def _quote(text: str) -> str:
    return quote(text, safe="")


def _quat(rpy_deg: list[float]) -> list[float]:
    x, y, z, w = Rotation.from_euler("xyz", rpy_deg, degrees=True).as_quat()
    return [float(w), float(x), float(y), float(z)]

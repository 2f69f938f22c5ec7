"""The field page's web application (Starlette): the page, its state as JSON, live updates as
server-sent events, and answers.

    GET  /             the page (static/index.html, with static/field.css and static/field.js)
    GET  /api/state    everything the page shows (``FieldState.state``)
    GET  /events       server-sent events: ``state`` with the same JSON whenever the run's files change
    POST /api/answer   one answer: {"id", "seed", "action": score | replace | failed | undo, "values", "reason"}

Served beyond 127.0.0.1, every request needs the run's token: ``?token=...`` once (the page then
keeps it in a cookie), else 403. On 127.0.0.1 the Host header must name the loopback (a page of
another site cannot reach it through its own DNS name).
"""

from __future__ import annotations

import asyncio
import json
import secrets
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.middleware import Middleware
from starlette.middleware.gzip import GZipMiddleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from pgrc.field import LOOPBACK
from pgrc.field.state import FieldState, Refused

STATIC = Path(__file__).resolve().parent / "static"
COOKIE = "pgrc_field_token"
#: seconds between looks at the run's files for the live updates, and between keep-alive comments
POLL_S, KEEPALIVE_S = 0.25, 15.0


class TokenGuard:
    """Refuses (403) every request without the token, given as ``?token=`` or in the page's cookie;
    a request with a right ``?token=`` gets the cookie, so the page's own requests carry it."""

    def __init__(self, app: Any, token: str) -> None:
        self.app, self.token = app, token

    def _ok(self, given: str | None) -> bool:
        return given is not None and secrets.compare_digest(given.encode(), self.token.encode())

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        request = Request(scope)
        if self._ok(request.cookies.get(COOKIE)):
            return await self.app(scope, receive, send)
        if not self._ok(request.query_params.get("token")):
            response = PlainTextResponse("403: this page needs its token: open the address pgrc-field printed "
                                         "(…/?token=...)\n", status_code=403)
            return await response(scope, receive, send)

        async def with_cookie(message: Any) -> None:
            if message["type"] == "http.response.start":
                cookie = f"{COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict".encode()
                message = {**message, "headers": [*message.get("headers", []), (b"set-cookie", cookie)]}
            await send(message)

        await self.app(scope, receive, with_cookie)


def create_app(run_dir: Path, token: str | None = None, state: FieldState | None = None) -> Starlette:
    """The page's application for ``run_dir``; ``token``: required of every request (a page served
    beyond 127.0.0.1), None on the loopback (then only loopback Host headers are served)."""
    state = state or FieldState(run_dir)

    async def index(request: Request) -> Response:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def api_state(request: Request) -> Response:
        return JSONResponse(await run_in_threadpool(state.state), headers={"Cache-Control": "no-store"})

    async def events(request: Request) -> Response:
        async def stream() -> Any:
            last, quiet = None, 0.0
            yield "retry: 1000\n\n"  # reconnect within a second of a restarted server
            while not await request.is_disconnected():
                sig = await run_in_threadpool(state.signature)
                if sig != last:
                    data = await run_in_threadpool(state.state)
                    last, quiet = sig, 0.0
                    yield f"event: state\ndata: {json.dumps(data, allow_nan=False)}\n\n"
                elif quiet >= KEEPALIVE_S:
                    quiet = 0.0
                    yield ": still here\n\n"
                await asyncio.sleep(POLL_S)
                quiet += POLL_S

        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"})

    async def api_answer(request: Request) -> Response:
        if request.headers.get("content-type", "").split(";")[0].strip() != "application/json":
            return JSONResponse({"ok": False, "error": "send the answer as application/json"}, 415)
        try:
            body = await request.json()
        except ValueError:
            return JSONResponse({"ok": False, "error": "the answer is not JSON"}, 400)
        try:
            message = await run_in_threadpool(state.answer, body)
        except Refused as exc:
            return JSONResponse({"ok": False, "error": str(exc), "fields": exc.fields}, exc.status)
        return JSONResponse({"ok": True, "message": message, "state": await run_in_threadpool(state.state)})

    routes = [Route("/", index), Route("/api/state", api_state), Route("/events", events),
              Route("/api/answer", api_answer, methods=["POST"]), Mount("/static", StaticFiles(directory=STATIC))]
    middleware = [Middleware(GZipMiddleware, minimum_size=1000)]  # the page, its state; not the event stream
    if not token:
        middleware.insert(0, Middleware(TrustedHostMiddleware, allowed_hosts=list(LOOPBACK)))
    app = Starlette(routes=routes, middleware=middleware)
    return TokenGuard(app, token) if token else app

"""The dashboard's web server: the static page, and a WebSocket that streams frames and takes commands.

aiohttp on its own asyncio loop in a daemon thread, so that it runs beside any ROS executor. Every
``1 / update_rate_hz`` s it takes one frame from the :class:`~drill_twin.dashboard.model.DashboardModel` and sends it
to every open page (a page that is slower than 1 s to take a frame is dropped; it reconnects by itself).

Page -> server messages (JSON): ``{"op": "set", "what": "rotary_speed_rpm" | "wob_kn", "value": number, "id": n}``
and ``{"op": "call", "service": "pause" | "reset", "data": bool, "id": n}``. The server answers each with
``{"type": "reply", "id": n, "ok": bool, "text": str}``. It checks only that the message is well formed; the value
itself is judged by the twin, whose rejections reach the page as events (see dashboard_node).
"""
from __future__ import annotations

import asyncio
import concurrent.futures
import json
import logging
import math
import threading
from importlib import resources
from pathlib import Path
from typing import Any, Callable

from aiohttp import WSMsgType, web

from ..core.errors import DrillTwinError
from .model import DashboardModel

log = logging.getLogger(__name__)

SET_TARGETS = ("rotary_speed_rpm", "wob_kn")
SERVICES = ("pause", "reset")
SEND_TIMEOUT_S = 1.0

#: handler(op, what, value) -> (ok, text) now, or a concurrent Future of (ok, text) for a service call.
CommandHandler = Callable[[str, str, Any], "tuple[bool, str] | concurrent.futures.Future"]


def static_dir() -> Path:
    """The folder of index.html, the script, the style and the vendored libraries (package data)."""
    return Path(str(resources.files(__package__) / "static"))


class DashboardError(DrillTwinError, RuntimeError):
    """The server could not start (address in use, bad host)."""


def parse_request(text: str) -> dict[str, Any]:
    """A page message -> ``{"op", "what"/"service", "value"/"data", "id"}``; raises ValueError saying what is wrong."""
    try:
        req = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON: {exc}") from None
    if not isinstance(req, dict):
        raise ValueError(f"expected an object, got {type(req).__name__}")
    op = req.get("op")
    if op == "set":
        if req.get("what") not in SET_TARGETS:
            raise ValueError(f"what = {req.get('what')!r} is invalid: expected one of {', '.join(SET_TARGETS)}")
        v = req.get("value")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"value = {v!r} is invalid: expected a finite number")
        return {"op": op, "what": req["what"], "value": float(v), "id": req.get("id")}
    if op == "call":
        if req.get("service") not in SERVICES:
            raise ValueError(f"service = {req.get('service')!r} is invalid: expected one of {', '.join(SERVICES)}")
        return {"op": op, "what": req["service"], "value": bool(req.get("data", False)), "id": req.get("id")}
    raise ValueError(f"op = {op!r} is invalid: expected 'set' or 'call'")


class DashboardServer:
    """Serve the page on ``host:port`` (port 0 = any free one; :attr:`port` is the real one once started)."""

    def __init__(self, model: DashboardModel, handler: CommandHandler | None, host: str = "127.0.0.1",
                 port: int = 8080, update_rate_hz: float = 20.0) -> None:
        self.model, self.handler = model, handler
        self.host, self.port, self.period_s = host, port, 1.0 / update_rate_hz
        self.clients: set[web.WebSocketResponse] = set()
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._run, name="dashboard-http", daemon=True)
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._runner: web.AppRunner | None = None
        self._stopping: asyncio.Event | None = None

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"http://{host}:{self.port}/"

    def start(self) -> None:
        """Bind and serve; raises DashboardError (address in use, ...) in the caller's thread."""
        self._thread.start()
        self._ready.wait(10.0)
        if self._error is not None:
            self._thread.join(2.0)
            raise DashboardError(f"cannot serve the dashboard on {self.host}:{self.port}: {self._error}") from None

    def stop(self) -> None:
        """Close every page's WebSocket and the server; returns once the thread ended."""
        if self._thread.is_alive() and self._stopping is not None:
            self._loop.call_soon_threadsafe(self._stopping.set)
            self._thread.join(5.0)

    # -- the server thread ---------------------------------------------------------------------------------------
    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._main())
        except BaseException as exc:  # noqa: BLE001 - reported to start(), or logged once running
            if not self._ready.is_set():
                self._error = exc
                self._ready.set()
            else:
                log.error("dashboard server stopped: %r", exc)
        finally:
            self._loop.close()

    def _app(self) -> web.Application:
        app = web.Application()
        root = static_dir()
        async def index(_request: web.Request) -> web.FileResponse:
            return web.FileResponse(root / "index.html")

        app.router.add_get("/", index)
        app.router.add_get("/ws", self._ws)
        app.router.add_static("/static/", root)
        return app

    async def _main(self) -> None:
        self._stopping = asyncio.Event()
        self._runner = web.AppRunner(self._app(), handle_signals=False, access_log=None)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        self.port = self._runner.addresses[0][1]
        self._ready.set()
        ticker = asyncio.ensure_future(self._broadcast_loop())
        await self._stopping.wait()
        ticker.cancel()
        for ws in list(self.clients):
            await ws.close()
        await self._runner.cleanup()

    async def _broadcast_loop(self) -> None:
        loop = asyncio.get_running_loop()
        next_t = loop.time()
        while True:
            next_t += self.period_s
            await asyncio.sleep(max(0.0, next_t - loop.time()))
            if loop.time() - next_t > 1.0:  # a long stall: do not send a burst of frames
                next_t = loop.time()
            frame = self.model.take_frame()
            if self.clients:
                text = json.dumps(frame, separators=(",", ":"))
                await asyncio.gather(*(self._send(ws, text) for ws in list(self.clients)))

    async def _send(self, ws: web.WebSocketResponse, text: str) -> None:
        try:
            await asyncio.wait_for(ws.send_str(text), SEND_TIMEOUT_S)
        except (asyncio.TimeoutError, ConnectionError, RuntimeError):
            self.clients.discard(ws)
            await ws.close()

    async def _ws(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(request)
        await ws.send_str(json.dumps(self.model.history(), separators=(",", ":")))
        self.clients.add(ws)
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    await ws.send_str(json.dumps(await self._reply(msg.data)))
        finally:
            self.clients.discard(ws)
        return ws

    async def _reply(self, text: str) -> dict[str, Any]:
        req_id = None
        try:
            req = parse_request(text)
            req_id = req["id"]
            if self.handler is None or not self.model.controls:
                raise ValueError("this dashboard is read-only (controls_enabled = false)")
            result = self.handler(req["op"], req["what"], req["value"])
            if isinstance(result, concurrent.futures.Future):
                result = await asyncio.wait_for(asyncio.wrap_future(result), 10.0)
            ok, out = result
        except asyncio.TimeoutError:
            ok, out = False, "no answer from the twin within 10 s"
        except ValueError as exc:
            ok, out = False, str(exc)
        return {"type": "reply", "id": req_id, "ok": bool(ok), "text": str(out)}


__all__ = ["DashboardError", "DashboardServer", "SERVICES", "SET_TARGETS", "parse_request", "static_dir"]

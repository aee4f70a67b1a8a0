"""The console's web app (Starlette on uvicorn): the page, its websocket, and the access guard.

The page is a thin view: it receives the session's state as JSON over ``/ws`` (``push_hz`` times a
second, with the new log entries and load-cell samples) and sends commands that
:meth:`ConsoleSession.command` checks and runs. ``GET /api/state`` returns the same state, ``POST
/api/estop`` stops the robot (for a script or a second screen).

Access (Jupyter's model): bound to 127.0.0.1 by default; bound elsewhere a random token is needed
on every request and websocket (``?token=``, an ``Authorization: token ...`` header, or the cookie
the first request with a valid token sets), else 403. Always: a websocket or POST whose Origin is
another site is refused (a web page in the operator's browser must not reach the board), and on
localhost the Host header must name localhost (DNS rebinding).

Needs the ``featherstar[console]`` extra (starlette, uvicorn, websockets), imported here only.
"""

from __future__ import annotations

import asyncio
import hmac
import http.cookies
import ipaddress
import json
import logging
import math
import secrets
import threading
import urllib.parse
from importlib import resources
from typing import Any, Mapping

from featherstar.console.session import ConsoleSession

log = logging.getLogger(__name__)

COOKIE = "featherstar_console_token"
DEFAULT_HTTP_PORT = 8765
#: State pushes per second to every page.
PUSH_HZ = 20.0
#: Largest page message [characters] and JSON nesting depth parsed; a command is a flat object.
MAX_MESSAGE_CHARS = 65536
MAX_MESSAGE_DEPTH = 8
#: Most digits of an integer in a page message (an id, a slot); more is refused, not parsed.
MAX_INT_DIGITS = 18


def require_web_stack() -> None:
    """ImportError naming the extra when the web stack is missing."""
    missing = []
    for mod in ("starlette", "uvicorn", "websockets"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        raise ImportError(f"the console needs {', '.join(missing)}: pip install 'featherstar[console]'")


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(24)


class Guard:
    """ASGI middleware: token (when set), Origin and Host checks for HTTP and websockets."""

    def __init__(self, app, token: str | None, allowed_hosts: set[str] | None):
        self.app, self.token, self.allowed_hosts = app, token, allowed_hosts

    def _refusal(self, scope) -> str | None:
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        host = headers.get("host", "")
        if self.allowed_hosts is not None and host not in self.allowed_hosts:
            return f"host {host!r} is not this console's"
        origin = headers.get("origin")
        if origin and (scope["type"] == "websocket" or scope.get("method") not in ("GET", "HEAD")):
            parts = urllib.parse.urlsplit(origin)
            if parts.scheme != "http" or parts.netloc != host:   # the console serves http only
                return f"origin {origin!r} is another site"
        if self.token is None:
            return None
        tokens = urllib.parse.parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [])
        if len(tokens) > 1:
            return f"the access token is given {len(tokens)} times in the query; give it once"
        given = tokens[0] if tokens else None
        auth = headers.get("authorization", "")
        if not given and auth.lower().startswith("token "):
            given = auth[6:].strip()
        if not given and "cookie" in headers:
            c = http.cookies.SimpleCookie()
            try:
                c.load(headers["cookie"])
            except http.cookies.CookieError:
                pass
            if COOKIE in c:
                given = c[COOKIE].value
        if not given or not hmac.compare_digest(given.encode(), self.token.encode()):
            return "missing or wrong access token"
        return None

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        why = self._refusal(scope)
        if why is not None:
            log.warning("refused %s %s: %s", scope["type"], scope.get("path"), why)
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            body = f"403 forbidden: {why}\n".encode()
            await send({"type": "http.response.start", "status": 403,
                        "headers": [(b"content-type", b"text/plain; charset=utf-8"),
                                    (b"content-length", str(len(body)).encode())]})
            await send({"type": "http.response.body", "body": body})
            return
        if self.token is not None and scope["type"] == "http":
            async def send_cookie(message):
                if message["type"] == "http.response.start":
                    cookie = f"{COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict"
                    headers = list(message.get("headers", [])) + [(b"set-cookie", cookie.encode())]
                    message = dict(message, headers=headers)
                await send(message)
            return await self.app(scope, receive, send_cookie)
        return await self.app(scope, receive, send)


def create_app(session: ConsoleSession, *, token: str | None = None, allowed_hosts: set[str] | None = None,
               push_hz: float = PUSH_HZ):
    """The ASGI app for ``session``."""
    require_web_stack()
    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.responses import HTMLResponse, JSONResponse, Response
    from starlette.routing import Route, WebSocketRoute
    from starlette.websockets import WebSocket, WebSocketDisconnect

    static = resources.files("featherstar.console") / "static"
    files = {name: (static / name).read_bytes()
             for name in ("index.html", "app.js", "style.css", "plot.js", "mission.js")}
    types = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
             ".css": "text/css; charset=utf-8"}
    interval = 1.0 / push_hz

    async def index(request):
        return HTMLResponse(files["index.html"])

    async def asset(request):
        name = request.path_params["name"]
        if name not in files:
            return Response("not found\n", status_code=404, media_type="text/plain")
        return Response(files[name], media_type=types["." + name.rsplit(".", 1)[-1]],
                        headers={"cache-control": "no-store"})

    async def state(request):
        return JSONResponse(_jsonable(session.snapshot()))

    async def estop(request):
        return JSONResponse(await run_in_threadpool(session.command, "http", {"type": "estop"}))

    async def ws(websocket: WebSocket):
        await websocket.accept()
        client = secrets.token_hex(4)
        send_lock = asyncio.Lock()

        async def send(obj: dict) -> None:
            async with send_lock:
                await websocket.send_text(json.dumps(_jsonable(obj), allow_nan=False))

        async def pusher():
            log_cursor, sample_cursor = 0, 0
            loop = asyncio.get_running_loop()
            next_t = loop.time()
            while True:
                snap = session.snapshot(client)
                entries = session.log_since(log_cursor)
                if entries:
                    log_cursor = entries[-1]["id"]
                samples = session.samples_since(sample_cursor)
                if samples:
                    sample_cursor = samples[-1][0]
                snap["log"] = entries[-300:]
                snap["samples"] = [[s[1], s[2]] for s in samples]
                await send(snap)
                next_t += interval
                await asyncio.sleep(max(0.0, next_t - loop.time()))

        # The page is registered from here on, and removed on every way out: a socket that closes
        # during the hello (a reloaded tab, a flaky network) must not stay behind as a ghost page
        # holding control.
        role = await run_in_threadpool(session.connect, client)
        task = None
        try:
            await send({"type": "hello", "client": client, "role": role, "layout": session.layout,
                        "port": session.url, "push_hz": push_hz, "page_timeout_s": session.page_timeout,
                        "limits": _limits()})
            task = asyncio.create_task(pusher())
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                msg, problem = parse_message(message)
                if problem is not None:
                    await send({"type": "reply", "id": None, "ok": False, "error": problem, "by": "host"})
                    continue
                if isinstance(msg, dict) and msg.get("type") == "heartbeat":
                    session.page_heartbeat(client)
                    continue
                result = await run_in_threadpool(session.command, client, msg)
                await send({"type": "reply", "id": msg.get("id") if isinstance(msg, dict) else None,
                            "command": msg.get("type") if isinstance(msg, dict) else None, **result})
        except (WebSocketDisconnect, RuntimeError, OSError):
            pass                                  # the socket went away (during a send, or before)
        finally:
            if task is not None:
                task.cancel()
            await run_in_threadpool(session.disconnect, client)

    return Guard(Starlette(routes=[
        Route("/", index), Route("/api/state", state), Route("/api/estop", estop, methods=["POST"]),
        Route("/static/{name}", asset), WebSocketRoute("/ws", ws),
    ]), token, allowed_hosts)


def parse_message(message: Mapping[str, Any]) -> tuple[Any, str | None]:
    """(the page message, None) from an ASGI websocket receive, or (None, what is wrong with it):
    binary frames, text over MAX_MESSAGE_CHARS, JSON nested deeper than MAX_MESSAGE_DEPTH or with
    an integer of more than MAX_INT_DIGITS digits are refused before (or instead of) parsing."""
    text = message.get("text")
    if text is None:
        return None, "binary frames are not commands: send a JSON text frame"
    if len(text) > MAX_MESSAGE_CHARS:
        return None, f"message of {len(text)} characters is over the limit of {MAX_MESSAGE_CHARS}"
    depth = json_depth(text)
    if depth > MAX_MESSAGE_DEPTH:
        return None, f"message nested {depth} deep is over the limit of {MAX_MESSAGE_DEPTH}"

    def bounded_int(digits: str) -> int:
        if len(digits.lstrip("-")) > MAX_INT_DIGITS:
            raise ValueError(f"an integer of {len(digits.lstrip('-'))} digits is over the limit of {MAX_INT_DIGITS}")
        return int(digits)

    try:
        return json.loads(text, parse_int=bounded_int), None
    except json.JSONDecodeError:
        return None, "not JSON"
    except ValueError as exc:
        return None, str(exc)


def json_depth(text: str) -> int:
    """Deepest nesting of [ and { in JSON ``text`` (brackets inside strings do not count)."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _limits() -> dict:
    from featherstar.console.commands import MAX_PERIOD_S, MIN_RAMP_S
    from featherstar.constants import MAX_STROKE_AMPLITUDE_DEG
    from featherstar.device.limits import PULSE_HARD_MAX_MS

    return {"amplitude_deg_max": MAX_STROKE_AMPLITUDE_DEG, "period_s_max": MAX_PERIOD_S, "ramp_s_min": MIN_RAMP_S,
            "pulse_ms_max": PULSE_HARD_MAX_MS}


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj


def url_for(host: str, port: int, token: str | None) -> str:
    h = f"[{host}]" if ":" in host else host
    return f"http://{h}:{port}/" + (f"?token={token}" if token else "")


def urls_for(host: str, port: int, token: str | None) -> list[str]:
    """The addresses a browser can open: for a wildcard bind (0.0.0.0, ::) the loopback address
    and this machine's own addresses, not the wildcard (which no browser can reach)."""
    import socket

    if host not in ("0.0.0.0", "::", ""):
        return [url_for(host, port, token)]
    addresses = ["127.0.0.1"]
    try:
        for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET):
            a = str(info[4][0])
            if a not in addresses and not a.startswith("127."):
                addresses.append(a)
    except OSError:
        pass
    return [url_for(a, port, token) for a in addresses]


def check_host(host: str) -> None:
    """ValueError naming ``--host`` when this machine cannot listen on it (a name that does not
    resolve, or an address that is not this machine's), before anything starts."""
    import socket

    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as exc:
        raise ValueError(f"--host {host!r} does not resolve ({exc}); expected an address of this machine, "
                         "e.g. 127.0.0.1 (default) or 0.0.0.0") from None
    family, kind, proto, _, address = infos[0]
    try:
        with socket.socket(family, kind, proto) as s:
            s.bind(address)
    except OSError as exc:
        raise ValueError(f"--host {host!r}: cannot listen there ({exc.strerror or exc}); expected an address of "
                         "this machine, e.g. 127.0.0.1 (default) or 0.0.0.0") from None


def allowed_hosts_for(host: str, port: int) -> set[str] | None:
    """Host headers a loopback-bound console answers (None when bound elsewhere: the token guards it)."""
    if not is_loopback(host):
        return None
    return {f"{h}:{port}" for h in ("127.0.0.1", "localhost", "[::1]")}


class Server:
    """uvicorn serving ``app`` on ``host:port``; ``start()`` in a thread (tests), ``run()`` in the
    foreground (the CLI). ``port=0`` picks a free port (``self.port`` after start)."""

    def __init__(self, app, host: str = "127.0.0.1", port: int = DEFAULT_HTTP_PORT):
        require_web_stack()
        import uvicorn

        self.host = host
        self.config = uvicorn.Config(app, host=host, port=port, log_level="warning", ws="auto",
                                     lifespan="off")
        self.server = uvicorn.Server(self.config)
        self.port = port
        self._thread: threading.Thread | None = None

    def _bound_port(self) -> int:
        for srv in self.server.servers:
            for sock in srv.sockets:
                return sock.getsockname()[1]
        return self.port

    def start(self, timeout: float = 10.0) -> Server:
        import time

        thread = threading.Thread(target=self.server.run, name="console-http", daemon=True)
        self._thread = thread
        thread.start()
        end = time.monotonic() + timeout
        while not self.server.started:
            if not thread.is_alive() or time.monotonic() > end:
                raise OSError(f"the console's web server did not start on {self.host}:{self.port}")
            time.sleep(0.02)
        self.port = self._bound_port()
        return self

    def stop(self) -> None:
        self.server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=10.0)

    def run(self) -> None:
        self.server.run()

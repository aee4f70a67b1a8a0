"""The console's web app: the access token, Origin/Host checks, one controlling page, refusals
over the websocket, the push rate and the watchdog after a page closes (Starlette's TestClient and
a real uvicorn on a free port)."""

from __future__ import annotations

import asyncio
import json
import time

import pytest
from console_helpers import wait_for

pytest.importorskip("starlette")
pytest.importorskip("httpx")
from starlette.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from featherstar.console import server as srv

TOKEN = "t0ken-for-tests"


def _state_after(ws, n=1):
    msg = None
    for _ in range(200):
        msg = ws.receive_json()
        if msg["type"] == "state":
            n -= 1
            if n <= 0:
                return msg
    raise AssertionError("no state message")


def _reply(ws):
    for _ in range(400):
        msg = ws.receive_json()
        if msg["type"] == "reply":
            return msg
    raise AssertionError("no reply")


def test_token_is_needed_on_every_request_when_set(make_session):
    app = srv.create_app(make_session(), token=TOKEN)
    with TestClient(app) as c:
        r = c.get("/")
        assert r.status_code == 403 and "access token" in r.text
        assert c.get("/api/state").status_code == 403
        assert c.get("/static/app.js").status_code == 403
        assert c.get("/?token=wrong").status_code == 403
        assert c.post("/api/estop").status_code == 403
        ok = c.get(f"/?token={TOKEN}")
        assert ok.status_code == 200 and "featherstar console" in ok.text
        assert srv.COOKIE in ok.headers["set-cookie"] and "HttpOnly" in ok.headers["set-cookie"]
        # the cookie it set lets the page load its scripts
        assert c.get("/static/app.js").status_code == 200
    with TestClient(app) as c:
        assert c.get("/api/state", headers={"Authorization": f"token {TOKEN}"}).json()["type"] == "state"
    with TestClient(app) as c, pytest.raises(WebSocketDisconnect), c.websocket_connect("/ws") as ws:
        ws.receive_json()
    with TestClient(app) as c, c.websocket_connect(f"/ws?token={TOKEN}") as ws:
        assert ws.receive_json()["type"] == "hello"


def test_other_origins_and_hosts_are_refused(make_session):
    app = srv.create_app(make_session(), allowed_hosts={"testserver"})
    with TestClient(app) as c:
        assert c.get("/").status_code == 200
        assert c.get("/", headers={"host": "evil.example"}).status_code == 403  # DNS rebinding
        assert c.post("/api/estop", headers={"origin": "http://evil.example"}).status_code == 403
        with pytest.raises(WebSocketDisconnect), c.websocket_connect(
                "/ws", headers={"origin": "http://evil.example"}) as ws:
            ws.receive_json()
        with c.websocket_connect("/ws", headers={"origin": "http://testserver"}) as ws:
            assert ws.receive_json()["role"] == "controller"


def test_second_page_is_read_only_and_bad_input_is_refused_with_a_reason(make_session):
    s = make_session()
    app = srv.create_app(s)
    # b opens only after a's hello: two handshakes at once may register in either order
    with TestClient(app) as c, c.websocket_connect("/ws") as a:
        assert a.receive_json()["role"] == "controller"
        with c.websocket_connect("/ws") as b:
            hb = b.receive_json()
            assert hb["role"] == "viewer" and hb["layout"][0] == [300.0, 180.0, 60.0, 120.0, 0.0, 240.0]
            assert _state_after(b)["role"] == "viewer"
            b.send_json({"type": "set_stroke", "id": 7, "layer": 1, "preset": 1})
            r = _reply(b)
            assert r["id"] == 7 and not r["ok"] and r["error"] == "this page is read-only: take control first"
            a.send_json({"type": "set_stroke", "id": 8, "layer": 1, "rise_s": 0.1, "fall_s": 0.5, "hold_s": 0,
                         "amplitude_deg": 75})
            r = _reply(a)
            assert not r["ok"] and r["error"] == "stroke amplitude must be in [0, 40] deg, got 75"
            a.send_json({"type": "fire", "id": 9, "layer": 2, "slot": 4, "confirm_code": "forged"})
            assert "not armed" in _reply(a)["error"]
            a.send_text("{not json")
            assert _reply(a)["error"] == "not JSON"
            assert s.device.actions() == ["HELLO", "SET_SAFETY"]  # none of it reached the board
            b.send_json({"type": "take_control", "id": 10})
            assert _reply(b)["ok"]
            assert _state_after(a, 2)["role"] == "viewer"
            b.send_json({"type": "set_stroke", "id": 11, "layer": 1, "preset": 2})
            r = _reply(b)
            assert r["ok"] and r["stroke"]["fall_s"] == 1.0 and r["stroke"]["hold_s"] == 1.0


def _free_server(session, **kw):
    return srv.Server(srv.create_app(session, **kw), "127.0.0.1", 0).start()


def test_push_rate_and_watchdog_after_the_page_closes(make_session):
    import websockets

    s = make_session()  # board watchdog 300 ms
    server = _free_server(s)
    result = {}

    async def page():
        async with websockets.connect(f"ws://127.0.0.1:{server.port}/ws") as ws:
            assert json.loads(await ws.recv())["role"] == "controller"

            async def call(msg):
                await ws.send(json.dumps(msg))
                while True:
                    m = json.loads(await ws.recv())
                    if m["type"] == "reply":
                        return m

            assert (await call({"type": "set_stroke", "layer": 1, "preset": 1}))["ok"]
            assert (await call({"type": "start", "layers": [1]}))["ok"]
            t0, n, last = time.monotonic(), 0, time.monotonic()
            while time.monotonic() - t0 < 2.0:  # heartbeats as the page sends them, 5 per second
                if time.monotonic() - last > 0.2:
                    await ws.send('{"type": "heartbeat"}')
                    last = time.monotonic()
                m = json.loads(await ws.recv())
                n += m["type"] == "state"
            result["rate"] = n / (time.monotonic() - t0)
            result["running"] = m["layers"][0]["running"]
        result["closed"] = time.monotonic()

    try:
        asyncio.run(page())
        took = wait_for(lambda: not s.status.running, timeout=3.0)
    finally:
        server.stop()
    print(f"state pushes: {result['rate']:.1f} per second; stroke stopped {took * 1000:.0f} ms after the page closed "
          f"(board watchdog 300 ms)")
    assert result["running"]  # kept alive by the page for 2 s, over six watchdog periods
    assert result["rate"] >= 10.0
    assert took < 0.3 + 0.2  # the watchdog period plus polls (tolerance 200 ms)
    assert s.status.watchdog_tripped


def test_console_command_prints_a_token_when_bound_elsewhere(tmp_path):
    import os
    import re
    import subprocess
    import sys
    import urllib.error
    import urllib.request

    cmd = [sys.executable, "-m", "featherstar", "console", "--port", "sim://", "--http-port", "0",
           "--host", "0.0.0.0", "--record", str(tmp_path / "c.jsonl")]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        line = p.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/\?token=([\w-]+)", line)   # not the wildcard
        assert m, line
        port, token = m.groups()
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state", timeout=5)
        assert err.value.code == 403
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state?token={token}", timeout=5) as r:
            assert json.loads(r.read())["link"]["firmware"] == "1.1.0"
    finally:
        p.terminate()
        p.wait(timeout=15)
    from featherstar.console.recorder import read_session

    assert read_session(tmp_path / "c.jsonl")[-1]["kind"] == "end"


def test_handshakes_dropped_at_any_point_leave_no_ghost_page(make_session):
    # A socket that goes away before, during or right after the hello must not stay registered
    # (it would hold control and lock the operator out): 50 of each, then a real page controls.
    import socket

    import websockets

    s = make_session()
    server = _free_server(s)

    def raw_upgrade_then_close(read_reply: bool) -> None:
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as sock:
            sock.sendall(b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                         b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
                         % server.port)
            if read_reply:
                sock.recv(256)                       # the 101 (and perhaps the hello), then a hard close

    async def hello_then_close(read_hello: bool) -> None:
        async with websockets.connect(f"ws://127.0.0.1:{server.port}/ws") as ws:
            if read_hello:
                await ws.recv()

    try:
        for _ in range(50):
            raw_upgrade_then_close(False)
            raw_upgrade_then_close(True)
            asyncio.run(hello_then_close(False))
            asyncio.run(hello_then_close(True))
        pages = wait_for(lambda: s.snapshot()["pages"] == 0, timeout=5.0)
        assert pages is not None
        assert s.snapshot()["controlled"] is False

        async def real_page():
            async with websockets.connect(f"ws://127.0.0.1:{server.port}/ws") as ws:
                return json.loads(await ws.recv())["role"]

        assert asyncio.run(real_page()) == "controller"
    finally:
        server.stop()


@pytest.mark.parametrize("frame, named", [
    (b"\x00\x01binary", "binary frames"),
    ("[" * 5000 + "]" * 5000, "nested 5000 deep"),
    ('{"type": "start", "id": ' + "9" * 5000 + "}", "5000 digits"),
    ('{"type": "start", "id": ' + "[" * 20 + "]" * 20 + "}", "nested 21 deep"),
    ('{"type": "note", "text": "' + "x" * 70000 + '"}', "over the limit of 65536"),
])
def test_malformed_messages_get_a_named_error_and_keep_the_connection(make_session, caplog, frame, named):
    s = make_session()
    with TestClient(srv.create_app(s)) as c, c.websocket_connect("/ws") as ws:
        assert ws.receive_json()["role"] == "controller"
        if isinstance(frame, bytes):
            ws.send_bytes(frame)
        else:
            ws.send_text(frame)
        r = _reply(ws)
        assert not r["ok"] and named in r["error"]
        ws.send_json({"type": "set_stroke", "id": 3, "layer": 1, "preset": 1})   # still connected
        assert _reply(ws)["ok"]
    assert "Traceback" not in caplog.text


def test_json_depth_ignores_brackets_in_strings():
    assert srv.json_depth('{"a": "[[[[", "b": [1, {"c": 2}]}') == 3
    assert srv.json_depth('"\\"[["') == 0


def test_origin_with_another_scheme_and_a_repeated_token_are_refused(make_session):
    app = srv.create_app(make_session(), token=TOKEN, allowed_hosts={"testserver"})
    with TestClient(app) as c:
        assert c.post(f"/api/estop?token={TOKEN}", headers={"origin": "https://testserver"}).status_code == 403
        r = c.get(f"/api/state?token=wrong&token={TOKEN}")
        assert r.status_code == 403 and "2 times" in r.text
        assert c.get(f"/api/state?token={TOKEN}").status_code == 200


def test_http_port_0_answers_on_the_port_it_bound(tmp_path):
    import os
    import re
    import subprocess
    import sys
    import urllib.request

    cmd = [sys.executable, "-m", "featherstar", "console", "--port", "sim://", "--http-port", "0",
           "--record", str(tmp_path / "c.jsonl")]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        line = p.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert m, line
        with urllib.request.urlopen(f"http://127.0.0.1:{m.group(1)}/api/state", timeout=5) as r:
            assert json.loads(r.read())["type"] == "state"
    finally:
        p.terminate()
        p.wait(timeout=15)


@pytest.mark.parametrize("host", ["bogus.invalid", "999.1.1.1", "8.8.8.8"])
def test_console_refuses_a_host_it_cannot_listen_on(host, tmp_path, capsys):
    from featherstar.cli import main

    assert main(["console", "--port", "sim://", "--host", host, "--record", str(tmp_path / "c.jsonl")]) == 2
    err = capsys.readouterr().err
    assert "--host" in err and host in err and "Traceback" not in err
    assert not (tmp_path / "c.jsonl").exists()                 # refused before the board was opened

"""The dashboard server: routes, read-only, loopback and token rules, server-sent events."""

from __future__ import annotations

import http.client
import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from live_helpers import example

from beamfilter.errors import DashboardError
from beamfilter.io.sources import open_source
from beamfilter.live.server import Dashboard, is_loopback, parse_bind
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher


class Feed:
    """A watcher over a followed log file the test appends to."""

    def __init__(self, folder: Path) -> None:
        self.loaded = example("fig3b")
        self.log = folder / "log.jsonl"
        self.log.touch()
        self.watcher = Watcher(self.loaded.graph, open_source(f"file:{self.log}?follow=1"),
                               Store(folder / "s.sqlite"))
        self.thread = threading.Thread(target=self.watcher.run, kwargs={"poll": 0.02},
                                       daemon=True)
        self.thread.start()

    def add(self, *lines: str) -> None:
        with self.log.open("a") as fh:
            fh.write("".join(line + "\n" for line in lines))

    def stop(self) -> None:
        self.watcher.stop()
        self.thread.join(timeout=10)


@pytest.fixture
def feed(tmp_path: Path) -> Iterator[Feed]:
    f = Feed(tmp_path)
    yield f
    f.stop()


def _get(dash: Dashboard, path: str, *, method: str = "GET", host: str | None = None,
         headers: dict[str, str] | None = None) -> tuple[int, dict[str, str], bytes]:
    h, port = dash.address
    conn = http.client.HTTPConnection(h, port, timeout=10)
    hdrs = dict(headers or {})
    if host is not None:
        hdrs["Host"] = host
    conn.request(method, path, body=b"x=1" if method == "POST" else None, headers=hdrs)
    resp = conn.getresponse()
    body = resp.read()
    conn.close()
    return resp.status, {k.lower(): v for k, v in resp.getheaders()}, body


def test_routes_and_headers(feed: Feed) -> None:
    with Dashboard(feed.watcher, feed.loaded.decomposition, title="fig3b") as dash:
        status, headers, body = _get(dash, "/")
        assert status == 200 and b'src="/static/app.js"' in body
        assert "default-src 'none'" in headers["content-security-policy"]
        assert headers["cache-control"] == "no-store"
        status, _, svg = _get(dash, "/plan.svg")
        assert status == 200
        assert svg.count(b'<path class="region') == len(feed.loaded.decomposition.regions)
        for name in ("app.js", "style.css"):
            assert _get(dash, f"/static/{name}")[0] == 200
        assert _get(dash, "/plan.css")[0] == 200
        for bad in ("/static/../store.py", "/static/%2e%2e/server.py", "/static/",
                    "/static/.hidden", "/nothing"):
            assert _get(dash, bad)[0] == 404
        status, _, body = _get(dash, "/api/state")
        state = json.loads(body)
        assert status == 200 and state["title"] == "fig3b"
        assert state["regions"] == list(feed.loaded.graph.region_ids)
        assert _get(dash, "/", method="HEAD")[2] == b""


def test_nothing_the_page_sends_changes_anything(feed: Feed) -> None:
    feed.add('{"label": "e"}')
    _wait_events(feed, 1)
    before = feed.watcher.snapshot()
    with Dashboard(feed.watcher, feed.loaded.decomposition) as dash:
        for method in ("POST", "PUT", "DELETE", "PATCH"):
            status, headers, _ = _get(dash, "/api/state", method=method)
            assert status == 405 and headers["allow"] == "GET, HEAD"
        _get(dash, "/api/state?label=a&dir=1")  # query strings are not input either
    after = feed.watcher.snapshot()
    assert (after.events, after.possible) == (before.events, before.possible)
    assert feed.watcher.store.counts()["events"] == 1


def test_loopback_only_without_a_token(feed: Feed) -> None:
    with pytest.raises(DashboardError, match="needs --token"):
        Dashboard(feed.watcher, feed.loaded.decomposition, host="0.0.0.0")
    with pytest.raises(DashboardError, match="empty"):
        Dashboard(feed.watcher, feed.loaded.decomposition, token="")
    with Dashboard(feed.watcher, feed.loaded.decomposition) as dash:
        assert _get(dash, "/api/state", host=f"localhost:{dash.address[1]}")[0] == 200
        # a page on another name reaching us (DNS rebinding) is refused
        assert _get(dash, "/api/state", host="evil.example:80")[0] == 403


def test_token_on_every_request(feed: Feed) -> None:
    with Dashboard(feed.watcher, feed.loaded.decomposition, token="s3cret") as dash:
        assert dash.url.endswith("/?token=s3cret")
        for path in ("/", "/plan.svg", "/api/state", "/static/app.js", "/api/stream"):
            assert _get(dash, path)[0] == 401
        assert _get(dash, "/api/state?token=wrong")[0] == 401
        status, headers, _ = _get(dash, "/?token=s3cret", host="any.name")
        assert status == 200 and "HttpOnly" in headers["set-cookie"]
        cookie = headers["set-cookie"].split(";")[0]
        assert _get(dash, "/api/state", headers={"Cookie": cookie})[0] == 200
        assert _get(dash, "/plan.svg", headers={"Authorization": "Bearer s3cret"})[0] == 200
        assert _get(dash, "/plan.svg", headers={"Authorization": "Bearer nope"})[0] == 401


def _wait_events(feed: Feed, n: int) -> None:
    with feed.watcher.changed:
        assert feed.watcher.changed.wait_for(lambda: feed.watcher.events >= n, timeout=10)


def _sse_states(resp: http.client.HTTPResponse, count: int,
                merged: dict | None = None) -> list[dict]:
    """The next ``count`` states of the stream: a ``state`` event as it is, a ``delta`` merged
    into the state before it (``merged``: the last state read)."""
    out: list[dict] = []
    state = dict(merged or {})
    kind = b""
    while len(out) < count:
        line = resp.fp.readline()
        assert line, "the stream ended"
        if line.startswith(b"event: "):
            kind = line[7:].strip()
        elif line.startswith(b"data: "):
            data = json.loads(line[6:])
            state = data if kind == b"state" else {**state, **data}
            out.append(dict(state))
    return out


def test_server_sent_events_follow_the_watcher(feed: Feed) -> None:
    with Dashboard(feed.watcher, feed.loaded.decomposition, max_rate=50) as dash:
        h, port = dash.address
        conn = http.client.HTTPConnection(h, port, timeout=10)
        conn.request("GET", "/api/stream")
        resp = conn.getresponse()
        assert resp.status == 200 and resp.getheader("Content-Type") == "text/event-stream"
        first = _sse_states(resp, 1)[0]
        assert first["events"] == 0
        feed.add('{"label": "e"}', '{"label": "e"}', '{"label": "b"}')
        _wait_events(feed, 3)
        states = [first]
        while states[-1]["events"] < 3:
            states += _sse_states(resp, 1, states[-1])
        assert states[-1]["possible"] == list(feed.watcher.snapshot().possible)
        assert [e["observation"] for e in states[-1]["latest"]] == ["e", "e", "b"]
        conn.close()


def test_addresses() -> None:
    assert parse_bind("127.0.0.1:0") == ("127.0.0.1", 0)
    with pytest.raises(DashboardError):
        parse_bind("host:port")
    with pytest.raises(DashboardError):
        parse_bind("127.0.0.1:70000")
    assert is_loopback("127.8.9.1") and not is_loopback("example.org")


class _Json(dict):
    """A snapshot of the fake source: its JSON is itself."""

    def to_json(self) -> dict:
        return dict(self)


class _Counting:
    """A snapshot source that counts how often it is asked, and changes when told to."""

    def __init__(self, big: int = 0) -> None:
        self.version = 0
        self.calls = 0
        self.big = big
        self.cond = threading.Condition()

    def change(self) -> None:
        with self.cond:
            self.version += 1
            self.cond.notify_all()

    def snapshot(self) -> _Json:
        with self.cond:
            self.calls += 1
            return _Json({"version": self.version, "events": self.version,
                          "regions": ["r1", "r2"], "pad": "x" * self.big + str(self.version)})

    def wait_change(self, version: int, timeout: float) -> int:
        with self.cond:
            self.cond.wait_for(lambda: self.version != version, timeout)
            return self.version


def _stream(dash: Dashboard) -> tuple[http.client.HTTPConnection, http.client.HTTPResponse]:
    h, port = dash.address
    conn = http.client.HTTPConnection(h, port, timeout=10)
    conn.request("GET", "/api/stream")
    return conn, conn.getresponse()


def test_the_stream_sends_deltas_and_one_snapshot_per_change_for_all_clients() -> None:
    src = _Counting()
    with Dashboard(src, example("fig3b").decomposition, max_rate=1000) as dash:
        streams = [_stream(dash) for _ in range(20)]
        firsts = [_sse_states(resp, 1)[0] for _, resp in streams]
        assert all(f["version"] == 0 for f in firsts)
        before = src.calls
        for _ in range(5):
            src.change()
            # every client sees the change before the next one
            for _, resp in streams:
                raw = b""
                while not raw.startswith(b"data: "):
                    raw = resp.fp.readline()
                    assert raw, "the stream ended"
                delta = json.loads(raw[6:])
                assert "regions" not in delta and delta["version"] == src.version
        # the snapshot is taken once per change, not once per client
        assert src.calls - before <= 5 + 2
        for conn, _ in streams:
            conn.close()


def test_a_stuck_client_is_dropped_and_slows_nothing() -> None:
    import socket as socket_mod

    src = _Counting(big=200_000)
    with Dashboard(src, example("fig3b").decomposition, max_rate=1000) as dash:
        stuck = socket_mod.create_connection(dash.address, timeout=10)
        stuck.setsockopt(socket_mod.SOL_SOCKET, socket_mod.SO_RCVBUF, 4096)
        stuck.sendall(b"GET /api/stream HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        conn, resp = _stream(dash)  # a client that reads
        state = _sse_states(resp, 1)[0]
        deadline = time.monotonic() + 20
        while dash.broadcaster.count > 1 and time.monotonic() < deadline:
            src.change()
            state = _sse_states(resp, 1, state)[-1]  # the reading client keeps up
        assert dash.broadcaster.count == 1, "the stuck client was never dropped"
        src.change()
        assert _sse_states(resp, 1, state)[-1]["version"] == src.version
        conn.close()
        stuck.close()

"""The read-only web dashboard of a live run, on the standard library's ``ThreadingHTTPServer``.

Routes (all ``GET`` or ``HEAD``; every other method is answered ``405``):

==================  =========================================================================
``/``               the page (``static/index.html``)
``/static/NAME``    its script and style sheet (only files shipped in ``live/static``)
``/plan.svg``       the floor plan (:func:`beamfilter.live.plan.plan_svg`); ``/plan.css`` its style
``/api/state``      the watcher's snapshot as JSON (see :meth:`Watcher.snapshot`)
``/api/stream``     server-sent events: one ``state`` event with the whole snapshot on
                    connecting, then a ``delta`` event after every change (at most ``max_rate``
                    per second) with only the top-level keys whose value changed (the page merges
                    them into what it has), a comment line every ``keepalive`` seconds otherwise
==================  =========================================================================

Many clients, slow clients. One broadcaster thread takes the watcher's snapshot once per change
and serialises it once, whatever the number of clients, and hands the text to every client's
bounded queue (:data:`CLIENT_QUEUE` messages). A client whose queue is full — it does not read
as fast as the stream changes — is dropped (its connection is closed; a browser reconnects and
starts again from a whole snapshot): a slow or stuck client never slows the watcher or the other
clients.

Security. Nothing the page sends can change the environment, the log or the filter: the server
has no route that writes, and the watcher never reads from it. By default it binds ``127.0.0.1``
and only answers requests whose ``Host`` header names a loopback address (so a web page elsewhere
cannot reach it through DNS rebinding). Binding any other address requires a token; with a token
every request must carry it — as ``?token=…``, an ``Authorization: Bearer …`` header, or the
``beamfilter_token`` cookie that the server sets when the page is opened with ``?token=…``. Tokens
are compared in constant time. Responses carry a strict Content-Security-Policy (no external
origins at all) and ``Cache-Control: no-store``.
"""

from __future__ import annotations

import contextlib
import hmac
import ipaddress
import json
import queue
import socket
import threading
from collections.abc import Callable
from http import HTTPStatus
from http.cookies import SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any, Protocol
from urllib.parse import parse_qs, urlsplit

from beamfilter.errors import BeamfilterError, DashboardError
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.live.plan import PLAN_CSS, plan_svg

__all__ = ["Dashboard", "JsonSnapshot", "SnapshotSource", "check_access", "is_loopback",
           "parse_bind"]

_CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
        "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".svg": "image/svg+xml"}
_COOKIE = "beamfilter_token"
#: Messages waiting for one stream client, at most; a client this far behind is dropped.
CLIENT_QUEUE = 32


class JsonSnapshot(Protocol):
    """A snapshot the dashboard can send: a :class:`~beamfilter.live.snapshot.Snapshot` fits."""

    def to_json(self) -> dict[str, Any]: ...


class SnapshotSource(Protocol):
    """What the dashboard reads: a :class:`~beamfilter.live.watcher.Watcher` fits."""

    def snapshot(self) -> JsonSnapshot: ...

    def wait_change(self, version: int, timeout: float) -> int: ...


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (or ``localhost``).

    Examples
    --------
    >>> [is_loopback(h) for h in ("127.0.0.1", "::1", "localhost", "0.0.0.0", "192.168.1.2")]
    [True, True, True, False, False]
    """
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_access(host: str, token: str | None) -> None:
    """Refuse to serve off loopback without a token (and an empty token anywhere).

    Examples
    --------
    >>> check_access("127.0.0.1", None); check_access("0.0.0.0", "s3cret")
    >>> try:
    ...     check_access("0.0.0.0", None)
    ... except DashboardError as exc:
    ...     print(str(exc)[:46])
    serving the dashboard on 0.0.0.0 (not a loopba
    """
    if token is not None and not token:
        raise DashboardError("--token must not be empty")
    if not is_loopback(host) and token is None:
        raise DashboardError(f"serving the dashboard on {host} (not a loopback address) "
                             "needs --token; or serve on 127.0.0.1")


def parse_bind(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (or ``PORT``, or ``[::1]:PORT``) → ``(host, port)``; host 127.0.0.1 by
    default.

    Examples
    --------
    >>> parse_bind("8080"), parse_bind("0.0.0.0:80"), parse_bind("[::1]:9000")
    (('127.0.0.1', 8080), ('0.0.0.0', 80), ('::1', 9000))
    """
    host, colon, port_text = text.rpartition(":")
    if not colon:
        host, port_text = "127.0.0.1", text
    host = host.strip("[]") or "127.0.0.1"
    try:
        port = int(port_text)
    except ValueError:
        raise DashboardError(f"--serve wants HOST:PORT, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise DashboardError(f"--serve: port {port} is out of range")
    return host, port


def _static(name: str) -> bytes | None:
    """A file shipped in ``beamfilter/live/static`` (names only, never a path)."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        return None
    try:
        node = resources.files("beamfilter.live").joinpath("static", name)
        return node.read_bytes() if node.is_file() else None
    except (FileNotFoundError, OSError):
        return None


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True
    dashboard: Dashboard


class _Server6(_Server):
    address_family = socket.AF_INET6  # an IPv6 address such as ::1


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    server_version = "beamfilter-dashboard"
    sys_version = ""
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:
        """Requests are not logged: the terminal belongs to the watcher's view."""

    # every method but GET and HEAD -------------------------------------------------------------

    def _refuse(self) -> None:
        self._send(HTTPStatus.METHOD_NOT_ALLOWED, b"read-only dashboard\n", "text/plain",
                   extra={"Allow": "GET, HEAD"})

    do_POST = do_PUT = do_DELETE = do_PATCH = do_OPTIONS = do_TRACE = do_CONNECT = _refuse

    def do_HEAD(self) -> None:
        self._route(head=True)

    def do_GET(self) -> None:
        self._route(head=False)

    # plumbing ---------------------------------------------------------------------------------

    def _send(self, status: HTTPStatus, body: bytes, ctype: str, *, head: bool = False,
              extra: dict[str, str] | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self._common_headers()
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.end_headers()
        if not head:
            self.wfile.write(body)

    def _common_headers(self) -> None:
        self.send_header("Content-Security-Policy", _CSP)
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Frame-Options", "DENY")

    def _authorised(self, query: dict[str, list[str]]) -> tuple[bool, bool]:
        """``(ok, set_cookie)``: whether the request may be answered."""
        dash = self.server.dashboard
        host = (self.headers.get("Host") or "").rsplit(":", 1)[0].strip("[]")
        if dash.token is None:
            # no token: loopback only, and only for pages that call us by a loopback name
            return is_loopback(host), False
        offered: list[str] = list(query.get("token", []))
        auth = self.headers.get("Authorization") or ""
        if auth.lower().startswith("bearer "):
            offered.append(auth[7:].strip())
        cookie = SimpleCookie()
        try:
            cookie.load(self.headers.get("Cookie") or "")
        except Exception:  # a malformed cookie header is just no cookie
            cookie = SimpleCookie()
        if _COOKIE in cookie:
            offered.append(cookie[_COOKIE].value)
        want = dash.token.encode()
        ok = any(hmac.compare_digest(t.encode(), want) for t in offered)
        return ok, ok and bool(query.get("token"))

    def _route(self, *, head: bool) -> None:
        dash = self.server.dashboard
        parts = urlsplit(self.path)
        query = parse_qs(parts.query)
        ok, set_cookie = self._authorised(query)
        if not ok:
            self._send(HTTPStatus.FORBIDDEN if dash.token is None else HTTPStatus.UNAUTHORIZED,
                       b"forbidden: this dashboard needs its token (?token=...)\n"
                       if dash.token is not None else b"forbidden: use a loopback address\n",
                       "text/plain", head=head)
            return
        extra: dict[str, str] = {}
        if set_cookie and dash.token is not None:
            extra["Set-Cookie"] = (f"{_COOKIE}={dash.token}; HttpOnly; SameSite=Strict; "
                                   "Path=/")
        path = parts.path
        if path in ("/", "/index.html"):
            body = _static("index.html") or b""
            self._send(HTTPStatus.OK, body, _TYPES[".html"], head=head, extra=extra)
        elif path.startswith("/static/"):
            name = path[len("/static/"):]
            data = _static(name)
            if data is None:
                self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain", head=head)
                return
            suffix = name[name.rfind("."):]
            self._send(HTTPStatus.OK, data, _TYPES.get(suffix, "application/octet-stream"),
                       head=head, extra=extra)
        elif path == "/plan.css":
            self._send(HTTPStatus.OK, PLAN_CSS.encode(), _TYPES[".css"], head=head, extra=extra)
        elif path == "/plan.svg":
            self._send(HTTPStatus.OK, dash.plan().encode(), _TYPES[".svg"], head=head,
                       extra=extra)
        elif path == "/api/state":
            body = json.dumps(dash.state(), allow_nan=False).encode()
            self._send(HTTPStatus.OK, body, "application/json", head=head, extra=extra)
        elif path == "/api/stream":
            self._stream(head)
        elif path == "/favicon.ico":
            self._send(HTTPStatus.NO_CONTENT, b"", "text/plain", head=head)
        else:
            self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain", head=head)

    def _stream(self, head: bool) -> None:
        dash = self.server.dashboard
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Connection", "close")
        self._common_headers()
        self.end_headers()
        self.close_connection = True
        if head:
            return
        client = dash.broadcaster.subscribe(self.connection)
        try:
            self.wfile.write(b"retry: 1000\n\n")
            while not dash.stopping.is_set() and not client.dropped:
                try:
                    kind, data = client.messages.get(timeout=dash.keepalive)
                except queue.Empty:
                    self.wfile.write(b": keepalive\n\n")
                    self.wfile.flush()
                    continue
                self.wfile.write(f"event: {kind}\ndata: {data}\n\n".encode())
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError, ConnectionAbortedError, TimeoutError,
                OSError):
            return
        finally:
            dash.broadcaster.unsubscribe(client)


class _Client:
    """One stream client: its bounded queue of ``(event, data)`` and whether it was dropped."""

    def __init__(self, connection: socket.socket) -> None:
        self.messages: queue.Queue[tuple[str, str]] = queue.Queue(CLIENT_QUEUE)
        self.connection = connection
        self.dropped = False

    def offer(self, kind: str, data: str) -> None:
        try:
            self.messages.put_nowait((kind, data))
        except queue.Full:
            self.dropped = True
            # a writer blocked on a full socket only wakes when the socket goes
            with contextlib.suppress(OSError):
                self.connection.shutdown(socket.SHUT_RDWR)


class _Broadcaster:
    """Takes each snapshot once and hands it to every client (see the module docstring)."""

    def __init__(self, dash: Dashboard) -> None:
        self.dash = dash
        self.clients: set[_Client] = set()
        self.lock = threading.Lock()
        self.last: dict[str, Any] | None = None
        self.last_text = ""
        self.wake = threading.Event()
        self.thread = threading.Thread(target=self._run, name="beamfilter-broadcast",
                                       daemon=True)

    def subscribe(self, connection: socket.socket) -> _Client:
        client = _Client(connection)
        with self.lock:
            if self.last is None:
                self._take(self.dash.state())
            client.offer("state", self.last_text)
            self.clients.add(client)
        self.wake.set()
        return client

    def unsubscribe(self, client: _Client) -> None:
        with self.lock:
            self.clients.discard(client)

    @property
    def count(self) -> int:
        with self.lock:
            return len(self.clients)

    def _take(self, snap: dict[str, Any]) -> None:
        self.last = snap
        self.last_text = json.dumps(snap, allow_nan=False)

    def _run(self) -> None:
        dash = self.dash
        min_gap = 1.0 / dash.max_rate
        while not dash.stopping.is_set():
            with self.lock:
                idle = not self.clients
                version = -1 if self.last is None else int(self.last.get("version", 0))
            if idle:
                self.wake.wait(0.5)
                self.wake.clear()
                continue
            dash.source.wait_change(version, timeout=min(1.0, dash.keepalive))
            snap = dash.state()
            if int(snap.get("version", 0)) == version:
                continue
            with self.lock:
                old = self.last or {}
                delta = {k: v for k, v in snap.items() if k not in old or old[k] != v}
                self._take(snap)
                text = json.dumps(delta, allow_nan=False)
                for client in list(self.clients):
                    client.offer("delta", text)
                    if client.dropped:
                        self.clients.discard(client)
            dash.stopping.wait(min_gap)  # throttle: a fast stream must not flood the browsers


class Dashboard:
    """Serve the dashboard of ``source`` (a watcher) for ``decomposition``.

    Parameters
    ----------
    source
        What to show: anything with ``snapshot()`` and ``wait_change(version, timeout)``.
    decomposition
        The environment's decomposition, for the floor plan.
    host, port
        Where to listen; port ``0`` picks a free one (see :attr:`url`).
    token
        Required on every request when given; required to be given for non-loopback hosts.
    title
        Shown on the page.
    extras
        Called for each snapshot; returns more answers to show (``{"title": text, ...}``).

    Raises
    ------
    DashboardError
        When ``host`` is not a loopback address and there is no token, or it cannot be bound.
    """

    def __init__(self, source: SnapshotSource, decomposition: Decomposition, *,
                 host: str = "127.0.0.1", port: int = 0, token: str | None = None,
                 title: str = "beamfilter", max_rate: float = 10.0, keepalive: float = 10.0,
                 extras: Callable[[dict[str, Any]], dict[str, Any]] | None = None) -> None:
        check_access(host, token)
        self.source = source
        self.decomposition = decomposition
        self.token = token
        self.title = title
        self.max_rate = max(0.5, max_rate)
        self.keepalive = keepalive
        self.extras = extras
        self.stopping = threading.Event()
        self._plan: str | None = None
        try:
            server = _Server6 if ":" in host else _Server
            self.httpd = server((host, port), _Handler)
        except OSError as exc:
            raise DashboardError(f"cannot serve on {host}:{port}: {exc.strerror or exc}") from exc
        self.httpd.dashboard = self
        self.broadcaster = _Broadcaster(self)
        self._thread: threading.Thread | None = None

    @property
    def address(self) -> tuple[str, int]:
        host, port = self.httpd.server_address[:2]
        return str(host), int(port)

    @property
    def url(self) -> str:
        host, port = self.address
        shown = f"[{host}]" if ":" in host else host
        tail = f"?token={self.token}" if self.token else ""
        return f"http://{shown}:{port}/{tail}"

    def plan(self) -> str:
        if self._plan is None:
            self._plan = plan_svg(self.decomposition, title=self.title)
        return self._plan

    def state(self) -> dict[str, Any]:
        snap = self.source.snapshot().to_json()
        snap["title"] = self.title
        if self.extras is not None:
            try:
                snap["extras"] = {**snap.get("extras", {}), **self.extras(snap)}
            except BeamfilterError as exc:
                snap["extras"] = {"error": str(exc)}
        return snap

    def start(self) -> Dashboard:
        """Serve in a background thread; returns ``self``."""
        self._thread = threading.Thread(target=self.httpd.serve_forever,
                                        kwargs={"poll_interval": 0.2},
                                        name="beamfilter-dashboard", daemon=True)
        self._thread.start()
        self.broadcaster.thread.start()
        return self

    def stop(self) -> None:
        """Stop serving and close every stream."""
        self.stopping.set()
        self.broadcaster.wake.set()
        self.httpd.shutdown()
        self.httpd.server_close()
        if self._thread is not None:
            self._thread.join(timeout=5)

    def __enter__(self) -> Dashboard:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

"""Helpers shared by the live tests: a real Mosquitto broker, free ports, example environments."""

from __future__ import annotations

import os
import pwd
import shutil
import socket
import subprocess
import time
from pathlib import Path

from beamfilter import examples
from beamfilter.cli.common import load
from beamfilter.io.sources import Source
from beamfilter.plan import Plan as Loaded

EXAMPLES = examples.path("fig1").parent  # the shipped examples (package data)
MOSQUITTO = shutil.which("mosquitto") or (
    "/usr/sbin/mosquitto" if os.path.exists("/usr/sbin/mosquitto") else None)
CHROMIUM = shutil.which("chromium") or (
    "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {timeout} s")


class Broker:
    """A mosquitto process bound to 127.0.0.1 only, with persistence in a temp folder.

    ``max_queued_messages 0`` lets a persistent session queue any number of messages while its
    subscriber is away (mosquitto's default of 1000 would drop the rest of a long stream).
    ``user`` keeps the broker running as us: started as root, mosquitto otherwise switches to the
    ``mosquitto`` user, which cannot write the persistence file into our temp folder — and then
    silently forgets every session on a restart.
    """

    def __init__(self, folder: Path, extra: str = "") -> None:
        assert MOSQUITTO is not None
        self.folder = folder
        self.port = free_port()
        self.conf = folder / "mosquitto.conf"
        (folder / "data").mkdir(exist_ok=True)
        self.conf.write_text(
            f"listener {self.port} 127.0.0.1\n"
            f"user {pwd.getpwuid(os.getuid()).pw_name}\n"
            "allow_anonymous true\n"
            "max_queued_messages 0\n"
            "max_inflight_messages 0\n"
            "persistence true\n"
            f"persistence_location {folder / 'data'}/\n"
            + (extra or "autosave_interval 0\n") +
            "log_dest none\n")
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> Broker:
        assert MOSQUITTO is not None
        self.proc = subprocess.Popen([MOSQUITTO, "-c", str(self.conf)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wait_for_port(self.port)
        return self

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()  # SIGTERM: mosquitto saves its persistent sessions first
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        self.proc = None

    def kill(self) -> None:
        """SIGKILL: the broker dies without saving what it holds in memory."""
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.proc = None

    def url(self, topic: str) -> str:
        return f"mqtt://127.0.0.1:{self.port}/{topic}"


_CACHE: dict[str, Loaded] = {}


def example(name: str) -> Loaded:
    """An example environment, decomposed once per test process."""
    if name not in _CACHE:
        _CACHE[name] = load(str(EXAMPLES / f"{name}.geojson"))
    return _CACHE[name]


class Batches(Source):
    """Hands out prepared batches, one per poll (a stand-in for a reordering network)."""

    name = "batches"

    def __init__(self, batches: list[list]) -> None:
        self.batches = list(batches)

    def poll(self, timeout: float) -> list:
        if not self.batches:
            self.finished = True
            return []
        return self.batches.pop(0)

"""MQTT over TLS with a user name and password, as a broker outside the lab wants it.

A real mosquitto with a TLS listener (a self-signed certificate for 127.0.0.1 made with openssl)
and a password file (mosquitto_passwd); no anonymous clients.
"""

from __future__ import annotations

import os
import pwd
import shutil
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from live_helpers import MOSQUITTO, example, free_port, wait_for_port
from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.sources.mqtt import MqttSource, parse_mqtt_url
from beamfilter.live.emulator import emulate, emulation_path
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher

pytestmark = pytest.mark.services

USER, PASSWORD = "door", "s3cret pass"


@dataclass
class TlsBroker:
    port: int
    ca: Path

    def url(self, password: str = PASSWORD, *, ca: bool = True) -> str:
        secret = password.replace(" ", "%20")
        return (f"mqtts://{USER}:{secret}@127.0.0.1:{self.port}/beams"
                + (f"?ca={self.ca}" if ca else ""))


@pytest.fixture
def tls_broker(tmp_path: Path) -> Iterator[TlsBroker]:
    passwd = shutil.which("mosquitto_passwd") or "/usr/bin/mosquitto_passwd"
    if MOSQUITTO is None or not os.path.exists(passwd) or shutil.which("openssl") is None:
        pytest.skip("needs mosquitto, mosquitto_passwd and openssl (make test installs them)")
    cert, key = tmp_path / "server.crt", tmp_path / "server.key"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2",
                    "-keyout", str(key), "-out", str(cert), "-subj", "/CN=127.0.0.1",
                    "-addext", "subjectAltName=IP:127.0.0.1"], check=True,
                   capture_output=True)
    users = tmp_path / "passwords"
    subprocess.run([passwd, "-b", "-c", str(users), USER, PASSWORD], check=True,
                   capture_output=True)
    port = free_port()
    conf = tmp_path / "mosquitto.conf"
    conf.write_text(f"listener {port} 127.0.0.1\n"
                    f"certfile {cert}\nkeyfile {key}\n"
                    f"user {pwd.getpwuid(os.getuid()).pw_name}\n"
                    f"allow_anonymous false\npassword_file {users}\n"
                    "max_queued_messages 0\nlog_dest none\n")
    proc = subprocess.Popen([MOSQUITTO, "-c", str(conf)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        wait_for_port(port)
        yield TlsBroker(port, cert)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_events_over_tls_with_a_password(tls_broker: TlsBroker, tmp_path: Path) -> None:
    loaded = example("fig3b")
    src = MqttSource(parse_mqtt_url(tls_broker.url()), client_id="tls", clean_session=False)
    assert src.wait_connected(10), src.last_error
    assert src.name == f"mqtts://127.0.0.1:{tls_broker.port}/beams"  # no user, no password
    watcher = Watcher(loaded.graph, src, Store(tmp_path / "s.sqlite"))
    word, regions = emulation_path(loaded.decomposition, seed=31, events=400)
    sent = emulate(loaded.decomposition, tls_broker.url(), word=word, rate=0)
    assert sent.sent == len(word)
    deadline = time.monotonic() + 20
    while watcher.events < len(word) and time.monotonic() < deadline:
        watcher.process(src.poll(0.05))
    src.close()
    assert watcher.events == len(word) and watcher.rejected == 0
    final = RegionFilter(loaded.graph).run(word).final
    assert watcher.snapshot().possible == final.ids and regions[-1] in final.ids
    watcher.store.close()


def test_a_wrong_password_or_an_unknown_certificate_is_a_clear_error(
        tls_broker: TlsBroker) -> None:
    wrong = MqttSource(parse_mqtt_url(tls_broker.url("guess")), reconnect_min=5)
    assert not wrong.wait_connected(2)
    assert wrong.last_error is not None and "refused" in wrong.last_error
    wrong.close()
    # the self-signed certificate is not among the system's CAs
    untrusted = MqttSource(parse_mqtt_url(tls_broker.url(ca=False)), reconnect_min=5)
    assert not untrusted.wait_connected(1)
    assert untrusted.last_error is not None and "CERTIFICATE_VERIFY_FAILED" in untrusted.last_error
    untrusted.close()


def test_the_cli_never_prints_the_password(tls_broker: TlsBroker, tmp_path: Path) -> None:
    res = CliRunner().invoke(app, [
        "watch", str(examples.path("fig3b")),
        "--source", tls_broker.url("not-the-password"), "--state", str(tmp_path / "s.sqlite"),
        "--until-idle", "0.5", "--no-view"])
    # a run that never got in is an error (issue 16), and says why without the password
    assert res.exit_code == 1, res.stderr
    assert "not connected to the broker yet" in res.stderr and "refused" in res.stderr
    assert "never connected" in res.stderr
    assert "not-the-password" not in res.stderr + res.stdout


def test_the_emulator_reports_a_refused_login(tls_broker: TlsBroker) -> None:
    res = CliRunner().invoke(app, [
        "emulate", str(examples.path("fig3b")),
        "--to", tls_broker.url("wrong-one"), "--events", "5", "--rate", "0"])
    assert res.exit_code == 1
    assert "refused the connection" in res.stderr and "wrong-one" not in res.stderr

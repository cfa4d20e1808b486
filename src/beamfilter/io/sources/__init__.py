"""Live event sources (docs/live.md): serial ports, MQTT topics, files and standard input.

:func:`open_source` turns a source specification into a :class:`Source`:

=============================  ==============================================================
``mqtt://HOST:PORT/TOPIC``     an MQTT topic, one JSON event per message (options ``?qos=0|1``,
                               ``client_id=``, ``clean=0|1``; ``mqtts://`` for TLS, with
                               ``ca=``, ``insecure=1``; ``USER:PASSWORD@`` before the host);
                               see :mod:`.mqtt`
``serial:URL``                 a serial port through pyserial's ``serial_for_url``:
                               ``serial:/dev/ttyUSB0?baud=9600``, ``serial:loop://``,
                               ``serial:socket://127.0.0.1:7000``; one character per crossing,
                               see :mod:`.serial`
``file:PATH``                  a log file, JSON Lines, CSV or word text (``?follow=1`` to keep
                               reading as it grows, ``?format=jsonl|csv|word``)
``-``                          standard input, same formats
=============================  ==============================================================

Every source is polled (:meth:`Source.poll`) and yields :class:`Received` events and
:class:`Rejected` inputs; nothing it reads is fatal.
"""

from __future__ import annotations

from typing import Any
from urllib.parse import parse_qs

from beamfilter.errors import SourceError
from beamfilter.io.sources.base import Debouncer, Item, Received, Rejected, Source
from beamfilter.words import Alphabet

__all__ = [
    "Debouncer",
    "Item",
    "Received",
    "Rejected",
    "Source",
    "SourceError",
    "open_source",
    "source_kind",
]

KINDS = ("mqtt", "serial", "file", "stdin")


def source_kind(spec: str) -> str:
    """Which kind of source a specification names.

    Examples
    --------
    >>> [source_kind(s) for s in ("mqtt://h:1883/t", "serial:loop://", "file:log.jsonl", "-")]
    ['mqtt', 'serial', 'file', 'stdin']
    """
    if spec == "-":
        return "stdin"
    if spec.startswith(("mqtt://", "mqtts://")):
        return "mqtt"
    if spec.startswith("serial:"):
        return "serial"
    if spec.startswith("file:"):
        return "file"
    raise SourceError(f"unknown source {spec!r}: expected mqtt://HOST:PORT/TOPIC, serial:URL, "
                      "file:PATH or - (standard input)")


def _file_options(spec: str) -> tuple[str, bool, str]:
    path, _, query = spec[len("file:"):].partition("?")
    opts = {k: v[-1] for k, v in parse_qs(query, keep_blank_values=True).items()}
    unknown = set(opts) - {"follow", "format"}
    if unknown:
        raise SourceError(f"{spec}: unknown option(s) {', '.join(sorted(unknown))} "
                          "(known: follow, format)")
    follow = opts.get("follow", "0").lower() in ("1", "true", "yes", "")
    if not path:
        raise SourceError(f"{spec}: no path (expected file:PATH)")
    return path, follow, opts.get("format", "auto")


def open_source(spec: str, *, alphabet: Alphabet | None = None, charmap: str | None = None,
                follow: bool | None = None, format: str | None = None,
                client_id: str | None = None, clean_session: bool | None = None,
                name: str | None = None, **options: Any) -> Source:
    """Open the source that ``spec`` names (see the module docstring).

    Parameters
    ----------
    spec
        ``mqtt://HOST:PORT/TOPIC``, ``serial:URL``, ``file:PATH`` or ``-``.
    alphabet
        The environment's labels: needed for serial character maps and compact word text.
    charmap
        Serial only: the character map (:class:`~beamfilter.io.sources.serial.CharMap` syntax).
    follow, format
        Files and standard input: keep following a file; force a log format.
    client_id, clean_session
        MQTT only: the session (see :class:`~beamfilter.io.sources.mqtt.MqttSource`).
    name
        Source name put on events that carry none (default: derived from ``spec``).
    options
        Passed on to the source class.

    Raises
    ------
    SourceError
        For an unknown or malformed specification, or a port or file that cannot be opened.

    Examples
    --------
    >>> src = open_source("serial:loop://", alphabet=Alphabet({"a": False}))
    >>> src.port.write(b"a?a")
    3
    >>> [type(i).__name__ for i in src.poll(0.5)]
    ['Received', 'Rejected', 'Received']
    >>> src.close()
    """
    kind = source_kind(spec)
    if kind == "mqtt":
        from beamfilter.io.sources.mqtt import MqttSource, parse_mqtt_url

        return MqttSource(parse_mqtt_url(spec), client_id=client_id,
                          clean_session=clean_session, name=name, **options)
    if kind == "serial":
        from beamfilter.io.sources.serial import CharMap, open_serial

        if alphabet is None:
            raise SourceError("a serial source needs the environment's labels (alphabet)")
        return open_serial(spec[len("serial:"):], CharMap.parse(charmap, alphabet), name=name,
                           **options)
    if kind == "file":
        from beamfilter.io.sources.files import FileSource

        path, file_follow, file_format = _file_options(spec)
        return FileSource(path, follow=file_follow if follow is None else follow,
                          format=format or file_format, alphabet=alphabet, name=name, **options)
    from beamfilter.io.sources.files import StdinSource

    return StdinSource(format=format or "auto", alphabet=alphabet, name=name or "stdin",
                       **options)

"""Serial ports speaking the paper's CPLD protocol: one ASCII character per beam crossing.

The port is opened with pyserial's ``serial_for_url``, so real devices (``/dev/ttyUSB0``), a pty's
slave side, ``loop://`` and ``socket://HOST:PORT`` all work.

Which character means which observation is a :class:`CharMap`. A map is written as
comma-separated entries; an entry without ``=`` names a preset for the labels not given
explicitly:

- ``case`` (the default): an undirected label ``a`` is the character ``a``; a directed label ``a``
  is ``a`` for a positive crossing and ``A`` (the other case) for a negative one.
- ``pair``: directed labels arrive as two raw beam breaks, the paper's Fig. 4: ``a`` then ``A`` is
  a positive crossing, ``A`` then ``a`` a negative one.
- ``LABEL=C``: the character ``C`` is a crossing of undirected ``LABEL``.
- ``LABEL=P/N``: directed ``LABEL``; ``P`` is a positive crossing, ``N`` a negative one.
- ``LABEL=XY``: directed ``LABEL`` as a pair; ``X`` then ``Y`` is positive, ``Y`` then ``X``
  negative.

So ``"case,door=d/D,hall=12"`` maps ``door`` by case, ``hall`` as the pair ``1``/``2`` and every
other one-character label by the ``case`` preset. Labels longer than one character need an entry.

Decoding never fails: carriage returns, newlines, spaces and tabs between characters are ignored;
any other byte that the map does not know is garbage, reported (runs of garbage together) with its
byte offset. In a pair, the first half followed by itself (``X X``: the body broke ``X`` and backed
out) or by anything other than its partner is an *unpaired half*, reported and not applied — which
is exactly right for the filter, since the body did not cross the pair.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qs

from beamfilter.errors import SourceError
from beamfilter.io.logs import Event
from beamfilter.io.sources.base import Item, Received, Rejected, Source, now
from beamfilter.observation import Observation
from beamfilter.words import Alphabet

__all__ = ["CharDecoder", "CharMap", "SerialSource", "open_serial"]

_IGNORED = frozenset(b"\r\n \t")
PRESETS = ("case", "pair")


def _char(text: str, where: str) -> str:
    if len(text) != 1 or not (0x21 <= ord(text) <= 0x7E):
        raise SourceError(f"{where}: {text!r} is not one printable ASCII character")
    return text


@dataclass(frozen=True)
class CharMap:
    """Characters ↔ observations for a CPLD-style serial stream (see the module docstring).

    ``single`` maps a character to ``(label, dir)`` (``dir`` ``None`` for undirected labels);
    ``pairs`` maps a directed label to its ``(first, second)`` characters, ``first`` then
    ``second`` being a positive crossing.

    Examples
    --------
    >>> abc = Alphabet({"a": False, "b": True, "c": True})
    >>> m = CharMap.parse("case,c=xy", abc)
    >>> m.single["a"], m.single["b"], m.single["B"], m.pairs["c"]
    (('a', None), ('b', 1), ('b', -1), ('x', 'y'))
    >>> m.encode(Observation("b", True)), m.encode(Observation("c", True))
    ('B', 'yx')
    """

    single: dict[str, tuple[str, int | None]]
    pairs: dict[str, tuple[str, str]]

    @classmethod
    def parse(cls, spec: str | None, alphabet: Alphabet) -> CharMap:
        """Build the map of ``spec`` (``None`` or ``""``: the ``case`` preset) for ``alphabet``.

        Raises
        ------
        SourceError
            For a bad entry, an unknown label, a character used twice, or a label left unmapped.
        """
        preset = "case"
        entries: dict[str, str] = {}
        for raw in (spec or "").split(","):
            part = raw.strip()
            if not part:
                continue
            if "=" not in part:
                if part not in PRESETS:
                    raise SourceError(f"--map: unknown preset {part!r} (known: case, pair)")
                preset = part
                continue
            label, _, chars = part.partition("=")
            label = label.strip()
            if label not in alphabet.directed:
                known = ", ".join(sorted(alphabet.directed)) or "none"
                raise SourceError(f"--map: entry {part!r} names unknown label {label!r} "
                                  f"(known: {known})")
            entries[label] = chars.strip()
        single: dict[str, tuple[str, int | None]] = {}
        pairs: dict[str, tuple[str, str]] = {}
        owner: dict[str, str] = {}

        def claim(ch: str, label: str) -> None:
            if ch in owner:
                raise SourceError(f"--map: character {ch!r} is used by both {owner[ch]!r} and "
                                  f"{label!r}")
            owner[ch] = label

        for label, directed in alphabet.directed.items():
            given = entries.get(label)
            where = f"--map entry for {label!r}"
            if given is not None:
                chars = given
            else:
                if len(label) != 1:
                    raise SourceError(f"--map: label {label!r} is longer than one character; "
                                      f"give it an entry such as {label}=x")
                other = label.swapcase()
                if directed and other == label:
                    raise SourceError(f"--map: directed label {label!r} has no other case; "
                                      f"give it an entry such as {label}=+/-")
                chars = label if not directed else (
                    f"{label}/{other}" if preset == "case" else f"{label}{other}")
            if not directed:
                claim(_char(chars, where), label)
                single[chars] = (label, None)
            elif "/" in chars:
                pos, _, neg = chars.partition("/")
                claim(_char(pos, where), label)
                claim(_char(neg, where), label)
                single[pos] = (label, 1)
                single[neg] = (label, -1)
            elif len(chars) == 2:
                first, second = _char(chars[0], where), _char(chars[1], where)
                if first == second:
                    raise SourceError(f"{where}: a pair needs two different characters")
                claim(first, label)
                claim(second, label)
                pairs[label] = (first, second)
            else:
                raise SourceError(f"{where}: directed label {label!r} needs P/N (two "
                                  f"characters, positive/negative) or XY (a pair), got {chars!r}")
        return cls(single, pairs)

    @property
    def characters(self) -> frozenset[str]:
        """Every character the map knows."""
        return frozenset(self.single) | frozenset(c for p in self.pairs.values() for c in p)

    def encode(self, observation: Observation) -> str:
        """The character(s) the hardware sends for one crossing (what the emulator writes)."""
        if observation.label in self.pairs:
            first, second = self.pairs[observation.label]
            return first + second if not observation.negative else second + first
        want: int | None = -1 if observation.negative else 1
        for ch, (label, d) in self.single.items():
            if label == observation.label and (d is None or d == want):
                return ch
        raise SourceError(f"the character map has no character for {observation}")

    def decoder(self, name: str) -> CharDecoder:
        """A fresh stateful decoder for one stream."""
        return CharDecoder(self, name)


class CharDecoder:
    """Bytes → items, keeping the state of half-seen pairs and garbage runs across reads.

    Examples
    --------
    >>> m = CharMap.parse("pair", Alphabet({"a": True, "b": False}))
    >>> d = m.decoder("demo")
    >>> items = d.feed(b"aA\\nb?!Aa", 0.0) + d.flush(0.0)
    >>> [(i.event.label, i.event.dir) if isinstance(i, Received) else i.reason for i in items]
    [('a', 1), ('b', None), 'garbage: 2 bytes not in the character map', ('a', -1)]
    """

    def __init__(self, charmap: CharMap, name: str) -> None:
        self.map = charmap
        self.name = name
        self.offset = 0
        self.garbage = 0
        self.unpaired = 0
        self._pair_of = {c: (label, k) for label, chars in charmap.pairs.items()
                         for k, c in enumerate(chars)}
        self._pending: tuple[str, int, int] | None = None  # (label, which half, offset)
        self._junk = bytearray()
        self._junk_at = 0

    def feed(self, data: bytes, received: float) -> list[Item]:
        """Decode ``data``; the result may hold back an unfinished pair or garbage run."""
        out: list[Item] = []
        single = self.map.single
        for byte in data:
            at = self.offset
            self.offset += 1
            if byte in _IGNORED:
                continue
            ch = chr(byte)
            if ch in single or ch in self._pair_of:
                self._end_junk(out, received)
            if ch in single:
                self._drop_pending(out, received, "unpaired half: followed by another beam")
                label, d = single[ch]
                out.append(Received(Event(label, d, t=received, source=self.name), received,
                                    f"byte {at}"))
            elif ch in self._pair_of:
                label, half = self._pair_of[ch]
                pending = self._pending
                if pending is not None and pending[0] == label:
                    self._pending = None
                    if pending[1] == half:
                        self.unpaired += 1
                        out.append(Rejected(self.name, f"byte {pending[2]}", ch + ch,
                                            f"unpaired half of {label!r}: broke one beam of the "
                                            "pair and backed out", received))
                    else:
                        d = 1 if pending[1] == 0 else -1
                        out.append(Received(Event(label, d, t=received, source=self.name),
                                            received, f"byte {pending[2]}"))
                else:
                    self._drop_pending(out, received, "unpaired half: followed by another beam")
                    self._pending = (label, half, at)
            else:
                if not self._junk:
                    self._junk_at = at
                self._junk.append(byte)
        return out

    def flush(self, received: float) -> list[Item]:
        """Report what is held back (call when the stream ends or goes quiet)."""
        out: list[Item] = []
        self._end_junk(out, received)
        self._drop_pending(out, received, "unpaired half: the stream ended")
        return out

    @property
    def holding(self) -> bool:
        return bool(self._junk) or self._pending is not None

    def _end_junk(self, out: list[Item], received: float) -> None:
        if not self._junk:
            return
        n = len(self._junk)
        self.garbage += n
        shown = bytes(self._junk[:40]).hex(" ") + (" …" if n > 40 else "")
        out.append(Rejected(self.name, f"byte {self._junk_at}", shown,
                            f"garbage: {n} byte{'s' if n > 1 else ''} not in the character map",
                            received, count=n))
        self._junk.clear()

    def _drop_pending(self, out: list[Item], received: float, why: str) -> None:
        if self._pending is None:
            return
        label, half, at = self._pending
        self._pending = None
        self.unpaired += 1
        ch = self.map.pairs[label][half]
        out.append(Rejected(self.name, f"byte {at}", ch, f"{why} ({label!r})", received))


class SerialSource(Source):
    """A serial port (or anything pyserial opens from a URL) carrying CPLD characters.

    Parameters
    ----------
    port
        An open ``serial.Serial``-like object (``read``, ``in_waiting``, ``timeout``).
    charmap
        How characters map to observations.
    name
        Source name for the events.
    quiet
        After this many seconds without bytes, a held-back garbage run or pair half is reported.
    """

    def __init__(self, port: Any, charmap: CharMap, *, name: str = "serial",
                 quiet: float = 0.5) -> None:
        self.port = port
        self.name = name
        self.finished = False
        self.decoder = charmap.decoder(name)
        self.quiet = quiet
        self._last_byte = time.monotonic()
        self._owns = True

    def poll(self, timeout: float) -> list[Item]:
        if self.finished:
            return []
        try:
            self.port.timeout = max(timeout, 0.0)
            data = self.port.read(1)
            if data:
                waiting = self.port.in_waiting
                if waiting:
                    data += self.port.read(waiting)
        except Exception as exc:  # pyserial raises several unrelated types
            self.finished = True
            at = now()
            # logged with the rejected inputs but not counted as one (count 0): it is the end
            # of the stream, not bad input
            return [*self.decoder.flush(at),
                    Rejected(self.name, f"byte {self.decoder.offset}", "",
                             f"the port failed and was closed ({exc})", at, count=0)]
        at = now()
        if data:
            self._last_byte = time.monotonic()
            return self.decoder.feed(data, at)
        if self.decoder.holding and time.monotonic() - self._last_byte >= self.quiet:
            return self.decoder.flush(at)
        return []

    def close(self) -> None:
        if self._owns:
            with contextlib.suppress(Exception):  # a dead port is not worth a report
                self.port.close()

    @property
    def stats(self) -> dict[str, int]:
        return {"bytes": self.decoder.offset, "garbage_bytes": self.decoder.garbage,
                "unpaired": self.decoder.unpaired}


def split_serial_url(url: str) -> tuple[str, dict[str, Any]]:
    """``/dev/ttyUSB0?baud=9600`` → ``("/dev/ttyUSB0", {"baudrate": 9600})``.

    ``baud`` (or ``baudrate``) is taken out of the query; pyserial's own URL schemes keep theirs
    (``loop://?logging=debug``), since they parse it themselves.

    Examples
    --------
    >>> split_serial_url("/dev/ttyUSB0?baud=9600")
    ('/dev/ttyUSB0', {'baudrate': 9600})
    >>> split_serial_url("loop://")
    ('loop://', {'baudrate': 9600})
    """
    base, _, query = url.partition("?")
    options: dict[str, Any] = {"baudrate": 9600}
    rest: list[str] = []
    for key, values in parse_qs(query, keep_blank_values=True).items():
        if key in ("baud", "baudrate"):
            try:
                options["baudrate"] = int(values[-1])
            except ValueError:
                raise SourceError(f"serial:{url}: baud must be an integer, got "
                                  f"{values[-1]!r}") from None
        else:
            rest.extend(f"{key}={v}" for v in values)
    if rest and "://" in base:
        base = base + "?" + "&".join(rest)
    elif rest:
        raise SourceError(f"serial:{url}: unknown option(s) {', '.join(rest)} (known: baud)")
    return base, options


def open_serial(url: str, charmap: CharMap, *, name: str | None = None,
                **kwargs: Any) -> SerialSource:
    """Open ``url`` with ``serial.serial_for_url`` and wrap it in a :class:`SerialSource`."""
    import serial

    base, options = split_serial_url(url)
    try:
        port = serial.serial_for_url(base, timeout=0.1, **options)
    except (serial.SerialException, ValueError) as exc:
        raise SourceError(f"cannot open serial port {base!r}: {exc}") from exc
    return SerialSource(port, charmap, name=name or f"serial:{base}", **kwargs)


def encode_word(word: Iterable[Observation], charmap: CharMap) -> bytes:
    """The bytes the hardware would send for a whole word (for tests and the emulator)."""
    return "".join(charmap.encode(o) for o in word).encode("ascii")

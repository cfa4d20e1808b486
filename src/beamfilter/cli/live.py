"""Live commands: watch a source, print a state file, emulate the hardware, write a report."""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import typer
from rich.console import Console

from beamfilter.cli import smart_home
from beamfilter.cli.common import (
    handles_errors,
    initial_ids,
    load,
    parse_point,
    print_json,
    print_notes,
    read_text_arg,
    stderr,
    stdout,
)
from beamfilter.cli.live_state import print_state, state_cmd, state_errors
from beamfilter.errors import BeamfilterError

ENV = typer.Argument(..., help="Environment GeoJSON file.")


def register(app: typer.Typer) -> None:
    app.command()(watch)
    app.command("state")(state_cmd)  # in cli/live_state.py
    app.command()(emulate)
    app.command()(report)


@handles_errors
def watch(
    env: str = ENV,
    source: str = typer.Option(..., "--source", "-s",
                               help="mqtt[s]://[USER@]HOST:PORT/TOPIC, serial:URL, file:PATH "
                                    "or -."),
    state: Path | None = typer.Option(None, "--state",
                                      help="SQLite state file (created when missing)."),
    serve: str | None = typer.Option(None, "--serve",
                                     help="Serve the web dashboard on HOST:PORT."),
    token: str | None = typer.Option(None, "--token",
                                     help="Dashboard token (required off 127.0.0.1)."),
    until_idle: float | None = typer.Option(None, "--until-idle", min=0,
                                            help="Exit after this many seconds without input."),
    debounce: float = typer.Option(0.0, "--debounce", min=0,
                                   help="Drop a repeat of a label within this many ms."),
    charmap: str | None = typer.Option(None, "--map",
                                       help="Serial character map: case, pair, LABEL=C, "
                                            "LABEL=P/N, LABEL=XY (comma-separated)."),
    start: str | None = typer.Option(None, help="Start point X,Y of the body."),
    initial: str | None = typer.Option(None, help="Comma-separated start region ids."),
    bounce: bool = typer.Option(False, help="Bounce tolerance (docs/filters.md)."),
    policy: str = typer.Option("reset", help="Impossible events: reset or skip."),
    log_format: str = typer.Option("auto", "--format",
                                   help="Files and stdin: auto, jsonl, csv or word."),
    follow: bool = typer.Option(False, "--follow", help="file: keep reading as it grows."),
    view: bool = typer.Option(True, "--view/--no-view",
                              help="The live terminal view (only on a terminal)."),
    json: bool = typer.Option(False, "--json", help="Print the final state as JSON."),
    checkpoint_every: int = typer.Option(1000, min=1,
                                         help="Save the filter state every N events."),
    durable: bool = typer.Option(True, "--durable/--fast",
                                 help="fsync every commit (survives power loss) or not "
                                      "(survives crashes of the process)."),
    no_count: bool = typer.Option(False, "--no-count",
                                  help="Do not count possible region sequences."),
    basepoint: str | None = typer.Option(None, help="Dashboard: homotopy classes and winding "
                                                    "numbers of the path as a loop at X,Y."),
    bodies: int | None = typer.Option(None, min=1, help="Dashboard: also follow N bodies."),
    bodies_start: str = typer.Option("any", help="Initial state of the bodies (any, "
                                                 "together, r1,r1, ...)."),
    reorder: float | None = typer.Option(None, "--reorder", min=0,
                                         help="Seconds an event may wait for earlier seqs "
                                              "(default 2 for MQTT, else 0)."),
    append: bool = typer.Option(False, "--append",
                                help="Add this source's events to a state file that watched "
                                     "another source."),
    devices: Path | None = typer.Option(None, "--devices",
                                        help="Smart-home device mapping (JSON); see "
                                             "docs/smart-home.md."),
    publish: str | None = typer.Option(None, "--publish",
                                       help="Publish the answers, with Home Assistant "
                                            "discovery, to mqtt://HOST:PORT/beamfilter/SITE."),
) -> None:
    """Watch a live source: filter every event, persist it, show the state as it changes.

    With --until-idle S the run ends after S seconds in which nothing arrived, whatever the
    source is doing (at the end of a file, while a broker is down); the dashboard stays up until
    then, or until Ctrl-C. See docs/live.md.
    """
    from beamfilter.io.sources import open_source, source_kind
    from beamfilter.live.server import Dashboard, check_access, parse_bind
    from beamfilter.live.store import Store
    from beamfilter.live.tracker import POLICIES
    from beamfilter.live.view import run_with_view
    from beamfilter.live.watcher import Watcher, WatcherSettings, offline_state

    if policy not in POLICIES:
        raise typer.BadParameter(f"must be one of {', '.join(POLICIES)}", param_hint="--policy")
    dash_bind = parse_bind(serve) if serve else None
    if dash_bind is not None:
        # before the state file is touched or the source opened (an MQTT session, a serial port)
        check_access(dash_bind[0], token)
    plan = load(env)
    kind = source_kind(source)
    # smart-home devices (docs/smart-home.md) pair their own edges into the plan's paired beams
    home = smart_home.prepare(plan, devices, debounce_ms=debounce, kind=kind)
    # never a bounce for a pair's own crossing, as in `filter` (docs/environments.md)
    settings = WatcherSettings(initial_ids(plan, initial, start), plan.bounce_labels(bounce),
                               policy)
    print_notes(plan)
    options: dict[str, Any] = {}
    if kind == "mqtt" and state is not None:
        from beamfilter.io.sources.mqtt import parse_mqtt_url, session_client_id

        spec = parse_mqtt_url(source)
        if spec.client_id is None:
            # the same state file resumes the same broker session (messages queued meanwhile)
            options["client_id"] = session_client_id(str(state.resolve()), spec.topic)
    src = smart_home.open_device_source(home, source, **options) if home is not None else \
        open_source(source, alphabet=plan.alphabet, charmap=charmap,
                    follow=True if follow else None,
                    format=None if log_format == "auto" else log_format, **options)
    if plan.paired and home is None:
        from beamfilter.io.sources.paired import PairedSource

        # the beams report both members of a pair: one directed crossing, as `filter` reads it
        src = PairedSource(src, plan.pairs, plan.alphabet)
        if reorder:
            stderr.print("warning: --reorder does not apply to a plan with paired beams: their "
                         "events are paired in arrival order (docs/live.md)")
        reorder = 0.0
    try:
        store = Store(state, synchronous="FULL" if durable else "NORMAL")
    except BaseException:
        src.close()
        raise
    try:
        store.verify()  # a damaged page is found now, not when a batch needs it
    except BaseException:
        store.close()
        src.close()
        raise
    if src.status is not None and src.status.startswith("waiting for"):
        stderr.print(f"{src.name}: {src.status} (following it)")
    if debounce > 0 and not src.timed_arrivals:
        stderr.print(f"warning: {source}: --debounce only looks at the events' own 't' here; "
                     "events without 't' are not debounced (lines of a file arrive together)")
    dashboard = None
    answers = None
    if basepoint is not None or bodies is not None:
        from beamfilter.live.answers import LiveAnswers

        answers = LiveAnswers(plan.graph, bodies=bodies, bodies_start=bodies_start,
                              basepoint=parse_point(basepoint, "--basepoint")
                              if basepoint else None)
    if kind == "mqtt" and not src.wait_connected(3.0):  # type: ignore[attr-defined]
        why = getattr(src, "last_error", None) or "no answer"
        # src.name: the URL without its password
        stderr.print(f"warning: {src.name}: not connected to the broker yet ({why}); "
                     "retrying while it watches")
    publisher = None
    try:
        with state_errors(state):
            # devices are debounced by their hold time (the mapping's, or --debounce) instead
            watcher = Watcher(plan, src, store, settings=settings,
                              debounce=0.0 if home is not None else debounce / 1000.0,
                              checkpoint_every=checkpoint_every,
                              count=not no_count,
                              reorder=reorder if reorder is not None else
                              (2.0 if kind == "mqtt" else 0.0), answers=answers,
                              append=append)

        def stop(signum: int, frame: Any) -> None:
            watcher.stop()

        # before anything is published or served: a SIGTERM from then on ends the run cleanly
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, stop)
        publisher = smart_home.start_publisher(publish, store, plan)
        if publisher is not None:
            watcher.on_change = smart_home.chain(watcher.on_change, publisher.on_change)
            publisher.update(watcher.snapshot())
        if watcher.replayed:
            stderr.print(f"resumed {state}: re-applied {watcher.replayed} logged event(s) "
                         "after the last checkpoint")
        if dash_bind is not None:
            dashboard = Dashboard(watcher, plan.decomposition, host=dash_bind[0],
                                  port=dash_bind[1], token=token,
                                  title=Path(env).stem).start()
            stderr.print(f"dashboard: {dashboard.url}")
        live = view and stdout.is_terminal and not json
        if dashboard is not None and until_idle is None and not src.finished:
            stderr.print("the dashboard stays up until Ctrl-C")
        try:
            with state_errors(state):
                run_with_view(watcher, stdout, until_idle=until_idle, live=live)
                if dashboard is not None and until_idle is None:
                    # a finite source is done, but its dashboard is what the user looks at
                    watcher.stopping.wait()
        except KeyboardInterrupt:
            stderr.print("interrupted; state saved")
        with state_errors(state):
            watcher.checkpoint()
            # the same document as `beamfilter state --json` (exact counts at any size)
            result = offline_state(plan.graph, store)
        never = kind == "mqtt" and getattr(src, "connects", 1) == 0
    finally:
        if dashboard is not None:
            dashboard.stop()
        if publisher is not None:
            publisher.close()
        with contextlib.suppress(Exception):
            src.close()
        store.close()
    if never:
        why = getattr(src, "last_error", None) or "no answer"
        raise BeamfilterError(f"{src.name}: never connected to the broker ({why}); nothing was "
                              "watched")
    if json:
        print_json(result)
    elif not (view and stdout.is_terminal):
        print_state(result)


@handles_errors
def emulate(
    env: str = ENV,
    to: str = typer.Option(..., "--to", help="serial:URL, a pyserial URL, pty, "
                                             "mqtt[s]://[USER@]HOST:PORT/TOPIC, file:PATH "
                                             "or -."),
    steps: int = typer.Option(40, min=1, help="Segments of the simulated path."),
    events: int | None = typer.Option(None, min=0,
                                      help="Exactly this many crossings (a loop, repeated)."),
    seed: int | None = typer.Option(None, help="Random seed."),
    rate: float = typer.Option(20.0, min=0, help="Crossings per second (0: as fast as "
                                                 "possible)."),
    charmap: str | None = typer.Option(None, "--map", help="Serial character map."),
    garbage: float = typer.Option(0.0, min=0, max=1,
                                  help="Serial: chance of a noise byte after each crossing; "
                                       "--dialect: chance of a flap."),
    source_name: str = typer.Option("emulator", help="JSON targets: the events' source."),
    start_seq: int = typer.Option(0, min=0, help="JSON targets: the first seq."),
    qos: int = typer.Option(1, min=0, max=1, help="MQTT QoS."),
    wait: float = typer.Option(0.0, min=0, help="pty: wait up to this many seconds for a "
                                                "reader to open the port before sending."),
    json: bool = typer.Option(False, "--json", help="Print what was sent as JSON."),
    dialect: str | None = typer.Option(None, "--dialect",
                                       help="Publish as smart-home devices: zigbee2mqtt or "
                                            "esphome (needs a device mapping)."),
    devices: Path | None = typer.Option(None, "--devices",
                                        help="--dialect: the device mapping (JSON)."),
) -> None:
    """Play a simulated body as the paper's hardware would: serial characters, MQTT, JSON."""
    from beamfilter.live.emulator import emulate as run_emulator
    from beamfilter.words import format_word

    plan = load(env)
    if seed is None:
        import secrets

        seed = secrets.randbelow(2**31)
        # said before anything is sent: a run cut short can be played again the same way
        stderr.print(f"seed {seed} (repeat this run with --seed {seed})")
    if dialect is not None:
        from beamfilter.live.dialects import DIALECTS

        if dialect not in DIALECTS:
            raise typer.BadParameter(f"must be one of {', '.join(DIALECTS)}",
                                     param_hint="--dialect")

    def announce(path: str) -> None:
        stderr.print(f"pty: connect with --source serial:{path}")

    # the hardware reports each beam, both members of a pair included: the beams as they are
    res = smart_home.emulate_devices(plan, to, dialect, devices, steps=steps, seed=seed,
                                     events=events, rate=rate, flap=garbage) \
        if dialect is not None else \
        run_emulator(plan.beams_decomposition, to, steps=steps, seed=seed, events=events,
                     rate=rate, charmap=charmap, garbage=garbage, source_name=source_name,
                     start_seq=start_seq, qos=qos, announce=announce, wait=wait)
    if plan.paired and dialect is None:
        # the true regions, named as every other command names them
        res = dataclasses.replace(res, regions=tuple(plan.plan_region(r) for r in res.regions))
    if json:
        print_json({"seed": seed, "sent": res.sent, "word": [str(o) for o in res.word[:res.sent]],
                    "regions": list(res.regions[:res.sent + 1]),
                    "garbage_bytes": res.garbage_bytes, "seconds": res.seconds})
        return
    out = stdout if to != "-" else stderr
    out.print(f"sent {res.sent} crossing(s) to {to} in {res.seconds:.2f} s"
              + (f", {res.garbage_bytes} noise byte(s)" if res.garbage_bytes else ""))
    shown = format_word(res.word[:20]) + (" …" if res.sent > 20 else "")
    out.print(f"word: {shown or '(empty)'}")
    if res.regions:
        out.print(f"true region at the end: {res.regions[res.sent]}")


@handles_errors
def report(
    env: str = ENV,
    word: str | None = typer.Argument(None, help="A sensor word ('-' reads standard input)."),
    log: Path | None = typer.Option(None, "--log",
                                    help="An event log (JSON Lines, CSV, word) or a state file."),
    output: Path = typer.Option(..., "-o", "--output", help="The HTML file to write."),
    start: str | None = typer.Option(None, help="Start point X,Y."),
    initial: str | None = typer.Option(None, help="Comma-separated start region ids."),
    bounce: bool = typer.Option(False, help="Bounce tolerance."),
    policy: str = typer.Option("reset", help="Impossible events: reset or skip."),
    basepoint: str | None = typer.Option(None, help="Basepoint X,Y: add the homotopy classes "
                                                    "and winding numbers of the loop."),
    title: str | None = typer.Option(None, help="Page title."),
) -> None:
    """Write one self-contained HTML report: plan, step slider, events and summaries."""
    from beamfilter.live.report import build_report, log_input, report_html, word_input
    from beamfilter.live.tracker import POLICIES

    if (word is None) == (log is None):
        raise typer.BadParameter("give a WORD or --log FILE (one of them)")
    if policy not in POLICIES:
        raise typer.BadParameter(f"must be one of {', '.join(POLICIES)}", param_hint="--policy")
    plan = load(env)
    start_ids = initial_ids(plan, initial, start)
    print_notes(plan)
    # with the plan, words and logs are paired; a state file holds paired events already
    data = (word_input(read_text_arg(word), plan, bounce=bounce) if word is not None
            else log_input(log, plan, bounce=bounce) if log is not None else None)
    assert data is not None
    if data.rejected and not data.events:
        # nothing to report but the errors: a report of an empty run would hide them
        first = data.rejected[0]
        more = f" (and {len(data.rejected) - 1} more)" if len(data.rejected) > 1 else ""
        raise BeamfilterError(f"{data.name}: no event could be read; {first['position']}: "
                              f"{first['reason']}{more}")
    bp = parse_point(basepoint, "--basepoint") if basepoint else None
    rep = build_report(plan, data, initial=start_ids, bounce=bounce, policy=policy,
                       basepoint=bp)
    name = title or f"{Path(plan.title).stem}: {data.name}"
    output.write_text(report_html(plan.graph, rep, title=name), encoding="utf-8")
    s = rep["summary"]
    stderr.print(f"wrote {output}: {s['events']} event(s), "
                 f"{'consistent' if s['consistent'] else 'inconsistent'}, "
                 f"possible at the end: {' '.join(s['final']) or '—'}")


# --------------------------------------------------------------------------------------------
# make demo

def demo(console: Console, outdir: Path) -> None:
    """A live run with no hardware and no broker: the emulator writes CPLD characters (with
    some line noise) into an in-process ``loop://`` serial port, the watcher reads them into a
    SQLite state file, and the state and an HTML report are written into ``outdir``."""
    import serial

    from beamfilter import examples
    from beamfilter.io.sources.serial import CharMap, SerialSource
    from beamfilter.live.counts import format_count
    from beamfilter.live.emulator import emulate as run_emulator
    from beamfilter.live.report import ReportData, build_report, report_html
    from beamfilter.live.store import Store
    from beamfilter.live.watcher import Watcher, offline_state

    outdir.mkdir(parents=True, exist_ok=True)
    name, plan = "fig3b", examples.plan("fig3b")
    console.rule("[bold]Live run: emulator → serial loop:// → watcher → SQLite")
    state_path = outdir / "live-demo.sqlite"
    for suffix in ("", "-wal", "-shm"):
        Path(str(state_path) + suffix).unlink(missing_ok=True)
    port = serial.serial_for_url("loop://", timeout=0.05)
    charmap = CharMap.parse(None, plan.alphabet)
    source = SerialSource(port, charmap, name="serial:loop://", quiet=0.05)
    store = Store(state_path, synchronous="NORMAL")
    result: dict[str, Any] = {}

    def hardware() -> None:
        result["res"] = run_emulator(plan.decomposition, port, seed=11, events=300, rate=3000,
                                     garbage=0.05)

    sender = threading.Thread(target=hardware, name="demo-emulator")
    watcher = Watcher(plan, source, store, checkpoint_every=100)
    sender.start()
    # idle is no input for a while: on a busy machine the emulator may take longer than that to
    # start writing, so keep watching while it runs, and once more after it is done
    deadline = time.monotonic() + 60
    while sender.is_alive() and time.monotonic() < deadline:
        watcher.run(until_idle=0.5)
    watcher.run(until_idle=0.3)
    sender.join(timeout=30)
    store.close()
    res = result["res"]
    check = Store(state_path, readonly=True)
    try:
        final = offline_state(plan.graph, check)
    finally:
        check.close()
    console.print(f"{name}: the emulator sent {res.sent} crossings as characters "
                  f"({''.join(charmap.encode(o) for o in res.word[:24])}…) plus "
                  f"{res.garbage_bytes} noise bytes")
    console.print(f"  watcher: {final['events']} events applied, {final['rejected']} garbage "
                  f"bytes rejected and counted; state file {state_path.name}")
    console.print(f"  possible regions now: [bold]{' '.join(final['possible'])}[/] "
                  f"(the body is really in {res.final_region}); "
                  f"possible sequences {format_count(final['sequences'])}")
    data = ReportData(res.word, [{"observation": str(o)} for o in res.word[:60]], [],
                      "emulated")
    data.word = res.word[:60]
    rep = build_report(plan, data)
    html = outdir / "live-report.html"
    html.write_text(report_html(plan.graph, rep, title=f"{name}: first 60 emulated events"),
                    encoding="utf-8")
    console.print(f"  wrote {html.name} (step slider over the first 60 events)")
    if sys.stdout.isatty():
        console.print("  try: beamfilter watch ENV --source serial:loop:// --serve 127.0.0.1:8000")

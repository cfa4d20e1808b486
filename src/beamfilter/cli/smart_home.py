"""Smart-home glue for the live commands, and the ``devices`` and ``unpublish`` commands.

``watch --devices FILE`` (or a plan whose beams carry ``device`` properties) reads Zigbee2MQTT,
ESPHome or Tasmota devices instead of beamfilter's own events; ``watch --publish URL`` publishes
the answers with Home Assistant discovery; ``emulate --dialect`` plays a body as those devices.
The hooks in :mod:`beamfilter.cli.live` call the functions here. See ``docs/smart-home.md``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer
from rich.table import Table

from beamfilter.cli.common import handles_errors, load, print_json, stderr, stdout
from beamfilter.errors import BeamfilterError
from beamfilter.io.sources.base import Source
from beamfilter.io.sources.devices import DeviceMap, load_device_map
from beamfilter.plan import Plan

ENV = typer.Argument(..., help="Environment GeoJSON file.")
#: The state file's ``meta`` key remembering where a watcher published (to clear it later).
PUBLISHED_KEY = "smart_home_published"
DEVICE_COLOUR = "#7b3294"


def register(app: typer.Typer) -> None:
    app.command()(devices)
    app.command()(unpublish)


@dataclass(frozen=True)
class Home:
    """A watch or emulation over devices: the mapping and the plan it filters over (whose graph
    is that of the paired environment when the plan declares pairs)."""

    devices: DeviceMap
    plan: Plan


def _plan_data(path: str) -> dict[str, Any] | None:
    if path in ("-", ""):
        return None
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None  # load() reported it already
    return data if isinstance(data, dict) else None


def prepare(plan: Plan, devices: Path | None, *, debounce_ms: float = 0.0,
            site: str | None = None, kind: str = "mqtt") -> Home | None:
    """The device mapping of a run, or ``None`` when nothing maps a device (or the source is
    not MQTT, whose logs are beamfilter's own events)."""
    if kind != "mqtt":
        if devices is not None:
            raise typer.BadParameter("devices are read from MQTT: give --source mqtt://...",
                                     param_hint="--devices")
        return None
    hold = debounce_ms / 1000.0 if debounce_ms > 0 else None
    mapping = load_device_map(plan.environment, plan=_plan_data(plan.name), path=devices,
                              hold=hold, site=site)
    if mapping is None:
        if devices is not None:
            raise BeamfilterError(f"{devices}: maps no device")
        return None
    return Home(mapping, plan)


def open_device_source(home: Home, source: str, **options: Any) -> Source:
    """The device source for ``--source mqtt://...`` (its topic is the subscription filter)."""
    from beamfilter.io.sources import source_kind
    from beamfilter.io.sources.device_mqtt import DeviceMqttSource
    from beamfilter.io.sources.mqtt import parse_mqtt_url

    if source_kind(source) != "mqtt":
        raise BeamfilterError(f"devices are read from MQTT: --source must be mqtt://HOST:PORT/"
                              f"FILTER (such as zigbee2mqtt/#), got {source!r}")
    return DeviceMqttSource(parse_mqtt_url(source), home.devices, **options)


def start_publisher(publish: str | None, store: Any, plan: Plan) -> Any:
    """Start publishing to ``publish``; without it, clear what this state file published last
    time (``--publish`` removed). Returns the :class:`~beamfilter.live.publish.Publisher` or
    ``None``."""
    from beamfilter import __version__
    from beamfilter.live.publish import Publisher, clear_site, parse_publish_url

    before = store.meta(PUBLISHED_KEY) or None
    target = parse_publish_url(publish) if publish is not None else None
    if before and before != publish:
        old = parse_publish_url(before)
        try:
            topics = clear_site(old, timeout=3.0)
        except BeamfilterError as exc:  # the next run tries again: the state file keeps it
            stderr.print(f"warning: could not clear what this state file published to "
                         f"{old.spec.name}: {exc}")
        else:
            store.set_meta(PUBLISHED_KEY, "")
            stderr.print(f"--publish {'changed' if publish else 'is gone'}: cleared "
                         f"{len(topics)} retained topic(s) of {old.spec.name}")
    if target is None:
        return None
    publisher = Publisher(target, list(plan.region_ids),
                          version=__version__, timeout=3.0).start()
    if not publisher.connected.is_set():
        stderr.print(f"warning: {target.spec.name}: not connected yet "
                     f"({publisher.last_error or 'no answer'}); publishing when it is")
    store.set_meta(PUBLISHED_KEY, publish)
    return publisher


def chain(first: Any, second: Any) -> Any:
    """One ``on_change`` callback calling both (either may be ``None``)."""
    if first is None or second is None:
        return first or second

    def both(watcher: Any) -> None:
        first(watcher)
        second(watcher)

    return both


def emulate_devices(plan: Plan, to: str, dialect: str, devices: Path | None, *,
                    steps: int, seed: int | None, events: int | None, rate: float,
                    flap: float) -> Any:
    """``emulate --dialect``: a simulated body's crossings as device messages."""
    from beamfilter.live.dialects import device_messages, send_device_messages
    from beamfilter.live.emulator import EmulationResult, emulation_path

    home = prepare(plan, devices)
    if home is None:
        raise BeamfilterError(f"{plan.name}: --dialect needs devices: give --devices FILE or "
                              "'device' properties on the plan's beams")
    if rate <= 0:
        raise typer.BadParameter("devices need time between their states: give a rate > 0 "
                                 "(at most 2 with the default hold time)", param_hint="--rate")
    if not to.startswith(("mqtt://", "mqtts://")):
        raise typer.BadParameter("--dialect publishes to a broker: --to mqtt://HOST:PORT",
                                 param_hint="--to")
    import time

    started = time.monotonic()
    word, regions = emulation_path(home.plan.decomposition, steps=steps, seed=seed,
                                   events=events)
    sent = send_device_messages(to, device_messages(home.devices, word, dialect, rate=rate,
                                                    seed=seed, flap=flap))
    stderr.print(f"{dialect}: {sent} message(s) for {len(word)} crossing(s)")
    return EmulationResult(word, regions, len(word), 0, time.monotonic() - started)


@handles_errors
def devices(
    env: str = ENV,
    devices_file: Path | None = typer.Option(None, "--devices", help="Device mapping file."),
    publish: str | None = typer.Option(None, "--publish",
                                       help="Also show the Home Assistant discovery "
                                            "configurations for mqtt://HOST/beamfilter/SITE."),
    json_out: bool = typer.Option(False, "--json", help="Print JSON."),
    plot: Path | None = typer.Option(None, "--plot",
                                     help="Draw the plan the watcher filters over, with the "
                                          "devices on their beams (.png or .svg)."),
) -> None:
    """Show the device mapping of a plan: devices, beams, topics, pairs (and discovery)."""
    from beamfilter.live.publish import discovery_configs, parse_publish_url

    plan = load(env)
    home = prepare(plan, devices_file)
    if home is None:
        raise BeamfilterError(f"{env}: no beam has a device; give --devices FILE")
    if plot is not None:
        _plot_devices(home, str(plot))
        stderr.print(f"wrote {plot}")
    data: dict[str, Any] = home.devices.to_json()
    data["subscribe"] = home.devices.topics()
    data["regions"] = list(plan.region_ids)
    if publish is not None:
        from beamfilter import __version__

        target = parse_publish_url(publish)
        data["discovery"] = discovery_configs(target, data["regions"], version=__version__)
        data["state_topic"] = target.state_topic
        data["availability_topic"] = target.availability_topic
    if json_out:
        print_json(data)
        return
    table = Table(title="devices")
    for col in ("device", "beam", "label", "state topic", "field", "broken", "availability"):
        table.add_column(col, overflow="fold")
    for d in home.devices.devices:
        table.add_row(d.name, d.beam, d.label, d.topic, d.field or "(payload)",
                      json.dumps(d.broken), d.availability or "—")
    stdout.print(table)
    for label, (first, second) in home.devices.pairs.items():
        stdout.print(f"pair {label}: {first} then {second} is {label}, {second} then {first} "
                     f"is {label}' (within {home.devices.pair_gap:g} s)")
    stdout.print(f"hold time {1000 * home.devices.hold:g} ms; regions "
                 f"{' '.join(data['regions'])}")
    if publish is not None:
        stdout.print(f"state: {data['state_topic']}  availability: "
                     f"{data['availability_topic']}")
        for topic in data["discovery"]:
            stdout.print(f"discovery: {topic}")


@handles_errors
def unpublish(
    url: str = typer.Argument(..., help="The --publish URL: mqtt://HOST:PORT/beamfilter/SITE."),
    timeout: float = typer.Option(10.0, min=0.1, help="Seconds to wait for the broker."),
) -> None:
    """Remove a site from Home Assistant: clear its retained discovery configurations, state
    and availability."""
    from beamfilter.live.publish import clear_site, parse_publish_url

    target = parse_publish_url(url)
    topics = clear_site(target, timeout=timeout)
    for t in topics:
        stdout.print(f"cleared {t}")


def _plot_devices(home: Home, path: str) -> None:
    """The plan the watcher filters over (pairs as one directed beam) with each device's name
    beside the beam it watches (a pair's two members drawn thin, where they really are)."""
    from beamfilter.plotting import plot_environment, save_figure

    ax = plot_environment(home.plan.decomposition,
                          title="regions the watcher reports, and the devices on the beams")
    beams = {b.id: b for b in home.plan.environment.beams}
    xmin, xmax = ax.get_xlim()
    ymin, ymax = ax.get_ylim()
    size = max(xmax - xmin, ymax - ymin)
    paired = {name for pair in home.devices.pairs.values() for name in pair}
    seconds = {pair[1] for pair in home.devices.pairs.values()}
    for d in home.devices.devices:
        b = beams[d.beam]
        if d.name in paired:
            ax.plot([b.p[0], b.q[0]], [b.p[1], b.q[1]], color=DEVICE_COLOUR, lw=0.8, ls="--",
                    zorder=6)
        ux, uy = b.direction
        # a quarter along the beam (its label sits in the middle), on its left side; the
        # second member of a pair on its right, so that the two names do not overlap
        x = b.p[0] + 0.25 * (b.q[0] - b.p[0])
        y = b.p[1] + 0.25 * (b.q[1] - b.p[1])
        off = (-0.07 if d.name in seconds else 0.07) * size
        ax.annotate(f"{d.name}\n({d.dialect})", (x - uy * off, y + ux * off), fontsize=7,
                    ha="center", va="center", color=DEVICE_COLOUR, zorder=9,
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": DEVICE_COLOUR,
                          "lw": 0.5})
    save_figure(ax, path)

"""The io layer: files and streams in, values out (docs/environments.md, docs/filters.md,
docs/live.md).

It owns reading and writing environments as GeoJSON (:mod:`~beamfilter.io.geojson`), event logs
in JSON Lines, CSV or word text (:mod:`~beamfilter.io.logs`), question filters as KISS2
(:mod:`~beamfilter.io.kiss2`), and the live event sources -- serial ports, MQTT topics, files,
standard input, device mappings -- in :mod:`beamfilter.io.sources`. The word syntax itself is
below every layer (:mod:`beamfilter.words`). It sits above the filters and the topology and below
the plan, the live service and the CLI, which take what it reads (CONTRIBUTING.md).
"""

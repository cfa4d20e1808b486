"""Live runs (docs/live.md): watching a source with a crash-safe state file, the web dashboard, the
hardware emulator and self-contained HTML reports.

The layer owns everything that runs for a long time or serves a browser: it takes a
:class:`~beamfilter.Plan` and a source from :mod:`beamfilter.io.sources`, and is read only by the
batch runner and the CLI above it (CONTRIBUTING.md).

- :mod:`beamfilter.live.store`: the SQLite state file (write-ahead event log + checkpoints);
  its tables in :mod:`beamfilter.live.schema`, its queries in :mod:`beamfilter.live.queries`.
- :mod:`beamfilter.live.tracker`: the region filter with a policy for impossible events.
- :mod:`beamfilter.live.watcher`: the loop source → store → filter.
- :mod:`beamfilter.live.replay`: what a state file says, without a watcher (``beamfilter state``).
- :mod:`beamfilter.live.snapshot`: what a view reads, as a typed value with its JSON.
- :mod:`beamfilter.live.view`: the terminal view.
- :mod:`beamfilter.live.server`: the read-only web dashboard (server-sent events).
- :mod:`beamfilter.live.plan`: the floor plan as SVG.
- :mod:`beamfilter.live.report`: one-file HTML reports with a step slider.
- :mod:`beamfilter.live.emulator`: plays a simulated body as the paper's hardware would.
"""

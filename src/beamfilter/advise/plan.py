"""The advisor's answer: the beams it adds, why, and the plan that results.

An :class:`Advice` holds the new plan as an :class:`~beamfilter.environment.Environment` (the
user's features as given, plus the proposed beams) and, for writing, the GeoJSON the user gave:
:meth:`Advice.to_geojson` keeps every input feature as it was and appends the proposed beams with
``"added": true`` (and ``"reason"``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from beamfilter.environment import Beam, Environment

__all__ = ["AddedBeam", "Advice", "fresh_names", "with_beams"]


@dataclass(frozen=True)
class AddedBeam:
    """One proposed beam: ``p → q`` (a ray from ``p`` through ``q`` when ``ray``), and why."""

    beam: Beam
    reason: str
    joins: tuple[str, str] = ("", "")  # what its two ends are mounted on

    @property
    def length(self) -> float:
        """Length of the segment (for a ray: up to the box around the plan, docs/advise.md)."""
        return math.dist(self.beam.p, self.beam.q)

    def to_json(self) -> dict[str, Any]:
        b = self.beam
        return {"id": b.id, "label": b.label, "directed": b.directed, "ray": b.ray,
                "pair": b.pair, "p": list(b.p), "q": list(b.q), "length": self.length,
                "joins": list(self.joins), "reason": self.reason}


@dataclass(frozen=True)
class Advice:
    """What the advisor proposes for one goal.

    Attributes
    ----------
    goal
        ``"sufficient"``, ``"perfect"``, ``"ddd"`` or ``"tight"``.
    environment
        The new plan (unresolved: the user's features plus the added beams).
    added
        The proposed beams, in the order they were chosen.
    removed
        Ids of existing beams the plan drops (``perfect`` without ``keep``).
    relabeled
        Existing beam id → its new label (``ddd``: beams that shared a label).
    already_met
        The goal held before anything was added.
    achieved
        What the decomposition of the new plan confirms, in words (``"sufficient"``,
        ``"perfect"``, ...).
    exact
        Whether the answer is provably optimal (see docs/advise.md for each goal's argument).
    notes
        Anything the user should know: limits met on the way, problems no beam can fix.
    curve
        For ``tight``: one row per beams-added count, with the ambiguity measures.
    """

    goal: str
    environment: Environment
    added: tuple[AddedBeam, ...] = ()
    removed: tuple[str, ...] = ()
    relabeled: Mapping[str, str] = field(default_factory=dict)
    already_met: bool = False
    achieved: str = ""
    exact: bool = True
    notes: tuple[str, ...] = ()
    curve: tuple[Mapping[str, float], ...] = ()

    @property
    def total_length(self) -> float:
        return sum(a.length for a in self.added)

    def to_json(self) -> dict[str, Any]:
        return {
            "goal": self.goal,
            "already_met": self.already_met,
            "achieved": self.achieved,
            "exact": self.exact,
            "added": [a.to_json() for a in self.added],
            "total_length": self.total_length,
            "removed": list(self.removed),
            "relabeled": dict(self.relabeled),
            "notes": list(self.notes),
            "curve": [dict(row) for row in self.curve],
        }

    def to_geojson(self, original: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The new plan as GeoJSON: ``original``'s features untouched (except beams removed or
        relabeled by the advice), then the added beams with ``"added": true``."""
        from beamfilter.io.geojson import beam_feature, environment_to_geojson

        if original is None:
            base = self.environment
            keep = {b.id for b in base.beams} - {a.beam.id for a in self.added}
            original = environment_to_geojson(replace(
                base, beams=tuple(b for b in base.beams if b.id in keep), original=None))
        feats = []
        removed = set(self.removed)
        for feat in original.get("features", []):
            if feat.get("id") in removed:
                continue
            if feat.get("id") in self.relabeled:
                old = dict(feat.get("properties") or {})
                old["was_label"] = old.get("label", feat.get("id"))
                old["label"] = self.relabeled[feat["id"]]
                feat = {**feat, "properties": old}
            feats.append(feat)
        feats.extend(beam_feature(a.beam, added=True, reason=a.reason) for a in self.added)
        return {**{k: v for k, v in original.items() if k != "features"}, "features": feats}


def fresh_names(env: Environment, n: int, prefix: str = "n") -> list[str]:
    """``n`` ids, each also usable as a label, that no feature or label of ``env`` uses."""
    taken = {b.id for b in env.beams} | {b.label for b in env.beams} | {
        o.id for o in env.obstacles} | {lm.id for lm in env.landmarks} | {env.boundary_id}
    out: list[str] = []
    k = 1
    while len(out) < n:
        name = f"{prefix}{k}"
        if name not in taken:
            out.append(name)
        k += 1
    return out


def with_beams(env: Environment, beams: Sequence[Beam],
               drop: Sequence[str] = (), relabel: Mapping[str, str] | None = None) -> Environment:
    """The user's plan (``env.original``) with ``beams`` added, ``drop`` removed, relabeled."""
    base = env.original if env.original is not None else env
    relabel = relabel or {}
    kept = tuple(replace(b, label=relabel.get(b.id, b.label)) for b in base.beams
                 if b.id not in set(drop))
    return replace(base, beams=kept + tuple(beams), resolved=False, frame=None, original=None)



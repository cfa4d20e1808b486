"""Environment files: GeoJSON ``FeatureCollection`` in plane coordinates (docs/environments.md).

``load_environment`` reads and validates; ``dump_environment`` writes the original (unresolved)
features back, so ``load ∘ dump`` is the identity on environments.

Besides the properties of docs/environments.md, a beam may carry ``pair``: the ``id`` of a parallel
undirected beam that, together with this one, acts as one directed beam (docs/filters.md, paper Fig.
4).

Files written by GIS tools are read as they come (docs/environments.md, "GeoJSON dialects"): a
UTF-8 byte order mark, 3-D positions (the height is ignored), ``null`` properties (as if absent,
which is how GDAL writes unset fields), integer feature ids, and features without an ``id``
(named by their ``id``, ``fid`` or ``name`` property, else ``beam1``, ``obstacle2`` … by kind and
position in the file). A ``crs`` member is ignored: coordinates are plane coordinates.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from os import PathLike
from pathlib import Path
from typing import Any

from beamfilter.environment import Beam, Environment, Landmark, Obstacle, Point2, validate
from beamfilter.errors import InvalidEnvironmentError

__all__ = ["beam_feature", "dump_environment", "environment_from_geojson", "environment_to_geojson",
           "load_environment"]

_KINDS = {"boundary": "Polygon", "obstacle": "Polygon", "beam": "LineString",
          "landmark": "Point"}


def load_environment(source: str | PathLike[str] | Mapping[str, Any]) -> Environment:
    """Read an environment from a GeoJSON file path, a JSON text or a parsed mapping, validated.

    Examples
    --------
    >>> env = load_environment('''{"type": "FeatureCollection", "features": [
    ...   {"type": "Feature", "id": "a", "properties": {"kind": "beam", "directed": true},
    ...    "geometry": {"type": "LineString", "coordinates": [[0, 0], [0, 1]]}}]}''')
    >>> env.beams[0].label, env.beams[0].directed, env.bounded
    ('a', True, False)
    """
    if isinstance(source, Mapping):
        data: Any = source
        name = "<mapping>"
    else:
        text = str(source)
        if isinstance(source, str) and text.lstrip().startswith("{"):
            name = "<text>"
        else:
            path = Path(source)
            name = str(path)
            try:
                text = path.read_text(encoding="utf-8-sig")
            except OSError as exc:
                raise InvalidEnvironmentError(None, f"cannot read {name}: {exc.strerror}") from exc
            except UnicodeDecodeError as exc:
                raise InvalidEnvironmentError(
                    None, f"{name} is not UTF-8 text (byte {exc.start})") from exc
        text = text.removeprefix("\ufeff")
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InvalidEnvironmentError(
                None, f"{name} is not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
            ) from exc
    return validate(environment_from_geojson(data))


def environment_from_geojson(data: Any) -> Environment:
    """Build an (unvalidated) :class:`Environment` from parsed GeoJSON."""
    if not isinstance(data, Mapping) or data.get("type") != "FeatureCollection":
        raise InvalidEnvironmentError(None, "expected a GeoJSON FeatureCollection")
    features = data.get("features")
    if not isinstance(features, list):
        raise InvalidEnvironmentError(None, "FeatureCollection has no 'features' list")
    boundary: tuple[Point2, ...] | None = None
    boundary_id = "boundary"
    obstacles: list[Obstacle] = []
    beams: list[Beam] = []
    landmarks: list[Landmark] = []
    seen: set[str] = set()
    ids = _feature_ids(features)
    for n, feat in enumerate(features):
        kind, geom, props = _feature_parts(feat, n)
        fid = ids[n]
        if fid in seen:
            raise InvalidEnvironmentError(fid, "duplicate feature id")
        seen.add(fid)
        if kind == "boundary":
            if boundary is not None:
                raise InvalidEnvironmentError(fid, "more than one boundary")
            boundary = _ring(fid, geom)
            boundary_id = fid
        elif kind == "obstacle":
            anchor = props.get("anchor")
            obstacles.append(Obstacle(fid, _ring(fid, geom),
                                      None if anchor is None else _point(fid, anchor, "anchor")))
        elif kind == "beam":
            beams.append(_beam(fid, geom, props))
        else:
            landmarks.append(Landmark(fid, _point(fid, geom.get("coordinates"), "Point")))
    return Environment(boundary=boundary, obstacles=tuple(obstacles), beams=tuple(beams),
                       landmarks=tuple(landmarks), boundary_id=boundary_id)


def _feature_parts(feat: Any, n: int) -> tuple[str, Mapping[str, Any], Mapping[str, Any]]:
    fid = _given_id(feat, n) or f"features[{n}]"
    props = feat.get("properties") or {}
    if not isinstance(props, Mapping):
        raise InvalidEnvironmentError(fid, "'properties' must be an object")
    # GDAL writes null for every unset field: null means absent
    props = {k: v for k, v in props.items() if v is not None}
    kind = props.get("kind")
    if kind not in _KINDS:
        raise InvalidEnvironmentError(
            fid, f"unknown kind {kind!r} (expected one of {', '.join(sorted(_KINDS))})")
    geom = feat.get("geometry")
    if not isinstance(geom, Mapping) or geom.get("type") != _KINDS[kind]:
        got = geom.get("type") if isinstance(geom, Mapping) else geom
        raise InvalidEnvironmentError(fid, f"a {kind} needs a {_KINDS[kind]} geometry, got {got!r}")
    return kind, geom, props


def _given_id(feat: Any, n: int) -> str | None:
    """The feature's ``id`` member as a string (RFC 7946 allows a string or a number)."""
    if not isinstance(feat, Mapping) or feat.get("type") != "Feature":
        raise InvalidEnvironmentError(None, f"features[{n}] is not a GeoJSON Feature")
    fid = feat.get("id")
    if fid is None:
        return None
    if isinstance(fid, int) and not isinstance(fid, bool):
        return str(fid)
    if not isinstance(fid, str) or not fid:
        raise InvalidEnvironmentError(
            None, f"features[{n}] has id {fid!r}: an id must be a non-empty string or an integer")
    return fid


def _feature_ids(features: list[Any]) -> list[str]:
    """Every feature's id: its own, else its ``id``/``fid``/``name`` property, else one made from
    its kind and rank among the features of that kind (``beam3``), unused by any other feature."""
    given = [_given_id(f, n) for n, f in enumerate(features)]
    taken = {g for g in given if g is not None}
    rank: dict[str, int] = {}
    out: list[str] = []
    for feat, fid in zip(features, given, strict=True):
        props = feat.get("properties")
        props = props if isinstance(props, Mapping) else {}
        kind = props.get("kind")
        kind = kind if isinstance(kind, str) and kind else "feature"
        rank[kind] = rank.get(kind, 0) + 1
        if fid is None:
            for key in ("id", "fid", "name"):
                value = props.get(key)
                if isinstance(value, int) and not isinstance(value, bool):
                    value = str(value)
                if isinstance(value, str) and value and value not in taken:
                    fid = value
                    break
        if fid is None:
            fid = f"{kind}{rank[kind]}"
            while fid in taken:
                fid += "_"
        taken.add(fid)
        out.append(fid)
    return out


def _point(fid: str, value: Any, what: str) -> Point2:
    # RFC 7946 allows a third number (a height): it plays no part in a floor plan
    if (not isinstance(value, list | tuple) or len(value) not in (2, 3)
            or not all(isinstance(c, int | float) and not isinstance(c, bool) for c in value)):
        raise InvalidEnvironmentError(fid, f"{what} must be a pair of numbers, got {value!r}")
    x, y = float(value[0]), float(value[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InvalidEnvironmentError(fid, f"{what} has a non-finite coordinate")
    return (x, y)


def _ring(fid: str, geom: Mapping[str, Any]) -> tuple[Point2, ...]:
    rings = geom.get("coordinates")
    if not isinstance(rings, list) or not rings:
        raise InvalidEnvironmentError(fid, "Polygon has no coordinates")
    if not all(isinstance(r, list) and all(isinstance(p, list | tuple) for p in r)
               for r in rings):
        raise InvalidEnvironmentError(
            fid, "Polygon coordinates must be a list of rings, each a list of [x, y] positions")
    if len(rings) > 1:
        raise InvalidEnvironmentError(fid, "polygons with holes are not allowed")
    pts = [_point(fid, p, "vertex") for p in rings[0]]
    if len(pts) >= 2 and pts[0] == pts[-1]:
        pts = pts[:-1]
    return tuple(pts)


def _beam(fid: str, geom: Mapping[str, Any], props: Mapping[str, Any]) -> Beam:
    coords = geom.get("coordinates")
    if not isinstance(coords, list) or len(coords) != 2:
        n = len(coords) if isinstance(coords, list) else coords
        raise InvalidEnvironmentError(fid, f"a beam LineString needs exactly two points, got {n}")
    p, q = (_point(fid, c, "beam point") for c in coords)
    label = props.get("label", fid)
    if not isinstance(label, str):
        raise InvalidEnvironmentError(fid, f"label must be a string, got {label!r}")
    flags = {}
    for key in ("directed", "ray"):
        value = props.get(key, False)
        if not isinstance(value, bool):
            raise InvalidEnvironmentError(fid, f"{key!r} must be true or false, got {value!r}")
        flags[key] = value
    pair = props.get("pair")
    if pair is not None and not isinstance(pair, str):
        raise InvalidEnvironmentError(fid, f"'pair' must be a beam id, got {pair!r}")
    return Beam(fid, p, q, label=label, directed=flags["directed"], ray=flags["ray"], pair=pair)


def environment_to_geojson(env: Environment) -> dict[str, Any]:
    """The GeoJSON form of ``env``; a resolved environment writes what the user gave (rays as
    rays, beam ends as drawn), so that loading it again gives the same environment."""
    if env.original is not None:
        env = env.original
    feats: list[dict[str, Any]] = []

    def feature(fid: str, kind: str, geometry: dict[str, Any], **props: Any) -> None:
        feats.append({"type": "Feature", "id": fid, "properties": {"kind": kind, **props},
                      "geometry": geometry})

    if env.boundary is not None:
        ring = [list(p) for p in env.boundary]
        feature(env.boundary_id, "boundary",
                {"type": "Polygon", "coordinates": [ring + ring[:1]]})
    for o in env.obstacles:
        ring = [list(p) for p in o.polygon]
        extra = {} if o.anchor is None else {"anchor": list(o.anchor)}
        feature(o.id, "obstacle", {"type": "Polygon", "coordinates": [ring + ring[:1]]}, **extra)
    feats.extend(beam_feature(b) for b in env.beams)
    for lm in env.landmarks:
        feature(lm.id, "landmark", {"type": "Point", "coordinates": list(lm.point)})
    return {"type": "FeatureCollection", "features": feats}


def beam_feature(beam: Beam, **extra: Any) -> dict[str, Any]:
    """The GeoJSON feature of one beam, with ``extra`` properties after the standard ones
    (the advisor adds ``"added"`` and ``"reason"``; docs/environments.md lists the rest).

    Examples
    --------
    >>> beam_feature(Beam("a", (0, 0), (0, 2), "a", directed=True), added=True)["properties"]
    {'kind': 'beam', 'label': 'a', 'directed': True, 'added': True}
    """
    props: dict[str, Any] = {"kind": "beam", "label": beam.label, "directed": beam.directed}
    if beam.ray:
        props["ray"] = True
    if beam.pair is not None:
        props["pair"] = beam.pair
    return {"type": "Feature", "id": beam.id, "properties": {**props, **extra},
            "geometry": {"type": "LineString",
                         "coordinates": [list(beam.p), list(beam.q)]}}


def dump_environment(env: Environment, path: str | PathLike[str] | None = None) -> str:
    """Write ``env`` as GeoJSON text; to ``path`` too when given. Returns the text."""
    text = json.dumps(environment_to_geojson(env), indent=1)
    if path is not None:
        Path(path).write_text(text + "\n", encoding="utf-8")
    return text

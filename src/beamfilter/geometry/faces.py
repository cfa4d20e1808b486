"""The rings of a decomposition's faces as arrays, and the obstacles each region encloses
(docs/environments.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
import shapely
from scipy.sparse.csgraph import connected_components

from beamfilter.geometry.noding import unique_values, vertex_ids
from beamfilter.geometry.sample_points import Boundaries

if TYPE_CHECKING:
    from beamfilter.environment import Environment

__all__ = ["FaceRings", "enclosures", "ring_coordinates"]


@dataclass(frozen=True)
class FaceRings:
    """The coordinates of every ring of the faces, in one array: the ring of each row, the face
    of each ring and whether each ring is a face's outer one."""

    coords: np.ndarray
    ring_of: np.ndarray
    face: np.ndarray
    outer: np.ndarray

    def segments(self, n_faces: int) -> Boundaries:
        same = self.ring_of[:-1] == self.ring_of[1:]
        return Boundaries(self.coords[:-1][same], self.coords[1:][same],
                          self.face[self.ring_of[:-1][same]], n_faces)


def ring_coordinates(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The coordinates of every ring of the faces, in order: ``(coords, ring of each row, face of
    each ring, whether each ring is an outer one)``.

    Taken from the faces at once, without a geometry per ring: only the few faces with holes
    are asked for their rings' lengths.
    """
    coords = shapely.get_coordinates(faces)
    per_face = shapely.get_num_coordinates(faces)
    holes = shapely.get_num_interior_rings(faces)
    ring_len = per_face.copy()
    n_rings = holes + 1
    first_ring = np.cumsum(n_rings) - n_rings
    lengths = np.repeat(-1, int(n_rings.sum()))
    lengths[first_ring] = ring_len
    holey = np.flatnonzero(holes > 0)
    if len(holey):
        parts, which = shapely.get_rings(faces[holey], return_index=True)
        slot = first_ring[holey][which] + (np.arange(len(which))
                                           - np.searchsorted(which, which))
        lengths[slot] = shapely.get_num_coordinates(parts)
    ring_face = np.repeat(np.arange(len(faces)), n_rings)
    outer = np.zeros(len(lengths), dtype=bool)
    outer[first_ring] = True
    return coords, np.repeat(np.arange(len(lengths)), lengths), ring_face, outer


def enclosures(env: Environment, rings: FaceRings, cut_face: np.ndarray, cut_a: np.ndarray,
                cut_b: np.ndarray, obstacles: np.ndarray
                ) -> tuple[dict[int, tuple[str, ...]], dict[int, int]]:
    """For each face with holes: the obstacles in the holes that nothing joins to its outer
    ring, and how many holes the region has (those holes, counted once per group joined to each
    other).

    A hole is joined to a ring by a chain of beam pieces inside the region (``cut_*``: the pieces
    polygonize dropped), or by touching it at a point (a node where beams cross): a loop around
    it would have to pass through that node, which is not in the region. The noding is exact, so
    joins are shared coordinates: rings, cuts and the points of each face are the nodes of one
    graph for all faces, and its connected components tell what is joined.
    """
    holey = np.zeros(int(rings.face.max(initial=-1)) + 1, dtype=bool)
    holey[rings.face[~rings.outer]] = True
    rows = np.flatnonzero(holey[rings.face[rings.ring_of]])
    if not len(rows):
        return {}, {}
    cuts = np.flatnonzero(holey[cut_face])
    row_ring = rings.ring_of[rows]
    n_rings = len(rings.face)
    # graph nodes: every ring, then every cut, then every (face, point)
    points = np.concatenate([rings.coords[rows], cut_a[cuts], cut_b[cuts]])
    point_face = np.concatenate([rings.face[row_ring], cut_face[cuts], cut_face[cuts]])
    _, vid = vertex_ids(points)
    _, spot = np.unique(point_face * (int(vid.max()) + 1) + vid, return_inverse=True)
    spot = spot.ravel() + n_rings + len(cuts)
    owners = np.concatenate([row_ring, n_rings + np.arange(len(cuts)),
                             n_rings + np.arange(len(cuts))])
    size = int(spot.max()) + 1
    graph = sp.coo_matrix((np.ones(len(spot), dtype=np.int8), (owners, spot)), shape=(size, size))
    _, label = connected_components(graph, directed=False)
    outer_of = np.full(len(holey), -1, dtype=np.int64)
    outer_of[rings.face[rings.outer]] = label[np.flatnonzero(rings.outer)]
    inner = np.flatnonzero(~rings.outer & holey[rings.face])
    free = inner[label[inner] != outer_of[rings.face[inner]]]
    hole_count = {int(f): 0 for f in np.flatnonzero(holey)}
    encloses: dict[int, tuple[str, ...]] = dict.fromkeys(hole_count, ())
    for f, _ in {(int(rings.face[r]), int(label[r])) for r in free.tolist()}:
        hole_count[f] += 1  # once per group of holes joined to each other
    if not len(free) or not len(obstacles):
        return encloses, hole_count
    on_free = np.isin(rings.ring_of, free)
    ring = rings.ring_of[on_free]  # sorted: rows run ring by ring
    holes = shapely.polygons(shapely.linearrings(
        rings.coords[on_free], indices=np.cumsum(np.r_[False, ring[1:] != ring[:-1]])))
    inside = shapely.point_on_surface(obstacles)
    hole, obstacle = shapely.STRtree(inside).query(holes, predicate="contains")
    hole_face = rings.face[unique_values(ring)]
    found: dict[int, set[int]] = {}
    for h, k in zip(hole.tolist(), obstacle.tolist(), strict=True):
        found.setdefault(int(hole_face[h]), set()).add(k)
    for f, ks in found.items():
        encloses[f] = tuple(env.obstacles[k].id for k in sorted(ks))
    return encloses, hole_count

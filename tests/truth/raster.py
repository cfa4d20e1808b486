"""A second, cruder truth for well-separated plans: flood fill of a raster of the free space.

Cells that a wall, an obstacle edge or a beam passes through are blocked, as are cells outside the
wall or inside an obstacle; the 4-connected components of the remaining cells (scipy's
``ndimage.label``) are the regions, provided every region is wider than a few cells. Nothing is
shared with the exact arrangement or with the library's geometry.
"""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path as MplPath
from scipy import ndimage

from truth.plan import ExactPlan

__all__ = ["raster_regions"]


def raster_regions(plan: ExactPlan, cells: int = 200) -> tuple[np.ndarray, np.ndarray, int]:
    """Label the free cells of a bounded plan: ``(labels, centres, count)``, label 0 = blocked."""
    assert plan.wall is not None, "the raster needs a wall"
    wall = np.array([[float(x), float(y)] for x, y in plan.wall])
    x0, y0 = wall.min(axis=0)
    x1, y1 = wall.max(axis=0)
    h = max(x1 - x0, y1 - y0) / cells
    nx, ny = int(np.ceil((x1 - x0) / h)), int(np.ceil((y1 - y0) / h))
    gx, gy = np.meshgrid(x0 + (np.arange(nx) + 0.5) * h, y0 + (np.arange(ny) + 0.5) * h,
                         indexing="ij")
    centres = np.column_stack([gx.ravel(), gy.ravel()])
    free = MplPath(wall).contains_points(centres)
    rings = [wall] + [np.array([[float(x), float(y)] for x, y in ring])
                      for _, ring in plan.obstacles]
    for ring in rings[1:]:
        free &= ~MplPath(ring).contains_points(centres)
    free = free.reshape(nx, ny)
    segments = [(ring[i], ring[(i + 1) % len(ring)]) for ring in rings for i in range(len(ring))]
    segments += [(np.array([float(c) for c in b.p]), np.array([float(c) for c in b.q]))
                 for b in plan.beams]
    for a, b in segments:
        # samples a third of a cell apart touch every cell the segment passes through
        n = int(np.ceil(np.hypot(*(b - a)) / (h / 3))) + 1
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        ix = np.clip(((pts[:, 0] - x0) / h).astype(int), 0, nx - 1)
        iy = np.clip(((pts[:, 1] - y0) / h).astype(int), 0, ny - 1)
        free[ix, iy] = False
    labels, count = ndimage.label(free)
    return labels.ravel(), centres, int(count)

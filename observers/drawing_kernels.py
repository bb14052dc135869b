"""Numba kernel of the drawing geometry (:mod:`observers.drawing`): ear clipping."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["ear_clipping"]


@njit(cache=True)
def _turn(xy: np.ndarray, a: int, b: int, c: int) -> float:
    """Twice the signed area of triangle (a, b, c): > 0 when it turns left."""
    return (xy[b, 0] - xy[a, 0]) * (xy[c, 1] - xy[a, 1]) - (xy[b, 1] - xy[a, 1]) * (
        xy[c, 0] - xy[a, 0]
    )


@njit(cache=True)
def ear_clipping(polygons: np.ndarray) -> np.ndarray:
    """Triangles of simple polygons by ear clipping (:func:`observers.drawing.triangulate`).

    Parameters
    ----------
    polygons : (n, l, 2) float64, C-contiguous
        ``n`` polygons of ``l >= 3`` corners [a], in cyclic order (either sense).

    Returns
    -------
    (n, l - 2, 3) int64
        Corner indices of each polygon's triangles, counter-clockwise.
    """
    n_polygons, n_corners = polygons.shape[0], polygons.shape[1]
    triangles = np.empty((n_polygons, n_corners - 2, 3), dtype=np.int64)
    ring = np.empty(n_corners, dtype=np.int64)
    for p in range(n_polygons):
        xy = polygons[p]
        area = 0.0
        for t in range(n_corners):
            u = (t + 1) % n_corners
            area += xy[t, 0] * xy[u, 1] - xy[u, 0] * xy[t, 1]
        for t in range(n_corners):  # walk counter-clockwise
            ring[t] = t if area >= 0.0 else n_corners - 1 - t
        left = n_corners
        count = 0
        while left > 3:
            ear = 0  # degenerate (collinear) polygons: clip the first corner
            for k in range(left):
                a, b, c = ring[(k + left - 1) % left], ring[k], ring[(k + 1) % left]
                if _turn(xy, a, b, c) <= 0.0:
                    continue
                blocked = False
                for q in range(left):
                    v = ring[q]
                    if v == a or v == b or v == c:
                        continue
                    if _turn(xy, a, b, v) >= 0.0 and _turn(xy, b, c, v) >= 0.0:
                        if _turn(xy, c, a, v) >= 0.0:
                            blocked = True
                            break
                if not blocked:
                    ear = k
                    break
            triangles[p, count, 0] = ring[(ear + left - 1) % left]
            triangles[p, count, 1] = ring[ear]
            triangles[p, count, 2] = ring[(ear + 1) % left]
            count += 1
            for q in range(ear, left - 1):
                ring[q] = ring[q + 1]
            left -= 1
        triangles[p, count, 0] = ring[0]
        triangles[p, count, 1] = ring[1]
        triangles[p, count, 2] = ring[2]
    return triangles

"""Compiled clearance of many flown positions against a world's obstacles and bounds.

For each point, the smallest of: the exact distance to every box (outside; minus the depth
inside), the face distance ``max_j (a_j . p - b_j)`` to every convex polytope (unit normals: exact
inside and at faces, a lower bound of the Euclidean distance near edges and corners outside), and
the distance to the bounds' faces. So "clearance >= r" certifies a sphere of radius ``r`` free at
that point; the reported minimum is a lower bound where polytopes are near.

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import Box, World
>>> from flatpilot.world.shapes import Bounds
>>> world = World(Bounds([0, 0, 0], [4, 4, 4]), [Box([1, 1, 0], [2, 2, 2])])
>>> packed = pack_world(world)
>>> clearance(packed, np.array([[3.0, 1.5, 1.0], [0.5, 0.5, 3.9]])).round(6).tolist()
[1.0, 0.1]
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["pack_world", "clearance"]


def pack_world(world) -> tuple:
    """``(bounds (2, 3), box lower (B, 3), box upper (B, 3), normals (F, 3), offsets (F,), starts (P + 1,))``.

    Parameters
    ----------
    world : World
        Bounds and obstacles.
    """
    boxes = world.boxes()
    lower = np.array([b.lower for b in boxes], dtype=float).reshape(-1, 3)
    upper = np.array([b.upper for b in boxes], dtype=float).reshape(-1, 3)
    normals, offsets, starts = [], [], [0]
    for poly in world.polytopes():
        A, b = np.asarray(poly.A, float), np.asarray(poly.b, float)
        n = np.linalg.norm(A, axis=1)
        normals.append(A / n[:, None])
        offsets.append(b / n)
        starts.append(starts[-1] + A.shape[0])
    normals = np.vstack(normals) if normals else np.zeros((0, 3))
    offsets = np.concatenate(offsets) if offsets else np.zeros(0)
    bounds = np.array([world.bounds.lower, world.bounds.upper], dtype=float)
    return bounds, lower, upper, normals, offsets, np.array(starts, dtype=np.int64)


def clearance(packed: tuple, points) -> np.ndarray:
    """Clearance (m) of each point ``(M, 3)``; negative inside an obstacle or outside the bounds.

    Parameters
    ----------
    packed : tuple
        :func:`pack_world`'s output.
    points : array_like, shape (M, 3)
        Positions (m).
    """
    p = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
    out = np.empty(p.shape[0])
    _clearance(p, *packed, out)
    return out


@nb.njit(cache=True, error_model="numpy")
def _clearance(points, bounds, lower, upper, normals, offsets, starts, out):
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        best = min(x - bounds[0, 0], bounds[1, 0] - x, y - bounds[0, 1], bounds[1, 1] - y,
                   z - bounds[0, 2], bounds[1, 2] - z)
        for b in range(lower.shape[0]):
            dx = max(lower[b, 0] - x, 0.0, x - upper[b, 0])
            dy = max(lower[b, 1] - y, 0.0, y - upper[b, 1])
            dz = max(lower[b, 2] - z, 0.0, z - upper[b, 2])
            if dx > 0.0 or dy > 0.0 or dz > 0.0:
                d = np.sqrt(dx * dx + dy * dy + dz * dz)
            else:
                d = max(lower[b, 0] - x, x - upper[b, 0], lower[b, 1] - y, y - upper[b, 1],
                        lower[b, 2] - z, z - upper[b, 2])
            best = min(best, d)
        for k in range(starts.shape[0] - 1):
            d = -np.inf
            for f in range(starts[k], starts[k + 1]):
                d = max(d, normals[f, 0] * x + normals[f, 1] * y + normals[f, 2] * z - offsets[f])
            best = min(best, d)
        out[i] = best

"""Path post-processing: line-of-sight shortcutting, to hand few waypoints to a trajectory generator.

Greedy farthest visible point: from the current waypoint, jump to the last later waypoint whose
straight segment is free, and repeat. The result keeps the first and last points, every segment
is free under the given test, and its length never exceeds the input's (triangle inequality).

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import World, Bounds, Box
>>> world = World(Bounds([0, 0], [10, 10]), [Box([4, 0], [6, 6])])
>>> path = np.array([[1, 1], [1, 7], [3, 7], [5, 7], [7, 7], [9, 7], [9, 1.0]])
>>> prune_path(world, path, radius=0.5).tolist()
[[1.0, 1.0], [3.0, 7.0], [9.0, 7.0], [9.0, 1.0]]
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import check_array
from flatpilot.world.collision import segments_collide

__all__ = ["shortcut", "prune_path"]


def shortcut(points, segment_free) -> np.ndarray:
    """Remove waypoints that a free straight segment can skip.

    Parameters
    ----------
    points : array_like, shape (K, d)
        Waypoints (m), consecutive segments assumed free.
    segment_free : callable
        ``segment_free(p0 (M, d), p1 (M, d)) -> (M,) bool``.

    Returns
    -------
    ndarray, shape (L, d)
        ``L <= K`` waypoints, first and last kept.
    """
    pts = check_array("points", points, ndim=2)
    if len(pts) <= 2:
        return pts.copy()
    keep = [0]
    i = 0
    while i < len(pts) - 1:
        later = np.arange(i + 2, len(pts))
        visible = later[np.asarray(segment_free(np.repeat(pts[i : i + 1], len(later), 0), pts[later]), bool)]
        i = int(visible[-1]) if visible.size else i + 1
        keep.append(i)
    return pts[keep]


def prune_path(world, points, radius: float = 0.0) -> np.ndarray:
    """:func:`shortcut` against a world with exact swept-sphere checks (:mod:`flatpilot.world.collision`).

    Parameters
    ----------
    world : World
    points : array_like, shape (K, d)
        Waypoints (m).
    radius : float, optional
        Robot ball radius (m).

    Returns
    -------
    ndarray, shape (L, d)
    """
    return shortcut(points, lambda a, b: ~segments_collide(world, a, b, radius))

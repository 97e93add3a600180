"""Collision queries against a :class:`~flatpilot.world.World`: points, segments, swept spheres, trajectories.

A robot is a ball of radius ``r`` (m). It collides when it touches a closed obstacle or reaches
past the bounds. Guarantees:

- **Boxes** are exact: a segment collides iff its Euclidean distance to the box is ``<= r``
  (computed exactly from the piecewise-quadratic squared distance along the segment).
- **Polytopes** use the half-spaces offset by ``r`` (Cyrus-Beck clipping) intersected with the
  bounding box grown by ``r`` (exact distance): exact for ``r = 0``, conservative for ``r > 0``
  (both sets contain the polytope grown by the ball, so near an edge or a corner a near miss may
  be reported as a hit; a hit is never missed).
- **Bounds** are convex: a segment stays ``r`` inside them iff both endpoints do.
- **Trajectories** given as a callable are sampled every ``dt = 2 tolerance / max_speed``; each
  sample is checked with radius ``r + tolerance``. If no sample collides, the ``r``-ball is free
  at every time of the interval (any time is within ``dt / 2`` of a sample, hence within
  ``tolerance`` of it), provided the speed never exceeds ``max_speed``. For polynomial
  trajectories :func:`flatpilot.trajectory.repair.first_colliding_segment` passes each
  segment's exact maximum speed, so its verdict holds unconditionally.

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import World, Bounds, Box
>>> world = World(Bounds([0, 0, 0], [10, 10, 4]), [Box([4, 4, 0], [6, 6, 4])])
>>> p0 = np.array([[1.0, 5.0, 1.0], [1.0, 1.0, 1.0]])
>>> p1 = np.array([[9.0, 5.0, 1.0], [9.0, 1.0, 1.0]])
>>> segments_collide(world, p0, p1).tolist()
[True, False]
>>> segments_collide(world, p0[1:], p1[1:], radius=3.5).tolist()
[True]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = [
    "points_collide",
    "segments_collide",
    "segment_box_distance",
    "first_segment_hit",
    "TrajectoryCollision",
    "check_trajectory",
]


_TOUCH = 1e-12  # m: rounding slack so that a segment lying on a face counts as touching it


def points_collide(world, points, radius: float = 0.0) -> np.ndarray:
    """Whether a ball of ``radius`` at each point collides (exact for boxes and bounds,
    conservative near polytope edges).

    Parameters
    ----------
    world : World
    points : array_like, shape (N, d)
        Ball centres (m).
    radius : float, optional
        Ball radius (m), default 0.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    radius = check_positive("radius", radius, allow_zero=True)
    return ~world.is_free(check_array("points", points, shape=(None, world.dim)), radius)


def segments_collide(world, p0, p1, radius: float = 0.0) -> np.ndarray:
    """Whether a ball of ``radius`` (m) swept along each segment ``p0[i] -> p1[i]`` collides.

    Parameters
    ----------
    world : World
    p0, p1 : array_like, shape (M, d)
        Segment endpoints (m).
    radius : float, optional
        Ball radius (m), default 0 (the segment itself).

    Returns
    -------
    ndarray of bool, shape (M,)
    """
    a, b, r = _segments(world, p0, p1, radius)
    hit = (world.bounds.margin(a) < r) | (world.bounds.margin(b) < r)
    lower, upper = world.box_arrays()
    hit |= _segments_hit_boxes(a, b, lower, upper, r + _TOUCH)
    for poly in world.polytopes():
        lo, hi = poly.aabb()
        near = _segments_hit_boxes(a, b, lo[None], hi[None], r + _TOUCH)
        hit |= near & _segments_hit_halfspaces(a, b, poly.A, poly.b + r + _TOUCH)
    return hit


def segment_box_distance(p0, p1, lower, upper) -> np.ndarray:
    """Exact Euclidean distance between each segment and each axis-aligned box.

    Parameters
    ----------
    p0, p1 : array_like, shape (M, d)
        Segment endpoints (m).
    lower, upper : array_like, shape (B, d)
        Box corners (m).

    Returns
    -------
    ndarray, shape (M, B)
        Distances (m), 0 where a segment touches a box.
    """
    a = check_array("p0", p0, ndim=2)
    b = check_array("p1", p1, shape=a.shape)
    lo = check_array("lower", lower, shape=(None, a.shape[1]))
    hi = check_array("upper", upper, shape=lo.shape)
    return np.sqrt(_segment_box_sqdist_table(a, b, lo, hi))


def first_segment_hit(world, points, radius: float = 0.0) -> int:
    """Index of the first segment of a polyline whose swept ball collides.

    Parameters
    ----------
    world : World
    points : array_like, shape (K, d)
        Polyline vertices (m); a single point is checked as a ball.
    radius : float, optional
        Ball radius (m).

    Returns
    -------
    int
        Segment ``i`` (from ``points[i]`` to ``points[i + 1]``), or -1 when the polyline is free.
    """
    pts = check_array("points", points, shape=(None, world.dim))
    if len(pts) < 2:
        return -1 if len(pts) == 0 or not points_collide(world, pts, radius)[0] else 0
    hits = np.flatnonzero(segments_collide(world, pts[:-1], pts[1:], radius))
    return int(hits[0]) if hits.size else -1


@dataclass(frozen=True, eq=False)
class TrajectoryCollision:
    """Outcome of :func:`check_trajectory`.

    Attributes
    ----------
    collides : bool
        True when some sample's ``radius + tolerance`` ball collides.
    time : float
        First such sample time (s); ``inf`` when none. The ``radius`` ball is free on
        ``[t_start, time - dt / 2]``.
    position : ndarray, shape (d,)
        Position at ``time`` (m); empty ``(0,)`` when none.
    samples : int
        Number of positions evaluated.
    dt : float
        Sampling interval (s).
    """

    collides: bool
    time: float
    position: np.ndarray
    samples: int
    dt: float


def check_trajectory(world, positions, t_start: float, t_end: float, max_speed: float,
                     radius: float = 0.0, tolerance: float = 0.01, batch: int = 4096) -> TrajectoryCollision:
    """Check a whole trajectory against a world with a guaranteed sampling density.

    Parameters
    ----------
    world : World
    positions : callable
        ``positions(t)`` for times ``t`` (K,) returns positions (K, d) in m.
    t_start, t_end : float
        Interval (s), ``t_start <= t_end``.
    max_speed : float
        An upper bound of the speed on the interval (m/s).
    radius : float, optional
        Robot radius (m).
    tolerance : float, optional
        Extra margin (m) that buys the guarantee; samples are ``2 tolerance / max_speed`` apart.
    batch : int, optional
        Times evaluated per call of ``positions``.

    Returns
    -------
    TrajectoryCollision
        If ``collides`` is False the ``radius`` ball never touches an obstacle or leaves the
        bounds on ``[t_start, t_end]``, for any trajectory whose speed stays below ``max_speed``.
    """
    t_start, t_end = float(t_start), float(t_end)
    if not (np.isfinite(t_start) and np.isfinite(t_end)) or t_end < t_start:
        raise InvalidInput(f"t_start, t_end: need finite t_start <= t_end, got {t_start}, {t_end}")
    speed = check_positive("max_speed", max_speed, allow_zero=True)
    tol = check_positive("tolerance", tolerance)
    radius = check_positive("radius", radius, allow_zero=True)
    dt = 2.0 * tol / speed if speed > 0 else max(t_end - t_start, 1.0)
    count = int(np.ceil((t_end - t_start) / dt)) + 1
    for first in range(0, count, batch):
        times = np.minimum(t_start + dt * np.arange(first, min(first + batch, count)), t_end)
        pts = check_array("positions(t)", positions(times), shape=(len(times), world.dim))
        bad = np.flatnonzero(~world.is_free(pts, radius + tol))
        if bad.size:
            k = bad[0]
            return TrajectoryCollision(True, float(times[k]), pts[k].copy(), int(first + k + 1), dt)
    return TrajectoryCollision(False, float("inf"), np.zeros(0), count, dt)


def _segments(world, p0, p1, radius):
    a = check_array("p0", p0, shape=(None, world.dim))
    b = check_array("p1", p1, shape=a.shape)
    return a, b, check_positive("radius", radius, allow_zero=True)


@njit(cache=True)
def _segment_box_sqdist(a, b, lo, hi):
    """Exact squared distance between segment a->b and box [lo, hi] (any dimension)."""
    dim = a.size
    d = np.empty(dim)
    for i in range(dim):
        d[i] = b[i] - a[i]
    cuts = np.empty(2 * dim + 2)
    cuts[0], cuts[1] = 0.0, 1.0
    n = 2
    for i in range(dim):
        if d[i] != 0.0:
            for edge in (lo[i], hi[i]):
                t = (edge - a[i]) / d[i]
                if 0.0 < t < 1.0:
                    cuts[n] = t
                    n += 1
    for k in range(1, n):  # insertion sort of the few cuts (np.sort costs a second more to compile)
        v = cuts[k]
        j = k - 1
        while j >= 0 and cuts[j] > v:
            cuts[j + 1] = cuts[j]
            j -= 1
        cuts[j + 1] = v
    best = np.inf
    for k in range(n - 1):
        t0, t1 = cuts[k], cuts[k + 1]
        mid = 0.5 * (t0 + t1)
        num = 0.0
        den = 0.0
        for i in range(dim):
            p = a[i] + mid * d[i]
            if p < lo[i]:
                c = a[i] - lo[i]
            elif p > hi[i]:
                c = a[i] - hi[i]
            else:
                continue
            num += c * d[i]
            den += d[i] * d[i]
        t = t0 if den == 0.0 else min(max(-num / den, t0), t1)
        value = 0.0
        for i in range(dim):
            p = a[i] + t * d[i]
            gap = max(lo[i] - p, 0.0, p - hi[i])
            value += gap * gap
        best = min(best, value)
    return best


@njit(cache=True)
def _segment_box_sqdist_table(a, b, lo, hi):
    out = np.empty((a.shape[0], lo.shape[0]))
    for s in range(a.shape[0]):
        for k in range(lo.shape[0]):
            out[s, k] = _segment_box_sqdist(a[s], b[s], lo[k], hi[k])
    return out


@njit(cache=True)
def _segments_hit_boxes(a, b, lo, hi, radius):
    hit = np.zeros(a.shape[0], np.bool_)
    r2 = radius * radius
    for s in range(a.shape[0]):
        for k in range(lo.shape[0]):
            skip = False
            for i in range(a.shape[1]):  # bounding-box rejection
                if min(a[s, i], b[s, i]) > hi[k, i] + radius or max(a[s, i], b[s, i]) < lo[k, i] - radius:
                    skip = True
                    break
            if not skip and _segment_box_sqdist(a[s], b[s], lo[k], hi[k]) <= r2:
                hit[s] = True
                break
    return hit


@njit(cache=True)
def _segments_hit_halfspaces(a, b, normals, offsets):
    """Cyrus-Beck clipping of each segment against ``normals x <= offsets``."""
    hit = np.zeros(a.shape[0], np.bool_)
    for s in range(a.shape[0]):
        enter, leave = 0.0, 1.0
        for f in range(normals.shape[0]):
            num = offsets[f]
            den = 0.0
            for i in range(a.shape[1]):
                num -= normals[f, i] * a[s, i]
                den += normals[f, i] * (b[s, i] - a[s, i])
            if den == 0.0:
                if num < 0.0:
                    enter, leave = 1.0, 0.0
                    break
            elif den < 0.0:
                enter = max(enter, num / den)
            else:
                leave = min(leave, num / den)
            if enter > leave:
                break
        hit[s] = enter <= leave
    return hit

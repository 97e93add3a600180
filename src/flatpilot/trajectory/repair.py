"""Collision repair (seed 003): insert a mid-way point into the first colliding segment, re-plan, repeat.

A minimum-snap trajectory through collision-free waypoints can still swing into an obstacle
between them. Splitting the offending segment at the mid-point of its straight line pulls the
trajectory towards the polyline, which the path search made collision free; after enough rounds
the trajectory follows the polyline closely and is clear, or the stated round limit is reached.

The check is :func:`flatpilot.world.check_trajectory`, segment by segment, each with the exact
maximum speed of that segment (:func:`flatpilot.trajectory.extrema.norm_extrema`). That makes its
guarantee unconditional: when no segment collides, the vehicle's ball is outside every obstacle
and inside the bounds at every instant (exact for boxes and bounds, conservative for polytopes).

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_snap_trajectory, trapezoidal_durations
>>> from flatpilot.trajectory.repair import collision_free_trajectory
>>> from flatpilot.world import Bounds, Box, World
>>> world = World(Bounds([0, 0, 0], [10, 10, 3]), [Box([5.15, 0, 0], [6, 2, 3])])
>>> plan = lambda w: min_snap_trajectory(w, trapezoidal_durations(w, v_max=3.0, a_max=4.0))
>>> result = collision_free_trajectory([[1, 1, 1], [5, 1, 1], [5, 5, 1]], world, 0.1, plan=plan)
>>> result.ok, result.rounds > 0
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.trajectory.extrema import norm_extrema

__all__ = ["RepairResult", "collision_free_trajectory", "first_colliding_segment"]


@dataclass(frozen=True, eq=False)
class RepairResult:
    """Outcome of :func:`collision_free_trajectory`.

    Attributes
    ----------
    trajectory : Trajectory or None
        The collision-free trajectory; None when the round limit was reached.
    waypoints : numpy.ndarray, shape (M, 3)
        The waypoints after repair (m).
    rounds : int
        Mid-way points inserted.
    segment : int or None
        The segment still colliding when the limit was reached.
    """

    trajectory: object
    waypoints: np.ndarray
    rounds: int
    segment: int | None = None

    @property
    def ok(self) -> bool:
        """Whether a collision-free trajectory was found."""
        return self.trajectory is not None


def first_colliding_segment(trajectory, world, radius: float, *, final_world=None, tolerance: float = 0.01):
    """Index of the first segment whose swept ball of ``radius`` (m) may meet an obstacle, or None.

    Each segment is sampled densely enough for its exact maximum speed (see
    :func:`flatpilot.world.check_trajectory`), so None proves the whole trajectory clear.

    Parameters
    ----------
    trajectory : Trajectory
        The reference (position spline, m).
    world : World
    radius : float
        Vehicle radius (m).
    final_world : World, optional
        Used for the last segment instead of ``world``, e.g. a world whose floor is lowered so
        that a landing may reach it.
    tolerance : float, optional
        Margin (m) of the sampled check.

    Returns
    -------
    int or None
    """
    from flatpilot.world import check_trajectory

    pos = trajectory.position
    speed = norm_extrema(pos, 1)[1] * (1.0 + 1e-9)          # covers the rounding of the exact maximum
    edges = pos.breakpoints
    position = lambda t: pos.evaluate(t)  # noqa: E731
    last = pos.n_segments - 1
    for i in range(pos.n_segments):
        w = final_world if (final_world is not None and i == last) else world
        if check_trajectory(w, position, edges[i], edges[i + 1], speed[i], radius=radius, tolerance=tolerance).collides:
            return i
    return None


def collision_free_trajectory(waypoints, world, radius: float, *, plan, max_rounds: int = 12,
                              final_world=None) -> RepairResult:
    """Plan through ``waypoints`` and repair collisions by inserting mid-way points.

    Parameters
    ----------
    waypoints : array_like, shape (M, 3)
        Waypoints whose straight segments are collision free for ``radius`` (m).
    world : World
    radius : float
        Vehicle radius (m).
    plan : callable
        ``plan(waypoints (M, 3)) -> Trajectory``: time allocation plus minimum snap.
    max_rounds : int
        Most mid-way points to insert.
    final_world : World, optional
        Checks the last segment (see :func:`first_colliding_segment`).

    Returns
    -------
    RepairResult
    """
    w = check_array("waypoints", waypoints, shape=(None, 3))
    radius = check_positive("radius", radius, allow_zero=True)
    if not isinstance(max_rounds, (int, np.integer)) or max_rounds < 0:
        raise InvalidInput(f"max_rounds: expected a non-negative integer, got {max_rounds!r}")
    for rounds in range(max_rounds + 1):
        trajectory = plan(w)
        segment = first_colliding_segment(trajectory, world, radius, final_world=final_world)
        if segment is None:
            return RepairResult(trajectory, w, rounds)
        if rounds < max_rounds:
            w = np.insert(w, segment + 1, 0.5 * (w[segment] + w[segment + 1]), axis=0)
    return RepairResult(None, w, max_rounds, segment)

"""Collision repair (seed 003): insert a mid-way point into the first colliding segment, re-plan, repeat.

A minimum-snap trajectory through collision-free waypoints can still swing into an obstacle
between them. Splitting the offending segment at the mid-point of its straight line pulls the
trajectory towards the polyline, which the path search made collision free; after enough rounds
the trajectory follows the polyline closely and is clear, or the stated round limit is reached.

The check is :func:`flatpilot.world.check_trajectory` with a speed bound taken from 64 samples per
segment plus 20 %: its guarantee holds for that bound.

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


def first_colliding_segment(trajectory, world, radius: float, *, final_world=None):
    """Index of the first segment whose swept ball of ``radius`` (m) meets an obstacle, or None.

    ``final_world`` (optional) is used for the last segment instead of ``world``, e.g. a world
    whose floor is lowered so that a landing may reach it.
    """
    from flatpilot.world import check_trajectory

    bounds = np.concatenate([[0.0], np.cumsum(trajectory.durations)])
    samples = np.concatenate([np.linspace(a, b, 64) for a, b in zip(bounds[:-1], bounds[1:])])
    speed = 1.2 * float(np.linalg.norm(trajectory.flat_outputs(samples)[:, 3:6], axis=1).max()) + 1e-3
    position = lambda t: trajectory.flat_outputs(t)[:, 0:3]  # noqa: E731
    split = bounds[-2] if final_world is not None else bounds[-1]
    hit = check_trajectory(world, position, 0.0, split, speed, radius=radius)
    if not hit.collides and final_world is not None:
        hit = check_trajectory(final_world, position, split, bounds[-1], speed, radius=radius)
    if not hit.collides:
        return None
    return int(np.clip(np.searchsorted(bounds, hit.time, side="right") - 1, 0, len(trajectory.durations) - 1))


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

"""Continuous-time checks of team trajectories: robot boxes against obstacles, bounds and each other.

The program only constrains the sample times; between them a trajectory may cut a corner. The
separations used here are 1-Lipschitz in position (m per m):

- obstacle ``o``, robot ``r``: ``max_f (a_f . p - b'_f)`` with faces offset by the robot's box
  (positive: clear; :meth:`ConvexPolyhedron.separation`);
- robots ``i``, ``j``: ``max_d (|p_i - p_j|_d - h_i,d - h_j,d)`` (positive: the boxes are apart);
- bounds: ``min_d min(p_d - lower_d - h_d, upper_d - h_d - p_d)`` (positive: inside).

:func:`find_violations` samples every step densely enough that no position is farther than
``tolerance / 2`` from a sample, using a bound of the speed on the step from its knot state and
crackle, ``|v| + |a| h + |j| h^2/2 + |s| h^3/6 + |c| h^4/24`` per axis (doubled for a pair). So if no sample comes
within ``tolerance`` of zero, the boxes are clear at every time of the horizon.

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import Bounds, Box
>>> from flatpilot.teams.problem import TeamRobot, TeamProblem
>>> problem = TeamProblem(Bounds([0, 0, 0], [4, 2, 2]), [Box([1.8, 0, 0], [2.2, 2, 0.5])],
...                       [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=0.5)
>>> gaps = separations(problem, np.array([[[2.0, 1.0, 0.7], [2.0, 1.0, 0.6]]]))
>>> gaps["obstacles"].round(3).tolist()       # 0.7 m is 0.05 m above the box plus 0.15 m half height
[[[0.05, -0.05]]]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Violation", "separations", "find_violations", "speed_bounds"]


@dataclass(frozen=True)
class Violation:
    """A place where robot boxes come closer than the tolerance.

    Attributes
    ----------
    kind : str
        ``"obstacle"``, ``"robots"`` or ``"bounds"``.
    robots : tuple of int
        ``(r,)`` or ``(i, j)`` with ``i < j``.
    obstacle : int
        Obstacle index, -1 when not an obstacle.
    step : int
        Time step ``k`` (the interval ``[t_k, t_{k+1}]``).
    time : float
        Time (s) of the smallest separation found on that step.
    separation : float
        That separation (m); at most the tolerance, negative when the boxes overlap.
    """

    kind: str
    robots: tuple
    obstacle: int
    step: int
    time: float
    separation: float


def separations(problem, positions) -> dict:
    """Separations (m) of robot boxes at given positions; positive means clear.

    Parameters
    ----------
    problem : TeamProblem
    positions : array_like, shape (R, S, 3)
        Each robot's position at ``S`` common times (m).

    Returns
    -------
    dict
        ``"obstacles"`` (R, O, S), ``"robots"`` (P, S) for the pairs ``i < j`` in order
        ``(0, 1), (0, 2), ..``, ``"bounds"`` (R, S).
    """
    P = np.asarray(positions, dtype=float)
    R, S = P.shape[:2]
    half = np.array([r.half_size for r in problem.robots])
    obstacles = np.array([[obs.separation(P[r], half[r]) for obs in problem.obstacles] for r in range(R)])
    pairs = [np.max(np.abs(P[i] - P[j]) - half[i] - half[j], axis=1) for i, j in _pairs(R)]
    low, high = problem.bounds.lower + half[:, None, :], problem.bounds.upper - half[:, None, :]
    return {"obstacles": obstacles.reshape(R, len(problem.obstacles), S),
            "robots": np.array(pairs).reshape(len(pairs), S),
            "bounds": np.minimum(P - low, high - P).min(axis=2)}


def speed_bounds(problem, states, crackles) -> np.ndarray:
    """An upper bound of each robot's speed on each step (m/s), shape (R, K).

    ``states`` (R, K + 1, 15) are the knot states ``[p, v, a, j, s]``, ``crackles`` (R, K, 3)
    the step crackles (m/s^5).

    Parameters
    ----------
    problem : TeamProblem
        The team problem (its step duration).
    states : ndarray, shape (R, K + 1, 15)
        Knot states ``[p, v, a, j, s]``.
    crackles : ndarray, shape (R, K, 3)
        Step crackles (m/s^5).
    """
    h = problem.time_step
    x = np.abs(states[:, :-1])
    per_axis = (x[..., 3:6] + x[..., 6:9] * h + x[..., 9:12] * h ** 2 / 2 + x[..., 12:15] * h ** 3 / 6
                + np.abs(crackles) * h ** 4 / 24)
    return np.linalg.norm(per_axis, axis=2)


def find_violations(problem, trajectories, states, crackles, tolerance: float) -> list[Violation]:
    """Every (robot or pair, obstacle, step) whose boxes come within ``tolerance`` (m) on that step.

    Parameters
    ----------
    problem : TeamProblem
    trajectories : sequence of Trajectory
        One per robot, on the problem's time grid.
    states, crackles : numpy.ndarray
        Knot states (R, K + 1, 15) and crackles (R, K, 3) of the same solution (for the speed bound).
    tolerance : float
        Positive margin (m).

    Returns
    -------
    list of Violation
        The smallest separation of each offending (who, step), in time order; empty when the
        boxes keep more than ``tolerance / 2`` apart at every time.
    """
    h, K = problem.time_step, problem.n_steps
    relative_speed = 2.0 * speed_bounds(problem, states, crackles).max(axis=0)           # (K,)
    counts = np.ceil(h * relative_speed / tolerance).astype(int) + 2
    times = np.concatenate([k * h + h * np.linspace(0.0, 1.0, n) for k, n in enumerate(counts)])
    steps = np.repeat(np.arange(K), counts)
    positions = np.stack([traj.evaluate(times) for traj in trajectories])
    gaps = separations(problem, positions)
    found = []
    for r in range(problem.n_robots):
        for o in range(len(problem.obstacles)):
            found += _worst_per_step("obstacle", (r,), o, gaps["obstacles"][r, o], times, steps, tolerance)
    for p, (i, j) in enumerate(_pairs(problem.n_robots)):
        found += _worst_per_step("robots", (i, j), -1, gaps["robots"][p], times, steps, tolerance)
    for r in range(problem.n_robots):
        found += _worst_per_step("bounds", (r,), -1, gaps["bounds"][r], times, steps, tolerance)
    return sorted(found, key=lambda v: v.time)


def _worst_per_step(kind, robots, obstacle, gap, times, steps, tolerance) -> list[Violation]:
    out = []
    for k in np.unique(steps[gap <= tolerance]):
        on_step = np.flatnonzero(steps == k)
        worst = on_step[np.argmin(gap[on_step])]
        out.append(Violation(kind, robots, int(obstacle), int(k), float(times[worst]), float(gap[worst])))
    return out


def _pairs(n) -> list[tuple[int, int]]:
    return [(i, j) for i in range(n) for j in range(i + 1, n)]

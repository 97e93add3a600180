"""Plan a swarm: grid paths (ECBS), then smooth trajectories in corridors, then an exact check.

:func:`plan_swarm` runs the two stages of Hönig et al. (IEEE T-RO 2018) on a
:class:`~flatpilot.teams.swarm.SwarmProblem`:

1. :func:`flatpilot.teams.mapf.plan_paths`: conflict-free grid paths for robots as the planning
   ellipsoid, sum of costs within ``suboptimality`` of the optimum;
2. :mod:`flatpilot.teams.corridors`: per robot a degree-9 minimum-snap trajectory, continuous up
   to snap, inside its corridor boxes and the separating half-spaces (Clarabel QPs);
3. the check of what it promises, continuous in time: every control point inside its corridor
   (so the ball of the planning radius is clear) and the exact smallest ellipsoid distance over
   every pair and time (:func:`flatpilot.teams.separation.min_pair_distance`) at least 2 for
   the robot ellipsoid (``semi_axes``, without the margin).

The :class:`SwarmStatus` says what happened; only ``PLANNED`` has passed the check.

Examples
--------
>>> from flatpilot.teams.swarm import swarm_problem
>>> plan = plan_swarm(swarm_problem("swarm", 4))
>>> plan.status.name, len(plan.trajectories), plan.min_pair_scaled >= 2.0
('PLANNED', 4, True)
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field

import numpy as np

from flatpilot.errors import InfeasibleProblem, SolverError, check_positive

__all__ = ["SwarmStatus", "SwarmPlan", "plan_swarm"]

#: Pairs are minimized exactly where their pieces' control-point boxes come within this scaled
#: distance (the reported minimum is exact when below it, ``inf`` when no pair comes that close).
PAIR_THRESHOLD = 3.0
#: Control points may leave their corridor by this much (m) for the interior-point solver's tolerance.
CORRIDOR_TOLERANCE = 1e-6


class SwarmStatus(enum.Enum):
    """How :func:`plan_swarm` ended; truthy only for PLANNED."""

    PLANNED = "planned"
    NO_PATH = "no_path"
    TIMED_OUT = "timed_out"
    INFEASIBLE = "infeasible"     # the smoothing QP found no solution, or its solver gave up
    UNSAFE = "unsafe"

    def __bool__(self) -> bool:
        return self is SwarmStatus.PLANNED


@dataclass(frozen=True, eq=False)
class SwarmPlan:
    """Outcome of :func:`plan_swarm`.

    Attributes
    ----------
    problem : SwarmProblem
    status : SwarmStatus
    trajectories : tuple of Trajectory or None
        One per robot, all on the same breakpoints (one piece per grid step).
    paths : numpy.ndarray of int, shape (R, T + 1, 3) or None
        The grid paths (cells).
    makespan : float
        Duration (s) of the trajectories (``T`` steps), ``nan`` without a plan.
    sum_of_costs, lower_bound : int
        Grid-plan cost (sum of arrival steps) and the search's lower bound of the optimum.
    min_pair_scaled : float
        Smallest ``|E^-1 (p_i - p_j)|`` over pairs and times for the robot ellipsoid (2 touches).
    min_pair_distance : float
        Smallest distance (m) between two robot centres at one time (exact when below
        ``PAIR_THRESHOLD`` times the largest semi-axis, else ``inf``).
    min_clearance : float
        Smallest distance (m) from a robot centre to an obstacle minus the radius, sampled every
        ``step_duration / 20``; the corridors guarantee at least the margin at every time.
    seconds : dict
        Wall-clock time (s) of ``"paths"``, ``"smoothing"``, ``"check"`` and ``"total"``.
    message : str
        What went wrong, empty when planned.
    """

    problem: object
    status: SwarmStatus
    trajectories: tuple | None
    paths: np.ndarray | None
    makespan: float
    sum_of_costs: int
    lower_bound: int
    min_pair_scaled: float
    min_pair_distance: float
    min_clearance: float
    seconds: dict = field(default_factory=dict)
    message: str = ""

    def __bool__(self) -> bool:
        return bool(self.status)

    def summary(self) -> dict:
        """JSON-friendly numbers of the plan."""
        return {"status": self.status.value, "robots": self.problem.n_robots, "makespan": self.makespan,
                "sum_of_costs": self.sum_of_costs, "lower_bound": self.lower_bound,
                "min_pair_scaled": self.min_pair_scaled, "min_pair_distance": self.min_pair_distance,
                "min_clearance": self.min_clearance, "seconds": dict(self.seconds), "message": self.message}


def plan_swarm(problem, *, suboptimality: float = 1.5, time_limit: float = 300.0) -> SwarmPlan:
    """Plan every robot of ``problem``: grid paths, smoothing, exact check.

    Parameters
    ----------
    problem : SwarmProblem
    suboptimality : float, optional
        ECBS bound ``w >= 1`` on the grid plan's sum of costs (default 1.5).
    time_limit : float, optional
        Seconds for the grid search (default 300).

    Returns
    -------
    SwarmPlan
    """
    from flatpilot.teams.corridors import safe_corridors, separating_halfspaces, smooth_team, waypoints_of
    from flatpilot.teams.mapf import plan_paths

    time_limit = check_positive("time_limit", time_limit)
    begin = time.perf_counter()
    grid_plan = plan_paths(problem.grid.free, problem.start_cells, problem.goal_cells,
                           problem.resolution / problem.planning_semi_axes, suboptimality=suboptimality,
                           time_limit=time_limit)
    seconds = {"paths": grid_plan.seconds}
    if grid_plan.paths is None:
        status = SwarmStatus.TIMED_OUT if grid_plan.status == "timed_out" else SwarmStatus.NO_PATH
        message = (f"no conflict-free grid plan within {time_limit:g} s" if status is SwarmStatus.TIMED_OUT
                   else "a goal is out of reach on the grid, or no plan within the step limit")
        return _failed(problem, status, grid_plan, seconds, begin, message)
    paths = grid_plan.paths
    if paths.shape[1] < 2:                                                    # every robot starts at its goal
        paths = np.concatenate([paths, paths], axis=1)
    start = time.perf_counter()
    waypoints = waypoints_of(problem, paths)
    corridors = safe_corridors(problem, paths)
    try:
        polynomials = smooth_team(problem, waypoints, corridors, separating_halfspaces(problem, waypoints, corridors))
    except (InfeasibleProblem, SolverError) as exc:
        seconds["smoothing"] = time.perf_counter() - start
        return _failed(problem, SwarmStatus.INFEASIBLE, grid_plan, seconds, begin, str(exc))
    seconds["smoothing"] = time.perf_counter() - start
    start = time.perf_counter()
    checks = _check(problem, polynomials, corridors)
    seconds["check"] = time.perf_counter() - start
    seconds["total"] = time.perf_counter() - begin
    from flatpilot.trajectory import Trajectory

    status, message = SwarmStatus.PLANNED, ""
    if checks["corridor_excess"] > CORRIDOR_TOLERANCE or checks["min_pair_scaled"] < 2.0:
        status = SwarmStatus.UNSAFE
        message = (f"check failed: control points up to {checks['corridor_excess']:.3g} m outside their corridors, "
                   f"closest pair at scaled distance {checks['min_pair_scaled']:.4g} (2 touches)")
    return SwarmPlan(problem, status, tuple(Trajectory(p) for p in polynomials), paths,
                     float(polynomials[0].duration), grid_plan.cost, grid_plan.lower_bound,
                     checks["min_pair_scaled"], checks["min_pair_distance"], checks["min_clearance"], seconds, message)


def _failed(problem, status, grid_plan, seconds, begin, message) -> SwarmPlan:
    seconds["total"] = time.perf_counter() - begin
    return SwarmPlan(problem, status, None, grid_plan.paths, float("nan"), grid_plan.cost, grid_plan.lower_bound,
                     float("nan"), float("nan"), float("nan"), seconds, message)


def _check(problem, polynomials, corridors) -> dict:
    from flatpilot.teams.separation import bernstein_points, min_pair_distance

    excess = 0.0
    for r, pp in enumerate(polynomials):
        points = bernstein_points(pp.coefficients)                            # (T, 10, 3)
        excess = max(excess, float(np.max(corridors[r, :, None, 0] - points)),
                     float(np.max(points - corridors[r, :, None, 1])))
    scaled = min_pair_distance(polynomials, problem.semi_axes, threshold=PAIR_THRESHOLD)
    euclid = min_pair_distance(polynomials, np.ones(3), threshold=PAIR_THRESHOLD * problem.semi_axes.max())
    t = np.linspace(0.0, polynomials[0].duration, 20 * polynomials[0].n_segments + 1)
    positions = np.concatenate([pp.evaluate(t) for pp in polynomials])
    clearance = float(np.min(problem.world.distance(positions))) - problem.radius if problem.world.obstacles else np.inf
    return {"corridor_excess": excess, "min_pair_scaled": scaled.distance,
            "min_pair_distance": euclid.distance,
            "min_clearance": clearance}

"""Run an OMPL geometric planner (the ``ompl`` Python bindings, optional) with flatpilot's inputs.

Same contract as :mod:`flatpilot.planning.sampling`: a validity callable on ``(N, d)`` points,
a sampling box, a seed, and a :class:`~flatpilot.planning.SampledPath` that carries a path only on
an exact solution. OMPL checks motions itself, by sampling states ``resolution`` metres apart
(its state-validity-checking resolution, set as a fraction of the box's longest diagonal).
OMPL's seed is process-wide and takes effect only before OMPL first draws a random number, so
only the first seeded call of a process is reproducible (OMPL prints an error for later ones).

Examples
--------
>>> import numpy as np
>>> free = lambda p: np.linalg.norm(p - [5.0, 5.0], axis=1) > 2.0
>>> result = plan_with_ompl(free, [0, 0], [10, 10], [1, 1], [9, 9], resolution=0.05,
...                        planner="RRTstar", time_limit=0.3, seed=1)  # doctest: +SKIP
>>> result.status.name                                                    # doctest: +SKIP
'FOUND'
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, MissingDependency, check_positive
from flatpilot.planning.result import PlanStatus, SampledPath
from flatpilot.planning.sampling import _Problem, _polyline_cost

__all__ = ["plan_with_ompl"]


def plan_with_ompl(is_valid, lower, upper, start, goal, *, resolution: float, planner: str = "RRTstar",
                   time_limit: float = 1.0, seed: int | None = None) -> SampledPath:
    """Plan with an OMPL geometric planner.

    Parameters
    ----------
    is_valid : callable
        ``is_valid(points (N, d)) -> (N,) bool``; OMPL calls it one state at a time.
    lower, upper : array_like, shape (d,)
        Sampling box (m).
    start, goal : array_like, shape (d,)
    resolution : float
        Spacing (m) of OMPL's motion checks.
    planner : str, optional
        A class of ``ompl.geometric``: ``"RRTstar"``, ``"RRT"``, ``"PRM"``, ``"RRTConnect"``, ...
    time_limit : float, optional
        Seconds OMPL may plan (asymptotically optimal planners use all of it).
    seed : int, optional
        Seeds OMPL's process-wide random generator.

    Returns
    -------
    SampledPath
        ``FOUND`` only for OMPL's exact solutions; a timeout or an approximate solution gives
        ``BUDGET_EXHAUSTED`` with no path.

    Raises
    ------
    MissingDependency
        When the ``ompl`` package is not installed (``pip install ompl``).
    """
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        raise MissingDependency("plan_with_ompl needs OMPL's Python bindings: pip install ompl") from None
    prob = _Problem(is_valid, lower, upper, start, goal, None, resolution, None)
    failure = prob.endpoint_failure()
    if failure is not None:
        return failure
    if not hasattr(og, planner):
        raise InvalidInput(f"planner: ompl.geometric has no planner {planner!r}")
    time_limit = check_positive("time_limit", time_limit)
    ou.setLogLevel(ou.LOG_WARN)
    if seed is not None:
        ou.RNG.setSeed(int(seed))
    space = ob.RealVectorStateSpace(prob.dim)
    bounds = ob.RealVectorBounds(prob.dim)
    for i in range(prob.dim):
        bounds.setLow(i, float(prob.lower[i]))
        bounds.setHigh(i, float(prob.upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    dim = prob.dim
    setup.setStateValidityChecker(lambda s: bool(np.asarray(is_valid(np.array([[s[i] for i in range(dim)]])))[0]))
    setup.getSpaceInformation().setStateValidityCheckingResolution(
        check_positive("resolution", resolution) / float(np.linalg.norm(prob.upper - prob.lower)))
    start_state, goal_state = space.allocState(), space.allocState()
    for i in range(dim):
        start_state[i], goal_state[i] = float(prob.start[i]), float(prob.goal[i])
    setup.setStartAndGoalStates(start_state, goal_state)
    setup.setPlanner(getattr(og, planner)(setup.getSpaceInformation()))
    status = setup.solve(time_limit)
    if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        return SampledPath.failure(PlanStatus.BUDGET_EXHAUSTED, dim, f"OMPL {planner}: {status.asString()} after {time_limit} s")
    path = setup.getSolutionPath()
    points = np.array([[path.getState(k)[i] for i in range(dim)] for k in range(path.getStateCount())])
    return SampledPath(PlanStatus.FOUND, points, _polyline_cost(points), 0, path.getStateCount(), f"OMPL {planner}: found")

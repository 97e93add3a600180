"""Minimum-derivative trajectories: one segment with boundary derivatives, or many through waypoints.

The Euler-Lagrange optimum of ``integral (d^n x / dt^n)^2 dt`` is a polynomial of degree
``2n - 1`` on each segment (seed 000; seed 001 eq. 12-14 for snap, n = 4). Through waypoints at
given times the optimum is a spline whose derivatives are continuous up to ``2n - 2``; n = 2 is the
cubic spline. Every output (x, y, z, yaw, ...) is independent and solved at once.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_derivative, min_derivative_segment
>>> seg = min_derivative_segment([[0.0]], [[1.0]], 2.0, order=3)     # rest-to-rest min jerk
>>> float(seg.evaluate([1.0])[0, 0])                                  # halfway: 10/8 - 15/16 + 6/32
0.5
>>> pp = min_derivative([[0, 0], [1, 2], [3, 1]], [1.0, 2.0], order=4)
>>> pp.evaluate([1.0]).round(12).tolist()                             # passes the waypoint
[[1.0, 2.0]]
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.trajectory.banded import Solution, solve_banded
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.problem import WaypointProblem, waypoint_problem

__all__ = ["min_derivative", "min_derivative_segment", "solve", "SOLVERS"]


def _solvers():
    from flatpilot.trajectory.kkt import solve_kkt
    from flatpilot.trajectory.unconstrained import solve_unconstrained

    return {"banded": solve_banded, "kkt": solve_kkt, "unconstrained": solve_unconstrained}


#: Names accepted by ``solver=``: the default O(N) banded Cholesky with its optimality check and
#: coefficient-space fallback for strongly mixed durations, the dense KKT reference, and the dense
#: Richter-Bry-Roy unconstrained form (both references lose accuracy when durations are mixed).
SOLVERS = ("banded", "kkt", "unconstrained")


def solve(problem: WaypointProblem, solver: str = "banded") -> Solution:
    """Solve a validated :class:`~flatpilot.trajectory.problem.WaypointProblem` with ``solver``.

    Parameters
    ----------
    problem : WaypointProblem
        A validated problem.
    solver : str, optional
        A name in :data:`SOLVERS` (default ``"banded"``).

    Raises
    ------
    InvalidInput
        For an unknown solver name.
    """
    if solver == "banded":
        return solve_banded(problem)
    if solver not in SOLVERS:
        raise InvalidInput(f"solver: expected one of {SOLVERS}, got {solver!r}")
    return _solvers()[solver](problem)


def min_derivative(waypoints, durations=None, *, times=None, order: int = 4, start="rest", end="rest",
                   fixed=None, solver: str = "banded") -> PiecewisePolynomial:
    """The minimum-``order``-derivative spline through waypoints at given times.

    Parameters
    ----------
    waypoints : array_like, shape (M,) or (M, dim)
        Knot values, ``M >= 2`` (m for positions, rad for yaw).
    durations : array_like, shape (M - 1,), optional
        Segment durations (s); or give ``times``.
    times : array_like, shape (M,), optional
        Strictly increasing knot times (s).
    order : int, optional
        ``n``: 1 velocity, 2 acceleration, 3 jerk, 4 snap (default), up to ``MAX_ORDER``.
    start, end : {"rest", "free"} or array_like (k, dim), optional
        End derivatives 1..n-1: zero (default), free, or derivatives 1..k given (higher free).
    fixed : dict, optional
        ``{(waypoint_index, derivative): value (dim,)}``, interior derivatives to hold.
    solver : {"banded", "kkt", "unconstrained"}, optional
        Default "banded" (O(N), the optimum for durations mixed anywhere in 1e-4..1e3 s); the
        other two are dense references for well-graded durations.

    Returns
    -------
    PiecewisePolynomial
        Degree ``2n - 1``, ``dim`` outputs, with ``cost`` and ``order`` set.

    Raises
    ------
    InvalidInput
        See :func:`flatpilot.trajectory.problem.waypoint_problem`.
    """
    prob = waypoint_problem(waypoints, durations, times=times, order=order, start=start, end=end, fixed=fixed)
    sol = solve(prob, solver)
    return PiecewisePolynomial(prob.durations, sol.coefficients, prob.t0, sol.cost, prob.order)


def min_derivative_segment(start, end, duration: float, order: int = 4) -> PiecewisePolynomial:
    """The single minimum-``order``-derivative segment between given boundary derivatives.

    Parameters
    ----------
    start, end : array_like, shape (k, dim)
        Derivatives ``0 .. k-1`` at ``t = 0`` and ``t = duration`` (``1 <= k <= order``); the
        missing ones up to ``order - 1`` are zero (rest).
    duration : float
        Segment duration (s), positive.
    order : int, optional
        Derivative order ``n`` (default 4, snap): the result has degree ``2n - 1``.

    Returns
    -------
    PiecewisePolynomial
        One segment, with ``cost`` set.
    """
    a, b = check_array("start", start), check_array("end", end)
    for name, v in (("start", a), ("end", b)):
        if v.ndim != 2 or not 1 <= v.shape[0] <= order:
            raise InvalidInput(f"{name}: expected shape (k, dim) with 1 <= k <= order = {order}, got {v.shape}")
    if a.shape[1] != b.shape[1]:
        raise InvalidInput(f"end: dimension {b.shape[1]} does not match start's {a.shape[1]}")
    a, b = (np.vstack([v, np.zeros((order - v.shape[0], v.shape[1]))]) for v in (a, b))
    ends = ("rest", "rest") if order == 1 else (a[1:], b[1:])
    return min_derivative(np.vstack([a[0], b[0]]), [duration], order=order, start=ends[0], end=ends[1])

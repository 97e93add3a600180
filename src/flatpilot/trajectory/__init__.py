"""Polynomial trajectories for quadrotors: minimum-derivative splines, solvers, time allocation,
differential flatness, feasibility, yaw, primitives and export.

Every trajectory and primitive implements the reference protocol of
:mod:`flatpilot.vehicles.layout`: ``duration`` (s) and ``flat_outputs(t (K,)) -> (K, 18)``.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_snap_trajectory, trapezoidal_durations
>>> W = np.array([[0, 0, 1], [2, 0, 1], [2, 2, 2], [0, 2, 1]], dtype=float)
>>> traj = min_snap_trajectory(W, trapezoidal_durations(W, v_max=1.0, a_max=1.0), yaw="facing")
>>> traj.flat_outputs(np.linspace(0, traj.duration, 5)).shape
(5, 18)
"""

from flatpilot.trajectory.constrained import constrained_min_derivative
from flatpilot.trajectory.export import from_crazyflie_csv, to_crazyflie_csv
from flatpilot.trajectory.feasibility import FeasibilityReport, feasibility
from flatpilot.trajectory.flatness import FlatState, flat_state
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.primitives import Circle, Helix, Hover, Lemniscate, Line
from flatpilot.trajectory.problem import WaypointProblem, waypoint_problem
from flatpilot.trajectory.reference import Trajectory, min_snap_trajectory
from flatpilot.trajectory.repair import RepairResult, collision_free_trajectory
from flatpilot.trajectory.spline import SOLVERS, min_derivative, min_derivative_segment, solve
from flatpilot.trajectory.timing import (
    TimeAllocation,
    cost_and_gradient,
    optimize_durations,
    redistribute_durations,
    scale_to_limits,
    trapezoidal_durations,
)
from flatpilot.trajectory.yaw import facing_yaw, yaw_through

#: The ground robots' names, each with its module, loaded on first use: a quadrotor's flight does
#: not pay for their imports (scipy.interpolate).
_GROUND = {
    **dict.fromkeys(("BSplineBasis", "BasisTrajectory", "BezierBasis", "Condition", "LinearSolution",
                     "PolynomialBasis", "chained_boundary_trajectory", "fit_basis_trajectory",
                     "pose_boundary_trajectory", "solve_conditions"), "planar_basis"),
    **dict.fromkeys(("car_from_flat", "chained_from_flat", "unicycle_from_flat"), "planar_flatness"),
    **dict.fromkeys(("SplinePath", "TimedPath", "TimeScaling", "minimum_duration"), "timed_path"),
}

__all__ = [
    # ground robots (flat outputs x, y)
    "BSplineBasis",
    "BasisTrajectory",
    "BezierBasis",
    "Condition",
    "LinearSolution",
    "PolynomialBasis",
    "SplinePath",
    "TimeScaling",
    "TimedPath",
    "car_from_flat",
    "chained_boundary_trajectory",
    "chained_from_flat",
    "fit_basis_trajectory",
    "minimum_duration",
    "pose_boundary_trajectory",
    "solve_conditions",
    "unicycle_from_flat",
    # quadrotors
    "Circle",
    "FeasibilityReport",
    "FlatState",
    "Helix",
    "Hover",
    "Lemniscate",
    "Line",
    "PiecewisePolynomial",
    "RepairResult",
    "SOLVERS",
    "TimeAllocation",
    "Trajectory",
    "WaypointProblem",
    "collision_free_trajectory",
    "constrained_min_derivative",
    "cost_and_gradient",
    "facing_yaw",
    "feasibility",
    "flat_state",
    "from_crazyflie_csv",
    "min_derivative",
    "min_derivative_segment",
    "min_snap_trajectory",
    "optimize_durations",
    "redistribute_durations",
    "scale_to_limits",
    "solve",
    "to_crazyflie_csv",
    "trapezoidal_durations",
    "waypoint_problem",
    "yaw_through",
]


def __getattr__(name):
    if name in _GROUND:
        from importlib import import_module

        return getattr(import_module(f"flatpilot.trajectory.{_GROUND[name]}"), name)
    raise AttributeError(f"module 'flatpilot.trajectory' has no attribute {name!r}")


def __dir__():
    return __all__

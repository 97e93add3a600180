"""Polynomial trajectories for quadrotors: minimum-derivative splines, solvers, time allocation,
differential flatness, feasibility, yaw, primitives and export.

Every trajectory implements the reference protocol of :mod:`flatpilot.vehicles.layout`:
``duration`` (s) and ``flat_outputs(t (K,)) -> (K, 18)``.
"""

from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.problem import WaypointProblem, waypoint_problem
from flatpilot.trajectory.reference import Trajectory, min_snap_trajectory
from flatpilot.trajectory.spline import SOLVERS, min_derivative, min_derivative_segment, solve

__all__ = [
    "PiecewisePolynomial",
    "SOLVERS",
    "Trajectory",
    "WaypointProblem",
    "min_derivative",
    "min_derivative_segment",
    "min_snap_trajectory",
    "solve",
    "waypoint_problem",
]

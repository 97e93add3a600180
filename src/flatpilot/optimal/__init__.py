"""Optimal control by direct methods: multiple shooting over flatpilot's models, solved by IPOPT.

- :mod:`~flatpilot.optimal.models`: CasADi models (double integrator, quadrotor with rotor
  thrusts as inputs, unicycle, kinematic car);
- :mod:`~flatpilot.optimal.shooting`: the transcription (phases with free durations, RK4 shooting);
- :mod:`~flatpilot.optimal.waypoint_flight`: time-optimal quadrotor flight through waypoints;
- :mod:`~flatpilot.optimal.shooting_trajectory`: a shooting solution as an ordinary trajectory.
"""

from flatpilot.optimal.models import OCPModel, double_integrator, kinematic_car, quadrotor, unicycle
from flatpilot.optimal.shooting import MultipleShooting, OCPSolution, OCPStatus
from flatpilot.optimal.shooting_trajectory import shooting_trajectory
from flatpilot.optimal.waypoint_flight import TimeOptimalResult, TimeOptimalStatus, time_optimal_waypoints

__all__ = [
    "OCPModel", "double_integrator", "quadrotor", "unicycle", "kinematic_car",
    "MultipleShooting", "OCPSolution", "OCPStatus",
    "shooting_trajectory",
    "TimeOptimalResult", "TimeOptimalStatus", "time_optimal_waypoints",
]

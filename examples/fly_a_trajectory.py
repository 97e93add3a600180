"""Fly a minimum-snap trajectory through four waypoints with the SE(3) controller.

Run: ``python examples/fly_a_trajectory.py``
"""

import numpy as np

from flatpilot.control import SE3Controller
from flatpilot.sim import simulate
from flatpilot.trajectory import feasibility, min_snap_trajectory, trapezoidal_durations
from flatpilot.vehicles import Quadrotor, preset

params = preset("crazyflie")
waypoints = np.array([[0, 0, 1], [1, 0, 1.2], [1, 1, 1], [0, 1, 0.8]], dtype=float)
trajectory = min_snap_trajectory(waypoints, trapezoidal_durations(waypoints, v_max=1.0, a_max=1.0))
print("feasible for the crazyflie:", bool(feasibility(trajectory, params)))

result = simulate(Quadrotor(params), SE3Controller(params), trajectory, duration=trajectory.duration + 1.0)
error = np.linalg.norm(result.positions[-1] - waypoints[-1])
print(f"{result.status.name}: tracking RMSE {1000 * result.metrics()['position_rmse']:.2f} mm, "
      f"final error {1000 * error:.2f} mm")
assert result.status and error < 0.01

"""Time-optimal flight through five waypoints at the rotor limits, against minimum snap.

Run: ``python examples/time_optimal_flight.py``
"""

import numpy as np

from flatpilot.control import SE3Controller
from flatpilot.optimal import time_optimal_waypoints
from flatpilot.sim import simulate
from flatpilot.vehicles import Quadrotor, preset

params = preset("crazyflie")
waypoints = np.array([[0, 0, 1], [2, 0, 1.5], [2, 2, 1], [0, 2, 1.5], [0, 0, 1]], dtype=float)
plan = time_optimal_waypoints(waypoints, params, intervals=20)
print(f"{plan.status.value}: lap {plan.lap_time:.2f} s, minimum snap on the same limits "
      f"{plan.warm_start_time:.2f} s (IPOPT {plan.solution.solve_time:.1f} s, {plan.solution.iterations} iterations)")

flight = simulate(Quadrotor(params), SE3Controller(params), plan.trajectory, duration=plan.lap_time + 1.0, dt=0.001)
print(f"flown by SE(3): {flight.status.name}, tracking RMSE {100 * flight.metrics()['position_rmse']:.2f} cm")
assert plan and plan.lap_time < plan.warm_start_time and flight.status

"""A car's minimum-time lane change by direct optimal control, flown closed loop with steering limits.

Run: ``python examples/car_optimal_parking.py``
"""

import numpy as np

from flatpilot.control.car import CarFlatTracker, PurePursuit
from flatpilot.optimal import kinematic_car
from flatpilot.optimal.point_to_point import CarArcs, optimal_move
from flatpilot.sim.car import track_car_reference

wheelbase, max_steer = 1.0, 0.6
car = kinematic_car(wheelbase=wheelbase, max_speed=1.0, max_steer=max_steer)
move = optimal_move(car, [0.0, 0.0, 0.0], [5.0, 1.0, 0.0], intervals=60, guess_duration=6.0)
print(f"minimum time {move.duration:.2f} s ({move.status.value})")

reference = CarArcs(move, wheelbase)
for law in (CarFlatTracker(wheelbase=wheelbase, max_steer=max_steer, kp=2.0, kd=3.0),
            PurePursuit(wheelbase=wheelbase, max_steer=max_steer)):
    run = track_car_reference(reference, [0.0, 0.0, 0.0], law, dt=0.005, duration=move.duration + 3.0)
    print(f"{type(law).__name__:15s} largest tracking error {100 * run.errors().max():.1f} cm, "
          f"ends {100 * np.linalg.norm(run.states[-1, :2] - [5.0, 1.0]):.1f} cm from the goal")
assert move

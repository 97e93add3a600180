"""The kinematic car's mission: the ground robots' path on a map, timed for the car, driven closed loop.

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import OccupancyGrid
>>> grid = OccupancyGrid(np.zeros((40, 20), bool), resolution=0.1)
>>> result = fly_car_mission(grid, [0.5, 1.0, 0.0], [3.5, 1.0, 0.0], footprint_radius=0.15)
>>> result.status.name, result.reached_goal
('COMPLETE', True)
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import check_array, check_positive
from flatpilot.scenario.ground_mission import mission_result, plan_ground_path
from flatpilot.sim.car import track_car_reference
from flatpilot.sim.ground import ParkingRun

__all__ = ["fly_car_mission"]


def fly_car_mission(grid, start, goal, *, footprint_radius: float, wheelbase: float = 0.5, max_steer: float = 0.6,
                    v_max: float = 0.5, a_max: float = 0.5, kp: float = 2.0, kd: float = 3.0, dt: float = 0.01,
                    settle_time: float = 3.0, position_tol: float = 0.05, heading_tol: float = 0.1):
    """Plan a kinematic car from pose ``start`` to pose ``goal`` on a map and drive it closed loop.

    The path is the ground robots' (A* in C-space, pruning, a spline along the start and goal
    headings: :func:`flatpilot.scenario.ground_mission.plan_ground_path`); its timing meets the speed and
    acceleration limits, and its curvature the steering limit (else :class:`InfeasibleProblem`:
    no timing fixes a turn tighter than the car's). :class:`~flatpilot.control.car.CarFlatTracker`
    tracks it with the steering clipped to its limit; a car cannot turn in place, so there is no
    parking phase: the goal pose is met by the path's end.

    Parameters
    ----------
    grid : OccupancyGrid
        2-D map (True = occupied).
    start, goal : array_like, shape (3,)
        Poses ``[x, y, theta]`` (m, m, rad).
    footprint_radius : float
        Radius of the disc containing the car (m).
    wheelbase : float, optional
        ``L`` (m).
    max_steer : float, optional
        Steering limit (rad).
    v_max, a_max : float, optional
        Speed (m/s) and acceleration (m/s^2) limits of the timing.
    kp, kd : float, optional
        Tracking gains (1/s^2, 1/s).
    dt : float, optional
        RK4 step (s).
    settle_time : float, optional
        Driving time after the reference ends (s).
    position_tol, heading_tol : float, optional
        ``reached_goal`` within these (m, rad).

    Returns
    -------
    GroundMissionResult
        ``inputs`` are ``[v, phi]``; ``parking`` is all False.
    """
    from flatpilot.control.car import CarFlatTracker
    from flatpilot.trajectory.timed_path import TimedPath, TimeScaling, minimum_duration

    start = check_array("start", start, shape=(3,))
    goal = check_array("goal", goal, shape=(3,))
    radius = check_positive("footprint_radius", footprint_radius, allow_zero=True)
    law = CarFlatTracker(wheelbase=wheelbase, max_steer=max_steer, kp=kp, kd=kd)
    cspace, cell_path, waypoints, path = plan_ground_path(grid, start, goal, radius)
    duration = minimum_duration(path, v_max=v_max, a_max=a_max, wheelbase=wheelbase, max_steer=max_steer,
                                profile="quintic")
    timed = TimedPath(path, TimeScaling(path.duration, duration, "quintic"))
    track = track_car_reference(timed, start, law, dt=dt, duration=duration + check_positive("settle_time", settle_time,
                                                                                                allow_zero=True))
    none = ParkingRun(time=np.zeros(1), states=track.states[-1:, :3], inputs=np.zeros((0, 2)), reverse=False)
    return mission_result(grid, cspace, cell_path, waypoints, path, duration, goal, radius, track, none, position_tol,
                   heading_tol)

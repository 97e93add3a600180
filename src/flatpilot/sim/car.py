"""Closed-loop runs of the kinematic car with a tracking law (:mod:`flatpilot.control.car`).

The car's pose and the law's compensator ``xi`` are integrated together by RK4, the law
evaluated at every stage; the steering the car applies is clipped to its limit.

Examples
--------
>>> import numpy as np
>>> from flatpilot.control.car import CarFlatTracker
>>> from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling
>>> line = TimedPath(SplinePath.through([[0.0, 0.0], [6.0, 0.0]]), TimeScaling(6.0, 8.0))
>>> run = track_car_reference(line, [0.0, 0.4, 0.0], CarFlatTracker(wheelbase=1.0, max_steer=0.6))
>>> bool(run.errors()[0] > 0.39 and run.errors()[-1] < 0.02)
True
"""

from __future__ import annotations

import math

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.sim.ground import ParkingRun, TrackingRun, _result, plan_ground_path
from flatpilot.sim.integrate import rk4_step
from flatpilot.vehicles.ground import KinematicCar

__all__ = ["track_car_reference", "fly_car_mission"]


def track_car_reference(reference, start, law, *, dt: float = 0.01, duration: float | None = None) -> TrackingRun:
    """Drive the kinematic car along ``reference`` with ``law``.

    Parameters
    ----------
    reference : object
        ``duration`` (s) and ``planar_outputs(t (K,)) -> (position, velocity, acceleration)``, each (K, 2).
    start : array_like, shape (3,) or (4,)
        Pose ``[x, y, theta]`` (the compensator starts at the reference speed) or ``[x, y, theta, xi]``.
    law : CarFlatTracker or PurePursuit
        The tracking law; its ``wheelbase`` and ``max_steer`` define the car.
    dt : float, optional
        Step (s).
    duration : float, optional
        How long to drive (s); the reference's duration by default.

    Returns
    -------
    TrackingRun
        ``states`` ``(K, 4)`` ``[x, y, theta, xi]``, ``inputs`` ``(K - 1, 2)`` ``[v, phi]`` as applied.
    """
    dt = check_positive("dt", dt)
    T = reference.duration if duration is None else check_positive("duration", duration)
    x0 = check_array("start", start)
    if x0.shape == (3,):
        _, vel, _ = reference.planar_outputs(np.array([0.0]))
        x0 = np.append(x0, math.cos(x0[2]) * vel[0, 0] + math.sin(x0[2]) * vel[0, 1])
    elif x0.shape != (4,):
        raise InvalidInput(f"start: expected shape (3,) or (4,), got {x0.shape}")
    car = KinematicCar(wheelbase=law.wheelbase, max_steer=law.max_steer)
    steps = int(math.ceil(T / dt - 1e-9))

    def closed_loop(z, _):
        v, phi, xi_dot = law.command(z[4], z[:4], reference)
        return np.concatenate([car.derivative(z[:3], [v, phi]), [xi_dot, 1.0]])

    z = np.append(x0, 0.0)                      # time rides along as the last state
    states, inputs = [z], []
    for _ in range(steps):
        v, phi, _ = law.command(z[4], z[:4], reference)
        inputs.append([v, float(np.clip(phi, -car.max_steer, car.max_steer))])
        z = rk4_step(closed_loop, z, None, dt)
        states.append(z)
    states = np.array(states)
    planned, _, _ = reference.planar_outputs(np.minimum(states[:, 4], reference.duration))
    return TrackingRun(time=states[:, 4], states=states[:, :4], inputs=np.array(inputs), reference=planned)


def fly_car_mission(grid, start, goal, *, footprint_radius: float, wheelbase: float = 0.5, max_steer: float = 0.6,
                    v_max: float = 0.5, a_max: float = 0.5, kp: float = 2.0, kd: float = 3.0, dt: float = 0.01,
                    settle_time: float = 3.0, position_tol: float = 0.05, heading_tol: float = 0.1):
    """Plan a kinematic car from pose ``start`` to pose ``goal`` on a map and drive it closed loop.

    The path is the ground robots' (A* in C-space, pruning, a spline along the start and goal
    headings: :func:`flatpilot.sim.ground.plan_ground_path`); its timing meets the speed and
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
    return _result(grid, cspace, cell_path, waypoints, path, duration, goal, radius, track, none, position_tol,
                   heading_tol)

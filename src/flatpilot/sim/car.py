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
from flatpilot.sim.ground import TrackingRun
from flatpilot.sim.integrate import rk4_step
from flatpilot.vehicles.ground import KinematicCar

__all__ = ["track_car_reference"]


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

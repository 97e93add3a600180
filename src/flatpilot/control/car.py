"""Closed-loop tracking laws for the kinematic car: flatness-based dynamic feedback linearization
and pure pursuit.

The car ``x' = v cos theta``, ``y' = v sin theta``, ``theta' = v tan(phi) / L`` (inputs speed ``v``
and steering ``phi``, :class:`flatpilot.vehicles.ground.KinematicCar`) has the flat outputs
``(x, y)``. Their second derivatives are ``[x'', y''] = [[cos theta, -v sin theta], [sin theta,
v cos theta]] [v', v tan(phi) / L]``, so with the speed made a state of the controller (the
compensator ``xi = v``, ``xi' = a``) the law

    ``u = p_d'' + K_p (p_d - p) + K_d (p_d' - p')``,  ``a = cos theta u_x + sin theta u_y``,
    ``tan(phi) = L (cos theta u_y - sin theta u_x) / v^2``

makes the error obey ``e'' + K_d e' + K_p e = 0`` (:class:`CarFlatTracker`; exact while the
steering stays within its limit, singular at ``v = 0``). Pure pursuit (Coulter 1992) is the
familiar geometric baseline: steer onto the circle through the point ``lookahead`` seconds ahead
on the reference, ``phi = atan(2 L sin(alpha) / l_d)`` with ``alpha`` the bearing of that point in
the car's frame and ``l_d`` its distance (:class:`PurePursuit`).

Both laws take the car's state with the compensator ``[x, y, theta, xi]`` and a reference with
``planar_outputs(t) -> (position, velocity, acceleration)`` each ``(K, 2)`` (as
:class:`flatpilot.trajectory.timed_path.TimedPath`), and return ``(v, phi, xi_dot)``; the steering is
clipped to the car's limit. Run them with :func:`flatpilot.sim.car.track_car_reference`.

Examples
--------
>>> import numpy as np
>>> law = CarFlatTracker(wheelbase=1.0, max_steer=0.5, kp=1.0, kd=2.0)
>>> law.command_from([0.0, 0.0, 0.0, 1.0], [[0.0, 0.0]], [[1.0, 0.0]], [[0.0, 0.0]])   # on track
(1.0, 0.0, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = ["CarFlatTracker", "PurePursuit"]


def _check_car(wheelbase, max_steer):
    check_positive("wheelbase", wheelbase)
    steer = check_positive("max_steer", max_steer)
    if steer >= math.pi / 2:
        raise InvalidInput(f"max_steer: must be below pi/2 rad, got {steer!r}")


@dataclass(frozen=True)
class CarFlatTracker:
    """Dynamic feedback linearization of the kinematic car on its flat outputs ``(x, y)``.

    Parameters
    ----------
    wheelbase : float
        ``L`` (m).
    max_steer : float
        Steering limit (rad), below ``pi / 2``.
    kp : float
        Position gain (1/s^2), positive.
    kd : float
        Velocity gain (1/s), positive.
    min_speed : float, optional
        The steering divides by ``max(v, min_speed)^2`` (m/s): the law is singular at rest.
    """

    wheelbase: float
    max_steer: float
    kp: float = 1.0
    kd: float = 2.0
    min_speed: float = 0.05

    def __post_init__(self):
        _check_car(self.wheelbase, self.max_steer)
        for name in ("kp", "kd", "min_speed"):
            check_positive(name, getattr(self, name))

    def command(self, t: float, state, reference) -> tuple[float, float, float]:
        """``(v, phi, xi_dot)`` at time ``t`` (s) for ``state = [x, y, theta, xi]`` and a reference."""
        pos, vel, acc = reference.planar_outputs(np.array([float(t)]))
        return self.command_from(state, pos, vel, acc)

    def command_from(self, state, position, velocity, acceleration) -> tuple[float, float, float]:
        """The law on explicit reference values (each shape (1, 2)); see :meth:`command`.

        Parameters
        ----------
        state : array_like, shape (4,)
            ``[x, y, theta, xi]`` (m, m, rad, m/s), ``xi`` the commanded speed.
        position, velocity, acceleration : array_like, shape (1, 2)
            Reference flat outputs and their first two derivatives.
        """
        x, y, theta, xi = check_array("state", state, shape=(4,))
        c, s = math.cos(theta), math.sin(theta)
        p_d, v_d, a_d = (np.asarray(r, dtype=float).reshape(2) for r in (position, velocity, acceleration))
        u = a_d + self.kp * (p_d - [x, y]) + self.kd * (v_d - [xi * c, xi * s])
        speed = max(abs(xi), self.min_speed) * (1.0 if xi >= 0 else -1.0)
        curvature = (c * u[1] - s * u[0]) / (speed * abs(speed))
        phi = float(np.clip(math.atan(self.wheelbase * curvature), -self.max_steer, self.max_steer))
        return float(xi), phi, float(c * u[0] + s * u[1])


@dataclass(frozen=True)
class PurePursuit:
    """Pure pursuit of a timed reference (Coulter 1992), with the reference's speed fed forward.

    Parameters
    ----------
    wheelbase : float
        ``L`` (m).
    max_steer : float
        Steering limit (rad), below ``pi / 2``.
    lookahead : float
        How far ahead on the reference the pursued point lies (s), positive.
    speed_gain : float, optional
        Gain on the along-track error added to the reference speed (1/s).
    """

    wheelbase: float
    max_steer: float
    lookahead: float = 0.8
    speed_gain: float = 1.0

    def __post_init__(self):
        _check_car(self.wheelbase, self.max_steer)
        check_positive("lookahead", self.lookahead)
        check_positive("speed_gain", self.speed_gain, allow_zero=True)

    def command(self, t: float, state, reference) -> tuple[float, float, float]:
        """``(v, phi, 0)`` at time ``t`` (s) for ``state = [x, y, theta, xi]`` (``xi`` unused)."""
        x, y, theta, _ = check_array("state", state, shape=(4,))
        pos, vel, _ = reference.planar_outputs(np.array([float(t), min(float(t) + self.lookahead, reference.duration)]))
        c, s = math.cos(theta), math.sin(theta)
        dx, dy = pos[1, 0] - x, pos[1, 1] - y
        ahead_x, ahead_y = c * dx + s * dy, -s * dx + c * dy
        distance = math.hypot(ahead_x, ahead_y)
        phi = 0.0 if distance < 1e-9 else math.atan2(2.0 * self.wheelbase * ahead_y, distance**2)
        along = c * (pos[0, 0] - x) + s * (pos[0, 1] - y)
        v = c * vel[0, 0] + s * vel[0, 1] + self.speed_gain * along
        return float(v), float(np.clip(phi, -self.max_steer, self.max_steer)), 0.0

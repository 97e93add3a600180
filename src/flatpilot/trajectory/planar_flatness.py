"""Flatness maps of planar ground robots: flat outputs to states and inputs (seed 002).

The unicycle and the kinematic car are flat with flat output ``(x, y)``::

    theta = atan2(y', x')                  (+ pi when reversing)
    v     = +/- sqrt(x'^2 + y'^2)          (negative when reversing)
    w     = (x' y'' - y' x'') / (x'^2 + y'^2)
    phi   = atan(L (x' y'' - y' x'') / (x'^2 + y'^2)^(3/2))   (sign flips when reversing)

The heading is undefined where the speed vanishes: :func:`unicycle_from_flat` and
:func:`car_from_flat` raise there. A geometric path with a timing law
(:class:`flatpilot.trajectory.timed_path.TimedPath`) takes the heading from the path's tangent
instead, so it stays defined when the robot is at rest. The chained system
``x1' = u1, x2' = u2, x3' = x2 u1`` is flat with flat output ``(x1, x3)`` (:func:`chained_from_flat`).

Units: m, s, rad. Time samples have shape ``(K,)``; flat outputs ``(K, 2)``; unicycle and car
states ``(K, 3)`` ``[x, y, theta]``; inputs ``(K, 2)`` (``[v, w]`` or ``[v, phi]``).

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.planar_flatness import unicycle_from_flat
>>> t = np.linspace(0.0, 1.0, 5)
>>> p = np.stack([np.cos(t), np.sin(t)], axis=1)          # unit circle at 1 rad/s
>>> dp = np.stack([-np.sin(t), np.cos(t)], axis=1)
>>> states, inputs = unicycle_from_flat(p, dp, -p)
>>> inputs.round(12)[0]                                    # v = 1 m/s, w = 1 rad/s
array([1., 1.])
"""

from __future__ import annotations

import math

import numpy as np

from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array, check_positive

__all__ = ["unicycle_from_flat", "car_from_flat", "chained_from_flat"]


# ----------------------------------------------------------------------------- flatness maps


def unicycle_from_flat(position, velocity, acceleration, *, reverse=False, min_speed: float = 1e-6):
    """Unicycle states and inputs from the flat output ``(x, y)`` and its first two derivatives.

    Parameters
    ----------
    position, velocity, acceleration : array_like, shape (K, 2)
        ``(x, y)`` (m), ``(x', y')`` (m/s), ``(x'', y'')`` (m/s^2) at K samples.
    reverse : bool or array_like of bool, shape (K,), optional
        Drive backward: heading ``atan2(y', x') + pi`` and ``v < 0``.
    min_speed : float, optional
        Speed (m/s) below which the heading counts as undefined.

    Returns
    -------
    states : numpy.ndarray, shape (K, 3)
        ``[x, y, theta]``; ``theta`` unwrapped along the samples (continuous).
    inputs : numpy.ndarray, shape (K, 2)
        ``[v, w]``.

    Raises
    ------
    InvalidInput
        When the speed is below ``min_speed`` at some sample (named): the heading is not a function
        of the flat outputs there. Use :class:`~flatpilot.trajectory.timed_path.TimedPath` for paths that start or stop at rest.

    Examples
    --------
    >>> unicycle_from_flat([[0.0, 0.0]], [[0.0, 0.0]], [[1.0, 0.0]])
    Traceback (most recent call last):
    ...
    flatpilot.errors.InvalidInput: flat outputs: speed 0 m/s < min_speed at sample 0: the heading ...
    """
    p, dp, ddp = _flat_triplet(position, velocity, acceleration)
    speed, direction = _speed_and_direction(dp, reverse, min_speed)
    heading = np.unwrap(np.arctan2(dp[:, 1], dp[:, 0]) + np.where(direction < 0, np.pi, 0.0))
    yaw_rate = _cross(dp, ddp) / speed**2
    return np.column_stack([p, heading]), np.column_stack([direction * speed, yaw_rate])


def car_from_flat(position, velocity, acceleration, *, wheelbase: float, max_steer: float | None = None,
                  reverse=False, min_speed: float = 1e-6):
    """Kinematic-car states and inputs ``[v, phi]`` from the flat output ``(x, y)``.

    ``tan(phi) = L theta' / v = L (x' y'' - y' x'') / (x'^2 + y'^2)^(3/2)`` forward, with the sign
    flipped when reversing (``v < 0``).

    Parameters
    ----------
    position, velocity, acceleration : array_like, shape (K, 2)
        Flat output and derivatives (m, m/s, m/s^2).
    wheelbase : float
        ``L`` (m).
    max_steer : float, optional
        Steering limit (rad); exceeding it raises.
    reverse : bool or array_like of bool, shape (K,), optional
        Drive backward.
    min_speed : float, optional
        Speed (m/s) below which the heading counts as undefined.

    Returns
    -------
    states : numpy.ndarray, shape (K, 3)
        ``[x, y, theta]``.
    inputs : numpy.ndarray, shape (K, 2)
        ``[v, phi]``.

    Raises
    ------
    InvalidInput
        Zero speed (heading undefined), non-positive wheelbase.
    InfeasibleProblem
        When the path bends more tightly than ``max_steer`` allows (first sample named).

    Examples
    --------
    >>> p = [[1.0, 0.0]]; dp = [[0.0, 2.0]]; ddp = [[-4.0, 0.0]]      # circle of radius 1 m
    >>> _, inputs = car_from_flat(p, dp, ddp, wheelbase=1.0)
    >>> inputs.round(12)                                              # phi = atan(L / R) = pi/4
    array([[2.        , 0.78539816]])
    """
    wheelbase = check_positive("wheelbase", wheelbase)
    states, unicycle_inputs = unicycle_from_flat(position, velocity, acceleration, reverse=reverse,
                                                 min_speed=min_speed)
    v, w = unicycle_inputs[:, 0], unicycle_inputs[:, 1]
    steer = np.arctan(wheelbase * w / v)
    if max_steer is not None:
        max_steer = check_positive("max_steer", max_steer)
        over = np.flatnonzero(np.abs(steer) > max_steer)
        if over.size:
            i = int(over[0])
            raise InfeasibleProblem(
                f"steering angle {steer[i]:.4g} rad exceeds max_steer {max_steer:.4g} rad at sample {i} "
                f"(turn radius {abs(v[i] / w[i]):.4g} m < {wheelbase / math.tan(max_steer):.4g} m)")
    return states, np.column_stack([v, steer])


def chained_from_flat(flat, flat_rate, flat_accel, *, min_rate: float = 1e-9):
    """States and inputs of the chained system from its flat output ``z = (x1, x3)``.

    ``x1 = z1``, ``x3 = z2``, ``u1 = z1'``, ``x2 = x3' / x1' = z2' / z1'`` and
    ``u2 = x2' = (z2'' z1' - z2' z1'') / z1'^2``: states and inputs are functions of
    ``z, z', z''``, so the system is flat.

    Why ``(x2, x3)`` is not a flat output: from it one gets ``u2 = x2'`` and ``u1 = x3' / x2``,
    but ``x1 = x1(0) + integral u1 dt`` is an integral, not a function of ``(x2, x3)`` and
    finitely many derivatives. Indeed ``(x1 + c, x2, x3)`` solves the same equations with the
    same ``(x2, x3)`` for every constant ``c``, so ``x1`` cannot be recovered.

    Parameters
    ----------
    flat, flat_rate, flat_accel : array_like, shape (K, 2)
        ``z``, ``z'``, ``z''``.
    min_rate : float, optional
        ``|z1'|`` below which ``x2 = z2' / z1'`` counts as undefined.

    Returns
    -------
    states : numpy.ndarray, shape (K, 3)
        ``[x1, x2, x3]``.
    inputs : numpy.ndarray, shape (K, 2)
        ``[u1, u2]``.

    Raises
    ------
    InvalidInput
        When ``|z1'| < min_rate`` at some sample (named).

    Examples
    --------
    >>> states, inputs = chained_from_flat([[0.0, 0.0]], [[2.0, 6.0]], [[0.0, 4.0]])
    >>> states, inputs
    (array([[0., 3., 0.]]), array([[2., 2.]]))
    """
    z, dz, ddz = _flat_triplet(flat, flat_rate, flat_accel, names=("flat", "flat_rate", "flat_accel"))
    min_rate = check_positive("min_rate", min_rate)
    rate = dz[:, 0]
    slow = np.flatnonzero(np.abs(rate) < min_rate)
    if slow.size:
        i = int(slow[0])
        raise InvalidInput(f"flat outputs: x1' = {rate[i]:.3g} at sample {i}: "
                           "x2 = x3' / x1' is undefined where x1 stops")
    x2 = dz[:, 1] / rate
    u2 = (ddz[:, 1] * rate - dz[:, 1] * ddz[:, 0]) / rate**2
    return np.column_stack([z[:, 0], x2, z[:, 1]]), np.column_stack([rate, u2])


# ----------------------------------------------------------------------------- helpers


def _flat_triplet(position, velocity, acceleration, names=("position", "velocity", "acceleration")):
    p = check_array(names[0], position, shape=(None, 2))
    dp = check_array(names[1], velocity, shape=p.shape)
    ddp = check_array(names[2], acceleration, shape=p.shape)
    return p, dp, ddp


def _speed_and_direction(velocity, reverse, min_speed):
    min_speed = check_positive("min_speed", min_speed)
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    slow = np.flatnonzero(speed < min_speed)
    if slow.size:
        i = int(slow[0])
        raise InvalidInput(f"flat outputs: speed {speed[i]:.3g} m/s < min_speed at sample {i}: "
                           "the heading atan2(y', x') is undefined where the robot stops")
    reverse = np.broadcast_to(np.asarray(reverse, dtype=bool), speed.shape)
    return speed, np.where(reverse, -1.0, 1.0)


def _cross(a, b):
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]

"""Ground robots of seed 002: unicycle, kinematic car and the chained system.

Every model is a small frozen class with ``derivative(x, u) -> x_dot``, vectorized over any
leading batch shape: ``x`` has shape ``(..., n)`` and ``u`` shape ``(..., m)``. Angles in rad,
positions in m, speeds in m/s, time in s.

- :class:`Unicycle`: state ``[x, y, theta]``, input ``[v, w]``;
  ``x' = v cos theta, y' = v sin theta, theta' = w``.
- :class:`ExtendedUnicycle`: state ``[x, y, theta, v]``, input ``[a, w]``; the unicycle with
  ``v' = a`` (the dynamic extension used by flat-output PD tracking).
- :class:`KinematicCar`: state ``[x, y, theta]``, input ``[v, phi]``; ``theta' = v tan(phi) / L``,
  steering ``phi`` saturated to ``+/- max_steer``.
- :class:`ChainedSystem`: state ``[x1, x2, x3]``, input ``[u1, u2]``;
  ``x1' = u1, x2' = u2, x3' = x2 u1``.

``theta`` is the heading, measured from the world x axis counter-clockwise; ``v`` the signed
forward speed (negative when reversing); ``w`` the yaw rate. The unicycle cannot slip sideways:
``[x', y'] . [sin theta, -cos theta] = 0``. Discretize with :mod:`flatpilot.sim.integrate`
(forward Euler ``x_{i+1} = x_i + dt f(x_i, u_i)`` as in the notes, or RK4).

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles.ground import Unicycle, KinematicCar
>>> Unicycle().derivative([0.0, 0.0, np.pi / 2], [2.0, 0.5]).round(12)
array([0. , 2. , 0.5])
>>> car = KinematicCar(wheelbase=2.0, max_steer=0.5)
>>> car.derivative(np.zeros((4, 3)), np.tile([1.0, 0.3], (4, 1))).shape
(4, 3)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from flatpilot.errors import InvalidInput, check_positive

__all__ = ["Unicycle", "ExtendedUnicycle", "KinematicCar", "ChainedSystem"]


@dataclass(frozen=True)
class Unicycle:
    """Unicycle (differential drive without side slip), state ``[x, y, theta]``, input ``[v, w]``.

    Examples
    --------
    >>> Unicycle().derivative([1.0, 2.0, 0.0], [3.0, -1.0])
    array([ 3.,  0., -1.])
    """

    state_dim: ClassVar[int] = 3
    input_dim: ClassVar[int] = 2

    def derivative(self, x, u) -> np.ndarray:
        """Time derivative of the state.

        Parameters
        ----------
        x : array_like, shape (..., 3)
            ``[x (m), y (m), theta (rad)]``.
        u : array_like, shape (..., 2)
            ``[v (m/s), w (rad/s)]``.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
            ``[x', y', theta']``.
        """
        x, u = _state_and_input(x, u, 3, 2)
        theta, v, w = x[..., 2], u[..., 0], u[..., 1]
        return np.stack([v * np.cos(theta), v * np.sin(theta), w], axis=-1)


@dataclass(frozen=True)
class ExtendedUnicycle:
    """Unicycle with its speed as a state (dynamic extension): ``[x, y, theta, v]``, input ``[a, w]``.

    The flat outputs ``(x, y)`` of this model have relative degree two, ``[x'', y''] =
    [[cos theta, -v sin theta], [sin theta, v cos theta]] [a, w]``, which the flat-output PD
    tracker (:class:`flatpilot.control.ground.FlatPDTracker`) inverts where ``v != 0``.

    Examples
    --------
    >>> ExtendedUnicycle().derivative([0.0, 0.0, 0.0, 2.0], [0.5, 0.1])
    array([2. , 0. , 0.1, 0.5])
    """

    state_dim: ClassVar[int] = 4
    input_dim: ClassVar[int] = 2

    def derivative(self, x, u) -> np.ndarray:
        """Time derivative of the extended state.

        Parameters
        ----------
        x : array_like, shape (..., 4)
            ``[x (m), y (m), theta (rad), v (m/s)]``.
        u : array_like, shape (..., 2)
            ``[a (m/s^2), w (rad/s)]``.

        Returns
        -------
        numpy.ndarray, shape (..., 4)
            ``[x', y', theta', v']``.
        """
        x, u = _state_and_input(x, u, 4, 2)
        theta, v = x[..., 2], x[..., 3]
        return np.stack([v * np.cos(theta), v * np.sin(theta), u[..., 1], u[..., 0]], axis=-1)


@dataclass(frozen=True)
class KinematicCar:
    """Kinematic car (bicycle model, rear-axle reference point), state ``[x, y, theta]``, input ``[v, phi]``.

    ``x' = v cos theta, y' = v sin theta, theta' = v tan(phi) / L`` (seed 002 eq. A-C). The
    steering angle is saturated to ``[-max_steer, max_steer]`` before it acts, as a real
    steering rack would; :meth:`saturate` shows what the model applies.

    Parameters
    ----------
    wheelbase : float
        ``L``, distance between the axles (m), positive.
    max_steer : float
        Steering limit (rad), in ``(0, pi/2)``.

    Examples
    --------
    >>> car = KinematicCar(wheelbase=1.0, max_steer=np.pi / 4)
    >>> car.derivative([0.0, 0.0, 0.0], [2.0, 1.0]).round(12)     # phi clipped to pi/4
    array([2., 0., 2.])
    """

    wheelbase: float = 1.0
    max_steer: float = np.pi / 4

    state_dim: ClassVar[int] = 3
    input_dim: ClassVar[int] = 2

    def __post_init__(self):
        object.__setattr__(self, "wheelbase", check_positive("wheelbase", self.wheelbase))
        steer = check_positive("max_steer", self.max_steer)
        if steer >= np.pi / 2:
            raise InvalidInput(f"max_steer: must be below pi/2 rad (tan(phi) is unbounded there), got {steer!r}")
        object.__setattr__(self, "max_steer", steer)

    def saturate(self, u) -> np.ndarray:
        """Inputs with the steering angle clipped to the limit, shape (..., 2) -> (..., 2)."""
        u = np.array(u, dtype=float)
        u[..., 1] = np.clip(u[..., 1], -self.max_steer, self.max_steer)
        return u

    def derivative(self, x, u) -> np.ndarray:
        """Time derivative of the state.

        Parameters
        ----------
        x : array_like, shape (..., 3)
            ``[x (m), y (m), theta (rad)]``.
        u : array_like, shape (..., 2)
            ``[v (m/s), phi (rad)]``; ``phi`` is saturated to ``+/- max_steer``.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
        """
        x, u = _state_and_input(x, u, 3, 2)
        theta, v = x[..., 2], u[..., 0]
        phi = np.clip(u[..., 1], -self.max_steer, self.max_steer)
        return np.stack([v * np.cos(theta), v * np.sin(theta), v * np.tan(phi) / self.wheelbase], axis=-1)


@dataclass(frozen=True)
class ChainedSystem:
    """The chained (nonholonomic integrator) system of seed 002: ``x1' = u1, x2' = u2, x3' = x2 u1``.

    Its flat output is ``(x1, x3)`` (:func:`flatpilot.trajectory.planar_flatness.chained_from_flat`).

    Examples
    --------
    >>> ChainedSystem().derivative([0.0, 2.0, 0.0], [3.0, 1.0])
    array([3., 1., 6.])
    """

    state_dim: ClassVar[int] = 3
    input_dim: ClassVar[int] = 2

    def derivative(self, x, u) -> np.ndarray:
        """Time derivative of the state.

        Parameters
        ----------
        x : array_like, shape (..., 3)
            ``[x1, x2, x3]``.
        u : array_like, shape (..., 2)
            ``[u1, u2]``.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
        """
        x, u = _state_and_input(x, u, 3, 2)
        return np.stack([u[..., 0], u[..., 1], x[..., 1] * u[..., 0]], axis=-1)


def _state_and_input(x, u, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``x``, ``u`` as float arrays whose last axes are ``n`` and ``m`` long (cheap: no finiteness scan)."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    if x.ndim == 0 or x.shape[-1] != n:
        raise InvalidInput(f"x: expected shape (..., {n}), got {x.shape}")
    if u.ndim == 0 or u.shape[-1] != m:
        raise InvalidInput(f"u: expected shape (..., {m}), got {u.shape}")
    return x, u

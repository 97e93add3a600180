"""Disturbances and uncertainty: wind with seeded gusts, force/torque impulses, sensor noise.

Everything is sampled up front on the simulation's time grid from an explicit seed, so the same
seed gives the same flight, on every executor.

Gusts are a first-order Gauss-Markov process per world axis (the low-pass shape of a Dryden
spectrum): ``g' = -g / T + sigma sqrt(2 / T) xi``, stationary standard deviation ``sigma``
(m/s), correlation time ``T`` (s), sampled exactly at the grid (an AR(1) recursion).

Examples
--------
>>> import numpy as np
>>> from flatpilot.sim import Disturbances
>>> d = Disturbances(wind=[2.0, 0.0, 0.0], gust_std=0.5, seed=1)
>>> s = d.sample(np.linspace(0.0, 1.0, 101), n_vehicles=2)
>>> s["wind"].shape, s["noise"].shape
((2, 101, 3), (1, 1, 13))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = ["Disturbances", "Impulse"]


@dataclass(frozen=True)
class Impulse:
    """A constant push: ``value`` (N world-frame force, or N m body-frame torque) over ``[start, start + duration)``."""

    start: float
    duration: float
    value: tuple

    def __post_init__(self):
        check_positive("impulse.start", self.start, allow_zero=True)
        check_positive("impulse.duration", self.duration)
        object.__setattr__(self, "value", tuple(check_array("impulse.value", self.value, shape=(3,))))


@dataclass(frozen=True, eq=False)
class Disturbances:
    """What the world does to the vehicle beyond gravity.

    Parameters
    ----------
    wind : array_like, shape (3,)
        Mean wind velocity, world frame (m/s). Acts through the parameter set's body drag.
    gust_std : float
        Standard deviation of gusts on each axis (m/s); 0 switches them off.
    gust_time_constant : float
        Correlation time of the gusts (s).
    force_impulses, torque_impulses : sequence of Impulse
        External world-frame forces (N) and body-frame torques (N m).
    position_noise, velocity_noise, attitude_noise, rate_noise : float
        Standard deviations of the sensor noise on the measured state (m, m/s, rad, rad/s).
        Attitude noise perturbs each quaternion component by ``attitude_noise / 2`` before
        renormalization (a rotation of about ``attitude_noise`` rad).
    seed : int
        Seed of every random draw.
    """

    wind: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gust_std: float = 0.0
    gust_time_constant: float = 1.0
    force_impulses: tuple = ()
    torque_impulses: tuple = ()
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    attitude_noise: float = 0.0
    rate_noise: float = 0.0
    seed: int = 0

    def __post_init__(self):
        object.__setattr__(self, "wind", check_array("wind", self.wind, shape=(3,)))
        for name in ("gust_std", "position_noise", "velocity_noise", "attitude_noise", "rate_noise"):
            check_positive(name, getattr(self, name), allow_zero=True)
        check_positive("gust_time_constant", self.gust_time_constant)
        for name in ("force_impulses", "torque_impulses"):
            items = tuple(getattr(self, name))
            if not all(isinstance(i, Impulse) for i in items):
                raise InvalidInput(f"{name}: expected a sequence of Impulse")
            object.__setattr__(self, name, items)
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InvalidInput(f"seed: expected a non-negative integer, got {self.seed!r}")

    @property
    def has_noise(self) -> bool:
        return any(getattr(self, n) > 0 for n in ("position_noise", "velocity_noise", "attitude_noise", "rate_noise"))

    def sample(self, times, n_vehicles: int) -> dict:
        """Disturbance arrays on the grid ``times`` (K,) for ``n_vehicles``.

        Returns
        -------
        dict
            ``wind`` (S, K or 1, 3), ``force`` (S, K or 1, 3), ``torque`` (S, K or 1, 3) and
            ``noise`` (S, K or 1, 13) with S = 1 or ``n_vehicles``; a length-1 axis means constant.
        """
        t = np.asarray(times, dtype=float)
        rng = np.random.default_rng(self.seed)
        out = {"wind": self._wind(t, n_vehicles, rng),
               "force": _impulses(self.force_impulses, t),
               "torque": _impulses(self.torque_impulses, t)}
        out["noise"] = self._noise(t, n_vehicles, rng)
        return out

    def _wind(self, t, n, rng):
        if self.gust_std == 0:
            return self.wind.reshape(1, 1, 3).copy()
        dt = np.diff(t, prepend=t[0])
        phi = np.exp(-dt / self.gust_time_constant)
        xi = rng.standard_normal((n, t.size, 3))
        g = np.empty((n, t.size, 3))
        g[:, 0] = self.gust_std * xi[:, 0]
        for k in range(1, t.size):
            g[:, k] = phi[k] * g[:, k - 1] + self.gust_std * np.sqrt(1 - phi[k] ** 2) * xi[:, k]
        return g + self.wind

    def _noise(self, t, n, rng):
        if not self.has_noise:
            return np.zeros((1, 1, 13))
        std = np.repeat([self.position_noise, self.velocity_noise, self.attitude_noise / 2, self.rate_noise], [3, 3, 4, 3])
        return rng.standard_normal((n, t.size, 13)) * std


def _impulses(impulses, t):
    if not impulses:
        return np.zeros((1, 1, 3))
    out = np.zeros((1, t.size, 3))
    for imp in impulses:
        on = (t >= imp.start) & (t < imp.start + imp.duration)
        out[0, on] += imp.value
    return out

"""Disturbances and uncertainty: wind with seeded gusts, force/torque impulses, sensor noise, and
model mismatch between the plant and a controller's model.

Everything is sampled up front on the simulation's time grid from an explicit seed, so the same
seed gives the same flight, on every executor.

Gusts (``gust_model``):

- ``"gauss-markov"`` (default): a first-order Gauss-Markov process per world axis (the low-pass
  shape of a Dryden spectrum): ``g' = -g / T + sigma sqrt(2 / T) xi``, stationary standard
  deviation ``sigma`` (m/s), correlation time ``T`` (s), sampled exactly at the grid (AR(1)).
- ``"dryden"``: the Dryden spectra (MIL-F-8785C form) with length scale ``L`` (m) at airspeed ``V``
  (m/s), ``tau = L / V``: along the mean wind ``H_u(s) ~ 1 / (1 + tau s)``, across it and
  vertically ``H_v(s) = H_w(s) ~ (1 + sqrt(3) tau s) / (1 + tau s)^2``, each scaled to the
  stationary standard deviation ``sigma``. Each filter runs as its exact discretization
  (``x_{k+1} = A_d x_k + w_k``, ``w_k ~ N(0, P - A_d P A_d^T)`` with ``P`` the stationary
  covariance), started in its stationary distribution. ``V`` is ``gust_airspeed`` or the mean
  wind speed (at least 1 m/s); "along" is the mean wind's horizontal direction (world x in calm air).

Model mismatch: :func:`mismatched_model` scales the mass and inertia of a parameter set, for a
controller that believes in the wrong vehicle (``SE3Controller(mismatched_model(p, 1.2))`` flying
``Quadrotor(p)``).

Examples
--------
>>> import numpy as np
>>> from flatpilot.sim import Disturbances
>>> d = Disturbances(wind=[2.0, 0.0, 0.0], gust_std=0.5, seed=1)
>>> s = d.sample(np.linspace(0.0, 1.0, 101), n_vehicles=2)
>>> s["wind"].shape, s["noise"].shape
((2, 101, 3), (1, 1, 13))
>>> d = Disturbances(wind=[2.0, 0.0, 0.0], gust_std=0.5, gust_model="dryden", gust_length_scale=20.0, seed=1)
>>> d.sample(np.linspace(0.0, 1.0, 101), n_vehicles=3)["wind"].shape
(3, 101, 3)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import dataclasses

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = ["Disturbances", "Impulse", "mismatched_model", "GUST_MODELS"]

#: Accepted values of :attr:`Disturbances.gust_model`.
GUST_MODELS = ("gauss-markov", "dryden")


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
        Correlation time of the Gauss-Markov gusts (s).
    gust_model : {"gauss-markov", "dryden"}
        Gust spectrum (module docstring).
    gust_length_scale : float
        Dryden length scale ``L`` (m).
    gust_airspeed : float, optional
        Dryden airspeed ``V`` (m/s); default the mean wind speed, at least 1 m/s.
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
    gust_model: str = "gauss-markov"
    gust_length_scale: float = 10.0
    gust_airspeed: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "wind", check_array("wind", self.wind, shape=(3,)))
        for name in ("gust_std", "position_noise", "velocity_noise", "attitude_noise", "rate_noise"):
            check_positive(name, getattr(self, name), allow_zero=True)
        check_positive("gust_time_constant", self.gust_time_constant)
        if self.gust_model not in GUST_MODELS:
            raise InvalidInput(f"gust_model: expected one of {GUST_MODELS}, got {self.gust_model!r}")
        check_positive("gust_length_scale", self.gust_length_scale)
        if self.gust_airspeed is not None:
            check_positive("gust_airspeed", self.gust_airspeed)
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
        if self.gust_model == "dryden":
            return self._dryden(t, n, rng) + self.wind
        dt = np.diff(t, prepend=t[0])
        phi = np.exp(-dt / self.gust_time_constant)
        xi = rng.standard_normal((n, t.size, 3))
        g = np.empty((n, t.size, 3))
        g[:, 0] = self.gust_std * xi[:, 0]
        drive = (self.gust_std * np.sqrt(1 - phi ** 2))[None, :, None] * xi
        for k in range(1, t.size):  # vectorized over vehicles and axes; cheaper than importing scipy.signal
            g[:, k] = phi[k] * g[:, k - 1] + drive[:, k]
        return g + self.wind

    @property
    def dryden_time_constant(self) -> float:
        """``tau = L / V`` (s) of the Dryden filters."""
        airspeed = self.gust_airspeed or max(float(np.linalg.norm(self.wind)), 1.0)
        return self.gust_length_scale / airspeed

    def _dryden(self, t, n, rng):
        """Dryden gusts (n, K, 3), world frame: along the mean wind, across it, vertical."""
        tau = self.dryden_time_constant
        along = np.array([self.wind[0], self.wind[1], 0.0])
        along = along / np.linalg.norm(along) if np.linalg.norm(along) > 0 else np.array([1.0, 0.0, 0.0])
        axes = np.stack([along, np.cross([0.0, 0.0, 1.0], along), [0.0, 0.0, 1.0]])
        comps = [_filtered_noise(*_dryden_filter(tau, order), t, n, rng) for order in (1, 2, 2)]
        return self.gust_std * np.einsum("nkc,cd->nkd", np.stack(comps, -1), axes)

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


def mismatched_model(params, mass_scale: float = 1.0, inertia_scale: float = 1.0):
    """A copy of ``params`` with mass and inertia scaled: the vehicle a controller wrongly believes in.

    Parameters
    ----------
    params : QuadrotorParams
    mass_scale, inertia_scale : float
        Positive factors on the mass and on the whole inertia matrix.

    Returns
    -------
    QuadrotorParams
        Named ``"<name>-mismatched"``; everything else unchanged.

    Raises
    ------
    InvalidInput
        For non-positive factors, or a mass the rotors could not lift.

    Examples
    --------
    >>> from flatpilot.vehicles import preset
    >>> round(mismatched_model(preset("crazyflie"), mass_scale=1.1).mass, 6)
    0.033
    """
    from flatpilot.vehicles.params import QuadrotorParams

    if not isinstance(params, QuadrotorParams):
        raise InvalidInput(f"params: expected QuadrotorParams, got {type(params).__name__}")
    ms, js = check_positive("mass_scale", mass_scale), check_positive("inertia_scale", inertia_scale)
    return dataclasses.replace(params, name=f"{params.name}-mismatched", mass=params.mass * ms,
                               inertia=params.inertia * js)


def _dryden_filter(tau, order):
    """State space ``(A, C, P)`` of the Dryden shaping filter, output scaled to unit stationary variance."""
    from scipy.linalg import solve_continuous_lyapunov

    a = 1.0 / tau
    if order == 1:
        A, B, C = np.array([[-a]]), np.array([[1.0]]), np.array([[a]])
    else:  # (sqrt(3) a s + a^2) / (s + a)^2
        A, B, C = np.array([[0.0, 1.0], [-a * a, -2.0 * a]]), np.array([[0.0], [1.0]]), np.array([[a * a, np.sqrt(3.0) * a]])
    P = solve_continuous_lyapunov(A, -B @ B.T)
    return A, C / np.sqrt((C @ P @ C.T)[0, 0]), P


def _filtered_noise(A, C, P, t, n, rng):
    """Stationary filter output on the grid ``t`` (K,) for ``n`` vehicles, shape (n, K), unit variance."""
    from scipy.linalg import expm

    m = A.shape[0]
    L0 = np.linalg.cholesky(P)
    x = rng.standard_normal((n, m)) @ L0.T
    out = np.empty((n, t.size))
    out[:, 0] = x @ C[0]
    steps = {}
    for k in range(1, t.size):
        dt = round(float(t[k] - t[k - 1]), 15)
        if dt not in steps:
            Ad = expm(A * dt)
            Q = P - Ad @ P @ Ad.T
            steps[dt] = (Ad, np.linalg.cholesky(Q + 1e-15 * np.eye(m) * np.trace(P)))
        Ad, Lq = steps[dt]
        x = x @ Ad.T + rng.standard_normal((n, m)) @ Lq.T
        out[:, k] = x @ C[0]
    return out

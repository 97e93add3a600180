"""Timed paths for ground robots: a geometric path ``p(s)`` and a timing law ``s(t)`` (seed 002).

A path (:class:`SplinePath`, or any object with ``duration`` and ``evaluate(s, order)``) and a
timing law ``s(t) = S g(t / T)`` (:class:`TimeScaling`); every speed scales with ``1 / T`` and
every acceleration with ``1 / T^2``, so :func:`minimum_duration` finds the shortest ``T`` meeting
``v_max``, ``a_max``, ``w_max`` and a steering-rate limit. The notes' example: 100 (km) at
``v_max = 5`` needs ``T >= 20``. :class:`TimedPath` combines the two and implements the ground
reference protocol (``duration``, ``planar_outputs(t)``, ``unicycle(t)``, ``car(t, ...)``).

Units: m, s, rad. Time samples ``t`` have shape ``(K,)``; positions ``(K, 2)``; states ``(K, 3)``
``[x, y, theta]``; inputs ``(K, 2)`` (``[v, w]`` or ``[v, phi]``).

Examples
--------
>>> from flatpilot.trajectory.timed_path import SplinePath, TimeScaling, TimedPath
>>> line = SplinePath.through([[0.0, 0.0], [10.0, 0.0]])
>>> position, velocity, _ = TimedPath(line, TimeScaling(line.duration, 5.0, "linear")).planar_outputs([2.5])
>>> position.round(12), velocity.round(12)
(array([[5., 0.]]), array([[2., 0.]]))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.interpolate

from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array, check_positive
from flatpilot.trajectory.planar_basis import _check_count
from flatpilot.trajectory.planar_flatness import _cross

__all__ = ["SplinePath", "TimeScaling", "minimum_duration", "TimedPath"]


# ----------------------------------------------------------------------------- paths and timing


@dataclass(frozen=True, eq=False)
class SplinePath:
    """Planar geometric path ``p(s)``, a cubic spline through points, ``s`` the chord length.

    Attributes
    ----------
    spline : scipy.interpolate.BSpline
        ``p(s)``, values shape (2,).
    duration : float
        Parameter range ``S`` (m of chord length); ``s`` runs over ``[0, S]``.

    Examples
    --------
    >>> path = SplinePath.through([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    >>> path.duration, path.evaluate([1.0], order=1).round(12)
    (2.0, array([[1., 0.]]))
    """

    spline: scipy.interpolate.BSpline
    duration: float

    @classmethod
    def through(cls, points, *, start_heading: float | None = None, goal_heading: float | None = None) -> "SplinePath":
        """Interpolating cubic spline through ``points`` (M, 2), ``M >= 2``, no two consecutive equal.

        ``start_heading`` / ``goal_heading`` (rad) clamp the unit tangent at that end; an end
        without one is "natural" (zero second derivative). Two points give a straight segment.
        """
        pts = check_array("points", points, shape=(None, 2))
        if pts.shape[0] < 2:
            raise InvalidInput(f"points: need at least 2, got {pts.shape[0]}")
        chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(chord == 0.0):
            raise InvalidInput(f"points: consecutive duplicates at index {int(np.flatnonzero(chord == 0.0)[0])}")
        s = np.concatenate([[0.0], np.cumsum(chord)])
        ends = tuple([(2, np.zeros(2))] if h is None else [(1, np.array([math.cos(h), math.sin(h)]))]
                     for h in (start_heading, goal_heading))
        spline = scipy.interpolate.make_interp_spline(s, pts, k=3, bc_type=ends)
        return cls(spline, float(s[-1]))

    def evaluate(self, s, order: int = 0) -> np.ndarray:
        """``order``-th derivative with respect to ``s`` at ``s`` (K,); returns shape (K, 2)."""
        s = check_array("s", s, ndim=1)
        order = _check_count("order", order, minimum=0)
        if order > self.spline.k:
            return np.zeros((s.size, 2))
        return self.spline(s, nu=order)


_PROFILES = {
    "linear": (lambda u: u, lambda u: np.ones_like(u), lambda u: np.zeros_like(u)),
    "cubic": (lambda u: 3 * u**2 - 2 * u**3, lambda u: 6 * u - 6 * u**2, lambda u: 6 - 12 * u),
    "quintic": (lambda u: 10 * u**3 - 15 * u**4 + 6 * u**5,
                lambda u: 30 * u**2 - 60 * u**3 + 30 * u**4,
                lambda u: 60 * u - 180 * u**2 + 120 * u**3),
}


@dataclass(frozen=True)
class TimeScaling:
    """Timing law ``s(t) = S g(t / T)`` on a path of parameter range ``S``.

    Profiles ``g`` on ``[0, 1]``: ``"linear"`` (constant speed, ``g = u``), ``"cubic"``
    (``3u^2 - 2u^3``, rest to rest) and ``"quintic"`` (``10u^3 - 15u^4 + 6u^5``, rest to rest
    with zero acceleration at the ends).

    Parameters
    ----------
    length : float
        ``S``, the path's parameter range (m for arc or chord length), positive.
    duration : float
        ``T`` (s), positive.
    profile : {"linear", "cubic", "quintic"}, optional

    Examples
    --------
    >>> TimeScaling(100.0, 20.0, "linear").evaluate([10.0])      # 100 m in 20 s: 5 m/s
    (array([50.]), array([5.]), array([0.]))
    """

    length: float
    duration: float
    profile: str = "quintic"

    def __post_init__(self):
        object.__setattr__(self, "length", check_positive("length", self.length))
        object.__setattr__(self, "duration", check_positive("duration", self.duration))
        _profile(self.profile)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``s``, ``s'`` and ``s''`` at times ``t`` (K,), clipped to ``[0, T]``; each shape (K,)."""
        t = check_array("t", t, ndim=1)
        u = np.clip(t / self.duration, 0.0, 1.0)
        g, dg, ddg = _profile(self.profile)
        S, T = self.length, self.duration
        return S * g(u), S * dg(u) / T, S * ddg(u) / T**2


def minimum_duration(path, *, v_max: float, a_max: float | None = None, w_max: float | None = None,
                     steer_rate_max: float | None = None, wheelbase: float | None = None,
                     max_steer: float | None = None, profile: str = "quintic", samples: int = 2001) -> float:
    """Shortest duration ``T`` for which ``path`` timed by ``profile`` respects the limits.

    With ``s = S g(u)``, ``u = t / T``: speed ``|p_s| S g' / T``, acceleration
    ``|p_ss (S g')^2 + p_s S g''| / T^2``, yaw rate ``|theta_s| S g' / T`` and steering rate
    ``|phi_s| S g' / T``, so each limit gives a lower bound on ``T``, evaluated on ``samples`` values
    of ``u``. The notes' example: a 100 (km) path at ``v_max = 5`` with constant speed needs
    ``T >= 20``.

    Parameters
    ----------
    path : SplinePath, BasisTrajectory or any object with ``duration`` and ``evaluate(s, order)``
        returning shape (K, 2)
        Geometric path ``p(s)``, ``s`` in ``[0, path.duration]``, with a non-vanishing tangent.
    v_max : float
        Speed limit (m/s).
    a_max : float, optional
        Acceleration limit (m/s^2), on the magnitude of ``p''``.
    w_max : float, optional
        Yaw-rate limit (rad/s).
    steer_rate_max : float, optional
        Steering-rate limit (rad/s); needs ``wheelbase``.
    wheelbase : float, optional
        ``L`` (m) of the car, for the steering angle ``phi = atan(L kappa)``.
    max_steer : float, optional
        Steering limit (rad); a geometric property no timing can fix.
    profile : {"linear", "cubic", "quintic"}, optional
    samples : int, optional
        Number of ``u`` samples (>= 2).

    Returns
    -------
    float
        ``T`` (s).

    Raises
    ------
    InfeasibleProblem
        When the path is tighter than ``max_steer`` allows anywhere.
    InvalidInput
        Non-positive limits, a steering limit without ``wheelbase``, a path whose tangent vanishes.

    Examples
    --------
    >>> line = SplinePath.through([[0.0, 0.0], [100.0, 0.0]])
    >>> round(minimum_duration(line, v_max=5.0, profile="linear"), 9)
    20.0
    >>> round(minimum_duration(line, v_max=5.0, profile="cubic"), 9)      # peak speed 1.5 S / T
    30.0
    """
    v_max = check_positive("v_max", v_max)
    samples = _check_count("samples", samples, minimum=2)
    g, dg, ddg = _profile(profile)
    u = np.linspace(0.0, 1.0, samples)
    S = check_positive("path.duration", path.duration)
    s, q, r = S * g(u), S * dg(u), S * ddg(u)
    p1, p2, p3 = (path.evaluate(s, order) for order in (1, 2, 3))
    speed = np.linalg.norm(p1, axis=1)
    if np.any(speed <= 1e-12 * max(1.0, speed.max())):
        raise InvalidInput("path: its tangent vanishes somewhere, so the heading is undefined there")
    bounds = [float(np.max(speed * q)) / v_max]
    if a_max is not None:
        accel = np.linalg.norm(p2 * q[:, None] ** 2 + p1 * r[:, None], axis=1)
        bounds.append(math.sqrt(float(np.max(accel)) / check_positive("a_max", a_max)))
    cross = _cross(p1, p2)
    if w_max is not None:
        bounds.append(float(np.max(np.abs(cross / speed**2) * q)) / check_positive("w_max", w_max))
    if steer_rate_max is not None or max_steer is not None:
        if wheelbase is None:
            raise InvalidInput("wheelbase: needed for steering limits (phi = atan(L kappa))")
        L = check_positive("wheelbase", wheelbase)
        kappa = cross / speed**3
        if max_steer is not None:
            _check_steer(np.arctan(L * kappa), check_positive("max_steer", max_steer), s)
        if steer_rate_max is not None:
            dkappa = (_cross(p1, p3) * speed**2 - 3.0 * cross * np.sum(p1 * p2, axis=1)) / speed**5
            steer_rate = np.abs(L * dkappa / (1.0 + (L * kappa) ** 2)) * q
            bounds.append(float(np.max(steer_rate)) / check_positive("steer_rate_max", steer_rate_max))
    return max(bounds)


@dataclass(frozen=True, eq=False)
class TimedPath:
    """A geometric path followed with a timing law: flat outputs, states and inputs at any time.

    The heading comes from the path's tangent ``p_s``, so it is defined even where the robot
    rests (rest-to-rest profiles start and stop with zero speed).

    Parameters
    ----------
    path : SplinePath, BasisTrajectory or any object with ``duration`` and ``evaluate(s, order)``
    timing : TimeScaling
        Its ``length`` must equal ``path.duration``.
    reverse : bool, optional
        Drive the path backward (heading opposite to the tangent, ``v <= 0``).

    Examples
    --------
    >>> line = SplinePath.through([[0.0, 0.0], [10.0, 0.0]])
    >>> timed = TimedPath(line, TimeScaling(line.duration, 4.0, "cubic"))
    >>> states, inputs = timed.unicycle(np.array([0.0, 2.0]))
    >>> inputs.round(12)                                   # at rest, then 1.5 S / T = 3.75 m/s
    array([[0.  , 0.  ],
           [3.75, 0.  ]])
    """

    path: object
    timing: TimeScaling
    reverse: bool = False

    def __post_init__(self):
        if not math.isclose(self.timing.length, self.path.duration, rel_tol=1e-12, abs_tol=1e-12):
            raise InvalidInput(f"timing.length: {self.timing.length} must equal path.duration {self.path.duration}")

    @property
    def duration(self) -> float:
        """``T`` (s)."""
        return self.timing.duration

    def planar_outputs(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration of ``(x, y)`` at times ``t`` (K,); each shape (K, 2)."""
        s, ds, dds = self.timing.evaluate(t)
        p0, p1, p2 = (self.path.evaluate(s, order) for order in (0, 1, 2))
        return p0, p1 * ds[:, None], p2 * ds[:, None] ** 2 + p1 * dds[:, None]

    def unicycle(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Unicycle states ``[x, y, theta]`` (K, 3) and inputs ``[v, w]`` (K, 2) at times ``t`` (K,)."""
        s, ds, _ = self.timing.evaluate(t)
        p0, p1, p2 = (self.path.evaluate(s, order) for order in (0, 1, 2))
        tangent = np.linalg.norm(p1, axis=1)
        if np.any(tangent == 0.0):
            raise InvalidInput("path: its tangent vanishes, so the heading is undefined there")
        sign = -1.0 if self.reverse else 1.0
        heading = np.unwrap(np.arctan2(p1[:, 1], p1[:, 0]) + (np.pi if self.reverse else 0.0))
        yaw_rate = _cross(p1, p2) / tangent**2 * ds
        return np.column_stack([p0, heading]), np.column_stack([sign * tangent * ds, yaw_rate])

    def car(self, t, wheelbase: float, max_steer: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Car states ``[x, y, theta]`` (K, 3) and inputs ``[v, phi]`` (K, 2) at times ``t`` (K,).

        ``phi = atan(L kappa)`` from the path's curvature (sign flipped when reversing), defined at
        rest too. Raises :class:`~flatpilot.errors.InfeasibleProblem` beyond ``max_steer``.
        """
        L = check_positive("wheelbase", wheelbase)
        states, inputs = self.unicycle(t)
        s = self.timing.evaluate(t)[0]
        p1, p2 = self.path.evaluate(s, 1), self.path.evaluate(s, 2)
        steer = np.arctan(L * _cross(p1, p2) / np.linalg.norm(p1, axis=1) ** 3) * (-1.0 if self.reverse else 1.0)
        if max_steer is not None:
            _check_steer(steer, check_positive("max_steer", max_steer), s)
        return states, np.column_stack([inputs[:, 0], steer])


# ----------------------------------------------------------------------------- helpers


def _check_steer(steer, max_steer, s):
    over = np.flatnonzero(np.abs(steer) > max_steer)
    if over.size:
        i = int(over[0])
        raise InfeasibleProblem(f"path needs steering {steer[i]:.4g} rad beyond max_steer {max_steer:.4g} rad "
                                f"at s = {s[i]:.4g}: no timing can fix the curvature")


def _profile(name):
    if name not in _PROFILES:
        raise InvalidInput(f"profile: expected one of {sorted(_PROFILES)}, got {name!r}")
    return _PROFILES[name]

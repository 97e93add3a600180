"""Ground-robot controllers: flat-output PD tracking and Lyapunov pose stabilization (seed 002).

Trajectory tracking (:class:`FlatPDTracker`)
    The unicycle's flat outputs ``(x, y)`` have relative degree two once its speed becomes a
    state (dynamic extension, :class:`flatpilot.vehicles.ground.ExtendedUnicycle`):
    ``[x'', y''] = M(theta, v) [a, w]`` with ``M = [[cos theta, -v sin theta], [sin theta, v cos theta]]``.
    The PD law ``w1 = x_d'' + k_px (x_d - x) + k_dx (x_d' - x')`` (likewise ``w2`` for ``y``) and
    ``[a, w] = M^-1 [w1, w2]`` give the error dynamics ``e'' + k_d e' + k_p e = 0``, which converge
    for positive gains. ``M`` is singular at ``v = 0``.

Pose stabilization, Aicardi et al. 1995 (:class:`AicardiPoseController`)
    In polar coordinates about the goal (goal frame: goal at the origin, heading 0), with
    ``rho`` the distance, ``alpha`` the angle from the heading to the direction of the goal and
    ``delta = alpha + theta`` that direction itself:
    ``rho' = -v cos alpha``, ``alpha' = v sin alpha / rho - w``, ``delta' = v sin alpha / rho``.
    The law ``v = k1 rho cos alpha``, ``w = k2 alpha + k1 (sin alpha cos alpha / alpha)(alpha + k3 delta)``
    makes ``V = 1/2 rho^2 + 1/2 (alpha^2 + k3 delta^2)`` decrease,
    ``V' = -k1 cos^2(alpha) rho^2 - k2 alpha^2 <= 0``, for ``k1, k2, k3 > 0``. With the goal behind
    (``cos alpha < 0``) it first backs up while it turns to face the goal; ``reverse=True`` runs
    the same law on the robot turned by pi, so it backs into the goal instead.

Pose stabilization, Siegwart & Nourbakhsh sec. 3.6.2 (:class:`SiegwartPoseController`)
    ``v = k_rho rho``, ``w = k_alpha alpha + k_beta beta`` with ``beta = -theta - alpha``; locally
    exponentially stable for ``k_rho > 0``, ``k_beta < 0``, ``k_alpha - k_rho > 0``; the robot keeps
    its direction of travel when also ``k_alpha + 5/3 k_beta - 2/pi k_rho > 0``. When the goal is
    behind (``alpha`` outside ``(-pi/2, pi/2]``) the robot's back becomes its front: the law runs on
    the heading ``theta + pi`` and goal heading ``theta_g + pi`` with ``v = -k_rho rho``.

Angles are wrapped to ``[-pi, pi)``; states ``(N, 3)`` ``[x, y, theta]`` (m, m, rad), goals
``(3,)`` poses, commands ``(N, 2)`` ``[v (m/s), w (rad/s)]``.

Examples
--------
>>> import numpy as np
>>> from flatpilot.control.ground import AicardiPoseController
>>> law = AicardiPoseController(k1=1.0, k2=3.0, k3=2.0)
>>> law.command([[-1.0, 0.0, 0.0]], goal=[0.0, 0.0, 0.0])      # goal straight ahead: drive at k1 rho
array([[1., 0.]])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array

__all__ = ["FlatPDTracker", "AicardiPoseController", "SiegwartPoseController", "wrap_angle"]


def wrap_angle(angle):
    """Angles wrapped to ``[-pi, pi)`` (rad), any shape.

    Examples
    --------
    >>> float(wrap_angle(3 * np.pi / 2))
    -1.5707963267948966
    """
    return np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class FlatPDTracker:
    """PD tracking of the flat outputs ``(x, y)`` of the unicycle with dynamic extension.

    Parameters
    ----------
    kp : float or (float, float)
        Proportional gains ``(k_px, k_py)`` (1/s^2), positive.
    kd : float or (float, float)
        Derivative gains ``(k_dx, k_dy)`` (1/s), positive.
    min_speed : float, optional
        ``M(theta, v)`` is singular at ``v = 0``: the yaw rate divides by
        ``sign(v) max(|v|, min_speed)`` (m/s, ``sign(0) = +1``). Only matters while the robot
        (re)starts from rest.

    Examples
    --------
    >>> pd = FlatPDTracker(kp=4.0, kd=4.0)
    >>> state = [[0.0, 0.0, 0.0, 1.0]]                   # at the reference, moving east at 1 m/s
    >>> pd.command(state, [[0.0, 0.0]], [[1.0, 0.0]], [[0.0, 0.0]])
    array([[0., 0.]])
    """

    kp: float | tuple[float, float] = 1.0
    kd: float | tuple[float, float] = 2.0
    min_speed: float = 0.05

    def __post_init__(self):
        object.__setattr__(self, "kp", _gain_pair("kp", self.kp))
        object.__setattr__(self, "kd", _gain_pair("kd", self.kd))
        _require_positive("min_speed", self.min_speed, "the yaw rate divides by the speed")

    def command(self, state, position, velocity, acceleration) -> np.ndarray:
        """Inputs ``[a, w]`` of the extended unicycle.

        Parameters
        ----------
        state : array_like, shape (N, 4)
            ``[x, y, theta, v]`` (m, m, rad, m/s).
        position, velocity, acceleration : array_like, shape (N, 2)
            Reference ``(x_d, y_d)`` and its first two time derivatives.

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            ``[a (m/s^2), w (rad/s)]``.
        """
        x = check_array("state", state, shape=(None, 4))
        pos = check_array("position", position, shape=(x.shape[0], 2))
        vel = check_array("velocity", velocity, shape=(x.shape[0], 2))
        acc = check_array("acceleration", acceleration, shape=(x.shape[0], 2))
        c, s, v = np.cos(x[:, 2]), np.sin(x[:, 2]), x[:, 3]
        robot_velocity = np.column_stack([v * c, v * s])
        w = acc + np.asarray(self.kp) * (pos - x[:, :2]) + np.asarray(self.kd) * (vel - robot_velocity)
        safe_v = np.where(v < 0.0, -1.0, 1.0) * np.maximum(np.abs(v), self.min_speed)
        return np.column_stack([c * w[:, 0] + s * w[:, 1], (c * w[:, 1] - s * w[:, 0]) / safe_v])


@dataclass(frozen=True)
class AicardiPoseController:
    """Aicardi et al. (1995) Lyapunov pose law for the unicycle.

    Parameters
    ----------
    k1 : float
        Speed gain (1/s), ``v = k1 rho cos alpha``; positive.
    k2 : float
        Heading gain (1/s); positive.
    k3 : float
        Weight of ``delta`` in ``V`` (dimensionless); positive.

    Examples
    --------
    >>> law = AicardiPoseController(1.0, 3.0, 2.0)
    >>> rho, alpha, delta = law.polar([[1.0, 0.0, np.pi]], goal=[0.0, 0.0, 0.0])
    >>> float(rho[0]), float(alpha[0]), float(delta[0])                 # facing the goal
    (1.0, 0.0, -3.141592653589793)
    """

    k1: float = 1.0
    k2: float = 3.0
    k3: float = 2.0

    def __post_init__(self):
        _require_positive("k1", self.k1, "V' = -k1 cos^2(alpha) rho^2 - k2 alpha^2 <= 0 needs k1 > 0")
        _require_positive("k2", self.k2, "V' = -k1 cos^2(alpha) rho^2 - k2 alpha^2 <= 0 needs k2 > 0")
        _require_positive("k3", self.k3, "V = rho^2/2 + (alpha^2 + k3 delta^2)/2 is positive definite only for k3 > 0")

    def polar(self, state, goal=(0.0, 0.0, 0.0), *, reverse: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rho, alpha, delta)`` of ``state`` (N, 3) about ``goal`` (3,); each shape (N,) (m, rad, rad).

        With ``reverse`` the robot's back counts as its front: headings of robot and goal turned by pi.
        """
        return _polar(*_flipped(state, goal, reverse))

    def lyapunov(self, state, goal=(0.0, 0.0, 0.0), *, reverse: bool = False) -> np.ndarray:
        """``V = 1/2 rho^2 + 1/2 (alpha^2 + k3 delta^2)`` for ``state`` (N, 3); shape (N,)."""
        rho, alpha, delta = self.polar(state, goal, reverse=reverse)
        return 0.5 * rho**2 + 0.5 * (alpha**2 + self.k3 * delta**2)

    def command(self, state, goal=(0.0, 0.0, 0.0), *, reverse: bool = False) -> np.ndarray:
        """``[v, w]`` (N, 2) for ``state`` (N, 3) and ``goal`` (3,).

        ``sin(alpha) / alpha`` is evaluated as ``numpy.sinc(alpha / pi)``, exact at 0. With
        ``reverse`` the law runs on the robot turned by pi (heading ``theta + pi``, goal heading
        ``theta_g + pi``) and ``v`` changes sign: the robot backs into the goal instead of turning
        around, with the same Lyapunov function in the turned coordinates. Choose the direction
        once per manoeuvre (e.g. ``reverse = |alpha| > pi/2`` at the start) and keep it.

        Raises
        ------
        InvalidInput
            When a robot sits exactly on the goal position with a different heading: ``alpha`` and
            ``delta`` are undefined at ``rho = 0`` and this law cannot turn in place.
        """
        rho, alpha, delta = _polar(*_flipped(state, goal, reverse), at_goal_error=True)
        v = self.k1 * rho * np.cos(alpha)
        w = self.k2 * alpha + self.k1 * np.sinc(alpha / np.pi) * np.cos(alpha) * (alpha + self.k3 * delta)
        return np.column_stack([-v if reverse else v, w])


@dataclass(frozen=True)
class SiegwartPoseController:
    """Siegwart & Nourbakhsh's pose law ``v = k_rho rho``, ``w = k_alpha alpha + k_beta beta``.

    Parameters
    ----------
    k_rho : float
        Positive (1/s).
    k_alpha : float
        Above ``k_rho`` (1/s).
    k_beta : float
        Negative (1/s).
    keep_direction : bool, optional
        Also require ``k_alpha + 5/3 k_beta - 2/pi k_rho > 0`` (default True), under which the robot
        never reverses its direction of travel on the way.

    Raises
    ------
    InvalidInput
        When a stability condition fails; the message names the gain and the condition.

    Examples
    --------
    >>> law = SiegwartPoseController(3.0, 8.0, -1.5)           # the book's example gains
    >>> law.command([[-1.0, 0.0, 0.0]], goal=[0.0, 0.0, 0.0])  # goal ahead: forward at k_rho rho
    array([[3., 0.]])
    >>> law.command([[1.0, 0.0, 0.0]], goal=[0.0, 0.0, 0.0])   # goal behind: backward
    array([[-3.,  0.]])
    """

    k_rho: float = 3.0
    k_alpha: float = 8.0
    k_beta: float = -1.5
    keep_direction: bool = True

    def __post_init__(self):
        for name in ("k_rho", "k_alpha", "k_beta"):
            value = getattr(self, name)
            if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
                raise InvalidInput(f"{name}: expected a finite number, got {value!r}")
        if self.k_rho <= 0:
            raise InvalidInput(f"k_rho: must be positive for stability (k_rho > 0), got {self.k_rho!r}")
        if self.k_beta >= 0:
            raise InvalidInput(f"k_beta: must be negative for stability (k_beta < 0), got {self.k_beta!r}")
        if self.k_alpha - self.k_rho <= 0:
            raise InvalidInput(f"k_alpha: must exceed k_rho for stability (k_alpha - k_rho > 0), "
                               f"got k_alpha={self.k_alpha!r}, k_rho={self.k_rho!r}")
        if self.keep_direction and self.direction_margin() <= 0:
            raise InvalidInput(
                f"k_alpha: k_alpha + 5/3 k_beta - 2/pi k_rho = {self.direction_margin():.4g} must be positive "
                "for the robot to keep its direction of travel (pass keep_direction=False to allow reversals)")

    def direction_margin(self) -> float:
        """``k_alpha + 5/3 k_beta - 2/pi k_rho`` (positive: no reversal of direction on the way)."""
        return self.k_alpha + 5.0 / 3.0 * self.k_beta - 2.0 / math.pi * self.k_rho

    def linearization(self) -> np.ndarray:
        """Jacobian of the closed loop in ``(rho, alpha, beta)`` at the goal, shape (3, 3).

        ``rho' = -k_rho rho cos alpha``, ``alpha' = k_rho sin alpha - k_alpha alpha - k_beta beta``,
        ``beta' = -k_rho sin alpha``. Its eigenvalues have negative real parts exactly when
        ``k_rho > 0``, ``k_beta < 0`` and ``k_alpha - k_rho > 0``.
        """
        return np.array([[-self.k_rho, 0.0, 0.0],
                         [0.0, self.k_rho - self.k_alpha, -self.k_beta],
                         [0.0, -self.k_rho, 0.0]])

    def polar(self, state, goal=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rho, alpha, beta)`` of ``state`` (N, 3) about ``goal`` (3,); each shape (N,)."""
        rho, alpha, delta = _polar(state, goal)
        return rho, alpha, wrap_angle(-delta)

    def command(self, state, goal=(0.0, 0.0, 0.0)) -> np.ndarray:
        """``[v, w]`` (N, 2) for ``state`` (N, 3) and ``goal`` (3,); backward when the goal is behind.

        Raises
        ------
        InvalidInput
            When a robot sits exactly on the goal position with a different heading.
        """
        rho, alpha, delta = _polar(state, goal, at_goal_error=True)
        beta = wrap_angle(-delta)
        behind = (alpha <= -np.pi / 2) | (alpha > np.pi / 2)
        alpha = np.where(behind, wrap_angle(alpha + np.pi), alpha)
        beta = np.where(behind, wrap_angle(beta + np.pi), beta)
        v = np.where(behind, -1.0, 1.0) * self.k_rho * rho
        return np.column_stack([v, self.k_alpha * alpha + self.k_beta * beta])


def _flipped(state, goal, reverse: bool):
    """Robot and goal headings turned by pi when ``reverse`` (the back becomes the front)."""
    x = check_array("state", state, shape=(None, 3))
    g = check_array("goal", goal, shape=(3,))
    if reverse:
        x, g = x + [0.0, 0.0, np.pi], g + [0.0, 0.0, np.pi]
    return x, g


def _polar(state, goal, at_goal_error: bool = False):
    """``(rho, alpha, delta)`` in the goal frame: goal at the origin with heading 0."""
    x = check_array("state", state, shape=(None, 3))
    g = check_array("goal", goal, shape=(3,))
    c, s = math.cos(g[2]), math.sin(g[2])
    dx, dy = x[:, 0] - g[0], x[:, 1] - g[1]
    ex, ey = c * dx + s * dy, -s * dx + c * dy
    heading = wrap_angle(x[:, 2] - g[2])
    rho = np.hypot(ex, ey)
    if at_goal_error:
        bad = np.flatnonzero((rho == 0.0) & (heading != 0.0))
        if bad.size:
            i = int(bad[0])
            raise InvalidInput(
                f"state[{i}]: on the goal position with heading off by {heading[i]:.4g} rad; alpha and delta are "
                "undefined at rho = 0 and the pose law cannot turn in place (start elsewhere or turn first)")
    direction = np.where(rho == 0.0, heading, np.arctan2(-ey, -ex))
    return rho, wrap_angle(direction - heading), wrap_angle(direction)


def _require_positive(name, value, why):
    if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value) or value <= 0:
        raise InvalidInput(f"{name}: must be positive ({why}), got {value!r}")


def _gain_pair(name, value):
    try:
        gains = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        gains = None
    if gains is None or gains.ndim > 1 or gains.size not in (1, 2):
        raise InvalidInput(f"{name}: expected a number or a pair (x, y), got {value!r}")
    pair = np.broadcast_to(gains, (2,))
    for axis, gain in zip("xy", pair):
        _require_positive(f"{name} ({axis})", float(gain),
                          "the error dynamics e'' + kd e' + kp e = 0 converge only for positive gains")
    return (float(pair[0]), float(pair[1]))

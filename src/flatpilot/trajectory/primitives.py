"""Closed-form references with analytic derivatives through snap: hover, line, circle, helix, lemniscate.

Each implements the reference protocol (``duration``, ``flat_outputs(t) -> (K, 18)``) and
RotorPy's ``update(t)``. Before ``t = 0`` the start state is held; after a finite ``duration`` the
end state (position and yaw, derivatives zero).

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.primitives import Helix
>>> ref = Helix()                                  # Lee et al. 2010: [0.4 t, 0.4 sin(pi t), 0.6 cos(pi t)]
>>> ref.flat_outputs(np.array([0.5]))[0, :3].round(12).tolist()
[0.2, 0.4, 0.0]
>>> round(ref.update(0.0)["yaw_dot"], 12)          # heading b1 = [cos(pi t), sin(pi t), 0]
3.14159265359
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.vehicles.layout import FLAT_DIM, FLAT_FIELDS

__all__ = ["Hover", "Line", "Circle", "Helix", "Lemniscate"]

_SEPTIC = np.array([0, 0, 0, 0, 35, -84, 70, -20], dtype=float)    # rest-to-rest min-snap shape


class _Analytic:
    """Shared protocol: subclasses define ``_derivatives(t) -> (5, K, 3)`` and ``_yaw(t) -> (3, K)``."""

    duration = np.inf
    #: Highest position derivative provided (reference protocol): analytic through snap.
    derivatives = 4

    def flat_outputs(self, t) -> np.ndarray:
        """Flat outputs at times ``t`` ``(K,)`` (s); shape (K, 18)."""
        t = np.atleast_1d(check_array("t", t))
        if t.ndim != 1:
            raise InvalidInput(f"t: expected shape (K,), got {t.shape}")
        tc = np.clip(t, 0.0, self.duration)
        out = np.empty((t.size, FLAT_DIM))
        out[:, :15] = np.concatenate(list(self._derivatives(tc)), axis=1)
        out[:, 15:] = self._yaw(tc).T
        held = (t < 0.0) | (t > self.duration)
        out[np.ix_(held, list(range(3, 15)) + [16, 17])] = 0.0
        return out

    def update(self, t: float) -> dict:
        """RotorPy-style flat output dictionary at one time ``t`` (s)."""
        row = self.flat_outputs(np.array([float(t)]))[0]
        return {k: (row[s].copy() if isinstance(s, slice) else float(row[s])) for k, s in FLAT_FIELDS.items()}

    def _constant_yaw(self, t):
        out = np.zeros((3, t.size))
        out[0] = self.yaw
        return out


def _vector3(name, v):
    return check_array(name, v, shape=(3,))


def _duration(value):
    return np.inf if value is None or value == np.inf else check_positive("duration", value)


class Hover(_Analytic):
    """Stay at a point.

    Parameters
    ----------
    position : array_like, shape (3,)
        Where (m).
    yaw : float, optional
        Heading (rad).
    duration : float, optional
        How long (s), default forever.
    """

    def __init__(self, position, yaw: float = 0.0, duration=None):
        self.position = _vector3("position", position)
        self.yaw = float(check_array("yaw", yaw, shape=()))
        self.duration = _duration(duration)

    def _derivatives(self, t):
        out = np.zeros((5, t.size, 3))
        out[0] = self.position
        return out

    def _yaw(self, t):
        return self._constant_yaw(t)


class Line(_Analytic):
    """Rest-to-rest straight flight from ``start`` to ``end`` (m) in ``duration`` (s).

    The progress ``sigma(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7`` (``s = t / duration``) is the
    minimum-snap rest-to-rest profile: velocity through jerk vanish at both ends.

    Parameters
    ----------
    start, end : array_like, shape (3,)
        End points (m).
    duration : float
        Flight time (s).
    yaw : float, optional
        Constant heading (rad).
    """

    def __init__(self, start, end, duration: float, yaw: float = 0.0):
        self.start, self.end = _vector3("start", start), _vector3("end", end)
        self.duration = check_positive("duration", duration)
        self.yaw = float(check_array("yaw", yaw, shape=()))

    def _derivatives(self, t):
        T = self.duration
        s = t / T
        poly = np.polynomial.Polynomial(_SEPTIC)
        out = np.empty((5, t.size, 3))
        for j in range(5):
            sig = poly.deriv(j)(s) / T**j if j else poly(s)
            out[j] = np.outer(sig, self.end - self.start)
        out[0] += self.start
        return out

    def _yaw(self, t):
        return self._constant_yaw(t)


def _harmonic(amplitude, rate, phase, t, j, kind):
    """``d^j/dt^j`` of ``amplitude * cos|sin(rate t + phase)``."""
    shift = rate * t + phase + j * np.pi / 2
    return amplitude * rate**j * (np.cos(shift) if kind == "cos" else np.sin(shift))


class Circle(_Analytic):
    """Constant-speed circle in a horizontal plane.

    ``p = center + radius [cos(theta), sin(theta), 0]``, ``theta = 2 pi t / period + phase``.

    Parameters
    ----------
    center : array_like, shape (3,)
        Centre (m).
    radius : float
        Radius (m).
    period : float
        Time of one revolution (s); negative flies clockwise.
    phase : float, optional
        Angle at ``t = 0`` (rad).
    yaw : float or "facing", optional
        Constant heading (rad) or facing the direction of travel (``theta +- pi/2``).
    duration : float, optional
        Duration (s), default forever.
    """

    def __init__(self, center, radius: float, period: float, *, phase: float = 0.0, yaw=0.0, duration=None):
        self.center = _vector3("center", center)
        self.radius = check_positive("radius", radius)
        if not np.isfinite(period) or period == 0:
            raise InvalidInput(f"period: must be finite and non-zero, got {period}")
        self.rate = 2 * np.pi / float(period)
        self.phase = float(phase)
        self.facing = isinstance(yaw, str)
        if self.facing and yaw != "facing":
            raise InvalidInput(f"yaw: expected a number or 'facing', got {yaw!r}")
        self.yaw = 0.0 if self.facing else float(check_array("yaw", yaw, shape=()))
        self.duration = _duration(duration)

    def _derivatives(self, t):
        out = np.zeros((5, t.size, 3))
        for j in range(5):
            out[j, :, 0] = _harmonic(self.radius, self.rate, self.phase, t, j, "cos")
            out[j, :, 1] = _harmonic(self.radius, self.rate, self.phase, t, j, "sin")
        out[0] += self.center
        return out

    def _yaw(self, t):
        if not self.facing:
            return self._constant_yaw(t)
        return np.vstack([self.rate * t + self.phase + np.sign(self.rate) * np.pi / 2,
                          np.full(t.size, self.rate), np.zeros(t.size)])


class Helix(_Analytic):
    """Lee, Leok & McClamroch (2010)'s helix: ``center + [v t, a_y sin(w t), a_z cos(w t)]``.

    Defaults reproduce the paper: ``v = 0.4`` m/s, ``a_y = 0.4`` m, ``a_z = 0.6`` m, ``w = pi``
    rad/s, heading ``b1 = [cos(w t), sin(w t), 0]`` (``yaw = w t``).

    Parameters
    ----------
    center : array_like, shape (3,), optional
        Offset (m).
    advance : float, optional
        Speed along x (m/s).
    amplitude : (float, float), optional
        ``a_y``, ``a_z`` (m).
    rate : float, optional
        ``w`` (rad/s).
    yaw : float or "lee", optional
        Constant heading (rad) or the paper's rotating heading (default).
    duration : float, optional
        Duration (s), default forever.
    """

    def __init__(self, center=(0.0, 0.0, 0.0), advance: float = 0.4, amplitude=(0.4, 0.6), rate: float = np.pi,
                 yaw="lee", duration=None):
        self.center = _vector3("center", center)
        self.advance = float(check_array("advance", advance, shape=()))
        self.amplitude = check_array("amplitude", amplitude, shape=(2,))
        self.rate = float(check_array("rate", rate, shape=()))
        self.lee = isinstance(yaw, str)
        if self.lee and yaw != "lee":
            raise InvalidInput(f"yaw: expected a number or 'lee', got {yaw!r}")
        self.yaw = 0.0 if self.lee else float(check_array("yaw", yaw, shape=()))
        self.duration = _duration(duration)

    def _derivatives(self, t):
        out = np.zeros((5, t.size, 3))
        out[0, :, 0] = self.advance * t
        out[1, :, 0] = self.advance
        for j in range(5):
            out[j, :, 1] = _harmonic(self.amplitude[0], self.rate, 0.0, t, j, "sin")
            out[j, :, 2] = _harmonic(self.amplitude[1], self.rate, 0.0, t, j, "cos")
        out[0] += self.center
        return out

    def _yaw(self, t):
        if not self.lee:
            return self._constant_yaw(t)
        return np.vstack([self.rate * t, np.full(t.size, self.rate), np.zeros(t.size)])


class Lemniscate(_Analytic):
    """Figure-eight (lemniscate of Gerono) in a horizontal plane, constant heading.

    ``p = center + [a sin(w t), (a / 2) sin(2 w t), 0]``, ``w = 2 pi / period``.

    Parameters
    ----------
    center : array_like, shape (3,)
        Crossing point (m).
    size : float
        Half-width ``a`` along x (m).
    period : float
        Time of one figure eight (s).
    yaw : float, optional
        Constant heading (rad).
    duration : float, optional
        Duration (s), default forever.
    """

    def __init__(self, center, size: float, period: float, yaw: float = 0.0, duration=None):
        self.center = _vector3("center", center)
        self.size = check_positive("size", size)
        self.rate = 2 * np.pi / check_positive("period", period)
        self.yaw = float(check_array("yaw", yaw, shape=()))
        self.duration = _duration(duration)

    def _derivatives(self, t):
        out = np.zeros((5, t.size, 3))
        for j in range(5):
            out[j, :, 0] = _harmonic(self.size, self.rate, 0.0, t, j, "sin")
            out[j, :, 1] = _harmonic(self.size / 2, 2 * self.rate, 0.0, t, j, "sin")
        out[0] += self.center
        return out

    def _yaw(self, t):
        return self._constant_yaw(t)

"""Yaw profiles: through given headings, or facing the direction of travel; smooth and unwrapped.

Headings are unwrapped (consecutive differences kept within pi) before fitting, so a yaw
trajectory never spins the long way round at the +-pi seam. The fit is a minimum-derivative
spline (default order 3, minimum jerk, so yaw acceleration is continuous) with rest ends.
A constant yaw needs no profile: pass a number to :class:`~flatpilot.trajectory.reference.Trajectory`.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.yaw import yaw_through
>>> yaw = yaw_through([3.0, -3.0], [1.0])                 # across the seam: +0.28 rad, not -6
>>> round(float(yaw.evaluate([1.0])[0, 0]), 6)
3.283185
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.spline import min_derivative

__all__ = ["yaw_through", "facing_yaw", "unwrap"]


def unwrap(yaw) -> np.ndarray:
    """Angles ``(M,)`` (rad) with jumps greater than pi removed by adding multiples of 2 pi.

    Parameters
    ----------
    yaw : array_like, shape (M,)
        Angles (rad).
    """
    return np.unwrap(check_array("yaw", yaw, ndim=1))


def yaw_through(yaw, durations=None, *, times=None, order: int = 3) -> PiecewisePolynomial:
    """A smooth yaw profile through headings at the knots.

    Parameters
    ----------
    yaw : array_like, shape (M,)
        Headings (rad) at the knots, unwrapped before fitting.
    durations : array_like, shape (M - 1,), optional
        Segment durations (s), or give ``times`` (M,).
    times : array_like, shape (M,), optional
        Knot times (s), instead of ``durations``.
    order : int, optional
        Minimum-derivative order of the fit (default 3).

    Returns
    -------
    PiecewisePolynomial
        One output (rad).
    """
    return min_derivative(unwrap(yaw), durations, times=times, order=order)


def facing_yaw(position: PiecewisePolynomial, order: int = 3, *, offset: float = 0.0) -> PiecewisePolynomial:
    """Yaw facing the horizontal direction of travel at every knot of ``position``.

    The heading at a knot is the direction of the horizontal velocity there; where the vehicle is
    (horizontally) at rest, the direction of the adjacent segment's chord is used instead. The
    headings are unwrapped and fitted at the same knot times, so the vehicle faces forward at every
    waypoint and turns smoothly in between.

    Parameters
    ----------
    position : PiecewisePolynomial
        A position trajectory with at least two outputs (x, y, ...), m.
    order : int, optional
        Minimum-derivative order of the yaw fit (default 3).
    offset : float, optional
        Added to every heading (rad), e.g. pi to fly backwards.

    Returns
    -------
    PiecewisePolynomial
        One output (rad), same knots as ``position``.

    Raises
    ------
    InvalidInput
        When ``position`` has fewer than two outputs or never moves horizontally.
    """
    if not isinstance(position, PiecewisePolynomial) or position.dim < 2:
        raise InvalidInput("position: expected a PiecewisePolynomial with at least x and y outputs")
    knots = position.breakpoints
    p = position.evaluate(knots)[:, :2]
    v = position.evaluate(knots, derivative=1)[:, :2]
    chord = np.diff(p, axis=0)
    scale = max(float(np.abs(chord).max()), 1e-300)
    forward = np.vstack([chord, chord[-1:]])
    backward = np.vstack([chord[:1], chord])
    heading = np.full(knots.size, np.nan)
    for cand in (v * position.duration, forward, backward):
        ok = np.isnan(heading) & (np.hypot(cand[:, 0], cand[:, 1]) > 1e-9 * scale)
        heading[ok] = np.arctan2(cand[ok, 1], cand[ok, 0])
    if np.all(np.isnan(heading)):
        raise InvalidInput("position: never moves horizontally, no direction of travel to face")
    idx = np.flatnonzero(~np.isnan(heading))
    heading = np.interp(np.arange(knots.size), idx, np.unwrap(heading[idx]))
    return min_derivative(np.unwrap(heading) + offset, times=knots, order=order)

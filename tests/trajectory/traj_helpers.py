"""Shared helpers for the trajectory tests: random problems and scaled error measures.

Errors are scaled by the size of what they measure: a position error by the largest position
the trajectory reaches, a jump of derivative ``j`` at a knot by the larger of the one-sided
values and ``P / T_local^j`` (``P`` that position scale, ``T_local`` the shorter adjacent
segment).
"""

import numpy as np


def random_problem(rng, n_segments, dim=3, t_range=(0.5, 2.0)):
    """Waypoints (N + 1, dim) in a 10 m box and durations (N,) in ``t_range``."""
    W = rng.uniform(-5.0, 5.0, (n_segments + 1, dim))
    T = rng.uniform(*t_range, n_segments)
    return W, T


def position_scale(pp):
    """Largest |p| over 20 samples per segment (at least 1e-300)."""
    i = np.repeat(np.arange(pp.n_segments), 20)
    s = np.tile(np.linspace(0, 1, 20), pp.n_segments)
    return max(float(np.abs(pp.evaluate_segments(i, s)).max()), 1e-300)


def continuity_error(pp, derivative):
    """Largest scaled jump of a derivative at the interior knots (see the module docstring)."""
    if pp.n_segments < 2:
        return 0.0
    left, right = pp.knot_derivatives(derivative)
    T_local = np.minimum(pp.durations[:-1], pp.durations[1:])[:, None]
    scale = np.maximum(np.maximum(np.abs(left), np.abs(right)), position_scale(pp) / T_local**derivative)
    return float(np.max(np.abs(left - right) / scale))


def waypoint_error(pp, W):
    """Largest waypoint miss relative to the trajectory's position scale."""
    got = pp.evaluate(pp.breakpoints)
    return float(np.abs(got - np.reshape(W, got.shape)).max() / max(position_scale(pp), np.ptp(W)))

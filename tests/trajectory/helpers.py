"""Shared helpers for the trajectory tests: random problems and scaled error measures."""

import numpy as np


def random_problem(rng, n_segments, dim=3, t_range=(0.5, 2.0)):
    """Waypoints (N + 1, dim) in a 10 m box and durations (N,) in ``t_range``."""
    W = rng.uniform(-5.0, 5.0, (n_segments + 1, dim))
    T = rng.uniform(*t_range, n_segments)
    return W, T


def continuity_error(pp, derivative):
    """Largest jump of a derivative at the interior knots, relative to that derivative's size there."""
    if pp.n_segments < 2:
        return 0.0
    left, right = pp.knot_derivatives(derivative)
    scale = max(np.abs(left).max(), np.abs(right).max(), 1e-300)
    return float(np.abs(left - right).max() / scale)


def waypoint_error(pp, W):
    """Largest waypoint miss relative to the waypoint spread."""
    got = pp.evaluate(pp.breakpoints)
    return float(np.abs(got - W).max() / max(np.ptp(W), 1e-300))

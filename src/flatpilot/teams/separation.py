"""Exact distances between robots as ellipsoids: segment pairs, and polynomial trajectories in continuous time.

A robot is the axis-aligned ellipsoid ``{p + E u : |u| <= 1}`` with semi-axes ``E = diag(e)``
(m), taller than wide so that a robot keeps out of its neighbour's downwash. Two robots of the
same ellipsoid overlap exactly when ``|E^-1 (p_i - p_j)| < 2``; in the *scaled* coordinates
``q = E^-1 p`` they are balls of radius 1. :func:`scaled_distance` is that distance
``|E^-1 (p_i - p_j)|`` (dimensionless; 2 is touching).

- :func:`segment_closest_points`: the closest points of two segments (vectorized over pairs);
- :func:`min_pair_distance`: the smallest ``|E^-1 (p_i(t) - p_j(t))|`` over every pair and every
  time of piecewise polynomial trajectories on common breakpoints, exact up to root finding: on
  each piece the squared distance is a polynomial in time, minimized at an end or at a real root
  of its derivative (``numpy.polynomial``). Pieces whose control-point boxes are already farther
  apart than the threshold are skipped (the Bernstein control points bound each piece).

Examples
--------
>>> import numpy as np
>>> p, q = segment_closest_points(np.array([[0.0, 0, 0]]), np.array([[2.0, 0, 0]]),
...                               np.array([[1.0, 1, -1]]), np.array([[1.0, 1, 1]]))
>>> p.tolist(), q.tolist()
([[1.0, 0.0, 0.0]], [[1.0, 1.0, 0.0]])
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from flatpilot.errors import InvalidInput, check_array

__all__ = ["PairDistance", "segment_closest_points", "segment_distances", "min_pair_distance", "bernstein_points"]

#: Squared lengths (in the units of the points) below which a segment counts as a point.
_DEGENERATE = 1e-18


@dataclass(frozen=True)
class PairDistance:
    """The closest approach of a team, over every pair of robots and every time.

    Attributes
    ----------
    distance : float
        Smallest ``|E^-1 (p_i(t) - p_j(t))|`` (dimensionless; below 2 the ellipsoids overlap),
        ``inf`` for fewer than two robots.
    pair : tuple of int
        The two robots ``(i, j)``, ``i < j`` (``(-1, -1)`` without a pair).
    time : float
        When (s).
    pieces_checked : int
        Piece pairs whose distance polynomial was minimized (the others were apart by their
        control-point boxes).
    """

    distance: float
    pair: tuple
    time: float
    pieces_checked: int


def segment_closest_points(p0, p1, q0, q1) -> tuple[np.ndarray, np.ndarray]:
    """Closest points of segments ``[p0, p1]`` and ``[q0, q1]``, vectorized over rows.

    Parameters
    ----------
    p0, p1, q0, q1 : numpy.ndarray, shape (N, d)
        End points of the N segment pairs (any unit).

    Returns
    -------
    tuple of numpy.ndarray, shape (N, d) each
        The point of each first segment and of each second segment closest to each other
        (one such pair when they are parallel).
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e = np.einsum("ij,ij->i", d1, d1), np.einsum("ij,ij->i", d2, d2)
    b, c, f = np.einsum("ij,ij->i", d1, d2), np.einsum("ij,ij->i", d1, r), np.einsum("ij,ij->i", d2, r)
    point_a, point_e = a <= _DEGENERATE, e <= _DEGENERATE
    denom = a * e - b * b
    safe_a, safe_e = np.where(point_a, 1.0, a), np.where(point_e, 1.0, e)
    s = np.where(denom > _DEGENERATE * np.maximum(a * e, _DEGENERATE), (b * f - c * e) / np.where(denom > 0, denom, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    t = (b * s + f) / safe_e
    s = np.where(t < 0.0, np.clip(-c / safe_a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / safe_a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    s = np.where(point_a, 0.0, np.where(point_e, np.clip(-c / safe_a, 0.0, 1.0), s))
    t = np.where(point_e, 0.0, np.where(point_a, np.clip(f / safe_e, 0.0, 1.0), t))
    return p0 + s[:, None] * d1, q0 + t[:, None] * d2


def segment_distances(p0, p1, q0, q1) -> np.ndarray:
    """Distances between segments ``[p0, p1]`` and ``[q0, q1]`` (N, d) each -> (N,).

    Parameters
    ----------
    p0 : ndarray, shape (N, d)
        First segments' starts.
    p1 : ndarray, shape (N, d)
        First segments' ends.
    q0 : ndarray, shape (N, d)
        Second segments' starts.
    q1 : ndarray, shape (N, d)
        Second segments' ends.
    """
    p, q = segment_closest_points(p0, p1, q0, q1)
    return np.linalg.norm(p - q, axis=1)


def bernstein_points(coefficients) -> np.ndarray:
    """Bernstein control points of normalized-time polynomial pieces.

    Parameters
    ----------
    coefficients : numpy.ndarray, shape (N, D + 1, dim)
        Ascending monomial coefficients of ``s`` in ``[0, 1]`` (as ``PiecewisePolynomial``).

    Returns
    -------
    numpy.ndarray, shape (N, D + 1, dim)
        Control points ``b_j`` with ``p(s) = sum_j b_j C(D, j) s^j (1 - s)^(D - j)``; each piece
        lies in the convex hull of its own.
    """
    D = coefficients.shape[1] - 1
    to_bernstein = np.array([[comb(j, k) / comb(D, k) if k <= j else 0.0 for k in range(D + 1)] for j in range(D + 1)])
    return np.einsum("jk,nkd->njd", to_bernstein, coefficients)


def min_pair_distance(polynomials, semi_axes, threshold: float = np.inf) -> PairDistance:
    """Smallest scaled distance ``|E^-1 (p_i(t) - p_j(t))|`` over every pair and time.

    Parameters
    ----------
    polynomials : sequence of PiecewisePolynomial
        One position polynomial per robot (3 outputs, m), all on the same breakpoints.
    semi_axes : array_like, shape (3,)
        Ellipsoid semi-axes ``e`` (m); ``(1, 1, 1)`` gives the Euclidean distance (m).
    threshold : float, optional
        Piece pairs whose control-point boxes are at least this far apart (scaled) are not
        minimized; the result is exact whenever it is below ``threshold``. Default: check all.

    Returns
    -------
    PairDistance

    Raises
    ------
    InvalidInput
        When the polynomials do not share their breakpoints.
    """
    scale = 1.0 / check_array("semi_axes", semi_axes, shape=(3,))
    polys = list(polynomials)
    if len(polys) < 2:
        return PairDistance(np.inf, (-1, -1), 0.0, 0)
    breaks = polys[0].breakpoints
    for i, pp in enumerate(polys):
        if pp.breakpoints.shape != breaks.shape or not np.allclose(pp.breakpoints, breaks, rtol=0, atol=1e-9):
            raise InvalidInput(f"polynomials[{i}]: every trajectory must share the first one's breakpoints")
    degree = max(pp.degree for pp in polys)
    coeffs = np.stack([_padded(pp.coefficients, degree) for pp in polys]) * scale          # (R, N, D + 1, 3)
    points = np.stack([bernstein_points(c) for c in coeffs])
    low, high = points.min(axis=2), points.max(axis=2)                                      # (R, N, 3)
    best = PairDistance(np.inf, (-1, -1), 0.0, 0)
    checked = 0
    R = len(polys)
    for i in range(R - 1):
        gap = np.maximum(0.0, np.maximum(low[i + 1:] - high[i], low[i] - high[i + 1:]))    # (R - i - 1, N, 3)
        near = np.linalg.norm(gap, axis=2) < min(threshold, best.distance)
        for jj, k in zip(*np.nonzero(near)):
            j = i + 1 + int(jj)
            value, s = _piece_minimum(coeffs[i, k] - coeffs[j, k])
            checked += 1
            if value < best.distance:
                best = PairDistance(value, (i, j), float(breaks[k] + s * (breaks[k + 1] - breaks[k])), 0)
    return PairDistance(best.distance, best.pair, best.time, checked)


def _padded(c, degree):
    out = np.zeros((c.shape[0], degree + 1, c.shape[2]))
    out[:, :c.shape[1]] = c
    return out


def _piece_minimum(difference) -> tuple[float, float]:
    """Minimum of ``|sum_k c_k s^k|`` over ``s`` in ``[0, 1]`` and where: ``difference`` (D + 1, 3)."""
    from numpy.polynomial import polynomial as P

    squared = sum(np.convolve(difference[:, d], difference[:, d]) for d in range(3))     # full length, untrimmed
    critical = P.polyroots(P.polyder(squared)) if np.any(squared[1:]) else np.zeros(0)
    s = np.concatenate([[0.0, 1.0], np.clip(critical.real, 0.0, 1.0)])      # every root's real part: a
    # near-double real root may come out slightly complex, and extra candidates cannot raise the minimum
    values = P.polyval(s, squared)
    k = int(np.argmin(values))
    return float(np.sqrt(max(values[k], 0.0))), float(s[k])

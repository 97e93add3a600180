"""Exact extrema of polynomial quantities of a piecewise polynomial, per segment, in continuous time.

On a segment, a derivative ``p^(j)`` is a vector polynomial ``V(s)`` in normalized time
``s in [0, 1]``, and ``|V|^2`` is a polynomial. Its extrema over the segment lie at ``s = 0``,
``s = 1`` or a real root of ``d|V|^2/ds`` in between; the roots are the eigenvalues of the
companion matrices, computed for all segments at once. The norm is evaluated at every candidate
(from ``V`` itself, not from ``|V|^2``), so the extrema are exact up to the rounding of the root
(whose effect on the value is second order: the derivative vanishes there) and of the evaluation.

The same holds for the tilt ``arccos(t_z / |t|)`` of the thrust direction ``t = p'' + g e3``:
``d/ds (t_z / |t|) = (t_z' |t|^2 - t_z (t . t')) / |t|^3``, whose numerator is a polynomial.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_derivative
>>> from flatpilot.trajectory.extrema import norm_extrema
>>> pp = min_derivative([[0.0, 0.0], [2.0, 0.0]], [2.0])           # rest to rest, 2 m in 2 s
>>> lo, hi = norm_extrema(pp, 1)
>>> round(float(hi[0]), 12), round(float(lo[0]), 12)              # peak speed 35/16 m/s
(2.1875, 0.0)
"""

from __future__ import annotations

from math import factorial

import numpy as np

from flatpilot.trajectory.polynomial import PiecewisePolynomial

__all__ = ["derivative_coefficients", "norm_extrema", "tilt_extrema", "polynomial_roots", "product_coefficients",
           "excursions"]

#: Normalized times evaluated on every segment besides the critical points (a safety net for a
#: root the eigenvalue solver returns with a large imaginary part).
_GRID = np.linspace(0.0, 1.0, 9)

#: A root whose imaginary part is below this (relative to 1 + |real part|) counts as real.
_IMAG_TOL = 1e-6


def derivative_coefficients(pp: PiecewisePolynomial, derivative: int, factor: float = 1.0) -> np.ndarray:
    """Coefficients in ``s`` of the ``derivative``-th time derivative, ``(N, D - derivative + 1, dim)``.

    Parameters
    ----------
    pp : PiecewisePolynomial
        The polynomial (normalized-time coefficients).
    derivative : int
        Time-derivative order ``j >= 0``.
    factor : float, optional
        Time scaling: the derivative of ``pp.scaled(factor)`` (divided by ``factor^j``).

    Returns
    -------
    numpy.ndarray
        Ascending powers of ``s``; units of the output per s^j. One zero row when ``j > D``.
    """
    j = int(derivative)
    D = pp.degree
    if j > D:
        return np.zeros((pp.n_segments, 1, pp.dim))
    k = np.arange(j, D + 1)
    fall = np.array([factorial(int(n)) // factorial(int(n) - j) for n in k], dtype=float)
    scale = (pp.durations * factor) ** (-j)
    return pp.coefficients[:, j:, :] * fall[None, :, None] * scale[:, None, None]


def polynomial_roots(coefficients: np.ndarray) -> np.ndarray:
    """Real roots in ``[0, 1]`` of each row of ``coefficients`` ``(N, n)`` (ascending powers).

    Returns ``(N, n - 1)`` normalized times, NaN where a root is complex or outside [0, 1]. A
    negligible leading coefficient (below 1e-13 of the largest) is raised to that level, which
    only adds roots far outside [0, 1]; a zero row has no roots.

    Parameters
    ----------
    coefficients : ndarray, shape (N, n)
        Polynomials in normalized time, ascending powers.
    """
    c = np.array(coefficients, dtype=float)
    N, n = c.shape
    if n < 2:
        return np.zeros((N, 0))
    scale = np.abs(c).max(axis=1)
    lead = c[:, -1]
    floor = 1e-13 * scale
    small = np.abs(lead) < floor
    lead = np.where(small, np.where(lead < 0, -floor, floor), lead)
    lead = np.where(scale == 0.0, 1.0, lead)
    companion = np.zeros((N, n - 1, n - 1))
    companion[:, np.arange(1, n - 1), np.arange(n - 2)] = 1.0
    companion[:, :, -1] = -c[:, :-1] / lead[:, None]
    companion[scale == 0.0] = 0.0
    with np.errstate(all="ignore"):
        roots = np.linalg.eigvals(companion)
    real = roots.real
    ok = (np.abs(roots.imag) <= _IMAG_TOL * (1.0 + np.abs(real))) & (real >= -1e-12) & (real <= 1.0 + 1e-12)
    return np.where(ok, np.clip(real, 0.0, 1.0), np.nan)


def _polyval(c, s):
    """``c`` (N, n, ...) ascending in ``s``, ``s`` (N, K): values (N, K, ...)."""
    out = np.zeros(s.shape + c.shape[2:])
    extra = (None,) * (c.ndim - 2)
    for k in range(c.shape[1] - 1, -1, -1):
        out = out * s[(...,) + extra] + c[:, None, k]
    return out


def product_coefficients(a, b):
    """Coefficients of ``sum_d a_d(s) b_d(s)`` per segment.

    Parameters
    ----------
    a, b : numpy.ndarray, shapes (N, n, dim) and (N, m, dim)
        Vector polynomials in ``s``, ascending powers.

    Returns
    -------
    numpy.ndarray, shape (N, n + m - 1)
    """
    N, n, _ = a.shape
    m = b.shape[1]
    out = np.zeros((N, n + m - 1))
    outer = np.einsum("ikd,ild->ikl", a, b)
    for k in range(n):
        out[:, k:k + m] += outer[:, k, :]
    return out


def _derivative(c):
    """``d/ds`` of rows ``c`` (N, n) ascending: (N, max(n - 1, 1))."""
    if c.shape[1] < 2:
        return np.zeros((c.shape[0], 1))
    return c[:, 1:] * np.arange(1, c.shape[1])[None, :]


def _candidates(critical):
    """Critical normalized times (N, r) plus the fixed grid (with both ends): (N, r + 9), NaN to 0."""
    grid = np.broadcast_to(_GRID, (critical.shape[0], _GRID.size))
    return np.nan_to_num(np.concatenate([critical, grid], axis=1), nan=0.0)


def _vector_norm_extrema(V):
    """Min and max over ``s in [0, 1]`` of ``|V(s)|`` for coefficient rows ``V`` (N, n, dim)."""
    s = _candidates(polynomial_roots(_derivative(product_coefficients(V, V))))
    norm = np.linalg.norm(_polyval(V, s), axis=-1)
    return norm.min(axis=1), norm.max(axis=1)


def norm_extrema(pp: PiecewisePolynomial, derivative: int, *, factor: float = 1.0, offset=None):
    """Exact minimum and maximum over each segment of ``|p^(j)(t) + offset|``.

    Parameters
    ----------
    pp : PiecewisePolynomial
        The polynomial.
    derivative : int
        Time-derivative order ``j`` (1 = velocity, ...).
    factor : float, optional
        Time scaling, as :func:`derivative_coefficients`.
    offset : array_like, shape (dim,), optional
        Constant added before the norm (e.g. ``g e3`` to the acceleration for the thrust).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Per-segment minima and maxima ``(N,)``, units of ``p`` per s^j.
    """
    V = derivative_coefficients(pp, derivative, factor).copy()
    if offset is not None:
        V[:, 0, :] += np.asarray(offset, dtype=float)
    return _vector_norm_extrema(V)


def _thrust_direction(pp, gravity, factor):
    """Coefficients (N, n, 3) of ``t = p'' + g e3`` and of ``dt/ds``."""
    t = derivative_coefficients(pp, 2, factor).copy()
    t[:, 0, 2] += gravity
    dt = t[:, 1:, :] * np.arange(1, t.shape[1])[None, :, None] if t.shape[1] > 1 else np.zeros_like(t)
    return t, dt


def tilt_extrema(pp: PiecewisePolynomial, gravity: float, *, factor: float = 1.0):
    """Exact minimum and maximum over each segment of the tilt ``arccos(t_z / |t|)``, ``t = p'' + g e3``.

    Parameters
    ----------
    pp : PiecewisePolynomial
        Position (m), three outputs.
    gravity : float
        ``g`` (m/s^2).
    factor : float, optional
        Time scaling, as :func:`derivative_coefficients`.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Per-segment minima and maxima ``(N,)`` (rad); NaN where the thrust vanishes.
    """
    t, dt = _thrust_direction(pp, gravity, factor)
    numerator = (product_coefficients(dt[:, :, 2:3], _product3(t, t))
                 - product_coefficients(t[:, :, 2:3], _product3(t, dt)))
    s = _candidates(polynomial_roots(numerator))
    tilt = _tilt_at(t, s)
    return tilt.min(axis=1), tilt.max(axis=1)


def _product3(a, b):
    """:func:`product_coefficients` as a (N, n, 1) array, for products with a further polynomial."""
    return product_coefficients(a, b)[:, :, None]


def _tilt_at(t, s):
    value = _polyval(t, s)
    norm = np.linalg.norm(value, axis=-1)
    with np.errstate(all="ignore"):
        return np.arccos(np.clip(value[..., 2] / norm, -1.0, 1.0))


def excursions(pp: PiecewisePolynomial, cuts, above) -> list[tuple[float, float]]:
    """Time intervals where a quantity is beyond its limit, from the roots of cut polynomials.

    Parameters
    ----------
    pp : PiecewisePolynomial
        Gives the segment breakpoints.
    cuts : sequence of numpy.ndarray, each (N, n)
        Polynomials in ``s`` per segment whose real roots are the only places the verdict can
        change (e.g. ``|v|^2 - v_max^2``).
    above : callable
        ``above(seg (K,), s (K,)) -> bool (K,)``: whether the quantity violates its limit there.

    Returns
    -------
    list of (float, float)
        Maximal violation intervals (s), merged across knots.
    """
    roots = np.concatenate([polynomial_roots(c) for c in cuts], axis=1)
    N = pp.n_segments
    s = np.sort(np.nan_to_num(np.concatenate([roots, np.zeros((N, 1)), np.ones((N, 1))], axis=1), nan=1.0), axis=1)
    seg = np.repeat(np.arange(N), s.shape[1] - 1)
    a, b = s[:, :-1].ravel(), s[:, 1:].ravel()
    keep = b > a
    seg, a, b = seg[keep], a[keep], b[keep]
    bad = above(seg, 0.5 * (a + b))
    T, t0 = pp.durations[seg], pp.breakpoints[seg]
    intervals = []
    for lo, hi in zip(t0[bad] + a[bad] * T[bad], t0[bad] + b[bad] * T[bad]):
        if intervals and lo <= intervals[-1][1] * (1 + 1e-12) + 1e-12:
            intervals[-1] = (intervals[-1][0], float(hi))
        else:
            intervals.append((float(lo), float(hi)))
    return intervals

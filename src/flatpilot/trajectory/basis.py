"""Exact matrices of the normalized polynomial basis used by every trajectory solver.

A segment of duration ``T`` is a polynomial of degree ``D`` in the normalized time
``s = (t - t_start) / T`` in ``[0, 1]``: ``p(s) = sum_k c_k s^k``. Time derivatives follow from
``d^j p / dt^j = T^-j d^j p / ds^j``, so the coefficients stay well scaled for any duration: the
monomial basis is never taken over absolute time.

For minimum-derivative order ``n`` (degree ``2n - 1``) a segment is fixed by its derivatives
``0 .. n-1`` at both ends (Hermite data). With ``u = [T^j p^(j)(0) ; T^j p^(j)(T)]`` (``2n``):

- ``c = hermite_inverse(n) @ u``,
- ``integral_0^T (d^n p / dt^n)^2 dt = T^(1 - 2n) u' K0 u`` with ``K0 = hermite_cost(n)``,
  computed as ``T^(1 - 2n) |G u|^2`` with ``G = hermite_cost_factor(n)`` (``K0 = G' G``): the
  rows of ``G`` give the coefficients of ``d^n p / ds^n`` in orthonormal shifted Legendre
  polynomials, so the cost is a sum of squares, free of the cancellation of the quadratic form.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.basis import hermite_inverse, hermite_cost
>>> c = hermite_inverse(3) @ np.array([0, 0, 0, 1.0, 0, 0])   # rest-to-rest 0 -> 1, min jerk
>>> np.round(c, 12).tolist()
[0.0, 0.0, 0.0, 10.0, -15.0, 6.0]
>>> float(np.array([0, 0, 0, 1.0, 0, 0]) @ hermite_cost(3) @ np.array([0, 0, 0, 1.0, 0, 0]))
720.0
"""

from __future__ import annotations

from fractions import Fraction
from functools import lru_cache
from math import comb, factorial

import numpy as np

__all__ = ["falling", "cost_matrix", "cost_factor", "hermite_matrix", "hermite_inverse", "hermite_cost",
           "hermite_cost_factor", "MAX_ORDER"]

#: Highest minimum-derivative order supported (degree 2 * MAX_ORDER - 1).
MAX_ORDER = 10


def falling(k: int, j: int) -> int:
    """``k! / (k - j)!``, the factor of ``d^j s^k / ds^j`` (0 when ``j > k``).

    >>> falling(7, 3)
    210

    Parameters
    ----------
    k : int
        Power of ``s``.
    j : int
        Derivative order.
    """
    return factorial(k) // factorial(k - j) if j <= k else 0


@lru_cache(maxsize=None)
def _cost_exact(n: int, degree: int) -> tuple:
    m = degree + 1
    Q = [[Fraction(0)] * m for _ in range(m)]
    for k in range(n, m):
        for l in range(n, m):
            Q[k][l] = Fraction(falling(k, n) * falling(l, n), k + l - 2 * n + 1)
    return tuple(tuple(r) for r in Q)


def cost_matrix(n: int, degree: int) -> np.ndarray:
    """``Q0`` with ``integral_0^1 (d^n p / ds^n)^2 ds = c' Q0 c`` for ``p = sum c_k s^k``.

    Parameters
    ----------
    n : int
        Derivative order penalized.
    degree : int
        Polynomial degree ``D``; the matrix is ``(D + 1, D + 1)``.

    Returns
    -------
    numpy.ndarray, shape (degree + 1, degree + 1)
    """
    return np.array(_cost_exact(n, degree), dtype=float)


@lru_cache(maxsize=None)
def _legendre_exact(n: int, degree: int) -> tuple:
    """``E[i, k] = falling(k, n) integral_0^1 s^(k-n) P_i(2s - 1) ds``, i < degree - n + 1."""
    rows = []
    for i in range(degree - n + 1):
        leg = [Fraction((-1) ** (i + l) * comb(i, l) * comb(i + l, l)) for l in range(i + 1)]
        rows.append(tuple(Fraction(0) if k < n else falling(k, n) * sum(a / (k - n + l + 1) for l, a in enumerate(leg))
                          for k in range(degree + 1)))
    return tuple(rows)


def cost_factor(n: int, degree: int) -> np.ndarray:
    """``F`` with ``cost_matrix(n, degree) = F' F``; shape (degree - n + 1, degree + 1).

    Row ``i`` maps coefficients to the coefficient of the orthonormal shifted Legendre polynomial
    ``sqrt(2i + 1) P_i(2s - 1)`` in ``d^n p / ds^n``.

    Parameters
    ----------
    n : int
        Minimized derivative order.
    degree : int
        Polynomial degree, at least ``n``.
    """
    E = np.array(_legendre_exact(n, degree), dtype=float)
    return np.sqrt(2.0 * np.arange(E.shape[0]) + 1.0)[:, None] * E


@lru_cache(maxsize=None)
def hermite_cost_factor(n: int) -> np.ndarray:
    """``G = cost_factor(n, 2n - 1) @ hermite_inverse(n)`` (exact product, then scaled); (n, 2n), read-only."""
    E = _legendre_exact(n, 2 * n - 1)
    Ainv = _hermite_inverse_exact(n)
    m = 2 * n
    EA = np.array([[float(sum(E[i][k] * Ainv[k][j] for k in range(m))) for j in range(m)] for i in range(n)])
    return _frozen(np.sqrt(2.0 * np.arange(n) + 1.0)[:, None] * EA)


@lru_cache(maxsize=None)
def _hermite_exact(n: int) -> tuple:
    m = 2 * n
    A = [[Fraction(0)] * m for _ in range(m)]
    for j in range(n):
        A[j][j] = Fraction(factorial(j))
        for k in range(m):
            A[n + j][k] = Fraction(falling(k, j))
    return tuple(tuple(r) for r in A)


@lru_cache(maxsize=None)
def _hermite_inverse_exact(n: int) -> tuple:
    A = [list(r) for r in _hermite_exact(n)]
    m = len(A)
    inv = [[Fraction(int(i == j)) for j in range(m)] for i in range(m)]
    for col in range(m):
        piv = next(r for r in range(col, m) if A[r][col] != 0)
        A[col], A[piv] = A[piv], A[col]
        inv[col], inv[piv] = inv[piv], inv[col]
        scale = A[col][col]
        A[col] = [a / scale for a in A[col]]
        inv[col] = [a / scale for a in inv[col]]
        for r in range(m):
            if r != col and A[r][col] != 0:
                f = A[r][col]
                A[r] = [a - f * b for a, b in zip(A[r], A[col])]
                inv[r] = [a - f * b for a, b in zip(inv[r], inv[col])]
    return tuple(tuple(r) for r in inv)


def hermite_matrix(n: int) -> np.ndarray:
    """``A0`` mapping coefficients ``c`` (2n) to ``[p^(j)(0), p^(j)(1)]`` for ``j < n`` (s-derivatives).

    Parameters
    ----------
    n : int
        Minimum-derivative order; the degree is ``2n - 1``.

    Returns
    -------
    numpy.ndarray, shape (2n, 2n)
    """
    return np.array(_hermite_exact(n), dtype=float)


@lru_cache(maxsize=None)
def hermite_inverse(n: int) -> np.ndarray:
    """Exact inverse of :func:`hermite_matrix`, rounded once to float; shape (2n, 2n), read-only."""
    return _frozen(_hermite_inverse_exact(n))


@lru_cache(maxsize=None)
def _hermite_cost_exact(n: int) -> tuple:
    Ainv = _hermite_inverse_exact(n)
    Q = _cost_exact(n, 2 * n - 1)
    m = 2 * n
    QA = [[sum(Q[i][k] * Ainv[k][j] for k in range(m)) for j in range(m)] for i in range(m)]
    K = [[sum(Ainv[k][i] * QA[k][j] for k in range(m)) for j in range(m)] for i in range(m)]
    return tuple(tuple(r) for r in K)


@lru_cache(maxsize=None)
def hermite_cost(n: int) -> np.ndarray:
    """``K0 = A0^-T Q0 A0^-1``: the order-``n`` cost of a unit segment in Hermite data; (2n, 2n), read-only."""
    return _frozen(_hermite_cost_exact(n))


def _frozen(rows) -> np.ndarray:
    """A read-only float array."""
    a = np.array(rows, dtype=float)
    a.flags.writeable = False
    return a

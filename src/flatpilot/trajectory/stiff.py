"""The minimum-derivative optimum for strongly mixed durations: the optimality system in coefficients.

The knot-derivative Hessian solved by :mod:`flatpilot.trajectory.banded` is a sum of segment
blocks of size ``T^(1 - 2n)``; when a segment is much shorter than its neighbours its block is a
near-constraint, and rounding of the large block erases the neighbours' information (the normal
equations square the conditioning). This module solves, instead, the optimality conditions
themselves in each segment's normalized coefficients ``c[i, k]`` (``2n`` per segment, as
MINCO does): a square, banded linear system with ``2n`` rows per knot,

- at every interior knot, derivatives ``0 .. n-1`` continuous, each given value held, and for each
  free derivative ``j`` the jump of derivative ``2n - 1 - j`` zero (the Euler-Lagrange natural
  condition, which makes the optimum continuous up to ``2n - 2`` where nothing is given);
- at the two ends, each derivative ``j < n`` either given or, when free, derivative
  ``2n - 1 - j`` zero.

Each row is scaled by ``tau^r`` (``r`` its derivative order, ``tau`` the shorter adjacent
duration), the columns by the magnitude of the unknowns, and the system is factored by banded LU
with partial pivoting (LAPACK ``dgbtrf``). The column scale is first an equilibration of the
matrix, then the magnitude of the solution just found (repeated until the cost no longer changes,
usually two or three rounds, up to 16 for the hardest mixes), each round followed by iterative
refinement: the result is the solution a perfectly scaled elimination would give, which
keeps the relative accuracy of tiny high-order coefficients of short segments next to huge ones
of long segments (the cost is dominated by the former). Linear in N; a few times slower than the
banded Cholesky, so :func:`flatpilot.trajectory.banded.solve_banded` calls it only when its own
answer fails the optimality check. Where this solve fails the check too (orders 5 and 6 with free
ends and neighbour ratios 1e5..1e7, a few per cent of log-uniform durations), the default solver
goes on to :mod:`flatpilot.trajectory.extended`.

Examples
--------
>>> from flatpilot.trajectory.problem import waypoint_problem
>>> from flatpilot.trajectory.stiff import solve_stiff
>>> round(solve_stiff(waypoint_problem([0.0, 1.0], [1.0], order=3)).cost, 9)
720.0
"""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.linalg.lapack as lapack

from flatpilot.errors import SolverError
from flatpilot.trajectory.basis import cost_factor
from flatpilot.trajectory.certificate import OPTIMALITY_TOLERANCE, certified
from flatpilot.trajectory.problem import WaypointProblem

__all__ = ["solve_stiff", "coefficient_gradient"]

_MAX_ROUNDS = 16       # column scalings: equilibration, then the solution's magnitude, until settled
_SETTLED = 1e-13       # relative change of the cost between rounds counted as settled
_REFINEMENTS = 3       # iterative refinement steps after each factorization
_EQUILIBRATION = 6     # sweeps of row / column max-norm equilibration


def solve_stiff(problem: WaypointProblem, gradient: bool = False):
    """Solve ``problem`` through the coefficient-space optimality system; see the module docstring.

    Parameters
    ----------
    problem : WaypointProblem
    gradient : bool, optional
        Also return ``d cost / d durations`` (shape (N,)).

    Returns
    -------
    Solution

    Raises
    ------
    SolverError
        If no round's answer passes the optimality certificate
        (:mod:`flatpilot.trajectory.certificate`): never a silently wrong optimum (the default
        solver then calls :func:`flatpilot.trajectory.extended.solve_extended`).
    """
    from flatpilot.trajectory.banded import Solution
    from flatpilot.trajectory.kkt import knots_from_coefficients

    n, T, dim = problem.order, problem.durations, problem.dim
    N, m = T.size, 2 * problem.order
    size = N * m
    count = _row_count(problem.fixed, n)
    rows, cols, vals = np.empty(count, np.int64), np.empty(count, np.int64), np.empty(count)
    rhs = np.zeros((size, dim))
    used = _assemble(T, problem.fixed, problem.values, rows, cols, vals, rhs)
    F = cost_factor(n, m - 1)
    weight = T ** (1.0 - m)

    def costs_of(x):
        with np.errstate(over="ignore"):     # a round's wrong answer may overflow: rejected as inf
            return np.einsum("i,ird->d", weight, np.einsum("rk,ikd->ird", F, x.reshape(N, m, dim)) ** 2)

    def accept(x):
        c = x.reshape(N, m, dim)
        return certified(problem, c, knots_from_coefficients(c, T, n), float(costs_of(x).sum()),
                         OPTIMALITY_TOLERANCE)

    coeffs = _scaled_solve(rows[:used], cols[:used], vals[:used], rhs, size,
                           lambda x: float(costs_of(x).sum()), accept).reshape(N, m, dim)
    costs = costs_of(coeffs)
    grad = coefficient_gradient(coeffs, T, n) if gradient else None
    return Solution(coeffs, knots_from_coefficients(coeffs, T, n), costs, grad)


def coefficient_gradient(coeffs: np.ndarray, T: np.ndarray, n: int) -> np.ndarray:
    """``dJ*/dT_i`` of an optimal spline from its coefficients (summed over outputs), shape (N,).

    Stretching segment ``i`` with the knot derivatives held (envelope theorem) changes its cost by
    ``p_n(1)^2 - 2 sum_j (-1)^(n-1-j) p_(2n-1-j)(1) p_(j+1)(1)`` per unit time (``p_k`` the
    ``k``-th time derivative at the segment's end): only derivatives at one end enter, each a sum
    of coefficients of one sign of magnitude, so no cancellation of large Hermite data occurs.

    Parameters
    ----------
    coeffs : numpy.ndarray, shape (N, 2n, dim)
        Normalized coefficients of the optimum.
    T : numpy.ndarray, shape (N,)
        Durations (s).
    n : int
        Order.
    """
    m = 2 * n
    k = np.arange(m)
    fall = np.array([[np.prod(np.arange(kk - j + 1, kk + 1)) if kk >= j else 0.0 for kk in k] for j in range(m)])
    ends = np.einsum("jk,ikd->ijd", fall, coeffs) / T[:, None, None] ** np.arange(m)[None, :, None]
    g = ends[:, n] ** 2
    for j in range(n):
        g = g - 2.0 * (-1.0) ** (n - 1 - j) * ends[:, 2 * n - 1 - j] * ends[:, j + 1]
    return g.sum(axis=1)


@nb.njit(cache=True)
def _row_count(fixed, n):
    """Number of stored entries of the system (a bound on the entries written by ``_assemble``)."""
    M = fixed.shape[0]
    m = 2 * n
    return 2 * n * m + (M - 2) * (2 * n) * 2 * m


@nb.njit(cache=True)
def _falling(k, r):
    out = 1.0
    for q in range(k - r + 1, k + 1):
        out *= q
    return out


@nb.njit(cache=True)
def _assemble(T, fixed, values, rows, cols, vals, rhs):
    """COO entries of the optimality system, rows in order, each scaled by ``tau^r``; returns their count."""
    M, n = fixed.shape
    N = M - 1
    m = 2 * n
    dim = values.shape[2]
    e = 0
    row = 0
    for k in range(M):
        left = k - 1 if k > 0 else -1
        right = k if k < N else -1
        tau = min(T[left] if left >= 0 else np.inf, T[right] if right >= 0 else np.inf)
        for j in range(n):
            # continuity of derivative j (interior knots only)
            if left >= 0 and right >= 0:
                e = _derivative_row(row, left, 1, j, (tau / T[left]) ** j, 1.0, m, rows, cols, vals, e)
                e = _derivative_row(row, right, 0, j, (tau / T[right]) ** j, -1.0, m, rows, cols, vals, e)
                row += 1
            if fixed[k, j]:
                seg, at = (right, 0) if right >= 0 else (left, 1)
                e = _derivative_row(row, seg, at, j, 1.0, 1.0, m, rows, cols, vals, e)
                for d in range(dim):
                    rhs[row, d] = values[k, j, d] * T[seg] ** j
            else:
                r = m - 1 - j
                if left >= 0:
                    e = _derivative_row(row, left, 1, r, (tau / T[left]) ** r, 1.0, m, rows, cols, vals, e)
                if right >= 0:
                    e = _derivative_row(row, right, 0, r, (tau / T[right]) ** r, -1.0, m, rows, cols, vals, e)
            row += 1
    return e


@nb.njit(cache=True)
def _derivative_row(row, seg, at, r, scale, sign, m, rows, cols, vals, e):
    """Append ``sign * scale * d^r p_seg / ds^r`` at ``s = at`` (0 or 1) to ``row``."""
    for kk in range(r, m):
        if at == 0 and kk != r:
            continue
        rows[e] = row
        cols[e] = seg * m + kk
        vals[e] = sign * scale * _falling(kk, r)
        e += 1
    return e


def _scaled_solve(rows, cols, vals, rhs, size, cost_of, accept):
    """Solve ``A x = rhs`` (COO) by scaled banded LU with refinement; see the module docstring.

    Rounds of "scale the columns by the solution's magnitude, solve again" continue until the
    cost ``cost_of(x)`` has changed by less than ``_SETTLED`` (relative) twice in a row and
    ``accept(x)`` (the optimality certificate) holds.
    """
    kl = int(max(np.max(rows - cols), 0))
    ku = int(max(np.max(cols - rows), 0))
    by_col = np.argsort(cols, kind="stable")
    col_scale = _equilibrate(rows, cols, by_col, np.abs(vals), size)
    band_row = kl + ku + rows - cols
    x, previous, settled = None, np.inf, 0
    for _ in range(_MAX_ROUNDS):
        try:
            x = _solve_round(rows, cols, vals, rhs, size, kl, ku, band_row, col_scale)
        except SolverError:
            if x is None:                 # an unlucky equilibration: start from the plain system
                x = _solve_round(rows, cols, vals, rhs, size, kl, ku, band_row, np.ones(size))
            break
        cost = cost_of(x)
        settled = settled + 1 if abs(cost - previous) <= _SETTLED * cost else 0
        if settled == 2 and accept(x):
            return x
        previous = cost
        magnitude = np.abs(x).max(axis=1)
        col_scale = np.where(magnitude > 0, magnitude, col_scale)
    if x is not None and accept(x):
        return x
    raise SolverError("minimum-derivative optimum not certified: the coefficient-space solve misses the "
                      "natural conditions (durations too mixed for this order; see docs/develop.md)")


def _solve_round(rows, cols, vals, rhs, size, kl, ku, band_row, col_scale):
    """One factorization with the given column scale (and row equilibration), then refinement."""
    v = vals * col_scale[cols]
    row_scale = 1.0 / _group_max(rows, np.abs(v), size)
    v = v * row_scale[rows]
    b = rhs * row_scale[:, None]
    ab = np.zeros((2 * kl + ku + 1, size))
    ab.ravel()[:] = np.bincount(band_row * size + cols, weights=v, minlength=ab.size)
    lu, piv, info = lapack.dgbtrf(ab, kl, ku, overwrite_ab=1)
    if info != 0:
        raise SolverError(f"minimum-derivative optimality system singular at unknown {info - 1}")
    y, _ = lapack.dgbtrs(lu, kl, ku, b, piv)
    for _ in range(_REFINEMENTS):
        r = b - _matvec(rows, cols, v, y, size)
        dy, _ = lapack.dgbtrs(lu, kl, ku, r, piv)
        y = y + dy
    x = y * col_scale[:, None]
    if not np.all(np.isfinite(x)):
        raise SolverError("minimum-derivative optimality system: non-finite solution")
    return x


def _matvec(rows, cols, vals, y, size):
    """``A y`` for COO entries, ``y`` of shape (size, dim)."""
    return np.stack([np.bincount(rows, weights=vals * y[cols, d], minlength=size) for d in range(y.shape[1])], axis=1)


def _group_max(index, values, size, order=None):
    """Largest ``values`` per ``index`` (1 where none is positive); ``order`` sorts ``index``."""
    out = np.zeros(size)
    idx, val = (index, values) if order is None else (index[order], values[order])
    starts = np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])
    out[idx[starts]] = np.maximum.reduceat(val, starts)
    return np.where(out > 0, out, 1.0)


def _equilibrate(rows, cols, by_col, absvals, size):
    """Column scale from alternating row / column max-norm equilibration (Ruiz)."""
    r = np.ones(size)
    c = np.ones(size)
    for _ in range(_EQUILIBRATION):
        r /= np.sqrt(_group_max(rows, absvals * r[rows] * c[cols], size))
        c /= np.sqrt(_group_max(cols, absvals * r[rows] * c[cols], size, by_col))
    return c

"""Reference solver: the minimum-derivative QP ``min p'Qp s.t. A p = b`` solved exactly (KKT).

Mellinger & Kumar (2011), seed 003. Unknowns are every segment's normalized coefficients ``c``
(``2n`` per segment and output); ``Q`` is block diagonal with blocks ``T_i^(1 - 2n) Q0``;
``A p = b`` holds the fixed knot derivatives and continuity of derivatives ``0 .. n-1`` between
neighbouring segments. The dense KKT system ``[[2Q, A'], [A, 0]] [p; lambda] = [0; b]`` is solved
once for all outputs. Cubic in N: for checking the fast solvers, not for production.

Examples
--------
>>> from flatpilot.trajectory.problem import waypoint_problem
>>> from flatpilot.trajectory.kkt import solve_kkt
>>> round(solve_kkt(waypoint_problem([0.0, 1.0], [1.0], order=3)).cost, 6)
720.0
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from flatpilot.trajectory.banded import Solution
from flatpilot.trajectory.basis import cost_factor, cost_matrix, falling
from flatpilot.trajectory.problem import WaypointProblem

__all__ = ["solve_kkt", "constraint_rows", "knots_from_coefficients"]


def constraint_rows(problem: WaypointProblem, degree: int | None = None, continuity: int | None = None):
    """Equality constraints ``A c = b`` on stacked normalized coefficients.

    Parameters
    ----------
    problem : WaypointProblem
    degree : int, optional
        Polynomial degree (default ``2n - 1``).
    continuity : int, optional
        Highest derivative kept continuous at every knot (default ``n - 1``).

    Returns
    -------
    A : numpy.ndarray, shape (rows, N (degree + 1))
    b : numpy.ndarray, shape (rows, dim)
        Each row is scaled by ``T^j`` of its segment so that rows are of comparable size.
    """
    n, T = problem.order, problem.durations
    D = 2 * n - 1 if degree is None else degree
    r = n - 1 if continuity is None else continuity
    N, m = T.size, D + 1
    A, b = [], []
    top = max(r, n - 1) + 1
    ends = [np.array([falling(k, j) if k == j else 0 for k in range(m)], float) for j in range(top)]  # at s = 0
    ones = [np.array([falling(k, j) for k in range(m)], float) for j in range(top)]                    # at s = 1
    for k in range(N + 1):
        for j in range(n):
            if problem.fixed[k, j]:
                seg, at = (k, ends[j]) if k < N else (N - 1, ones[j])
                row = np.zeros(N * m)
                row[seg * m:(seg + 1) * m] = at
                A.append(row)
                b.append(problem.values[k, j] * T[seg] ** j)
        if 0 < k < N:
            for j in range(r + 1):
                row = np.zeros(N * m)
                row[(k - 1) * m:k * m] = ones[j] * (T[k] / T[k - 1]) ** j
                row[k * m:(k + 1) * m] = -ends[j]
                A.append(row)
                b.append(np.zeros(problem.dim))
    return np.array(A), np.array(b)


def solve_kkt(problem: WaypointProblem) -> Solution:
    """Solve ``problem`` through its dense KKT system; see the module docstring.

    Parameters
    ----------
    problem : WaypointProblem
        A validated problem.

    Returns
    -------
    Solution
        With knot derivatives read back from the coefficients; no gradient.
    """
    n, T = problem.order, problem.durations
    N, m = T.size, 2 * n
    A, b = constraint_rows(problem)
    Q = scipy.linalg.block_diag(*[T[i] ** (1 - 2 * n) * cost_matrix(n, m - 1) for i in range(N)])
    K = np.block([[2.0 * Q, A.T], [A, np.zeros((A.shape[0], A.shape[0]))]])
    rhs = np.vstack([np.zeros((N * m, problem.dim)), b])
    x = np.linalg.solve(K, rhs)
    coeffs = x[:N * m].reshape(N, m, problem.dim)
    Fc = np.einsum("rk,ikd->ird", cost_factor(n, m - 1), coeffs)           # p'Qp as a sum of squares
    costs = np.einsum("i,ird->d", T ** (1.0 - 2 * n), Fc**2)
    return Solution(coeffs, knots_from_coefficients(coeffs, T, n), costs)


def knots_from_coefficients(coeffs: np.ndarray, T: np.ndarray, n: int) -> np.ndarray:
    """Knot derivatives ``0 .. n-1`` ``(N + 1, n, dim)`` from normalized coefficients ``(N, m, dim)``.

    Interior knots take the right segment's start values; the last knot the last segment's end.

    Parameters
    ----------
    coeffs : ndarray, shape (N, m, dim)
        Coefficients in normalized time, ascending powers.
    T : ndarray, shape (N,)
        Segment durations (s).
    n : int
        Number of knot derivatives read back (orders 0 .. n-1).
    """
    N, m, dim = coeffs.shape
    out = np.empty((N + 1, n, dim))
    for j in range(n):
        out[:N, j] = coeffs[:, j] * falling(j, j) / T[:, None] ** j
        end = np.array([falling(k, j) for k in range(m)], float)
        out[N, j] = end @ coeffs[-1] / T[-1] ** j
    return out

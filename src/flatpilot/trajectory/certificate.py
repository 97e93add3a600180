"""The optimality certificate of a minimum-derivative answer: an estimate of its cost excess.

For a spline ``p`` that meets the constraints (waypoints, given derivatives, continuity of
derivatives ``0 .. n-1``), integrating by parts ``n`` times on every segment gives

``J(p) - J* = sum over knots k, free derivatives j of +-[p^(2n-1-j)]_k e_j(t_k)``

with ``[.]_k`` the jump of that derivative at knot ``k`` (the value itself at an end) and
``e = p - p*`` the error. The error is unknown; it is replaced by the computed knot derivative
``p^(j)(t_k)``, which is at least its size when a solve went wrong, so the estimate is a
pessimistic one at the exact optimum's neighbourhood and zero at the optimum itself. Both
solvers accept an answer only when the estimate is below :data:`OPTIMALITY_TOLERANCE` of the cost,
or when the optimum costs 0 (waypoints on one polynomial of degree below ``n``) and the answer's
``n``-th derivative is at the rounding level of its coefficients on every segment.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.problem import waypoint_problem
>>> from flatpilot.trajectory.banded import solve_banded
>>> prob = waypoint_problem([0.0, 1.0, 3.0], [1.0, 2.0], order=3)
>>> sol = solve_banded(prob)
>>> certified(prob, sol.coefficients, sol.knots, sol.cost)
True
>>> wrong = sol.knots.copy(); wrong[1, 1] += 0.1          # move a free knot velocity
>>> from flatpilot.trajectory.basis import hermite_inverse
>>> T = prob.durations; scale = T[:, None] ** np.arange(3)
>>> u = np.concatenate([wrong[:-1] * scale[..., None], wrong[1:] * scale[..., None]], axis=1)
>>> certified(prob, np.einsum("ra,iad->ird", hermite_inverse(3), u), wrong, sol.cost)
False
"""

from __future__ import annotations

from functools import lru_cache

import numba as nb
import numpy as np

from flatpilot.trajectory.basis import cost_factor, falling

__all__ = ["OPTIMALITY_TOLERANCE", "MIXED_TOLERANCE", "GRADED_RATIO", "certified", "cost_excess_estimate",
           "falling_table"]

#: Largest estimated relative cost excess accepted as the optimum (the exact optimum's answers
#: from either solver estimate 1e-15..1e-10 of the cost; wrong ones 1e-6 and more).
OPTIMALITY_TOLERANCE = 1e-8

#: The stricter tolerance where neighbouring durations differ by more than
#: :data:`GRADED_RATIO`: there the estimate, whose stand-in for the error is the knot derivative
#: itself, is not a bound: it was seen 1e3 times above a partly wrong answer's true excess, and
#: (order 5, rest ends, neighbours 860 times apart) 100 times below it (1.2e-10 for 1.3e-8).
MIXED_TOLERANCE = 1e-11

#: Largest ratio of neighbouring durations for which :data:`OPTIMALITY_TOLERANCE` applies (no
#: accepted answer of 720 random order 4..6 problems with neighbours up to 100 times apart was
#: more than 2e-13 from the optimum).
GRADED_RATIO = 1e2

#: How many rounding units of a segment's coefficients its ``n``-th derivative may be and still
#: count as zero (an optimum of cost 0: waypoints on one polynomial of degree below ``n``).
_ZERO_COST_NOISE = 1e4


def certified(problem, coeffs: np.ndarray, knots: np.ndarray, cost: float, tolerance: float | None = None) -> bool:
    """Whether an answer passes the certificate: estimate at most ``tolerance * cost``.

    Parameters
    ----------
    problem : WaypointProblem
    coeffs : numpy.ndarray, shape (N, 2n, dim)
        Normalized coefficients of the answer.
    knots : numpy.ndarray, shape (N + 1, n, dim)
        Its knot derivatives.
    cost : float
        Its total cost.
    tolerance : float, optional
        Default ``OPTIMALITY_TOLERANCE``, or ``MIXED_TOLERANCE`` when neighbouring durations
        differ by more than ``GRADED_RATIO`` (for the banded Cholesky's answers; the
        coefficient-space solver, whose wrong answers estimate 1e-1 and more, passes
        ``OPTIMALITY_TOLERANCE``).
    """
    if not np.isfinite(cost):
        return False
    estimate = cost_excess_estimate(problem.durations, problem.fixed, coeffs, knots, falling_table(2 * problem.order))
    if tolerance is None:
        T = problem.durations
        graded = T.size < 2 or float(np.max(np.maximum(T[1:] / T[:-1], T[:-1] / T[1:]))) <= GRADED_RATIO
        tolerance = OPTIMALITY_TOLERANCE if graded else MIXED_TOLERANCE
    return bool(estimate <= tolerance * cost) or _numerically_zero_cost(coeffs, problem.order)


def _numerically_zero_cost(coeffs, n):
    """Whether every segment's ``n``-th derivative is at the rounding level of its coefficients.

    Then the data lie on one polynomial of degree below ``n`` (the optimum costs 0) and no
    relative statement about the cost can be made in floating point; the answer is that
    polynomial to rounding.
    """
    F = cost_factor(n, coeffs.shape[1] - 1)
    top = np.abs(np.einsum("rk,ikd->ird", F, coeffs)).max(axis=(1, 2))
    noise = _ZERO_COST_NOISE * np.finfo(float).eps * np.abs(F).max() * np.abs(coeffs).max(axis=(1, 2))
    return bool(np.all(top <= noise))


@lru_cache(maxsize=None)
def falling_table(m: int) -> np.ndarray:
    """``fall[r, k] = k! / (k - r)!`` (0 for k < r), shape (m, m), read-only.

    Parameters
    ----------
    m : int
        Number of coefficients per segment (``2n``).
    """
    fall = np.array([[falling(k, r) for k in range(m)] for r in range(m)], dtype=float)
    fall.flags.writeable = False
    return fall


@nb.njit(cache=True, error_model="numpy")
def cost_excess_estimate(T, fixed, coeffs, knots, fall):
    """``sum |[p^(2n-1-j)]_k| |p^(j)(t_k)|`` over knots and free derivatives (see the module docstring).

    Parameters
    ----------
    T : numpy.ndarray, shape (N,)
        Durations (s).
    fixed : numpy.ndarray of bool, shape (N + 1, n)
        Which knot derivatives are given.
    coeffs : numpy.ndarray, shape (N, 2n, dim)
        Normalized coefficients.
    knots : numpy.ndarray, shape (N + 1, n, dim)
        Knot derivatives of ``coeffs``.
    fall : numpy.ndarray, shape (2n, 2n)
        :func:`falling_table` of ``2n``.
    """
    M, n = fixed.shape
    N = M - 1
    m = 2 * n
    dim = coeffs.shape[2]
    total = 0.0
    inv_left = np.zeros(m)        # T^-r of the segment left of the knot (0 at the start)
    inv_right = np.zeros(m)       # and right of it (0 at the end)
    for k in range(M):
        il = 1.0 / T[k - 1] if k > 0 else 0.0
        ir = 1.0 / T[k] if k < N else 0.0
        inv_left[0] = inv_right[0] = 1.0
        for r in range(1, m):
            inv_left[r] = inv_left[r - 1] * il
            inv_right[r] = inv_right[r - 1] * ir
        for j in range(1, n):
            if fixed[k, j]:
                continue
            r = m - 1 - j
            for d in range(dim):
                left = 0.0
                if k > 0:
                    for kk in range(r, m):
                        left += fall[r, kk] * coeffs[k - 1, kk, d]
                    left *= inv_left[r]
                right = fall[r, r] * coeffs[k, r, d] * inv_right[r] if k < N else 0.0
                total += abs(left - right) * abs(knots[k, j, d])
    return total

"""The minimum-derivative optimum in extended precision: the last, exact stage of the default solver.

Some problems are well conditioned (their optimal cost changes by a few rounding units when the
waypoints and durations are perturbed by one) and yet defeat every float64 elimination tried:
orders 5 and 6 with free ends and neighbouring durations 1e5..1e7 apart, where a short segment's
block of the knot-derivative Hessian exceeds its neighbours' by a factor ``ratio^(2n-1)`` (up to
1e77) and the coefficient-space system (:mod:`flatpilot.trajectory.stiff`) is as badly scaled. For
those, :func:`flatpilot.trajectory.banded.solve_banded` calls :func:`solve_extended`, which
eliminates the same banded normal equations (knot derivatives, ``H_ab = K0_ab T^(1 - 2n + j_a + j_b)``
with the exact rational ``K0``) in mpmath at enough digits to hold every block at once: about
``(2n - 1) log10(max T / min T)`` plus 40. The float inputs are taken as exact. The answer is
accepted when a second solve with half as many digits again agrees to 1e-20 in every knot
derivative and in the cost; otherwise both precisions are doubled.

From the extended-precision knot derivatives the coefficients (exact rational Hermite inverse),
the cost (a sum of squares in the shifted-Legendre factor) and the duration gradient (the
envelope theorem, ``dJ*/dT_i = sum_ab K0_ab q_a q_b (1 - 2n + j_a + j_b) T_i^(j_a + j_b - 2n)``) are
formed before anything is rounded to float64. Linear in N but about 1e4 times slower than the
float64 solvers: it runs only when both of them fail the optimality certificate.

Examples
--------
>>> from flatpilot.trajectory.problem import waypoint_problem
>>> from flatpilot.trajectory.extended import solve_extended
>>> round(solve_extended(waypoint_problem([0.0, 1.0], [1.0], order=3)).cost, 9)   # min jerk, 1 m in 1 s
720.0
"""

from __future__ import annotations

import math
from fractions import Fraction

import mpmath as mp
import numpy as np

from flatpilot.errors import SolverError
from flatpilot.trajectory.basis import _hermite_cost_exact, _hermite_inverse_exact, _legendre_exact
from flatpilot.trajectory.problem import WaypointProblem

__all__ = ["solve_extended", "digits_needed"]

_AGREEMENT = 1e-20     # relative agreement of two precisions that accepts the answer
_MAX_DIGITS = 2000     # beyond this the problem is treated as numerically degenerate


def digits_needed(problem: WaypointProblem) -> int:
    """Decimal digits for :func:`solve_extended`'s first solve: 40 plus ``(2n - 1) log10(max T / min T)``.

    Parameters
    ----------
    problem : WaypointProblem
        A validated problem.
    """
    T = problem.durations
    return 40 + math.ceil((2 * problem.order - 1) * math.log10(float(T.max() / T.min())))


def solve_extended(problem: WaypointProblem, gradient: bool = False):
    """Solve ``problem`` in extended precision; see the module docstring.

    Parameters
    ----------
    problem : WaypointProblem
        A validated problem.
    gradient : bool, optional
        Also return ``d cost / d durations`` (shape (N,)).

    Returns
    -------
    Solution

    Raises
    ------
    SolverError
        If two precisions still disagree at :data:`_MAX_DIGITS` digits (never seen: the normal
        equations are positive definite, so enough digits always settle them).
    """
    from flatpilot.trajectory.banded import Solution

    digits = digits_needed(problem)
    while digits <= _MAX_DIGITS:
        coarse = _knots(problem, digits // 2)
        with mp.workdps(digits):
            fine = _knots(problem, digits)
            if _agree(coarse, fine):
                coeffs, costs, grad = _outputs(problem, fine, gradient)
                knots = np.array([[[float(v) for v in row] for row in knot] for knot in fine])
                return Solution(coeffs, knots, costs, grad)
        digits *= 2
    raise SolverError(f"minimum-derivative optimum: no agreement at {_MAX_DIGITS} digits (degenerate problem)")


def _agree(a, b) -> bool:
    """Whether two knot tables agree to ``_AGREEMENT`` relative to the largest entry of each derivative."""
    n = len(a[0])
    for j in range(n):
        scale = max(abs(b[k][j][d]) for k in range(len(b)) for d in range(len(b[k][j])))
        for k in range(len(b)):
            for d in range(len(b[k][j])):
                if abs(a[k][j][d] - b[k][j][d]) > _AGREEMENT * scale:
                    return False
    return True


def _knots(problem: WaypointProblem, digits: int):
    """Knot derivatives ``[k][j][d]`` (mpmath numbers) of the optimum, solved at ``digits`` digits."""
    n, N, dim = problem.order, problem.n_segments, problem.dim
    with mp.workdps(digits):
        K = [[mp.mpf(x.numerator) / x.denominator for x in row] for row in _hermite_cost_exact(n)]
        T = [mp.mpf(float(t)) for t in problem.durations]
        index = {}
        for k in range(N + 1):
            for j in range(n):
                if not problem.fixed[k, j]:
                    index[(k, j)] = len(index)
        value = [[[mp.mpf(float(problem.values[k, j, d])) for d in range(dim)] for j in range(n)] for k in range(N + 1)]
        rows = [dict() for _ in index]
        rhs = [[mp.mpf(0)] * dim for _ in index]
        for i in range(N):
            power = [T[i] ** (1 - 2 * n + e) for e in range(2 * n - 1)]
            for a in range(2 * n):
                ka, ja = i + a // n, a % n
                ga = index.get((ka, ja))
                if ga is None:
                    continue
                for c in range(2 * n):
                    kc, jc = i + c // n, c % n
                    h = K[a][c] * power[ja + jc]
                    gc = index.get((kc, jc))
                    if gc is None:
                        for d in range(dim):
                            rhs[ga][d] -= h * value[kc][jc][d]
                    else:
                        rows[ga][gc] = rows[ga].get(gc, 0) + h
        x = _eliminate(rows, rhs)
        return [[[x[index[(k, j)]][d] if (k, j) in index else value[k][j][d] for d in range(dim)] for j in range(n)]
                for k in range(N + 1)]


def _eliminate(rows, rhs):
    """Solve the symmetric positive definite system ``rows`` (list of {column: value}) by Gaussian
    elimination in order, without pivoting (stable for a positive definite matrix)."""
    size, dim = len(rows), len(rhs[0]) if rhs else 0
    for j in range(size):
        pivot_row = rows[j]
        pivot = pivot_row[j]
        if not pivot > 0:
            raise SolverError("minimum-derivative normal equations not positive definite in extended precision")
        upper = [(c, v) for c, v in pivot_row.items() if c > j]
        for r, _ in upper:                      # symmetric: the rows below with an entry in column j
            f = rows[r][j] / pivot
            target = rows[r]
            for c, v in upper:
                target[c] = target.get(c, 0) - f * v
            for d in range(dim):
                rhs[r][d] -= f * rhs[j][d]
    x = [[mp.mpf(0)] * dim for _ in range(size)]
    for j in range(size - 1, -1, -1):
        upper = [(c, v) for c, v in rows[j].items() if c > j]
        for d in range(dim):
            s = rhs[j][d]
            for c, v in upper:
                s -= v * x[c][d]
            x[j][d] = s / rows[j][j]
    return x


def _cost_factor(n: int):
    """``G = sqrt(2i + 1) E A0^-1`` in mpmath (exact rational product first): the segment cost in
    Hermite data ``u`` is ``T^(1 - 2n) |G u|^2``, a sum of squares."""
    E, Ainv = _legendre_exact(n, 2 * n - 1), _hermite_inverse_exact(n)
    m = 2 * n
    EA = [[sum((E[i][k] * Ainv[k][a] for k in range(m)), Fraction(0)) for a in range(m)] for i in range(n)]
    return [[mp.sqrt(2 * i + 1) * mp.mpf(x.numerator) / x.denominator for x in row] for i, row in enumerate(EA)]


def _outputs(problem: WaypointProblem, knots, gradient: bool):
    """Float coefficients (N, 2n, dim), costs (dim,) and gradient (N,) or None, from mpmath knots."""
    n, N, dim = problem.order, problem.n_segments, problem.dim
    m = 2 * n
    Ainv = [[mp.mpf(x.numerator) / x.denominator for x in row] for row in _hermite_inverse_exact(n)]
    G = _cost_factor(n)
    K = [[mp.mpf(x.numerator) / x.denominator for x in row] for row in _hermite_cost_exact(n)]
    coeffs = np.empty((N, m, dim))
    costs = [mp.mpf(0)] * dim
    grad = np.empty(N) if gradient else None
    for i in range(N):
        Ti = mp.mpf(float(problem.durations[i]))
        scale = [Ti ** j for j in range(n)]
        weight = Ti ** (1 - m)
        g = mp.mpf(0)
        for d in range(dim):
            u = [knots[i + a // n][a % n][d] * scale[a % n] for a in range(m)]
            for r in range(m):
                coeffs[i, r, d] = float(mp.fsum(Ainv[r][a] * u[a] for a in range(m)))
            costs[d] += weight * mp.fsum(mp.fsum(G[r][a] * u[a] for a in range(m)) ** 2 for r in range(n))
            if gradient:
                g += mp.fsum(K[a][c] * u[a] * u[c] * (1 - m + a % n + c % n) for a in range(m) for c in range(m))
        if gradient:
            grad[i] = float(g * weight / Ti)
    return coeffs, np.array([float(c) for c in costs]), grad

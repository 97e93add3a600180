"""Richter, Bry & Roy's unconstrained form of the minimum-derivative problem (dense).

The knot derivatives ``d`` (``n`` per knot) determine every segment through the Hermite map
``c = A^-1 d``, so the constraints disappear: ``J = d' C A^-T Q A^-1 C' d`` with ``C`` the
permutation that puts the fixed derivatives first. Partitioning ``R = C A^-T Q A^-1 C'`` into
fixed / free blocks gives the optimum ``d_free* = -R22^-1 R12' d_fix`` (seed 003); the cost is
then summed segment by segment as squares. Here ``R`` is
assembled densely and solved by a dense Cholesky factorization: cubic in N, an independent check
on :func:`flatpilot.trajectory.banded.solve_banded`, which exploits the band structure of the
same system.

Examples
--------
>>> from flatpilot.trajectory.problem import waypoint_problem
>>> from flatpilot.trajectory.unconstrained import solve_unconstrained
>>> round(solve_unconstrained(waypoint_problem([0.0, 1.0], [1.0], order=3)).cost, 6)
720.0
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from flatpilot.errors import SolverError
from flatpilot.trajectory.banded import Solution
from flatpilot.trajectory.basis import hermite_cost, hermite_cost_factor, hermite_inverse
from flatpilot.trajectory.problem import WaypointProblem

__all__ = ["solve_unconstrained", "reduced_hessian"]


def reduced_hessian(problem: WaypointProblem) -> np.ndarray:
    """``A^-T Q A^-1`` over all knot derivatives, knot-major: shape ((N + 1) n, (N + 1) n).

    Parameters
    ----------
    problem : WaypointProblem
        A validated problem.
    """
    n, T = problem.order, problem.durations
    N = T.size
    K0 = hermite_cost(n)
    j = np.tile(np.arange(n), 2)
    R = np.zeros(((N + 1) * n, (N + 1) * n))
    for i in range(N):
        H = K0 * T[i] ** (1.0 - 2 * n + j[:, None] + j[None, :])
        R[i * n:(i + 2) * n, i * n:(i + 2) * n] += H
    return R


def solve_unconstrained(problem: WaypointProblem) -> Solution:
    """Solve ``problem`` by ``d_free* = -R22^-1 R12' d_fix``; see the module docstring.

    Parameters
    ----------
    problem : WaypointProblem
        A validated problem.

    Returns
    -------
    Solution
        No gradient.

    Raises
    ------
    SolverError
        When the dense normal equations are numerically singular (strongly mixed durations).
    """
    n, T = problem.order, problem.durations
    N, dim = T.size, problem.dim
    R = reduced_hessian(problem)
    fix = problem.fixed.ravel()
    d = problem.values.reshape(-1, dim).copy()
    order = np.concatenate([np.flatnonzero(fix), np.flatnonzero(~fix)])   # the permutation C
    Rp = R[np.ix_(order, order)]
    nf = int(fix.sum())
    R12, R22 = Rp[:nf, nf:], Rp[nf:, nf:]
    if R22.size:
        try:
            d[order[nf:]] = -scipy.linalg.solve(R22, R12.T @ d[order[:nf]], assume_a="pos")
        except np.linalg.LinAlgError:
            raise SolverError("unconstrained reference: the dense reduced Hessian is numerically not positive "
                              "definite (durations too mixed for the dense normal equations; use the default "
                              "solver)") from None
    knots = d.reshape(N + 1, n, dim)
    scale = T[:, None] ** np.arange(n)[None, :]                            # (N, n): T^j
    u = np.concatenate([knots[:-1] * scale[..., None], knots[1:] * scale[..., None]], axis=1)
    coeffs = np.einsum("ra,iad->ird", hermite_inverse(n), u)
    Gu = np.einsum("ra,iad->ird", hermite_cost_factor(n), u)
    costs = np.einsum("i,ird->d", T ** (1.0 - 2 * n), Gu**2)
    return Solution(coeffs, knots, costs)

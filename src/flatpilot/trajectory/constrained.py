"""Minimum-derivative splines under inequality constraints: corridor boxes, speed and acceleration.

The QP of :mod:`flatpilot.trajectory.kkt` (normalized coefficients, fixed knot derivatives,
continuity) gains constraints at sample points of every segment and is solved by Clarabel
(an interior-point conic solver), with each segment written in the Bernstein basis for
conditioning:

- corridor boxes ``lower_i <= p_i(s) <= upper_i`` per segment (linear),
- ``|p'(s)| <= max_speed`` and ``|p''(s)| <= max_accel`` (Euclidean norms; second-order cones).

With no active constraint the result equals the unconstrained optimum. Constraints hold at the
samples only; take enough of them (``samples``) for the margin you need. An infeasible problem
raises :class:`~flatpilot.errors.InfeasibleProblem`.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_derivative
>>> from flatpilot.trajectory.constrained import constrained_min_derivative
>>> W = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]
>>> t = np.linspace(0.0, 2.0, 201)
>>> free = min_derivative(W, [1.0, 1.0])
>>> round(float(np.linalg.norm(free.evaluate(t, 1), axis=1).max()), 2)      # unconstrained peak speed
2.48
>>> pp = constrained_min_derivative(W, [1.0, 1.0], max_speed=2.3, samples=20)
>>> round(float(np.linalg.norm(pp.evaluate(t, 1), axis=1).max()), 2)
2.3
"""

from __future__ import annotations

from math import comb

import numpy as np
import scipy.sparse as sp

from flatpilot.errors import InfeasibleProblem, InvalidInput, SolverError, check_array, check_positive
from flatpilot.trajectory.basis import cost_matrix, falling
from flatpilot.trajectory.kkt import constraint_rows
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.problem import waypoint_problem

__all__ = ["constrained_min_derivative"]


def constrained_min_derivative(waypoints, durations=None, *, times=None, order: int = 4, corridors=None,
                               max_speed=None, max_accel=None, samples: int = 10, degree=None,
                               continuity=None, start="rest", end="rest", fixed=None) -> PiecewisePolynomial:
    """Minimum-``order``-derivative spline through waypoints, with inequality constraints.

    Parameters
    ----------
    waypoints : array_like, shape (M,) or (M, dim)
        Knot values (m).
    durations, times
        Segment durations (s, (M - 1,)) or knot times (s, (M,)).
    order : int, optional
        Derivative order minimized (default 4, snap).
    corridors : array_like, shape (M - 1, 2, dim), optional
        Per-segment box ``[lower, upper]`` (m) the segment must stay in at the samples.
    max_speed : float, optional
        Bound on ``|p'|`` (m/s) at the samples.
    max_accel : float, optional
        Bound on ``|p''|`` (m/s^2) at the samples.
    samples : int, optional
        Sample points per segment, evenly spaced in normalized time, ends included.
    degree : int, optional
        Polynomial degree, at least ``2n - 1`` (default).
    continuity : int, optional
        Highest derivative kept continuous at the knots (default ``n - 1``; at most ``degree - 1``).
    start, end, fixed
        As :func:`flatpilot.trajectory.min_derivative`.

    Returns
    -------
    PiecewisePolynomial
        With ``cost`` set.

    Raises
    ------
    InfeasibleProblem
        When no spline meets the constraints (e.g. a waypoint outside its corridor).
    SolverError
        When Clarabel stops for another reason.
    """
    prob = waypoint_problem(waypoints, durations, times=times, order=order, start=start, end=end, fixed=fixed)
    n, T, dim = prob.order, prob.durations, prob.dim
    N = T.size
    D = 2 * n - 1 if degree is None else int(degree)
    if D < 2 * n - 1:
        raise InvalidInput(f"degree: must be at least 2 order - 1 = {2 * n - 1}, got {degree}")
    r = n - 1 if continuity is None else int(continuity)
    if not n - 1 <= r <= D - 1:
        raise InvalidInput(f"continuity: must be in {n - 1}..{D - 1}, got {continuity}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise InvalidInput(f"samples: expected an integer >= 2, got {samples!r}")
    m = D + 1
    Aeq, beq = constraint_rows(prob, D, r)
    Q = sp.block_diag([T[i] ** (1 - 2 * n) * cost_matrix(n, D) for i in range(N)])
    w = 1.0 / max(float(Q.diagonal().max()), 1e-300)
    P = sp.kron(sp.eye(dim), 2.0 * w * Q, format="csc")
    blocks = [(sp.kron(sp.eye(dim), sp.csr_matrix(Aeq)), beq.T.ravel(), "zero", None)]
    s = np.linspace(0.0, 1.0, samples)
    if corridors is not None:
        blocks.append(_corridor_rows(corridors, N, dim, m, s))
    for bound, j, name in ((max_speed, 1, "max_speed"), (max_accel, 2, "max_accel")):
        if bound is not None:
            blocks.append(_norm_rows(check_positive(name, bound), j, T, dim, m, s))
    S = sp.kron(sp.eye(dim * N), sp.csr_matrix(_bernstein_to_monomial(D)), format="csc")
    blocks = [(A @ S, rhs, kind, size) for A, rhs, kind, size in blocks]
    x = S @ _solve((S.T @ P @ S).tocsc(), blocks, N * m * dim)          # solved in the Bernstein basis
    c = x.reshape(dim, N, m).transpose(1, 2, 0)
    cost = float(sum(c[:, :, d].ravel() @ (Q @ c[:, :, d].ravel()) for d in range(dim)))
    return PiecewisePolynomial(T, c, prob.t0, cost, n)


def _bernstein_to_monomial(D):
    """``M`` with monomial coefficients ``c = M b`` of ``sum_j b_j C(D, j) s^j (1 - s)^(D - j)``."""
    M = np.zeros((D + 1, D + 1))
    for j in range(D + 1):
        for k in range(j, D + 1):
            M[k, j] = comb(D, j) * comb(D - j, k - j) * (-1) ** (k - j)
    return M


def _value_rows(j, s, T_i, m):
    """Rows mapping one segment's coefficients (m) to its j-th time derivative at samples s."""
    k = np.arange(m)
    fall = np.array([falling(kk, j) for kk in k], dtype=float)
    return fall * np.where(k >= j, s[:, None] ** np.maximum(k - j, 0), 0.0) / T_i**j


def _corridor_rows(corridors, N, dim, m, s):
    box = check_array("corridors", corridors, shape=(N, 2, dim))
    if np.any(box[:, 0] > box[:, 1]):
        i = int(np.argmax(np.any(box[:, 0] > box[:, 1], axis=1)))
        raise InvalidInput(f"corridors[{i}]: lower bound above upper bound")
    V = _value_rows(0, s, 1.0, m)                                            # (S, m)
    rows, rhs = [], []
    for d in range(dim):
        for i in range(N):
            blk = sp.lil_matrix((2 * s.size, dim * N * m))
            col = (d * N + i) * m
            blk[:s.size, col:col + m] = V
            blk[s.size:, col:col + m] = -V
            rows.append(blk.tocsr())
            rhs.append(np.concatenate([np.full(s.size, box[i, 1, d]), np.full(s.size, -box[i, 0, d])]))
    return sp.vstack(rows), np.concatenate(rhs), "nonneg", None


def _norm_rows(bound, j, T, dim, m, s):
    N = T.size
    rows, rhs = [], []
    for i in range(N):
        V = _value_rows(j, s, T[i], m)
        for k in range(s.size):
            blk = sp.lil_matrix((dim + 1, dim * N * m))
            for d in range(dim):
                col = (d * N + i) * m
                blk[1 + d, col:col + m] = -V[k]
            rows.append(blk.tocsr())
            rhs.append(np.concatenate([[bound], np.zeros(dim)]))
    return sp.vstack(rows), np.concatenate(rhs), "soc", dim + 1


def _solve(P, blocks, nvar):
    import clarabel

    A = sp.vstack([b[0] for b in blocks], format="csc")
    b = np.concatenate([b[1] for b in blocks])
    cones = []
    for blk, rhs, kind, size in blocks:
        if kind == "zero":
            cones.append(clarabel.ZeroConeT(rhs.size))
        elif kind == "nonneg":
            cones.append(clarabel.NonnegativeConeT(rhs.size))
        else:
            cones.extend(clarabel.SecondOrderConeT(size) for _ in range(rhs.size // size))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(sp.triu(P, format="csc"), np.zeros(nvar), A, b, cones, settings)
    sol = solver.solve()
    status = sol.status
    if status in (clarabel.SolverStatus.PrimalInfeasible, clarabel.SolverStatus.AlmostPrimalInfeasible):
        raise InfeasibleProblem("constraints: no spline through the waypoints satisfies them")
    if status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        raise SolverError(f"Clarabel stopped with status {status}")
    return np.asarray(sol.x)

"""Smooth a grid plan into minimum-snap trajectories inside safe corridors and separating half-spaces.

After Hönig, Preiss, Kumar, Sukhatme & Ayanian, "Trajectory planning for quadrotor swarms"
(IEEE T-RO 2018). Each robot's grid path (:mod:`flatpilot.teams.mapf`) gives waypoints ``W_k``
at steps ``k = 0 .. T``, one polynomial piece of ``step_duration`` seconds per step, degree 9 in
the Bernstein basis (so a piece lies in the convex hull of its 10 control points), continuous up
to snap, at rest at both ends, through the waypoints, minimizing the integrated squared snap
(the cost and equality rows of :mod:`flatpilot.trajectory`'s minimum-snap solver). Constraints on
the control points of piece ``k`` of robot ``i``:

- **corridor**: inside the box of the two grid cells the step joins, every point of which is
  clear of the obstacles for the planning radius (:func:`flatpilot.world.rasterize`);
- **separating half-spaces**: for every robot ``j`` whose corridor comes near, in the scaled
  coordinates ``q = E^-1 p`` of the planning ellipsoid: ``n . q <= n . m - delta`` for ``i`` and
  ``>= n . m + delta`` for ``j``, with ``n`` and ``m`` the direction and midpoint of the closest
  points of the two step segments and ``delta = 0.98 min(1, d / 2)`` (0.98 when the segments are at least
  2 apart, as a conflict-free grid plan guarantees).

By the convex-hull property the constraints hold at every time, so two robots keep
``|E^-1 (p_i - p_j)| >= 2 delta`` and every robot its ball clear. The waypoints themselves, at
rest at every knot (five equal control points at each end of a piece), satisfy all of it, so each
robot's QP is feasible; the robots' QPs are independent and solved one after another by Clarabel.

Examples
--------
>>> import numpy as np
>>> from flatpilot.teams.swarm import swarm_problem
>>> from flatpilot.teams.mapf import plan_paths
>>> problem = swarm_problem("swarm", 2)
>>> grid_plan = plan_paths(problem.grid.free, problem.start_cells, problem.goal_cells,
...                        problem.resolution / problem.planning_semi_axes)
>>> corridors = safe_corridors(problem, grid_plan.paths)
>>> polynomials = smooth_team(problem, waypoints_of(problem, grid_plan.paths), corridors,
...                           separating_halfspaces(problem, waypoints_of(problem, grid_plan.paths), corridors))
>>> len(polynomials), polynomials[0].degree
(2, 9)
"""

from __future__ import annotations

from math import comb

import numpy as np
import scipy.sparse as sp

from flatpilot.errors import InfeasibleProblem, SolverError

__all__ = ["DEGREE", "waypoints_of", "safe_corridors", "separating_halfspaces", "smooth_robot", "smooth_team"]

#: Degree of every piece: 2 x 5 control points, so rest at every knot is feasible (C4 pieces).
DEGREE = 9
#: Fraction of the half gap each half-space keeps: below 1 so that the waypoints are strictly
#: inside (an interior-point solver needs an interior); the robot ellipsoid is smaller than the
#: planning one by the margin, which more than covers the 2 % given up.
SLACK = 0.98
#: Clarabel's static regularization, tried in turn while it reports a numerical error (its
#: default first).
REGULARIZATION = (1e-8, 1e-7, 1e-6)
#: Highest derivative continuous at the knots: snap (what SE(3) control feeds forward).
CONTINUITY = 4


def waypoints_of(problem, paths) -> np.ndarray:
    """Waypoints (R, T + 1, 3) (m): cell centres of the grid paths, the exact starts and goals at the ends.

    Parameters
    ----------
    problem : SwarmProblem
        Its grid, starts and goals.
    paths : list of ndarray (T + 1, 3) of int
        Each robot's grid path (cells).
    """
    W = problem.grid.cell_to_world(paths.reshape(-1, 3)).reshape(paths.shape)
    W[:, 0], W[:, -1] = problem.starts, problem.goals
    return W


def safe_corridors(problem, paths) -> np.ndarray:
    """Corridor boxes (R, T, 2, 3) (m): per step, the box of the two cells it joins (lower, upper).

    Parameters
    ----------
    problem : SwarmProblem
        Its grid.
    paths : list of ndarray (T + 1, 3) of int
        Each robot's grid path (cells).
    """
    grid = problem.grid
    low = grid.origin + paths * grid.resolution
    lower = np.minimum(low[:, :-1], low[:, 1:])
    upper = np.maximum(low[:, :-1], low[:, 1:]) + grid.resolution
    return np.stack([lower, upper], axis=2)


def separating_halfspaces(problem, waypoints, corridors) -> list[list[list]]:
    """Half-spaces ``a . p <= b`` keeping each robot's pieces apart from its neighbours'.

    Parameters
    ----------
    problem : SwarmProblem
    waypoints : numpy.ndarray, shape (R, T + 1, 3)
        From :func:`waypoints_of` (m).
    corridors : numpy.ndarray, shape (R, T, 2, 3)
        From :func:`safe_corridors` (m); pairs whose corridors are 2 or more apart (scaled) get
        no half-space.

    Returns
    -------
    list
        ``planes[r][k]``: a list of ``(a (3,), b)`` (1/m, dimensionless) for robot ``r``, step ``k``.
    """
    from flatpilot.teams.separation import segment_closest_points

    e = problem.planning_semi_axes
    R, T = corridors.shape[:2]
    planes = [[[] for _ in range(T)] for _ in range(R)]
    q = waypoints / e
    boxes = corridors / e
    for k in range(T):
        lo, hi = boxes[:, k, 0], boxes[:, k, 1]
        gap = np.maximum(0.0, np.maximum(lo[None] - hi[:, None], lo[:, None] - hi[None]))
        near = np.triu(np.linalg.norm(gap, axis=2) < 2.0, 1)
        i, j = np.nonzero(near)
        if not i.size:
            continue
        ci, cj = segment_closest_points(q[i, k], q[i, k + 1], q[j, k], q[j, k + 1])
        d = np.linalg.norm(cj - ci, axis=1)
        n = (cj - ci) / np.maximum(d, 1e-12)[:, None]
        mid = np.einsum("ij,ij->i", n, (ci + cj) / 2)
        delta = SLACK * np.minimum(1.0, d / 2)
        for a, b, c, nn, dd in zip(i, j, mid, n, delta):
            planes[a][k].append((nn / e, c - dd))
            planes[b][k].append((-nn / e, -(c + dd)))
    return planes


def smooth_robot(waypoints, corridors, planes, step_duration: float):
    """One robot's minimum-snap pieces inside its corridors and half-spaces.

    Parameters
    ----------
    waypoints : numpy.ndarray, shape (T + 1, 3)
        Positions (m) at the knots, at rest at the first and last.
    corridors : numpy.ndarray, shape (T, 2, 3)
        Per step the box (m) its piece must stay in.
    planes : list of list of (numpy.ndarray (3,), float)
        Per step the half-spaces ``a . p <= b`` its piece must stay in.
    step_duration : float
        Seconds per piece.

    Returns
    -------
    flatpilot.trajectory.PiecewisePolynomial
        Degree :data:`DEGREE`, ``cost`` the integrated squared snap (m^2/s^7).

    Raises
    ------
    InfeasibleProblem
        When Clarabel finds the constraints infeasible (waypoints outside their corridors).
    SolverError
        When Clarabel stops for another reason.
    """
    from flatpilot.trajectory import PiecewisePolynomial
    from flatpilot.trajectory.basis import cost_matrix
    from flatpilot.trajectory.kkt import constraint_rows
    from flatpilot.trajectory.problem import waypoint_problem

    W = np.asarray(waypoints, float)
    N, m, n = len(W) - 1, DEGREE + 1, 4
    T = np.full(N, float(step_duration))
    prob = waypoint_problem(W, T)
    Aeq, beq = constraint_rows(prob, DEGREE, CONTINUITY)
    to_monomial = sp.kron(sp.eye(N), sp.csr_matrix(_bernstein_to_monomial(DEGREE)))
    Q = sp.block_diag([T[i] ** (1 - 2 * n) * cost_matrix(n, DEGREE) for i in range(N)])
    H = (to_monomial.T @ Q @ to_monomial)
    weight = 1.0 / max(float(H.diagonal().max()), 1e-300)
    P = sp.kron(sp.eye(3), 2.0 * weight * H, format="csc")                     # x = [axis, piece, control point]
    equality = sp.kron(sp.eye(3), sp.csr_matrix(Aeq) @ to_monomial)
    rows, rhs = [equality], [beq.T.ravel()]
    n_var = 3 * N * m
    eye = sp.eye(n_var, format="csr")
    lower = np.repeat(corridors[:, 0, :].T.reshape(3, N, 1), m, axis=2).ravel()
    upper = np.repeat(corridors[:, 1, :].T.reshape(3, N, 1), m, axis=2).ravel()
    rows += [eye, -eye]
    rhs += [upper, -lower]
    plane_rows, plane_rhs = _plane_rows(planes, N, m)
    if plane_rows is not None:
        rows.append(plane_rows)
        rhs.append(plane_rhs)
    x = _solve(P, rows, rhs, n_var, equality.shape[0])
    beta = x.reshape(3, N, m).transpose(1, 2, 0)
    coefficients = np.einsum("jk,nkd->njd", _bernstein_to_monomial(DEGREE), beta)
    cost = float(sum(coefficients[:, :, d].ravel() @ (Q @ coefficients[:, :, d].ravel()) for d in range(3)))
    return PiecewisePolynomial(T, coefficients, 0.0, cost, n)


def smooth_team(problem, waypoints, corridors, planes) -> list:
    """:func:`smooth_robot` for every robot of ``problem``: a list of PiecewisePolynomial.

    Parameters
    ----------
    problem : SwarmProblem
        Its step duration.
    waypoints : ndarray, shape (R, T + 1, 3)
        From :func:`waypoints_of`.
    corridors : ndarray, shape (R, T, 2, 3)
        From :func:`safe_corridors`.
    planes : list
        Per robot, per step the half-spaces, as :func:`smooth_robot` takes them.
    """
    return [smooth_robot(waypoints[r], corridors[r], planes[r], problem.step_duration) for r in range(len(waypoints))]


def _plane_rows(planes, N, m):
    entries, rhs = [], []
    row = 0
    for k, step in enumerate(planes):
        for a, b in step:
            for j in range(m):
                for d in range(3):
                    if a[d]:
                        entries.append((row, (d * N + k) * m + j, a[d]))
                rhs.append(b)
                row += 1
    if not row:
        return None, None
    r, c, v = zip(*entries)
    return sp.csr_matrix((v, (r, c)), shape=(row, 3 * N * m)), np.array(rhs)


def _solve(P, rows, rhs, n_var, n_equal):
    """Clarabel on the stacked rows; on a numerical failure again with more static regularization."""
    import clarabel

    A = sp.vstack(rows, format="csc")
    b = np.concatenate(rhs)
    cones = [clarabel.ZeroConeT(n_equal), clarabel.NonnegativeConeT(b.size - n_equal)]
    for regularization in REGULARIZATION:
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.static_regularization_constant = regularization
        solution = clarabel.DefaultSolver(sp.triu(P, format="csc"), np.zeros(n_var), A, b, cones, settings).solve()
        status = solution.status
        if status in (clarabel.SolverStatus.PrimalInfeasible, clarabel.SolverStatus.AlmostPrimalInfeasible):
            raise InfeasibleProblem("corridors: no trajectory through the waypoints stays in its corridors and "
                                    "half-spaces")
        if status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
            return np.asarray(solution.x)
    raise SolverError(f"Clarabel stopped with status {status}")


def _bernstein_to_monomial(D) -> np.ndarray:
    """``M`` with monomial coefficients ``c = M b`` of ``sum_j b_j C(D, j) s^j (1 - s)^(D - j)``."""
    M = np.zeros((D + 1, D + 1))
    for j in range(D + 1):
        for k in range(j, D + 1):
            M[k, j] = comb(D, j) * comb(D - j, k - j) * (-1) ** (k - j)
    return M

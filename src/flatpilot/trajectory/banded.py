"""The default O(N) minimum-derivative solver: a banded Cholesky solve of the optimality system.

Its answer is accepted only when it meets the natural conditions of the optimum (an estimate
of its cost excess below :data:`flatpilot.trajectory.certificate.OPTIMALITY_TOLERANCE`); otherwise, or when the Hessian is
numerically not positive definite, :func:`flatpilot.trajectory.stiff.solve_stiff` solves the
optimality conditions in coefficient space instead (strongly mixed durations, where the normal
equations below lose the optimum to rounding); when that answer fails the check too,
:func:`flatpilot.trajectory.extended.solve_extended` eliminates these normal equations in
extended precision. Only a degenerate problem raises.

Unknowns are the free knot derivatives ``q[k, j]`` (``j < n``). Each segment's cost is a quadratic
form ``d_i' H(T_i) d_i`` in the Hermite data of its two knots
(``H_ab = K0_ab T^(1 - 2n + j_a + j_b)``, :func:`flatpilot.trajectory.basis.hermite_cost`), so
the Hessian over the free derivatives, ordered knot by knot, is symmetric positive definite with
half-bandwidth below ``2n``. One compiled call assembles it, factors it (banded Cholesky), solves
for every output at once, and builds the normalized coefficients, the cost (as a sum of squares,
:func:`~flatpilot.trajectory.basis.hermite_cost_factor`) and the exact gradient
of the optimal cost with respect to the durations (envelope theorem: the fixed data do not
depend on ``T``, so ``dJ*/dT_i = d_i' (dH/dT_i) d_i`` at the optimum). Time and memory are linear
in the number of segments. The band storage is scratch memory kept per thread between calls
(at the size of the largest problem solved), so that large solves do not pay for fresh pages
every time.

Examples
--------
>>> from flatpilot.trajectory.problem import waypoint_problem
>>> from flatpilot.trajectory.banded import solve_banded
>>> sol = solve_banded(waypoint_problem([0.0, 1.0], [1.0], order=3))
>>> round(sol.cost, 9)                     # min jerk rest to rest over 1 m in 1 s: 720
720.0
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numba as nb
import numpy as np

from flatpilot.trajectory.basis import hermite_cost, hermite_cost_factor, hermite_inverse
from flatpilot.errors import SolverError
from flatpilot.trajectory.certificate import certified
from flatpilot.trajectory.problem import WaypointProblem
from flatpilot.trajectory.stiff import solve_stiff

__all__ = ["Solution", "solve_banded"]



@dataclass(frozen=True, eq=False)
class Solution:
    """What every minimum-derivative solver returns.

    Attributes
    ----------
    coefficients : numpy.ndarray, shape (N, 2n, dim)
        Normalized-time coefficients (see :mod:`flatpilot.trajectory.polynomial`).
    knots : numpy.ndarray, shape (N + 1, n, dim)
        Knot derivatives ``0 .. n-1`` (fixed and optimized).
    costs : numpy.ndarray, shape (dim,)
        Cost of each output, ``integral (d^n p / dt^n)^2 dt``.
    gradient : numpy.ndarray or None, shape (N,)
        ``d cost / d T_i`` (summed over outputs) when requested.
    """

    coefficients: np.ndarray
    knots: np.ndarray
    costs: np.ndarray
    gradient: np.ndarray | None = None

    @property
    def cost(self) -> float:
        """Total cost over all outputs."""
        return float(self.costs.sum())


def solve_banded(problem: WaypointProblem, gradient: bool = False) -> Solution:
    """Solve ``problem`` in O(N) time and memory.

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
        If even the extended-precision elimination does not settle (a degenerate problem; never
        seen for validated input).
    """
    n = problem.order
    N, dim = problem.n_segments, problem.dim
    coeffs = np.empty((N, 2 * n, dim))
    knots = np.empty((N + 1, n, dim))
    costs = np.zeros(dim)
    grad = np.empty(N) if gradient else np.empty(0)
    unknowns = (N + 1) * n
    status = _solve(problem.durations, problem.fixed, problem.values, hermite_cost(n), hermite_cost_factor(n),
                    hermite_inverse(n), gradient, coeffs, knots, costs, grad,
                    _scratch("band", 2 * n * unknowns, np.float64), _scratch("rhs", unknowns * dim, np.float64),
                    _scratch("index", unknowns, np.int64))
    if status != 0 or not certified(problem, coeffs, knots, costs.sum()):
        try:
            return solve_stiff(problem, gradient)
        except SolverError:       # float64 cannot reach the optimum: solve in extended precision
            from flatpilot.trajectory.extended import solve_extended  # (mpmath: imported only when needed)

            return solve_extended(problem, gradient)
    return Solution(coeffs, knots, costs, grad if gradient else None)


_local = threading.local()


def _scratch(name: str, size: int, dtype) -> np.ndarray:
    """A per-thread 1-D work array of at least ``size`` elements, reused between calls."""
    buf = getattr(_local, name, None)
    if buf is None or buf.size < size:
        buf = np.empty(max(size, 1), dtype=dtype)
        setattr(_local, name, buf)
    return buf


@nb.njit(cache=True, error_model="numpy", inline="always")
def _index(fixed, idx_buf):
    """Free-variable index of each knot derivative (-1 when fixed), count, half-bandwidth."""
    M, n = fixed.shape
    idx = idx_buf[:M * n].reshape((M, n))
    count = 0
    for k in range(M):
        for j in range(n):
            if fixed[k, j]:
                idx[k, j] = -1
            else:
                idx[k, j] = count
                count += 1
    band = 0
    for k in range(M - 1):
        lo, hi = count, -1
        for kk in range(k, k + 2):
            for j in range(n):
                g = idx[kk, j]
                if g >= 0:
                    lo = min(lo, g)
                    hi = max(hi, g)
        band = max(band, hi - lo)
    return idx, count, band


@nb.njit(cache=True, error_model="numpy", inline="always")
def _segment_scale(T, n, pw):
    """``pw[j] = T^j`` for ``j < n``; returns ``T^(1 - 2n)``."""
    pw[0] = 1.0
    for j in range(1, n):
        pw[j] = pw[j - 1] * T
    return T ** (1 - 2 * n)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _assemble(T, fixed, values, K0, idx, count, band, band_buf, rhs_buf):
    M, n = fixed.shape
    dim = values.shape[2]
    L = band_buf[:(band + 1) * count].reshape((band + 1, count))
    b = rhs_buf[:count * dim].reshape((count, dim))
    L[:] = 0.0
    b[:] = 0.0
    pw = np.empty(n)
    m = 2 * n
    for i in range(M - 1):
        pre = _segment_scale(T[i], n, pw)
        for a in range(m):
            ka, ja = i + a // n, a % n
            ga = idx[ka, ja]
            if ga < 0:
                continue
            ha = pre * pw[ja]
            for c in range(m):
                kc, jc = i + c // n, c % n
                gc = idx[kc, jc]
                if gc < 0:
                    h = K0[a, c] * ha * pw[jc]
                    for d in range(dim):
                        b[ga, d] -= h * values[kc, jc, d]
                elif gc <= ga:
                    L[ga - gc, gc] += K0[a, c] * ha * pw[jc]
    return L, b


@nb.njit(cache=True, error_model="numpy", inline="always")
def _cholesky_banded(L, band, b):
    """In-place lower banded Cholesky ``L[r, j] = A[j + r, j]`` with the forward substitution of
    ``b`` (``L y = b``) in the same sweep; returns 0 or 1 + the failing row."""
    count, dim = b.shape
    for j in range(count):
        s = L[0, j]
        for k in range(max(0, j - band), j):
            s -= L[j - k, k] * L[j - k, k]
        if not s > 0.0:
            return j + 1
        djj = np.sqrt(s)
        L[0, j] = djj
        for i in range(j + 1, min(count, j + band + 1)):
            s = L[i - j, j]
            for k in range(max(0, i - band), j):
                s -= L[i - k, k] * L[j - k, k]
            L[i - j, j] = s / djj
        for k in range(max(0, j - band), j):
            l = L[j - k, k]
            for d in range(dim):
                b[j, d] -= l * b[k, d]
        inv = 1.0 / djj
        for d in range(dim):
            b[j, d] *= inv
    return 0


@nb.njit(cache=True, error_model="numpy", inline="always")
def _back_substitute(L, band, b):
    """``L' x = y`` in place."""
    count, dim = b.shape
    for j in range(count - 1, -1, -1):
        for k in range(j + 1, min(count, j + band + 1)):
            l = L[k - j, j]
            for d in range(dim):
                b[j, d] -= l * b[k, d]
        inv = 1.0 / L[0, j]
        for d in range(dim):
            b[j, d] *= inv


@nb.njit(cache=True, error_model="numpy", inline="always")
def _outputs(T, fixed, values, G, Ainv, idx, x, want_grad, coeffs, knots, costs, grad):
    M, n = fixed.shape
    dim = values.shape[2]
    for k in range(M):
        for j in range(n):
            g = idx[k, j]
            for d in range(dim):
                knots[k, j, d] = values[k, j, d] if g < 0 else x[g, d]
    m = 2 * n
    pw = np.empty(n)
    u = np.empty(m)
    for i in range(M - 1):
        pre = _segment_scale(T[i], n, pw)
        gsum = 0.0
        for d in range(dim):
            for a in range(m):
                u[a] = pw[a % n] * knots[i + a // n, a % n, d]
            for r in range(n):                  # the first n rows of A0^-1 are diag(1 / r!)
                coeffs[i, r, d] = Ainv[r, r] * u[r]
            for r in range(n, m):
                s = 0.0
                for a in range(m):
                    s += Ainv[r, a] * u[a]
                coeffs[i, r, d] = s
            sq = 0.0      # |G u|^2, a sum of squares (no cancellation)
            cross = 0.0   # (G u) . (G (j u)) for the duration gradient
            for r in range(n):
                gu = 0.0
                for a in range(m):
                    gu += G[r, a] * u[a]
                sq += gu * gu
                if want_grad:
                    gju = 0.0
                    for a in range(n, m):
                        gju += G[r, a] * (a - n) * u[a]
                    for a in range(1, n):
                        gju += G[r, a] * a * u[a]
                    cross += gu * gju
            costs[d] += pre * sq
            gsum += pre * ((1 - m) * sq + 2.0 * cross)
        if want_grad:
            grad[i] = gsum / T[i]


@nb.njit(cache=True, error_model="numpy")
def _solve(T, fixed, values, K0, G, Ainv, want_grad, coeffs, knots, costs, grad, band_buf, rhs_buf, idx_buf):
    idx, count, band = _index(fixed, idx_buf)
    L, b = _assemble(T, fixed, values, K0, idx, count, band, band_buf, rhs_buf)
    if count > 0:
        status = _cholesky_banded(L, band, b)
        if status != 0:
            return status
        _back_substitute(L, band, b)
    _outputs(T, fixed, values, G, Ainv, idx, b, want_grad, coeffs, knots, costs, grad)
    return 0

"""An independent extended-precision optimum of a waypoint problem (mpmath), for the tests.

The normal equations in the knot derivatives (``H_ab = K0_ab T^(1 - 2n + j_a + j_b)`` with the
exact rational ``K0``) are eliminated without pivoting in ``dps`` decimal digits, the float
inputs taken as exact. Callers check the reference itself by solving at two precisions.
"""

import mpmath as mp

from flatpilot.trajectory.basis import _cost_exact, _hermite_cost_exact


def _mpf(x):
    return mp.mpf(x.numerator) / x.denominator


def exact_cost(prob, dps=150, durations=None):
    """The optimal cost of ``prob`` (an mpmath number, ``dps`` digits), optionally at other
    ``durations`` (a list of mpmath numbers)."""
    with mp.workdps(dps):
        n, N, dim = prob.order, prob.n_segments, prob.dim
        K = [[_mpf(x) for x in row] for row in _hermite_cost_exact(n)]
        T = [mp.mpf(float(t)) for t in prob.durations] if durations is None else durations
        idx = {}
        for k in range(N + 1):
            for j in range(n):
                if not prob.fixed[k, j]:
                    idx[(k, j)] = len(idx)
        A = [dict() for _ in idx]
        b = [[mp.mpf(0)] * dim for _ in idx]
        for i in range(N):
            for a in range(2 * n):
                ka, ja = i + a // n, a % n
                if (ka, ja) not in idx:
                    continue
                ga = idx[(ka, ja)]
                for c in range(2 * n):
                    kc, jc = i + c // n, c % n
                    h = K[a][c] * T[i] ** (1 - 2 * n + ja + jc)
                    if (kc, jc) in idx:
                        A[ga][idx[(kc, jc)]] = A[ga].get(idx[(kc, jc)], 0) + h
                    else:
                        for d in range(dim):
                            b[ga][d] -= h * mp.mpf(float(prob.values[kc, jc, d]))
        for j in range(len(A)):
            for r in [r for r in range(j + 1, len(A)) if j in A[r]]:
                f = A[r][j] / A[j][j]
                for c, v in A[j].items():
                    if c > j:
                        A[r][c] = A[r].get(c, 0) - f * v
                for d in range(dim):
                    b[r][d] -= f * b[j][d]
        x = [[mp.mpf(0)] * dim for _ in A]
        for j in range(len(A) - 1, -1, -1):
            for d in range(dim):
                s = b[j][d] - mp.fsum(v * x[c][d] for c, v in A[j].items() if c > j)
                x[j][d] = s / A[j][j]

        def knot(k, j, d):
            return x[idx[(k, j)]][d] if (k, j) in idx else mp.mpf(float(prob.values[k, j, d]))

        J = mp.mpf(0)
        for i in range(N):
            for d in range(dim):
                u = [knot(i + a // n, a % n, d) * T[i] ** (a % n) for a in range(2 * n)]
                J += T[i] ** (1 - 2 * n) * mp.fsum(u[a] * K[a][c] * u[c] for a in range(2 * n) for c in range(2 * n))
        return J


def cost_of_coefficients(pp, n, dps=60):
    """The exact order-``n`` cost of the float coefficients of a PiecewisePolynomial ``pp``."""
    with mp.workdps(dps):
        m = pp.degree + 1
        Q = [[_mpf(x) for x in row] for row in _cost_exact(n, m - 1)]
        J = mp.mpf(0)
        for i in range(pp.n_segments):
            Ti = mp.mpf(float(pp.durations[i]))
            for d in range(pp.dim):
                c = [mp.mpf(float(v)) for v in pp.coefficients[i, :, d]]
                J += Ti ** (1 - 2 * n) * mp.fsum(c[a] * Q[a][b] * c[b] for a in range(m) for b in range(m))
        return J

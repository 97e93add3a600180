"""Hypothesis properties of the minimum-derivative spline over random waypoints and times."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.trajectory import min_derivative, waypoint_problem
from flatpilot.trajectory.banded import solve_banded
from flatpilot.trajectory.basis import hermite_inverse
from flatpilot.trajectory.polynomial import PiecewisePolynomial

from helpers import continuity_error, position_scale, waypoint_error


@st.composite
def problems(draw):
    n = draw(st.integers(1, 5))
    N = draw(st.integers(1, 12))
    dim = draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    W = rng.uniform(-10, 10, (N + 1, dim))
    T = 10.0 ** rng.uniform(-1, 1, N)
    start = draw(st.sampled_from(["rest", "free"]))
    end = draw(st.sampled_from(["rest", "free"]))
    if N + 1 < n:                                      # free ends need enough waypoints
        start = "rest"
    return n, W, T, start, end, rng


@settings(max_examples=60)
@given(problems())
def test_waypoints_continuity_and_boundary_conditions(case):
    n, W, T, start, end, _ = case
    pp = min_derivative(W, T, order=n, start=start, end=end)
    tol = 1e-9 if n <= 4 else 1e-7       # degree 9 carries ~1e-9 relative rounding in its coefficients
    assert pp.degree == 2 * n - 1
    assert waypoint_error(pp, W) < 1e-10
    for j in range(2 * n - 1):                          # continuity up to 2n - 2
        assert continuity_error(pp, j) < tol, j
    P = position_scale(pp)
    for t_end, spec, T_end in ((0.0, start, T[0]), (pp.duration, end, T[-1])):
        for j in range(1, n):
            k = j if spec == "rest" else 2 * n - 1 - j   # given derivative j = 0, or natural condition
            assert np.abs(pp.evaluate([t_end], k)).max() < tol * P / T_end**k, (spec, k)


@settings(max_examples=40)
@given(problems())
def test_no_perturbation_of_free_derivatives_lowers_the_cost(case):
    n, W, T, start, end, rng = case
    prob = waypoint_problem(W, T, order=n, start=start, end=end)
    sol = solve_banded(prob)
    if prob.fixed.all():
        return
    d = sol.knots
    J0 = _quadrature_cost(d, T, n)
    assert abs(J0 - sol.cost) <= 1e-8 * sol.cost + 1e-12 * position_scale_of(d)
    mask = ~prob.fixed
    for _ in range(5):
        delta = np.zeros_like(d)
        size = np.abs(d[mask]).max() * 10.0 ** rng.uniform(-3, 0)
        delta[mask] = rng.normal(size=(int(mask.sum()), prob.dim)) * size
        assert _quadrature_cost(d + delta, T, n) >= J0 * (1 - 1e-9)   # never lower, up to rounding


def position_scale_of(knots):
    return float(np.abs(knots[:, 0]).max()) ** 2


def _quadrature_cost(knots, T, n):
    """Integral of the squared n-th derivative of the Hermite segments, by Gauss-Legendre (exact)."""
    scale = T[:, None] ** np.arange(n)[None, :]
    u = np.concatenate([knots[:-1] * scale[..., None], knots[1:] * scale[..., None]], axis=1)
    c = np.einsum("ra,iad->ird", hermite_inverse(n), u)
    pp = PiecewisePolynomial(T, c)
    x, w = np.polynomial.legendre.leggauss(n + 1)
    s = 0.5 * (x + 1)
    i = np.repeat(np.arange(T.size), s.size)
    vals = pp.evaluate_segments(i, np.tile(s, T.size), n).reshape(T.size, s.size, -1)
    return float(np.einsum("q,iqd,i->", 0.5 * w, vals**2, T))

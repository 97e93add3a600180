"""Hypothesis properties of the minimum-derivative spline over random waypoints and times."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.trajectory import min_derivative, waypoint_problem
from flatpilot.trajectory.banded import solve_banded
from flatpilot.trajectory.basis import _hermite_cost_exact

from traj_helpers import continuity_error, position_scale, waypoint_error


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
    J0 = _exact_cost(d, T, n)
    assert float(J0) == pytest.approx(sol.cost, rel=1e-12)
    mask = ~prob.fixed
    for _ in range(5):
        delta = np.zeros_like(d)
        size = np.abs(d[mask]).max() * 10.0 ** rng.uniform(-3, 0)
        delta[mask] = rng.normal(size=(int(mask.sum()), prob.dim)) * size
        assert _exact_cost(d + delta, T, n) >= J0                   # never lower


def _exact_cost(knots, T, n):
    """The cost of the Hermite segments through ``knots``, in exact rational arithmetic."""
    K = _hermite_cost_exact(n)
    total = Fraction(0)
    for i, Ti in enumerate(T):
        Ti = Fraction(float(Ti))
        for d in range(knots.shape[2]):
            u = [Fraction(float(knots[i + a // n, a % n, d])) * Ti ** (a % n) for a in range(2 * n)]
            total += Ti ** (1 - 2 * n) * sum(u[a] * K[a][c] * u[c] for a in range(2 * n) for c in range(2 * n))
    return total

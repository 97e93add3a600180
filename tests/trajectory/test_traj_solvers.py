"""The three solvers agree; special cases against independent implementations; robustness in scale."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from flatpilot.trajectory import min_derivative, waypoint_problem
from flatpilot.trajectory.banded import solve_banded
from flatpilot.trajectory.kkt import solve_kkt
from flatpilot.trajectory.unconstrained import solve_unconstrained

from traj_helpers import continuity_error, random_problem, waypoint_error


def _scaled_difference(a, b):
    """Max coefficient difference relative to the largest coefficient (normalized basis: all O(range))."""
    return np.abs(a.coefficients - b.coefficients).max() / np.abs(a.coefficients).max()


CASES = [  # (segments, order, start, end, interior fixed?)
    (2, 4, "rest", "rest", False),
    (3, 3, "free", "rest", False),
    (5, 2, "free", "free", False),
    (7, 4, "free", "free", True),
    (12, 5, "rest", "free", True),
    (30, 4, "rest", "rest", True),
    (60, 3, "free", "free", False),
    (200, 4, "rest", "rest", False),
]


@pytest.mark.parametrize("N,n,start,end,interior", CASES)
def test_three_solvers_agree(N, n, start, end, interior):
    rng = np.random.default_rng(N * 10 + n)
    W, T = random_problem(rng, N, dim=4)
    fixed = {(N // 2, 1): rng.normal(size=4)} if interior else None
    prob = waypoint_problem(W, T, order=n, start=start, end=end, fixed=fixed)
    a, b, c = solve_banded(prob), solve_kkt(prob), solve_unconstrained(prob)
    assert b.cost == pytest.approx(a.cost, rel=1e-9)
    assert c.cost == pytest.approx(a.cost, rel=1e-9)
    np.testing.assert_allclose(b.costs, a.costs, rtol=1e-9)
    assert _scaled_difference(a, b) < 1e-7
    assert _scaled_difference(a, c) < 1e-7
    np.testing.assert_allclose(b.knots, a.knots, atol=1e-7 * np.abs(a.knots).max())


def test_order_two_clamped_is_scipy_cubic_spline():
    rng = np.random.default_rng(7)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 2.0, 9))])
    W = rng.normal(size=(10, 2))
    pp = min_derivative(W, times=t, order=2)
    cs = CubicSpline(t, W, bc_type="clamped")
    tt = np.linspace(t[0], t[-1], 333)
    for j in range(3):
        np.testing.assert_allclose(pp.evaluate(tt, j), cs(tt, j), atol=1e-10 * 10**j)


def test_order_two_natural_is_scipy_natural_spline():
    rng = np.random.default_rng(8)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 2.0, 6))])
    W = rng.normal(size=7)
    pp = min_derivative(W, times=t, order=2, start="free", end="free")
    tt = np.linspace(t[0], t[-1], 101)
    np.testing.assert_allclose(pp.evaluate(tt)[:, 0], CubicSpline(t, W, bc_type="natural")(tt), atol=1e-10)


def test_order_one_is_linear_interpolation():
    t = np.array([0.0, 1.0, 1.5, 4.0])
    W = np.array([0.0, 2.0, -1.0, 3.0])
    tt = np.linspace(0, 4, 77)
    np.testing.assert_allclose(min_derivative(W, times=t, order=1).evaluate(tt)[:, 0], np.interp(tt, t, W), atol=1e-12)


@pytest.mark.parametrize("T_scale", [1e-2, 1e-1, 1.0, 1e2, 1e3])
def test_duration_scale_keeps_errors_tiny(T_scale):
    rng = np.random.default_rng(11)
    W, T = random_problem(rng, 300, t_range=(0.5, 2.0))
    pp = min_derivative(W, T * T_scale, order=4)
    assert waypoint_error(pp, W) < 1e-12
    for j in range(7):
        assert continuity_error(pp, j) < 1e-9, j


def test_graded_durations_from_1e_2_to_1e3_in_one_problem():
    rng = np.random.default_rng(12)
    W, _ = random_problem(rng, 200)
    T = np.sort(10.0 ** rng.uniform(-2, 3, 200))
    pp = min_derivative(W, T, order=4)
    assert waypoint_error(pp, W) < 1e-12
    for j in range(7):
        assert continuity_error(pp, j) < 1e-9, j


def test_long_problem_is_linear_and_accurate():
    rng = np.random.default_rng(13)
    W, T = random_problem(rng, 20_000)
    pp = min_derivative(W, T)
    assert waypoint_error(pp, W) < 1e-12
    assert max(continuity_error(pp, j) for j in range(7)) < 1e-9


def test_fixed_interior_derivative_is_held():
    W = np.array([[0.0, 0], [1, 1], [2, 0], [3, 1]])
    v_gate = np.array([2.0, 0.0])
    pp = min_derivative(W, [1.0, 1.0, 1.0], fixed={(1, 1): v_gate})
    np.testing.assert_allclose(pp.evaluate([1.0], 1)[0], v_gate, atol=1e-12)
    free = min_derivative(W, [1.0, 1.0, 1.0])
    assert pp.cost > free.cost


def test_given_end_derivatives_and_free_rest():
    W = np.array([0.0, 1.0, -0.5, 2.0, 0.3])
    T = [1.0, 2.0, 0.5, 1.5]
    pp = min_derivative(W, T, order=4, start=np.array([[1.0]]), end="free")
    assert pp.evaluate([0.0], 1)[0, 0] == pytest.approx(1.0, abs=1e-12)
    scale = {j: np.abs(pp.evaluate(np.linspace(0, 5, 200), j)).max() for j in range(4, 7)}
    # free end: natural conditions, derivatives n .. 2n-2 vanish at the end
    for j in range(4, 7):
        assert abs(pp.evaluate([5.0], j)[0, 0]) < 1e-9 * scale[j]
    # start: velocity given, acceleration and jerk free -> derivatives 4 and 5 vanish there
    for j in range(4, 6):
        assert abs(pp.evaluate([0.0], j)[0, 0]) < 1e-9 * scale[j]


def test_solver_choice_is_validated():
    with pytest.raises(ValueError, match="solver"):
        min_derivative([0.0, 1.0], [1.0], solver="magic")

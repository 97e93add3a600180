"""The default solver at orders 5 and 6 with durations log-uniform over 1e-4..1e3 s, where float64
eliminations fail, against the independent 150-digit solver of ``mp_reference``.

Each case below raised ``SolverError`` (or, for seed 43, returned a cost 1.3e-8 / 7.4e-8 above
the optimum) before the extended-precision stage; the problems themselves are well conditioned
(their optimal cost moves by under 10 rounding units when every waypoint and duration is
perturbed by one), so the answer is a definite number that the solver must return.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flatpilot.trajectory import cost_and_gradient, min_derivative, waypoint_problem
from flatpilot.trajectory.certificate import _numerically_zero_cost
from flatpilot.trajectory.extended import solve_extended

from mp_reference import exact_cost
from test_traj_mixed_durations import assert_optimal, exact_gradient
from traj_helpers import continuity_error, waypoint_error


def log_uniform_case(seed, order, n_segments, ends):
    rng = np.random.default_rng(seed)
    W = rng.uniform(-10, 10, (n_segments + 1, 3))
    T = 10.0 ** rng.uniform(-4, 3, n_segments)
    return W, T, dict(order=order, start=ends, end=ends)


@pytest.mark.parametrize("seed,order,n_segments,ends", [
    (32, 5, 5, "free"),       # last segment 1.2e-4 s after 216 s: SolverError
    (29, 5, 10, "free"),      # SolverError
    (27, 6, 10, "free"),      # neighbour ratios up to 8e6: SolverError
    (43, 5, 20, "rest"),      # accepted fast answer 1.3e-8 above the optimum
    (43, 6, 20, "rest"),      # 7.4e-8 above
])
def test_log_uniform_durations_at_orders_5_and_6(seed, order, n_segments, ends):
    W, T, kwargs = log_uniform_case(seed, order, n_segments, ends)
    assert_optimal(W, T, **kwargs)


def test_extended_precision_agrees_with_the_reference_where_floats_suffice():
    # a mixed problem the float64 stages solve: the extended stage gives the same optimum
    W, T, kwargs = log_uniform_case(3, 4, 6, "rest")
    prob = waypoint_problem(W, T, **kwargs)
    sol = solve_extended(prob)
    assert sol.cost == pytest.approx(float(exact_cost(prob)), rel=1e-14)
    assert sol.cost == pytest.approx(min_derivative(W, T, **kwargs).cost, rel=1e-8)


def test_six_waypoints_at_order_6_with_free_ends_lie_on_one_quintic():
    # the optimum costs 0 (the interpolating quintic); durations 1.4e-4 .. 618 s
    W, T, kwargs = log_uniform_case(61, 6, 5, "free")
    pp = min_derivative(W, T, **kwargs)
    assert _numerically_zero_cost(pp.coefficients, 6)
    assert waypoint_error(pp, W) < 1e-9


def test_gradient_where_only_extended_precision_reaches_the_optimum():
    W, T, kwargs = log_uniform_case(32, 5, 5, "free")
    prob = waypoint_problem(W, T, **kwargs)
    J, g = cost_and_gradient(prob)
    fd = np.array([float(exact_gradient(prob, i)) for i in range(T.size)])
    assert np.abs(g - fd).max() < 1e-6 * np.abs(fd).max()
    assert J == pytest.approx(float(exact_cost(prob)), rel=1e-8)


def test_the_extended_precision_answer_is_continuous_to_derivative_2n_minus_2():
    # the order-5 optimum is C^8; measured against the trajectory's own extent (it overshoots to
    # 1e8 m on the 579 s segment, and its float coefficients carry rounding of that size)
    W, T, kwargs = log_uniform_case(29, 5, 10, "free")
    pp = min_derivative(W, T, **kwargs)
    assert max(continuity_error(pp, j) for j in range(9)) < 1e-12


@st.composite
def high_order_log_uniform(draw):
    order = draw(st.integers(5, 6))
    N = draw(st.integers(order, 8))              # more waypoints than a polynomial of degree < n fits
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    W = rng.uniform(-10, 10, (N + 1, draw(st.integers(1, 2))))
    T = 10.0 ** rng.uniform(-4, 3, N)
    fixed = None
    if draw(st.booleans()):
        fixed = {(int(rng.integers(1, N)), int(rng.integers(1, order))): rng.normal(size=W.shape[1])}
    ends = draw(st.sampled_from(["free", "rest"]))
    return W, T, dict(order=order, start=ends, end=draw(st.sampled_from(["free", "rest"])), fixed=fixed)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(high_order_log_uniform())
def test_orders_5_and_6_with_log_uniform_durations_are_optimal(case):
    W, T, kwargs = case
    assert_optimal(W, T, **kwargs)


@pytest.mark.parametrize("seed,order,ends", [(4, 5, "free"), (1, 6, "rest")])
def test_gradient_with_log_uniform_durations(seed, order, ends):
    # answered by the coefficient-space stage: its gradient from the coefficients
    W, T, kwargs = log_uniform_case(seed, order, 7, ends)
    prob = waypoint_problem(W, T, **kwargs)
    _, g = cost_and_gradient(prob)
    fd = np.array([float(exact_gradient(prob, i)) for i in range(T.size)])
    assert np.abs(g - fd).max() < 1e-6 * np.abs(fd).max()

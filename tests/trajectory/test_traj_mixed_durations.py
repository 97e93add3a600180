"""The default solver's optimum against an independent 150-digit solver, durations mixed 1e-4..1e3 s.

Each reproduction of a failure seen with strongly mixed durations, then hypothesis over orders,
boundary conditions and durations. "Cost" is checked twice: the cost the solver reports and the
exact integral of the float coefficients it returns (so the trajectory itself is optimal, not
only the number).
"""

import mpmath as mp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flatpilot.errors import InvalidInput
from flatpilot.trajectory import cost_and_gradient, min_derivative, optimize_durations, waypoint_problem
from flatpilot.trajectory.timing import trapezoidal_durations

from mp_reference import cost_of_coefficients, exact_cost
from traj_helpers import waypoint_error


def assert_optimal(W, T, rtol=1e-8, **kwargs):
    """The default solver's trajectory is the optimum to ``rtol`` and meets the waypoints to 1e-9
    of its extent."""
    prob = waypoint_problem(W, T, **kwargs)
    J = exact_cost(prob)
    assert abs(exact_cost(prob, dps=100) / J - 1) < 1e-30          # the reference is converged
    pp = min_derivative(W, T, **kwargs)
    assert abs(pp.cost / float(J) - 1) < rtol
    assert float(abs(cost_of_coefficients(pp, prob.order) / J - 1)) < rtol
    # relative to the larger of the waypoint span and the trajectory's own extent: a 10 m step in
    # 1e-4 s makes the optimum overshoot by kilometres on the next segment, and its coefficients
    # carry rounding of that size
    assert waypoint_error(pp, W) < 1e-9
    return pp, J


def seed3_case(short):
    rng = np.random.default_rng(3)
    W = rng.uniform(-10, 10, (8, 3))
    T = rng.uniform(0.5, 1.5, 7)
    T[3] = short
    return W, T


def test_one_short_segment_between_long_ones_gives_the_optimum():
    W, T = seed3_case(1e-4)                # the banded normal equations gave 30.3 times the optimum
    assert_optimal(W, T)


@pytest.mark.parametrize("order,short", [(4, 1e-5), (5, 1e-4), (5, 1e-3)])
def test_short_segment_at_higher_orders(order, short):
    W, T = seed3_case(short)               # SolverError (1e-5, 1e-4) or 9.5e5 times the optimum (1e-3)
    assert_optimal(W, T, order=order)


def nearly_repeated_waypoint():
    rng = np.random.default_rng(21)
    W = rng.uniform(0.0, 10.0, (6, 3))
    W = np.insert(W, 3, W[2] + np.array([1e-6, 0.0, 0.0]), axis=0)     # 1e-6 m after waypoint 2
    return W, trapezoidal_durations(W, v_max=2.0, a_max=2.0)


def test_waypoint_a_micrometre_from_the_previous_one():
    W, T = nearly_repeated_waypoint()
    assert T.min() < 2e-3 < 1.0 < T.max()
    pp, J = assert_optimal(W, T)
    assert pp.continuity() == 6            # the optimum of order 4 is C^6
    tt = np.linspace(0.0, pp.duration, 20001)
    # the peak speed of the optimum, not the overshoot of a wrong answer: every segment of the
    # optimum is slower than the same path with the micrometre step removed plus its time
    W2 = np.delete(W, 3, axis=0)
    T2 = np.delete(T, 3)
    T2[2] += T[3]
    ref = min_derivative(W2, T2)
    assert np.linalg.norm(pp.evaluate(tt, 1), axis=1).max() < 1.05 * np.linalg.norm(ref.evaluate(tt, 1), axis=1).max()


def test_free_ends_with_log_uniform_durations_order_5():
    rng = np.random.default_rng(0)
    W = rng.uniform(-10, 10, (21, 3))
    T = 10.0 ** rng.uniform(-2, 3, 20)     # the banded solver refused, the unconstrained one leaked LinAlgError
    assert_optimal(W, T, order=5, start="free", end="free")


def test_durations_that_cannot_be_represented_are_bad_input():
    with pytest.raises(InvalidInput, match=r"durations\[1\]"):
        min_derivative([[0.0], [1.0], [2.0]], [1.0, 1e-300])
    with pytest.raises(InvalidInput, match="durations"):
        min_derivative([[0.0], [1.0], [2.0]], [1.0, 1e300], order=2)


def exact_gradient(prob, i, rel=1e-25):
    """Central difference of the 150-digit optimum in duration ``i`` (truncation error ~ rel^2)."""
    with mp.workdps(150):
        T = [mp.mpf(float(t)) for t in prob.durations]
        h = T[i] * rel
        up, down = list(T), list(T)
        up[i] += h
        down[i] -= h
        return (exact_cost(prob, durations=up) - exact_cost(prob, durations=down)) / (2 * h)


@pytest.mark.parametrize("case", ["seed3", "micrometre"])
def test_gradient_matches_differences_of_the_exact_cost(case):
    if case == "seed3":
        W, T = seed3_case(1e-4)
    else:
        W, T = nearly_repeated_waypoint()
    prob = waypoint_problem(W, T)
    J, g = cost_and_gradient(prob)
    fd = np.array([float(exact_gradient(prob, i)) for i in range(T.size)])
    assert np.abs(g - fd).max() < 1e-6 * np.abs(fd).max()
    assert J == pytest.approx(float(exact_cost(prob)), rel=1e-8)


def test_optimize_durations_reports_the_objective_of_its_durations():
    W, T = nearly_repeated_waypoint()
    res = optimize_durations(W, T, time_weight=10.0, max_iterations=30)
    prob = waypoint_problem(W, res.durations)
    assert res.objective == pytest.approx(float(exact_cost(prob)) + 10.0 * res.durations.sum(), rel=1e-8)


@pytest.mark.parametrize("ratio", [0.5, 1.0])
def test_optimize_durations_refuses_inverted_bounds(ratio):
    with pytest.raises(InvalidInput, match="max_ratio"):
        optimize_durations([[0.0], [1.0], [2.0]], [1.0, 1.0], time_weight=1.0, max_ratio=ratio)


@st.composite
def mixed_problems(draw):
    n = draw(st.integers(1, 6))
    N = draw(st.integers(1, 9))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    dim = draw(st.integers(1, 2))
    W = rng.uniform(-10, 10, (N + 1, dim))
    T = rng.uniform(0.5, 1.5, N)                                   # one 1e-4 s segment among 1 s ones,
    T[rng.integers(N)] = 1e-4                                      # or log-uniform over the whole range:
    log_uniform = draw(st.booleans())
    if log_uniform:
        T = 10.0 ** rng.uniform(-4, 3, N)
    start = draw(st.sampled_from(["rest", "free"]))
    end = draw(st.sampled_from(["rest", "free"]))
    if N + 1 < n + 1:
        start = "rest"
    fixed = None
    if N >= 2 and n >= 2 and draw(st.booleans()):
        fixed = {(int(rng.integers(1, N)), int(rng.integers(1, n))): rng.normal(size=dim)}
    return W, T, dict(order=n, start=start, end=end, fixed=fixed), log_uniform


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mixed_problems())
def test_default_solver_is_the_optimum_for_mixed_durations(case):
    W, T, kwargs, _ = case
    assert_optimal(W, T, **kwargs)


def test_hundred_thousand_segments_with_short_ones_is_optimal_and_linear():
    rng = np.random.default_rng(5)
    N = 100_000
    W = rng.uniform(-5, 5, (N + 1, 3))
    T = rng.uniform(0.5, 2.0, N)
    T[rng.choice(N, 50, replace=False)] = 1e-4
    pp = min_derivative(W, T)
    assert waypoint_error(pp, W) < 1e-9
    # optimality: the spline is C^(2n-2) where nothing is given (relative jump of derivatives 4..6)
    assert pp.continuity(rtol=1e-6) == 6


def test_continuity_sees_the_jumps_of_a_wrong_answer_next_to_a_short_segment():
    # the dense normal equations in knot derivatives (the unconstrained reference) lose the
    # neighbours to rounding here: 120 times the optimum, derivatives 4..6 jump at the short
    # segment's knots by 1e-4 of their size; continuity() must not call that C^6
    import warnings

    from flatpilot.trajectory import PiecewisePolynomial
    from flatpilot.trajectory.unconstrained import solve_unconstrained

    W, T = seed3_case(1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        wrong = solve_unconstrained(waypoint_problem(W, T))
    assert wrong.cost > 10 * min_derivative(W, T).cost
    assert PiecewisePolynomial(T, wrong.coefficients).continuity() < 4
    assert min_derivative(W, T).continuity() == 6

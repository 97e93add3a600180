"""Time allocation: the analytic duration gradient, optimizers, trapezoidal profile, time scaling."""

import numpy as np
import pytest

from flatpilot.errors import InfeasibleProblem
from flatpilot.trajectory import (
    cost_and_gradient,
    feasibility,
    min_derivative,
    min_snap_trajectory,
    optimize_durations,
    redistribute_durations,
    scale_to_limits,
    trapezoidal_durations,
    waypoint_problem,
)
from flatpilot.vehicles import preset

from traj_helpers import random_problem


@pytest.mark.parametrize("n,start,end,fixed", [(4, "rest", "rest", False), (3, "free", "rest", True),
                                               (2, "free", "free", False), (5, "rest", "free", False)])
def test_duration_gradient_matches_finite_differences(n, start, end, fixed):
    rng = np.random.default_rng(n)
    W, T = random_problem(rng, 8)
    prob = waypoint_problem(W, T, order=n, start=start, end=end,
                            fixed={(3, 1): [0.5, -1.0, 0.2]} if fixed else None)
    _, g = cost_and_gradient(prob)
    fd = np.empty_like(T)
    for i in range(T.size):
        h = 1e-4 * T[i]
        # fourth-order central difference
        J = [cost_and_gradient(prob, T + k * h * np.eye(T.size)[i])[0] for k in (-2, -1, 1, 2)]
        fd[i] = (J[0] - 8 * J[1] + 8 * J[2] - J[3]) / (12 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-6)


def test_gradient_of_uniform_scaling_is_euler_homogeneity():
    # J(a T) = a^(1 - 2n) J(T)  =>  sum_i T_i dJ/dT_i = (1 - 2n) J
    rng = np.random.default_rng(5)
    W, T = random_problem(rng, 30)
    J, g = cost_and_gradient(waypoint_problem(W, T, order=4))
    assert g @ T == pytest.approx(-7 * J, rel=1e-10)


def test_optimized_durations_are_stationary_and_better():
    rng = np.random.default_rng(2)
    W, _ = random_problem(rng, 20)
    T0 = trapezoidal_durations(W, v_max=2.0, a_max=2.0)
    c = 50.0
    res = optimize_durations(W, T0, time_weight=c)
    assert res.converged
    J0 = cost_and_gradient(waypoint_problem(W, T0))[0] + c * T0.sum()
    assert res.objective < J0
    J, g = cost_and_gradient(waypoint_problem(W, res.durations))
    assert res.objective == pytest.approx(J + c * res.durations.sum(), rel=1e-12)
    # stationarity in log-durations: T_i (dJ/dT_i + c) ~ 0 relative to the terms
    np.testing.assert_allclose(res.durations * (g + c), 0.0, atol=1e-5 * c * res.durations.max())
    assert res.trajectory.cost == pytest.approx(J, rel=1e-12)


def test_larger_time_weight_gives_faster_trajectory():
    W = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 1]])
    slow = optimize_durations(W, np.ones(3), time_weight=1.0).durations.sum()
    fast = optimize_durations(W, np.ones(3), time_weight=100.0).durations.sum()
    assert fast < slow
    # minimizing a T^-7 + c T: the total scales as c^(-1/8) for a fixed shape
    assert slow / fast == pytest.approx(100 ** 0.125, rel=1e-3)


def test_redistribution_keeps_total_and_lowers_cost():
    rng = np.random.default_rng(4)
    W, T = random_problem(rng, 10)
    res = redistribute_durations(W, 12.0, durations=T)
    assert res.durations.sum() == pytest.approx(12.0, rel=1e-12)
    uniform = cost_and_gradient(waypoint_problem(W, T * 12.0 / T.sum()))[0]
    assert res.objective < uniform
    _, g = cost_and_gradient(waypoint_problem(W, res.durations))
    # Lagrange condition: the gradient is equal on every segment
    np.testing.assert_allclose(g, g.mean(), rtol=1e-4)
    default = redistribute_durations(W, 12.0)                   # initial split from segment lengths
    assert default.objective == pytest.approx(res.objective, rel=1e-6)


def test_trapezoidal_closed_form():
    W = np.array([[0.0], [10.0], [10.5]])
    T = trapezoidal_durations(W, v_max=2.0, a_max=1.0)
    assert T[0] == pytest.approx(10 / 2 + 2 / 1)             # cruise reached
    assert T[1] == pytest.approx(2 * np.sqrt(0.5 / 1.0))     # triangular
    with pytest.raises(ValueError, match="repeats"):
        trapezoidal_durations([[0.0], [0.0]], 1.0, 1.0)
    assert trapezoidal_durations([[0.0], [0.0]], 1.0, 1.0, min_duration=0.5).tolist() == [0.5]


def test_scale_to_limits_finds_the_boundary():
    params = preset("hector")
    W = np.array([[0.0, 0, 1], [2, 0, 1.5], [2, 2, 1], [0, 2, 2]])
    traj = min_snap_trajectory(W, [0.6, 0.6, 0.6])
    assert not feasibility(traj, params)
    scaled, factor = scale_to_limits(traj, params, max_body_rate=3.0, rtol=1e-4)
    assert factor > 1
    assert feasibility(scaled, params, max_body_rate=3.0, dt=0.01 * factor)
    # a little faster breaks a limit
    assert not feasibility(traj.scaled(factor * 0.99), params, max_body_rate=3.0, dt=0.01 * factor)
    # a slow trajectory is sped up
    sped, f2 = scale_to_limits(traj.scaled(10.0), params, max_body_rate=3.0, rtol=1e-4)
    assert f2 < 1 and sped.duration == pytest.approx(scaled.duration, rel=1e-3)


def test_scale_to_limits_infeasible_when_hover_is():
    params = preset("hector")
    traj = min_snap_trajectory([[0, 0, 0], [1, 0, 0]], [1.0])
    with pytest.raises(InfeasibleProblem):
        scale_to_limits(traj, params.replace(rotor_thrust_min=4.0))   # hover needs 3.6 N per rotor


def test_scaled_polynomial_is_the_same_path():
    pp = min_derivative([[0.0, 1], [1, 2], [3, 0]], [1.0, 2.0])
    slow = pp.scaled(2.5)
    t = np.linspace(0, 3, 31)
    np.testing.assert_allclose(slow.evaluate(2.5 * t), pp.evaluate(t), atol=1e-12)
    np.testing.assert_allclose(slow.evaluate(2.5 * t, 2), pp.evaluate(t, 2) / 2.5**2, atol=1e-12)
    assert slow.cost == pytest.approx(pp.cost * 2.5**-7, rel=1e-12)


def test_own_lbfgs_matches_scipy_on_the_same_objective():
    import scipy.optimize

    rng = np.random.default_rng(9)
    W, T0 = random_problem(rng, 12)
    c = 20.0
    prob = waypoint_problem(W, T0)

    def fun(tau):
        T = np.exp(tau)
        J, g = cost_and_gradient(prob, T)
        return J + c * T.sum(), (g + c) * T

    ref = scipy.optimize.minimize(fun, np.log(T0), jac=True, method="BFGS", options={"gtol": 1e-9})
    res = optimize_durations(W, T0, time_weight=c)
    np.testing.assert_allclose(res.durations, np.exp(ref.x), rtol=1e-4)
    assert res.objective == pytest.approx(ref.fun, rel=1e-9)

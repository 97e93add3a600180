"""Basis-function trajectories (A a = b) and time scaling (seed 002)."""

import numpy as np
import pytest

from flatpilot.errors import InfeasibleProblem, InvalidInput
from flatpilot.trajectory.planar_basis import (
    BasisTrajectory, BezierBasis, BSplineBasis, Condition, PolynomialBasis, fit_basis_trajectory, solve_conditions,
)
from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling, minimum_duration

BASES = [PolynomialBasis(5), BezierBasis(5, 2.0), BSplineBasis(size=7, duration=2.0, degree=4)]


@pytest.mark.parametrize("basis", BASES, ids=lambda b: type(b).__name__)
@pytest.mark.parametrize("order", [1, 2, 3])
def test_basis_derivatives_match_finite_differences(basis, order):
    t, h = np.linspace(0.1, 1.9, 13), 1e-5
    numeric = (basis.evaluate(t + h, order - 1) - basis.evaluate(t - h, order - 1)) / (2 * h)
    np.testing.assert_allclose(basis.evaluate(t, order), numeric, atol=1e-5 * max(1.0, np.abs(numeric).max()))


def test_bezier_curve_interpolates_its_end_control_points():
    basis = BezierBasis(4, 3.0)
    ends = basis.evaluate(np.array([0.0, 3.0]))
    np.testing.assert_allclose(ends, [[1, 0, 0, 0, 0], [0, 0, 0, 0, 1]], atol=1e-15)


@pytest.mark.parametrize("basis", BASES, ids=lambda b: type(b).__name__)
def test_fitted_trajectory_meets_its_conditions(basis):
    conditions = [Condition(0, 0, 0.0, 1.0), Condition(0, 1, 0.0, 0.0), Condition(0, 2, 0.0, 0.0),
                  Condition(0, 0, 2.0, -1.0), Condition(0, 1, 2.0, 0.5), Condition(0, 2, 2.0, 0.0)]
    if basis.size > len(conditions):
        with pytest.raises(InvalidInput, match="rank deficient"):
            fit_basis_trajectory(basis, conditions, 2.0)
        traj = fit_basis_trajectory(basis, conditions, 2.0, minimum_norm=True)
        assert not traj.solution.unique
    else:
        traj = fit_basis_trajectory(basis, conditions, 2.0)
        assert traj.solution.unique and traj.solution.method == "solve"
    for c in conditions:
        assert traj.evaluate([c.time], c.order)[0, c.output] == pytest.approx(c.value, abs=1e-10)


def test_square_full_rank_is_solved_exactly():
    A = np.array([[2.0, 1.0], [1.0, 3.0]])
    sol = solve_conditions(A, [3.0, 5.0])
    np.testing.assert_allclose(sol.coefficients, np.linalg.solve(A, [3.0, 5.0]))
    assert (sol.method, sol.rank, sol.exact, sol.unique) == ("solve", 2, True, True)


def test_consistent_overdetermined_system_is_accepted():
    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    sol = solve_conditions(A, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(sol.coefficients, [1.0, 2.0])
    assert sol.method == "lstsq" and sol.exact and sol.unique


def test_inconsistent_system_is_reported_then_fit_on_request():
    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    with pytest.raises(InfeasibleProblem, match="inconsistent"):
        solve_conditions(A, [1.0, 2.0, 4.0])
    sol = solve_conditions(A, [1.0, 2.0, 4.0], least_squares=True)
    np.testing.assert_allclose(sol.coefficients, np.linalg.lstsq(A, [1.0, 2.0, 4.0], rcond=None)[0])
    assert not sol.exact and sol.residual > 0.5


def test_notes_singular_matrix_gives_the_pseudo_inverse_on_request():
    """Seed 002's 4 x 4 matrix has two pairs of equal rows: rank 2, solved with A^+ b when allowed."""
    T = 2.0
    row0, rowT = [1.0, 0.0, 0.0, 0.0], [1.0, T, T**2, T**3]
    A = np.array([row0, row0, rowT, rowT])
    b = np.array([1.0, 1.0, 3.0, 3.0])
    with pytest.raises(InvalidInput, match="rank deficient: rank 2 < 4"):
        solve_conditions(A, b)
    sol = solve_conditions(A, b, minimum_norm=True)
    np.testing.assert_allclose(sol.coefficients, np.linalg.pinv(A) @ b, atol=1e-12)
    assert sol.rank == 2 and sol.exact and not sol.unique
    with pytest.raises(InfeasibleProblem, match="inconsistent"):
        solve_conditions(A, [1.0, 2.0, 3.0, 3.0], minimum_norm=True)    # x(0) and y(0) in one row


def test_condition_outside_the_interval_is_rejected():
    with pytest.raises(InvalidInput, match=r"conditions\[0\].time"):
        fit_basis_trajectory(PolynomialBasis(1), [Condition(0, 0, 3.0, 1.0)], 2.0)


def straight_line(length):
    """``p(s) = [length s, 0]`` for ``s`` in [0, 1]."""
    return BasisTrajectory(PolynomialBasis(1), np.array([[0.0, length], [0.0, 0.0]]), 1.0)


def test_notes_example_100_at_v_max_5_needs_20():
    assert minimum_duration(straight_line(100.0), v_max=5.0, profile="linear") == pytest.approx(20.0, rel=1e-12)
    timing = TimeScaling(1.0, 20.0, "linear")
    speed = np.linalg.norm(TimedPath(straight_line(100.0), timing).planar_outputs(np.linspace(0, 20, 11))[1], axis=1)
    np.testing.assert_allclose(speed, 5.0)


@pytest.mark.parametrize("profile, peak", [("cubic", 1.5), ("quintic", 15 / 8)])
def test_rest_to_rest_profiles_peak_speed(profile, peak):
    assert minimum_duration(straight_line(100.0), v_max=5.0, profile=profile) == pytest.approx(20.0 * peak, rel=1e-6)


@pytest.fixture
def curvy():
    return SplinePath.through([[0.0, 0.0], [2.0, 1.0], [4.0, -1.0], [6.0, 0.0]], start_heading=0.3)


@pytest.mark.parametrize("limit", ["v_max", "a_max", "w_max", "steer_rate_max"])
def test_minimum_duration_is_tight(curvy, limit):
    """At the returned T the binding limit is reached (not exceeded); 5 % faster breaks it."""
    limits = {"v_max": 100.0, limit: 0.7}
    T = minimum_duration(curvy, **limits, wheelbase=0.5, samples=4001)
    for scale, expect_ok in ((1.0, True), (0.95, False)):
        timed = TimedPath(curvy, TimeScaling(curvy.duration, T * scale, "quintic"))
        t = np.linspace(0.0, T * scale, 4001)
        peak = _peak(timed, t, limit)
        assert (peak <= 0.7 * (1 + 1e-4)) == expect_ok
        if expect_ok:
            assert peak == pytest.approx(0.7, rel=2e-3)


def _peak(timed, t, limit):
    _, vel, acc = timed.planar_outputs(t)
    if limit == "v_max":
        return np.linalg.norm(vel, axis=1).max()
    if limit == "a_max":
        return np.linalg.norm(acc, axis=1).max()
    if limit == "w_max":
        return np.abs(timed.unicycle(t)[1][:, 1]).max()
    steer = timed.car(t, 0.5)[1][:, 1]
    return np.abs(np.gradient(steer, t)).max()


def test_steering_limit_cannot_be_fixed_by_timing(curvy):
    with pytest.raises(InfeasibleProblem, match="no timing can fix"):
        minimum_duration(curvy, v_max=1.0, wheelbase=3.0, max_steer=0.2)


def test_timing_limits_are_validated(curvy):
    with pytest.raises(InvalidInput, match="v_max"):
        minimum_duration(curvy, v_max=0.0)
    with pytest.raises(InvalidInput, match="wheelbase"):
        minimum_duration(curvy, v_max=1.0, steer_rate_max=1.0)
    with pytest.raises(InvalidInput, match="profile"):
        TimeScaling(1.0, 1.0, "bang-bang")
    with pytest.raises(InvalidInput, match="timing.length"):
        TimedPath(curvy, TimeScaling(1.0, 1.0))

"""Linear systems, pole placement and LQR (seed 002), against closed forms and scipy."""

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.control.linear import closed_loop_matrix, lqr, place
from flatpilot.errors import InfeasibleProblem, InvalidInput
from flatpilot.vehicles.linear import LinearSystem

NOTES_A = [[-3.0, -2.0], [1.0, 0.0]]
NOTES_B = [[1.0], [0.0]]


def test_notes_worked_example_gives_k_minus_2_minus_4():
    """u = K x with poles -3, -2: lambda^2 + (3 - k1) lambda + (2 - k2) = lambda^2 + 5 lambda + 6."""
    K = place(NOTES_A, NOTES_B, [-3.0, -2.0])
    np.testing.assert_allclose(K, [[-2.0, -4.0]], atol=1e-12)
    poles = np.linalg.eigvals(np.array(NOTES_A) + np.array(NOTES_B) @ K)
    np.testing.assert_allclose(np.sort(poles.real), [-3.0, -2.0], atol=1e-12)


def test_standard_convention_is_the_negated_gain():
    K = place(NOTES_A, NOTES_B, [-3.0, -2.0], convention="standard")
    np.testing.assert_allclose(K, [[2.0, 4.0]], atol=1e-12)
    np.testing.assert_allclose(closed_loop_matrix(NOTES_A, NOTES_B, K, convention="standard"),
                               closed_loop_matrix(NOTES_A, NOTES_B, -K))


def test_third_order_ode_companion_form_has_poles_minus_1_2_3():
    sys = LinearSystem.from_ode([1.0, 6.0, 11.0, 6.0])
    np.testing.assert_array_equal(sys.A, [[0, 1, 0], [0, 0, 1], [-6, -11, -6]])
    np.testing.assert_array_equal(sys.B, [[0], [0], [1]])
    np.testing.assert_array_equal(sys.C, [[1, 0, 0]])
    np.testing.assert_allclose(np.sort(sys.poles().real), [-3.0, -2.0, -1.0], atol=1e-10)
    assert sys.is_stable() and sys.is_controllable()


def test_companion_form_response_solves_the_ode():
    """y''' + 6y'' + 11y' + 6y = 6 from rest has y = 1 - 3 e^-t + 3 e^-2t - e^-3t."""
    sys = LinearSystem.from_ode([1.0, 6.0, 11.0, 6.0], gain=6.0)
    x = sys.simulate(np.zeros(3), np.ones((200, 1)), 0.01)
    t = 0.01 * np.arange(201)
    y = sys.output(x, np.ones((201, 1)))[:, 0]
    np.testing.assert_allclose(y, 1 - 3 * np.exp(-t) + 3 * np.exp(-2 * t) - np.exp(-3 * t), atol=1e-12)


def test_eigendecomposition_reconstructs_a():
    sys = LinearSystem(NOTES_A, NOTES_B)
    lam, V = sys.eig()
    np.testing.assert_allclose(V @ np.diag(lam) @ np.linalg.inv(V), sys.A, atol=1e-12)


def test_unstable_and_marginal_systems():
    assert not LinearSystem([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0]).is_stable()      # double integrator
    assert not LinearSystem([[1.0]], [[1.0]]).is_stable()
    assert LinearSystem([[-0.5]], [[1.0]]).is_stable(margin=0.4)
    assert not LinearSystem([[-0.5]], [[1.0]]).is_stable(margin=0.6)


def test_controllability_matrix_and_rank():
    sys = LinearSystem([[1.0, 0.0], [0.0, -2.0]], [0.0, 1.0])
    np.testing.assert_array_equal(sys.controllability_matrix(), [[0.0, 0.0], [1.0, -2.0]])
    assert sys.controllability_rank() == 1 and not sys.is_controllable()
    np.testing.assert_allclose(sys.uncontrollable_modes(), [1.0])


def test_uncontrollable_pair_names_the_mode():
    with pytest.raises(InfeasibleProblem, match=r"not controllable.*rank 1 < 2.*eigenvalue\(s\) 1"):
        place([[1.0, 0.0], [0.0, -2.0]], [0.0, 1.0], [-1.0, -2.0])


def test_lqr_unstabilizable_pair_names_the_mode():
    with pytest.raises(InfeasibleProblem, match=r"not stabilizable.*eigenvalue\(s\) 1"):
        lqr([[1.0, 0.0], [0.0, -2.0]], [0.0, 1.0], np.eye(2), 1.0)


def test_lqr_accepts_stabilizable_but_uncontrollable():
    res = lqr([[-1.0, 0.0], [0.0, 2.0]], [0.0, 1.0], np.eye(2), 1.0)
    assert np.all(res.closed_loop_poles.real < 0)


def test_lqr_without_detectability_is_reported():
    """Q = 0 on an unstable system: the ARE's only stabilizing solution needs Q to see the mode."""
    with pytest.raises(InfeasibleProblem):
        lqr([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], np.zeros((2, 2)), 1.0)


@settings(max_examples=50, deadline=None)
@given(st.floats(1e-3, 1e3), st.floats(1e-3, 1e3))
def test_scalar_integrator_lqr_closed_form(q, r):
    """x' = u: S = sqrt(Q R), K = S / R for u = -K x (and -S / R in the notes' u = K x)."""
    standard = lqr([[0.0]], [[1.0]], [[q]], [[r]], convention="standard")
    np.testing.assert_allclose(standard.riccati, [[np.sqrt(q * r)]], rtol=1e-9)
    np.testing.assert_allclose(standard.gain, [[np.sqrt(q * r) / r]], rtol=1e-9)
    notes = lqr([[0.0]], [[1.0]], [[q]], r)
    np.testing.assert_allclose(notes.gain, -standard.gain)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_lqr_solves_the_riccati_equation(seed):
    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 2))
    M = rng.normal(size=(3, 3))
    Q, R = M @ M.T + 0.1 * np.eye(3), np.diag(rng.uniform(0.5, 2.0, 2))
    res = lqr(A, B, Q, R, convention="standard")
    S = res.riccati
    residual = A.T @ S + S @ A - S @ B @ np.linalg.solve(R, B.T @ S) + Q
    assert np.abs(residual).max() < 1e-8 * max(1.0, np.abs(S).max())
    np.testing.assert_allclose(np.sort_complex(res.closed_loop_poles),
                               np.sort_complex(scipy.linalg.eigvals(A - B @ res.gain)), atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_placed_poles_are_where_asked(seed):
    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 1))
    poles = -np.sort(rng.uniform(0.5, 5.0, 4))
    K = place(A, B, poles)
    achieved = np.sort(scipy.linalg.eigvals(A + B @ K).real)
    np.testing.assert_allclose(achieved, np.sort(poles), rtol=1e-5, atol=1e-6)


def test_complex_pole_pair():
    K = place([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], [-1 + 2j, -1 - 2j])
    poles = np.linalg.eigvals(closed_loop_matrix([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], K))
    np.testing.assert_allclose(np.sort_complex(poles), [-1 - 2j, -1 + 2j], atol=1e-10)


@pytest.mark.parametrize("kwargs, match", [
    ({"poles": [-1.0]}, "poles: expected 2"),
    ({"poles": [-1 + 1j, -2.0]}, "poles"),
    ({"poles": [-1.0, -1.0]}, "repeated"),
    ({"convention": "matlab"}, "convention"),
])
def test_place_rejects_bad_requests(kwargs, match):
    args = {"poles": [-1.0, -2.0]} | kwargs
    poles = args.pop("poles")
    with pytest.raises(InvalidInput, match=match):
        place([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], poles, **args)


@pytest.mark.parametrize("Q, R, match", [
    ([[1.0, 2.0], [0.0, 1.0]], 1.0, "Q: must be symmetric"),
    ([[-1.0, 0.0], [0.0, 1.0]], 1.0, "Q: must be positive semi-definite"),
    (np.eye(2), 0.0, "R: must be positive definite"),
    (np.eye(2), [[1.0, 0.0]], "R: expected shape"),
])
def test_lqr_rejects_bad_weights(Q, R, match):
    with pytest.raises(InvalidInput, match=match):
        lqr([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], Q, R)


@pytest.mark.parametrize("args, match", [
    (([[1.0, 2.0]], [1.0]), "A: expected a non-empty square"),
    (([[1.0]], [[1.0], [2.0]]), "B: expected shape"),
    (([[np.nan]], [1.0]), "A: must be finite"),
])
def test_linear_system_validates(args, match):
    with pytest.raises(InvalidInput, match=match):
        LinearSystem(*args)


def test_from_ode_rejects_zero_leading_coefficient():
    with pytest.raises(InvalidInput, match="leading coefficient"):
        LinearSystem.from_ode([0.0, 1.0, 2.0])


def test_zero_order_hold_simulation_matches_expm_and_batches():
    sys = LinearSystem(NOTES_A, NOTES_B)
    x0 = np.array([[1.0, 0.0], [0.0, 1.0]])
    states = sys.simulate(x0, np.zeros((50, 2, 1)), 0.02)
    np.testing.assert_allclose(states[-1], x0 @ scipy.linalg.expm(sys.A * 1.0).T, atol=1e-12)
    np.testing.assert_allclose(states[:, 1], sys.simulate(x0[1], np.zeros((50, 1)), 0.02), atol=1e-15)


def test_matrices_are_immutable():
    sys = LinearSystem(NOTES_A, NOTES_B)
    with pytest.raises(ValueError):
        sys.A[0, 0] = 1.0

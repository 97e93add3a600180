"""Single segments: closed forms, seed 001's 8x8 system, exact basis matrices."""

import numpy as np
import pytest

from flatpilot.trajectory import min_derivative, min_derivative_segment
from flatpilot.trajectory.basis import cost_matrix, hermite_cost, hermite_inverse, hermite_matrix


@pytest.mark.parametrize("T", [0.01, 0.7, 3.0, 1000.0])
def test_min_jerk_rest_to_rest_is_the_quintic(T):
    a, b = np.array([1.0, -2.0, 0.5]), np.array([4.0, 3.0, -1.0])
    seg = min_derivative_segment(a[None], b[None], T, order=3)
    t = np.linspace(0, T, 101)
    s = t / T
    want = a + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, b - a)
    np.testing.assert_allclose(seg.evaluate(t), want, rtol=0, atol=1e-12 * np.abs(b - a).max())
    # its cost: integral of jerk^2 = 720 (b - a)^2 / T^5
    assert seg.cost == pytest.approx(720 * np.sum((b - a) ** 2) / T**5, rel=1e-12)


def _seed001_system(T):
    """Seed 001 eq. 14: monomials in absolute time, unknowns [c7 .. c0], rows p(0), p(T), v, a, j."""
    powers = np.arange(7, -1, -1)

    def row(t, j):
        return np.array([np.prod(np.arange(k - j + 1, k + 1)) * t ** (k - j) if k >= j else 0.0 for k in powers])

    return np.array([row(0.0, 0), row(T, 0), row(0.0, 1), row(T, 1), row(0.0, 2), row(T, 2), row(0.0, 3), row(T, 3)])


@pytest.mark.parametrize("T", [0.5, 2.0, 5.0])
def test_seed001_eq14_matches_one_segment_min_snap(T):
    x0, xT = -1.5, 2.5
    A = _seed001_system(T)
    c = np.linalg.solve(A, [x0, xT, 0, 0, 0, 0, 0, 0])                  # c7 .. c0
    pp = min_derivative([x0, xT], [T], order=4)
    t = np.linspace(0, T, 57)
    np.testing.assert_allclose(pp.evaluate(t)[:, 0], np.polyval(c, t), atol=1e-10)
    # the normalized coefficients are the absolute ones times T^k
    np.testing.assert_allclose(pp.coefficients[0, :, 0], c[::-1] * T ** np.arange(8), atol=1e-9)


def test_segment_meets_given_boundary_derivatives():
    start = np.array([[0.0, 1.0], [0.5, -1.0], [2.0, 0.0], [0.0, 3.0]])   # p, v, a, j at t = 0
    end = np.array([[1.0, 1.0], [0.0, 0.2]])                              # p, v; a, j rest
    T = 1.7
    seg = min_derivative_segment(start, end, T, order=4)
    for j in range(4):
        np.testing.assert_allclose(seg.evaluate([0.0], j)[0], start[j], atol=1e-10)
        want_end = end[j] if j < 2 else np.zeros(2)
        np.testing.assert_allclose(seg.evaluate([T], j)[0], want_end, atol=1e-10)
    assert seg.degree == 7


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_exact_basis_matrices(n):
    A, Ainv = hermite_matrix(n), hermite_inverse(n)
    np.testing.assert_allclose(A @ Ainv, np.eye(2 * n), atol=1e-14 * np.linalg.cond(A))
    K = hermite_cost(n)
    np.testing.assert_allclose(K, Ainv.T @ cost_matrix(n, 2 * n - 1) @ Ainv, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(K, K.T, atol=0)
    assert np.linalg.eigvalsh(K).min() > -1e-9 * np.abs(K).max()       # positive semidefinite


def test_cost_matrix_is_the_integral():
    rng = np.random.default_rng(3)
    c = rng.normal(size=8)
    p4 = np.polynomial.Polynomial(c).deriv(4)
    integral = (p4**2).integ()(1.0) - (p4**2).integ()(0.0)
    assert c @ cost_matrix(4, 7) @ c == pytest.approx(integral, rel=1e-12)

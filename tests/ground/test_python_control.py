"""Cross-check against python-control (the `control` package), skipped when it is not installed."""

import numpy as np
import pytest

from flatpilot.control.linear import lqr, place

control = pytest.importorskip("control", reason="python-control is not installed (pip install control)")


@pytest.mark.parametrize("seed", range(5))
def test_place_agrees_with_python_control(seed):
    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    poles = [-1.0, -2.0, -3.0, -4.0]
    ours = place(A, B, poles, convention="standard")
    theirs = np.asarray(control.place(A, B, poles))
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A - B @ ours).real),
                               np.sort(np.linalg.eigvals(A - B @ theirs).real), atol=1e-8)
    np.testing.assert_allclose(ours, theirs, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("seed", range(5))
def test_lqr_agrees_with_python_control(seed):
    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 1))
    Q, R = np.diag(rng.uniform(0.5, 2.0, 3)), np.array([[rng.uniform(0.5, 2.0)]])
    ours = lqr(A, B, Q, R, convention="standard")
    K, S, E = control.lqr(A, B, Q, R)
    np.testing.assert_allclose(ours.gain, K, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(ours.riccati, S, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(np.sort_complex(ours.closed_loop_poles), np.sort_complex(E), atol=1e-8)

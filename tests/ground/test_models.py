"""Ground-robot models: layouts, batching, the notes' Euler discretization, invariants."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.errors import InvalidInput
from flatpilot.sim.integrate import integrate
from flatpilot.vehicles.ground import ChainedSystem, ExtendedUnicycle, KinematicCar, Unicycle

finite = st.floats(-10.0, 10.0, allow_nan=False)
MODELS = [Unicycle(), ExtendedUnicycle(), KinematicCar(wheelbase=0.5, max_steer=0.6), ChainedSystem()]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: type(m).__name__)
def test_batch_equals_single_runs(model):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(7, model.state_dim))
    u = rng.normal(size=(7, model.input_dim))
    batch = model.derivative(x, u)
    assert batch.shape == (7, model.state_dim)
    for i in range(7):
        np.testing.assert_array_equal(batch[i], model.derivative(x[i], u[i]))


@pytest.mark.parametrize("model", MODELS, ids=lambda m: type(m).__name__)
def test_wrong_layout_is_named(model):
    with pytest.raises(InvalidInput, match="x: expected shape"):
        model.derivative(np.zeros(model.state_dim + 1), np.zeros(model.input_dim))
    with pytest.raises(InvalidInput, match="u: expected shape"):
        model.derivative(np.zeros(model.state_dim), np.zeros(model.input_dim + 1))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(finite, finite), min_size=1, max_size=20), finite, finite,
       st.floats(-np.pi, np.pi), st.floats(1e-3, 0.5))
def test_euler_is_exactly_the_notes_recursion(inputs, x0, y0, theta0, dt):
    """x_{i+1} = x_i + dt [[cos theta_i, 0], [sin theta_i, 0], [0, 1]] [v_i, w_i]."""
    u = np.array(inputs)
    states = integrate(Unicycle().derivative, [x0, y0, theta0], u, dt, method="euler")
    x = np.array([x0, y0, theta0])
    for i, (v, w) in enumerate(u):
        x = x + dt * np.array([np.cos(x[2]) * v, np.sin(x[2]) * v, w])   # the matrix product, written out
        assert np.array_equal(states[i + 1], x)


@settings(max_examples=100, deadline=None)
@given(finite, finite, st.floats(-20.0, 20.0), finite, finite)
def test_unicycle_rolls_without_side_slip_at_speed_v(x, y, theta, v, w):
    dx, dy, dtheta = Unicycle().derivative([x, y, theta], [v, w])
    assert abs(dx * np.sin(theta) - dy * np.cos(theta)) <= 1e-12 * (1 + abs(v))
    assert np.isclose(np.hypot(dx, dy), abs(v), rtol=1e-12, atol=1e-12)
    assert dtheta == w


@settings(max_examples=20, deadline=None)
@given(st.floats(0.1, 3.0), st.floats(0.2, 2.0), st.floats(-np.pi, np.pi))
def test_constant_inputs_drive_a_circle(v, w, theta0):
    """Closed form: the unicycle under constant (v, w) moves on a circle of radius v / w."""
    dt, steps = 1e-2, 200
    states = integrate(Unicycle().derivative, [0.0, 0.0, theta0], np.tile([v, w], (steps, 1)), dt)
    t = dt * np.arange(steps + 1)
    theta = theta0 + w * t
    exact = np.column_stack([(v / w) * (np.sin(theta) - np.sin(theta0)),
                             -(v / w) * (np.cos(theta) - np.cos(theta0)), theta])
    np.testing.assert_allclose(states, exact, atol=1e-8)


def test_car_saturates_its_steering():
    car = KinematicCar(wheelbase=2.0, max_steer=0.4)
    clipped = car.derivative([0.0, 0.0, 0.0], [1.0, 1.2])
    np.testing.assert_allclose(clipped, [1.0, 0.0, np.tan(0.4) / 2.0])
    np.testing.assert_allclose(car.saturate([[1.0, -3.0]]), [[1.0, -0.4]])


def test_car_turn_radius_is_wheelbase_over_tan_phi():
    car = KinematicCar(wheelbase=1.5, max_steer=1.0)
    v, phi = 2.0, 0.3
    dx, dy, dtheta = car.derivative([0.0, 0.0, 0.0], [v, phi])
    assert np.isclose(np.hypot(dx, dy) / dtheta, 1.5 / np.tan(phi))


@pytest.mark.parametrize("kwargs, name", [({"wheelbase": 0.0}, "wheelbase"), ({"wheelbase": -1.0}, "wheelbase"),
                                          ({"max_steer": 0.0}, "max_steer"), ({"max_steer": np.pi / 2}, "max_steer")])
def test_car_rejects_bad_parameters(kwargs, name):
    with pytest.raises(InvalidInput, match=name):
        KinematicCar(**kwargs)


def test_extended_unicycle_integrates_its_speed():
    states = integrate(ExtendedUnicycle().derivative, [0.0, 0.0, 0.0, 0.0], np.tile([1.0, 0.0], (100, 1)), 0.01)
    np.testing.assert_allclose(states[-1], [0.5, 0.0, 0.0, 1.0], atol=1e-12)   # x = a t^2 / 2


def test_chained_system_matches_its_equations():
    x = np.array([[1.0, 2.0, 3.0]])
    u = np.array([[-0.5, 4.0]])
    np.testing.assert_array_equal(ChainedSystem().derivative(x, u), [[-0.5, 4.0, -1.0]])

"""The particle swarm on functions with known minima, its bounds, its state, and its input checks."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.errors import InvalidInput
from flatpilot.tuning.pso import ParticleSwarm


def sphere(x):
    return np.sum(x**2, axis=1)


def rosenbrock(x):
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def rastrigin(x):
    return 10.0 * x.shape[1] + np.sum(x**2 - 10.0 * np.cos(2.0 * np.pi * x), axis=1)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("inertia", [0.7298, (0.9, 0.4)])
def test_sphere_5d_minimum_at_origin(seed, inertia):
    swarm = ParticleSwarm([-5.12] * 5, [5.12] * 5, 20, inertia=inertia, iterations=150, seed=seed)
    x = swarm.minimize(sphere)
    assert swarm.best_cost < 1e-6
    assert np.max(np.abs(x)) < 1e-3


@pytest.mark.parametrize("seed", range(5))
def test_rosenbrock_2d_minimum_at_ones(seed):
    swarm = ParticleSwarm([-2.048] * 2, [2.048] * 2, 30, iterations=300, seed=seed)
    x = swarm.minimize(rosenbrock)
    assert swarm.best_cost < 1e-8
    np.testing.assert_allclose(x, [1.0, 1.0], atol=1e-3)


@pytest.mark.parametrize("seed", range(5))
def test_rastrigin_2d_global_minimum_among_many_local_ones(seed):
    swarm = ParticleSwarm([-5.12] * 2, [5.12] * 2, 40, iterations=200, seed=seed)
    x = swarm.minimize(rastrigin)
    assert swarm.best_cost < 1e-10
    np.testing.assert_allclose(x, [0.0, 0.0], atol=1e-6)


def test_rastrigin_5d_success_rate_with_decreasing_inertia():
    """Statistical bound over 10 fixed seeds: the global minimum (not a neighbour at 0.995) in most runs."""
    found = 0
    for seed in range(10):
        swarm = ParticleSwarm([-5.12] * 5, [5.12] * 5, 50, inertia=(0.9, 0.4), cognitive=2.0, social=2.0,
                              iterations=400, seed=seed)
        swarm.minimize(rastrigin)
        found += swarm.best_cost < 1e-3
    assert found >= 6


@pytest.mark.parametrize("handling", ["reflect", "clip"])
def test_positions_never_leave_the_box_even_when_the_minimum_is_outside(handling):
    lower, upper = np.array([0.0, -1.0, 2.0]), np.array([1.0, 1.0, 5.0])
    swarm = ParticleSwarm(lower, upper, 25, bound_handling=handling, velocity_clamp=1.0, seed=7)
    for _ in range(60):
        x = swarm.ask()
        assert np.all(x >= lower) and np.all(x <= upper)
        swarm.tell(np.sum((x - [3.0, -4.0, 0.0]) ** 2, axis=1))     # unconstrained minimum outside
    corner = [1.0, -1.0, 2.0]      # the box's nearest point; clipping lands on it, reflection near it
    np.testing.assert_allclose(swarm.best_position, corner, atol=1e-12 if handling == "clip" else 2e-3)


def test_velocity_never_exceeds_the_clamp():
    swarm = ParticleSwarm([-1.0, -100.0], [1.0, 100.0], 10, velocity_clamp=0.1, seed=2)
    for _ in range(20):
        swarm.tell(sphere(swarm.ask()))
        assert np.all(np.abs(swarm.velocities) <= swarm.max_velocity + 1e-15)


def test_linear_inertia_goes_from_start_to_end():
    swarm = ParticleSwarm([0.0], [1.0], 3, inertia=(0.9, 0.4), iterations=11)
    assert [round(swarm.inertia_weight(k), 12) for k in (0, 5, 10)] == [0.9, 0.65, 0.4]


def test_initial_positions_are_evaluated_first_and_never_lost():
    swarm = ParticleSwarm([-5.0, -5.0], [5.0, 5.0], 8, initial=[[1.0, 1.0]], seed=0)
    np.testing.assert_array_equal(swarm.ask()[0], [1.0, 1.0])
    cost = lambda x: np.where(np.all(x == 1.0, axis=1), 0.0, 1.0)      # noqa: E731 - only the seed is good
    swarm.minimize(cost, iterations=5)
    np.testing.assert_array_equal(swarm.best_position, [1.0, 1.0])


def test_state_through_json_continues_bit_for_bit():
    a = ParticleSwarm([-3.0] * 3, [3.0] * 3, 7, inertia=(0.9, 0.4), iterations=20, seed=11)
    a.minimize(rosenbrock, iterations=5)
    b = ParticleSwarm.from_state(json.loads(json.dumps(a.state_dict())))
    a.minimize(rosenbrock, iterations=15)
    b.minimize(rosenbrock, iterations=15)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    assert a.history == b.history and a.best_cost == b.best_cost


def test_state_before_any_tell_round_trips():
    a = ParticleSwarm([0.0], [1.0], 4, seed=5)
    b = ParticleSwarm.from_state(json.loads(json.dumps(a.state_dict())))
    np.testing.assert_array_equal(a.ask(), b.ask())
    assert b.best_cost == np.inf


def test_same_seed_same_swarm_and_generator_as_seed():
    a = ParticleSwarm([0.0] * 2, [1.0] * 2, 5, seed=3)
    b = ParticleSwarm([0.0] * 2, [1.0] * 2, 5, seed=np.random.default_rng(3))
    np.testing.assert_array_equal(a.ask(), b.ask())


@pytest.mark.parametrize("lower, upper, message", [
    ([], [], "empty"),
    ([0.0, 1.0], [1.0, 1.0], "dimension 1"),
    ([2.0], [1.0], "lower must be below upper"),
    ([0.0, 0.0], [1.0], "expected shape"),
    ([0.0], [np.inf], "finite"),
])
def test_bad_bounds_named(lower, upper, message):
    with pytest.raises(InvalidInput, match=message):
        ParticleSwarm(lower, upper, 4)


@pytest.mark.parametrize("kwargs, message", [
    (dict(particles=0), "particles"),
    (dict(particles=2.5), "particles"),
    (dict(particles=4, iterations=0), "iterations"),
    (dict(particles=4, inertia=(0.9, 0.4)), "iterations: required"),
    (dict(particles=4, velocity_clamp=2.0), "velocity_clamp"),
    (dict(particles=4, bound_handling="wrap"), "bound_handling"),
    (dict(particles=4, cognitive=-1.0), "cognitive"),
    (dict(particles=4, seed=-1), "seed"),
    (dict(particles=4, initial=[[5.0]]), "inside"),
])
def test_bad_settings_named(kwargs, message):
    with pytest.raises(InvalidInput, match=message):
        ParticleSwarm([0.0], [1.0], **kwargs)


@pytest.mark.parametrize("costs, message", [([1.0, 2.0], "shape"), ([1.0, np.nan, 0.0], "finite")])
def test_bad_costs_named(costs, message):
    swarm = ParticleSwarm([0.0], [1.0], 3)
    with pytest.raises(InvalidInput, match=f"costs: .*{message}"):
        swarm.tell(costs)


def test_foreign_state_rejected():
    with pytest.raises(InvalidInput, match="format"):
        ParticleSwarm.from_state({"format": "other"})
    state = ParticleSwarm([0.0], [1.0], 3).state_dict()
    state["positions"] = [[0.5]]
    with pytest.raises(InvalidInput, match="positions"):
        ParticleSwarm.from_state(state)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), dims=st.integers(1, 4), handling=st.sampled_from(["reflect", "clip"]),
       low=st.floats(-1e3, 1e3), width=st.floats(1e-3, 1e3), clamp=st.floats(0.01, 1.0))
def test_property_any_box_any_cost_positions_and_speeds_stay_legal(seed, dims, handling, low, width, clamp):
    lower = np.full(dims, low)
    upper = lower + width
    swarm = ParticleSwarm(lower, upper, 5, bound_handling=handling, velocity_clamp=clamp, seed=seed)
    noise = np.random.default_rng(seed)
    for _ in range(8):
        x = swarm.ask()
        assert np.all(x >= lower) and np.all(x <= upper)
        swarm.tell(noise.normal(size=5))
        assert np.all(np.abs(swarm.velocities) <= swarm.max_velocity * (1 + 1e-12))
    assert np.all(swarm.best_position >= lower) and np.all(swarm.best_position <= upper)

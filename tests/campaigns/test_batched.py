"""Batched campaign flights: per-vehicle rows, seeded noise and gusts independent of the batch, the
world guard's clearance, and the compiled reduction checked against independent computations."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import stats

from flatpilot.control import HoverPD
from flatpilot.errors import InvalidInput
from flatpilot.sim import ExitStatus, Hover, simulate
from flatpilot.sim.guards import clearance, pack_world, touches
from flatpilot.sim.kinds import plant_kind
from flatpilot.sim.seeded import GUST_STREAM, NOISE_STREAM, SeededNoise, normal, seeded_gusts
from flatpilot.vehicles import Quadrotor, preset
from flatpilot.world import Bounds, Box, World
from flatpilot.world.shapes import Polytope

P = preset("crazyflie")
QUAD = Quadrotor(P)
SET_POINT = np.array([1.0, 2.0, 1.0])


def _x0(n, offset=0.05):
    x0 = np.tile(QUAD.hover_state(SET_POINT), (n, 1))
    x0[:, 0] += offset * np.linspace(-1.0, 1.0, n)
    return x0


def _flight(seeds, std, gust_std, steps=20):
    """A short hover of len(seeds) vehicles with seeded noise and gusts, mass varied with the seed."""
    seeds = np.asarray(seeds)
    n = seeds.size
    rows = np.tile(plant_kind(QUAD).pack(QUAD), (n, 1))
    rows[:, 0] *= 1.0 + 0.01 * (seeds % 7)
    wind = seeded_gusts(seeds, np.full(n, gust_std), 0.5, 0.002, steps, np.tile([1.0, 0.0, 0.0], (n, 1)))
    x0 = np.tile(QUAD.hover_state(SET_POINT), (n, 1))
    x0[:, 0] += 0.001 * (seeds % 5)

    class Wind:
        def sample(self, t, n_vehicles):
            zero = np.zeros((1, 1, 3))
            return {"wind": wind, "force": zero, "torque": zero, "noise": np.zeros((1, 1, 13))}

    return simulate(QUAD, HoverPD(P), Hover(SET_POINT), duration=steps * 0.002, initial_state=x0, plant_rows=rows,
                    disturbances=Wind(), estimator=SeededNoise(std, seeds))


def test_a_vehicle_flies_the_same_bits_in_a_batch_of_1_7_and_1000():
    seeds = (np.arange(1000) * 7919 + 13) % 100003
    std = [0.01, 0.02, 0.01, 0.05]
    big = _flight(seeds, std, 0.3)
    for pick in ([417], np.arange(410, 417)):
        small = _flight(seeds[pick], std, 0.3)
        np.testing.assert_array_equal(small.states_batch, big.states_batch[:, pick])
        np.testing.assert_array_equal(small.estimates_batch, big.estimates_batch[:, pick])


def test_seeded_noise_has_the_asked_deviations_and_none_when_zero():
    std = np.array([0.01, 0.02, 0.04, 0.05])
    res = _flight(np.arange(50), std, 0.0, steps=200)
    noise = (res.estimates_batch[:, :, :13] - res.states_batch).reshape(-1, 13)
    want = np.repeat([std[0], std[1], std[2] / 2, std[3]], [3, 3, 4, 3])
    np.testing.assert_allclose(noise.std(axis=0), want, rtol=0.03)
    assert np.all(np.abs(noise.mean(axis=0)) < 4 * want / np.sqrt(noise.shape[0]))
    calm = _flight(np.arange(3), np.zeros(4), 0.0)
    np.testing.assert_array_equal(calm.estimates_batch, calm.states_batch)


def test_counter_based_normals_are_standard_and_independent():
    z = np.array([[normal(s, NOISE_STREAM, c) for c in range(4000)] for s in (0, 1)])
    other = np.array([normal(0, GUST_STREAM, c) for c in range(4000)])
    for row in (z[0], z[1], other):
        assert stats.kstest(row, "norm").pvalue > 1e-3
    for a, b in ((z[0], z[1]), (z[0], other), (z[0][1:], z[0][:-1])):
        assert abs(np.corrcoef(a, b)[0, 1]) < 4 / np.sqrt(a.size)


def test_seeded_gusts_are_the_stationary_ar1():
    sigma, tau, dt, steps = 0.4, 0.05, 0.01, 2000
    g = seeded_gusts(np.arange(100), np.full(100, sigma), tau, dt, steps, np.full((100, 3), 2.0)) - 2.0
    phi = np.exp(-dt / tau)
    first = (g[:, 0] / sigma).ravel()                                    # stationary from the first row
    assert stats.kstest(first, "norm").pvalue > 1e-3
    assert g.std() == pytest.approx(sigma, rel=0.03)
    lag = np.mean(g[:, 1:] * g[:, :-1]) / np.mean(g * g)
    assert lag == pytest.approx(phi, abs=0.02)
    still = seeded_gusts([4], [0.0], tau, dt, 10, [[1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(still[0], np.tile([1.0, 2.0, 3.0], (11, 1)))


def test_plant_and_gain_rows_equal_the_objects_they_stand_for():
    scales = np.array([0.9, 1.0, 1.2])
    params = [P.replace(mass=P.mass * s, inertia=P.inertia * s) for s in scales]
    vehicles = [Quadrotor(p) for p in params]
    kind = plant_kind(QUAD)
    rows = np.tile(kind.pack(QUAD), (3, 1))
    inertia = P.inertia[None] * scales[:, None, None]
    rows[:, 0] = P.mass * scales
    rows[:, 2:11] = inertia.reshape(3, 9)
    rows[:, 11:20] = np.linalg.inv(inertia).reshape(3, 9)
    np.testing.assert_array_equal(rows, np.stack([kind.pack(v) for v in vehicles]))
    nominal = HoverPD(P)
    gains = nominal.gains_vector()[None] * np.array([[1.0], [1.3], [0.8]])
    controllers = [nominal.with_gains_vector(g) for g in gains]
    x0 = _x0(3)
    by_objects = simulate(vehicles, controllers, Hover(SET_POINT), duration=0.1, initial_state=x0)
    by_rows = simulate(QUAD, nominal, Hover(SET_POINT), duration=0.1, initial_state=x0, plant_rows=rows,
                       gain_rows=gains)
    np.testing.assert_array_equal(by_rows.states_batch, by_objects.states_batch)


def test_rows_of_the_wrong_shape_or_unstable_gains_are_refused():
    x0 = _x0(2)
    with pytest.raises(InvalidInput, match="plant_rows"):
        simulate(QUAD, HoverPD(P), Hover(SET_POINT), duration=0.1, initial_state=x0, plant_rows=np.zeros((3, 5)))
    gains = HoverPD(P).gains_vector()[None] * np.array([[1.0], [1e4]])
    with pytest.raises(InvalidInput, match="largest stable step"):
        simulate(QUAD, HoverPD(P), Hover(SET_POINT), duration=0.1, initial_state=x0, gain_rows=gains)


WORLD = World(Bounds([0, 0, 0], [4, 4, 3]), [Box([2.5, 0, 0], [3, 4, 3])])


def test_the_guard_stops_a_run_at_the_wall_and_the_judge_fails_it():
    from flatpilot.campaigns.judge import judge_batch

    near = SET_POINT + [1.45, 0.0, 0.0]                          # 5 cm from the wall: the body touches it
    res = simulate([QUAD], HoverPD(P), [Hover(SET_POINT), Hover(near)], duration=0.2, world=WORLD, radius=0.1,
                   initial_state=np.stack([QUAD.hover_state(SET_POINT), QUAD.hover_state(near)]))
    m = judge_batch(res, pack_world(WORLD), 0.0, np.inf, SET_POINT, 0.1, 0.05)
    assert m[:, 0].tolist() == [int(ExitStatus.COMPLETE), int(ExitStatus.COLLIDED)]
    assert m[:, 1].tolist() == [1.0, 0.0] and m[1, 6] == 0.0


def test_the_judge_agrees_with_the_result_and_the_world():
    from flatpilot.campaigns.judge import judge_batch

    x0 = _x0(4, offset=0.3)
    res = simulate(QUAD, HoverPD(P), Hover(SET_POINT), duration=1.0, initial_state=x0, world=WORLD, radius=0.1)
    m = judge_batch(res, pack_world(WORLD), 0.0, 0.5, SET_POINT, 0.1, 0.05)
    np.testing.assert_allclose(m[:, 2], res.metrics()["position_rmse"], rtol=1e-9)
    np.testing.assert_array_equal(m[:, 5], res.thrusts_batch.max(axis=(0, 2)))
    pos = res.states_batch[:, :, :3]
    for v in range(4):
        p = pos[:, v]
        walls = np.minimum(WORLD.bounds.upper - p, p - WORLD.bounds.lower)[:, :2].min(axis=1)
        gap = np.minimum.reduce([WORLD.distance(p), walls, WORLD.bounds.upper[2] - p[:, 2],
                                 np.where(res.time < 0.5, p[:, 2], np.inf)])
        assert m[v, 4] == pytest.approx(gap.min(), abs=1e-12)
    np.testing.assert_allclose(m[:, 3], np.linalg.norm(pos[-1] - SET_POINT, axis=1), atol=1e-15)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-0.5, 4.5), min_size=3, max_size=3), st.floats(0.01, 1.0))
def test_clearance_is_what_the_guard_compares_with_the_radius(point, radius):
    world = World(Bounds([0, 0, 0], [4, 4, 3]), [Box([2.5, 0, 0], [3, 4, 1]),
                                                 Polytope.from_points(np.array([[1, 1, 1], [2, 1, 1], [1, 2, 1],
                                                                                      [1, 1, 2.0]]))])
    packed = pack_world(world)
    c = clearance(*point, *packed)
    if c < radius - 1e-12:
        assert touches(*point, radius, *packed)
    elif c > radius + 1e-12:
        assert not touches(*point, radius, *packed)


def test_meeting_the_floor_gently_in_the_descent_is_a_landing_and_fast_is_a_crash():
    """The simulator has no ground contact: a run that sinks onto the pad at walking pace stops CRASHED,
    and the judge counts it as landed after ``descent_start``; a fall onto it stays a failure."""
    from flatpilot.campaigns.judge import judge_batch

    pad = np.array([1.0, 1.0, 0.0])
    x0 = np.stack([QUAD.hover_state([1.0, 1.0, 0.02]), QUAD.hover_state([1.0, 1.0, 2.5])])
    sink, fall = Hover([1.0, 1.0, -0.2]), Hover([1.0, 1.0, -30.0])
    res = simulate([QUAD], HoverPD(P), [sink, fall], duration=3.0, initial_state=x0, track_limit=None)
    assert [int(s) for s in res.status_codes] == [int(ExitStatus.CRASHED)] * 2
    speed = np.linalg.norm(res.end_velocity, axis=1)
    assert speed[0] < 0.5 < speed[1]
    landed = judge_batch(res, pack_world(None), 0.0, 0.0, pad, 0.1, 0.1, touchdown_speed=0.5)
    assert landed[:, 1].tolist() == [1.0, 0.0]
    before_descent = judge_batch(res, pack_world(None), 0.0, 10.0, pad, 0.1, 0.1, touchdown_speed=0.5)
    no_touchdown = judge_batch(res, pack_world(None), 0.0, 0.0, pad, 0.1, 0.1)
    assert before_descent[:, 1].tolist() == no_touchdown[:, 1].tolist() == [0.0, 0.0]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), step=st.sampled_from([0.002, 0.02, 0.2]))
def test_the_judge_minimum_clearance_skips_no_row_that_matters(seed, step):
    """Rows skipped by the 1-Lipschitz bound never hold a smaller clearance: the minimum equals the
    brute-force minimum over every row, to the bit, on random walks through rubble's obstacles."""
    from flatpilot.campaigns.judge import _reduce
    from flatpilot.world.builtin import builtin_world

    packed = pack_world(builtin_world("rubble"))
    rng = np.random.default_rng(seed)
    n, rows = 6, 300
    walk = np.cumsum(rng.normal(0.0, step, (n, rows, 3)), axis=1) + rng.uniform([0.5, 0.5, 0.2], [9.5, 9.5, 3.5],
                                                                               (n, 1, 3))
    states = np.zeros((n, rows, 13))
    states[:, :, :3] = walk
    times = np.arange(rows) * 0.01
    last = rng.integers(0, rows, n)
    out = np.empty((n, 7))
    _reduce(states, np.zeros((n, rows, 4)), np.zeros((1, rows, 18)), np.zeros(n, np.int64), times, last, *packed,
            0.0, np.inf, out)
    for v in range(n):
        brute = min(min(clearance(*walk[v, r], *packed) for r in range(last[v] + 1)), walk[v, :last[v] + 1, 2].min())
        assert out[v, 4] == brute

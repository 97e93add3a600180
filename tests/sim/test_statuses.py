"""Honest statuses: the step-size limit, the ground plane, the tracking limit and collisions in the loop."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flatpilot.control import HoverPD, SE3Controller, SO3Controller
from flatpilot.errors import InvalidInput
from flatpilot.sim import Disturbances, ExitStatus, Hover, Impulse, simulate
from flatpilot.sim.guards import pack_world, touches
from flatpilot.sim.kinds import centre_sphere_free_distance
from flatpilot.sim.stability import largest_stable_step, spectral_radius
from flatpilot.trajectory import Circle
from flatpilot.vehicles import Quadrotor, preset
from flatpilot.world import Bounds, Box, Polytope, World

P = preset("crazyflie")
QUAD = Quadrotor(P)


def test_too_large_a_step_is_refused_with_the_largest_stable_one():
    """dt = 0.2 used to fly to 'COMPLETE' with an RMSE of 97.6 m; it is refused, naming the limit."""
    with pytest.raises(InvalidInput, match=r"dt: 0.2 s is above the largest stable step") as err:
        simulate(QUAD, SE3Controller(P), Circle([0, 0, 1.0], 0.5, 2.0), duration=4.0, dt=0.2)
    limit = float(str(err.value).rsplit("dt <= ", 1)[1])
    # the limit comes from the linearized loops: measured, the hover converges up to 0.9 of it and
    # crashes at 0.95 (rotor drag and the nonlinear law shrink the margin), so 0.9 is what is claimed
    res = simulate(QUAD, SE3Controller(P), Hover([0, 0, 1.0]), duration=4.0, dt=0.9 * limit,
                   initial_state=QUAD.hover_state([0.05, 0.0, 1.0]))
    assert res.status and res.metrics()["final_position_error"] < 1e-3
    with pytest.raises(InvalidInput, match="largest stable step"):
        simulate(QUAD, SE3Controller(P), Hover([0, 0, 1.0]), duration=2.0, dt=1.05 * limit)


@pytest.mark.parametrize("a, b", [(625.0, 45.0), (9.0, 5.4), (250.0, 25.0)])
def test_largest_stable_step_is_where_the_sampled_loop_leaves_the_unit_circle(a, b):
    """Two methods: the bisected limit against the exact discrete recursion of the held-command PD."""
    h = largest_stable_step([[a, b]], 0.0)
    for step, grows in ((0.98 * h, False), (1.02 * h, True)):
        e, v = 1.0, 0.0
        for _ in range(20000):
            u = -a * e - b * v
            e, v = e + step * v + 0.5 * step * step * u, v + step * u
        assert (not abs(e) + abs(v) <= 1.0) is grows        # an overflow to inf or nan has grown
    assert spectral_radius(a, b, 0.0, 0.999 * h) <= 1.0 < spectral_radius(a, b, 0.0, 1.001 * h)


def test_motor_lag_alone_limits_rk4_to_its_real_axis_interval():
    """Without feedback the lag's eigenvalue -1/tau is stable for RK4 up to h = 2.7853 tau."""
    tau = 0.05
    assert largest_stable_step(np.zeros((0, 2)), tau) == pytest.approx(2.785293563405 * tau, rel=1e-9)


def test_wind_that_pushes_the_vehicle_into_the_ground_crashes():
    """100 m/s wind used to end 'COMPLETE' 118 m below the floor; now CRASHED at z = 0."""
    p = P.replace(drag_coefficients=np.array([0.01, 0.01, 0.02]))
    quad = Quadrotor(p)
    wind = Disturbances(wind=[0.0, 0.0, -100.0])
    res = simulate(quad, SE3Controller(p), Hover([0, 0, 1.0]), duration=5.0, disturbances=wind)
    assert res.status is ExitStatus.CRASHED
    assert res.end_time < 5.0 and -0.1 < res.end_position[0, 2] < 0.0
    assert res.end_speed > 0.0
    assert np.all(res.positions[:, 2] >= res.end_position[0, 2])        # it stopped there
    free = simulate(quad, SE3Controller(p), Hover([0, 0, 1.0]), duration=5.0, disturbances=wind, floor=None,
                    track_limit=None)
    assert free.positions[-1, 2] < -10.0            # what used to be reported as complete


def test_floor_is_configurable_and_the_world_floor_is_the_default():
    x0 = QUAD.hover_state([0.0, 0.0, 1.0])
    x0[3:6] = [0.0, 0.0, -3.0]
    world = World(Bounds([-5, -5, 0.9], [5, 5, 5]))
    hit = simulate(QUAD, HoverPD(P), Hover([0, 0, 1.0]), duration=2.0, initial_state=x0, world=world)
    assert hit.status is ExitStatus.CRASHED and hit.end_position[0, 2] < 0.9 < hit.positions[0, 2]
    low = simulate(QUAD, HoverPD(P), Hover([0, 0, 1.0]), duration=2.0, initial_state=x0, floor=-10.0)
    assert low.status and low.positions[:, 2].min() < 0.9


def test_losing_track_is_reported_with_time_and_place():
    x0 = QUAD.hover_state([0.0, 0.0, 3.0])
    push = Disturbances(force_impulses=(Impulse(0.2, 0.3, (0.5, 0.0, 0.0)),))
    res = simulate(QUAD, HoverPD(P), Hover([0, 0, 3.0]), duration=2.0, initial_state=x0, disturbances=push,
                   track_limit=0.3)
    assert res.status is ExitStatus.LOST_TRACK
    assert np.linalg.norm(res.end_position[0] - [0, 0, 3.0]) > 0.3
    k = int(round(res.end_time[0] / res.dt))
    assert np.all(np.linalg.norm(res.positions[:k] - [0, 0, 3.0], axis=1) <= 0.3)
    default_limit = 10 * 2 * 1.5 * P.arm_length
    assert not simulate(QUAD, HoverPD(P), Hover([0, 0, 3.0]), duration=0.01,
                        initial_state=QUAD.hover_state([0.0, 0.0, 3.0 + 1.01 * default_limit]), floor=None).status
    assert simulate(QUAD, HoverPD(P), Hover([0, 0, 3.0]), duration=0.01,
                    initial_state=QUAD.hover_state([0.0, 0.0, 3.0 + 0.99 * default_limit])).status


def test_collision_in_the_loop_batched_with_time_and_place():
    """Vehicles flying into a wall stop COLLIDED where their sphere touches it; the others fly on."""
    wall = Box([1.0, -5.0, 0.0], [1.5, 5.0, 5.0])
    slab = Polytope(np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]),
                    np.array([-2.0, 3.0, 5.0, 5.0, 5.0, 0.0]))
    world = World(Bounds([-4, -5, 0], [4, 5, 5]), [wall, slab])
    targets = [Hover([3.0, 0.0, 1.0]), Hover([0.0, 0.0, 1.0]), Hover([-3.5, 0.0, 1.0]), Hover([0.0, 0.0, 6.0])]
    x0 = np.tile(QUAD.hover_state([0.0, 0.0, 1.0]), (4, 1))
    res = simulate(QUAD, SE3Controller(P), targets, duration=4.0, initial_state=x0, world=world, track_limit=None)
    status = list(res.status)
    assert status == [ExitStatus.COLLIDED, ExitStatus.COMPLETE, ExitStatus.COLLIDED, ExitStatus.COLLIDED]
    r = 1.5 * P.arm_length
    packed = pack_world(world)
    for i in (0, 2, 3):
        assert not world.is_free(res.end_position[i][None], r)[0]
        k = int(round(res.end_time[i] / res.dt))
        assert world.is_free(res.states_batch[:k, i, :3], r).all()       # free until then
        assert touches(*res.end_position[i], r, *packed)
    assert res.end_position[0, 0] == pytest.approx(1.0 - r, abs=0.02)
    without = simulate(QUAD, SE3Controller(P), targets, duration=4.0, initial_state=x0, track_limit=None)
    assert ExitStatus.COLLIDED not in list(without.status)


def test_guard_kernel_agrees_with_the_world_on_random_points():
    rng = np.random.default_rng(5)
    slab = Polytope.from_points(rng.uniform(0, 3, (8, 3)))
    world = World(Bounds([-2, -2, 0], [4, 4, 4]), [Box([1, 1, 1], [2, 3, 2]), slab])
    packed = pack_world(world)
    pts = rng.uniform(-2.5, 4.5, (3000, 3))
    radius = 0.2
    pts[:, 2] = rng.uniform(radius, 4.5, 3000)        # below that the ground plane judges, not the bounds
    ours = np.array([touches(*p, radius, *packed) for p in pts])
    assert np.array_equal(ours, ~world.is_free(pts, radius))
    assert 100 < ours.sum() < 2900


def test_world_must_be_three_dimensional():
    with pytest.raises(InvalidInput, match="world"):
        simulate(QUAD, SO3Controller(P), Hover([0, 0, 1.0]), duration=0.1, world=World(Bounds([0, 0], [1, 1])))


def test_gains_unstable_for_the_motor_lag_at_any_step_are_refused_as_such():
    """The crazyflie's 0.072 s motor lag under the default SE(3) gains is unstable in continuous time:
    the refusal used to read "largest stable step 0 s ... use dt <= 0"; it now says no step is stable."""
    quad = Quadrotor(P, motor_dynamics=True)
    assert largest_stable_step(SE3Controller(P).loop_gains(), P.motor_time_constant) == 0.0
    with pytest.raises(InvalidInput, match=r"no step is stable for SE3Controller on 'crazyflie'.*0\.072 s") as err:
        simulate(quad, SE3Controller(P), Hover([0, 0, 1.0]), duration=0.1, dt=1e-4)
    assert "dt <= 0" not in str(err.value)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), radius=st.floats(0.05, 0.5))
def test_the_guard_skips_only_inside_the_free_ball(seed, radius):
    """Within ``free_distance`` of a point the sphere touches nothing: every skipped world check would be free."""
    rng = np.random.default_rng(seed)
    slab = Polytope.from_points(rng.uniform(0, 3, (8, 3)))
    world = World(Bounds([-2, -2, 0], [4, 4, 4]), [Box(*np.sort(rng.uniform(-1, 3, (2, 3)), axis=0)), slab])
    packed = pack_world(world)
    limits = np.array([0.0, np.inf, radius])
    for p0 in rng.uniform([-2, -2, 0.5], [4, 4, 4], (40, 3)):
        free = centre_sphere_free_distance(p0, limits, *packed)
        if free <= 0.0:
            assert touches(*p0, radius, *packed) or free > -1e-6     # a touch, or a graze at the rounding margin
            continue
        steps = rng.normal(size=(20, 3))
        steps *= (free * rng.uniform(0.0, 1.0, 20) / np.linalg.norm(steps, axis=1))[:, None]
        assert not any(touches(*(p0 + d), radius, *packed) for d in steps)


def test_skipped_world_checks_change_no_status_or_step_on_a_crowded_flight():
    """Forty vehicles through a cluttered world, every step recorded: each stops COLLIDED exactly at its first
    touching state, and the others never touch (so no skipped check hid a contact)."""
    rng = np.random.default_rng(11)
    boxes = [Box(c - 0.3, c + 0.3) for c in rng.uniform([0.5, -2, 0.3], [3.5, 2, 2.2], (14, 3))]
    world = World(Bounds([-1, -3, 0], [5, 3, 3]), boxes)
    goals = [Hover(g) for g in rng.uniform([3.5, -2, 0.8], [4.5, 2, 2.0], (40, 3))]
    x0 = np.stack([QUAD.hover_state(p) for p in rng.uniform([-0.8, -2, 0.8], [0.0, 2, 2.0], (40, 3))])
    res = simulate(QUAD, SE3Controller(P), goals, duration=4.0, initial_state=x0, world=world, track_limit=None)
    r = 1.5 * P.arm_length
    packed = pack_world(world)
    status = np.array(res.status)
    assert 5 < (status == ExitStatus.COLLIDED).sum() < 40
    for i in range(40):
        k_end = int(round(res.end_time[i] / res.dt))
        hits = [k for k in range(k_end + 1) if touches(*res.states_batch[k, i, :3], r, *packed)]
        if status[i] == ExitStatus.COLLIDED:
            assert hits == [k_end]
        else:
            assert hits == []

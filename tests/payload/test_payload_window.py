"""The window planner: clearance queries against brute force, a certified plan checked by dense
sampling, and an opening the pair cannot pass reported as infeasible with the reason."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.trajectory.payload_flatness import payload_flat_state
from flatpilot.trajectory.payload_window import WindowStatus, body_clearances, plan_through_window, window_world
from flatpilot.vehicles import preset
from flatpilot.vehicles.payload import PayloadParams

P = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=0.5, load_radius=0.05)


def _point_box(p, lo, hi):
    return np.linalg.norm(p - np.clip(p, lo, hi), axis=-1)


def _brute(world, xq, xl, rq, rl, n=2001):
    lo = np.array([b.lower for b in world.obstacles])
    hi = np.array([b.upper for b in world.obstacles])
    blo, bhi = world.bounds.lower, world.bounds.upper
    inside = lambda p: np.minimum((p - blo).min(-1), (bhi - p).min(-1))  # noqa: E731
    d = lambda p: np.minimum(_point_box(p[..., None, :], lo, hi).min(-1), inside(p))  # noqa: E731
    s = np.linspace(0, 1, n)[:, None, None]
    seg = (1 - s) * xq[None] + s * xl[None]                 # (n, K, 3)
    return np.array([d(xq) - rq, d(xl) - rl, d(seg).min(axis=0)])


def test_body_clearances_match_brute_force():
    world = window_world((-0.5, 1.0), (0.5, 1.6))
    rng = np.random.default_rng(4)
    xq = rng.uniform([-1, -1, 0.3], [1, 1, 2.5], size=(200, 3))
    d = rng.normal(size=(200, 3))
    xl = xq + 0.7 * d / np.linalg.norm(d, axis=1, keepdims=True)
    got = body_clearances(world, xq, xl, 0.2, 0.05)
    ref = _brute(world, xq, xl, 0.2, 0.05)
    assert np.allclose(got[:2], ref[:2], atol=1e-12)
    assert np.all(got[2] <= ref[2] + 1e-12) and np.allclose(got[2], ref[2], atol=2e-3)


def test_a_plan_through_a_tall_opening_is_certified_in_continuous_time():
    world = window_world((-0.8, 0.6), (0.8, 2.2))
    plan = plan_through_window(P, world, [-2.0, 0, 1.0], [2.0, 0, 1.0], duration=5.0, quad_radius=0.25,
                               vias=2, dt=0.02, max_iter=40)
    assert plan.status is WindowStatus.SOLVED and plan.reference is not None
    assert plan.feasibility and plan.feasibility.min_tension > 0.2 * P.load_mass * 9.81
    t = np.linspace(0, plan.reference.duration, 20_001)
    fs = payload_flat_state(plan.reference.load_outputs(t), P)
    dense = body_clearances(world, fs.quad_flat[:, :3], fs.ref[:, :3], 0.25, P.load_radius).min(axis=1)
    for k, name in enumerate(("quadrotor", "load", "cable")):
        assert 0.0 <= plan.clearance[name] <= dense[k]
    rows = plan.reference.load_outputs(np.array([0.0, plan.reference.duration]))
    assert np.allclose(rows[:, :3], [[-2, 0, 1], [2, 0, 1]]) and np.allclose(rows[:, 3:21], 0, atol=1e-6)


def test_an_opening_too_small_for_the_quadrotor_is_infeasible_with_the_reason():
    world = window_world((-0.2, 1.2), (0.2, 1.6))                 # 0.4 m: the 0.5 m quadrotor cannot pass
    plan = plan_through_window(P, world, [-2.0, 0, 1.0], [2.0, 0, 1.0], duration=5.0, through=[0, 0, 1.4],
                               quad_radius=0.25, vias=2, dt=0.02, max_iter=20)
    assert not plan and plan.status is WindowStatus.INFEASIBLE and plan.reference is None
    assert "constraint" in plan.reason


def test_bad_window_input_is_named():
    with pytest.raises(InvalidInput, match="opening"):
        window_world((0.5, 1.0), (-0.5, 1.6))
    with pytest.raises(InvalidInput, match="vias"):
        plan_through_window(P, window_world((-0.5, 1.0), (0.5, 1.6)), [-2, 0, 1], [2, 0, 1], duration=4.0,
                            quad_radius=0.2, vias=0)


def test_continuation_passes_an_opening_lower_than_the_hanging_pair_with_the_cable_swung():
    """1.25 m opening, hanging stack L + r_Q + r_L + 2 c = 1.39 m: the pair passes only tilted."""
    from flatpilot.trajectory.payload_window import plan_by_lowering

    pair = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=1.0, load_radius=0.05)
    room = dict(room_lower=(-3.5, -2.0, 0.0), room_upper=(4.5, 2.0, 3.5))
    plan = plan_by_lowering(pair, [-0.9, 0, 1.3], [3.5, 0, 1.3], opening_lower=(-0.6, 1.2), opening_upper=(0.6, 2.45),
                            duration=3.0, quad_radius=0.25, start_top=2.5, steps=1, vias=4, dt=0.01,
                            clearance=0.045, max_iter=150, **room)
    assert plan.status is WindowStatus.SOLVED, plan.reason
    assert 1.25 < pair.cable_length + 0.25 + pair.load_radius
    world = window_world((-0.6, 1.2), (0.6, 2.45), **room)
    t = np.linspace(0, plan.reference.duration, 30_001)
    fs = payload_flat_state(plan.reference.load_outputs(t), pair)
    xq, xl = fs.quad_flat[:, :3], fs.ref[:, :3]
    dense = body_clearances(world, xq, xl, 0.25, pair.load_radius).min(axis=1)
    for k, name in enumerate(("quadrotor", "load", "cable")):
        assert 0.0 <= plan.clearance[name] <= dense[k]
    k = np.argmin(np.abs(xl[:, 0]))                            # the load in the wall's plane
    tilt = np.degrees(np.arccos((xq[k, 2] - xl[k, 2]) / pair.cable_length))
    assert tilt > 10.0 and xq[k, 0] > xl[k, 0]                 # the cable trails the accelerating load
    assert plan.feasibility.min_tension > 0.2 * pair.load_mass * 9.81

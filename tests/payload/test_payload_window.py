"""The window planner: clearance queries against brute force, a certified plan checked by dense
sampling, an opening the pair cannot pass reported as infeasible with the reason, bad openings
refused before any work."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.trajectory.payload_flatness import payload_flat_state
from flatpilot.trajectory.payload_window import (
    WindowStatus, body_clearances, plan_by_lowering, plan_through_window, window_world,
)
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


@pytest.fixture(scope="module")
def tall():
    world = window_world((-0.8, 0.6), (0.8, 2.2))
    plan = plan_through_window(P, world, [-2.0, 0, 1.0], [2.0, 0, 1.0], duration=5.0, quad_radius=0.25,
                               vias=3, dt=0.1)
    return world, plan


def test_a_plan_through_a_tall_opening_is_certified_in_continuous_time(tall):
    world, plan = tall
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
                               quad_radius=0.25, vias=2, dt=0.1, max_iter=5)
    assert not plan and plan.status is WindowStatus.INFEASIBLE and plan.reference is None
    assert "clearance" in plan.reason and "IPOPT" in plan.reason


def test_bad_window_input_is_named_before_any_work():
    with pytest.raises(InvalidInput, match="opening"):
        window_world((0.5, 1.0), (-0.5, 1.6))
    with pytest.raises(InvalidInput, match="vias"):
        plan_through_window(P, window_world((-0.5, 1.0), (0.5, 1.6)), [-2, 0, 1], [2, 0, 1], duration=4.0,
                            quad_radius=0.2, vias=0)
    for lower, upper, body in (((-0.2, 1.2), (0.2, 2.0), "quadrotor"), ((-0.5, 1.2), (0.5, 1.35), "load")):
        with pytest.raises(InvalidInput, match=f"opening_upper.*{body}"):
            plan_by_lowering(P, [-1, 0, 1], [2, 0, 1], opening_lower=lower, opening_upper=upper, duration=3.0,
                             quad_radius=0.25 if body == "quadrotor" else 0.02, start_top=2.5)


def test_lowering_starts_from_an_opening_lower_than_the_hanging_pair_and_tilts_the_cable():
    """1.3 m opening; the hanging stack L + r_Q + r_L + 2 c is 1.33 m: the pair passes only tilted."""
    pair = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=1.0, load_radius=0.05)
    room = dict(room_lower=(-3.5, -2.0, 0.0), room_upper=(4.5, 2.0, 3.5))
    plan = plan_by_lowering(pair, [-0.9, 0, 1.3], [3.5, 0, 1.3], opening_lower=(-0.6, 1.2), opening_upper=(0.6, 2.5),
                            duration=3.0, quad_radius=0.2, start_top=2.5, steps=0, vias=6, dt=0.03, max_iter=150,
                            **room)
    assert plan.status is WindowStatus.SOLVED, plan.reason
    assert 1.3 < pair.cable_length + 0.2 + pair.load_radius + 2 * 0.04
    world = window_world((-0.6, 1.2), (0.6, 2.5), **room)
    t = np.linspace(0, plan.reference.duration, 30_001)
    fs = payload_flat_state(plan.reference.load_outputs(t), pair)
    xq, xl = fs.quad_flat[:, :3], fs.ref[:, :3]
    dense = body_clearances(world, xq, xl, 0.2, pair.load_radius).min(axis=1)
    for k, name in enumerate(("quadrotor", "load", "cable")):
        assert 0.0 <= plan.clearance[name] <= dense[k]
    k = np.argmin(np.abs(xl[:, 0]))                            # the load in the wall's plane
    assert np.degrees(np.arccos((xq[k, 2] - xl[k, 2]) / pair.cable_length)) > 10.0

"""Collision queries: exact segment-box distances against dense sampling, polytope clipping, trajectories."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flatpilot.errors import InvalidInput
from flatpilot.world import (Bounds, Box, Polytope, World, check_trajectory, first_segment_hit, points_collide,
                             segment_box_distance, segments_collide)

coord = st.floats(-3, 3, allow_nan=False)
point3 = st.tuples(coord, coord, coord)


def dense_distance(p0, p1, box, samples=20001):
    s = np.linspace(0, 1, samples)[:, None]
    return box.distance(p0 + s * (p1 - p0)).min()


@given(point3, point3, st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)), st.floats(0.1, 1.5))
def test_segment_box_distance_is_exact(a, b, centre, half):
    p0, p1 = np.array(a), np.array(b)
    box = Box(np.array(centre) - half, np.array(centre) + half)
    exact = segment_box_distance(p0[None], p1[None], box.lower[None], box.upper[None])[0, 0]
    sampled = dense_distance(p0, p1, box)
    step = np.linalg.norm(p1 - p0) / 20000
    assert exact <= sampled + 1e-12 and sampled <= exact + step  # sampling can only overestimate


@given(point3, point3, st.floats(0.0, 1.0))
def test_swept_sphere_vs_box_matches_distance(a, b, radius):
    world = World(Bounds([-10] * 3, [10] * 3), [Box([-0.5, -0.5, -0.5], [0.5, 1.0, 0.25])])
    p0, p1 = np.array(a), np.array(b)
    dist = dense_distance(p0, p1, world.obstacles[0], 4001)
    hit = segments_collide(world, p0[None], p1[None], radius)[0]
    if dist <= radius - 1e-3:
        assert hit
    if dist > radius + np.linalg.norm(p1 - p0) / 4000 + 1e-9:
        assert not hit


@given(point3, point3, st.floats(0.0, 0.5))
def test_polytope_segment_is_exact_at_zero_radius_and_conservative_above(a, b, radius):
    tetra = Polytope.from_points([[0, 0, 0], [1.5, 0, 0], [0, 1.5, 0], [0, 0, 1.5]])
    world = World(Bounds([-10] * 3, [10] * 3), [tetra])
    p0, p1 = np.array(a), np.array(b)
    s = np.linspace(0, 1, 4001)[:, None]
    pts = p0 + s * (p1 - p0)
    touches = tetra.contains(pts).any()
    hit0 = segments_collide(world, p0[None], p1[None])[0]
    if touches:
        assert hit0
    if radius > 0:
        # A miss means every point is farther than the radius from a superset of the polytope.
        assert segments_collide(world, p0[None], p1[None], radius)[0] or tetra.distance(pts).min() > radius - 1e-9
        if hit0:
            assert segments_collide(world, p0[None], p1[None], radius)[0]


def test_polytope_clip_misses_near_corner_exactly():
    tetra = Polytope.from_points([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    world = World(Bounds([-5] * 3, [5] * 3), [tetra])
    p0, p1 = np.array([[0.6, 0.6, -1.0], [0.3, 0.3, -1.0]]), np.array([[0.6, 0.6, 2.0], [0.3, 0.3, 2.0]])
    assert segments_collide(world, p0, p1).tolist() == [False, True]


def test_bounds_count_as_walls_for_the_ball():
    world = World(Bounds([0, 0, 0], [10, 10, 4]), [])
    assert points_collide(world, [[5, 5, 0.1], [5, 5, 2]], radius=0.2).tolist() == [True, False]
    assert segments_collide(world, [[5, 5, 2]], [[5, 5, 3.9]], radius=0.2).tolist() == [True]


def test_first_segment_hit_of_a_polyline():
    world = World(Bounds([0, 0], [10, 10]), [Box([4, 4], [6, 6])])
    path = np.array([[1, 1], [1, 5], [3, 5], [5, 5.0], [9, 9]])
    assert first_segment_hit(world, path) == 2
    assert first_segment_hit(world, path[:3]) == -1


def circle(t):
    return np.stack([5 + 3 * np.cos(t), 5 + 3 * np.sin(t), np.full_like(t, 2.0)], axis=1)


def test_trajectory_guarantee_and_first_collision():
    pillar = World(Bounds([0, 0, 0], [10, 10, 4]), [Box([7.5, 4.5, 0], [8.5, 5.5, 4])])  # on the circle at t = 0
    hit = check_trajectory(pillar, circle, -1.0, 1.0, max_speed=3.0, radius=0.2, tolerance=0.01)
    assert hit.collides and hit.dt == pytest.approx(2 * 0.01 / 3.0)
    t = np.linspace(-1, 1, 200001)
    truth = t[~pillar.is_free(circle(t), 0.2)][0]
    # Free up to time - dt/2, and the sample nearest the true first contact already flags it.
    assert hit.time - hit.dt / 2 - 1e-5 <= truth <= hit.time + hit.dt / 2 + 1e-5
    assert np.allclose(hit.position, circle(np.array([hit.time]))[0])
    clear = check_trajectory(pillar, circle, 1.0, 5.0, max_speed=3.0, radius=0.2)
    assert not clear.collides and clear.time == np.inf and clear.position.shape == (0,)
    assert pillar.is_free(circle(np.linspace(1, 5, 100001)), 0.2).all()


def test_trajectory_argument_checks():
    world = World(Bounds([0, 0, 0], [10, 10, 4]), [])
    with pytest.raises(InvalidInput, match="t_start"):
        check_trajectory(world, circle, 1.0, 0.0, max_speed=1.0)
    with pytest.raises(InvalidInput, match="positions"):
        check_trajectory(world, lambda t: np.zeros((len(t), 2)), 0.0, 1.0, max_speed=1.0)

"""Certified clearance: every trajectory the repair accepts is clear at every instant.

Checked independently of the library's collision code: 100 random worlds of boxes and convex
polytopes; each accepted trajectory is evaluated at 10^6 instants and its distance to every
obstacle computed exactly (point-box in closed form; point-polytope as the nearest of the face,
edge and vertex projections that lie on the polytope), and its margin to the bounds.
"""

import numba as nb
import numpy as np
import pytest

from flatpilot.trajectory import min_snap_trajectory, trapezoidal_durations
from flatpilot.trajectory.extrema import norm_extrema
from flatpilot.trajectory.repair import collision_free_trajectory, first_colliding_segment
from flatpilot.world import Bounds, Box, Polytope, World, segments_collide

INSTANTS = 1_000_000


def box_distance(points, box):
    gap = np.maximum(np.maximum(box.lower - points, points - box.upper), 0.0)
    return np.sqrt(np.einsum("ij,ij->i", gap, gap))


def polytope_distance(points, poly):
    """Exact Euclidean distance from each point (M, 3) to a convex polytope, 0 inside."""
    A, b, V = poly.A, poly.b, poly.vertices
    slack = 1e-9 * (1.0 + np.abs(b).max())
    d = points @ A.T - b                                          # signed face distances (unit normals)
    best = np.where(np.all(d <= 0.0, axis=1), 0.0, np.inf)
    for f in range(len(A)):                                       # projections onto face planes
        q = points - d[:, f:f + 1] * A[f]
        on_polytope = np.all(q @ A.T <= b + slack, axis=1)
        best = np.where(on_polytope, np.minimum(best, np.abs(d[:, f])), best)
    on_face = np.abs(V @ A.T - b) <= slack                        # (V, F)
    for i in range(len(V)):                                       # edges: vertex pairs sharing two faces
        for j in range(i + 1, len(V)):
            if np.count_nonzero(on_face[i] & on_face[j]) >= 2:
                e = V[j] - V[i]
                s = np.clip((points - V[i]) @ e / (e @ e), 0.0, 1.0)
                best = np.minimum(best, np.linalg.norm(points - V[i] - s[:, None] * e, axis=1))
    for v in V:
        best = np.minimum(best, np.linalg.norm(points - v, axis=1))
    return best


def test_polytope_distance_is_exact_for_a_box():
    box = Box([0.0, 0.0, 0.0], [1.0, 2.0, 0.5])
    pts = np.random.default_rng(0).uniform(-2, 3, (5000, 3))
    np.testing.assert_allclose(polytope_distance(pts, box.to_polytope()), box_distance(pts, box), atol=1e-12)


@nb.njit(cache=True)
def _sweep(coef, breaks, times, lower, upper, normals, offsets, first_face, box_lo, box_hi, bound_lo, bound_hi,
           radius, near):
    """One pass over sorted times: position by Horner's rule, exact box distance, polytope face
    bounds, bounds margin.

    Returns (smallest box distance, smallest polytope lower bound among the unmarked points, capped
    at ``2 radius``, smallest bounds margin, number marked). Marks in ``near`` the indices where a
    polytope's face bound (a lower bound of the distance) does not clear ``radius``; a polytope
    whose bounding box is farther than ``radius`` is clear without its faces.
    """
    seg, count = 0, 0
    box_min2, poly_min, margin_min = np.inf, 2.0 * radius, np.inf
    r2 = radius * radius
    p = np.empty(3)
    for q in range(times.size):
        t = times[q]
        while seg < coef.shape[0] - 1 and t > breaks[seg + 1]:
            seg += 1
        h = t - breaks[seg]
        for d in range(3):
            acc = 0.0
            for k in range(coef.shape[1] - 1, -1, -1):
                acc = acc * h + coef[seg, k, d]
            p[d] = acc
            margin_min = min(margin_min, p[d] - bound_lo[d], bound_hi[d] - p[d])
        for o in range(lower.shape[0]):
            sq = 0.0
            for d in range(3):
                gap = max(lower[o, d] - p[d], 0.0, p[d] - upper[o, d])
                sq += gap * gap
            box_min2 = min(box_min2, sq)
        mark = False
        for k in range(box_lo.shape[0]):
            sq = 0.0
            for d in range(3):
                gap = max(box_lo[k, d] - p[d], 0.0, p[d] - box_hi[k, d])
                sq += gap * gap
            if sq > r2:
                continue
            face = -np.inf
            for f in range(first_face[k], first_face[k + 1]):
                face = max(face, normals[f, 0] * p[0] + normals[f, 1] * p[1] + normals[f, 2] * p[2] - offsets[f])
            if face <= radius:
                mark = True
            else:
                poly_min = min(poly_min, face)
        if mark:
            near[count] = q
            count += 1
    return np.sqrt(box_min2), poly_min, margin_min, count


def clearance(pos, times, world, radius):
    """Smallest obstacle distance and bounds margin of a position spline at sorted ``times``.

    Box distances in closed form; the polytope distance exactly (:func:`polytope_distance`)
    wherever a face bound (a lower bound of it) does not clear ``radius``; elsewhere that bound
    already proves the point clear. So the result is exact when it is ``<= radius`` and a
    lower bound above ``radius`` otherwise (at most ``2 radius`` from the polytopes).
    """
    polys = world.polytopes()
    lower, upper = world.box_arrays()
    normals = np.vstack([q.A for q in polys]) if polys else np.zeros((0, 3))
    offsets = np.concatenate([q.b for q in polys]) if polys else np.zeros(0)
    first_face = np.concatenate([[0], np.cumsum([len(q.b) for q in polys])]).astype(np.int64)
    aabb = np.array([q.aabb() for q in polys]).reshape(len(polys), 2, 3)
    near = np.empty(times.size, np.int64)
    box_min, poly_min, margin, count = _sweep(pos.local_coefficients(), pos.breakpoints, times, lower, upper,
                                              normals, offsets, first_face, aabb[:, 0], aabb[:, 1],
                                              world.bounds.lower, world.bounds.upper, radius, near)
    dist = min(box_min, poly_min)
    if count:
        points = pos.evaluate(times[near[:count]])
        for q in polys:
            dist = min(dist, float(polytope_distance(points, q).min()))
    return dist, margin


def random_world(rng):
    bounds = Bounds([0.0, 0.0, 0.0], [8.0, 8.0, 3.0])
    obstacles = []
    for _ in range(rng.integers(2, 6)):
        centre = rng.uniform([1.0, 1.0, 0.5], [7.0, 7.0, 2.5])
        if rng.random() < 0.5:
            half = rng.uniform(0.2, 1.0, 3)
            obstacles.append(Box(centre - half, centre + half))
        else:
            obstacles.append(Polytope.from_points(centre + rng.uniform(-0.9, 0.9, (10, 3))))
    return World(bounds, obstacles)


def random_waypoints(rng, world, radius):
    """A polyline whose straight segments are clear by ``radius`` plus 5 cm (the planner's promise)."""
    lo, hi = world.bounds.lower + radius + 0.1, world.bounds.upper - radius - 0.1
    for _ in range(50):
        start = rng.uniform(lo, hi)
        if world.is_free(start[None], radius + 0.05)[0]:
            break
    points = [start]
    for _ in range(200):
        if len(points) == 5:
            break
        nxt = rng.uniform(lo, hi)
        if world.is_free(nxt[None], radius + 0.05)[0] and not segments_collide(world, points[-1][None], nxt[None],
                                                                              radius + 0.05)[0]:
            points.append(nxt)
    return np.array(points)


def plan(w):
    return min_snap_trajectory(w, trapezoidal_durations(w, v_max=2.5, a_max=3.0))


def test_accepted_trajectories_are_clear_at_a_million_instants():
    rng = np.random.default_rng(14)
    accepted = repaired = 0
    for _ in range(100):
        world = random_world(rng)
        radius = float(rng.uniform(0.1, 0.3))
        w = random_waypoints(rng, world, radius)
        if len(w) < 3:
            continue
        result = collision_free_trajectory(w, world, radius, plan=plan, max_rounds=12)
        if not result.ok:
            continue
        accepted += 1
        repaired += result.rounds > 0
        traj = result.trajectory
        t = np.linspace(traj.t0, traj.t0 + traj.duration, INSTANTS)
        dist, margin = clearance(traj.position, t, world, radius)
        assert dist > radius and margin >= radius, (dist, margin, radius)
    assert accepted >= 60 and repaired >= 10                       # the test exercised the repair


def test_the_check_covers_the_trajectory_wherever_it_starts():
    # A trajectory on [5, 7] s that swings into a wall: checking [0, 2] s (the start held) misses it.
    world = World(Bounds([0, 0, 0], [10, 10, 3]), [Box([5.15, 0, 0], [6, 2, 3])])
    w = np.array([[1.0, 1.0, 1.0], [5.0, 1.0, 1.0], [5.0, 5.0, 1.0]])
    traj = min_snap_trajectory(w, times=[5.0, 6.0, 7.0])
    assert first_colliding_segment(traj, world, 0.1) is not None
    t = np.linspace(5.0, 7.0, 100001)
    assert clearance(traj.position, t, world, 0.1)[0] <= 0.1


@pytest.mark.parametrize("seed", range(5))
def test_segment_speed_bounds_are_the_exact_maxima(seed):
    rng = np.random.default_rng(seed)
    n = 6
    T = rng.choice([0.03, 0.3, 1.0, 3.0], n)
    w = np.cumsum(rng.normal(size=(n + 1, 3)), axis=0)
    pos = min_snap_trajectory(w, T).position
    lo, hi = norm_extrema(pos, 1)
    for i in range(n):
        t = np.linspace(pos.breakpoints[i], pos.breakpoints[i + 1], 200001)
        v = np.linalg.norm(pos.evaluate(t, 1), axis=1)
        assert v.max() <= hi[i] * (1 + 1e-12) and hi[i] - v.max() <= 1e-6 * hi[i]
        assert lo[i] <= v.min() + 1e-9 * hi[i]

"""Rasterization guarantee, cell/world mapping, clearance field, and the built-in worlds."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.planning import PlanStatus, plan_path
from flatpilot.world import (Bounds, Box, OccupancyGrid, Polytope, World, builtin_world, builtin_world_names,
                             rasterize, segments_collide)


def test_every_point_of_a_free_cell_is_clear_for_the_robot():
    world = World(Bounds([0, 0, 0], [4, 3, 2]), [
        Box([1, 1, 0], [1.6, 2.2, 1.3]), Polytope.from_points([[2.5, 0.3, 0.2], [3.6, 0.5, 0.1], [3.0, 2.0, 0.3], [3.0, 1.0, 1.7]]),
    ])
    radius, res = 0.2, 0.1
    grid = rasterize(world, res, radius)
    free = np.argwhere(grid.free)
    rng = np.random.default_rng(0)
    pick = free[rng.choice(len(free), 4000)]
    pts = grid.origin + (pick + rng.random(pick.shape)) * res  # anywhere inside the cells
    assert world.is_free(pts, radius).all()
    # ...and it is not absurdly conservative: cells whose centre is clear by a margin are free.
    centres = grid.cell_to_world(np.argwhere(grid.occupied))
    margin = np.minimum(world.distance(centres), world.bounds.margin(centres))
    assert np.all(margin <= radius + res * np.sqrt(3) / 2 + 1e-9)


def test_rasterize_grows_with_radius_and_validates():
    world = builtin_world("forest", seed=2)
    small, large = rasterize(world, 0.2, 0.1), rasterize(world, 0.2, 0.4)
    assert np.all(large.occupied >= small.occupied) and large.occupied.sum() > small.occupied.sum()
    with pytest.raises(InvalidInput, match="resolution"):
        rasterize(world, 0.0)
    with pytest.raises(InvalidInput, match="radius"):
        rasterize(world, 0.1, -1.0)


def test_radius_that_fills_the_map_gives_a_status():
    world = builtin_world("window")
    result = plan_path(world, [1.5, 3, 1], [8.5, 3, 1], radius=2.5, resolution=0.2)
    assert result.status is PlanStatus.INVALID_START and "no free cell" in result.message


def test_cell_world_round_trip_and_clearance():
    grid = OccupancyGrid(np.zeros((20, 10), bool), resolution=0.25, origin=[-1.0, 2.0])
    cells = np.array([[0, 0], [19, 9], [7, 3]])
    assert np.array_equal(grid.world_to_cell(grid.cell_to_world(cells)), cells)
    occupied = np.zeros((30, 30), bool)
    occupied[15, 15] = True
    clearance = OccupancyGrid(occupied, resolution=0.5).clearance()
    assert clearance[15, 15] == 0 and clearance[18, 19] == pytest.approx(0.5 * 5.0)


CASES = [(name, 3) for name in sorted(builtin_world_names())] + [(n, s) for n in ("forest", "maze", "rubble") for s in (0, 1)]


@pytest.mark.parametrize("name,seed", CASES)
def test_builtin_worlds_connect_start_and_goal(name, seed):
    world = builtin_world(name, seed=seed)
    start, goal = world.landmarks["start"], world.landmarks["goal"]
    result = plan_path(world, start, goal, radius=0.25, resolution=0.1, prune=True)
    assert result, result.message
    assert not segments_collide(world, result.points[:-1], result.points[1:], 0.25).any()
    assert np.allclose(result.points[0], start) and np.allclose(result.points[-1], goal)
    assert result.cost >= np.linalg.norm(goal - start) - 1e-9


def test_rubble_has_a_clear_flat_landing_pad():
    world = builtin_world("rubble", seed=0)
    pad = world.landmarks["pad"]
    assert world.bounds.size.tolist() == [10, 10, 4] and pad[2] == 0.0
    xy = np.stack(np.meshgrid(np.linspace(-0.7, 0.7, 15), np.linspace(-0.7, 0.7, 15)), -1).reshape(-1, 2)
    column = np.c_[xy + pad[:2], np.full(len(xy), 0.01)]
    assert world.distance(column).min() > 0.0
    assert len(world.polytopes()) >= 4 and len(world.boxes()) >= 4  # tilted slabs and broken walls


def test_builtin_worlds_are_seeded():
    a, b, c = builtin_world("forest", seed=1), builtin_world("forest", seed=1), builtin_world("forest", seed=2)
    assert [o.extents.tolist() for o in a.obstacles] == [o.extents.tolist() for o in b.obstacles]
    assert [o.extents.tolist() for o in a.obstacles] != [o.extents.tolist() for o in c.obstacles]
    with pytest.raises(InvalidInput, match="unknown"):
        builtin_world("volcano")


@pytest.mark.parametrize("occupied", [
    np.array([["0", "1"], ["1", "0"]]),             # strings: np.bool_ would call them all occupied
    np.array([[0.0, np.nan], [1.0, 0.0]]),          # NaN: would become occupied
    np.array([[0.0, 0.5], [1.0, 0.0]]),             # a probability is not an occupancy
    np.array([[0, 2], [1, 0]]),                     # integers other than 0 / 1
    np.array([[None, 1], [0, 0]], dtype=object),
])
def test_occupancy_of_other_types_is_refused(occupied):
    with pytest.raises(InvalidInput, match="occupied"):
        OccupancyGrid(occupied)


def test_boolean_and_zero_one_occupancy_agree():
    ints = np.array([[0, 1, 0], [1, 1, 0]], dtype=np.uint8)
    a, b = OccupancyGrid(ints), OccupancyGrid(ints.astype(bool))
    assert a.occupied.dtype == bool and np.array_equal(a.occupied, b.occupied)

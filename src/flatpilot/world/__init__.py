"""Worlds: obstacles, bounds, occupancy grids, collision queries and file formats.

See :mod:`flatpilot.world.shapes` (boxes, polytopes, unions), :mod:`flatpilot.world.world`,
:mod:`flatpilot.world.grid` and :mod:`flatpilot.world.rasterize` (occupancy grids),
:mod:`flatpilot.world.collision`, :mod:`flatpilot.world.files` (world JSON),
:mod:`flatpilot.world.movingai` (benchmark maps) and :mod:`flatpilot.world.builtin`.

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import builtin_world, rasterize, segments_collide
>>> world = builtin_world("rubble", seed=0)
>>> grid = rasterize(world, resolution=0.1, radius=0.2)      # conservative: free cells are safe
>>> grid.shape
(100, 100, 40)
>>> start, pad = world.landmarks["start"], world.landmarks["pad"]
>>> bool(segments_collide(world, start[None], (pad + [0, 0, 3.0])[None], radius=0.2)[0])
False
"""

from flatpilot.world.builtin import builtin_world, builtin_world_names
from flatpilot.world.collision import (
    TrajectoryCollision,
    check_trajectory,
    first_segment_hit,
    points_collide,
    segment_box_distance,
    segments_collide,
)
from flatpilot.world.files import read_world, world_from_dict, write_rotorpy_world, write_world
from flatpilot.world.grid import OccupancyGrid
from flatpilot.world.movingai import BenchmarkQueries, read_3dmap, read_3dscen, read_map, read_scen
from flatpilot.world.rasterize import rasterize
from flatpilot.world.shapes import Bounds, Box, Polytope, Union
from flatpilot.world.world import World

__all__ = [
    "Bounds", "Box", "Polytope", "Union", "World", "OccupancyGrid", "rasterize",
    "points_collide", "segments_collide", "segment_box_distance", "first_segment_hit",
    "check_trajectory", "TrajectoryCollision",
    "read_world", "world_from_dict", "write_world", "write_rotorpy_world",
    "read_map", "read_scen", "read_3dmap", "read_3dscen", "BenchmarkQueries",
    "builtin_world", "builtin_world_names",
]

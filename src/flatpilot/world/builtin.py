"""Built-in 3-D worlds for scenarios, each with a suggested ``start`` and ``goal`` landmark.

Every world's start and goal are free and connected for a robot of radius up to 0.25 m (the
tests plan between them on a 0.1 m grid). Worlds that use randomness take ``seed``; the others
ignore it.

=========  ======================  ===================  ===================
name       size (m)                start (m)            goal (m)
=========  ======================  ===================  ===================
empty      10 x 10 x 4             (1, 1, 1)            (9, 9, 3)
forest     20 x 10 x 4             (0.8, 5, 1.5)        (19.2, 5, 1.5)
window     10 x 6 x 4              (1.5, 3, 1)          (8.5, 3, 1)
maze       10 x 10 x 4             (1, 1, 1)            (9, 9, 3)
rubble     10 x 10 x 4             (1, 1, 1.5)          pad + (0, 0, 0.5)
swarm      8 x 8 x 3               (0.6, 4, 1.4)        (7.4, 4, 1.4)
=========  ======================  ===================  ===================

``rubble`` also carries ``landmarks["pad"]``: the centre of a flat, clear 1.4 m x 1.4 m landing
pad on the ground at (8, 8, 0).

Examples
--------
>>> world = builtin_world("window")
>>> world.landmarks["start"].tolist(), world.landmarks["goal"].tolist()
([1.5, 3.0, 1.0], [8.5, 3.0, 1.0])
>>> sorted(builtin_world_names())
['empty', 'forest', 'maze', 'rubble', 'swarm', 'window']
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.geometry import euler_zxy_to_rotmat
from flatpilot.world.shapes import Bounds, Box, Polytope
from flatpilot.world.world import World

__all__ = ["builtin_world", "builtin_world_names"]

_DESCRIPTIONS = {
    "empty": "10 x 10 x 4 m room without obstacles",
    "forest": "20 x 10 x 4 m field of seeded random pillars on a jittered 2 m lattice (gaps >= 1 m)",
    "window": "10 x 6 x 4 m room split by a wall with one 0.9 m x 0.9 m window",
    "maze": "10 x 10 x 4 m two-storey maze: seeded 5 x 5 perfect mazes joined by a hole in the ceiling",
    "rubble": "10 x 10 x 4 m collapsed building: tilted slabs, broken walls, debris and a landing pad",
    "swarm": "8 x 8 x 3 m hall with 20 seeded pillars on a jittered 4 x 5 lattice between x = 1.8 and 6.2 m",
}


def builtin_world_names() -> dict[str, str]:
    """Names of the built-in worlds mapped to a one-line description."""
    return dict(_DESCRIPTIONS)


def builtin_world(name: str, seed: int = 0) -> World:
    """A built-in world by name (see the module table for starts and goals).

    Parameters
    ----------
    name : str
        One of :func:`builtin_world_names`.
    seed : int, optional
        Seeds the random layout of ``forest``, ``maze``, ``rubble`` and ``swarm``.
    """
    builders = {"empty": _empty, "forest": _forest, "window": _window, "maze": _maze, "rubble": _rubble,
                "swarm": _swarm}
    if name not in builders:
        raise InvalidInput(f"builtin_world: unknown name {name!r}; known: {sorted(builders)}")
    return builders[name](np.random.default_rng(seed))


def _empty(rng) -> World:
    return World(Bounds([0, 0, 0], [10, 10, 4]), [], {"start": [1, 1, 1], "goal": [9, 9, 3]}, "empty")


def _forest(rng) -> World:
    pillars = []
    for x in np.arange(3.0, 18.0, 2.0):
        for y in np.arange(1.0, 10.0, 2.0):
            if rng.random() < 0.25:
                continue
            c = np.array([x, y]) + rng.uniform(-0.25, 0.25, 2)
            half = rng.uniform(0.15, 0.25, 2)
            pillars.append(Box([*(c - half), 0.0], [*(c + half), 4.0]))
    return World(Bounds([0, 0, 0], [20, 10, 4]), pillars, {"start": [0.8, 5, 1.5], "goal": [19.2, 5, 1.5]}, "forest")


def _swarm(rng) -> World:
    """20 full-height pillars on a jittered 4 x 5 lattice, x from 1.8 to 6.2 m; both ends stay clear."""
    pillars = []
    for i, x in enumerate((2.0, 3.3, 4.7, 6.0)):
        for y in np.arange(0.8, 8.0, 1.6) + (0.4 if i % 2 else -0.1):
            c = np.array([x, y]) + rng.uniform(-0.1, 0.1, 2)
            half = rng.uniform(0.1, 0.15, 2)
            pillars.append(Box([*(c - half), 0.0], [*(c + half), 3.0]))
    return World(Bounds([0, 0, 0], [8, 8, 3]), pillars, {"start": [0.6, 4, 1.4], "goal": [7.4, 4, 1.4]}, "swarm")


def _window(rng) -> World:
    wall = [
        Box([4.9, 0, 0], [5.1, 2.55, 4]), Box([4.9, 3.45, 0], [5.1, 6, 4]),
        Box([4.9, 2.55, 0], [5.1, 3.45, 1.55]), Box([4.9, 2.55, 2.45], [5.1, 3.45, 4]),
    ]
    return World(Bounds([0, 0, 0], [10, 6, 4]), wall, {"start": [1.5, 3, 1], "goal": [8.5, 3, 1]}, "window")


def _maze(rng) -> World:
    cell, thick, n = 2.0, 0.1, 5
    walls = [Box([0, 0, 1.9], [8, 10, 2.1]), Box([8, 0, 1.9], [10, 8, 2.1])]  # hole above (9, 9)
    for z0, z1 in ((0.0, 1.9), (2.1, 4.0)):
        for kind, i, j in _maze_walls(rng, n):
            if kind == "x":  # wall between cell (i, j) and (i + 1, j), along y
                x = (i + 1) * cell
                walls.append(Box([x - thick, j * cell, z0], [x + thick, (j + 1) * cell, z1]))
            else:
                y = (j + 1) * cell
                walls.append(Box([i * cell, y - thick, z0], [(i + 1) * cell, y + thick, z1]))
    return World(Bounds([0, 0, 0], [10, 10, 4]), walls, {"start": [1, 1, 1], "goal": [9, 9, 3]}, "maze")


def _maze_walls(rng, n):
    """Interior walls of a perfect maze on an n x n cell grid (randomized depth-first search)."""
    walls = {("x", i, j) for i in range(n - 1) for j in range(n)} | {("y", i, j) for i in range(n) for j in range(n - 1)}
    seen, stack = {(0, 0)}, [(0, 0)]
    while stack:
        i, j = stack[-1]
        options = [(a, b) for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1))
                   if 0 <= a < n and 0 <= b < n and (a, b) not in seen]
        if not options:
            stack.pop()
            continue
        a, b = options[rng.integers(len(options))]
        walls.discard(("x", min(i, a), j) if a != i else ("y", i, min(j, b)))
        seen.add((a, b))
        stack.append((a, b))
    return sorted(walls)


def _slab(center, size, roll, pitch, yaw) -> Polytope:
    """A box of ``size`` rotated by Z-X-Y Euler angles (rad) about its centre, as a polytope."""
    corners = np.array(np.meshgrid(*[[-s / 2, s / 2] for s in size], indexing="ij")).reshape(3, -1).T
    rot = euler_zxy_to_rotmat(roll, pitch, yaw)
    return Polytope.from_points(corners @ rot.T + center)


def _rubble(rng) -> World:
    pad = np.array([8.0, 8.0, 0.0])
    obstacles = [
        # Standing remains of the outer walls, broken at the top.
        Box([0.0, 4.0, 0.0], [0.3, 10.0, 2.2]), Box([3.0, 9.7, 0.0], [6.0, 10.0, 1.6]),
        # A broken interior wall with a breach at y in [4, 5.5].
        Box([4.5, 0.0, 0.0], [4.8, 4.0, 2.6]), Box([4.5, 5.5, 0.0], [4.8, 8.0, 1.8]),
        Box([4.5, 4.0, 0.0], [4.8, 5.5, 0.4]),
        # Collapsed floor slabs leaning on the rubble.
        _slab([2.5, 6.5, 0.8], [3.0, 1.8, 0.2], 0.5, 0.0, 0.3),
        _slab([7.0, 3.0, 0.9], [3.2, 2.0, 0.2], 0.0, -0.45, -0.2),
        _slab([6.5, 6.2, 1.0], [2.0, 1.2, 0.25], 0.35, 0.2, 1.0),
        # A fallen column.
        _slab([2.2, 2.8, 0.35], [2.6, 0.5, 0.5], 0.0, 0.0, 0.8),
    ]
    for _ in range(14):  # debris, kept off the start area and the landing pad
        while True:
            c = rng.uniform([0.5, 0.5], [9.5, 9.5])
            if np.linalg.norm(c - [1.0, 1.0]) > 1.5 and np.max(np.abs(c - pad[:2])) > 1.5:
                break
        size = rng.uniform([0.2, 0.2, 0.15], [0.7, 0.7, 0.6])
        obstacles.append(_slab([c[0], c[1], size[2] / 2], size, 0.0, 0.0, rng.uniform(0, np.pi)))
    marks = {"start": [1.0, 1.0, 1.5], "goal": pad + [0.0, 0.0, 0.5], "pad": pad}
    return World(Bounds([0, 0, 0], [10, 10, 4]), obstacles, marks, "rubble")

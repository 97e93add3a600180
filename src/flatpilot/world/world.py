"""A world: the bounds a robot must stay in, the obstacles inside them, and named landmarks.

Examples
--------
>>> import numpy as np
>>> world = World(Bounds([0, 0, 0], [10, 10, 4]), [Box([4, 0, 0], [5, 10, 4])])
>>> world.dim, len(world.obstacles)
(3, 1)
>>> world.is_free(np.array([[1.0, 1.0, 1.0], [4.5, 5.0, 1.0]])).tolist()
[True, False]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.world.shapes import Bounds, Box, Polytope, Union, _points

__all__ = ["World"]


@dataclass(frozen=True, eq=False)
class World:
    """Bounds plus obstacles (m).

    Parameters
    ----------
    bounds : Bounds
        Region the robot's whole body must stay inside.
    obstacles : sequence of Box, Polytope or Union
        Closed obstacles, same dimension as ``bounds``.
    landmarks : dict of str to array_like (d,), optional
        Named points, e.g. ``"start"``, ``"goal"``, ``"pad"`` (m).
    name : str, optional
        A label for reports.
    """

    bounds: Bounds
    obstacles: tuple = ()
    landmarks: dict = field(default_factory=dict)
    name: str = ""

    def __post_init__(self):
        if not isinstance(self.bounds, Bounds):
            raise InvalidInput(f"World: bounds must be a Bounds, got {type(self.bounds).__name__}")
        obstacles = tuple(self.obstacles)
        for i, obs in enumerate(obstacles):
            if not isinstance(obs, (Box, Polytope, Union)):
                raise InvalidInput(f"World: obstacle {i} is a {type(obs).__name__}, not a Box, Polytope or Union")
            if obs.dim != self.bounds.dim:
                raise InvalidInput(f"World: obstacle {i} is {obs.dim}-D in a {self.bounds.dim}-D world")
        marks = {str(k): check_array(f"landmarks[{k!r}]", v, shape=(self.bounds.dim,)) for k, v in self.landmarks.items()}
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "landmarks", marks)

    @property
    def dim(self) -> int:
        """Number of axes, 2 or 3."""
        return self.bounds.dim

    def boxes(self) -> list[Box]:
        """Every axis-aligned box among the obstacles (unions flattened)."""
        return [b for obs in self.obstacles for b in obs.boxes()]

    def polytopes(self) -> list[Polytope]:
        """Every polytope among the obstacles (unions flattened)."""
        return [q for obs in self.obstacles for q in obs.polytopes()]

    def box_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners of all boxes, each (B, d) (m)."""
        boxes = self.boxes()
        if not boxes:
            empty = np.zeros((0, self.dim))
            return empty, empty.copy()
        return np.array([b.lower for b in boxes]), np.array([b.upper for b in boxes])

    def distance(self, points) -> np.ndarray:
        """Distance (m) from each point (N, d) to the nearest obstacle, 0 inside one; (N,).

        Exact for boxes, a lower bound near polytope edges (see :mod:`flatpilot.world.shapes`);
        ``inf`` in a world without obstacles. The bounds are not obstacles here.
        """
        pts = _points(points, self.dim)
        dist = np.full(len(pts), np.inf)
        for obs in self.obstacles:
            dist = np.minimum(dist, obs.distance(pts))
        return dist

    def is_free(self, points, radius: float = 0.0) -> np.ndarray:
        """Whether a ball of ``radius`` (m) at each point is inside the bounds and clear; (N,) bool.

        Conservative: exact for boxes and bounds, may reject a point near a polytope's edge.
        """
        pts = _points(points, self.dim)
        return (self.bounds.margin(pts) >= radius) & (self.distance(pts) > radius)

    def with_landmarks(self, **points) -> "World":
        """A copy with landmarks added or replaced."""
        return World(self.bounds, self.obstacles, {**self.landmarks, **points}, self.name)

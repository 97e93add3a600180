"""What every planner returns: a status and, only on success, a path.

Examples
--------
>>> from flatpilot.planning import astar
>>> import numpy as np
>>> result = astar(np.ones((3, 3), bool), (0, 0), (2, 2))
>>> bool(result), result.status.name
(False, 'INVALID_START')
>>> result.points.shape
(0, 2)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

__all__ = ["PlanStatus", "GridPath", "SampledPath"]


class PlanStatus(enum.Enum):
    """How a planning query ended. Only ``FOUND`` carries a path."""

    FOUND = "found"
    NO_PATH = "no path"
    INVALID_START = "invalid start"
    INVALID_GOAL = "invalid goal"
    BUDGET_EXHAUSTED = "budget exhausted"


def _empty(dim: int, dtype) -> np.ndarray:
    return np.zeros((0, dim), dtype=dtype)


@dataclass(frozen=True, eq=False)
class GridPath:
    """The answer of a grid search.

    Attributes
    ----------
    status : PlanStatus
    cells : ndarray of int, shape (K, d)
        Cell indices from start to goal inclusive; ``(0, d)`` unless found.
    points : ndarray of float, shape (K, d)
        Cell centres in world coordinates (m); ``(0, d)`` unless found.
    cost : float
        Path length in world units (cell steps times the resolution, m); ``inf`` unless found.
    expansions : int
        Nodes taken off the open list (jump points for JPS).
    message : str
        Why the search ended, in words.
    """

    status: PlanStatus
    cells: np.ndarray
    points: np.ndarray
    cost: float
    expansions: int
    message: str = ""

    def __bool__(self) -> bool:
        return self.status is PlanStatus.FOUND

    @classmethod
    def failure(cls, status: PlanStatus, dim: int, message: str, expansions: int = 0) -> "GridPath":
        """A result without a path: empty ``(0, dim)`` arrays and infinite cost."""
        return cls(status, _empty(dim, np.int64), _empty(dim, float), float("inf"), expansions, message)


@dataclass(frozen=True, eq=False)
class SampledPath:
    """The answer of a sampling planner.

    Attributes
    ----------
    status : PlanStatus
    points : ndarray, shape (K, d)
        Waypoints from start to goal (m); ``(0, d)`` unless found.
    cost : float
        Polyline length (m); ``inf`` unless found.
    iterations : int
        Samples drawn.
    nodes : int
        Vertices in the tree or roadmap.
    message : str
    """

    status: PlanStatus
    points: np.ndarray
    cost: float
    iterations: int
    nodes: int
    message: str = ""

    def __bool__(self) -> bool:
        return self.status is PlanStatus.FOUND

    @classmethod
    def failure(cls, status: PlanStatus, dim: int, message: str, iterations: int = 0, nodes: int = 0) -> "SampledPath":
        """A result without a path: an empty ``(0, dim)`` array and infinite cost."""
        return cls(status, _empty(dim, float), float("inf"), iterations, nodes, message)

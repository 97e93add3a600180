"""Trivial references: hovering in place. Trajectories from :mod:`flatpilot.trajectory` are references too.

A reference has ``duration`` (s, ``inf`` when open-ended) and ``flat_outputs(t) -> (K, 18)``
(layout in :mod:`flatpilot.vehicles.layout`).

Examples
--------
>>> import numpy as np
>>> from flatpilot.sim import Hover
>>> Hover([0.0, 0.0, 1.0], yaw=0.5).flat_outputs(np.array([0.0, 3.0]))[:, [2, 15]]
array([[1. , 0.5],
       [1. , 0.5]])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import check_array
from flatpilot.vehicles.layout import FLAT_DIM, FLAT_POS, FLAT_YAW

__all__ = ["Hover", "evaluate_reference"]


@dataclass(frozen=True, eq=False)
class Hover:
    """Hold ``position`` (m) with heading ``yaw`` (rad) for ``duration`` (s, default open-ended)."""

    position: np.ndarray
    yaw: float = 0.0
    duration: float = float("inf")

    def __post_init__(self):
        object.__setattr__(self, "position", check_array("position", self.position, shape=(3,)))
        object.__setattr__(self, "yaw", float(check_array("yaw", self.yaw, shape=())))

    def flat_outputs(self, t) -> np.ndarray:
        """Flat outputs at times ``t`` (K,): constant position and yaw, zero derivatives; (K, 18)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((t.size, FLAT_DIM))
        out[:, FLAT_POS] = self.position
        out[:, FLAT_YAW] = self.yaw
        return out


def evaluate_reference(reference, t) -> np.ndarray:
    """``reference.flat_outputs(t)`` validated: shape (K, 18) and finite, or :class:`InvalidInput`."""
    if not hasattr(reference, "flat_outputs"):
        from flatpilot.errors import InvalidInput

        raise InvalidInput(f"reference: {type(reference).__name__} has no flat_outputs(t) method")
    return check_array("reference.flat_outputs(t)", reference.flat_outputs(t), shape=(len(t), FLAT_DIM))

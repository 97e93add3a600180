"""References for the simulator: anything with ``duration`` and ``flat_outputs(t)``.

:class:`Hover` (re-exported from :mod:`flatpilot.trajectory.primitives`) is the trivial one;
every trajectory of :mod:`flatpilot.trajectory` is a reference too.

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

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.trajectory.primitives import Hover
from flatpilot.vehicles.layout import FLAT_DIM

__all__ = ["Hover", "evaluate_reference"]


def evaluate_reference(reference, t) -> np.ndarray:
    """``reference.flat_outputs(t)`` validated: shape (K, 18) and finite, or :class:`InvalidInput`."""
    if not hasattr(reference, "flat_outputs"):
        raise InvalidInput(f"reference: {type(reference).__name__} has no flat_outputs(t) method")
    return check_array("reference.flat_outputs(t)", reference.flat_outputs(t), shape=(len(t), FLAT_DIM))

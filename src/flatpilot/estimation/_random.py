"""Per-vehicle random streams inside compiled kernels: splitmix64 (Steele, Lea, Flood, "Fast
splittable pseudorandom number generators", OOPSLA 2014) and Box-Muller normals.

The closed loop's estimator kernels receive arrays, not generators, so each vehicle keeps its
64-bit generator state in its estimator memory (a ``uint64`` view of one float64 slot), seeded
from :class:`numpy.random.SeedSequence`.

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation._random import normal, uniform
>>> state = np.array([42], dtype=np.uint64)
>>> u = [uniform(state) for _ in range(20000)]
>>> bool(0.49 < np.mean(u) < 0.51)
True
>>> z = np.array([normal(state) for _ in range(20000)])
>>> bool(abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03)
True
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["uniform", "normal"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@nb.njit(cache=True, error_model="numpy")
def uniform(state):
    """A uniform number in ``[0, 1)`` from the splitmix64 state ``state`` (1,) uint64 (advanced)."""
    s = state[0] + _GOLDEN
    state[0] = s
    z = (s ^ (s >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@nb.njit(cache=True, error_model="numpy")
def normal(state):
    """A standard normal number (Box-Muller on two uniforms) from ``state`` (1,) uint64."""
    u1 = 1.0 - uniform(state)                  # (0, 1]: the logarithm stays finite
    u2 = uniform(state)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)

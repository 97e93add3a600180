"""Per-vehicle random streams inside compiled kernels: splitmix64 (Steele, Lea, Flood, "Fast
splittable pseudorandom number generators", OOPSLA 2014) and normals by Marsaglia's polar method
(Marsaglia and Bray, "A convenient method for generating normal variables", SIAM Review 6(3),
1964): two independent standard normals per accepted point of the unit disc, without a
trigonometric function.

The closed loop's estimator kernels receive arrays, not generators, so each vehicle keeps its
64-bit generator state in its estimator memory (a ``uint64`` view of one float64 slot), seeded
from :class:`numpy.random.SeedSequence`.

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation._random import normal_pair, uniform
>>> state = np.array([42], dtype=np.uint64)
>>> u = [uniform(state) for _ in range(20000)]
>>> bool(0.49 < np.mean(u) < 0.51)
True
>>> z = np.array([normal_pair(state) for _ in range(20000)])
>>> bool(np.all(np.abs(z.mean(axis=0)) < 0.03) and np.all(np.abs(z.std(axis=0) - 1.0) < 0.03))
True
>>> bool(abs(np.corrcoef(z.T)[0, 1]) < 0.03)
True
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.kernels import LOOP_KERNEL

__all__ = ["uniform", "normal_pair"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@nb.njit(**LOOP_KERNEL)
def uniform(state):
    """A uniform number in ``[0, 1)`` from the splitmix64 state ``state`` (1,) uint64 (advanced)."""
    s = state[0] + _GOLDEN
    state[0] = s
    z = (s ^ (s >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@nb.njit(**LOOP_KERNEL)
def normal_pair(state):
    """Two independent standard normal numbers from ``state`` (1,) uint64 (polar method).

    A point ``(a, b)`` uniform in the square ``[-1, 1)^2`` is redrawn until ``0 < s = a^2 + b^2 < 1``
    (probability pi / 4 per try); then ``(a, b) sqrt(-2 ln(s) / s)`` are independent N(0, 1).
    """
    while True:
        a = 2.0 * uniform(state) - 1.0
        b = 2.0 * uniform(state) - 1.0
        s = a * a + b * b
        if 0.0 < s < 1.0:
            f = np.sqrt(-2.0 * np.log(s) / s)
            return a * f, b * f

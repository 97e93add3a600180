"""Per-vehicle random disturbances drawn from each vehicle's own seed: a vehicle's flight does not
depend on the batch it flies in, its position in it, or how many vehicles share the call.

The numbers are counter-based: draw ``c`` of stream ``s`` of seed ``seed`` is a pure function of
``(seed, s, c)`` (splitmix64 finalizer, Steele, Lea and Flood, OOPSLA 2014, applied to a key
mixed from the seed and the stream, plus ``c`` times the golden-ratio increment; two uniforms
give one normal by Box-Muller). No generator state is carried, so the same draw comes out in a
batch of one or of thousands, on any executor and in any chunking.

- :class:`SeededNoise`: an estimator kind (``seeded_noise``) that adds sensor noise to the true
  state inside the compiled loop, standard deviations and seed per vehicle: component ``i`` of
  step ``k`` is ``std_i * normal(seed, NOISE_STREAM, 14 k + i)`` (the attitude deviation halved on
  each quaternion component, as :class:`~flatpilot.sim.Disturbances` does).
- :func:`seeded_gusts`: Gauss-Markov gusts per vehicle (the AR(1) of
  :class:`~flatpilot.sim.Disturbances`: ``g_0 = sigma xi_0``,
  ``g_k = phi g_{k-1} + sigma sqrt(1 - phi^2) xi_k``, ``phi = exp(-dt / T)``; ``xi`` of axis ``j``
  at step ``k`` is ``normal(seed, GUST_STREAM, 4 k + j)``), computed in parallel over vehicles.

Examples
--------
>>> import numpy as np
>>> seeds = np.array([3, 8, 3])
>>> g = seeded_gusts(seeds, np.full(3, 0.5), 1.0, 0.01, 100, np.zeros((3, 3)))
>>> g.shape, bool(np.array_equal(g[0], g[2])), bool(np.array_equal(g[0], g[1]))
((3, 101, 3), True, False)
>>> z = np.array([normal(7, 0, c) for c in range(20000)])
>>> bool(abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03)
True
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.sim.kinds import NOISE_DIM, EstimatorKind, register_estimator

__all__ = ["normal", "SeededNoise", "seeded_gusts", "NOISE_STREAM", "GUST_STREAM", "MAX_SEED"]

#: Stream of the sensor noise and of the gusts (a vehicle's two sequences never overlap).
NOISE_STREAM, GUST_STREAM = 1, 2
#: Seeds are integers in ``[0, MAX_SEED]`` (exact in the float64 parameter row of the estimator).
MAX_SEED = 2**53

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@nb.njit(**LOOP_KERNEL)
def _mix(z):
    """The splitmix64 finalizer of a uint64."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@nb.njit(**LOOP_KERNEL)
def _uniform(key, counter):
    """A uniform number in ``(0, 1]`` from a stream key and a counter (53 random bits)."""
    z = _mix(key + np.uint64(counter + 1) * _GOLDEN)
    return (float(z >> np.uint64(11)) + 1.0) * (1.0 / 9007199254740992.0)


@nb.njit(**LOOP_KERNEL)
def _key(seed, stream):
    return _mix(_mix(np.uint64(seed) + _GOLDEN) ^ np.uint64(stream))


@nb.njit(**LOOP_KERNEL)
def _normal_pair(key, pair):
    """Normal draws ``2 pair`` and ``2 pair + 1`` of a stream (both Box-Muller outputs of two uniforms)."""
    radius = np.sqrt(-2.0 * np.log(_uniform(key, 2 * pair)))
    angle = 2.0 * np.pi * _uniform(key, 2 * pair + 1)
    return radius * np.cos(angle), radius * np.sin(angle)


@nb.njit(cache=True, error_model="numpy")
def _normal_keyed(key, counter):
    a, b = _normal_pair(key, counter // 2)
    return a if counter % 2 == 0 else b


@nb.njit(cache=True, error_model="numpy")
def normal(seed, stream, counter):
    """Standard normal draw ``counter`` (>= 0) of ``stream`` of ``seed`` (module docstring).

    Draws ``2 c`` and ``2 c + 1`` are the two Box-Muller outputs of uniforms ``2 c`` and ``2 c + 1``.
    """
    return _normal_keyed(_key(seed, stream), counter)


class SeededNoise:
    """Sensor noise drawn in the compiled loop from each vehicle's seed (module docstring).

    Parameters
    ----------
    std : array_like, shape (4,) or (N, 4)
        Standard deviations ``[position (m), velocity (m/s), attitude (rad), body rate (rad/s)]``,
        non-negative, one row for every vehicle or one per vehicle.
    seeds : array_like of int, shape (N,)
        Each vehicle's seed, in ``[0, MAX_SEED]``.
    """

    def __init__(self, std, seeds):
        seeds = np.asarray(seeds)
        if seeds.ndim != 1 or seeds.size == 0 or not np.issubdtype(seeds.dtype, np.integer):
            raise InvalidInput(f"seeds: expected a non-empty 1-D array of integers, got {seeds!r}")
        if seeds.min() < 0 or seeds.max() > MAX_SEED:
            raise InvalidInput(f"seeds: expected integers in [0, 2**53], got {int(seeds.min())}..{int(seeds.max())}")
        std = check_array("std", std)
        std = np.broadcast_to(np.atleast_2d(std), (seeds.size, 4)) if std.shape in ((4,), (1, 4)) else std
        if std.shape != (seeds.size, 4):
            raise InvalidInput(f"std: expected shape (4,) or ({seeds.size}, 4), got {std.shape}")
        if np.any(std < 0):
            raise InvalidInput("std: standard deviations must be non-negative")
        self.rows = np.ascontiguousarray(np.column_stack([std[:, :2], std[:, 2] / 2, std[:, 3], seeds.astype(float)]))

    def params(self) -> np.ndarray:
        """Per-vehicle rows ``[std_p, std_v, std_att / 2, std_w, seed]``, shape (N, 5)."""
        return self.rows


@nb.njit(**LOOP_KERNEL)
def seeded_noise_kernel(k, dt, x, noise, params, memory, inputs, out):
    """:class:`SeededNoise`: ``out = x`` plus this step's draws on the first 13 entries."""
    key = _key(np.int64(params[4]), NOISE_STREAM)
    for i in range(x.shape[0]):
        out[i] = x[i]
    for i in range(0, NOISE_DIM, 2):                 # draws 14 k .. 14 k + 12 (the pair's last one unused)
        s0 = _noise_std(params, i)
        s1 = _noise_std(params, i + 1) if i + 1 < NOISE_DIM else 0.0
        if s0 == 0.0 and s1 == 0.0:
            continue                                 # a pair without noise is not drawn (counters are fixed)
        a, b = _normal_pair(key, 7 * k + i // 2)
        out[i] += s0 * a
        if i + 1 < NOISE_DIM:
            out[i + 1] += s1 * b


@nb.njit(**LOOP_KERNEL)
def _noise_std(params, i):
    """The standard deviation of state entry ``i`` (< 13) in a :class:`SeededNoise` row."""
    return params[0] if i < 3 else params[1] if i < 6 else params[2] if i < 10 else params[3]


def seeded_gusts(seeds, gust_std, time_constant: float, dt: float, steps: int, mean_wind) -> np.ndarray:
    """Wind with Gauss-Markov gusts per vehicle on the grid ``k dt``, ``k = 0..steps``: (N, steps + 1, 3).

    Parameters
    ----------
    seeds : array_like of int, shape (N,)
        Each vehicle's seed, in ``[0, MAX_SEED]``.
    gust_std : array_like, shape (N,)
        Stationary standard deviation of each axis (m/s), non-negative.
    time_constant : float
        Correlation time ``T`` (s), positive.
    dt : float
        Grid step (s), positive.
    steps : int
        Number of steps.
    mean_wind : array_like, shape (N, 3)
        Mean wind per vehicle, world frame (m/s).
    """
    seeds = np.asarray(seeds, dtype=np.int64)
    sigma = np.ascontiguousarray(gust_std, dtype=float)
    mean = np.ascontiguousarray(mean_wind, dtype=float)
    if sigma.shape != seeds.shape or mean.shape != seeds.shape + (3,) or seeds.ndim != 1:
        raise InvalidInput(f"seeds, gust_std, mean_wind: expected shapes (N,), (N,), (N, 3); got "
                           f"{seeds.shape}, {sigma.shape}, {mean.shape}")
    if np.any(sigma < 0) or time_constant <= 0 or dt <= 0:
        raise InvalidInput("gust_std, time_constant, dt: expected gust_std >= 0 and positive time constant and step")
    out = np.empty((seeds.size, int(steps) + 1, 3))
    _gusts(seeds, sigma, np.exp(-dt / time_constant), mean, out)
    return out


@nb.njit(cache=True, error_model="numpy", parallel=True)
def _gusts(seeds, sigma, phi, mean, out):
    drive = np.sqrt(1.0 - phi * phi)
    for v in nb.prange(seeds.shape[0]):
        key = _key(seeds[v], GUST_STREAM)
        s = sigma[v]
        if s == 0.0:
            for k in range(out.shape[1]):
                for j in range(3):
                    out[v, k, j] = mean[v, j]
            continue
        for j in range(0, 3, 2):                     # axes (0, 1) from one pair of draws, axis 2 from the next
            a, b = _normal_pair(key, j // 2)
            out[v, 0, j] = s * a
            if j + 1 < 3:
                out[v, 0, j + 1] = s * b
        for k in range(1, out.shape[1]):
            for j in range(0, 3, 2):
                a, b = _normal_pair(key, 2 * k + j // 2)
                out[v, k, j] = phi * out[v, k - 1, j] + s * drive * a
                if j + 1 < 3:
                    out[v, k, j + 1] = phi * out[v, k - 1, j + 1] + s * drive * b
        for k in range(out.shape[1]):
            for j in range(3):
                out[v, k, j] += mean[v, j]


register_estimator(EstimatorKind(
    name="seeded_noise", cls=SeededNoise, memory=lambda est, x0: np.zeros((x0.shape[0], 1)),
    params=SeededNoise.params, output_dim=lambda est, n: n, kernel=seeded_noise_kernel))

"""Global-best particle swarm optimization with an ask/tell interface.

Each iteration ``k`` the swarm proposes positions ``x`` (:meth:`ParticleSwarm.ask`), somebody
evaluates them, and :meth:`ParticleSwarm.tell` takes the costs, updates the personal bests
``p_i`` and the global best ``g``, and moves every particle (Kennedy & Eberhart 1995, inertia
weight of Shi & Eberhart 1998)::

    v <- w_k v + c1 r1 (p_i - x) + c2 r2 (g - x),   r1, r2 ~ U(0, 1) per particle and dimension
    v <- clip(v, -v_max, v_max)                      v_max = velocity_clamp * (upper - lower)
    x <- x + v, then bound handling

``w_k`` is constant, or decreases linearly from ``w_start`` (first iteration) to ``w_end``
(iteration ``iterations - 1``). Bound handling ``"reflect"`` mirrors a particle that left the box
back inside and reverses that velocity component; ``"clip"`` stops it on the bound and zeroes
that component. Positions never leave ``[lower, upper]``.

Randomness comes from one seeded ``numpy.random.Generator`` (PCG64). The whole swarm, generator
included, is a plain dictionary of lists and numbers (:meth:`ParticleSwarm.state_dict`): saved
as JSON and restored with :meth:`ParticleSwarm.from_state`, a run continues bit for bit.

Why written here rather than taken from a library: the tuner needs ask/tell (the swarm is
evaluated as one batched simulation, possibly on other machines), an exact, serializable state
for checkpoints, and a fixed order of random draws so every executor gives identical results.
pyswarms owns its evaluation loop and has had no release since 2021; pymoo and nevergrad are
maintained and have ask/tell, but bring large dependency trees and their own state formats for
an algorithm of some forty lines.

Examples
--------
>>> import numpy as np
>>> from flatpilot.tuning.pso import ParticleSwarm
>>> swarm = ParticleSwarm(lower=[-5.0, -5.0], upper=[5.0, 5.0], particles=16, seed=1)
>>> for _ in range(100):
...     x = swarm.ask()
...     swarm.tell(np.sum((x - [1.0, -2.0]) ** 2, axis=1))
>>> np.round(swarm.best_position, 4).tolist(), bool(swarm.best_cost < 1e-8)
([1.0, -2.0], True)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = ["ParticleSwarm", "BOUND_HANDLING", "STATE_FORMAT"]

#: Accepted values of ``bound_handling``.
BOUND_HANDLING = ("reflect", "clip")

#: Format tag of :meth:`ParticleSwarm.state_dict`.
STATE_FORMAT = "flatpilot-pso-1"

_STATE_ARRAYS = ("positions", "velocities", "personal_best_positions", "personal_best_costs")


class ParticleSwarm:
    """A global-best particle swarm over the box ``[lower, upper]``.

    Parameters
    ----------
    lower, upper : array_like, shape (D,)
        Bounds of the search box, ``lower < upper`` componentwise, finite.
    particles : int
        Swarm size ``P`` (at least 1).
    inertia : float or (float, float)
        Constant inertia weight ``w``, or ``(w_start, w_end)`` for a linear decrease over
        ``iterations`` iterations (then ``iterations`` is required).
    cognitive, social : float
        Acceleration coefficients ``c1`` (towards the particle's own best) and ``c2`` (towards the
        swarm's best), non-negative.
    velocity_clamp : float
        Maximum speed per dimension as a fraction of the box width, in ``(0, 1]``.
    bound_handling : {"reflect", "clip"}
    iterations : int, optional
        Planned number of iterations (needed by a decreasing inertia weight).
    initial : array_like, shape (M, D), optional
        Known good positions (``M <= P``, inside the bounds) that replace the first ``M`` random
        initial positions, e.g. the default gains, so the result is never worse than them.
    seed : int or numpy.random.Generator
        Source of every random number (initial positions, velocities, ``r1``, ``r2``).

    The defaults (``w = 0.7298``, ``c1 = c2 = 1.49618``) are Clerc & Kennedy's (2002) constriction
    coefficients written as an inertia weight.

    Raises
    ------
    InvalidInput
        For empty, non-finite or inverted bounds, a swarm of fewer than one particle, or
        coefficients outside their ranges.
    """

    def __init__(self, lower, upper, particles: int, *, inertia=0.7298, cognitive: float = 1.49618,
                 social: float = 1.49618, velocity_clamp: float = 0.5, bound_handling: str = "reflect",
                 iterations: int | None = None, initial=None, seed=0):
        self.lower, self.upper = _check_bounds(lower, upper)
        self.particles = _check_count("particles", particles)
        self.inertia = _check_inertia(inertia, iterations)
        self.iterations = None if iterations is None else _check_count("iterations", iterations)
        self.cognitive = check_positive("cognitive", cognitive, allow_zero=True)
        self.social = check_positive("social", social, allow_zero=True)
        self.velocity_clamp = check_positive("velocity_clamp", velocity_clamp)
        if self.velocity_clamp > 1.0:
            raise InvalidInput(f"velocity_clamp: must be in (0, 1], got {velocity_clamp!r}")
        if bound_handling not in BOUND_HANDLING:
            raise InvalidInput(f"bound_handling: expected one of {', '.join(BOUND_HANDLING)}, got {bound_handling!r}")
        self.bound_handling = bound_handling
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(_check_seed(seed))
        width = self.upper - self.lower
        self.positions = self.lower + self.rng.random((self.particles, self.dimensions)) * width
        if initial is not None:
            seeds = self._check_initial(initial)
            self.positions[:len(seeds)] = seeds
        self.velocities = (2.0 * self.rng.random((self.particles, self.dimensions)) - 1.0) * self.max_velocity
        self.personal_best_positions = self.positions.copy()
        self.personal_best_costs = np.full(self.particles, np.inf)
        self.iteration = 0
        self.history: list[float] = []

    @property
    def dimensions(self) -> int:
        """Number of decision variables ``D``."""
        return self.lower.size

    @property
    def max_velocity(self) -> np.ndarray:
        """Velocity clamp per dimension, shape (D,), in the units of the decision variables."""
        return self.velocity_clamp * (self.upper - self.lower)

    @property
    def best_index(self) -> int:
        """Index of the particle whose personal best is the swarm's best."""
        return int(np.argmin(self.personal_best_costs))

    @property
    def best_position(self) -> np.ndarray:
        """Best position found so far, shape (D,)."""
        return self.personal_best_positions[self.best_index].copy()

    @property
    def best_cost(self) -> float:
        """Cost of :attr:`best_position` (``inf`` before the first :meth:`tell`)."""
        return float(self.personal_best_costs[self.best_index])

    def inertia_weight(self, iteration: int) -> float:
        """Inertia weight ``w`` used in the move after evaluating iteration ``iteration`` (0-based)."""
        if np.isscalar(self.inertia):
            return float(self.inertia)
        start, end = self.inertia
        frac = min(iteration / max(self.iterations - 1, 1), 1.0)
        return start + (end - start) * frac

    def ask(self) -> np.ndarray:
        """Positions to evaluate this iteration, shape (P, D) (a copy)."""
        return self.positions.copy()

    def tell(self, costs) -> None:
        """Record the costs of the positions of :meth:`ask` and move the swarm.

        Parameters
        ----------
        costs : array_like, shape (P,)
            Finite cost of each particle (lower is better).

        Raises
        ------
        InvalidInput
            When ``costs`` has the wrong shape or a non-finite entry.
        """
        f = check_array("costs", costs, shape=(self.particles,))
        improved = f < self.personal_best_costs
        self.personal_best_costs = np.where(improved, f, self.personal_best_costs)
        self.personal_best_positions[improved] = self.positions[improved]
        self.history.append(self.best_cost)
        self._move()
        self.iteration += 1

    def minimize(self, cost: Callable[[np.ndarray], np.ndarray], iterations: int | None = None) -> np.ndarray:
        """Run ``iterations`` ask/evaluate/tell rounds (default: the planned ``iterations``).

        Parameters
        ----------
        cost : callable
            ``cost(positions (P, D)) -> (P,)`` finite costs.

        Returns
        -------
        numpy.ndarray, shape (D,)
            :attr:`best_position`.
        """
        rounds = iterations if iterations is not None else self.iterations
        for _ in range(_check_count("iterations", rounds)):
            self.tell(cost(self.ask()))
        return self.best_position

    def state_dict(self) -> dict:
        """Everything needed to continue bit for bit, as JSON-compatible lists and numbers."""
        state = {
            "format": STATE_FORMAT,
            "lower": self.lower.tolist(), "upper": self.upper.tolist(),
            "particles": self.particles, "iterations": self.iterations,
            "inertia": self.inertia if np.isscalar(self.inertia) else list(self.inertia),
            "cognitive": self.cognitive, "social": self.social, "velocity_clamp": self.velocity_clamp,
            "bound_handling": self.bound_handling, "iteration": self.iteration, "history": list(self.history),
            "rng": self.rng.bit_generator.state,
        }
        for name in _STATE_ARRAYS:
            values = getattr(self, name)
            state[name] = [None if not np.isfinite(v) else v for v in values.tolist()] \
                if name == "personal_best_costs" else values.tolist()
        return state

    @classmethod
    def from_state(cls, state: dict) -> "ParticleSwarm":
        """Rebuild a swarm from :meth:`state_dict`.

        Raises
        ------
        InvalidInput
            When ``state`` is not a swarm state of this format or its arrays are inconsistent.
        """
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            raise InvalidInput(f"swarm state: expected format {STATE_FORMAT!r}")
        try:
            swarm = cls(state["lower"], state["upper"], state["particles"], inertia=_inertia_of(state["inertia"]),
                        cognitive=state["cognitive"], social=state["social"],
                        velocity_clamp=state["velocity_clamp"], bound_handling=state["bound_handling"],
                        iterations=state["iterations"], seed=0)
            swarm.rng.bit_generator.state = state["rng"]
            shape = (swarm.particles, swarm.dimensions)
            swarm.positions = check_array("swarm state positions", state["positions"], shape=shape)
            swarm.velocities = check_array("swarm state velocities", state["velocities"], shape=shape)
            swarm.personal_best_positions = check_array(
                "swarm state personal_best_positions", state["personal_best_positions"], shape=shape)
            costs = [np.inf if c is None else c for c in state["personal_best_costs"]]
            swarm.personal_best_costs = check_array("swarm state personal_best_costs", costs,
                                                    shape=(swarm.particles,), finite=False)
            swarm.iteration = _check_count("swarm state iteration", state["iteration"], allow_zero=True)
            swarm.history = [float(c) for c in state["history"]]
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, InvalidInput):
                raise
            raise InvalidInput(f"swarm state: missing or malformed entry ({exc})") from None
        if len(swarm.history) != swarm.iteration:
            raise InvalidInput("swarm state: history length differs from the iteration count")
        return swarm

    def _check_initial(self, initial):
        x = check_array("initial", initial, ndim=2)
        if x.shape[1] != self.dimensions or x.shape[0] > self.particles:
            raise InvalidInput(f"initial: expected shape (M <= {self.particles}, {self.dimensions}), got {x.shape}")
        if np.any(x < self.lower) or np.any(x > self.upper):
            raise InvalidInput("initial: positions must lie inside [lower, upper]")
        return x

    def _move(self) -> None:
        r1 = self.rng.random((self.particles, self.dimensions))
        r2 = self.rng.random((self.particles, self.dimensions))
        g = self.personal_best_positions[self.best_index]
        v = (self.inertia_weight(self.iteration) * self.velocities
             + self.cognitive * r1 * (self.personal_best_positions - self.positions)
             + self.social * r2 * (g - self.positions))
        vmax = self.max_velocity
        self.velocities = np.clip(v, -vmax, vmax)
        self.positions = self.positions + self.velocities
        self._enforce_bounds()

    def _enforce_bounds(self) -> None:
        below, above = self.positions < self.lower, self.positions > self.upper
        outside = below | above
        if self.bound_handling == "reflect":
            x = np.where(below, 2.0 * self.lower - self.positions, self.positions)
            x = np.where(above, 2.0 * self.upper - x, x)
            self.velocities = np.where(outside, -self.velocities, self.velocities)
        else:
            x = self.positions
            self.velocities = np.where(outside, 0.0, self.velocities)
        self.positions = np.clip(x, self.lower, self.upper)


def _check_bounds(lower, upper):
    lo = check_array("lower", lower, ndim=1)
    hi = check_array("upper", upper, ndim=1)
    if lo.size == 0:
        raise InvalidInput("lower: bounds are empty (no decision variables)")
    if lo.shape != hi.shape:
        raise InvalidInput(f"upper: expected shape {lo.shape} like lower, got {hi.shape}")
    inverted = np.flatnonzero(~(lo < hi))
    if inverted.size:
        i = int(inverted[0])
        raise InvalidInput(f"bounds: lower must be below upper in every dimension; dimension {i} has "
                           f"lower {float(lo[i])!r} >= upper {float(hi[i])!r}")
    return lo, hi


def _check_count(name, value, allow_zero=False):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < (0 if allow_zero else 1):
        least = "a non-negative" if allow_zero else "a positive"
        raise InvalidInput(f"{name}: expected {least} integer, got {value!r}")
    return int(value)


def _check_seed(seed):
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInput(f"seed: expected a non-negative integer or numpy Generator, got {seed!r}")
    return int(seed)


def _inertia_of(value):
    return tuple(value) if isinstance(value, (list, tuple)) else value


def _check_inertia(inertia, iterations):
    if isinstance(inertia, (tuple, list)):
        if len(inertia) != 2:
            raise InvalidInput(f"inertia: expected a number or (start, end), got {inertia!r}")
        if iterations is None:
            raise InvalidInput("iterations: required with a decreasing inertia weight (start, end)")
        return tuple(check_positive("inertia", w, allow_zero=True) for w in inertia)
    return check_positive("inertia", inertia, allow_zero=True)

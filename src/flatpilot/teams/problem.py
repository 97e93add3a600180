"""A team planning problem: robots as boxes with start and goal, a world, a time grid and limits.

Every robot ``r`` is an axis-aligned box of half widths ``half_size`` (m) around its position. It
starts at rest at ``start`` at time 0 and must be at rest at ``goal`` at the ``horizon`` (s). The
horizon is cut into ``n_steps = horizon / time_step`` equal steps; the knots ``t_k = k time_step``
(``k = 0 .. n_steps``) are where the mixed-integer program imposes the avoidance constraints.

Everything is checked here, before any solver starts (:class:`TeamProblem`).

Examples
--------
>>> from flatpilot.world import Bounds, Box
>>> robots = [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1]), TeamRobot("b", [3.5, 1, 1], [0.5, 1, 1])]
>>> problem = TeamProblem(Bounds([0, 0, 0], [4, 2, 2]), [Box([1.8, 0, 0], [2.2, 0.6, 2])], robots,
...                       horizon=4.0, time_step=0.5)
>>> problem.n_steps, problem.n_robots, problem.obstacles[0].n_faces
(8, 2, 6)
>>> TeamProblem(Bounds([0, 0, 0], [4, 2, 2]), [], robots, horizon=4.0, time_step=0.3)
Traceback (most recent call last):
...
flatpilot.errors.InvalidInput: time_step: 0.3 s does not divide the horizon 4 s (13.33 steps)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.teams.polyhedra import as_polyhedra

__all__ = ["TeamRobot", "TeamProblem", "DEFAULT_HALF_SIZE", "MIN_STEPS"]

#: Fewest time steps of a horizon: the trajectories (:mod:`flatpilot.teams.formulation`) keep
#: ``n_steps - 5`` free inputs per axis between rest at the start and rest at the goal.
MIN_STEPS = 6

#: Half widths (m) of the default robot box: a Crazyflie (0.046 m arms) with its rotors and room
#: to tilt, taller than wide where a neighbour's downwash would reach.
DEFAULT_HALF_SIZE = (0.1, 0.1, 0.15)


@dataclass(frozen=True, eq=False)
class TeamRobot:
    """One robot of the team.

    Parameters
    ----------
    name : str
        A unique label.
    start, goal : array_like, shape (3,)
        Positions (m) at rest at time 0 and at the horizon.
    half_size : array_like, shape (3,), optional
        Half widths (m) of the robot's box along x, y, z (default :data:`DEFAULT_HALF_SIZE`).
    vehicle : str, optional
        Parameter preset the robot flies with (``flatpilot.vehicles.preset``), default
        ``"crazyflie"``.
    """

    name: str
    start: np.ndarray
    goal: np.ndarray
    half_size: np.ndarray = DEFAULT_HALF_SIZE
    vehicle: str = "crazyflie"

    def __post_init__(self):
        label = f"robot {self.name!r}"
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "start", check_array(f"{label}: start", self.start, shape=(3,)))
        object.__setattr__(self, "goal", check_array(f"{label}: goal", self.goal, shape=(3,)))
        half = check_array(f"{label}: half_size", self.half_size, shape=(3,))
        if np.any(half <= 0):
            raise InvalidInput(f"{label}: half_size must be positive on every axis, got {half.tolist()}")
        object.__setattr__(self, "half_size", half)
        from flatpilot.vehicles import preset_names

        if self.vehicle not in preset_names():
            raise InvalidInput(f"{label}: vehicle must be one of the presets {preset_names()}, got {self.vehicle!r}")


@dataclass(frozen=True, eq=False)
class TeamProblem:
    """Robots, obstacles, bounds, time grid and limits of one team plan.

    Parameters
    ----------
    bounds : flatpilot.world.Bounds
        The region (m) every robot box must stay inside (3-D).
    obstacles : World or sequence of Box, Polytope, Union or ConvexPolyhedron
        Convex obstacles (a Union contributes its parts); a World's obstacles are taken.
    robots : sequence of TeamRobot
        At least one robot, unique names.
    horizon : float
        Duration (s) of every trajectory.
    time_step : float
        Spacing (s) of the knots; must divide ``horizon``.
    max_speed : float, optional
        Bound (m/s) on each velocity component at the knots, default 2.
    max_acceleration : float, optional
        Bound (m/s^2) on each acceleration component at the knots, default 5.
    clearance : float, optional
        Extra gap (m) the program keeps between boxes and to the bounds, default 0.05. The
        continuous check (:mod:`flatpilot.teams.checking`) uses half of it as its tolerance.

    Raises
    ------
    InvalidInput
        For a time step that does not divide the horizon (or leaves fewer than
        :data:`MIN_STEPS` steps), a goal out of reach at ``max_speed``
        within the horizon, a start or goal outside the bounds, a
        start or goal box meeting an obstacle, overlapping start (or goal) boxes, duplicate
        names, non-positive limits, or obstacles that are not convex 3-D polyhedra.
    """

    bounds: object
    obstacles: tuple
    robots: tuple
    horizon: float
    time_step: float
    max_speed: float = 2.0
    max_acceleration: float = 5.0
    clearance: float = 0.05

    def __post_init__(self):
        from flatpilot.world import Bounds

        if not isinstance(self.bounds, Bounds) or self.bounds.dim != 3:
            raise InvalidInput("bounds: expected 3-D flatpilot.world.Bounds")
        set_ = object.__setattr__
        set_(self, "obstacles", as_polyhedra(self.obstacles))
        set_(self, "robots", _check_robots(self.robots))
        set_(self, "horizon", check_positive("horizon", self.horizon))
        set_(self, "time_step", check_positive("time_step", self.time_step))
        _check_divides(self.horizon, self.time_step)
        if self.n_steps < MIN_STEPS:
            raise InvalidInput(f"time_step: {self.n_steps} steps over the horizon; at least {MIN_STEPS} are needed (a "
                               f"rest-to-rest chain of five integrators has n_steps - 5 free inputs per axis)")
        set_(self, "max_speed", check_positive("max_speed", self.max_speed))
        set_(self, "max_acceleration", check_positive("max_acceleration", self.max_acceleration))
        set_(self, "clearance", check_positive("clearance", self.clearance, allow_zero=True))
        self._check_reach()
        for which in ("start", "goal"):
            positions = np.array([getattr(r, which) for r in self.robots])
            self._check_inside(which, positions)
            self._check_clear_of_obstacles(which, positions)
            self._check_apart(which, positions)

    @property
    def n_robots(self) -> int:
        """Number of robots ``R``."""
        return len(self.robots)

    @property
    def n_steps(self) -> int:
        """Number of time steps ``K = horizon / time_step``."""
        return int(round(self.horizon / self.time_step))

    @property
    def knot_times(self) -> np.ndarray:
        """Knot times ``t_k = k time_step`` (s), shape (K + 1,)."""
        return self.time_step * np.arange(self.n_steps + 1)

    def position_box(self, robot: int) -> tuple[np.ndarray, np.ndarray]:
        """Where robot ``robot``'s centre may be: the bounds shrunk by its box and the clearance, (3,) each (m)."""
        inset = self.robots[robot].half_size + self.clearance
        return self.bounds.lower + inset, self.bounds.upper - inset

    def reachable_box(self, robot: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`position_box` cut by the displacements ``max_speed t`` from the start and
        ``max_speed (horizon - t)`` to the goal, per axis: shape (3,) each (m)."""
        lo, hi = self.position_box(robot)
        r = self.robots[robot]
        reach_start, reach_goal = self.max_speed * t, self.max_speed * (self.horizon - t)
        lo = np.maximum(lo, np.maximum(r.start - reach_start, r.goal - reach_goal))
        hi = np.minimum(hi, np.minimum(r.start + reach_start, r.goal + reach_goal))
        return lo, hi

    def _check_reach(self) -> None:
        for r in self.robots:
            need = np.max(np.abs(r.goal - r.start)) / self.horizon
            if need > self.max_speed:
                raise InvalidInput(f"robot {r.name!r}: start to goal needs {need:.3g} m/s on one axis over the horizon; "
                                   f"max_speed is {self.max_speed:g} m/s")

    def _check_inside(self, which, positions) -> None:
        for i, p in enumerate(positions):
            lo, hi = self.position_box(i)
            if np.any(p < lo - 1e-12) or np.any(p > hi + 1e-12):
                raise InvalidInput(f"robot {self.robots[i].name!r}: {which} {p.tolist()} puts its box outside the "
                                   f"bounds (with clearance {self.clearance} m)")

    def _check_clear_of_obstacles(self, which, positions) -> None:
        for i, p in enumerate(positions):
            for o, obstacle in enumerate(self.obstacles):
                if obstacle.separation(p[None], self.robots[i].half_size)[0] < self.clearance:
                    inside = "inside" if obstacle.separation(p[None], np.zeros(3))[0] <= 0 else "overlaps"
                    raise InvalidInput(f"robot {self.robots[i].name!r}: {which} {p.tolist()} {inside} obstacle {o} "
                                       f"(its box must stay {self.clearance} m clear)")

    def _check_apart(self, which, positions) -> None:
        for i in range(len(positions)):
            for j in range(i):
                gap = np.abs(positions[i] - positions[j]) - self.robots[i].half_size - self.robots[j].half_size
                if gap.max() < self.clearance:
                    raise InvalidInput(f"robots {self.robots[j].name!r} and {self.robots[i].name!r}: {which} boxes "
                                       f"overlap (or are closer than the clearance {self.clearance} m)")


def _check_robots(robots) -> tuple:
    robots = tuple(robots)
    if not robots:
        raise InvalidInput("robots: need at least one robot")
    for r in robots:
        if not isinstance(r, TeamRobot):
            raise InvalidInput(f"robots: expected TeamRobot entries, got {type(r).__name__}")
    names = [r.name for r in robots]
    if len(set(names)) != len(names):
        raise InvalidInput(f"robots: names must be unique, got {names}")
    return robots


def _check_divides(horizon, time_step) -> None:
    steps = horizon / time_step
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
        raise InvalidInput(f"time_step: {time_step:g} s does not divide the horizon {horizon:g} s ({steps:.2f} steps)")

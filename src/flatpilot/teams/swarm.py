"""A swarm problem: many robots, as ellipsoids, each from a start to a goal through a world's obstacles.

Robot ``r`` is the axis-aligned ellipsoid of semi-axes ``semi_axes`` (m) around its position for
the other robots (taller than wide: a quadrotor's downwash reaches below it), and the ball of
``radius`` (m) for the obstacles. The planner (:mod:`flatpilot.teams.swarm_planner`) keeps both
with an extra ``margin`` (m), so that tracking errors in flight stay inside it.

Discrete stage: the world rasterized at ``resolution`` for the inflated ball
(:func:`flatpilot.world.rasterize`, every point of a free cell is clear); each robot's start and
goal must lie in distinct free cells. Continuous stage: one polynomial piece per grid step of
``step_duration`` seconds.

Everything is checked here before any search (:class:`SwarmProblem`): more robots than free
cells, starts or goals inside (or too near) an obstacle or outside the bounds, two starts (or
two goals) whose ellipsoids overlap or that share a cell. :func:`swarm_problem` places a team in
a pattern: ``"swap"`` (both ends of the world trade places, the partners head-on), ``"circle"``
(antipodal points of a horizontal circle) or ``"random"`` (seeded distinct free cells).

Examples
--------
>>> problem = swarm_problem("swarm", 8, pattern="swap")
>>> problem.n_robots, problem.grid.shape
(8, (27, 27, 10))
>>> swarm_problem("swarm", 4, pattern="swap").with_goals([[0.6, 4.0, 1.4]] * 4)
Traceback (most recent call last):
...
flatpilot.errors.InvalidInput: goals: robots 'cf1' and 'cf2' overlap (their ellipsoids are 0 m apart, scaled distance 0 < 2)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = ["SwarmProblem", "swarm_problem", "PATTERNS", "DEFAULT_SEMI_AXES", "DEFAULT_RADIUS"]

#: Team patterns of :func:`swarm_problem`.
PATTERNS = ("swap", "circle", "random")
#: Semi-axes (m) of a Crazyflie's ellipsoid for the other robots: 0.1 m around, 0.25 m up and down.
DEFAULT_SEMI_AXES = (0.1, 0.1, 0.25)
#: Radius (m) of a Crazyflie's ball for the obstacles.
DEFAULT_RADIUS = 0.1


@dataclass(frozen=True, eq=False)
class SwarmProblem:
    """Robots with starts and goals in a world, and the planner's discretization.

    Parameters
    ----------
    world : flatpilot.world.World
        A 3-D world.
    starts, goals : array_like, shape (R, 3)
        Positions (m) at rest at the start and at the end.
    semi_axes : array_like, shape (3,), optional
        The robot ellipsoid against other robots (m), default :data:`DEFAULT_SEMI_AXES`.
    radius : float, optional
        The robot ball against obstacles and the bounds (m), default :data:`DEFAULT_RADIUS`.
    margin : float, optional
        Added to the semi-axes and the radius while planning (m), default 0.03.
    resolution : float, optional
        Grid cell edge (m), default 0.3; at least twice the planning semi-axis in x and y.
    step_duration : float, optional
        Seconds per grid step, default 0.5.
    names : sequence of str, optional
        Robot names, default ``cf1 .. cfR``.
    vehicle : str, optional
        Parameter preset every robot flies with, default ``"crazyflie"``.

    Raises
    ------
    InvalidInput
        See the module docstring.
    """

    world: object
    starts: np.ndarray
    goals: np.ndarray
    semi_axes: np.ndarray = DEFAULT_SEMI_AXES
    radius: float = DEFAULT_RADIUS
    margin: float = 0.03
    resolution: float = 0.3
    step_duration: float = 0.5
    names: tuple = ()
    vehicle: str = "crazyflie"
    grid: object = field(init=False, repr=False)

    def __post_init__(self):
        set_ = object.__setattr__
        if getattr(self.world, "dim", None) != 3:
            raise InvalidInput("world: expected a 3-D flatpilot.world.World")
        starts = check_array("starts", self.starts, ndim=2)
        if starts.shape[0] < 1 or starts.shape[1] != 3:
            raise InvalidInput(f"starts: expected shape (R, 3) with R >= 1, got {starts.shape}")
        goals = check_array("goals", self.goals, shape=starts.shape)
        set_(self, "starts", starts)
        set_(self, "goals", goals)
        axes = check_array("semi_axes", self.semi_axes, shape=(3,))
        if np.any(axes <= 0):
            raise InvalidInput(f"semi_axes: must be positive, got {axes.tolist()}")
        set_(self, "semi_axes", axes)
        set_(self, "radius", check_positive("radius", self.radius))
        set_(self, "margin", check_positive("margin", self.margin, allow_zero=True))
        set_(self, "resolution", check_positive("resolution", self.resolution))
        set_(self, "step_duration", check_positive("step_duration", self.step_duration))
        if self.resolution < 2 * (axes[:2].max() + self.margin):
            raise InvalidInput(f"resolution: {self.resolution:g} m is less than the planning ellipsoid's width "
                               f"{2 * (axes[:2].max() + self.margin):g} m (neighbouring cells would always conflict)")
        names = tuple(str(n) for n in self.names) or tuple(f"cf{i + 1}" for i in range(len(starts)))
        if len(names) != len(starts) or len(set(names)) != len(names):
            raise InvalidInput(f"names: expected {len(starts)} unique names, got {list(names)}")
        set_(self, "names", names)
        from flatpilot.vehicles import preset_names

        if self.vehicle not in preset_names():
            raise InvalidInput(f"vehicle: expected one of the presets {preset_names()}, got {self.vehicle!r}")
        from flatpilot.world import rasterize

        set_(self, "grid", rasterize(self.world, self.resolution, self.planning_radius))
        free_cells = int(self.grid.free.sum())
        if self.n_robots > free_cells:
            raise InvalidInput(f"starts: {self.n_robots} robots but the grid has only {free_cells} free cells "
                               f"({self.resolution:g} m cells clear for a {self.planning_radius:g} m ball)")
        for which, points in (("starts", starts), ("goals", goals)):
            self._check_clear(which, points)
            self._check_apart(which, points)
            self._check_cells(which, points)

    # ---- sizes ---------------------------------------------------------------------------
    @property
    def n_robots(self) -> int:
        """Number of robots ``R``."""
        return len(self.starts)

    @property
    def planning_semi_axes(self) -> np.ndarray:
        """Semi-axes (m) the planner keeps: ``semi_axes + margin``, shape (3,)."""
        return self.semi_axes + self.margin

    @property
    def planning_radius(self) -> float:
        """Radius (m) the planner keeps from obstacles: ``radius + margin``."""
        return self.radius + self.margin

    @cached_property
    def start_cells(self) -> np.ndarray:
        """Grid cells (R, 3) of the starts."""
        return self.grid.world_to_cell(self.starts)

    @cached_property
    def goal_cells(self) -> np.ndarray:
        """Grid cells (R, 3) of the goals."""
        return self.grid.world_to_cell(self.goals)

    def with_goals(self, goals) -> "SwarmProblem":
        """The same problem with other goals (checked again)."""
        return replace(self, goals=goals)

    # ---- checks --------------------------------------------------------------------------
    def _check_clear(self, which, points) -> None:
        clear = self.world.is_free(points, self.planning_radius)
        inside = (self.world.distance(points) <= 0) | ~self.world.bounds.contains(points)
        for r in np.flatnonzero(~clear):
            where = f"{which}: robot {self.names[r]!r} at {np.round(points[r], 6).tolist()}"
            if inside[r]:
                raise InvalidInput(f"{where} is inside an obstacle or outside the bounds")
            raise InvalidInput(f"{where} is closer than {self.planning_radius:g} m to an obstacle or the bounds")

    def _check_cells(self, which, points) -> None:
        cells = self.grid.world_to_cell(points)
        in_free = self.grid.is_free(cells)
        for r in np.flatnonzero(~in_free):
            raise InvalidInput(f"{which}: robot {self.names[r]!r} at {np.round(points[r], 6).tolist()} lies in a grid "
                               f"cell not wholly clear for a {self.planning_radius:g} m ball; move it away from "
                               f"obstacles or use a finer resolution")
        flat = np.ravel_multi_index(tuple(cells.T), self.grid.shape)
        _, first, counts = np.unique(flat, return_index=True, return_counts=True)
        if np.any(counts > 1):
            shared = flat[first[np.argmax(counts > 1)]]
            i, j = np.flatnonzero(flat == shared)[:2]
            raise InvalidInput(f"{which}: robots {self.names[i]!r} and {self.names[j]!r} share a "
                               f"{self.resolution:g} m grid cell; place them farther apart")

    def _check_apart(self, which, points) -> None:
        scaled = points / self.planning_semi_axes
        for i in range(len(points) - 1):
            d = np.linalg.norm(scaled[i + 1:] - scaled[i], axis=1)
            if np.any(d < 2.0):
                j = i + 1 + int(np.argmax(d < 2.0))
                raise InvalidInput(f"{which}: robots {self.names[i]!r} and {self.names[j]!r} overlap (their ellipsoids are "
                                   f"{np.linalg.norm(points[j] - points[i]):.3g} m apart, scaled distance "
                                   f"{d[j - i - 1]:.3g} < 2)")


def swarm_problem(world="swarm", n_robots: int = 8, *, pattern: str = "swap", seed: int = 0, **options) -> SwarmProblem:
    """A team of ``n_robots`` in a built-in (or given) world, placed in a pattern.

    Parameters
    ----------
    world : str or flatpilot.world.World
        A built-in world name (default ``"swarm"``) or a 3-D world.
    n_robots : int
        Team size, at least 1.
    pattern : {"swap", "circle", "random"}
        See the module docstring.
    seed : int
        Seeds the world's layout (for a name) and the ``"random"`` pattern.
    **options
        Passed to :class:`SwarmProblem` (``semi_axes``, ``radius``, ``margin``, ``resolution``,
        ``step_duration``, ``vehicle``).

    Returns
    -------
    SwarmProblem

    Raises
    ------
    InvalidInput
        For an unknown pattern or world, or more robots than the pattern has places.
    """
    from flatpilot.world import builtin_world, rasterize

    if pattern not in PATTERNS:
        raise InvalidInput(f"pattern: expected one of {PATTERNS}, got {pattern!r}")
    if isinstance(n_robots, bool) or not isinstance(n_robots, (int, np.integer)) or n_robots < 1:
        raise InvalidInput(f"n_robots: expected a positive integer, got {n_robots!r}")
    world = builtin_world(world, seed) if isinstance(world, str) else world
    axes = np.asarray(options.get("semi_axes", DEFAULT_SEMI_AXES), float) + options.get("margin", 0.03)
    resolution = float(options.get("resolution", 0.3))
    grid = rasterize(world, resolution, options.get("radius", DEFAULT_RADIUS) + options.get("margin", 0.03))
    layer = max(1, int(np.ceil(2.0 * axes[2] / resolution - 1e-9)))          # z cells between robots
    place = {"swap": _swap, "circle": _circle, "random": _random}[pattern]
    starts, goals = place(grid, int(n_robots), layer, np.random.default_rng(seed))
    centres = grid.cell_to_world
    return SwarmProblem(world, centres(starts), centres(goals), **options)


def _slots(free, layer) -> np.ndarray:
    """Free cells (N, 3) on every ``layer``-th z level counted from the lowest free one."""
    cells = np.argwhere(free)
    z0 = cells[:, 2].min()
    return cells[(cells[:, 2] - z0) % layer == 0]


def _swap(grid, n, layer, rng):
    free = grid.free
    slots = _slots(free, layer)
    lo, hi = slots[:, 0].min(), slots[:, 0].max()
    mirror = slots.copy()
    mirror[:, 0] = lo + hi - slots[:, 0]
    ok = free[tuple(mirror.T)] & (slots[:, 0] < (lo + hi) / 2)
    slots, mirror = slots[ok], mirror[ok]
    order = np.lexsort((slots[:, 1], slots[:, 2], slots[:, 0]))               # nearest the end first
    pairs = (n + 1) // 2
    if pairs > len(order):
        raise InvalidInput(f"n_robots: the swap pattern has room for {2 * len(order)} robots in this world, got {n}")
    column = np.flatnonzero(slots[order, 0] == slots[order[0], 0])
    take = order[np.round(np.linspace(0, len(column) - 1, pairs)).astype(int)] if pairs <= len(column) else order[:pairs]
    starts = np.concatenate([slots[take], mirror[take]])[:n]
    goals = np.concatenate([mirror[take], slots[take]])[:n]
    return starts, goals


def _circle(grid, n, layer, rng):
    """Free cells nearest to ``n`` points of a horizontal circle at mid height, and their antipodes."""
    slots = _slots(grid.free, layer)
    levels = np.unique(slots[:, 2])
    level = slots[slots[:, 2] == levels[len(levels) // 2]]
    if 2 * n > len(level):
        raise InvalidInput(f"n_robots: the circle pattern has room for {len(level) // 2} robots here, got {n}")
    centre = np.array(grid.shape[:2]) / 2.0 - 0.5
    radius = 0.4 * min(grid.shape[:2])
    angles = 2 * np.pi * np.arange(n) / n
    ring = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    taken = np.zeros(len(level), bool)
    starts, goals = [], []
    for point in ring:
        for target, out in ((point, starts), (2 * centre - point, goals)):
            d = np.linalg.norm(level[:, :2] - target, axis=1) + np.where(taken, np.inf, 0.0)
            k = int(np.argmin(d))
            taken[k] = True
            out.append(level[k])
    return np.array(starts), np.array(goals)


def _random(grid, n, layer, rng):
    slots = _slots(grid.free, layer)
    if 2 * n > len(slots):
        raise InvalidInput(f"n_robots: the random pattern has room for {len(slots) // 2} robots here, got {n}")
    picks = rng.choice(len(slots), size=2 * n, replace=False)
    return slots[picks[:n]], slots[picks[n:]]

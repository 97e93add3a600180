"""Built-in team problems: quadrotors swapping places through a narrow window, and crossing a field.

=================  ================================================================================
name               what
=================  ================================================================================
window_swap        a 6 x 4 x 3 m room split at x = 3 m by a wall (4 boxes) with one 0.5 m x 0.6 m
                   window, one robot wide: robots on each side trade places, one at a time
cluttered_field    an 8 x 6 x 3 m field of seeded pillars and tilted slabs (6 obstacles); robots
                   fly from x = 0.6 m to x = 7.4 m in reversed y order, so their paths cross
=================  ================================================================================

Both take 2 to 6 robots (default box :data:`~flatpilot.teams.problem.DEFAULT_HALF_SIZE`,
Crazyflies), start and end at rest, and default to a horizon that grows with the team.

Examples
--------
>>> problem = team_scenario("window_swap", n_robots=4)
>>> problem.n_robots, len(problem.obstacles), problem.horizon, problem.n_steps
(4, 4, 10.0, 20)
>>> sorted(team_scenario_names())
['cluttered_field', 'window_swap']
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.teams.problem import MIN_STEPS, TeamProblem, TeamRobot

__all__ = ["team_scenario", "team_scenario_names", "MAX_ROBOTS"]

#: Largest team the built-in scenarios place.
MAX_ROBOTS = 6

_DESCRIPTIONS = {
    "window_swap": "robots on both sides of a wall trade places through one narrow window",
    "cluttered_field": "robots cross a seeded field of pillars and tilted slabs on crossing paths",
}

#: (y, z) of the robot slots on each side of the window wall (m).
_WINDOW_SLOTS = np.array([[2.0, 1.5], [1.0, 1.0], [3.0, 2.0]])


def team_scenario_names() -> dict[str, str]:
    """Names of the built-in team scenarios mapped to a one-line description."""
    return dict(_DESCRIPTIONS)


def team_scenario(name: str = "window_swap", n_robots: int = 4, *, n_steps: int | None = None,
                  horizon: float | None = None, seed: int = 0) -> TeamProblem:
    """A built-in team problem.

    Parameters
    ----------
    name : str
        One of :func:`team_scenario_names`.
    n_robots : int
        Team size, 2 to :data:`MAX_ROBOTS`.
    n_steps : int, optional
        Time steps over the horizon (default 20).
    horizon : float, optional
        Duration (s); default ``6 + n_robots`` (window) or ``8`` (field) seconds.
    seed : int
        Seeds the field's obstacles; the window ignores it.

    Returns
    -------
    TeamProblem
    """
    if name not in _DESCRIPTIONS:
        raise InvalidInput(f"team scenario: unknown name {name!r}; known: {sorted(_DESCRIPTIONS)}")
    if not isinstance(n_robots, (int, np.integer)) or not 2 <= n_robots <= MAX_ROBOTS:
        raise InvalidInput(f"n_robots: expected an integer from 2 to {MAX_ROBOTS}, got {n_robots!r}")
    if n_steps is not None and (not isinstance(n_steps, (int, np.integer)) or n_steps < MIN_STEPS):
        raise InvalidInput(f"n_steps: expected an integer of at least {MIN_STEPS}, got {n_steps!r}")
    steps = 20 if n_steps is None else int(n_steps)
    if name == "window_swap":
        return _window_swap(int(n_robots), steps, 6.0 + n_robots if horizon is None else horizon)
    return _cluttered_field(int(n_robots), steps, 8.0 if horizon is None else horizon, seed)


def _window_swap(n, steps, horizon) -> TeamProblem:
    from flatpilot.world import Bounds, Box

    y0, y1, z0, z1 = 1.75, 2.25, 1.2, 1.8               # the window (m)
    wall = [Box([2.9, 0, 0], [3.1, y0, 3]), Box([2.9, y1, 0], [3.1, 4, 3]),
            Box([2.9, y0, 0], [3.1, y1, z0]), Box([2.9, y0, z1], [3.1, y1, 3])]
    left = (n + 1) // 2
    robots = []
    for i in range(n):
        slot = _WINDOW_SLOTS[i if i < left else i - left]
        near, far = (1.0, 5.0) if i < left else (5.0, 1.0)
        robots.append(TeamRobot(f"q{i}", [near, *slot], [far, *slot]))
    return TeamProblem(Bounds([0, 0, 0], [6, 4, 3]), wall, robots, horizon=horizon, time_step=horizon / steps)


def _cluttered_field(n, steps, horizon, seed) -> TeamProblem:
    from flatpilot.world import Bounds

    rng = np.random.default_rng(seed)
    ys = np.linspace(0.8, 5.2, n)
    zs = 1.0 + 0.5 * (np.arange(n) % 2)
    robots = [TeamRobot(f"q{i}", [0.6, ys[i], zs[i]], [7.4, ys[n - 1 - i], zs[n - 1 - i]]) for i in range(n)]
    obstacles = [_pillar(rng, x) for x in (2.2, 3.6, 5.0, 6.2)] + [_slab(rng, x) for x in (2.9, 4.4)]
    return TeamProblem(Bounds([0, 0, 0], [8, 6, 3]), obstacles, robots, horizon=horizon, time_step=horizon / steps)


def _pillar(rng, x):
    from flatpilot.world import Box

    y = rng.uniform(1.5, 4.5)
    half = rng.uniform(0.15, 0.3, 2)
    return Box([x - half[0], y - half[1], 0.0], [x + half[0], y + half[1], 3.0])


def _slab(rng, x):
    """A tilted 0.3 m thick slab across part of the field, as the convex hull of its corners."""
    from flatpilot.geometry import euler_zxy_to_rotmat
    from flatpilot.world import Polytope

    size = np.array([0.3, rng.uniform(1.2, 1.8), rng.uniform(1.0, 1.6)])
    centre = np.array([x, rng.uniform(1.5, 4.5), rng.uniform(0.9, 2.1)])
    corners = np.array(np.meshgrid(*[[-s / 2, s / 2] for s in size], indexing="ij")).reshape(3, -1).T
    rotation = euler_zxy_to_rotmat(rng.uniform(-0.4, 0.4), 0.0, rng.uniform(-0.6, 0.6))
    return Polytope.from_points(corners @ rotation.T + centre)

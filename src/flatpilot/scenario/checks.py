"""The checks a scenario passes before any search: each raises InvalidInput naming the key.

- :func:`mission_from_world`: a start or goal the mission leaves out comes from the world file
  (RotorPy course worlds carry them), else the key is named as missing;
- :func:`check_mission`: consecutive stops must differ; a landing goal must rest on the floor or
  on an obstacle's top;
- :func:`check_endpoints` / :func:`check_clearance`: inside the bounds, outside the obstacles,
  and free for the search itself: the same inflation (vehicle radius + safety margin) and, for a
  grid search, the same cell rule as :func:`flatpilot.world.rasterize`, so a point the search
  would refuse is refused here with the distance it has and the distance it needs;
- :func:`check_memory_needs` / :func:`check_flight_memory`: the search grid and the flight
  history against the memory limit of :mod:`flatpilot.scenario.memory` (the flight's duration
  bounded below by the straight path at top speed, before the trajectory exists).

Examples
--------
>>> import numpy as np
>>> from flatpilot.scenario import builtin_scenario
>>> from flatpilot.world import builtin_world
>>> planner = builtin_scenario("window").planner
>>> check_clearance(builtin_world("window"), "mission.start", np.array([4.75, 1.0, 1.0]), 0.1, planner)
Traceback (most recent call last):
...
flatpilot.errors.InvalidInput: mission.start: [4.75, 1.0, 1.0] is too close to an obstacle for the search: ...
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.scenario.memory import check_memory, grid_bytes, history_bytes

__all__ = ["mission_from_world", "check_mission", "check_endpoints", "check_clearance", "check_memory_needs",
           "check_flight_memory"]

GRID_PLANNERS = ("astar", "dijkstra", "jps")


def mission_from_world(s, world):
    """The scenario with the world file's ``start`` / ``goal`` where the mission gives none.

    Parameters
    ----------
    s : Scenario
    world : World
        Its ``landmarks`` may hold ``start`` and ``goal``.
    """
    changes = {}
    for key, given in (("start", bool(s.mission.start)), ("goal", s.mission.goal is not None)):
        if not given:
            if key not in world.landmarks:
                raise InvalidInput(f"mission.{key}: missing, and the world file {s.world.file} gives no {key}")
            changes[key] = tuple(float(v) for v in world.landmarks[key])
    return s.replace(mission=dataclasses.replace(s.mission, **changes)) if changes else s


_SUPPORT = 0.01  # m: how far below a landing goal the floor or an obstacle's top must be


def check_mission(world, mission):
    """Refuse a mission with nothing to fly, or a landing goal hanging in the air.

    Parameters
    ----------
    world : World
    mission : MissionSpec
    """
    stops = [("mission.start", mission.start)] + [(f"mission.waypoints[{i}]", p) for i, p in enumerate(mission.waypoints)]
    stops.append(("mission.goal", mission.goal))
    for (name_a, a), (name_b, b) in zip(stops[:-1], stops[1:]):
        if np.allclose(a, b, rtol=0.0, atol=1e-9):
            raise InvalidInput(f"{name_b}: {list(b)} is the same point as {name_a}; there is nothing to fly between them")
    if mission.land:
        goal = np.array(mission.goal)
        below = goal - [0.0, 0.0, _SUPPORT]
        on_floor = goal[2] - world.bounds.lower[2] <= _SUPPORT
        if not on_floor and world.distance(below[None])[0] > 0:
            raise InvalidInput(f"mission.goal: {goal.tolist()} is in mid-air, but land = true: put the goal on the floor "
                               f"(z = {world.bounds.lower[2]:g}) or on top of an obstacle, or set land = false")


def check_endpoints(world, mission, radius, planner):
    """Raise :class:`InvalidInput` naming ``mission.start`` / ``goal`` / ``waypoints`` when the search would refuse it.

    Parameters
    ----------
    world : World
    mission : MissionSpec
    radius : float
        The vehicle's collision radius (m).
    planner : PlannerSpec
    """
    start = np.array(mission.start)
    goal = np.array(mission.goal)
    points = [("mission.start", start)] + [(f"mission.waypoints[{i}]", np.array(p)) for i, p in enumerate(mission.waypoints)]
    if mission.land:
        approach = goal + [0.0, 0.0, planner.approach_height]
        if not world.bounds.contains(goal)[0]:
            raise InvalidInput(f"mission.goal: {goal.tolist()} is outside the world bounds")
        if world.distance(goal[None])[0] <= 0:
            raise InvalidInput(f"mission.goal: {goal.tolist()} is inside an obstacle")
        points.append(("mission.goal (its approach point above)", approach))
    else:
        points.append(("mission.goal", goal))
    for name, p in points:
        if not world.bounds.contains(p)[0]:
            raise InvalidInput(f"{name}: {p.tolist()} is outside the world bounds")
        if world.distance(p[None])[0] <= 0:
            raise InvalidInput(f"{name}: {p.tolist()} is inside an obstacle")
        check_clearance(world, name, p, radius, planner)


def check_clearance(world, name, p, radius, planner):
    """Refuse a point the search would refuse: the same inflation, and for a grid the same cell rule.

    A grid search marks a cell occupied when its centre is closer than ``radius + safety_margin``
    plus half a cell diagonal to an obstacle, or ``radius + safety_margin`` plus half a cell to
    the bounds (see :func:`flatpilot.world.rasterize`); a sampling planner tests the point itself.

    Parameters
    ----------
    world : World
    name : str
        The key of the point, for the message.
    p : ndarray (3,)
        The point (m).
    radius : float
        The vehicle's collision radius (m).
    planner : PlannerSpec
    """
    inflate = radius + planner.safety_margin
    needs = f"vehicle radius {radius:g} m + planner.safety_margin {planner.safety_margin:g} m"
    if planner.algorithm in GRID_PLANNERS:
        res = planner.resolution
        lower = world.bounds.lower
        centre = lower + (np.floor((p - lower) / res) + 0.5) * res
        to_obstacle, to_bounds = inflate + 0.5 * res * np.sqrt(world.dim), inflate + 0.5 * res
        needs += " + half a grid cell (diagonal)"
        where = f"its grid cell (centre {np.round(centre, 4).tolist()}, planner.resolution {res:g} m)"
    else:
        centre, to_obstacle, to_bounds, where = p, inflate, inflate, "it"
    margin = float(world.bounds.margin(centre[None])[0])
    distance = float(world.distance(centre[None])[0])
    if margin < to_bounds:
        raise InvalidInput(f"{name}: {p.tolist()} is too close to the world bounds for the search: {where} is "
                           f"{margin:.3g} m from them and needs {to_bounds:.3g} m ({needs}); move it inward or "
                           f"lower the radius, planner.safety_margin or planner.resolution")
    if distance <= to_obstacle:
        raise InvalidInput(f"{name}: {p.tolist()} is too close to an obstacle for the search: {where} is "
                           f"{distance:.3g} m from it and needs more than {to_obstacle:.3g} m ({needs}); move it, or "
                           f"lower the radius, planner.safety_margin or planner.resolution")


def check_memory_needs(world, s):
    """Refuse grids and flight histories estimated above the memory limit (see :mod:`.memory`).

    Parameters
    ----------
    world : World
    s : Scenario
    """
    if s.planner.algorithm in GRID_PLANNERS:
        check_memory("the search grid", grid_bytes(world.bounds.size, s.planner.resolution), "[planner] resolution")
    stops = [s.mission.start, *s.mission.waypoints, s.mission.goal]
    shortest = float(np.sum(np.linalg.norm(np.diff(np.array(stops, dtype=float), axis=0), axis=1)))
    duration = shortest / s.trajectory.v_max + s.simulation.settle_time
    check_flight_memory(duration, s.simulation.dt)


def check_flight_memory(duration: float, dt: float) -> None:
    """Refuse a flight of ``duration`` s at step ``dt`` s whose history would exceed the memory limit.

    Parameters
    ----------
    duration : float
    dt : float
    """
    check_memory("the flight history", history_bytes(duration, dt), "[simulation] dt")

"""Fly a team plan: every robot in one batched closed-loop simulation, then check its box in flight.

Each robot flies its preset (``TeamRobot.vehicle``) with the Lee SE(3) controller
(:class:`flatpilot.control.SE3Controller`) along its planned trajectory, all in one call of
:func:`flatpilot.sim.simulate`. The flown positions are then checked with
:func:`flatpilot.teams.checking.separations` at every recorded step (every ``dt * record_every``
s): no robot box may meet an obstacle, leave the bounds or meet another robot's box.

Examples
--------
>>> from flatpilot.teams import team_scenario, plan_team, fly_team
>>> plan = plan_team(team_scenario("window_swap", n_robots=2, n_steps=8), solver="highs", time_limit=30)
>>> flight = fly_team(plan)
>>> bool(flight), flight.result.positions.shape[1]
(True, 2)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_positive
from flatpilot.teams.checking import separations

__all__ = ["TeamFlight", "fly_team", "SwarmFlight", "fly_swarm"]


@dataclass(frozen=True, eq=False)
class TeamFlight:
    """A flown team plan; truthy when every robot completed and no box met anything.

    Attributes
    ----------
    result : flatpilot.sim.SimulationResult
        The batched simulation (vehicle axis in robot order).
    controller : str
        Name of the controller class flown.
    min_obstacle_gap, min_robot_gap, min_bounds_gap : float
        Smallest separation (m) in flight between a robot box and an obstacle, two robot boxes,
        and a robot box and the bounds (``inf`` when there is nothing to compare).
    contacts : tuple of str
        One line per (robot, obstacle), pair or bounds contact with its first time.
    completed : bool
        Whether every vehicle's simulation ended with ``ExitStatus.COMPLETE``.
    max_tracking_error : float
        Largest distance (m) between flown and planned position.
    """

    result: object
    controller: str
    min_obstacle_gap: float
    min_robot_gap: float
    min_bounds_gap: float
    contacts: tuple
    completed: bool
    max_tracking_error: float

    def __bool__(self) -> bool:
        return self.completed and not self.contacts

    def summary(self) -> dict:
        """JSON-friendly numbers of the flight."""
        return {"controller": self.controller, "completed": self.completed, "contacts": list(self.contacts),
                "min_obstacle_gap": self.min_obstacle_gap, "min_robot_gap": self.min_robot_gap,
                "min_bounds_gap": self.min_bounds_gap, "max_tracking_error": self.max_tracking_error}


def fly_team(plan, *, dt: float = 0.002, record_every: int = 5, hold: float = 1.0) -> TeamFlight:
    """Fly every robot of ``plan`` with SE(3) control in one batched simulation and check the boxes.

    Parameters
    ----------
    plan : TeamPlan
        A plan with trajectories.
    dt : float
        Simulation step (s).
    record_every : int
        Keep every ``record_every``-th step; the checks use the kept steps.
    hold : float
        Seconds simulated after the horizon, hovering at the goals.

    Returns
    -------
    TeamFlight
    """
    if plan.trajectories is None:
        raise InvalidInput(f"fly_team: the plan has no trajectories (status {plan.status.name})")
    dt = check_positive("dt", dt)
    hold = check_positive("hold", hold, allow_zero=True)
    from flatpilot.control import SE3Controller
    from flatpilot.sim import ExitStatus, simulate
    from flatpilot.vehicles import Quadrotor, preset

    problem = plan.problem
    params = [preset(r.vehicle) for r in problem.robots]
    result = simulate([Quadrotor(p) for p in params], [SE3Controller(p) for p in params], list(plan.trajectories),
                      duration=problem.horizon + hold, dt=dt, record_every=record_every)
    flown = np.swapaxes(result.positions, 0, 1)                                    # (R, S, 3)
    gaps = separations(problem, flown)
    planned = plan.positions(result.time)
    return TeamFlight(result, SE3Controller.__name__,
                      _smallest(gaps["obstacles"]), _smallest(gaps["robots"]), _smallest(gaps["bounds"]),
                      tuple(_contacts(problem, gaps, result.time)),
                      all(s is ExitStatus.COMPLETE for s in result.status),
                      float(np.max(np.linalg.norm(flown - planned, axis=2))))


def _smallest(values) -> float:
    return float(np.min(values)) if np.size(values) else float("inf")


def _contacts(problem, gaps, times) -> list[str]:
    names = [r.name for r in problem.robots]
    found = []
    for (r, o), row in _rows(gaps["obstacles"]):
        found.append((row, f"robot {names[r]!r} meets obstacle {o}"))
    pairs = [(i, j) for i in range(len(names)) for j in range(i + 1, len(names))]
    for p, row in enumerate(gaps["robots"]):
        found.append((row, f"robots {names[pairs[p][0]]!r} and {names[pairs[p][1]]!r} meet"))
    for r, row in enumerate(gaps["bounds"]):
        found.append((row, f"robot {names[r]!r} leaves the bounds"))
    return [f"{text} at t = {times[np.argmax(row <= 0)]:.3f} s" for row, text in found if np.any(row <= 0)]


def _rows(table):
    for r in range(table.shape[0]):
        for o in range(table.shape[1]):
            yield (r, o), table[r, o]


@dataclass(frozen=True, eq=False)
class SwarmFlight:
    """A flown swarm plan; truthy when every robot completed, no ellipsoids overlapped and no ball met an obstacle.

    Attributes
    ----------
    result : flatpilot.sim.SimulationResult
        The batched simulation (vehicle axis in robot order).
    min_pair_scaled : float
        Smallest ``|E^-1 (p_i - p_j)|`` of the flown positions at the recorded steps (2 touches).
    min_pair_distance : float
        Smallest distance (m) between two flown robot centres.
    min_clearance : float
        Smallest distance (m) from a flown centre to an obstacle, minus the robot radius.
    rmse : numpy.ndarray, shape (R,)
        Root-mean-square distance (m) between flown and planned position, per robot.
    completed : bool
        Whether every vehicle's simulation ended with ``ExitStatus.COMPLETE``.
    """

    result: object
    min_pair_scaled: float
    min_pair_distance: float
    min_clearance: float
    rmse: np.ndarray
    completed: bool

    def __bool__(self) -> bool:
        return self.completed and self.min_pair_scaled >= 2.0 and self.min_clearance > 0.0

    def summary(self) -> dict:
        """JSON-friendly numbers of the flight."""
        return {"completed": self.completed, "min_pair_scaled": self.min_pair_scaled,
                "min_pair_distance": self.min_pair_distance, "min_clearance": self.min_clearance,
                "rmse": self.rmse.tolist(), "max_rmse": float(self.rmse.max())}


def fly_swarm(plan, *, dt: float = 0.002, record_every: int = 5, hold: float = 1.0) -> SwarmFlight:
    """Fly every robot of a :class:`~flatpilot.teams.swarm_planner.SwarmPlan` in one batched simulation.

    Parameters
    ----------
    plan : SwarmPlan
        A plan with trajectories.
    dt : float
        Simulation step (s).
    record_every : int
        Keep every ``record_every``-th step; the distances use the kept steps.
    hold : float
        Seconds simulated after the makespan, hovering at the goals.

    Returns
    -------
    SwarmFlight
    """
    if plan.trajectories is None:
        raise InvalidInput(f"fly_swarm: the plan has no trajectories (status {plan.status.name})")
    dt = check_positive("dt", dt)
    hold = check_positive("hold", hold, allow_zero=True)
    from flatpilot.control import SE3Controller
    from flatpilot.sim import ExitStatus, simulate
    from flatpilot.vehicles import Quadrotor, preset

    problem = plan.problem
    params = preset(problem.vehicle)
    R = problem.n_robots
    result = simulate([Quadrotor(params)] * R, [SE3Controller(params)] * R, list(plan.trajectories),
                      duration=plan.makespan + hold, dt=dt, record_every=record_every)
    flown = np.swapaxes(result.positions, 0, 1)                                        # (R, S, 3)
    planned = np.stack([traj.position.evaluate(result.time) for traj in plan.trajectories])
    scaled, euclid = np.inf, np.inf
    for i in range(R - 1):
        delta = flown[i + 1:] - flown[i]
        scaled = min(scaled, float(np.linalg.norm(delta / problem.semi_axes, axis=2).min()))
        euclid = min(euclid, float(np.linalg.norm(delta, axis=2).min()))
    world = problem.world
    clearance = (float(world.distance(flown.reshape(-1, 3)).min()) - problem.radius) if world.obstacles else np.inf
    rmse = np.sqrt(np.mean(np.sum((flown - planned) ** 2, axis=2), axis=1))
    return SwarmFlight(result, scaled, euclid, clearance, rmse, all(s is ExitStatus.COMPLETE for s in result.status))

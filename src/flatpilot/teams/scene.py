"""The scene dictionary of a team plan (and its flight) for the report's plots and viewer.

Format of :mod:`flatpilot.viz.scene`: bounds, box obstacles as extents, other polyhedra as
vertices and faces, a goal marker per robot, and per robot its knot path, its planned trajectory
and (after :func:`~flatpilot.teams.fly_team`) its flown positions and attitudes.

Examples
--------
>>> from flatpilot.teams import team_scenario, team_scene
>>> scene = team_scene(team_scenario("cluttered_field", n_robots=2))
>>> len(scene["boxes"]), len(scene["polytopes"]), [m["name"] for m in scene["markers"]]
(4, 2, ['q0 goal', 'q1 goal'])
"""

from __future__ import annotations

import numpy as np

from flatpilot.viz import scene as build

__all__ = ["team_scene", "swarm_scene"]

#: Planned positions drawn per time step.
SAMPLES_PER_STEP = 10


def team_scene(problem_or_plan, flight=None, title: str | None = None) -> dict:
    """A JSON-friendly scene of a team problem, plan, or flown plan.

    Parameters
    ----------
    problem_or_plan : TeamProblem or TeamPlan
        A plan adds each robot's knot path and planned trajectory.
    flight : TeamFlight, optional
        Adds each robot's flown positions (m) and quaternions ``[x, y, z, w]``.
    title : str, optional

    Returns
    -------
    dict
        Keys ``title, bounds, boxes, polytopes, markers, robots, status``.
    """
    plan = problem_or_plan if hasattr(problem_or_plan, "trajectories") else None
    problem = plan.problem if plan is not None else problem_or_plan
    obstacles = problem.obstacles
    return build.build_scene(
        title or f"team of {problem.n_robots}", problem.bounds.extents,
        boxes=build.box_extents(o for o in obstacles if o.is_box),
        polytopes=[build.polytope_mesh(o.vertices, o.faces) for o in obstacles if not o.is_box],
        markers=[build.marker(f"{r.name} goal", r.goal, float(r.half_size.min()), robot=i)
                 for i, r in enumerate(problem.robots)],
        robots=[_robot(problem, plan, flight, i) for i in range(problem.n_robots)],
        status=_status(plan, flight))


def _robot(problem, plan, flight, i) -> dict:
    from flatpilot.vehicles import preset

    robot = problem.robots[i]
    params = preset(robot.vehicle)
    path = planned = flown = None
    if plan is not None and plan.trajectories is not None:
        t = np.linspace(0.0, problem.horizon, SAMPLES_PER_STEP * problem.n_steps + 1)
        path, planned = plan.states[i, :, :3], (t, plan.trajectories[i].evaluate(t))
    if flight is not None:
        states = flight.result.states[:, i]
        flown = (flight.result.time, states[:, 0:3], states[:, 6:10])
    return build.robot(robot.name, params.arm_length, params.frame, path=path, planned=planned, flown=flown)


def _status(plan, flight) -> str:
    if plan is None:
        return ""
    text = f"plan {plan.status.value}, {'clear' if plan.clear else 'not clear'}"
    if flight is not None:
        text += ", flight " + ("ok" if flight else "; ".join(flight.contacts) or "incomplete")
    return text


def swarm_scene(plan, flight=None, title: str | None = None) -> dict:
    """A JSON-friendly scene of a swarm plan (:func:`~flatpilot.teams.swarm_planner.plan_swarm`).

    Parameters
    ----------
    plan : SwarmPlan
    flight : SwarmFlight, optional
        Adds each robot's flown positions (m) and quaternions ``[x, y, z, w]``.
    title : str, optional

    Returns
    -------
    dict
        As :func:`team_scene`; each goal marker names its robot (``"robot"``: index) so that the
        viewer draws it in that robot's colour.
    """
    from flatpilot.teams.polyhedra import ConvexPolyhedron
    from flatpilot.vehicles import preset

    problem = plan.problem
    world = problem.world
    params = preset(problem.vehicle)
    robots = []
    for i, name in enumerate(problem.names):
        path = planned = flown = None
        if plan.trajectories is not None:
            t = np.linspace(0.0, plan.makespan, 4 * plan.trajectories[i].position.n_segments + 1)
            path = problem.grid.cell_to_world(plan.paths[i])
            planned = (t, plan.trajectories[i].position.evaluate(t))
        if flight is not None:
            states = flight.result.states[:, i]
            flown = (flight.result.time, states[:, 0:3], states[:, 6:10])
        robots.append(build.robot(name, params.arm_length, params.frame, path=path, planned=planned, flown=flown))
    status = f"plan {plan.status.value}"
    if flight is not None:
        status += ", flight " + ("clear" if flight else "failed")
    polytopes = (ConvexPolyhedron.from_obstacle(p) for p in world.polytopes())
    return build.build_scene(
        title or f"swarm of {problem.n_robots}", world.bounds.extents,
        boxes=build.box_extents(world.boxes()), polytopes=[build.polytope_mesh(o.vertices, o.faces) for o in polytopes],
        markers=[build.marker(f"{name} goal", goal, float(problem.radius), robot=i)
                 for i, (name, goal) in enumerate(zip(problem.names, problem.goals))],
        robots=robots, status=status)

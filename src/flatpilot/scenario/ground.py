"""The main job for a ground robot: a 2-D map, A* in C-space, a flat trajectory, tracking, parking.

A scenario with ``robot = "unicycle"`` (or ``"car"``, a kinematic car: ``[vehicle] wheelbase`` and
``max_steer``, flown by :func:`flatpilot.scenario.car_mission.fly_car_mission`) reads its mission as poses ``[x, y, theta]`` (m, m, rad)
and its world as a 2-D occupancy map: the built-in ``warehouse`` or a MovingAI ``.map`` file.
The chain itself is :func:`flatpilot.scenario.ground_mission.fly_ground_mission`.

Examples
--------
>>> grid = warehouse_map()
>>> grid.shape, grid.resolution
((160, 100), 0.1)
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InfeasibleProblem, InvalidInput

__all__ = ["warehouse_map", "build_map", "fly_ground"]

_MAPS = {"warehouse": "16 x 10 m warehouse: shelf rows, a dividing wall with two doors, parking bays"}


def warehouse_map(resolution: float = 0.1):
    """The built-in 2-D ``warehouse`` map (16 x 10 m) as an :class:`~flatpilot.world.OccupancyGrid`.

    Three rows of shelves in the west hall, a wall at x = 9 m with doors at y = 1-2.5 m and
    y = 7-8.5 m, and two parking bays (1 m wide, walls on three sides) on the east wall; the
    built-in ``warehouse`` scenario parks in the upper one, nose first into the bay facing +x.
    """
    from flatpilot.world import OccupancyGrid

    nx, ny = int(round(16 / resolution)), int(round(10 / resolution))
    occ = np.zeros((nx, ny), bool)

    def block(x0, x1, y0, y1):
        occ[int(round(x0 / resolution)):int(round(x1 / resolution)), int(round(y0 / resolution)):int(round(y1 / resolution))] = True

    for x in (2.5, 4.5, 6.5):                     # shelf rows with a gap in the middle
        block(x, x + 0.6, 1.5, 4.5)
        block(x, x + 0.6, 5.5, 8.5)
    block(9.0, 9.3, 0.0, 1.0)                      # dividing wall with two doors
    block(9.0, 9.3, 2.5, 7.0)
    block(9.0, 9.3, 8.5, 10.0)
    for y0 in (3.0, 6.0):                          # bays on the east wall: 1 m wide, 1.6 m deep
        block(14.4, 16.0, y0 - 0.15, y0)
        block(14.4, 16.0, y0 + 1.0, y0 + 1.15)
    block(11.5, 12.5, 4.2, 4.8)                    # a pallet in the east hall
    return OccupancyGrid(occ, resolution)


def build_map(spec):
    """The 2-D map a :class:`WorldSpec` names for a ground robot."""
    if spec.map:
        from flatpilot.world import OccupancyGrid, read_map
        from flatpilot.world.files import read_bytes

        read_bytes(spec.map, "MovingAI map file")  # missing, a folder or unreadable: named, before parsing
        grid = read_map(spec.map)
        return OccupancyGrid(grid.occupied, spec.map_resolution, grid.origin * spec.map_resolution)
    if spec.builtin in _MAPS:
        return warehouse_map()
    raise InvalidInput(f"world.builtin: a ground robot needs a 2-D map: one of {sorted(_MAPS)} or map = 'file.map', "
                       f"got {spec.builtin!r}")


def _check_pose(grid, name, pose):
    cell = grid.world_to_cell(np.array(pose[:2])[None])[0]
    if not grid.in_bounds(cell[None])[0]:
        raise InvalidInput(f"{name}: {list(pose)} is outside the map")
    if grid.occupied[tuple(cell)]:
        raise InvalidInput(f"{name}: {list(pose)} is inside an obstacle")


def _estimator(s):
    """The ``[estimation]`` filter of a ground scenario (or None) and the parking tolerances it allows."""
    if s.estimation.filter == "none":
        return None, {}
    from flatpilot.estimation.ground import GroundEstimator
    from flatpilot.estimation.setup import ground_sensors

    odometry, gps, rb = ground_sensors(s.estimation)
    estimator = GroundEstimator(s.estimation.filter, s.mission.start, odometry=odometry, gps=gps,
                                landmarks=s.estimation.landmarks, range_bearing=rb, seed=s.seed)
    # parking stops on the estimate: within half the accepted error, the rest is left to the filter
    return estimator, {"position_tol": 0.5 * s.mission.landing_tolerance, "heading_tol": 0.05}


def fly_ground(report):
    """Fill a :class:`~flatpilot.scenario.pipeline.FlightReport` for a ground-robot scenario."""
    from flatpilot.scenario.pipeline import MissionStatus
    from flatpilot.scenario.ground_mission import fly_ground_mission

    s = report.scenario
    grid = build_map(s.world)
    report.world = grid
    radius = s.vehicle.radius if s.vehicle.radius is not None else 0.25
    report.radius = radius
    _check_pose(grid, "mission.start", s.mission.start)
    _check_pose(grid, "mission.goal", s.mission.goal)
    report.target = np.array(s.mission.goal)
    estimator, tolerances = _estimator(s)
    try:
        if s.robot == "car":
            from flatpilot.scenario.car_mission import fly_car_mission

            result = fly_car_mission(grid, s.mission.start, s.mission.goal, footprint_radius=radius,
                                     wheelbase=s.vehicle.wheelbase, max_steer=s.vehicle.max_steer,
                                     v_max=s.trajectory.v_max, a_max=s.trajectory.a_max, dt=0.01,
                                     position_tol=0.5 * s.mission.landing_tolerance)
        else:
            result = fly_ground_mission(grid, s.mission.start, s.mission.goal, footprint_radius=radius,
                                        v_max=s.trajectory.v_max, a_max=s.trajectory.a_max, dt=0.01,
                                        estimator=estimator, **tolerances)
    except InfeasibleProblem as exc:
        report.status, report.message = MissionStatus.NO_PATH, str(exc)
        return report
    report.result = result
    report.waypoints = result.waypoints
    report.metrics.update({
        "goal_error": result.position_error, "heading_error": result.heading_error,
        "max_tracking_error": result.max_tracking_error, "min_clearance": result.min_clearance,
        "duration": float(result.time[-1]), "trajectory_duration": result.duration,
    })
    if estimator is not None:
        report.estimation = estimator
        report.metrics.update(estimation_rmse=estimator.estimation_rmse(), nees_mean=float(np.mean(estimator.nees())),
                              tracking_rmse=float(np.sqrt(np.mean(np.sum(
                                  (result.states[~result.parking, :2] - result.reference[~result.parking]) ** 2, axis=1)))))
    if not result.status:
        report.status, report.message = MissionStatus.COLLIDED, "the footprint touched an obstacle"
    elif (not result.reached_goal and estimator is None) or result.position_error > s.mission.landing_tolerance:
        report.status = MissionStatus.MISSED_GOAL
        report.message = f"parked {result.position_error:.3f} m / {result.heading_error:.3f} rad from the goal pose"
    else:
        verb = "arrived" if s.robot == "car" else "parked"
        report.message = (f"{verb} {100 * result.position_error:.2f} cm and {np.degrees(result.heading_error):.2f} deg "
                          f"from the goal pose after {result.time[-1]:.1f} s, no collision")
    return report

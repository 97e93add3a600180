"""C-space planning and flight of a ground robot: map -> A* -> flat trajectory -> tracking -> parking.

:func:`fly_ground_mission` runs the whole chain for a unicycle-type robot with a disc footprint
on a 2-D occupancy grid:

1. inflate the map by the footprint (:func:`inflate`) plus half a cell diagonal, so that every
   point within half a diagonal of a free cell centre (every point of a segment between
   8-connected free centres) keeps the footprint clear;
2. A* on the inflated grid (:func:`flatpilot.planning.astar`);
3. prune the cell path by line of sight (:func:`flatpilot.planning.shortcut`), with exact
   point-to-cell distances;
4. fit a cubic spline through the waypoints, tangent to the start and goal headings, and insert
   mid-way points where it comes too close to an obstacle;
5. time it with a quintic rest-to-rest profile at the shortest duration that respects the speed,
   acceleration and yaw-rate limits (:func:`flatpilot.trajectory.timed_path.minimum_duration`);
6. track it with the flat-output PD law on the dynamically extended unicycle, RK4
   (:func:`track_flat_reference`);
7. park at the goal pose with the Aicardi Lyapunov law, RK4, backing in when the goal is behind
   (:func:`park_at_pose`).

Units: m, s, rad. Poses ``[x, y, theta]``.

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import OccupancyGrid
>>> from flatpilot.scenario.ground_mission import fly_ground_mission
>>> occupied = np.zeros((40, 30), bool)
>>> occupied[18:22, :20] = True                              # a wall with a gap at the top
>>> grid = OccupancyGrid(occupied, resolution=0.1)
>>> result = fly_ground_mission(grid, [0.5, 0.5, 0.0], [3.5, 0.5, -np.pi / 2], footprint_radius=0.15)
>>> result.status.name, result.reached_goal
('COMPLETE', True)
"""


from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flatpilot.control.ground import AicardiPoseController, FlatPDTracker
from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array, check_positive
from flatpilot.planning.astar import astar
from flatpilot.planning.prune import shortcut
from flatpilot.sim.ground import ParkingRun, TrackingRun, park_at_pose, pose_errors, track_flat_reference
from flatpilot.sim.result import ExitStatus
from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling, minimum_duration
from flatpilot.world.grid import OccupancyGrid
from flatpilot.world.inflation import DistanceField, check_planar_grid, inflate, obstacle_distance

__all__ = ["GroundMissionResult", "fly_ground_mission", "plan_ground_path", "mission_result"]


@dataclass(frozen=True, eq=False)
class GroundMissionResult:
    """Everything :func:`fly_ground_mission` planned and flew.

    Attributes
    ----------
    status : ExitStatus
        ``COMPLETE``, or ``COLLIDED`` when the footprint touched an obstacle cell (or the map
        border) along the executed trajectory.
    time : numpy.ndarray, shape (K,)
        Recorded times (s), tracking then parking.
    states : numpy.ndarray, shape (K, 3)
        Executed poses ``[x, y, theta]``.
    inputs : numpy.ndarray, shape (K, 2)
        Applied ``[v, w]`` (m/s, rad/s) over each step, ``[v, phi]`` (m/s, rad) for the car
        (:func:`flatpilot.scenario.car_mission.fly_car_mission`); the last row repeats.
    parking : numpy.ndarray of bool, shape (K,)
        True from the moment the Lyapunov law takes over.
    reference : numpy.ndarray, shape (K, 2)
        Planned position at each time (the goal position while parking).
    grid, cspace : OccupancyGrid
        The map and its inflation by the footprint (what A* searched).
    cell_path : numpy.ndarray, shape (M, 2)
        A*'s cell-centre path (m), from the start to the goal position.
    waypoints : numpy.ndarray, shape (W, 2)
        Pruned (and repaired) waypoints the spline passes through.
    path : SplinePath
        The geometric path.
    duration : float
        Time allotted to the tracked trajectory (s).
    goal : numpy.ndarray, shape (3,)
    footprint_radius : float
    position_error, heading_error : float
        Final distance to the goal (m) and heading error (rad, absolute).
    max_tracking_error : float
        Largest distance between robot and reference during tracking (m).
    min_clearance : float
        Smallest distance from the robot's centre to an obstacle cell or the map border, minus the
        footprint (m); distances beyond three cells past the footprint are not resolved.
    reached_goal : bool
        Final errors within the requested tolerances.
    """

    status: ExitStatus
    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    parking: np.ndarray
    reference: np.ndarray
    grid: OccupancyGrid
    cspace: OccupancyGrid
    cell_path: np.ndarray
    waypoints: np.ndarray
    path: SplinePath
    duration: float
    goal: np.ndarray
    footprint_radius: float
    position_error: float
    heading_error: float
    max_tracking_error: float
    min_clearance: float
    reached_goal: bool

    def plot(self, path=None, **kwargs):
        """Map, inflated map, A* path, waypoints, plan and executed poses.

        Delegates to :func:`flatpilot.viz.ground.plot_ground_mission`; writes an image when
        ``path`` is given and returns the matplotlib figure.
        """
        from flatpilot.viz.ground import plot_ground_mission

        return plot_ground_mission(self, path=path, **kwargs)


def fly_ground_mission(grid: OccupancyGrid, start, goal, *, footprint_radius: float, v_max: float = 0.5,
                       a_max: float = 0.5, w_max: float = 1.5, kp: float = 4.0, kd: float = 4.0,
                       pose_gains: tuple[float, float, float] = (1.0, 6.0, 8.0), dt: float = 0.01,
                       park_time: float = 20.0, position_tol: float = 1e-3,
                       heading_tol: float = 1e-2, estimator=None) -> GroundMissionResult:
    """Plan a unicycle from ``start`` to ``goal`` on a map, fly it, and park at the goal pose.

    Parameters
    ----------
    grid : OccupancyGrid
        2-D map (True = occupied); the outside counts as a wall.
    start, goal : array_like, shape (3,)
        Poses ``[x, y, theta]`` (m, m, rad).
    footprint_radius : float
        Radius of the disc that contains the robot (m), ``>= 0``.
    v_max, a_max, w_max : float, optional
        Speed (m/s), acceleration (m/s^2) and yaw-rate (rad/s) limits of the planned trajectory.
    kp, kd : float, optional
        Flat-output PD gains (1/s^2, 1/s).
    pose_gains : (float, float, float), optional
        ``(k1, k2, k3)`` of the Aicardi parking law. Near the goal ``rho`` decays at the rate
        ``k1`` and the angles at the roots of ``s^2 + k2 s + k1^2 k3``; the default (1, 6, 8) puts
        those at -2 and -4, so the heading settles before the position reaches rounding level.
    dt : float, optional
        RK4 step (s).
    park_time : float, optional
        Longest parking phase (s).
    position_tol, heading_tol : float, optional
        Parking ends within these (m, rad).
    estimator : object, optional
        Fly on estimates: a :class:`flatpilot.estimation.ground.GroundEstimator` (see
        :func:`track_flat_reference`); parking then ends when the *estimate* is within the
        tolerances.

    Returns
    -------
    GroundMissionResult

    Raises
    ------
    InvalidInput
        Bad arguments; a goal within one cell of the start (no path to plan).
    InfeasibleProblem
        Start or goal inside the inflated obstacles or off the map, no path, or no smooth
        collision-free fit through the path.
    """
    check_planar_grid(grid)
    start = check_array("start", start, shape=(3,))
    goal = check_array("goal", goal, shape=(3,))
    radius = check_positive("footprint_radius", footprint_radius, allow_zero=True)
    dt = check_positive("dt", dt)
    if np.hypot(*(goal[:2] - start[:2])) < grid.resolution:
        raise InvalidInput(
            f"goal: {goal.tolist()} lies on top of the start {start.tolist()} (closer than one cell): there is no "
            "path to plan; for a small move with a different heading use park_at_pose (which cannot turn in "
            "place: it needs the positions to differ)")
    cspace, cell_path, waypoints, path = plan_ground_path(grid, start, goal, radius)
    duration = minimum_duration(path, v_max=v_max, a_max=a_max, w_max=w_max, profile="quintic")
    timed = TimedPath(path, TimeScaling(path.duration, duration, "quintic"))
    track = track_flat_reference(timed, start, tracker=FlatPDTracker(kp=kp, kd=kd), dt=dt, estimator=estimator)
    park = park_at_pose(track.states[-1, :3], goal, law=AicardiPoseController(*pose_gains), dt=dt,
                        max_time=park_time, position_tol=position_tol, heading_tol=heading_tol, estimator=estimator)
    return mission_result(grid, cspace, cell_path, waypoints, path, duration, goal, radius, track, park,
                   position_tol, heading_tol)


def plan_ground_path(grid: OccupancyGrid, start, goal, radius: float):
    """A* in C-space, pruning and a collision-free spline from pose ``start`` to pose ``goal``.

    Parameters
    ----------
    grid : OccupancyGrid
        2-D map; the outside counts as a wall.
    start, goal : numpy.ndarray, shape (3,)
        Poses (m, m, rad); the spline leaves and arrives along their headings.
    radius : float
        Footprint radius (m).

    Returns
    -------
    (OccupancyGrid, numpy.ndarray, numpy.ndarray, SplinePath)
        The inflated map, A*'s cell path (M, 2), the pruned waypoints (W, 2) and the path.
    """
    cspace = inflate(grid, radius + grid.resolution * math.sqrt(0.5))
    cell_path = _search(cspace, start[:2], goal[:2])
    clear = _clearance_test(grid, radius)
    waypoints = shortcut(cell_path, lambda a, b: _segments_clear(a, b, clear, grid.resolution / 4))
    path, waypoints = _fit_path(waypoints, cell_path, start[2], goal[2], clear, grid.resolution / 4)
    return cspace, cell_path, waypoints, path


def _search(cspace: OccupancyGrid, start, goal) -> np.ndarray:
    cells = cspace.world_to_cell(np.stack([start, goal]))
    for name, point, cell in (("start", start, cells[0]), ("goal", goal, cells[1])):
        if not cspace.in_bounds(cell)[0]:
            raise InfeasibleProblem(f"{name} {point.tolist()} is off the map")
        if cspace.occupied[tuple(cell)]:
            raise InfeasibleProblem(f"{name} {point.tolist()} is inside the obstacles inflated by the footprint")
    found = astar(cspace, cells[0], cells[1])
    if not found:
        raise InfeasibleProblem(
            f"no path from start to goal on the inflated map: {found.status.value} {found.message}".rstrip())
    return _drop_duplicates(np.vstack([start, found.points[1:-1], goal]))


def _clearance_test(grid, radius):
    field, reach = DistanceField(grid, border_is_wall=True), radius + grid.resolution
    return lambda points: field.query(points, reach) >= radius


def _segments_clear(a, b, clear, step):
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    length = np.linalg.norm(b - a, axis=1)
    n = int(np.ceil(length.max() / step)) + 1
    s = np.linspace(0.0, 1.0, max(n, 2))
    samples = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]
    return clear(samples.reshape(-1, 2)).reshape(len(a), -1).all(axis=1)


def _fit_path(waypoints, cell_path, start_heading, goal_heading, clear, step, repairs: int = 8):
    """Spline through the waypoints, tangent to the headings; insert mid-way points where it collides."""
    for headings in ((start_heading, goal_heading), (None, None)):
        points = waypoints
        for _ in range(repairs):
            path = SplinePath.through(points, start_heading=headings[0], goal_heading=headings[1])
            s = np.linspace(0.0, path.duration, max(int(path.duration / step), 2))
            hits = ~clear(path.evaluate(s))
            if not hits.any():
                return path, points
            knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
            bad = np.unique(np.clip(np.searchsorted(knots, s[hits]) - 1, 0, len(points) - 2))
            points = np.insert(points, bad + 1, 0.5 * (points[bad] + points[bad + 1]), axis=0)
        path = SplinePath.through(cell_path, start_heading=headings[0], goal_heading=headings[1])
        s = np.linspace(0.0, path.duration, max(int(path.duration / step), 2))
        if clear(path.evaluate(s)).all():
            return path, cell_path
    raise InfeasibleProblem("no smooth collision-free path through the grid path (the corridor is too tight "
                            "for a spline; lower the footprint or refine the map)")


def mission_result(grid, cspace, cell_path, waypoints, path, duration, goal, radius, track: TrackingRun,
                   park: ParkingRun, position_tol, heading_tol) -> GroundMissionResult:
    """Join a tracking run and a parking run into a :class:`GroundMissionResult`, judged on the map.

    The status is ``DIVERGED`` for a non-finite pose, ``COLLIDED`` when the footprint touches an
    obstacle cell or the border at any recorded pose, else ``COMPLETE``.

    Parameters
    ----------
    grid, cspace : OccupancyGrid
        The map and its inflation.
    cell_path, waypoints : numpy.ndarray, shape (M, 2) and (W, 2)
        A*'s path and the pruned waypoints (m).
    path : SplinePath
        The geometric path.
    duration : float
        Time allotted to the tracked trajectory (s).
    goal : numpy.ndarray, shape (3,)
        Goal pose.
    radius : float
        Footprint radius (m).
    track : TrackingRun
        Tracking; ``states`` (K, 4) with the speed last.
    park : ParkingRun
        Parking (one pose and no inputs when there is none).
    position_tol, heading_tol : float
        ``reached_goal`` within these (m, rad).
    """
    track_inputs = np.column_stack([track.states[:-1, 3], track.inputs[:, 1]])
    inputs = np.vstack([track_inputs, park.inputs])
    inputs = np.vstack([inputs, inputs[-1:]])
    states = np.vstack([track.states[:, :3], park.states[1:]])
    time = np.concatenate([track.time, track.time[-1] + park.time[1:]])
    n_park = len(park.states) - 1
    parking = np.concatenate([np.zeros(len(track.states), bool), np.ones(n_park, bool)])
    reference = np.vstack([track.reference, np.tile(goal[:2], (n_park, 1))])
    finite = bool(np.all(np.isfinite(states)))
    distance = obstacle_distance(grid, states[:, :2], reach=radius + 3 * grid.resolution) if finite else np.zeros(1)
    status = ExitStatus.DIVERGED if not finite else (
        ExitStatus.COLLIDED if distance.min() < radius - 1e-9 else ExitStatus.COMPLETE)
    position_error, heading_error = pose_errors(states[-1], goal) if finite else (math.inf, math.inf)
    return GroundMissionResult(
        status=status, time=time, states=states, inputs=inputs, parking=parking, reference=reference,
        grid=grid, cspace=cspace, cell_path=cell_path, waypoints=waypoints, path=path, duration=duration,
        goal=goal, footprint_radius=radius, position_error=position_error, heading_error=heading_error,
        max_tracking_error=float(track.errors().max()), min_clearance=float(distance.min() - radius),
        reached_goal=bool(position_error <= position_tol and heading_error <= heading_tol))


def _drop_duplicates(points):
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 0.0])
    return points[keep]

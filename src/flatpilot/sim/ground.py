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
>>> from flatpilot.sim.ground import fly_ground_mission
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
import scipy.ndimage

from flatpilot.control.ground import AicardiPoseController, FlatPDTracker, wrap_angle
from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array, check_positive
from flatpilot.planning.astar import astar
from flatpilot.planning.prune import shortcut
from flatpilot.sim.integrate import rk4_step
from flatpilot.sim.result import ExitStatus
from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling, minimum_duration
from flatpilot.vehicles.ground import ExtendedUnicycle, Unicycle
from flatpilot.world.grid import OccupancyGrid

__all__ = [
    "GroundMissionResult", "TrackingRun", "ParkingRun",
    "fly_ground_mission", "track_flat_reference", "park_at_pose", "inflate", "obstacle_distance",
]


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
        (:func:`flatpilot.sim.car.fly_car_mission`); the last row repeats.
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


@dataclass(frozen=True, eq=False)
class TrackingRun:
    """A tracked timed path (:func:`track_flat_reference`).

    Attributes
    ----------
    time : numpy.ndarray, shape (K,)
        Times (s).
    states : numpy.ndarray, shape (K, 4)
        Extended unicycle states ``[x, y, theta, v]``.
    inputs : numpy.ndarray, shape (K - 1, 2)
        ``[a, w]`` at the start of each step (the law also acts inside the step).
    reference : numpy.ndarray, shape (K, 2)
        Planned positions at ``time``.
    """

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    reference: np.ndarray

    def errors(self) -> np.ndarray:
        """Distance between robot and reference (m), shape (K,)."""
        return np.linalg.norm(self.states[:, :2] - self.reference, axis=1)


@dataclass(frozen=True, eq=False)
class ParkingRun:
    """A pose-stabilization manoeuvre (:func:`park_at_pose`).

    Attributes
    ----------
    time : numpy.ndarray, shape (K,)
        Times from the manoeuvre's start (s).
    states : numpy.ndarray, shape (K, 3)
        Poses ``[x, y, theta]``.
    inputs : numpy.ndarray, shape (K - 1, 2)
        ``[v, w]`` at the start of each step.
    reverse : bool
        Whether the robot backed in.
    """

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    reverse: bool


def inflate(grid: OccupancyGrid, radius: float, *, border_is_wall: bool = True) -> OccupancyGrid:
    """Configuration space of a disc robot: block every cell whose centre is within ``radius`` of an obstacle.

    Distances are exact from the cell centre to the occupied cells' squares (a binary dilation
    with the matching disc of cell offsets).

    Parameters
    ----------
    grid : OccupancyGrid
        2-D map.
    radius : float
        Footprint radius (m), ``>= 0``.
    border_is_wall : bool, optional
        Treat everything outside the map as occupied (default True).

    Returns
    -------
    OccupancyGrid
        Same shape, resolution and origin.

    Examples
    --------
    >>> occ = np.zeros((5, 5), bool); occ[2, 2] = True
    >>> int(inflate(OccupancyGrid(occ), 0.6, border_is_wall=False).occupied.sum())   # and its 4 side neighbours
    5
    """
    _check_2d(grid)
    radius = check_positive("radius", radius, allow_zero=True)
    reach = int(math.ceil(radius / grid.resolution + 0.5))
    offsets = np.arange(-reach, reach + 1)
    di, dj = np.meshgrid(offsets, offsets, indexing="ij")
    gap = grid.resolution * np.hypot(np.maximum(np.abs(di) - 0.5, 0.0), np.maximum(np.abs(dj) - 0.5, 0.0))
    disc = gap < radius
    disc[reach, reach] = True
    occupied = np.pad(grid.occupied, reach, constant_values=border_is_wall)
    inflated = scipy.ndimage.binary_dilation(occupied, structure=disc)[reach:-reach, reach:-reach]
    return OccupancyGrid(inflated, grid.resolution, grid.origin)


def obstacle_distance(grid: OccupancyGrid, points, *, reach: float, border_is_wall: bool = True) -> np.ndarray:
    """Distance from each point to the nearest occupied cell (its square), up to ``reach``.

    Parameters
    ----------
    grid : OccupancyGrid
        2-D map.
    points : array_like, shape (N, 2)
        Positions (m).
    reach : float
        Search radius (m); farther obstacles are not seen and the distance is capped at ``reach``.
    border_is_wall : bool, optional
        Count the map's outside as an obstacle (default True).

    Returns
    -------
    numpy.ndarray, shape (N,)
        Distances (m), 0 inside an occupied cell.

    Examples
    --------
    >>> occ = np.zeros((5, 5), bool); occ[2, 2] = True
    >>> obstacle_distance(OccupancyGrid(occ), [[0.5, 2.5], [2.5, 2.5]], reach=3.0, border_is_wall=False)
    array([1.5, 0. ])
    """
    _check_2d(grid)
    return _DistanceField(grid, border_is_wall).query(check_array("points", points, shape=(None, 2)),
                                                      check_positive("reach", reach))


class _DistanceField:
    """Exact point-to-cell distances, with a Euclidean distance transform to skip far points.

    For a point in a cell whose centre is ``d`` from the nearest occupied centre, every obstacle
    square is at least ``d - sqrt(2) resolution`` away; only points where that bound is below
    ``reach`` need the exact search over the cells around them.
    """

    def __init__(self, grid: OccupancyGrid, border_is_wall: bool):
        self.grid, self.border_is_wall = grid, border_is_wall
        occupied = np.pad(grid.occupied, 1, constant_values=border_is_wall)
        if occupied.any():
            centre_distance = scipy.ndimage.distance_transform_edt(~occupied)[1:-1, 1:-1] * grid.resolution
            self.lower_bound = centre_distance - math.sqrt(2.0) * grid.resolution
        else:
            self.lower_bound = np.full(grid.shape, np.inf)

    def query(self, points: np.ndarray, reach: float) -> np.ndarray:
        cells = self.grid.world_to_cell(points)
        inside = self.grid.in_bounds(cells)
        near = ~inside
        near[inside] = self.lower_bound[cells[inside, 0], cells[inside, 1]] < reach
        out = np.full(len(points), reach)
        out[near] = self._search(points[near], cells[near], reach)
        return out

    def _search(self, points, cells, reach):
        grid = self.grid
        span = int(math.ceil(reach / grid.resolution)) + 1
        steps = np.arange(-span, span + 1)
        offsets = np.stack(np.meshgrid(steps, steps, indexing="ij"), -1).reshape(-1, 2)
        near = cells[:, None, :] + offsets[None, :, :]
        inside = np.all((near >= 0) & (near < np.array(grid.shape)), axis=2)
        blocked = np.full(inside.shape, self.border_is_wall)
        blocked[inside] = grid.occupied[near[inside][:, 0], near[inside][:, 1]]
        lower = grid.origin + near * grid.resolution
        gap = np.maximum(np.maximum(lower - points[:, None, :], points[:, None, :] - lower - grid.resolution), 0.0)
        dist = np.where(blocked, np.hypot(gap[..., 0], gap[..., 1]), np.inf).min(axis=1, initial=np.inf)
        return np.minimum(dist, reach)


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
    _check_2d(grid)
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
    return _result(grid, cspace, cell_path, waypoints, path, duration, goal, radius, track, park,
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
    field, reach = _DistanceField(grid, border_is_wall=True), radius + grid.resolution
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


def track_flat_reference(timed: TimedPath, start, *, tracker: FlatPDTracker | None = None,
                         dt: float = 0.01, estimator=None) -> TrackingRun:
    """Follow a timed path with the flat-output PD law on the dynamically extended unicycle (RK4).

    The reference is evaluated once at every half step, where RK4's stages fall, and the law
    runs at every stage (continuous feedback).

    Parameters
    ----------
    timed : TimedPath
        Reference ``(x_d, y_d)`` and derivatives.
    start : array_like, shape (3,) or (4,)
        Initial pose ``[x, y, theta]`` (at rest) or extended state ``[x, y, theta, v]``.
    tracker : FlatPDTracker, optional
        Default ``FlatPDTracker(kp=4, kd=4)``.
    dt : float, optional
        Step (s).
    estimator : object, optional
        With ``estimate(pose, inputs, dt) -> pose_hat`` (a
        :class:`flatpilot.estimation.ground.GroundEstimator`): the law reads the estimated pose
        (and its own speed state) once per step and its command is held over the step.

    Returns
    -------
    TrackingRun

    Examples
    --------
    >>> from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling
    >>> line = SplinePath.through([[0.0, 0.0], [4.0, 0.0]])
    >>> run = track_flat_reference(TimedPath(line, TimeScaling(4.0, 8.0)), [0.0, 0.3, 0.0])
    >>> bool(run.errors()[0] > 0.29 and run.errors()[-1] < 1e-2)        # 0.3 m offset removed
    True
    """
    tracker = FlatPDTracker(kp=4.0, kd=4.0) if tracker is None else tracker
    dt = check_positive("dt", dt)
    start = check_array("start", start)
    if start.shape not in ((3,), (4,)):
        raise InvalidInput(f"start: expected shape (3,) or (4,), got {start.shape}")
    model = ExtendedUnicycle()
    steps = int(math.ceil(timed.duration / dt))
    half = 0.5 * dt
    references = timed.planar_outputs(half * np.arange(2 * steps + 1))

    def command(state):
        k = int(round(state[-1] / half))
        return tracker.command(state[None, :4], *(r[k:k + 1] for r in references))[0]

    def closed_loop(state, _):
        return np.append(model.derivative(state[:4], command(state)), 1.0)

    x = np.concatenate([start, [0.0] * (5 - start.size)])      # time rides along as the last state
    states, inputs = [x], []
    seen = x.copy()
    for _ in range(steps):
        if estimator is None:
            inputs.append(command(x))
            x = rk4_step(closed_loop, x, None, dt)
        else:
            held = command(seen)
            inputs.append(held)
            x_prev = x
            x = rk4_step(lambda state, _: np.append(model.derivative(state[:4], held), 1.0), x, None, dt)
            seen = x.copy()
            seen[:3] = estimator.estimate(x[:3], [0.5 * (x_prev[3] + x[3]), held[1]], dt)
        states.append(x)
    states = np.array(states)
    return TrackingRun(time=states[:, 4], states=states[:, :4], inputs=np.array(inputs),
                       reference=references[0][::2])


def park_at_pose(pose, goal, *, law: AicardiPoseController | None = None, dt: float = 0.01,
                 max_time: float = 20.0, position_tol: float = 1e-3, heading_tol: float = 1e-2,
                 estimator=None) -> ParkingRun:
    """Drive a unicycle to a pose with Aicardi's Lyapunov law (RK4), backing in when the goal is behind.

    The direction is chosen once, from ``alpha`` at the start (backward when ``|alpha| > pi/2``),
    and kept, so the law's Lyapunov function decreases over the whole manoeuvre. The run stops
    within the tolerances, after ``max_time``, or once ``rho`` reaches the rounding level of the
    coordinates (``~1e-9`` m for metre-sized maps), where the polar angles lose their meaning.

    Parameters
    ----------
    pose, goal : array_like, shape (3,)
        Start and goal poses ``[x, y, theta]``; not the same position with different headings.
    law : AicardiPoseController, optional
        Default gains (1, 6, 8): near the goal ``rho`` decays at the rate ``k1`` and the angles at the
        roots of ``s^2 + k2 s + k1^2 k3`` (-2 and -4), so the heading settles first.
    dt : float, optional
        Step (s).
    max_time : float, optional
        Longest manoeuvre (s).
    position_tol, heading_tol : float, optional
        Stop within these (m, rad).
    estimator : object, optional
        As in :func:`track_flat_reference`: the law and the stopping test read the estimated pose
        once per step (starting from the estimator's latest estimate); the command is held.

    Returns
    -------
    ParkingRun

    Raises
    ------
    InvalidInput
        The pose on the goal position with another heading (the law cannot turn in place).

    Examples
    --------
    >>> run = park_at_pose([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])      # goal 1 m behind: back in
    >>> run.reverse, bool(run.states[-1, 0] < 1e-3), bool(np.all(run.inputs[:, 0] <= 0.0))
    (True, True, True)
    """
    law = AicardiPoseController(1.0, 6.0, 8.0) if law is None else law
    x = check_array("pose", pose, shape=(3,))
    goal = check_array("goal", goal, shape=(3,))
    dt = check_positive("dt", dt)
    max_time = check_positive("max_time", max_time)
    reverse = bool(abs(law.polar(x[None], goal)[1][0]) > np.pi / 2)
    law.command(x[None], goal, reverse=reverse)             # rejects a goal on top with another heading
    f = lambda x, _: Unicycle().derivative(x, law.command(x[None], goal, reverse=reverse)[0])  # noqa: E731
    floor = 1e6 * np.finfo(float).eps * (1.0 + np.abs(goal[:2]).max())
    states, inputs = [x], []
    seen = x if estimator is None else estimator.estimates[-1]
    for _ in range(int(math.ceil(max_time / dt))):
        position_error, heading_error = _errors(seen, goal)
        if (position_error < position_tol and heading_error < heading_tol) or position_error < floor:
            break
        inputs.append(law.command(seen[None], goal, reverse=reverse)[0])
        if estimator is None:
            x = rk4_step(f, x, None, dt)
            seen = x
        else:
            held = inputs[-1]
            x = rk4_step(lambda state, _: Unicycle().derivative(state, held), x, None, dt)
            seen = estimator.estimate(x, held, dt)
        states.append(x)
    states = np.array(states)
    return ParkingRun(time=dt * np.arange(len(states)), states=states, inputs=np.array(inputs).reshape(-1, 2),
                      reverse=reverse)


def _result(grid, cspace, cell_path, waypoints, path, duration, goal, radius, track: TrackingRun,
            park: ParkingRun, position_tol, heading_tol) -> GroundMissionResult:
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
    position_error, heading_error = _errors(states[-1], goal) if finite else (math.inf, math.inf)
    return GroundMissionResult(
        status=status, time=time, states=states, inputs=inputs, parking=parking, reference=reference,
        grid=grid, cspace=cspace, cell_path=cell_path, waypoints=waypoints, path=path, duration=duration,
        goal=goal, footprint_radius=radius, position_error=position_error, heading_error=heading_error,
        max_tracking_error=float(track.errors().max()), min_clearance=float(distance.min() - radius),
        reached_goal=bool(position_error <= position_tol and heading_error <= heading_tol))


def _errors(pose, goal) -> tuple[float, float]:
    return float(np.hypot(*(pose[:2] - goal[:2]))), float(abs(wrap_angle(pose[2] - goal[2])))


def _drop_duplicates(points):
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 0.0])
    return points[keep]


def _check_2d(grid):
    if not isinstance(grid, OccupancyGrid) or grid.dim != 2:
        raise InvalidInput(f"grid: expected a 2-D OccupancyGrid, got {type(grid).__name__}"
                           + (f" of dimension {grid.dim}" if isinstance(grid, OccupancyGrid) else ""))

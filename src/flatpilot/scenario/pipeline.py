"""The main job: plan and fly a scenario end to end, :func:`fly`.

Stages, each timed: world -> grid search (inflated by radius + safety margin) -> line-of-sight
pruning -> time allocation -> minimum snap -> collision check against the world inflated by the
vehicle radius, repaired by inserting mid-way points (seed 003) for a bounded number of rounds
-> feasibility (rotor thrust, tilt, body rate) and uniform time scaling when needed ->
closed-loop simulation with the controller and disturbances -> metrics.

A landing mission ends the search ``approach_height`` above the goal and adds a vertical descent
to the touchdown point (the goal raised by ``landing_height``); during the descent the floor of
the bounds is not an obstacle, the vehicle is meant to reach it.

A scenario with a ``[payload]`` table (a load on a cable) is planned, flown and judged by
:func:`flatpilot.scenario.payload_mission.fly_payload` instead.

Examples
--------
>>> from flatpilot.scenario import builtin_scenario
>>> from flatpilot.scenario.pipeline import fly
>>> report = fly(builtin_scenario("window"))
>>> report.status.name, report.metrics["goal_error"] < 0.1
('SUCCESS', True)
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from flatpilot.errors import InfeasibleProblem, InvalidInput

__all__ = ["MissionStatus", "FlightReport", "fly", "plan", "judge_flight", "touched_down", "touchdown_mask"]


class MissionStatus(enum.Enum):
    """How a mission ended. Only ``SUCCESS`` is truthy."""

    SUCCESS = "success"
    NO_PATH = "no path"
    REPAIR_FAILED = "trajectory repair failed"
    INFEASIBLE = "infeasible for the vehicle"
    COLLIDED = "collided"
    CRASHED = "crashed"
    DIVERGED = "diverged"
    MISSED_GOAL = "missed the goal"
    NOT_OPTIMAL = "time-optimal planning failed"

    def __bool__(self):
        return self is MissionStatus.SUCCESS


@dataclass(eq=False)
class FlightReport:
    """Everything :func:`fly` produced.

    Attributes
    ----------
    scenario : Scenario
    world : World
    status : MissionStatus
    message : str
        One line saying what happened.
    search_path : ndarray (K, 3) or None
        The grid path (m) before pruning.
    waypoints : ndarray (M, 3) or None
        Waypoints handed to the trajectory generator after pruning and repair (m).
    trajectory : Trajectory or None
    result : SimulationResult or None
    metrics : dict
        Flight metrics plus ``goal_error`` (m), ``min_clearance`` (m), ``collision_time`` (s or
        None), ``repair_rounds``, ``time_scale``.
    timings : dict
        Seconds per stage.
    report_dir : Path or None
        Set by :func:`flatpilot.scenario.report.write_report`.
    estimation : EstimatedFlight, GroundEstimator or None
        Truth, estimate and covariance when the scenario flies on a filter (``[estimation]``: a
        quadrotor's :class:`~flatpilot.estimation.flight.EstimatedFlight`, a ground robot's
        :class:`~flatpilot.estimation.ground.GroundEstimator`);
        ``metrics`` then also holds ``estimation_rmse`` (m), ``nees_mean`` and ``tracking_rmse`` (m).

    comparison : Trajectory or None
        With ``[trajectory] method = "time-optimal"``: the minimum-snap trajectory it replaced
        (the report draws both against the limits).
    descent_start : float
        When the landing descent begins (s; inf without landing): after it the flight is judged
        against the floor lowered below the pad.
    payload : PayloadOutcome or None
        With a ``[payload]`` table: the pair, the load trajectory and the flown histories
        (:mod:`flatpilot.scenario.payload_mission`); ``trajectory`` and ``result`` are then None.
    """

    scenario: object
    world: object = None
    status: MissionStatus = MissionStatus.SUCCESS
    message: str = ""
    search_path: np.ndarray | None = None
    waypoints: np.ndarray | None = None
    trajectory: object = None
    result: object = None
    metrics: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    target: np.ndarray | None = None
    radius: float = 0.0
    report_dir: object = None
    estimation: object = None

    comparison: object = None
    descent_start: float = np.inf
    payload: object = None


class _Stages:
    def __init__(self, report, progress):
        self.report = report
        self.bar = None
        if progress:
            from tqdm import tqdm

            self.bar = tqdm(total=9, desc="flatpilot", unit="stage", disable=None, leave=False)

    @contextmanager
    def stage(self, name):
        if self.bar is not None:
            self.bar.set_postfix_str(name)
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.report.timings[name] = round(time.perf_counter() - t0, 4)
            if self.bar is not None:
                self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()


# ---------------------------------------------------------------------------------------------
def build_world(spec):
    """The :class:`~flatpilot.world.World` a :class:`WorldSpec` names."""
    from flatpilot.world import Bounds, Box, Polytope, World, builtin_world, read_world

    if spec.file:
        return read_world(spec.file)
    if spec.bounds is not None:
        b = np.array(spec.bounds)
        obstacles = [Box(np.array(e)[[0, 2, 4]], np.array(e)[[1, 3, 5]]) for e in spec.boxes]
        for i, vertices in enumerate(spec.polytopes):
            try:
                obstacles.append(Polytope.from_points(np.array(vertices)))
            except Exception as exc:  # scipy's QhullError for flat or degenerate vertex sets
                raise InvalidInput(f"world.polytopes[{i}]: not a solid convex hull ({type(exc).__name__})") from None
        return World(Bounds(b[[0, 2, 4]], b[[1, 3, 5]]), obstacles, name="inline")
    return builtin_world(spec.builtin or "rubble", seed=spec.seed)


def build_vehicle(spec):
    """``(QuadrotorParams, radius)`` for a :class:`VehicleSpec` (radius default: 1.5 arm lengths)."""
    from flatpilot.vehicles import preset

    params = preset(spec.preset)
    if spec.overrides:
        try:
            params = params.replace(**{k: (np.array(v) if isinstance(v, list) else v) for k, v in spec.overrides.items()})
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"vehicle.overrides: {exc}") from None
    radius = spec.radius if spec.radius is not None else 1.5 * params.arm_length
    return params, radius


def build_controller(spec, params):
    """The controller a :class:`ControllerSpec` names, for the vehicle ``params``.

    Gains come from ``gains_file`` (written by ``flatpilot tune``; its controller must be
    ``spec.kind`` and its vehicle ``params``, unless ``spec.allow_vehicle_mismatch``), else from
    the inline ``gains`` table, else the controller's defaults.
    """
    from flatpilot.tuning.gains import controller_class, controller_name, load_gains

    if spec.gains_file:
        controller = load_gains(spec.gains_file, params, allow_vehicle_mismatch=spec.allow_vehicle_mismatch)
        if controller_name(controller) != spec.kind:
            raise InvalidInput(f"controller.gains_file: {spec.gains_file} holds {controller_name(controller)} gains, "
                               f"but controller.kind is {spec.kind!r}")
        return controller
    cls = controller_class(spec.kind)
    gains = {k: (np.array(v, dtype=float) if isinstance(v, list) else v) for k, v in spec.gains.items()}
    unknown = sorted(set(gains) - set(cls.gain_names))
    if unknown:
        raise InvalidInput(f"controller.gains: unknown gain {unknown[0]!r} for {spec.kind}; expected {list(cls.gain_names)}")
    try:
        controller = cls(params, **gains)
    except InvalidInput as exc:
        raise InvalidInput(f"controller.gains: {exc}") from None
    reason = controller.unstable_reason()
    if reason:
        raise InvalidInput(f"controller.gains: {reason}")
    return controller


def build_disturbances(spec, seed):
    """:class:`flatpilot.sim.Disturbances` from a :class:`DisturbanceSpec` and the scenario seed."""
    from flatpilot.sim import Disturbances

    return Disturbances(
        wind=np.array(spec.wind), gust_std=spec.gust_std, gust_time_constant=spec.gust_time_constant,
        position_noise=spec.position_noise, velocity_noise=spec.velocity_noise,
        attitude_noise=spec.attitude_noise, rate_noise=spec.rate_noise, seed=seed,
    )


# ---------------------------------------------------------------------------------------------
def _validate(report):
    """Read and check everything the scenario references, before any search (see :mod:`.checks`).

    Returns the vehicle's ``(params, radius)``; sets ``report.world``, ``report.radius`` and
    ``report.scenario`` (with a start or goal the world file gave).
    """
    from flatpilot.scenario import checks

    s = report.scenario
    report.world = build_world(s.world)
    s = report.scenario = checks.mission_from_world(s, report.world)
    params, radius = build_vehicle(s.vehicle)
    report.radius = radius
    build_controller(s.controller, params)
    checks.check_mission(report.world, s.mission)
    checks.check_endpoints(report.world, s.mission, radius, s.planner)
    checks.check_memory_needs(report.world, s)
    return params, radius


def _search(world, report, mission, planner, radius, seed):
    """Search through the mission's points; returns (raw path, pruned waypoints) or None."""
    from flatpilot.planning.prune import prune_path

    goal = np.array(mission.goal)
    last = goal + [0.0, 0.0, planner.approach_height] if mission.land else goal
    stops = [np.array(mission.start)] + [np.array(p) for p in mission.waypoints] + [last]
    inflate = radius + planner.safety_margin
    raw, pruned = [stops[0]], [stops[0]]
    rng = np.random.default_rng(seed)
    for a, b in zip(stops[:-1], stops[1:]):
        result = _search_leg(world, a, b, planner, inflate, rng)
        if not result:
            report.status = MissionStatus.NO_PATH
            report.message = f"no path from {a.tolist()} to {b.tolist()} ({result.status.name.lower()}: {result.message})"
            return None
        raw.extend(result.points[1:])
        pruned.extend(prune_path(world, result.points, inflate)[1:])
    return np.array(raw), np.array(pruned)


def _search_leg(world, a, b, planner, inflate, rng):
    """One leg with the scenario's planner: a grid search, or a sampling planner with exact checks."""
    from flatpilot.planning import plan_path, prm, rrt_star, world_validators

    if planner.algorithm == "jps" and world.dim != 2:
        raise InvalidInput(f"planner.algorithm: jps searches 2-D grids; this world is {world.dim}-D (use astar)")
    if planner.algorithm in ("astar", "dijkstra", "jps"):
        return plan_path(world, a, b, radius=inflate, resolution=planner.resolution, method=planner.algorithm)
    is_valid, motion_valid = world_validators(world, inflate)
    lower, upper = world.bounds.lower, world.bounds.upper
    if planner.algorithm == "prm":
        return prm(is_valid, lower, upper, a, b, motion_valid=motion_valid, samples=planner.max_iterations, seed=rng)
    return rrt_star(is_valid, lower, upper, a, b, motion_valid=motion_valid, step=10 * planner.resolution,
                    max_iterations=planner.max_iterations, seed=rng)


def _landing_world(world, radius):
    """The world with the floor lowered below the vehicle, for checking the final descent."""
    from flatpilot.world import Bounds, World

    lower = world.bounds.lower.copy()
    lower[2] -= 2.0 * radius + 1.0
    return World(Bounds(lower, world.bounds.upper), world.obstacles, world.landmarks, world.name)


def _min_snap(waypoints, spec, yaw):
    from flatpilot.trajectory import min_snap_trajectory, optimize_durations, trapezoidal_durations

    durations = trapezoidal_durations(waypoints, spec.v_max, spec.a_max)
    if spec.time_allocation == "optimize" and len(waypoints) > 2:
        durations = optimize_durations(waypoints, durations, time_weight=spec.time_weight, order=spec.order).durations
    return min_snap_trajectory(waypoints, durations, yaw="facing" if spec.yaw == "facing" else yaw, order=spec.order)


def _repair(report, world, waypoints, spec, yaw, radius, land):
    """Min-snap through ``waypoints``, repaired until collision free (or the round limit)."""
    from flatpilot.trajectory.repair import collision_free_trajectory

    result = collision_free_trajectory(waypoints, world, radius, plan=lambda w: _min_snap(w, spec, yaw),
                                       max_rounds=spec.max_repair_rounds,
                                       final_world=_landing_world(world, radius) if land else None)
    report.metrics["repair_rounds"] = result.rounds
    if not result.ok:
        report.status = MissionStatus.REPAIR_FAILED
        report.message = f"trajectory still collides after {result.rounds} repair rounds (segment {result.segment})"
    return result.trajectory, result.waypoints


def _feasible(report, traj, params, spec):
    """Time-scale ``traj`` uniformly when it exceeds rotor thrust, tilt, body-rate or speed limits."""
    from flatpilot.trajectory import feasibility, scale_to_limits

    limits = dict(max_tilt=spec.max_tilt, max_body_rate=spec.max_body_rate, max_speed=spec.v_max)
    if feasibility(traj, params, **limits).ok:
        report.metrics["time_scale"] = 1.0
        return traj
    try:
        traj, factor = scale_to_limits(traj, params, **limits)
    except InfeasibleProblem as exc:
        report.status, report.message = MissionStatus.INFEASIBLE, str(exc)
        return None
    report.metrics["time_scale"] = factor
    return traj


def _time_optimal(report, params):
    """Replace the minimum-snap plan by the time-optimal one through the same waypoints and limits.

    Intermediate waypoints are passed within the vehicle radius (at least 0.1 m); waypoints closer
    than twice that to the previous one are dropped. On failure the minimum-snap trajectory (checked
    and collision free) is kept and the status says why.
    """
    from flatpilot.optimal import time_optimal_waypoints

    s = report.scenario
    spec = s.trajectory
    tol = max(report.radius, 0.1)
    keep = [report.waypoints[0]]
    for w in report.waypoints[1:-1]:
        if np.linalg.norm(w - keep[-1]) > 2 * tol + 1e-9:
            keep.append(w)
    if len(keep) > 1 and np.linalg.norm(report.waypoints[-1] - keep[-1]) <= 2 * tol + 1e-9:
        keep.pop()
    W = np.vstack(keep + [report.waypoints[-1]])
    final = _landing_world(report.world, report.radius) if s.mission.land else None
    res = time_optimal_waypoints(W, params, tolerance=tol, world=report.world, radius=report.radius,
                                 final_world=final, max_speed=spec.v_max, max_tilt=spec.max_tilt,
                                 max_body_rate=spec.max_body_rate)
    report.metrics["time_optimal"] = {"status": res.status.value, "solver": res.solution.message,
                                      "lap_time": res.lap_time if res else None,
                                      "min_snap_time": float(report.trajectory.duration),
                                      "solve_time": res.solution.solve_time, "iterations": res.solution.iterations}
    if not res:
        report.status, report.message = MissionStatus.NOT_OPTIMAL, res.reason.replace(
            "the minimum-snap trajectory scaled to the limits", "the minimum-snap plan")
        return
    report.comparison, report.trajectory = report.trajectory, res.trajectory
    if s.mission.land:
        report.descent_start = float(res.solution.times[res.solution.phase_starts[-2]])


def plan(scenario, *, progress: bool = False) -> FlightReport:
    """Every stage of :func:`fly` up to the trajectory, without flying (quadrotor scenarios)."""
    if scenario.robot != "quadrotor":
        raise InvalidInput(f"robot: planning without flying is for quadrotors; fly the {scenario.robot} scenario instead")
    if scenario.payload is not None:
        raise InvalidInput(f"{scenario.source}: [payload] a payload mission is planned and flown in one go "
                           f"(flatpilot fly); planning alone is for a quadrotor without a load")
    report = FlightReport(scenario)
    stages = _Stages(report, progress)
    try:
        _plan_into(report, stages)
    finally:
        stages.close()
    return report


def _plan_into(report, stages):
    s = report.scenario
    with stages.stage("world"):
        params, radius = _validate(report)
        s = report.scenario
        goal = np.array(s.mission.goal)
        report.target = goal + [0.0, 0.0, s.mission.landing_height] if s.mission.land else goal
    with stages.stage("search"):
        found = _search(report.world, report, s.mission, s.planner, radius, s.seed)
    if found is None:
        return params
    report.search_path, waypoints = found
    if s.mission.land:
        waypoints = np.vstack([waypoints, report.target])
    with stages.stage("trajectory"):
        traj, report.waypoints = _repair(report, report.world, waypoints, s.trajectory, s.mission.yaw, radius, s.mission.land)
    if traj is None:
        return params
    with stages.stage("feasibility"):
        report.trajectory = _feasible(report, traj, params, s.trajectory)
    if s.mission.land and report.trajectory is not None:
        report.descent_start = float(np.sum(report.trajectory.durations[:-1]))
    if s.trajectory.method == "time-optimal" and report.trajectory is not None:
        with stages.stage("time-optimal"):
            _time_optimal(report, params)
    return params


def fly(scenario, *, progress: bool = False, trajectory=None, warmup: bool = False,
        while_waiting: Callable[[], None] | None = None) -> FlightReport:
    """Plan and fly ``scenario``; see the module docstring for the stages.

    Parameters
    ----------
    scenario : Scenario
    progress : bool
        Show a progress bar over the stages (only on a terminal).
    trajectory : Trajectory, optional
        Fly this trajectory (say, one ``flatpilot plan`` wrote) in the scenario's world instead of
        planning; it must start at the mission's start (within 1 cm). Its last segment is taken
        as the landing descent when the mission lands.
    warmup : bool
        Compile the flight's loop in a second process while this one plans, when it is not in
        numba's cache yet (:mod:`flatpilot.scenario.warmup`; what ``flatpilot fly`` does).
    while_waiting : callable, optional
        Work that needs no compiled loop, run when the plan is ready and the warm-up is still
        compiling (``flatpilot fly`` imports the report's modules here), before the wait.

    Returns
    -------
    FlightReport
        ``status`` says whether the mission succeeded; mission failures (no path, collision,
        divergence, missed goal) are reported there, not raised.

    Raises
    ------
    InvalidInput
        When the scenario cannot be flown as written (a missing or malformed world or gains
        file, unknown names or overrides, start or goal where the search would refuse them, a
        landing goal in mid-air, a memory estimate above the limit), before any search.
    """
    report = FlightReport(scenario)
    stages = _Stages(report, progress)
    warm = None
    if warmup:
        from flatpilot.scenario.warmup import start_warmup

        warm = start_warmup(scenario)
    try:
        if scenario.robot in ("unicycle", "car"):
            from flatpilot.scenario.ground import fly_ground

            with stages.stage("ground mission"):
                fly_ground(report)
            return report
        if scenario.payload is not None:
            from flatpilot.scenario.payload_mission import fly_payload

            if trajectory is not None:
                raise InvalidInput(f"{scenario.source}: --trajectory: a payload scenario flies the load trajectory it plans")
            return fly_payload(report, stages)
        params = _plan_into(report, stages) if trajectory is None else _given_trajectory(report, stages, trajectory)
        if report.trajectory is not None:
            if warm is not None:
                warm.wait(idle=while_waiting)
            _fly_into(report, stages, params)
    finally:
        if warm is not None:
            warm.stop()
        stages.close()
    return report


def _given_trajectory(report, stages, trajectory):
    """The world and vehicle of the scenario, checked, with ``trajectory`` as the plan."""
    s = report.scenario
    with stages.stage("world"):
        params, _ = _validate(report)
        s = report.scenario
        goal = np.array(s.mission.goal)
        report.target = goal + [0.0, 0.0, s.mission.landing_height] if s.mission.land else goal
        start = trajectory.evaluate(np.zeros(1))[0]
        if np.linalg.norm(start - np.array(s.mission.start)) > 0.01:
            raise InvalidInput(f"trajectory: starts at {np.round(start, 3).tolist()}, not at the mission's start "
                               f"{list(s.mission.start)}")
    report.trajectory = trajectory
    if s.mission.land:
        report.descent_start = float(np.sum(trajectory.durations[:-1]))
    return params


def _fly_into(report, stages, params):
    from flatpilot.scenario.checks import check_flight_memory
    from flatpilot.sim import simulate

    s = report.scenario
    with stages.stage("simulate"):
        traj = report.trajectory
        check_flight_memory(traj.duration + s.simulation.settle_time, s.simulation.dt)
        vehicle, controller, x0, disturbances = flight_setup(s, params, float(traj.flat_outputs(np.zeros(1))[0, 15]))
        if s.estimation.filter == "none":
            report.result = simulate(vehicle, controller, traj, duration=traj.duration + s.simulation.settle_time,
                                     dt=s.simulation.dt, initial_state=x0, disturbances=disturbances)
        else:
            report.estimation = fly_on_scenario_estimates(s, vehicle, controller, traj, x0, disturbances,
                                                          traj.duration + s.simulation.settle_time)
            report.result = report.estimation.simulation
    with stages.stage("metrics"):
        judge_flight(report)
        if report.estimation is not None:
            report.metrics.update(estimation_rmse=report.estimation.estimation_rmse(),
                                  nees_mean=report.estimation.nees_mean(),
                                  tracking_rmse=report.metrics["position_rmse"])


def flight_setup(scenario, params, yaw):
    """What the scenario flies: ``(vehicle, controller, initial state (13,), disturbances)``.

    Parameters
    ----------
    scenario : Scenario
    params : QuadrotorParams
        The vehicle's parameters (:func:`build_vehicle`); the scenario's body drag is added.
    yaw : float
        Heading (rad) of the hover at the mission's start the flight begins in.
    """
    from flatpilot.vehicles import Quadrotor

    s = scenario
    plant = params if s.disturbances.drag is None else params.replace(drag_coefficients=np.array(s.disturbances.drag))
    vehicle = Quadrotor(plant, motor_dynamics=s.vehicle.motor_dynamics)
    x0 = vehicle.hover_state(np.array(s.mission.start), yaw=yaw)
    return vehicle, build_controller(s.controller, params), x0, build_disturbances(s.disturbances, s.seed)


#: The estimator kind of each quadrotor ``[estimation] filter`` (``ekf`` is the MEKF).
QUAD_FILTER_KINDS = {"ekf": "mekf", "complementary": "complementary"}


def fly_on_scenario_estimates(s, vehicle, controller, reference, x0, disturbances, duration):
    """The flight with the controller on the scenario's ``[estimation]`` filter.

    Parameters
    ----------
    s : Scenario
        Its ``estimation``, ``vehicle.preset``, ``simulation.dt`` and ``seed`` are read.
    vehicle, controller : Quadrotor, QuadController
    reference : object
        The reference flown.
    x0 : numpy.ndarray, shape (13,)
        Initial state.
    disturbances : Disturbances
    duration : float
        Seconds flown.
    """
    from flatpilot.estimation.flight import fly_on_estimates
    from flatpilot.estimation.setup import quad_sensors

    sensors = quad_sensors(s.estimation, s.vehicle.preset)
    return fly_on_estimates(vehicle, controller, reference, duration=duration, dt=s.simulation.dt, initial_state=x0,
                            disturbances=disturbances, sensors=sensors,
                            estimator=QUAD_FILTER_KINDS[s.estimation.filter], seed=s.seed)


def judge_flight(report) -> None:
    """Fill ``report.metrics`` and decide ``report.status`` from the flight in ``report.result``.

    What ``fly`` does after the simulation, public so that a flight flown elsewhere (a campaign's
    run replayed by ``flatpilot fly --replay``) is judged the same way.

    Parameters
    ----------
    report : FlightReport
        With ``scenario``, ``world``, ``radius``, ``target``, ``descent_start`` and ``result`` (a
        one-vehicle :class:`~flatpilot.sim.SimulationResult`) set. The body sphere must stay
        free of the world, its floor lowered from ``descent_start`` on (the landing descent is
        meant to reach the floor); the flight must be ``COMPLETE`` and end within the landing
        tolerance of the target. A flight the world guard stopped (``COLLIDED``) is a collision;
        one that met the floor (``CRASHED``) is a crash, unless it is a touchdown
        (:func:`touched_down`: in the landing descent, slower than the mission's
        ``touchdown_speed``), which ends the flight as a landing; any other early stop is a
        divergence.
    """
    s, res = report.scenario, report.result
    report.metrics.update({k: (float(v) if np.ndim(v) == 0 else v) for k, v in res.metrics().items()})
    pos = res.positions
    flown = res.time <= res.end_time[0] + 1e-12
    radius = report.radius
    before = flown & (res.time < report.descent_start)
    after = flown & ~before
    hits = np.zeros(len(pos), bool)
    hits[before] = ~report.world.is_free(pos[before], radius)
    if after.any():
        hits[after] = ~_landing_world(report.world, radius).is_free(pos[after], radius)
    clearance = report.world.distance(pos[flown])
    report.metrics["min_clearance"] = float(np.min(clearance)) if np.isfinite(clearance).any() else None
    report.metrics["goal_error"] = float(np.linalg.norm(pos[flown][-1] - report.target))
    report.metrics["collision_time"] = float(res.time[np.argmax(hits)]) if hits.any() else None
    from flatpilot.sim import ExitStatus

    touchdown = touched_down(s.mission, res.status, res.end_time[0], res.end_velocity[0], report.descent_start)
    if res.status is ExitStatus.COLLIDED:
        report.status = MissionStatus.COLLIDED
        report.message = f"collided at t = {res.end_time[0]:.2f} s near {np.round(res.end_position[0], 2).tolist()}"
    elif res.status is ExitStatus.CRASHED and not touchdown:
        report.status = MissionStatus.CRASHED
        where = np.round(res.end_position[0], 2).tolist()
        report.message = (f"hit the ground at t = {res.end_time[0]:.2f} s near {where} "
                          f"at {np.linalg.norm(res.end_velocity[0]):.2f} m/s")
    elif res.status is not ExitStatus.COMPLETE and not touchdown:
        report.status = MissionStatus.DIVERGED
        report.message = f"the flight stopped at t = {res.end_time[0]:.2f} s: {res.status.name.lower()}"
    elif hits.any():
        report.status = MissionStatus.COLLIDED
        report.message = f"collided at t = {report.metrics['collision_time']:.2f} s near {np.round(pos[np.argmax(hits)], 2).tolist()}"
    elif report.metrics["goal_error"] > s.mission.landing_tolerance:
        report.status = MissionStatus.MISSED_GOAL
        report.message = f"ended {report.metrics['goal_error']:.3f} m from the goal (tolerance {s.mission.landing_tolerance} m)"
    else:
        what = ((f"touched down at {np.linalg.norm(res.end_velocity[0]):.2f} m/s" if touchdown else "landed")
                if s.mission.land else "reached the goal")
        flown = (f"{what} {_length(report.metrics['goal_error'])} from the target after "
                 f"{res.end_time[0]:.1f} s, tracking RMSE {_length(report.metrics['position_rmse'])}, no collision")
        # a failed time-optimal solve keeps its status: the flight was of the minimum-snap plan
        report.message = f"{report.message}; flown instead: {flown}" if not report.status else flown


def touched_down(mission, status, end_time, end_velocity, descent_start) -> bool:
    """Whether a flight that met the floor landed: in a landing mission's descent, slower than its touchdown speed.

    The simulator has no ground contact: a flight that reaches the floor stops there (``CRASHED``).
    Met during the landing descent (or while settling on the pad) at walking pace, that is how a
    landing ends.

    Parameters
    ----------
    mission : MissionSpec
        ``land`` and ``touchdown_speed`` (m/s) are read.
    status : ExitStatus
        How the flight stopped.
    end_time : float
        When (s).
    end_velocity : array_like, shape (3,)
        Velocity there (m/s, world).
    descent_start : float
        When the landing descent began (s).
    """
    return bool(mission.land
                and touchdown_mask(status, end_time, end_velocity, descent_start, mission.touchdown_speed))


def touchdown_mask(status, end_time, end_velocity, descent_start, touchdown_speed):
    """:func:`touched_down` for a batch: stopped ``CRASHED`` from ``descent_start`` on, at most ``touchdown_speed`` fast.

    Parameters
    ----------
    status : ExitStatus or array_like of int, shape (N,)
        How each flight stopped.
    end_time : float or array_like, shape (N,)
        When (s).
    end_velocity : array_like, shape (3,) or (N, 3)
        Velocity there (m/s, world).
    descent_start : float
        When the landing descent began (s; ``inf`` without a landing).
    touchdown_speed : float
        The fastest floor contact that is a landing (m/s).
    """
    from flatpilot.sim import ExitStatus

    speed = np.linalg.norm(np.asarray(end_velocity, float), axis=-1)
    return ((np.asarray(status) == int(ExitStatus.CRASHED)) & (np.asarray(end_time) >= descent_start)
            & (speed <= touchdown_speed))


def _length(metres: float) -> str:
    """A short human reading of a small length: cm, mm below 1 cm, "under 1 um" below that."""
    if metres < 1e-6:
        return "under 1 um"
    return f"{1000 * metres:.2g} mm" if metres < 0.01 else f"{100 * metres:.1f} cm"

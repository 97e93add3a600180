"""The payload mission: plan, fly and judge a quadrotor carrying a load on a cable (``[payload]``).

A scenario with a ``[payload]`` table flies the pair of :mod:`flatpilot.vehicles.payload`: the
mission's ``start`` and ``goal`` are positions of the **load** (hanging still under the quadrotor);
the goal is the drop-off point. Two kinds of mission:

- **search** (no ``[payload.window]``): a grid search for the load through the world inflated by the
  *hanging pair* -- every box extended downward by the cable length ``L`` (the load at ``x_L`` keeps
  the vertical segment up to ``x_L + L e3`` clear iff ``x_L`` is clear of the extended box) and
  grown by ``max(r_Q, r_L)``, the safety margin and the cable's horizontal swing at ``a_max``
  (``L a_max / g``); the ceiling lowered by ``L``. The search ends ``approach_height`` above the
  drop-off, and a vertical descent follows. Along the pruned waypoints the load flies stop and go:
  one rest-to-rest minimum-derivative leg per straight piece (``[trajectory] order``; 7 in the
  built-in: hover to hover with continuous moments), each timed so that its peak speed is
  ``v_max`` or its peak acceleration ``a_max``, so the load keeps to the free legs of the path and
  the swing stays within what the search allowed for. The whole is slowed uniformly until the
  pair's limits hold (:func:`~flatpilot.trajectory.payload_feasibility.payload_feasibility`: cable
  taut with 20 % of the load's weight, rotor thrusts, tilt, body rate), then checked for the
  quadrotor sphere, the load sphere and the cable segment with exact distances and a certified
  motion allowance; where a body comes too close it is slowed further (less swing), for
  ``max_repair_rounds`` rounds.
- **window** (``[payload.window]``): a wall across the ``[world] bounds`` with a rectangular
  opening; the load trajectory comes from the window planner
  (:mod:`flatpilot.trajectory.payload_window`), called in one place, :func:`plan_window`.

Both fly on the payload closed loop (:func:`flatpilot.sim.payload.simulate_payload`) with the
``[payload] controller`` (the cable controller or the flatness-fed SE(3) law), constant
``[disturbances] wind`` and the preset's (or ``drag``'s) body drag, every step recorded. The judge
measures at every step the clearance of each body against the world -- exact point-box and
segment-box distances, and the bounds -- the load's distance to the drop-off, the tension, the cable
angle from the vertical and the time spent slack. ``SUCCESS`` only when the flight completed, no
body touched anything, the load ended within ``landing_tolerance`` of the drop-off and the cable is
taut at the end.

What a payload scenario cannot ask for is refused before any work (:class:`~flatpilot.errors.InvalidInput`
naming the file, table and key): polytope obstacles (the clearances are exact for boxes only), a
landing (the load is held at the drop-off), a filter, gusts or sensor noise, a time-optimal
trajectory, a sampling planner, an opening smaller than either body.

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import Bounds, Box, World
>>> world = World(Bounds([0, 0, 0], [4, 4, 3]), [Box([1, 1, 0], [2, 2, 1])])
>>> cl = body_clearances(world, np.array([[1.5, 1.5, 2.5]]), np.array([[1.5, 1.5, 1.5]]), 0.2, 0.05)
>>> np.round(cl[:, 0], 3).tolist()                        # quadrotor, load, cable (m)
[0.3, 0.45, 0.5]
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.trajectory.payload_clearance import body_clearances

__all__ = ["PayloadOutcome", "plan_window", "fly_payload", "BODIES"]

#: The bodies whose clearance is measured, in the order of :func:`~flatpilot.trajectory.payload_clearance.body_clearances`.
BODIES = ("quadrotor", "load", "cable")
#: Lowest planned tension as a fraction of the load's weight (the cable stays taut with this margin).
_TENSION_FRACTION = 0.2
#: Uniform slow-downs tried when the trajectory exceeds a limit, and the factor of each.
_SLOWDOWNS, _SLOWDOWN = 10, 1.25
#: Step (s) of the plan's clearance samples.
_CHECK_DT = 0.01


@dataclass(eq=False)
class PayloadOutcome:
    """What a payload mission produced, beside the :class:`~flatpilot.scenario.pipeline.FlightReport`.

    Attributes
    ----------
    params : PayloadParams
        The pair as planned (and as the controller believes it).
    quad_radius : float
        The quadrotor's collision sphere (m).
    goal : ndarray, shape (3,)
        The drop-off point of the load (m).
    reference : LoadReference or None
        The planned load trajectory.
    flight : PayloadFlight or None
        The flown histories, every step.
    clearance : ndarray, shape (3, K) or None
        Flown clearance (m) of the quadrotor sphere, the load sphere and the cable at each step.
    window_plan : WindowPlan or None
        The window planner's answer (window missions).
    min_tension : float
        The lowest tension the load trajectory is planned with (N).
    """

    params: object
    quad_radius: float
    goal: np.ndarray
    reference: object = None
    flight: object = None
    clearance: np.ndarray | None = None
    window_plan: object = None
    min_tension: float = 0.0


def plan_window(params, window, start, goal, quad_radius: float, room):
    """The load trajectory through the ``[payload.window]`` opening: the one call of the window planner.

    Parameters
    ----------
    params : PayloadParams
        The pair.
    window : WindowSpec
        The opening, the wall and the planner's settings.
    start, goal : ndarray, shape (3,)
        Load positions at rest (m).
    quad_radius : float
        The quadrotor's sphere (m).
    room : Bounds
        The room the wall splits (``[world] bounds``).

    Returns
    -------
    WindowPlan
        Truthy with a ``reference`` when solved, else the planner's ``reason``.
    """
    from flatpilot.trajectory.payload_window import plan_by_lowering

    top = window.opening_upper[1] if window.start_top is None else window.start_top
    return plan_by_lowering(params, start, goal, opening_lower=window.opening_lower, opening_upper=window.opening_upper,
                            duration=window.duration, quad_radius=quad_radius, start_top=top, steps=window.steps,
                            vias=window.vias, wall_x=window.wall_x, room_lower=room.lower, room_upper=room.upper,
                            clearance=window.clearance, dt=window.dt, max_iter=window.max_iter)


# ---------------------------------------------------------------------------------------------
def fly_payload(report, stages):
    """Fill a :class:`~flatpilot.scenario.pipeline.FlightReport` for a scenario with ``[payload]``.

    Parameters
    ----------
    report : FlightReport
        Its ``scenario`` has a ``payload`` table; ``world``, ``radius``, ``target``,
        ``search_path``, ``waypoints``, ``status``, ``message``, ``metrics`` and ``payload`` (a
        :class:`PayloadOutcome`) are set here.
    stages : object
        The pipeline's stage timer (``stages.stage(name)`` is a context manager).

    Raises
    ------
    InvalidInput
        For a scenario the payload mission cannot fly as written (module docstring), before any work.
    """
    s = report.scenario
    with stages.stage("world"):
        outcome = _validate(report)
        search_world = _hanging_world(s, report.world, outcome) if s.payload.window is None else None
    report.payload = outcome
    if s.payload.window is None:
        with stages.stage("search"):
            waypoints = _search(report, outcome, search_world)
        if waypoints is None:
            return report
        with stages.stage("trajectory"):
            outcome.reference = _load_trajectory(report, outcome, waypoints)
    else:
        with stages.stage("window planner"):
            _window_trajectory(report, outcome)
    if outcome.reference is None:
        return report
    with stages.stage("simulate"):
        outcome.flight = _simulate(s, outcome)
    with stages.stage("metrics"):
        _judge(report, outcome)
    return report


def _validate(report):
    """Read and check everything before any work; returns the :class:`PayloadOutcome` to fill."""
    from flatpilot.scenario.payload import build_payload
    from flatpilot.scenario.pipeline import build_vehicle, build_world

    s = report.scenario
    _refuse_unsupported(s)
    params = build_payload(s)
    _, quad_radius = build_vehicle(s.vehicle)
    report.radius = quad_radius
    if s.payload.window is None:
        world = build_world(s.world)
        if world.dim != 3 or world.polytopes():
            raise InvalidInput(f"{s.source}: [world]: the payload mission measures clearances exactly against boxes; "
                               f"this world has {len(world.polytopes())} polytope obstacles (give bounds and boxes)")
    else:
        world = _window_world(s, quad_radius)
    report.world = world
    goal = np.array(s.mission.goal, float)
    report.target = goal
    L = params.cable_length
    for name, p in (("mission.start", np.array(s.mission.start, float)), ("mission.goal", goal)):
        cl = body_clearances(world, (p + [0.0, 0.0, L])[None], p[None], quad_radius, params.load_radius)[:, 0]
        if np.any(cl <= 0):
            bodies = ", ".join(b for b, c in zip(BODIES, cl) if c <= 0)
            raise InvalidInput(f"{s.source}: {name}: the load hanging still at {p.tolist()} on its {L:g} m cable "
                               f"touches an obstacle or the bounds ({bodies})")
    if s.mission.waypoints:
        raise InvalidInput(f"{s.source}: [mission] waypoints: the payload mission flies from start to the drop-off")
    weight = params.load_mass * params.quad.gravity
    return PayloadOutcome(params, quad_radius, goal, min_tension=_TENSION_FRACTION * weight)


def _refuse_unsupported(s):
    """Keys a payload scenario cannot use, named with the file and table."""
    d, where = s.disturbances, f"{s.source}: "
    if s.mission.land:
        raise InvalidInput(where + "[mission] land: a payload mission holds the load at the drop-off point (the goal); "
                                   "set land = false and the goal at the drop-off height")
    if s.estimation.filter != "none":
        raise InvalidInput(where + "[estimation] filter: the payload loop flies on the true state; use \"none\"")
    for key in ("gust_std", "position_noise", "velocity_noise", "attitude_noise", "rate_noise"):
        if getattr(d, key) != 0:
            raise InvalidInput(where + f"[disturbances] {key}: the payload loop takes constant wind and drag "
                                       f"only; use 0")
    if s.trajectory.method != "min-snap":
        raise InvalidInput(where + "[trajectory] method: the payload mission plans a minimum-derivative load "
                                   "trajectory")
    if s.trajectory.order < 4:
        raise InvalidInput(where + f"[trajectory] order: the load trajectory must be C^6 for the flatness map "
                                   f"(order >= 4), got {s.trajectory.order}")
    if s.payload.window is None and s.planner.algorithm not in ("astar", "dijkstra"):
        raise InvalidInput(where + f"[planner] algorithm: the payload mission searches a 3-D grid (astar, dijkstra), "
                                   f"got {s.planner.algorithm!r}")


def _window_world(s, quad_radius):
    """The room of ``[world] bounds`` split by the ``[payload.window]`` wall; the opening fits both bodies."""
    from flatpilot.trajectory.payload_window import window_world
    from flatpilot.world import Bounds

    window, where = s.payload.window, f"{s.source}: [payload.window] "
    if s.world.bounds is None or s.world.boxes or s.world.polytopes:
        raise InvalidInput(f"{s.source}: [world] bounds: a window mission's world is a room given by bounds alone "
                           f"(the wall and its opening come from [payload.window])")
    b = np.array(s.world.bounds)
    room = Bounds(b[[0, 2, 4]], b[[1, 3, 5]])
    lo, hi = np.array(window.opening_lower), np.array(window.opening_upper)
    if np.any(lo <= room.lower[1:]) or np.any(hi >= room.upper[1:]):
        raise InvalidInput(where + f"opening_lower: the opening {lo.tolist()} .. {hi.tolist()} (y, z) must lie inside "
                                   f"the room's walls {room.lower[1:].tolist()} .. {room.upper[1:].tolist()}")
    if not room.lower[0] < window.wall_x < room.upper[0]:
        raise InvalidInput(where + f"wall_x: {window.wall_x:g} m is not inside the room along x")
    size = float(np.min(hi - lo))
    bodies = {"quadrotor": 2 * quad_radius, "load": 2 * s.payload.load_radius}
    for body, width in bodies.items():
        if size <= width:
            raise InvalidInput(where + f"opening_upper: the opening's smaller side, {size:g} m, does not pass the "
                                       f"{body} ({width:g} m across)")
    return window_world(lo, hi, wall_x=window.wall_x, room_lower=room.lower, room_upper=room.upper)


# ---------------------------------------------------------------------------------------------
def _search_reach(s, outcome):
    """How far (m) the load's centre keeps from the hanging-pair world: the larger body and the swing."""
    params = outcome.params
    return max(outcome.quad_radius, params.load_radius) + params.cable_length * s.trajectory.a_max / params.quad.gravity


def _hanging_world(s, world, outcome):
    """The world the load's centre must avoid by the search's reach so the hanging pair stays clear.

    Each box is extended downward by the cable length (the cable and the quadrotor hang above the
    load) and the ceiling lowered by it.
    """
    from flatpilot.world import Bounds, Box, World

    L = outcome.params.cable_length
    reach = _search_reach(s, outcome) + s.planner.safety_margin
    lower, upper = world.bounds.lower.copy(), world.bounds.upper.copy()
    upper[2] -= L
    if upper[2] - lower[2] <= 2 * reach:
        raise InvalidInput(f"{s.source}: [payload] cable_length: the world is {world.bounds.size[2]:g} m tall, too low "
                           f"for the pair hanging on a {L:g} m cable with a {reach:.3g} m clearance")
    boxes = [Box([b.lower[0], b.lower[1], max(b.lower[2] - L, lower[2] - 1.0)], b.upper) for b in world.boxes()]
    return World(Bounds(lower, upper), boxes, name=f"{world.name} (hanging pair)")


def _search(report, outcome, world):
    """Grid path of the load through the hanging-pair ``world``; the drop-off appended below its approach point."""
    from flatpilot.scenario.pipeline import _search as search

    s = report.scenario
    approach = outcome.goal + [0.0, 0.0, s.planner.approach_height]
    mission = dataclasses.replace(s.mission, goal=tuple(approach.tolist()), land=False)
    found = search(world, report, mission, s.planner, _search_reach(s, outcome), s.seed)
    if found is None:
        report.message += " (the load's centre, searched with the hanging pair around it)"
        return None
    report.search_path, pruned = found
    return np.vstack([pruned, outcome.goal])


def _load_trajectory(report, outcome, waypoints):
    """The load's stop-and-go trajectory along ``waypoints``, slowed until within limits and clear."""
    s = report.scenario
    spec = s.trajectory
    durations = _leg_durations(waypoints, spec)
    factor = 1.0
    for rounds in range(spec.max_repair_rounds + 1):
        ref, factor = _within_limits(report, outcome, waypoints, durations, factor)
        if ref is None:
            return None
        segment = _first_close_segment(report.world, ref, outcome)
        if segment is None:
            report.waypoints = waypoints
            report.metrics.update(repair_rounds=rounds, time_scale=factor, trajectory_duration=ref.duration)
            return ref
        factor *= _SLOWDOWN
    report.waypoints = waypoints
    report.metrics["repair_rounds"] = spec.max_repair_rounds
    report.status = _status("REPAIR_FAILED")
    report.message = (f"the swinging pair still comes too close to an obstacle on leg {segment} after "
                      f"{spec.max_repair_rounds} slow-downs")
    return None


def _leg_durations(waypoints, spec):
    """Duration (s) of each rest-to-rest leg: its peak speed ``v_max`` or peak acceleration ``a_max``.

    A rest-to-rest minimum-derivative leg of length ``D`` and duration ``T`` peaks at
    ``c_v D / T`` and ``c_a D / T^2``, with ``c_v``, ``c_a`` those of the unit leg.
    """
    from flatpilot.trajectory.spline import min_derivative

    unit = min_derivative(np.array([[0.0], [1.0]]), [1.0], order=spec.order)
    s = np.linspace(0.0, 1.0, 2001)
    c_v, c_a = (float(np.abs(unit.evaluate(s, derivative=k)).max()) for k in (1, 2))
    length = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    return np.maximum(np.maximum(c_v * length / spec.v_max, np.sqrt(c_a * length / spec.a_max)), 1e-3)


def _stop_and_go(waypoints, durations, order, yaw):
    """A load reference resting at every waypoint, so the load keeps to the straight legs of the path."""
    from flatpilot.trajectory.payload_flatness import LoadReference
    from flatpilot.trajectory.spline import min_derivative

    rest = {(i, k): np.zeros(3) for i in range(1, len(waypoints) - 1) for k in range(1, order)}
    return LoadReference(min_derivative(waypoints, durations, order=order, fixed=rest or None), yaw)


def _within_limits(report, outcome, waypoints, durations, factor):
    """``(reference, slow-down factor >= factor)`` within the pair's limits, or ``(None, factor)``, status set."""
    from flatpilot.trajectory.payload_feasibility import payload_feasibility

    s, params = report.scenario, outcome.params
    spec = s.trajectory
    for _ in range(_SLOWDOWNS + 1):
        ref = _stop_and_go(waypoints, factor * durations, spec.order, s.mission.yaw)
        feas = payload_feasibility(ref, params, min_tension=outcome.min_tension, max_tilt=spec.max_tilt,
                                   max_body_rate=spec.max_body_rate)
        if feas:
            return ref, factor
        factor *= _SLOWDOWN
    report.status = _status("INFEASIBLE")
    report.message = (f"the load trajectory exceeds the pair's limits ({', '.join(feas.violations)}) even "
                      f"{factor / _SLOWDOWN:.3g} times slower")
    return None, factor


def _first_close_segment(world, ref, outcome):
    """Index of the first trajectory segment where a body's certified clearance is not positive, or None.

    Samples every :data:`_CHECK_DT` s; between samples a body moves at most its certified speed
    bound times half a step (:func:`~flatpilot.trajectory.payload_feasibility.speed_bounds`), which
    is subtracted.
    """
    from flatpilot.trajectory.payload_feasibility import speed_bounds
    from flatpilot.trajectory.payload_flatness import payload_flat_state

    params = outcome.params
    t = ref.t0 + np.linspace(0.0, ref.duration, int(np.ceil(ref.duration / _CHECK_DT)) + 1)
    fs = payload_flat_state(ref.load_outputs(t), params)
    cl = body_clearances(world, fs.quad_flat[:, :3], fs.ref[:, :3], outcome.quad_radius, params.load_radius)
    v_l, v_q = speed_bounds(ref.position, params)
    step = float(np.max(np.diff(t))) if len(t) > 1 else 0.0
    allowance = np.array([v_q, v_l, max(v_q, v_l)])[:, None] * step / 2
    close = np.any(cl - allowance <= 0, axis=0)
    if not close.any():
        return None
    seg, _ = ref.position.locate(t[np.argmax(close)][None])
    return int(seg[0])


def _window_trajectory(report, outcome):
    """Plan through the window (:func:`plan_window`); a failure is the planner's reason, status ``INFEASIBLE``."""
    s = report.scenario
    start = np.array(s.mission.start, float)
    plan = plan_window(outcome.params, s.payload.window, start, outcome.goal, outcome.quad_radius, report.world.bounds)
    outcome.window_plan = plan
    report.metrics["window_planner"] = {"solved": bool(plan), "reason": plan.reason, "solve_time": plan.solve_time,
                                        "iterations": plan.iterations, "certified_clearance": dict(plan.clearance)}
    if not plan:
        report.status = _status("INFEASIBLE")
        report.message = f"the window planner found no trajectory through the opening: {plan.reason}"
        return
    outcome.reference = plan.reference
    report.waypoints = np.vstack([start, plan.vias, outcome.goal]) if plan.vias is not None else None
    report.metrics["trajectory_duration"] = plan.reference.duration


# ---------------------------------------------------------------------------------------------
def _simulate(s, outcome):
    """Fly the load reference, then hold the drop-off for ``settle_time``, every step recorded."""
    from flatpilot.control.payload import CableController, PayloadSE3Controller
    from flatpilot.scenario.checks import check_flight_memory
    from flatpilot.sim.payload import reference_rows, simulate_payload
    from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad

    params, ref = outcome.params, outcome.reference
    dt = s.simulation.dt
    check_flight_memory(ref.duration + s.simulation.settle_time, dt)
    quad = params.quad if s.disturbances.drag is None else params.quad.replace(
        drag_coefficients=np.array(s.disturbances.drag))
    plant = SuspendedLoad(PayloadParams(quad, params.load_mass, params.cable_length, params.load_radius,
                                        params.load_drag), motor_dynamics=s.vehicle.motor_dynamics)
    controller = (CableController if s.payload.controller == "cable" else PayloadSE3Controller)(params)
    steps = int(np.ceil((ref.duration + s.simulation.settle_time) / dt))
    rows = reference_rows(ref, params, ref.t0 + dt * np.arange(steps + 1))
    start = ref.load_outputs(np.array([ref.t0]))[0, :3]
    return simulate_payload(plant, controller, rows, plant.hover_state(start, yaw=ref.yaw), dt,
                            wind=np.array(s.disturbances.wind))


def _judge(report, outcome):
    """Metrics of the flown states and the mission status."""
    from flatpilot.sim import ExitStatus

    s, fl, params = report.scenario, outcome.flight, outcome.params
    xl, xq = fl.states[:, 0:3], fl.quad_positions
    outcome.clearance = cl = body_clearances(report.world, xq, xl, outcome.quad_radius, params.load_radius)
    hits = np.any(cl <= 0, axis=0)
    dt = s.simulation.dt
    error = float(np.linalg.norm(xl[-1] - outcome.goal))
    taut_end = bool(not fl.slack[-1] and fl.tension[-1] > 0)
    report.metrics.update({
        "payload_goal_error": error, "goal_error": error,
        "min_tension": float(fl.tension[:-1].min()), "max_tension": float(fl.tension[:-1].max()),
        "max_cable_angle": float(fl.cable_angle.max()),
        "slack_time": float(dt * np.count_nonzero(fl.slack[:-1])),
        "clearance": {body: float(c.min()) for body, c in zip(BODIES, cl)},
        "min_clearance": float(cl.min()),
        "collision_time": float(fl.time[np.argmax(hits)]) if hits.any() else None,
        "load_tracking_rmse": float(np.sqrt(np.mean(fl.load_error ** 2))),
        "max_load_error": float(fl.load_error.max()),
        "taut_at_end": taut_end, "duration": float(fl.time[-1]), "steps": int(len(fl.time) - 1),
    })
    if fl.status is not ExitStatus.COMPLETE:
        report.status = _status("DIVERGED")
        report.message = f"the flight stopped: {fl.status.name.lower()}"
    elif hits.any():
        k = int(np.argmax(hits))
        bodies = ", ".join(b for b, c in zip(BODIES, cl[:, k]) if c <= 0)
        report.status = _status("COLLIDED")
        report.message = (f"the {bodies} touched an obstacle at t = {fl.time[k]:.2f} s near "
                          f"{np.round(xl[k], 2).tolist()}")
    elif error > s.mission.landing_tolerance:
        report.status = _status("MISSED_GOAL")
        report.message = f"the load ended {error:.3f} m from the drop-off (tolerance {s.mission.landing_tolerance:g} m)"
    elif not taut_end:
        report.status = _status("MISSED_GOAL")
        report.message = "the load reached the drop-off but the cable is slack at the end"
    else:
        report.message = (f"delivered the load {100 * error:.1f} cm from the drop-off after {fl.time[-1]:.1f} s, cable "
                          f"taut (min tension {report.metrics['min_tension']:.3g} N, largest cable angle "
                          f"{np.degrees(report.metrics['max_cable_angle']):.1f} deg), min clearance "
                          f"{100 * report.metrics['min_clearance']:.1f} cm, no collision")


def _status(name):
    from flatpilot.scenario.pipeline import MissionStatus

    return MissionStatus[name]

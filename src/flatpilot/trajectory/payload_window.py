"""Plan a quadrotor with a suspended load through a window lower than its cable: a nonlinear program.

Formulation. The decision variables are the positions of ``V`` via points of the load,
``z = (w_1, ..., w_V)`` (m). For given ``z`` the load trajectory is the rest-to-rest
minimum-derivative spline (order 7 by default: degree 13, so hover to hover with continuous
moments) through ``start, w_1, ..., w_V, goal`` at fixed, equally spaced knot times over
``duration``; it is linear in ``z``. Through the flatness map
(:mod:`flatpilot.trajectory.payload_flatness`) every sample time ``t_k`` (spacing ``dt``) gives
the quadrotor position ``x_Q``, the load position ``x_L``, the tension and the rotor thrusts.

::

    minimize    J(z) / J(z_0)                     (the spline's cost, J = sum int |x_L^(n)|^2)
    subject to  d(x_Q(t_k), O) >= r_Q + c         quadrotor sphere vs every obstacle box O
                d(x_L(t_k), O) >= r_L + c         load sphere
                d([x_Q, x_L](t_k), O) >= c        cable segment (exact segment-box distance)
                both spheres inside the world bounds
                T(t_k) >= T_min                   cable taut with a margin
                f_min + m <= f_i(t_k) <= f_max - m  rotor thrusts (m: 5 % of the range kept for control)

with ``c`` the planning clearance, one constraint row per sample and quantity. Solved in two
phases with SciPy: a feasible point by bounded least squares on the constraint violations
(``least_squares``, each violation capped so a wild iterate cannot dominate), then SLSQP on the
cost from there (finite-difference gradients; a few dozen variables). The initial guess puts
the via points on the polyline ``start -> through -> goal`` (``through``: a point in the opening).

With ``free_times`` the variables also hold one softmax weight per segment (the shares of the
fixed ``duration``), so the pair can hurry through the opening and dwell elsewhere.

Continuation (:func:`plan_by_lowering`). A tall opening is solved first from the load's
rest-to-rest single-segment trajectory (the wall placed near the start, so the pair crosses while
accelerating and the cable trails the load); the top edge is then lowered step by step, each solve
starting from the previous via points and segment times.

Limits. This is a local method: it finds plans near its initial guess. The continuation passes
openings lower than the hanging pair (cable length plus both spheres), the cable tilted while
crossing, but has not yet reached an opening lower than the cable itself (with a 1 m cable it
stalls near 1.2 m); such problems end ``INFEASIBLE`` with the worst constraint named, never with a
trajectory.

Certificate (:class:`WindowPlan`), in continuous time: the clearances are the sampled distances
less the distance a body can move in half a sample step, with certified speed bounds
(:func:`flatpilot.trajectory.payload_feasibility.speed_bounds`): every point of the cable segment at
time ``t`` is within ``max(|v_Q|, |v_L|) dt / 2`` of the segment at the nearest sample. Tension
and cable angle are certified exactly (:func:`~flatpilot.trajectory.payload_feasibility.payload_feasibility`).
A plan is ``SOLVED`` only if the certified clearances are non-negative and the cable stays taut.

Examples
--------
>>> from flatpilot.trajectory.payload_window import window_world
>>> world = window_world(opening_lower=(-0.6, 1.0), opening_upper=(0.6, 1.8))
>>> len(world.obstacles)
4
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field, replace

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.trajectory.payload_feasibility import PayloadFeasibility, payload_feasibility, speed_bounds
from flatpilot.trajectory.payload_flatness import LoadReference, payload_flat_state
from flatpilot.vehicles.payload import PayloadParams
from flatpilot.world import Bounds, Box, World
from flatpilot.world.collision import segment_box_distance

__all__ = ["WindowStatus", "WindowPlan", "plan_through_window", "plan_by_lowering", "window_world",
           "body_clearances"]


class WindowStatus(enum.IntEnum):
    """How a window plan ended."""

    SOLVED = 0
    INFEASIBLE = 1

    def __bool__(self):
        return self is WindowStatus.SOLVED


@dataclass(frozen=True, eq=False)
class WindowPlan:
    """The result of :func:`plan_through_window`; truthy only when ``SOLVED``.

    Attributes
    ----------
    status : WindowStatus
    reason : str
        What failed, or ``""``.
    reference : LoadReference or None
        The load trajectory (None unless solved).
    clearance : dict of str to float
        Certified continuous-time clearance (m) of ``"quadrotor"``, ``"load"`` and ``"cable"``:
        distance to the nearest obstacle or bound less the body's radius (the cable has none).
    feasibility : PayloadFeasibility or None
        Tension, cable angle, thrust and rate extremes of the plan.
    solve_time : float
        Wall time of the optimization (s).
    iterations : int
        SLSQP iterations.
    vias : ndarray, shape (V, 3) or None
        The solved via points of the load (m), to warm-start a neighbouring problem.
    segment_times : ndarray, shape (V + 1,) or None
        The solved segment durations (s).
    """

    status: WindowStatus
    reason: str
    reference: LoadReference | None
    clearance: dict = field(default_factory=dict)
    feasibility: PayloadFeasibility | None = None
    solve_time: float = 0.0
    iterations: int = 0
    vias: np.ndarray | None = None
    segment_times: np.ndarray | None = None

    def __bool__(self) -> bool:
        return bool(self.status)


def window_world(opening_lower, opening_upper, *, wall_x: float = 0.0, thickness: float = 0.1,
                 room_lower=(-3.0, -2.0, 0.0), room_upper=(3.0, 2.0, 3.0)) -> World:
    """A room split by a wall at ``x = wall_x`` with a rectangular opening.

    Parameters
    ----------
    opening_lower, opening_upper : array_like, shape (2,)
        ``(y, z)`` corners of the opening (m).
    wall_x : float, optional
        Centre of the wall along x (m).
    thickness : float, optional
        Wall thickness (m).
    room_lower, room_upper : array_like, shape (3,), optional
        The world bounds (m).

    Returns
    -------
    World
        Four boxes around the opening (below, above, left, right).
    """
    lo2 = check_array("opening_lower", opening_lower, shape=(2,))
    hi2 = check_array("opening_upper", opening_upper, shape=(2,))
    rlo = check_array("room_lower", room_lower, shape=(3,))
    rhi = check_array("room_upper", room_upper, shape=(3,))
    thickness = check_positive("thickness", thickness)
    if np.any(hi2 <= lo2) or np.any(lo2 <= rlo[1:]) or np.any(hi2 >= rhi[1:]):
        raise InvalidInput(f"opening: expected room_lower < opening_lower < opening_upper < room_upper in (y, z), "
                           f"got {lo2.tolist()} .. {hi2.tolist()}")
    x0, x1 = wall_x - thickness / 2, wall_x + thickness / 2
    boxes = [Box([x0, rlo[1], rlo[2]], [x1, rhi[1], lo2[1]]), Box([x0, rlo[1], hi2[1]], [x1, rhi[1], rhi[2]]),
             Box([x0, rlo[1], lo2[1]], [x1, lo2[0], hi2[1]]), Box([x0, hi2[0], lo2[1]], [x1, rhi[1], hi2[1]])]
    return World(Bounds(rlo, rhi), boxes, name="window")


def _boxes(world):
    boxes = [o for o in world.obstacles if isinstance(o, Box)]
    if len(boxes) != len(world.obstacles):
        raise InvalidInput("world: the payload window planner handles box obstacles only")
    if not boxes:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.array([b.lower for b in boxes]), np.array([b.upper for b in boxes])


def body_clearances(world, x_quad, x_load, quad_radius: float, load_radius: float) -> np.ndarray:
    """Sampled clearances (m) of the quadrotor sphere, the load sphere and the cable, shape (3, K).

    Distance to the nearest box obstacle or bound face, less the radius (exact per sample: the
    cable is the segment ``[x_Q, x_L]``, measured with the segment-box distance).

    Parameters
    ----------
    world : World
        Bounds and box obstacles.
    x_quad, x_load : array_like, shape (K, 3)
        Positions (m).
    quad_radius, load_radius : float
        Sphere radii (m).
    """
    xq = check_array("x_quad", x_quad, shape=(None, 3))
    xl = check_array("x_load", x_load, shape=xq.shape)
    lo, hi = _boxes(world)
    blo, bhi = np.asarray(world.bounds.lower, float), np.asarray(world.bounds.upper, float)
    out = np.empty((3, xq.shape[0]))
    inside = lambda p: np.minimum((p - blo).min(axis=1), (bhi - p).min(axis=1))  # noqa: E731
    if lo.shape[0]:
        dq = segment_box_distance(xq, xq, lo, hi).min(axis=1)
        dl = segment_box_distance(xl, xl, lo, hi).min(axis=1)
        dc = segment_box_distance(xq, xl, lo, hi).min(axis=1)
    else:
        dq = dl = dc = np.full(xq.shape[0], np.inf)
    out[0] = np.minimum(dq, inside(xq)) - quad_radius
    out[1] = np.minimum(dl, inside(xl)) - load_radius
    out[2] = np.minimum(dc, np.minimum(inside(xq), inside(xl)))
    return out


def plan_through_window(params: PayloadParams, world: World, start, goal, *, duration: float, through=None,
                        quad_radius: float, vias: int = 4, clearance: float = 0.03, min_tension: float | None = None,
                        dt: float = 0.01, order: int = 7, max_iter: int = 200, initial=None,
                        free_times: bool = False, initial_times=None) -> WindowPlan:
    """Plan the load trajectory of the pair from ``start`` to ``goal`` (both hanging still).

    Parameters
    ----------
    params : PayloadParams
        The pair (``load_radius`` is the load sphere).
    world : World
        Bounds and box obstacles (e.g. :func:`window_world`).
    start, goal : array_like, shape (3,)
        Load positions (m), the pair at rest.
    duration : float
        Flight time (s).
    through : array_like, shape (3,), optional
        A point of the load's path to start from (e.g. in the opening); default the midpoint.
    quad_radius : float
        The quadrotor's sphere (m).
    vias : int, optional
        Number of free via points (default 4).
    clearance : float, optional
        Planning margin on every distance (m); must exceed the certification's motion allowance.
    min_tension : float, optional
        Lowest cable tension (N); default 20 % of the load's weight.
    dt : float, optional
        Constraint sampling step (s).
    order : int, optional
        Derivative minimized by the spline (>= 4).
    max_iter : int, optional
        SLSQP iteration limit.
    initial : array_like, shape (vias, 3), optional
        Initial via points (overrides ``through``).
    free_times : bool, optional
        Also optimize how ``duration`` is shared between the ``vias + 1`` segments (softmax
        weights, so no segment is more than e^2 times another), letting the pair hurry through
        a swing and dwell elsewhere. Default False: equal segments.
    initial_times : array_like, shape (vias + 1,), optional
        Initial segment durations (s, positive; rescaled to ``duration``); only with ``free_times``.

    Returns
    -------
    WindowPlan
        ``INFEASIBLE`` with the reason when the solver cannot satisfy the constraints or the
        certificate fails; never a reference on failure.
    """
    from scipy.optimize import least_squares, minimize

    from flatpilot.trajectory.spline import min_derivative

    if not isinstance(params, PayloadParams):
        raise InvalidInput(f"params: expected PayloadParams, got {type(params).__name__}")
    if not isinstance(world, World) or world.dim != 3:
        raise InvalidInput("world: expected a 3-D World")
    a = check_array("start", start, shape=(3,))
    b = check_array("goal", goal, shape=(3,))
    duration = check_positive("duration", duration)
    r_q = check_positive("quad_radius", quad_radius)
    clearance = check_positive("clearance", clearance, allow_zero=True)
    dt = check_positive("dt", dt)
    if isinstance(vias, bool) or not isinstance(vias, (int, np.integer)) or vias < 1:
        raise InvalidInput(f"vias: expected a positive integer, got {vias!r}")
    g = params.quad.gravity
    t_min = 0.2 * params.load_mass * g if min_tension is None else check_positive("min_tension", min_tension,
                                                                                  allow_zero=True)
    if initial is not None:
        z0 = check_array("initial", initial, shape=(vias, 3)).ravel()
    else:
        mid = (a + b) / 2 if through is None else check_array("through", through, shape=(3,))
        s = np.linspace(0, 1, vias + 2)[1:-1]
        z0 = np.array([a + 2 * u * (mid - a) if u <= 0.5 else mid + (2 * u - 1) * (b - mid) for u in s]).ravel()
    n_free = 3 * vias
    if free_times:
        w0 = np.zeros(vias + 1)
        if initial_times is not None:
            times = check_array("initial_times", initial_times, shape=(vias + 1,))
            if np.any(times <= 0):
                raise InvalidInput(f"initial_times: expected positive durations, got {times.tolist()}")
            w0 = np.log(times)
        z0 = np.concatenate([z0, w0 - w0.mean()])
    t = np.linspace(0.0, duration, int(np.ceil(duration / dt)) + 1)
    quad = params.quad
    margin = 0.05 * (quad.rotor_thrust_max - quad.rotor_thrust_min)

    def spline(z):
        if free_times:
            w = np.exp(z[n_free:] - z[n_free:].max())
            seg = duration * w / w.sum()
        else:
            seg = np.full(vias + 1, duration / (vias + 1))
        return min_derivative(np.vstack([a, z[:n_free].reshape(vias, 3), b]), seg, order=order)

    J0 = max(spline(z0).cost, 1e-12)
    cache = {}

    def constraints(z):
        key = z.tobytes()
        if key in cache:
            return cache[key]
        ref = LoadReference(spline(z))
        rows = ref.load_outputs(t)
        tn = np.linalg.norm(rows[:, 6:9] + [0, 0, g], axis=1)
        tens = (params.load_mass * tn - t_min) / (params.load_mass * g)
        if np.any(tn <= 1e-6 * g):   # no tension: the quadrotor's motion is undefined; push away
            out = np.concatenate([np.minimum(tens, -1.0), -np.ones(3 * len(t) + 2 * len(t))])
        else:
            fs = payload_flat_state(rows, params)
            cl = body_clearances(world, fs.quad_flat[:, :3], rows[:, :3], r_q, params.load_radius) - clearance
            f = fs.rotor_thrusts
            span = quad.rotor_thrust_max - quad.rotor_thrust_min
            rot_hi = (quad.rotor_thrust_max - margin - f.max(axis=1)) / span
            rot_lo = (f.min(axis=1) - quad.rotor_thrust_min - margin) / span
            out = np.concatenate([tens, cl.ravel(), rot_hi, rot_lo])
        cache.clear()
        cache[key] = out
        return out

    t0 = time.perf_counter()
    blo = np.asarray(world.bounds.lower, float) + params.load_radius
    bhi = np.asarray(world.bounds.upper, float) - params.load_radius
    # phase 1: a feasible point by least squares on the (capped) constraint violations
    lo = np.concatenate([np.tile(blo, vias), np.full(len(z0) - n_free, -1.0)])
    hi = np.concatenate([np.tile(bhi, vias), np.full(len(z0) - n_free, 1.0)])
    z0 = np.clip(z0, lo, hi)
    phase1 = least_squares(lambda z: np.minimum(np.maximum(-constraints(z), 0.0), 5.0), z0,
                           bounds=(lo, hi), max_nfev=int(max_iter) * 3)
    z1 = phase1.x
    sol = minimize(lambda z: spline(z).cost / J0, z1, method="SLSQP", bounds=list(zip(lo, hi)),
                   constraints=[{"type": "ineq", "fun": constraints}],
                   options={"maxiter": int(max_iter), "ftol": 1e-6})
    elapsed = time.perf_counter() - t0
    worst = float(constraints(sol.x).min())
    if worst < -1e-6:
        return WindowPlan(WindowStatus.INFEASIBLE, f"the optimizer found no trajectory meeting every constraint "
                          f"(worst constraint {worst:.3g}; SLSQP: {sol.message})", None,
                          solve_time=elapsed, iterations=int(sol.nit))
    sp = spline(sol.x)
    plan = _certify(LoadReference(sp), params, world, r_q, t_min, t, elapsed, int(sol.nit))
    return replace(plan, vias=sol.x[:n_free].reshape(vias, 3), segment_times=np.asarray(sp.durations, float))


def _certify(ref, params, world, r_q, t_min, t, elapsed, iterations):
    """Continuous-time clearances and tension of a candidate plan; SOLVED only if all hold."""
    feas = payload_feasibility(ref, params, min_tension=t_min)
    fs = payload_flat_state(ref.load_outputs(t), params)
    cl = body_clearances(world, fs.quad_flat[:, :3], fs.ref[:, :3], r_q, params.load_radius).min(axis=1)
    v_l, v_q = speed_bounds(ref.position, params)
    step = float(np.max(np.diff(t)))
    allow = np.array([v_q, v_l, max(v_q, v_l)]) * step / 2
    cert = {name: float(c - m) for name, c, m in zip(("quadrotor", "load", "cable"), cl, allow)}
    bad = [k for k, v in cert.items() if v < 0]
    if bad or "tension" in feas.violations:
        what = (f"clearance of the {', '.join(bad)} not certified (motion allowance {allow.max():.3g} m)" if bad
                else f"cable tension falls to {feas.min_tension:.3g} N")
        return WindowPlan(WindowStatus.INFEASIBLE, what, None, cert, feas, elapsed, iterations)
    return WindowPlan(WindowStatus.SOLVED, "", ref, cert, feas, elapsed, iterations)


def plan_by_lowering(params: PayloadParams, start, goal, *, opening_lower, opening_upper, duration: float,
                     quad_radius: float, start_top: float, steps: int = 5, vias: int = 3, wall_x: float = 0.0,
                     room_lower=(-3.0, -2.0, 0.0), room_upper=(3.0, 2.0, 3.0), **options) -> WindowPlan:
    """Pass a window lower than the cable by continuation: solve a tall opening, then lower its top.

    The first problem has the opening's top edge at ``start_top``; each of the ``steps`` following
    problems lowers it by an equal amount down to ``opening_upper[1]`` and starts from the previous
    solution (via points and segment times). The first guess is the load's rest-to-rest
    single-segment minimum-derivative trajectory from ``start`` to ``goal``, sampled at ``vias``
    equally spaced times: with the wall near the start, the pair crosses while accelerating, the
    cable trailing the load at an angle, which the solves then shape into the swing. Segment
    times are free (``free_times``).

    Parameters
    ----------
    params : PayloadParams
        The pair.
    start, goal : array_like, shape (3,)
        Load positions at rest (m).
    opening_lower, opening_upper : array_like, shape (2,)
        ``(y, z)`` corners of the final opening (m), as for :func:`window_world`.
    duration : float
        Flight time (s).
    quad_radius : float
        The quadrotor's sphere (m).
    start_top : float
        Top edge of the first, taller opening (m), ``>= opening_upper[1]``.
    steps : int, optional
        Number of lowering steps after the first solve.
    vias : int, optional
        Free via points of the load.
    wall_x : float, optional
        Centre of the wall along x (m).
    room_lower, room_upper : array_like, shape (3,), optional
        World bounds (m).
    **options
        Passed to :func:`plan_through_window` (``clearance``, ``min_tension``, ``dt``, ``max_iter``, ...).

    Returns
    -------
    WindowPlan
        The final opening's plan, ``solve_time`` summed over every solve; ``INFEASIBLE`` naming
        the opening height at which the continuation stopped.
    """
    from flatpilot.trajectory.spline import min_derivative

    lo2 = check_array("opening_lower", opening_lower, shape=(2,))
    hi2 = check_array("opening_upper", opening_upper, shape=(2,))
    start_top = float(check_array("start_top", start_top))
    if start_top < hi2[1]:
        raise InvalidInput(f"start_top: expected at least the opening's top edge {hi2[1]:g} m, got {start_top:g}")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
        raise InvalidInput(f"steps: expected a non-negative integer, got {steps!r}")
    a = check_array("start", start, shape=(3,))
    b = check_array("goal", goal, shape=(3,))
    duration = check_positive("duration", duration)
    line = min_derivative(np.vstack([a, b]), [duration], order=options.get("order", 7))
    initial = line.evaluate(np.linspace(0.0, duration, vias + 2)[1:-1])
    times, total = None, 0.0
    for top in np.linspace(start_top, hi2[1], steps + 1):
        world = window_world(lo2, [hi2[0], top], wall_x=wall_x, room_lower=room_lower, room_upper=room_upper)
        plan = plan_through_window(params, world, a, b, duration=duration, quad_radius=quad_radius, vias=vias,
                                   initial=initial, free_times=True, initial_times=times, **options)
        total += plan.solve_time
        if not plan:
            return replace(plan, reason=f"opening {top - lo2[1]:.3g} m high: {plan.reason}", solve_time=total)
        initial, times = plan.vias, plan.segment_times
    return replace(plan, solve_time=total)

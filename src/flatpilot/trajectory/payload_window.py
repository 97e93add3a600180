"""Plan a quadrotor with a suspended load through a window lower than its cable: a nonlinear program.

Formulation (:func:`plan_through_window`). The load's trajectory ``x_L(t)`` is the rest-to-rest
minimum-derivative spline (order 7: degree 13, hover to hover with continuous moments) through
``start, w_1, ..., w_V, goal`` at fixed knot times; it is linear in the via points ``w``, so the
load's position and derivatives 0..6 at every sample time ``t_k`` (spacing ``dt``) are
``Y_k = E_k w + e_k``. The program, solved by IPOPT through CasADi with exact first and second
derivatives (the flatness map written symbolically, :mod:`flatpilot.trajectory.payload_nlp`)::

    variables   w (V, 3); Y_k (21,) lifted per sample (scaled by tau^-j for derivative j);
                one plane (n, d) per sample, box and body
    minimize    sum_k |x_Q^(4)(Y_k)|^2 dt              (the quadrotor's snap: its moments)
    subject to  Y_k = E_k w + e_k
                m_L |x_L'' + g e3| >= T_min              cable taut with a margin
                f_min + m <= f_i(Y_k) <= f_max - m       rotor thrusts, m: 5 % of their range
                both spheres inside the world bounds
                for every box B, sample k and body:      (separating planes, exact for convex bodies)
                    n . v + d <= 0 for the 8 corners v of B,   |n|^2 <= 1,
                    n . x_Q + d >= r_Q + c   (quadrotor sphere)
                    n . x_L + d >= r_L + c   (load sphere)
                    n . x_Q + d >= c,  n . x_L + d >= c   (cable segment)

with ``x_Q = x_L + L t / |t|``, ``t = x_L'' + g e3`` (the flatness map) and ``c`` the planning
clearance. A body is at distance ``>= r`` from a box exactly when such a plane exists, so the
clearance constraints are smooth and lose nothing. The planes start through the box points
nearest the bodies of the initial guess.

Continuation (:func:`plan_by_lowering`, the window entry point). An opening the hanging pair
passes upright is solved first from the load's straight rest-to-rest trajectory (the wall near
the start, so the pair crosses while accelerating); the top edge is then lowered step by step,
each solve starting from the previous via points.

Certificate (:class:`WindowPlan`), in continuous time: the clearances are exact sampled distances
less the distance a body can move in half a sample step (:mod:`flatpilot.trajectory.payload_clearance`);
tension and cable angle are certified exactly, the rotor thrusts are checked against their limits
every ``certify_dt`` (:func:`~flatpilot.trajectory.payload_feasibility.payload_feasibility`). A
plan is ``SOLVED`` only if the certified clearances are non-negative, the cable stays taut and
the rotors stay in their limits, whatever IPOPT reported; otherwise it is ``INFEASIBLE`` with the
failed check and IPOPT's status in the reason, never with a trajectory.

Reach and limits. With 0.1 kg on a 1 m cable under a hummingbird, lowering 1.3 m -> 1.1 m -> 0.9 m
passes an opening lower than the cable: the load swings through with the cable up to 56 degrees
from the vertical, using the opening's width. IPOPT converges slowly on these openings (it stops
at its iteration limit; the certificate decides), so the continuation takes a minute or more;
from a neighbouring plan a solve takes seconds. A 0.8 m opening was not reached. This is a local
method: it finds plans near its initial guess.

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
from flatpilot.trajectory.payload_clearance import BODIES, body_clearances, certify_clearance, obstacle_boxes
from flatpilot.trajectory.payload_feasibility import PayloadFeasibility, payload_feasibility
from flatpilot.trajectory.payload_flatness import LoadReference, payload_flat_state
from flatpilot.trajectory.payload_nlp import box_vertices, initial_planes, pair_flatness_function, separating_planes
from flatpilot.vehicles.payload import PayloadParams
from flatpilot.world import Bounds, Box, World

__all__ = ["WindowStatus", "WindowPlan", "plan_through_window", "plan_by_lowering", "window_world",
           "body_clearances", "check_opening"]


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
        IPOPT iterations.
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


def plan_through_window(params: PayloadParams, world: World, start, goal, *, duration: float, quad_radius: float,
                        through=None, vias: int = 8, clearance: float = 0.04, min_tension: float | None = None,
                        dt: float = 0.02, order: int = 7, max_iter: int = 500, initial=None, segment_times=None,
                        yaw: float = 0.0, thrust_margin: float = 0.05, certify_dt: float = 0.002) -> WindowPlan:
    """Plan the load trajectory of the pair from ``start`` to ``goal`` (both hanging still).

    The nonlinear program of the module docstring, solved by IPOPT with exact derivatives.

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
    quad_radius : float
        The quadrotor's sphere (m).
    through : array_like, shape (3,), optional
        A point of the load's path for the initial guess (e.g. in the opening); default the midpoint.
    vias : int, optional
        Number of free via points, at equally spaced times (default 8).
    clearance : float, optional
        Planning margin on every distance (m); it must exceed the distance a body moves in half
        a sampling step ``dt``, or the certificate fails.
    min_tension : float, optional
        Lowest cable tension (N); default 20 % of the load's weight.
    dt : float, optional
        Constraint sampling step (s).
    order : int, optional
        Derivative minimized by the spline through the via points (>= 4; 7 by default, so the
        pair leaves and reaches rest with continuous moments).
    max_iter : int, optional
        IPOPT iteration limit.
    initial : array_like, shape (vias, 3), optional
        Initial via points (overrides ``through``).
    segment_times : array_like, shape (vias + 1,), optional
        Fixed durations of the segments between the via points (s, positive; rescaled to
        ``duration``). Default equal.
    yaw : float, optional
        Constant heading of the quadrotor (rad).
    thrust_margin : float, optional
        Fraction of the rotor thrust range kept free for control at each end (default 5 %).
    certify_dt : float, optional
        Sampling step of the continuous-time certificate (s).

    Returns
    -------
    WindowPlan
        ``INFEASIBLE`` with the reason when the solver cannot satisfy the constraints or the
        certificate fails; never a reference on failure.
    """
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
    certify_dt = check_positive("certify_dt", certify_dt)
    margin = check_positive("thrust_margin", thrust_margin, allow_zero=True)
    if margin >= 0.5:
        raise InvalidInput(f"thrust_margin: expected a fraction below 0.5, got {margin:g}")
    for name, value, low in (("vias", vias, 1), ("order", order, 4), ("max_iter", max_iter, 1)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise InvalidInput(f"{name}: expected an integer >= {low}, got {value!r}")
    if segment_times is None:
        seg = np.full(vias + 1, duration / (vias + 1))
    else:
        seg = check_array("segment_times", segment_times, shape=(vias + 1,))
        if np.any(seg <= 0):
            raise InvalidInput(f"segment_times: expected positive durations, got {seg.tolist()}")
        seg = seg * duration / seg.sum()
    g = params.quad.gravity
    t_min = 0.2 * params.load_mass * g if min_tension is None else check_positive("min_tension", min_tension,
                                                                                  allow_zero=True)
    if initial is not None:
        w0 = check_array("initial", initial, shape=(vias, 3))
    else:
        mid = (a + b) / 2 if through is None else check_array("through", through, shape=(3,))
        w0 = _polyline_vias(a, mid, b, vias)
    t0 = time.perf_counter()
    problem = _WindowNLP(params, world, a, b, seg, r_q, int(vias), clearance, t_min, dt, int(order),
                         float(yaw), margin, int(max_iter))
    w, message, iterations = problem.solve(w0)
    elapsed = time.perf_counter() - t0
    ref = problem.reference(w)
    plan = _certify(ref, params, world, r_q, t_min, certify_dt, elapsed, iterations)
    if not plan:
        worst_name, worst = problem.worst_constraint(ref)
        plan = replace(plan, reason=f"{plan.reason} (IPOPT: {message}; worst planned constraint: {worst_name}, "
                                    f"{worst:.3g} from its limit)")
    return replace(plan, vias=w, segment_times=np.asarray(ref.position.durations, float))


def _polyline_vias(a, mid, b, vias):
    """``vias`` points equally spaced in parameter along ``a -> mid -> b``, shape (vias, 3)."""
    s = np.linspace(0, 1, vias + 2)[1:-1]
    return np.array([a + 2 * u * (mid - a) if u <= 0.5 else mid + (2 * u - 1) * (b - mid) for u in s])


class _WindowNLP:
    """The nonlinear program of :func:`plan_through_window`, built once in CasADi."""

    def __init__(self, params, world, a, b, durations, r_q, vias, clearance, t_min, dt, order, yaw, margin, max_iter):
        import casadi as ca

        from flatpilot.trajectory.spline import min_derivative
        self.params, self.world, self.a, self.b, self.yaw = params, world, a, b, yaw
        self.r_q, self.clearance, self.t_min, self.order, self.vias = r_q, clearance, t_min, order, vias
        self.durations = durations
        duration = float(durations.sum())
        self.t = np.linspace(0.0, duration, int(np.ceil(duration / dt)) + 1)
        K = self.t.size
        basis = min_derivative(np.eye(vias + 2), self.durations, order=order)
        E = basis.derivatives_at(self.t, 7)                   # (7, K, V + 2): x^(k)(t_j) = E[k, j] @ waypoints
        self.lo, self.hi = obstacle_boxes(world)
        B = self.lo.shape[0]
        sample = _sample_constraints(params, world, self.lo, self.hi, r_q, clearance, t_min, yaw, margin)
        z = ca.MX.sym("w", 3 * vias)
        tau = float(np.mean(durations))                       # derivative k scaled by tau^-k for IPOPT
        self.row_scale = np.repeat(tau ** -np.arange(7.0), 3)[:, None]
        Ys = ca.MX.sym("y", 21, K)                            # x_L^(0..6) at every sample, lifted and scaled
        Y = ca.DM(self.row_scale) * Ys
        planes = ca.MX.sym("planes", 4, 3 * B * K)            # per sample: quadrotor, load, cable planes
        W = ca.vertcat(ca.DM(a).T, ca.reshape(z, 3, vias).T, ca.DM(b).T)
        spline = ca.vertcat(*[(ca.DM(E[k]) @ W).T for k in range(7)])
        rows, snap = sample.map(K)(Y, planes) if B else sample.map(K)(Y)
        cost = ca.sum2(snap) * dt
        self.cost = ca.Function("cost", [Ys, planes], [cost])
        self.scale = ca.MX.sym("scale")
        g_all = ca.vertcat(ca.vec(Ys - spline / ca.DM(self.row_scale)), ca.vec(rows))
        self.n_equal = 21 * K
        self.solver = ca.nlpsol("window", "ipopt",
                                {"x": ca.vertcat(z, ca.vec(Ys), ca.vec(planes)), "f": cost / self.scale, "g": g_all,
                                 "p": self.scale},
                                {"print_time": False, "ipopt.sb": "yes", "ipopt.print_level": 0,
                                 "ipopt.tol": 1e-7, "ipopt.constr_viol_tol": 1e-7,
                                 "ipopt.mu_strategy": "adaptive", "ipopt.max_iter": max_iter})
        self.lbg = np.concatenate([np.zeros(self.n_equal), np.zeros(g_all.shape[0] - self.n_equal)])
        self.ubg = np.concatenate([np.zeros(self.n_equal), np.full(g_all.shape[0] - self.n_equal, np.inf)])

    def solve(self, w0):
        """IPOPT from the via points ``w0`` (V, 3); returns the via points, IPOPT's status and iterations."""
        rows = self.reference(w0).load_outputs(self.t)[:, :21].T
        planes0 = self._initial_planes(rows)
        x0 = np.concatenate([w0.ravel(), (rows / self.row_scale).T.ravel(), planes0.T.ravel()])
        scale = max(float(self.cost(rows / self.row_scale, planes0)), 1e-9)
        out = self.solver(x0=x0, p=scale, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        return (np.asarray(out["x"]).ravel()[:3 * self.vias].reshape(self.vias, 3),
                str(stats.get("return_status", "unknown")), int(stats.get("iter_count", 0)))

    def _initial_planes(self, rows):
        """Planes (4, 3 B K) through the box points nearest the bodies of the samples ``rows`` (21, K)."""
        tv = rows[6:9].T + [0.0, 0.0, self.params.quad.gravity]
        xl = rows[:3].T
        xq = xl + self.params.cable_length * tv / np.maximum(np.linalg.norm(tv, axis=1, keepdims=True), 1e-9)
        B, K = self.lo.shape[0], self.t.size
        if not B:
            return np.zeros((4, 0))
        lo, hi = np.tile(self.lo, (K, 1)), np.tile(self.hi, (K, 1))   # sample-major, boxes inner
        XQ, XL = np.repeat(xq, B, axis=0), np.repeat(xl, B, axis=0)
        planes = [initial_planes(p0, p1, lo, hi).reshape(4, K, B) for p0, p1 in ((XQ, XQ), (XL, XL), (XQ, XL))]
        return np.concatenate(planes, axis=2).reshape(4, 3 * B * K)

    def reference(self, w):
        """The load reference through ``start, w, goal``."""
        from flatpilot.trajectory.spline import min_derivative

        pp = min_derivative(np.vstack([self.a, w, self.b]), self.durations, order=self.order)
        return LoadReference(pp, self.yaw)

    def worst_constraint(self, ref):
        """The most violated planned limit at the samples, exact: ``(name, value)`` (value < 0 violated)."""
        p, quad = self.params, self.params.quad
        rows = ref.load_outputs(self.t)
        tension = p.load_mass * np.linalg.norm(rows[:, 6:9] + [0, 0, quad.gravity], axis=1)
        checks = {"cable tension (N)": float(tension.min() - self.t_min)}
        if tension.min() > 1e-6:
            fs = payload_flat_state(rows, p)
            cl = body_clearances(self.world, fs.quad_flat[:, :3], rows[:, :3], self.r_q, p.load_radius)
            for name, c in zip(BODIES, cl.min(axis=1)):
                checks[f"{name} clearance (m)"] = float(c - self.clearance)
            f = fs.rotor_thrusts
            checks["rotor thrust (N)"] = float(min(quad.rotor_thrust_max - f.max(), f.min() - quad.rotor_thrust_min))
        name = min(checks, key=checks.get)
        return name, checks[name]


def _sample_constraints(params, world, lower, upper, r_q, clearance, t_min, yaw, margin):
    """The constraint rows of one sample (all ``>= 0``) and its cost term, as a CasADi function.

    Inputs ``y (21,)`` (``x_L^(0..6)``) and, with boxes, ``planes (4, 3 B)`` (the quadrotor's,
    the load's and the cable's plane for each box); outputs the rows (tension, rotor thrusts,
    bounds, planes) and ``|x_Q^(4)|^2``.
    """
    import casadi as ca
    quad, g, mL = params.quad, params.quad.gravity, params.load_mass
    y = ca.SX.sym("y", 21)
    xq, t2, rot, _, snap = pair_flatness_function(params, yaw)(y)
    xl = y[0:3]
    span = quad.rotor_thrust_max - quad.rotor_thrust_min
    m = margin * span
    blo, bhi = np.asarray(world.bounds.lower, float), np.asarray(world.bounds.upper, float)
    cq, cl = r_q + clearance, params.load_radius + clearance
    groups = {
        "cable tension": (t2 - (t_min / mL) ** 2) / g ** 2,
        "rotor thrust": ca.vertcat(quad.rotor_thrust_max - m - rot, rot - quad.rotor_thrust_min - m) / span,
        "world bounds": ca.vertcat(xq - ca.DM(blo + cq), ca.DM(bhi - cq) - xq, xl - ca.DM(blo + cl),
                                   ca.DM(bhi - cl) - xl),
    }
    B = lower.shape[0]
    inputs = [y]
    if B:
        planes = ca.SX.sym("planes", 4, 3 * B)
        verts = np.array([box_vertices(lo, hi) for lo, hi in zip(lower, upper)])
        XQ, XL = ca.repmat(xq, 1, B), ca.repmat(xl, 1, B)
        groups["quadrotor clearance"] = separating_planes(planes[:, :B], [XQ], verts, np.full(B, cq))
        groups["load clearance"] = separating_planes(planes[:, B:2 * B], [XL], verts, np.full(B, cl))
        groups["cable clearance"] = separating_planes(planes[:, 2 * B:], [XQ, XL], verts, np.full(B, clearance))
        inputs.append(planes)
    rows = ca.vertcat(*[ca.vec(v) for v in groups.values()])
    return ca.Function("sample_constraints", inputs, [rows, ca.sumsqr(snap)])


def _certify(ref, params, world, r_q, t_min, dt, elapsed, iterations):
    """Continuous-time clearances, tension and rotor thrusts of a candidate plan; SOLVED only if all hold."""
    feas = payload_feasibility(ref, params, min_tension=t_min, dt=dt)
    if "tension" in feas.violations:
        return WindowPlan(WindowStatus.INFEASIBLE, f"cable tension falls to {feas.min_tension:.3g} N", None, {},
                          feas, elapsed, iterations)
    cert, allow = certify_clearance(ref, params, world, r_q, dt)
    bad = [k for k, v in cert.items() if v < 0]
    if bad:
        return WindowPlan(WindowStatus.INFEASIBLE, f"clearance of the {', '.join(bad)} not certified "
                          f"(motion allowance {allow:.3g} m)", None, cert, feas, elapsed, iterations)
    if "rotor_thrust" in feas.violations:
        return WindowPlan(WindowStatus.INFEASIBLE, f"rotor thrusts leave the limits ({feas.min_rotor_thrust:.3g} .. "
                          f"{feas.max_rotor_thrust:.3g} N)", None, cert, feas, elapsed, iterations)
    return WindowPlan(WindowStatus.SOLVED, "", ref, cert, feas, elapsed, iterations)


def check_opening(opening_lower, opening_upper, quad_radius: float, load_radius: float, clearance: float) -> None:
    """Refuse an opening either body cannot pass even alone.

    Parameters
    ----------
    opening_lower, opening_upper : array_like, shape (2,)
        ``(y, z)`` corners of the opening (m).
    quad_radius, load_radius : float
        Sphere radii (m).
    clearance : float
        Planning margin on each side (m).

    Raises
    ------
    InvalidInput
        Naming ``opening_upper``, the opening's size and the body that does not fit.
    """
    size = check_array("opening_upper", opening_upper, shape=(2,)) - check_array("opening_lower", opening_lower,
                                                                                  shape=(2,))
    for body, r in (("quadrotor", quad_radius), ("load", load_radius)):
        need = 2 * (r + clearance)
        if size.min() <= need:
            raise InvalidInput(f"opening_upper: the opening ({size[0]:.3g} m wide, {size[1]:.3g} m high) is smaller "
                               f"than the {body}'s sphere with the clearance ({need:.3g} m across)")


def plan_by_lowering(params: PayloadParams, start, goal, *, opening_lower, opening_upper, duration: float,
                     quad_radius: float, start_top: float, steps: int = 5, vias: int = 3, wall_x: float = 0.0,
                     room_lower=(-3.0, -2.0, 0.0), room_upper=(3.0, 2.0, 3.0), **options) -> WindowPlan:
    """Pass a window lower than the cable by continuation: solve a tall opening, then lower its top.

    The first problem has the opening's top edge at ``start_top``; each of the ``steps`` following
    problems lowers it by an equal amount down to ``opening_upper[1]`` and starts from the previous
    solution's via points. The first guess is the load's rest-to-rest single-segment
    minimum-derivative trajectory from ``start`` to ``goal``, sampled at ``vias`` equally spaced
    times: with the wall near the start, the pair crosses while accelerating, the cable trailing
    the load at an angle, which the solves then shape into the swing.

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

    Raises
    ------
    InvalidInput
        Before any solve, for an opening narrower or lower than either body's sphere plus the
        planning clearance on both sides (``opening_upper`` named).
    """
    from flatpilot.trajectory.spline import min_derivative

    lo2 = check_array("opening_lower", opening_lower, shape=(2,))
    hi2 = check_array("opening_upper", opening_upper, shape=(2,))
    check_opening(lo2, hi2, check_positive("quad_radius", quad_radius), params.load_radius,
                  options.get("clearance", 0.04))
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
    total = 0.0
    for top in np.linspace(start_top, hi2[1], steps + 1):
        world = window_world(lo2, [hi2[0], top], wall_x=wall_x, room_lower=room_lower, room_upper=room_upper)
        plan = plan_through_window(params, world, a, b, duration=duration, quad_radius=quad_radius, vias=vias,
                                   initial=initial, **options)
        total += plan.solve_time
        if not plan:
            return replace(plan, reason=f"opening {top - lo2[1]:.3g} m high: {plan.reason}", solve_time=total)
        initial = plan.vias
    return replace(plan, solve_time=total)

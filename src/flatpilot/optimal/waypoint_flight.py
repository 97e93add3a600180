"""Time-optimal quadrotor flight through waypoints at the rotor limits (direct multiple shooting).

The problem (after Foehn, Romero & Scaramuzza, "Time-optimal planning for quadrotor waypoint
flight", Science Robotics 2021, with the waypoint order and the node of each waypoint fixed in
advance instead of their progress variables)::

    min  sum_i T_i  (+ rho sum_k |f_{k+1} - f_k|^2 / f_max^2, a small smoothing, below)
    s.t. x' = f(x, f_rotor)                  the rigid body, rotor thrusts as inputs
         f_min <= f_rotor <= f_max           at every interval (the true limits, or a fraction)
         |p(t_i) - w_i| <= tolerance        at the last node of phase i (waypoint i + 1)
         start at rest, level, heading 0 at w_0; end so at the last waypoint
         optional at every node and RK4 substep: |v| <= v_max, tilt <= max_tilt,
         |w_B|_inf <= max_body_rate, obstacle clearance (see below), inside the world's bounds

One phase per waypoint-to-waypoint segment with its own free duration ``T_i`` and ``N`` shooting
intervals. The warm start is minimum snap through the waypoints scaled to the same limits
(:func:`flatpilot.trajectory.scale_to_limits`): its node states and rotor thrusts through the
flatness map, its segment durations as ``T_i``. That scaled trajectory is also the answer kept
when the solver does not converge: it is feasible by construction.

Obstacle clearance at the nodes uses, for each convex obstacle ``{x : A x <= b}`` (unit normals),
boxes and polytopes alike, the face distance ``max_j (a_j . p - b_j)``, a lower bound of the Euclidean distance outside, in a
smooth conservative form ``LSE_k(a . p - b) - log(m) / k >= r`` (``LSE_k`` the log-sum-exp at
sharpness ``k``; since ``max >= LSE - log(m) / k``, the constraint implies ``max >= r``).
The constraints hold at the nodes and RK4 substeps; the clearance is then verified at dense
samples (2,000 per second against the exact distances), and where the body grazes an obstacle
between substeps the problem is solved again from its last solution with the radius grown by
1.5 times the shortfall, up to four rounds.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.optimal import time_optimal_waypoints
>>> W = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
>>> result = time_optimal_waypoints(W, preset("crazyflie"), intervals=20)
>>> bool(result), bool(result.lap_time < result.warm_start_time)
(True, True)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.optimal.models import casadi_module, quadrotor
from flatpilot.optimal.shooting import MultipleShooting, OCPSolution
from flatpilot.optimal.shooting_trajectory import shooting_trajectory
from flatpilot.trajectory.flatness import flat_state
from flatpilot.trajectory.reference import Trajectory, min_snap_trajectory
from flatpilot.trajectory.timing import scale_to_limits, trapezoidal_durations
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["TimeOptimalStatus", "TimeOptimalResult", "time_optimal_waypoints", "scaled_min_snap"]

_SHARPNESS = 40.0  # 1/m, log-sum-exp sharpness of the clearance constraint
_CLEARANCE_ROUNDS = 4  # solves with a growing margin when the dense check finds the body grazing


class TimeOptimalStatus(enum.Enum):
    """How a time-optimal plan ended."""

    SOLVED = "solved"
    NOT_CONVERGED = "solver did not converge"
    INFEASIBLE = "infeasible course"
    CLEARANCE_VIOLATED = "clearance violated between nodes"


@dataclass(frozen=True, eq=False)
class TimeOptimalResult:
    """What :func:`time_optimal_waypoints` found; truthy only when solved and verified.

    Attributes
    ----------
    status : TimeOptimalStatus
    reason : str
        The solver's return status and, on failure, what was kept.
    trajectory : Trajectory
        The time-optimal trajectory when solved, else the best feasible one it had (the scaled
        minimum-snap warm start).
    solution : OCPSolution
        Node states, inputs, durations and solver statistics.
    warm_start : Trajectory
        Minimum snap scaled to the same limits.
    params : QuadrotorParams
        The vehicle, with ``rotor_thrust_max`` as the plan used it.
    """

    status: TimeOptimalStatus
    reason: str
    trajectory: Trajectory
    solution: OCPSolution
    warm_start: Trajectory
    params: QuadrotorParams

    def __bool__(self) -> bool:
        return self.status is TimeOptimalStatus.SOLVED

    @property
    def lap_time(self) -> float:
        """Duration of :attr:`trajectory` (s)."""
        return float(self.trajectory.duration)

    @property
    def warm_start_time(self) -> float:
        """Duration of the scaled minimum-snap warm start (s)."""
        return float(self.warm_start.duration)


def time_optimal_waypoints(waypoints, params: QuadrotorParams, *, tolerance: float = 0.01, intervals: int = 30,
                           thrust_fraction: float = 0.9, max_speed=None, max_tilt=1.2, max_body_rate=None,
                           world=None, radius: float = 0.0, final_world=None, smoothing: float = 1e-3,
                           max_iter: int = 3000,
                           verbose: bool = False) -> TimeOptimalResult:
    """Minimum-time flight through ``waypoints`` in order, rest to rest, within the rotor limits.

    Parameters
    ----------
    waypoints : array_like, shape (M, 3)
        Positions (m), ``M >= 2``; consecutive ones farther apart than ``2 * tolerance``.
    params : QuadrotorParams
        The vehicle.
    tolerance : float, optional
        How close each intermediate waypoint must be passed (m); the first and last are met exactly.
    intervals : int, optional
        Shooting intervals per segment.
    thrust_fraction : float, optional
        Fraction of ``rotor_thrust_max`` the plan may use, in ``(0, 1]``: 0.9 leaves the tracking
        controller a tenth of the rotors (a plan at 1.0 cannot be tracked: any error saturates).
    max_speed, max_body_rate : float, optional
        Node constraints (m/s, rad/s); none by default.
    max_tilt : float or None, optional
        Tilt limit at the nodes (rad), 1.2 by default. Near 90 degrees of roll the heading of the
        Z-X-Y flat outputs is singular, and the trajectory's derivatives grow without bound.
    world : World, optional
        Obstacles and bounds to keep ``radius`` away from (at the nodes; verified between them).
    radius : float, optional
        Vehicle radius (m) for the clearance.
    final_world : World, optional
        The world the last segment is held to instead (a landing descent: the same obstacles,
        the floor lowered, as :func:`flatpilot.scenario.pipeline.fly` judges landings).
    smoothing : float, optional
        Weight ``rho`` (s) of ``rho sum_k |U_{k+1} - U_k|^2 / f_max^2`` added to the total time:
        where the optimum is singular (cruising at the speed limit) the rotor thrusts are not
        unique and chatter from node to node; this picks the smooth one at a cost in time of the
        order of ``rho`` per switch. 0 for the pure minimum-time problem.
    max_iter : int, optional
        IPOPT iteration limit.
    verbose : bool, optional
        Print IPOPT's log.

    Returns
    -------
    TimeOptimalResult

    Raises
    ------
    InvalidInput
        Waypoints closer than twice the tolerance, limits that cannot hold hover, bad arguments.
    InfeasibleProblem
        When even the warm start cannot be scaled to the limits.
    """
    W = check_array("waypoints", waypoints, ndim=2)
    if W.shape[0] < 2 or W.shape[1] != 3:
        raise InvalidInput(f"waypoints: expected shape (M >= 2, 3), got {W.shape}")
    tol = check_positive("tolerance", tolerance)
    gaps = np.linalg.norm(np.diff(W, axis=0), axis=1)
    if np.any(gaps <= 2 * tol):
        i = int(np.argmin(gaps))
        raise InvalidInput(f"waypoints: {i} and {i + 1} are {gaps[i]:.4g} m apart, not more than twice "
                           f"the tolerance ({tol:g} m)")
    if not isinstance(params, QuadrotorParams):
        raise InvalidInput(f"params: expected QuadrotorParams, got {type(params).__name__}")
    fraction = check_positive("thrust_fraction", thrust_fraction)
    if fraction > 1.0:
        raise InvalidInput(f"thrust_fraction: must be at most 1, got {fraction!r}")
    limited = params.replace(rotor_thrust_max=fraction * params.rotor_thrust_max)  # validates hover
    n_int = int(intervals)
    if n_int < 2:
        raise InvalidInput(f"intervals: expected at least 2, got {intervals!r}")
    radius = check_positive("radius", radius, allow_zero=True)

    warm = scaled_min_snap(W, limited, max_speed=max_speed, max_tilt=max_tilt, max_body_rate=max_body_rate)
    guess = _warm_guess(warm, [n_int] * (W.shape[0] - 1), limited)
    margin = 0.0
    for _ in range(_CLEARANCE_ROUNDS):
        ocp = MultipleShooting(quadrotor(limited), [n_int] * (W.shape[0] - 1))
        _boundary_conditions(ocp, W, tol)
        _path_constraints(ocp, max_speed, max_tilt, max_body_rate, world, radius + margin, final_world)
        ocp.minimize(ocp.total_duration() + _smoothing_term(ocp, smoothing, limited.rotor_thrust_max))
        solution = ocp.solve(durations=guess[2], states=guess[0], inputs=guess[1], max_iter=max_iter, verbose=verbose)
        if not solution:
            status = (TimeOptimalStatus.INFEASIBLE if solution.message == "Infeasible_Problem_Detected"
                      else TimeOptimalStatus.NOT_CONVERGED)
            reason = f"IPOPT: {solution.message}; kept the minimum-snap trajectory scaled to the limits"
            return TimeOptimalResult(status, reason, warm, solution, warm, limited)
        trajectory = shooting_trajectory(solution.times, solution.states, solution.inputs, limited)
        if world is None:
            break
        final_start = float(solution.times[solution.phase_starts[-2]])
        gap = _dense_clearance(trajectory, world, radius, final_world or world, final_start)
        if gap >= 0.0:
            break
        margin += 1.5 * (-gap) + 1e-3          # grazed between the substeps: keep farther away, solve again
        guess = (solution.states, solution.inputs, solution.durations)
    else:
        reason = (f"clearance {gap:.3g} m below the radius between nodes after {_CLEARANCE_ROUNDS} rounds; kept "
                  "the minimum-snap trajectory scaled to the limits (use more intervals)")
        return TimeOptimalResult(TimeOptimalStatus.CLEARANCE_VIOLATED, reason, warm, solution, warm, limited)
    return TimeOptimalResult(TimeOptimalStatus.SOLVED, f"IPOPT: {solution.message}", trajectory, solution,
                             warm, limited)


def scaled_min_snap(waypoints, params: QuadrotorParams, *, max_speed=None, max_tilt=None,
                    max_body_rate=None) -> Trajectory:
    """Minimum snap through ``waypoints``, rest to rest, scaled to the limits: the warm start.

    Trapezoidal durations (at ``max_speed`` or 2 m/s, and half the spare acceleration of the
    rotors), then :func:`flatpilot.trajectory.scale_to_limits`.

    Parameters
    ----------
    waypoints : array_like, shape (M, 3)
        Positions (m).
    params : QuadrotorParams
        The vehicle with the rotor limits to meet.
    max_speed, max_tilt, max_body_rate : float, optional
        Further limits (m/s, rad, rad/s).

    Returns
    -------
    Trajectory
    """
    W = check_array("waypoints", waypoints, ndim=2)
    v0 = max_speed if max_speed is not None else 2.0
    a0 = 0.5 * (4 * params.rotor_thrust_max / params.mass - params.gravity)
    base = min_snap_trajectory(W, trapezoidal_durations(W, v_max=v0, a_max=max(a0, 0.5)))
    scaled, _ = scale_to_limits(base, params, max_speed=max_speed, max_tilt=max_tilt, max_body_rate=max_body_rate)
    return scaled


# ---- problem pieces -----------------------------------------------------------------------------

def _smoothing_term(ocp: MultipleShooting, weight: float, fmax: float):
    weight = check_positive("smoothing", weight, allow_zero=True)
    if weight == 0 or ocp.U.shape[1] < 2:
        return 0
    ca = casadi_module()
    dU = (ocp.U[:, 1:] - ocp.U[:, :-1]) / fmax
    return weight * ca.sum2(ca.sum1(dU**2))


def _boundary_conditions(ocp: MultipleShooting, W, tol) -> None:
    ca = casadi_module()
    X = ocp.X
    for node, point in ((0, W[0]), (-1, W[-1])):
        ocp.fix_state(node, np.concatenate([point, np.zeros(3)]), components=range(6))
        ocp.fix_state(node, np.zeros(5), components=[6, 7, 10, 11, 12])  # level, not turning
    ocp.fix_state(0, [0.0, 1.0], components=[8, 9])                       # heading 0 at the start
    ocp.opti.subject_to(X[8, -1] == 0)                                    # and at the end
    for p in range(1, W.shape[0] - 1):
        d = X[0:3, int(ocp.phase_starts[p])] - ca.DM(W[p])
        ocp.opti.subject_to(ca.dot(d, d) <= tol**2)


def _path_constraints(ocp, max_speed, max_tilt, max_body_rate, world, radius, final_world=None) -> None:
    ca = casadi_module()
    X, opti = ocp.path_points, ocp.opti
    if max_speed is not None:
        vmax = check_positive("max_speed", max_speed)
        opti.subject_to(ca.sum1(X[3:6, :] ** 2) <= vmax**2)
    if max_tilt is not None:
        tilt = check_positive("max_tilt", max_tilt)
        q = X[6:10, :]
        # R_22 = 1 - 2 (qx^2 + qy^2) / |q|^2 >= cos(tilt)
        opti.subject_to(2 * (q[0, :] ** 2 + q[1, :] ** 2) <= (1 - np.cos(tilt)) * ca.sum1(q**2))
    if max_body_rate is not None:
        rate = check_positive("max_body_rate", max_body_rate)
        opti.subject_to(opti.bounded(-rate, X[10:13, :], rate))
    if world is not None:
        _clearance_constraints(ocp, world, radius, final_world or world)


def _clearance_constraints(ocp, world, radius, final_world) -> None:
    ca = casadi_module()
    X, opti = ocp.path_points, ocp.opti
    last = ocp.path_phase == ocp.path_phase.max()
    for i in range(3):
        lo = np.where(last, final_world.bounds.lower[i], world.bounds.lower[i]) + radius
        hi = np.where(last, final_world.bounds.upper[i], world.bounds.upper[i]) - radius
        opti.subject_to(X[i, :] >= ca.DM(lo).T)
        opti.subject_to(X[i, :] <= ca.DM(hi).T)
    for poly in [box.to_polytope() for box in world.boxes()] + world.polytopes():
        A = np.asarray(poly.A, float)
        b = np.asarray(poly.b, float)
        norms = np.linalg.norm(A, axis=1)
        A, b = A / norms[:, None], b / norms
        faces = ca.DM(A) @ X[0:3, :] - ca.repmat(ca.DM(b), 1, X.shape[1])
        lse = ca.log(ca.sum1(ca.exp(_SHARPNESS * faces))) / _SHARPNESS
        opti.subject_to(lse - np.log(A.shape[0]) / _SHARPNESS >= radius)


def _warm_guess(warm: Trajectory, intervals, limited):
    """Node states, inputs and phase durations of the warm start sampled at the shooting nodes."""
    T = np.asarray(warm.durations, dtype=float)
    times = [np.linspace(0.0, Ti, n, endpoint=False) + start
             for Ti, n, start in zip(T, intervals, np.concatenate([[0.0], np.cumsum(T)[:-1]]))]
    t = np.concatenate(times + [[T.sum()]])
    fs = flat_state(warm.flat_outputs(t), limited)
    states = fs.states()
    inputs = np.clip(fs.rotor_thrusts[:-1], limited.rotor_thrust_min, limited.rotor_thrust_max)
    return states, inputs, T


def _dense_clearance(trajectory: Trajectory, world, radius, final_world, final_start: float,
                     samples_per_second: float = 2000.0) -> float:
    """Smallest clearance minus ``radius`` at dense samples (from ``final_start`` on, against ``final_world``)."""
    n = max(2, int(np.ceil(trajectory.duration * samples_per_second)) + 1)
    t = np.linspace(0.0, trajectory.duration, n)
    p = trajectory.evaluate(t)
    final = t >= final_start
    gap = np.inf
    for w, mask in ((world, ~final), (final_world, final)):
        if mask.any():
            gap = min(gap, float(np.min(w.bounds.margin(p[mask]))))
            if w.obstacles:
                gap = min(gap, float(np.min(w.distance(p[mask]))))
    return gap - radius

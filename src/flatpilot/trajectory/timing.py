"""Time allocation: durations from distances, optimized durations, fixed total time, time scaling.

- :func:`trapezoidal_durations`: rest-to-rest trapezoidal (or triangular) velocity profile per
  segment from ``v_max`` and ``a_max``.
- :func:`optimize_durations`: minimize ``J(T) + c_tau sum(T)`` (seed 003) by L-BFGS over
  ``tau = log T`` (durations stay positive; bounded, and each step capped, so the line search
  cannot run away), with the exact gradient ``dJ*/dT`` of :func:`cost_and_gradient`.
- :func:`redistribute_durations`: minimize ``J(T)`` with ``sum(T)`` fixed (Mellinger & Kumar),
  ``T = T_total softmax(tau)``.
- :func:`scale_to_limits`: the smallest uniform time scaling that provably meets rotor-thrust and other
  limits at every instant.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.timing import trapezoidal_durations, optimize_durations
>>> trapezoidal_durations([[0, 0, 0], [4, 0, 0], [4, 0.5, 0]], v_max=2.0, a_max=1.0).tolist()
[4.0, 1.4142135623730951]
>>> res = optimize_durations([[0.0], [1.0], [3.0]], [1.0, 1.0], time_weight=100.0)
>>> res.converged, bool(res.durations[1] > res.durations[0])
(True, True)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array, check_positive
from flatpilot.trajectory.banded import solve_banded
from flatpilot.trajectory.feasibility import is_certifiable, limit_excess, meets_limits, sample_times, vehicle_limits
from flatpilot.trajectory.flatness import flat_state
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.problem import WaypointProblem, waypoint_problem
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["TimeAllocation", "trapezoidal_durations", "cost_and_gradient", "optimize_durations",
           "redistribute_durations", "scale_to_limits"]


@dataclass(frozen=True, eq=False)
class TimeAllocation:
    """Result of a duration optimization.

    Attributes
    ----------
    durations : numpy.ndarray, shape (N,)
        Optimized segment durations (s).
    trajectory : PiecewisePolynomial
        The minimum-derivative spline for those durations.
    objective : float
        Final objective (``J + c_tau sum(T)``, or ``J`` at fixed total time).
    iterations : int
        Optimizer iterations.
    converged : bool
        Whether the optimizer reported convergence.
    """

    durations: np.ndarray
    trajectory: PiecewisePolynomial
    objective: float
    iterations: int
    converged: bool


def trapezoidal_durations(waypoints, v_max: float, a_max: float, *, min_duration: float = 0.0) -> np.ndarray:
    """Rest-to-rest duration of each straight segment under speed and acceleration limits.

    ``T = D / v_max + v_max / a_max`` when the segment is long enough to reach ``v_max``
    (``D >= v_max^2 / a_max``), else ``T = 2 sqrt(D / a_max)``.

    Parameters
    ----------
    waypoints : array_like, shape (M, dim)
        Positions (m), ``M >= 2``.
    v_max : float
        Speed limit (m/s).
    a_max : float
        Acceleration limit (m/s^2).
    min_duration : float, optional
        Lower bound on every duration (s); repeated waypoints need a positive one.

    Returns
    -------
    numpy.ndarray, shape (M - 1,)
        Durations (s).

    Raises
    ------
    InvalidInput
        For repeated consecutive waypoints (zero duration) without ``min_duration``.
    """
    W = check_array("waypoints", waypoints)
    W = W[:, None] if W.ndim == 1 else W
    if W.ndim != 2 or W.shape[0] < 2:
        raise InvalidInput(f"waypoints: expected shape (M, dim) with M >= 2, got {np.shape(waypoints)}")
    v, a = check_positive("v_max", v_max), check_positive("a_max", a_max)
    floor = check_positive("min_duration", min_duration, allow_zero=True)
    D = np.linalg.norm(np.diff(W, axis=0), axis=1)
    T = np.where(D >= v * v / a, D / v + v / a, 2.0 * np.sqrt(D / a))
    T = np.maximum(T, floor)
    if np.any(T <= 0):
        i = int(np.argmin(T))
        raise InvalidInput(f"waypoints: waypoints[{i + 1}] repeats waypoints[{i}] (zero duration); "
                           "pass a positive min_duration")
    return T


def cost_and_gradient(problem: WaypointProblem, durations=None) -> tuple[float, np.ndarray]:
    """Optimal cost ``J*(T)`` and its exact gradient ``dJ*/dT`` (shape (N,)) in O(N).

    Parameters
    ----------
    problem : WaypointProblem
        The waypoints, order and fixed derivatives.
    durations : array_like, shape (N,), optional
        Durations (s) to use instead of ``problem.durations``.
    """
    if durations is not None:
        problem = dataclasses.replace(problem, durations=np.asarray(durations, dtype=float))
    sol = solve_banded(problem, gradient=True)
    return sol.cost, sol.gradient


def optimize_durations(waypoints, durations, *, time_weight: float, order: int = 4, start="rest", end="rest",
                       fixed=None, max_ratio: float = 1e3, tol: float = 1e-12,
                       max_iterations: int = 500) -> TimeAllocation:
    """Durations minimizing ``J(T) + time_weight * sum(T)``.

    Parameters
    ----------
    waypoints : array_like, shape (M,) or (M, dim)
    durations : array_like, shape (M - 1,)
        Initial durations (s), e.g. from :func:`trapezoidal_durations`.
    time_weight : float
        ``c_tau`` (cost units per s), positive: larger gives faster trajectories.
    order, start, end, fixed
        As :func:`flatpilot.trajectory.min_derivative`.
    max_ratio : float, optional
        Each duration stays within ``[T0 / max_ratio, T0 * max_ratio]`` of its initial value;
        greater than 1.
    tol : float, optional
        Stop when an iteration lowers the objective by less than this fraction.
    max_iterations : int, optional

    Returns
    -------
    TimeAllocation

    Raises
    ------
    InvalidInput
        For a non-positive ``time_weight``, ``max_ratio <= 1`` (an empty or inverted range) or a
        bad problem.
    """
    c = check_positive("time_weight", time_weight)
    ratio = check_positive("max_ratio", max_ratio)
    if not ratio > 1.0:
        raise InvalidInput(f"max_ratio: must be greater than 1 (the durations may move within "
                           f"[T0 / max_ratio, T0 * max_ratio]), got {max_ratio}")
    prob = waypoint_problem(waypoints, durations, order=order, start=start, end=end, fixed=fixed)
    tau0 = np.log(prob.durations)

    def fun(tau):
        T = np.exp(tau)
        J, g = cost_and_gradient(prob, T)
        return J + c * T.sum(), (g + c) * T

    return _minimize(prob, fun, tau0, np.log(ratio), tol, max_iterations,
                     lambda tau: np.exp(tau))


def redistribute_durations(waypoints, total_time: float, durations=None, *, order: int = 4, start="rest",
                           end="rest", fixed=None, tol: float = 1e-12, max_iterations: int = 500) -> TimeAllocation:
    """Durations summing to ``total_time`` that minimize ``J(T)`` (Mellinger & Kumar 2011).

    Parameters
    ----------
    waypoints : array_like, shape (M,) or (M, dim)
    total_time : float
        Fixed total duration (s).
    durations : array_like, shape (M - 1,), optional
        Initial split (any positive values, rescaled to ``total_time``); default proportional to
        the segment lengths.
    order, start, end, fixed, tol, max_iterations
        As :func:`optimize_durations`.

    Returns
    -------
    TimeAllocation
    """
    total = check_positive("total_time", total_time)
    guess = durations
    if guess is None:                            # placeholder; replaced by segment lengths below
        guess = np.ones(max(len(np.atleast_1d(check_array("waypoints", waypoints, finite=False))) - 1, 1))
    prob = waypoint_problem(waypoints, guess, order=order, start=start, end=end, fixed=fixed)
    T0 = prob.durations
    if durations is None:
        D = np.linalg.norm(np.diff(prob.values[:, 0], axis=0), axis=1)
        T0 = D + 1e-3 * D.max() if D.max() > 0 else np.ones_like(D)
    prob = dataclasses.replace(prob, durations=T0 * (total / T0.sum()))

    def split(tau):
        e = np.exp(tau - tau.max())
        return total * e / e.sum()

    def fun(tau):
        T = split(tau)
        J, g = cost_and_gradient(prob, T)
        return J, T * (g - np.dot(g, T) / total)

    return _minimize(prob, fun, np.log(prob.durations), np.log(1e3), tol, max_iterations, split)


def _minimize(prob, fun, tau0, half_width, tol, max_iterations, to_durations):
    f0 = fun(tau0)[0]
    scale = 1.0 / f0 if f0 > 0 else 1.0

    def scaled(tau):
        f, g = fun(tau)
        return f * scale, g * scale

    tau, f, iterations, converged = _lbfgs(scaled, tau0, tau0 - half_width, tau0 + half_width, tol,
                                           int(max_iterations))
    T = to_durations(tau)
    prob = dataclasses.replace(prob, durations=T)
    sol = solve_banded(prob)
    pp = PiecewisePolynomial(T, sol.coefficients, prob.t0, sol.cost, prob.order)
    return TimeAllocation(T, pp, float(f / scale), iterations, converged)


def _lbfgs(fun, x0, lower, upper, tol, max_iterations, memory=10, max_step=1.0):
    """Limited-memory BFGS with a backtracking (Armijo) line search, kept inside ``[lower, upper]``.

    Every step moves each variable by at most ``max_step`` (a log-duration: a factor e), so the
    line search cannot run away. Stops when the relative decrease of ``f`` falls below ``tol`` or
    the gradient vanishes. Returns ``(x, f, iterations, converged)``.
    """
    x = np.clip(x0, lower, upper)
    f, g = fun(x)
    S, Y = [], []
    for it in range(1, max_iterations + 1):
        d = -_two_loop(g, S, Y)
        if not g @ d < 0:
            S, Y = [], []
            d = -g
        alpha = min(1.0, max_step / max(float(np.abs(d).max()), 1e-300))
        for _ in range(60):
            x_new = np.clip(x + alpha * d, lower, upper)
            f_new, g_new = fun(x_new)
            if f_new <= f + 1e-4 * (g @ (x_new - x)):
                break
            alpha *= 0.5
        else:
            return x, f, it, bool(np.abs(g).max() <= 1e-8)
        s, y = x_new - x, g_new - g
        if s @ y > 1e-12 * np.linalg.norm(s) * np.linalg.norm(y):
            S.append(s)
            Y.append(y)
            if len(S) > memory:
                S.pop(0)
                Y.pop(0)
        done = f - f_new <= tol * max(abs(f), abs(f_new), 1.0) or np.abs(g_new).max() <= 1e-12
        x, f, g = x_new, f_new, g_new
        if done:
            return x, f, it, True
    return x, f, max_iterations, False


def _two_loop(g, S, Y):
    """The L-BFGS product ``H g`` from the stored pairs (identity scaled by the last pair)."""
    q = g.copy()
    rho = [1.0 / (y @ s) for s, y in zip(S, Y)]
    a = []
    for s, y, r in zip(reversed(S), reversed(Y), reversed(rho)):
        a.append(r * (s @ q))
        q -= a[-1] * y
    if S:
        q *= (S[-1] @ Y[-1]) / (Y[-1] @ Y[-1])
    for (s, y, r), ai in zip(zip(S, Y, rho), reversed(a)):
        q += (ai - r * (y @ q)) * s
    return q


def scale_to_limits(trajectory, params: QuadrotorParams, *, max_body_rate=None, max_tilt=None, max_speed=None,
                    max_accel=None, dt: float = 0.01, rtol: float = 1e-3, max_factor: float = 1e3):
    """The fastest uniform time scaling of ``trajectory`` that provably meets the limits at every instant.

    Flying ``factor`` times slower divides the ``j``-th derivative by ``factor^j``. The factor
    (which may be below 1, speeding up a conservative trajectory) is first bracketed by bisection
    on its logarithm against samples every ``dt`` of the unscaled trajectory (a sample beyond a
    limit proves that factor too fast), then raised and bisected against the continuous-time
    proof :func:`flatpilot.trajectory.feasibility.meets_limits`. The returned factor is always
    proven; that it is within ``rtol`` of the fastest assumes feasibility is monotone in it.

    Parameters
    ----------
    trajectory : Trajectory
        Position spline and yaw (anything with ``position``, ``yaw``, ``scaled``, ``flat_outputs``).
    params : QuadrotorParams
        Rotor thrust limits (N) and the flatness map.
    max_body_rate, max_tilt, max_speed, max_accel : float, optional
        As :func:`flatpilot.trajectory.feasibility.feasibility` (rad/s, rad, m/s, m/s^2).
    dt : float, optional
        Sample spacing (s) of the unscaled trajectory for the bracketing.
    rtol : float, optional
        Relative precision of the factor.
    max_factor : float, optional
        Search range ``[1 / max_factor, max_factor]``.

    Returns
    -------
    (Trajectory, float)
        The scaled trajectory and the factor (new duration / old duration).

    Raises
    ------
    InfeasibleProblem
        When even ``max_factor`` times slower violates a limit (e.g. hover exceeds the rotors).
    """
    if not is_certifiable(trajectory):
        raise InvalidInput(
            f"trajectory: expected a Trajectory (position spline and yaw), got {type(trajectory).__name__}")
    limits = vehicle_limits(params, max_body_rate, max_tilt, max_speed, max_accel)
    rtol = check_positive("rtol", rtol)
    max_factor = check_positive("max_factor", max_factor)
    lo, hi = _sampled_bracket(trajectory, params, limits, dt, rtol, max_factor)

    def proven(log_factor):
        return meets_limits(trajectory, params, limits, float(np.exp(log_factor)))

    step = max(rtol, 1e-2)
    while not proven(hi):
        if hi >= np.log(max_factor):
            raise InfeasibleProblem(f"trajectory: limits not proven met even {max_factor:g} times slower")
        lo, hi, step = hi, min(hi + step, np.log(max_factor)), 4.0 * step
    while hi - lo > rtol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if proven(mid) else (mid, hi)
    factor = float(np.exp(hi))
    return trajectory.scaled(factor), factor


def _sampled_bracket(trajectory, params, limits, dt, rtol, max_factor):
    """``(lo, hi)`` log-factors: ``lo`` violates a limit at a sample (or is the range's end), ``hi``
    meets every limit at the samples, ``hi - lo <= rtol``."""
    t = sample_times(trajectory, dt)
    base = trajectory.flat_outputs(t)
    power = np.concatenate([np.repeat(np.arange(5), 3), [0, 1, 2]])

    def excess(log_factor):
        return limit_excess(flat_state(base / np.exp(log_factor) ** power, params), limits)

    lo, hi = np.log(1.0 / max_factor), np.log(max_factor)
    if excess(hi) > 0:
        raise InfeasibleProblem(f"trajectory: limits not met even {max_factor:g} times slower")
    if excess(lo) <= 0:
        return lo, lo
    while hi - lo > rtol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if excess(mid) <= 0 else (mid, hi)
    return lo, hi

"""The waypoint problem every minimum-derivative solver reads: validated once, before any work.

A problem of order ``n`` through ``M = N + 1`` waypoints in ``dim`` outputs is a table of knot
derivatives ``q[k, j]`` (knot ``k``, derivative ``j < n``, shape ``(N + 1, n, dim)``) and a mask of
which entries are fixed. Positions are always fixed (the waypoints); start and end derivatives are
fixed to rest by default, or free, or given; interior derivatives are free unless given. The
optimum over the free entries has derivatives continuous up to ``2n - 2`` at every knot where no
derivative is fixed.

Examples
--------
>>> from flatpilot.trajectory.problem import waypoint_problem
>>> prob = waypoint_problem([[0.0], [1.0], [3.0]], [1.0, 2.0], order=3)
>>> prob.fixed.astype(int).tolist()        # knot x derivative: rest ends, free interior rates
[[1, 1, 1], [1, 0, 0], [1, 1, 1]]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.trajectory.basis import MAX_ORDER

__all__ = ["WaypointProblem", "waypoint_problem", "durations_from"]


@dataclass(frozen=True, eq=False)
class WaypointProblem:
    """A validated minimum-derivative problem.

    Attributes
    ----------
    order : int
        Derivative order ``n`` minimized (1 velocity, 2 acceleration, 3 jerk, 4 snap, ...).
    durations : numpy.ndarray, shape (N,)
        Segment durations (s).
    fixed : numpy.ndarray of bool, shape (N + 1, n)
        Which knot derivatives are given.
    values : numpy.ndarray, shape (N + 1, n, dim)
        Given knot derivatives (units of output per s^j); zero where free.
    t0 : float
        Start time (s).
    """

    order: int
    durations: np.ndarray
    fixed: np.ndarray
    values: np.ndarray
    t0: float = 0.0

    @property
    def dim(self) -> int:
        """Number of outputs."""
        return self.values.shape[2]

    @property
    def n_segments(self) -> int:
        """Number of segments ``N``."""
        return self.durations.size


def durations_from(durations=None, times=None, n_waypoints: int | None = None) -> tuple[np.ndarray, float]:
    """Segment durations ``(N,)`` and start time from exactly one of ``durations`` or ``times``.

    Parameters
    ----------
    durations : array_like, shape (N,), optional
        Segment durations (s).
    times : array_like, shape (N + 1,), optional
        Knot times (s).
    n_waypoints : int, optional
        Expected number of knots ``N + 1``, checked when given.

    Raises
    ------
    InvalidInput
        When both or neither are given, a length does not match ``n_waypoints``, a duration is not
        positive, or the times do not strictly increase.
    """
    if (durations is None) == (times is None):
        raise InvalidInput("durations, times: give exactly one of them")
    if times is not None:
        tt = check_array("times", times, ndim=1)
        if n_waypoints is not None and tt.size != n_waypoints:
            raise InvalidInput(f"times: expected {n_waypoints} values (one per waypoint), got {tt.size}")
        T = np.diff(tt)
        bad = np.flatnonzero(T <= 0)
        if bad.size:
            raise InvalidInput(f"times: must strictly increase (times[{bad[0] + 1}] = {tt[bad[0] + 1]} "
                               f"after times[{bad[0]}] = {tt[bad[0]]})")
        return T, float(tt[0])
    T = check_array("durations", durations, ndim=1)
    if n_waypoints is not None and T.size != n_waypoints - 1:
        raise InvalidInput(f"durations: expected {n_waypoints - 1} values (one per segment), got {T.size}")
    bad = np.flatnonzero(T <= 0)
    if bad.size:
        raise InvalidInput(f"durations: must be positive (durations[{bad[0]}] = {T[bad[0]]})")
    return T, 0.0


def waypoint_problem(waypoints, durations=None, *, times=None, order: int = 4, start="rest",
                     end="rest", fixed=None) -> WaypointProblem:
    """Validate a minimum-derivative problem through waypoints.

    Parameters
    ----------
    waypoints : array_like, shape (M,) or (M, dim)
        Positions (any unit) at the knots, ``M >= 2``.
    durations : array_like, shape (M - 1,), optional
        Segment durations (s), positive. Give this or ``times``.
    times : array_like, shape (M,), optional
        Strictly increasing knot times (s).
    order : int, optional
        Derivative order ``n >= 1`` minimized (default 4, snap); degree ``2n - 1``.
    start, end : {"rest", "free"} or array_like of shape (k, dim), optional
        Derivatives ``1 .. n-1`` at the first / last waypoint: all zero (``"rest"``, default), all
        free (natural end conditions), or derivatives ``1 .. k`` given (``k <= n - 1``) with the
        higher ones free.
    fixed : dict, optional
        ``{(waypoint_index, derivative): value}`` with ``1 <= derivative <= n - 1`` and ``value``
        of shape ``(dim,)``: derivatives fixed at chosen waypoints (e.g. a velocity through a gate).

    Returns
    -------
    WaypointProblem

    Raises
    ------
    InvalidInput
        Fewer than two waypoints, bad times, durations whose powers ``T^(+-(2n - 1))`` would
        overflow, mismatched dimensions, non-finite values, an order
        outside ``1 .. MAX_ORDER``, contradictory fixed derivatives, or a problem without a unique
        optimum (free ends with too few waypoints).
    """
    n = _check_order(order)
    W = check_array("waypoints", waypoints)
    if W.ndim == 1:
        W = W[:, None]
    if W.ndim != 2 or W.shape[0] < 2 or W.shape[1] < 1:
        raise InvalidInput(f"waypoints: expected shape (M, dim) with M >= 2, got {np.shape(waypoints)}")
    M, dim = W.shape
    T, t0 = durations_from(durations, times, M)
    _check_duration_range(T, n)
    mask = np.zeros((M, n), dtype=bool)
    vals = np.zeros((M, n, dim))
    mask[:, 0] = True
    vals[:, 0] = W
    _apply_end("start", start, 0, n, dim, mask, vals)
    _apply_end("end", end, M - 1, n, dim, mask, vals)
    _apply_fixed(fixed, M, n, dim, mask, vals)
    _check_unique(mask, T)
    return WaypointProblem(n, T, mask, vals, t0)


def _check_duration_range(T, n):
    """Segment costs scale like ``T^(1 - 2n)`` and coefficients like ``T^(2n - 1)``: both must be
    far from overflow (durations like 1e-300 s are not a trajectory)."""
    exponent = (2 * n - 1) * np.abs(np.log10(T))
    bad = np.flatnonzero(~(exponent < 280.0))
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(f"durations: durations[{i}] = {T[i]:g} s is outside the range an order-{n} "
                           f"trajectory can represent (10^+-{280.0 / (2 * n - 1):.0f} s)")


def _check_order(order) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise InvalidInput(f"order: expected an integer, got {order!r}")
    if not 1 <= order <= MAX_ORDER:
        raise InvalidInput(f"order: must be in 1..{MAX_ORDER}, got {order}")
    return int(order)


def _apply_end(name, spec, k, n, dim, mask, vals):
    if isinstance(spec, str):
        if spec not in ("rest", "free"):
            raise InvalidInput(f"{name}: expected 'rest', 'free' or an array of derivatives, got {spec!r}")
        mask[k, 1:] = spec == "rest"
        return
    d = check_array(name, spec)
    if d.ndim == 1 and dim == 1:
        d = d[:, None]
    if d.ndim != 2 or d.shape[1] != dim or not 1 <= d.shape[0] <= n - 1:
        raise InvalidInput(f"{name}: expected shape (k, {dim}) with 1 <= k <= {n - 1} (derivatives 1..k), "
                           f"got {np.shape(spec)}")
    kk = d.shape[0]
    mask[k, 1:kk + 1] = True
    vals[k, 1:kk + 1] = d


def _apply_fixed(fixed, M, n, dim, mask, vals):
    if fixed is None:
        return
    if not isinstance(fixed, dict):
        raise InvalidInput(f"fixed: expected a dict {{(waypoint, derivative): value}}, got {type(fixed).__name__}")
    given = mask.copy()
    for key, value in fixed.items():
        try:
            k, j = (int(x) for x in key)
        except (TypeError, ValueError):
            raise InvalidInput(f"fixed: keys must be (waypoint_index, derivative) pairs, got {key!r}") from None
        if not -M <= k < M:
            raise InvalidInput(f"fixed[{key}]: waypoint index out of range for {M} waypoints")
        k %= M
        if not 1 <= j <= n - 1:
            raise InvalidInput(f"fixed[{key}]: derivative must be in 1..{n - 1} for order {n}, got {j}")
        v = check_array(f"fixed[{key}]", value)
        v = np.broadcast_to(v, (dim,)) if v.size == 1 else v
        if v.shape != (dim,):
            raise InvalidInput(f"fixed[{key}]: expected shape ({dim},), got {v.shape}")
        if given[k, j] and not np.array_equal(vals[k, j], v):
            raise InvalidInput(f"fixed[{key}]: contradicts the boundary condition already given "
                               f"({vals[k, j].tolist()} vs {v.tolist()})")
        mask[k, j] = True
        vals[k, j] = v


def _check_unique(mask, T):
    """The null space of the cost is the polynomials of degree < n: the fixed data must pin them."""
    M, n = mask.shape
    if M >= n:
        return
    s = np.concatenate([[0.0], np.cumsum(T)]) / T.sum()
    rows = []
    for k, j in zip(*np.nonzero(mask)):
        e = np.arange(n)
        coef = np.array([np.prod(np.arange(p - j + 1, p + 1)) if p >= j else 0.0 for p in e])
        rows.append(coef * np.where(e >= j, s[k] ** np.maximum(e - j, 0), 0.0))
    if np.linalg.matrix_rank(np.array(rows)) < n:
        raise InvalidInput(f"start, end: with free end derivatives, {M} waypoints do not determine an order-{n} "
                           f"optimum uniquely; fix more end derivatives or add waypoints")

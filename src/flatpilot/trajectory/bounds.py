"""Proven bounds on body rates and rotor thrusts of a polynomial reference, by Taylor models in time.

Body rates and rotor thrusts are not polynomial in time (they involve ``|t|``, unit vectors and
the yaw's cosine), so their extrema are bounded, not solved for:

1. The trajectory is cut into boxes (time intervals inside one segment of the position and of the
   yaw). On a box ``t = c + r tau``, ``tau in [-1, 1]``, every flat output is exactly
   ``y(c) + y'(c) r tau`` plus a remainder bounded by ``sum_{k>=2} |y^(k)(c)| r^k / k!`` (the
   Taylor series of a polynomial is finite): a :class:`TimeModel`.
2. The flatness map (:mod:`flatpilot.trajectory.flatness`, written once in :func:`body_quantities`
   for plain arrays and for :class:`TimeModel` alike) is evaluated on these models: each
   operation returns a model containing every value of its result on the box, so the outputs
   contain every value the quantity takes there. Their over-estimate shrinks like ``r^2``.
3. Branch and bound: the quantity is also evaluated at each box's centre (samples, a lower bound
   of the maximum). A box is halved while its upper bound exceeds the largest sample by more
   than the tolerance, or exceeds the limit while no sample does. What remains proves
   ``sample max <= true max <= bound <= sample max + tolerance`` (likewise for the rotor-thrust
   minimum; the body-rate minimum is only bounded below).

Floating-point rounding is not directed; every bound is widened by ``1e-9`` of its magnitude,
far above the accumulated rounding of these few hundred operations. A box where the thrust can
vanish or point along the heading (the map is singular there) is refined until it cannot, or
reported as unbounded.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_snap_trajectory
>>> from flatpilot.trajectory.bounds import bound_body_quantities
>>> from flatpilot.vehicles import preset
>>> traj = min_snap_trajectory([[0, 0, 1], [1, 0, 1], [1, 1, 1]], [1.0, 1.0])
>>> res = bound_body_quantities(traj, preset("hector"), rtol=1e-4)
>>> lo, hi = res.sample_max["body_rate"], res.upper["body_rate"]
>>> bool(lo <= hi <= lo + 1e-4 * hi + 1e-9)
True
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np

from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["TimeModel", "body_quantities", "BodyBounds", "bound_body_quantities"]

#: Relative widening of every bound, covering floating-point rounding.
ROUNDING = 1e-9


class TimeModel:
    """Functions of time on boxes: ``centre + slope tau + [-error, error]`` for ``tau in [-1, 1]``.

    ``tau`` is the normalized time on each box (``t = c + r tau``). Every operation returns a
    model containing every value its result takes on the box: products keep the part linear in
    ``tau`` and move the rest into ``error``; a smooth function is linearized at the centre with
    the remainder bounded by its second derivative on the range. Dependence on time is kept to
    first order, so the error shrinks like the box width squared (plain intervals would shrink
    only like the width). Arrays of boxes are processed elementwise; an undefined operation
    (``0 * inf``) gives NaN, which propagates and is read as unbounded.

    Parameters
    ----------
    centre, slope, error : array_like
        Value at the box centre, coefficient of ``tau``, and radius of the remainder (>= 0).
    """

    __slots__ = ("centre", "slope", "error")
    __array_ufunc__ = None   # numpy scalars and arrays defer to the reflected operators below

    def __init__(self, centre, slope=0.0, error=0.0):
        self.centre = np.asarray(centre, dtype=float)
        self.slope = np.broadcast_to(np.asarray(slope, dtype=float), self.centre.shape)
        self.error = np.broadcast_to(np.asarray(error, dtype=float), self.centre.shape)

    @property
    def radius(self) -> np.ndarray:
        """Largest distance of a value from the centre."""
        return np.abs(self.slope) + self.error

    @property
    def lo(self) -> np.ndarray:
        """Lower bound over the box."""
        return self.centre - self.radius

    @property
    def hi(self) -> np.ndarray:
        """Upper bound over the box."""
        return self.centre + self.radius

    def __add__(self, other):
        if isinstance(other, TimeModel):
            return TimeModel(self.centre + other.centre, self.slope + other.slope, self.error + other.error)
        return TimeModel(self.centre + other, self.slope, self.error)

    __radd__ = __add__

    def __neg__(self):
        return TimeModel(-self.centre, -self.slope, self.error)

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if isinstance(other, TimeModel):
            a0, a1, ea = self.centre, self.slope, self.error
            b0, b1, eb = other.centre, other.slope, other.error
            half = 0.5 * a1 * b1                      # a1 b1 tau^2 = half + half (2 tau^2 - 1)
            error = np.abs(half) + (np.abs(a0) + np.abs(a1)) * eb + (np.abs(b0) + np.abs(b1)) * ea + ea * eb
            return TimeModel(a0 * b0 + half, a0 * b1 + a1 * b0, error)
        return TimeModel(self.centre * other, self.slope * other, self.error * np.abs(other))

    __rmul__ = __mul__

    def _linearized(self, value, derivative, curvature):
        """``f(centre) + f'(centre) (x - centre) + R`` with ``|R| <= curvature radius^2 / 2``."""
        r = self.radius
        return TimeModel(value, derivative * self.slope, np.abs(derivative) * self.error + 0.5 * curvature * r * r)

    def reciprocal(self):
        """``1 / x``; unbounded where the range contains 0."""
        with np.errstate(divide="ignore", invalid="ignore"):
            lo, hi, c = self.lo, self.hi, self.centre
            nearest = np.where((lo > 0.0) | (hi < 0.0), np.minimum(np.abs(lo), np.abs(hi)), 0.0)
            out = self._linearized(1.0 / c, -1.0 / (c * c), 2.0 / nearest**3)
            zero = nearest == 0.0
            return TimeModel(np.where(zero, 0.0, out.centre), np.where(zero, 0.0, out.slope),
                             np.where(zero, np.inf, out.error))

    def __truediv__(self, other):
        if isinstance(other, TimeModel):
            return self * other.reciprocal()
        return self * (1.0 / other)

    def __rtruediv__(self, other):
        return self.reciprocal() * other

    def square(self):
        """``x^2``."""
        return self * self

    def sqrt(self):
        """``sqrt(x)`` of the non-negative part; a constant range where the range reaches 0."""
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = self.lo
            root = np.sqrt(np.maximum(self.centre, 0.0))
            out = self._linearized(root, 0.5 / root, 0.25 / np.maximum(lo, 0.0) ** 1.5)
            low, high = np.sqrt(np.maximum(lo, 0.0)), np.sqrt(np.maximum(self.hi, 0.0))
            positive = lo > 0.0
            return TimeModel(np.where(positive, out.centre, 0.5 * (low + high)), np.where(positive, out.slope, 0.0),
                             np.where(positive, out.error, 0.5 * (high - low)))

    def cos(self):
        """``cos(x)`` (second derivative at most 1 in magnitude)."""
        return self._linearized(np.cos(self.centre), -np.sin(self.centre), 1.0)

    def sin(self):
        """``sin(x)`` (second derivative at most 1 in magnitude)."""
        return self._linearized(np.sin(self.centre), np.cos(self.centre), 1.0)


def _nan_low(x):
    return np.where(np.isnan(x), -np.inf, x)


def _nan_high(x):
    return np.where(np.isnan(x), np.inf, x)


def _apply(x, name):
    return getattr(x, name)() if isinstance(x, TimeModel) else getattr(np, name)(x)


def _square(x):
    return x.square() if isinstance(x, TimeModel) else x * x


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _norm_squared(u):
    return _square(u[0]) + _square(u[1]) + _square(u[2])


def _cross(u, v):
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def _scale(k, u):
    return tuple(k * x for x in u)


def _sum(*vectors):
    return tuple(sum(parts[1:], parts[0]) for parts in zip(*vectors))


def _unit_derivatives(q, q1, q2):
    """``u = q / |q|`` and its first two derivatives (:func:`flatpilot.trajectory.flatness.unit_derivatives`)."""
    inv = 1.0 / _apply(_norm_squared(q), "sqrt")
    inv3 = inv * inv * inv
    a = _dot(q, q1)
    b = _norm_squared(q1) + _dot(q, q2)
    u = _scale(inv, q)
    u1 = _sum(_scale(inv, q1), _scale(-(a * inv3), q))
    u2 = _sum(_scale(inv, q2), _scale(-2.0 * (a * inv3), q1), _scale(-(b * inv3), q),
              _scale(3.0 * (_square(a) * (inv3 * inv * inv)), q))
    return u, u1, u2


def body_quantities(acc, jerk, snap, yaw, params: QuadrotorParams):
    """Body-rate norm and rotor thrusts from flat outputs, for arrays or :class:`TimeModel` components.

    The Mellinger-Kumar map of :func:`flatpilot.trajectory.flatness.flat_state`, written with
    components so that the same lines evaluate plain values and interval enclosures. Body
    rates ``w = (z_B . y_B', x_B . z_B', y_B . x_B')`` and accelerations
    ``w' = (z_B . y_B'' - w_y w_z, x_B . z_B'' - w_x w_z, y_B . x_B'' - w_x w_y)`` are the
    components of ``vee(R^T R')`` and ``vee(R^T R'' - hat(w)^2)``.

    Parameters
    ----------
    acc, jerk, snap : tuple of 3 arrays or TimeModel
        Position derivatives, each component shape (K,) (m/s^2, m/s^3, m/s^4).
    yaw : tuple of 3 arrays or TimeModel
        ``(psi, psi', psi'')`` (rad, rad/s, rad/s^2).
    params : QuadrotorParams
        Mass, gravity, inertia and mixing.

    Returns
    -------
    (body_rate, rotor_thrusts)
        Body-rate norm (rad/s) and the four rotor thrusts (N), a tuple; arrays or TimeModels.
    """
    t = (acc[0], acc[1], acc[2] + params.gravity)
    zb, zb1, zb2 = _unit_derivatives(t, jerk, snap)
    psi, psi1, psi2 = yaw
    c, s = _apply(psi, "cos"), _apply(psi, "sin")
    xc, yc = (c, s, 0.0 * c), (-s, c, 0.0 * c)
    xc1 = _scale(psi1, yc)
    xc2 = _sum(_scale(psi2, yc), _scale(-_square(psi1), xc))
    v = _cross(zb, xc)
    v1 = _sum(_cross(zb1, xc), _cross(zb, xc1))
    v2 = _sum(_cross(zb2, xc), _scale(2.0, _cross(zb1, xc1)), _cross(zb, xc2))
    yb, yb1, yb2 = _unit_derivatives(v, v1, v2)
    xb = _cross(yb, zb)
    xb1 = _sum(_cross(yb1, zb), _cross(yb, zb1))
    xb2 = _sum(_cross(yb2, zb), _scale(2.0, _cross(yb1, zb1)), _cross(yb, zb2))
    w = (_dot(zb, yb1), _dot(xb, zb1), _dot(yb, xb1))
    w1 = (_dot(zb, yb2) - w[1] * w[2], _dot(xb, zb2) - w[0] * w[2], _dot(yb, xb2) - w[0] * w[1])
    J = params.inertia
    Jw = _matvec(J, w)
    M = _sum(_matvec(J, w1), _cross(w, Jw))
    f = params.mass * _apply(_norm_squared(t), "sqrt")
    rotors = _matvec(np.linalg.inv(params.mixing_matrix), (f,) + M)
    return _apply(_norm_squared(w), "sqrt"), rotors


def _matvec(A, x):
    """``A @ x`` for a float matrix and a tuple of components (zero entries skipped)."""
    rows = []
    for row in np.asarray(A, dtype=float):
        terms = [a * xi for a, xi in zip(row, x) if a != 0.0]
        rows.append(sum(terms[1:], terms[0]) if terms else 0.0 * x[0])
    return tuple(rows)


@dataclass(frozen=True, eq=False)
class BodyBounds:
    """Proven extrema of the body-rate norm and the rotor thrusts over a trajectory.

    Attributes
    ----------
    lower, upper : dict of str to float
        ``body_rate`` (rad/s) and ``rotor_thrust`` (N, over the four rotors): a lower bound of
        the minimum and an upper bound of the maximum over the whole duration.
    sample_min, sample_max : dict of str to float
        Extremes at the box centres (values actually taken).
    boxes : numpy.ndarray, shape (B, 2)
        Final time intervals (s).
    box_lower, box_upper : dict of str to numpy.ndarray, shape (B,)
        Bounds on each final box.
    tolerance : dict of str to float
        Absolute tolerance the refinement aimed at (inf: only decided against the limits).
    refined : bool
        False when the box budget ran out before the tolerance or a decision was reached (the
        bounds still hold, but may be loose).
    """

    lower: dict
    upper: dict
    sample_min: dict
    sample_max: dict
    boxes: np.ndarray
    box_lower: dict
    box_upper: dict
    tolerance: dict
    refined: bool

    def violations(self, name: str, limits) -> list[tuple[float, float]]:
        """Merged time intervals (s) of the boxes whose bounds leave ``limits = (lower, upper)``.

        They contain every time where ``name`` violates the limits.
        """
        lo, hi = limits
        bad = (self.box_upper[name] > hi) | (self.box_lower[name] < lo)
        out = []
        for a, b in self.boxes[bad][np.argsort(self.boxes[bad, 0])]:
            if out and a <= out[-1][1]:
                out[-1] = (out[-1][0], max(out[-1][1], float(b)))
            else:
                out.append((float(a), float(b)))
        return out


_NAMES = ("body_rate", "rotor_thrust")

#: Quantities whose minimum is refined to the tolerance too (the body-rate norm's is only bounded).
_TIGHT_MINIMA = ("rotor_thrust",)


def bound_body_quantities(trajectory, params: QuadrotorParams, *, limits=None, rtol: float = 1e-4,
                          boxes_per_segment: int = 4, max_boxes: int = 400_000, factor: float = 1.0,
                          decide_only: bool = False) -> BodyBounds:
    """Proven bounds on the body-rate norm and rotor thrusts of a polynomial trajectory.

    Parameters
    ----------
    trajectory : Trajectory
        Position spline (m) and yaw (a constant or a profile, rad).
    params : QuadrotorParams
        The vehicle.
    limits : dict of str to (float, float), optional
        ``(lower, upper)`` of ``body_rate`` and ``rotor_thrust``; boxes are also refined until
        each is decided against its limit.
    rtol : float, optional
        Tolerance of the bounds, relative to the quantity's scale (its upper limit, or the
        largest magnitude sampled).
    boxes_per_segment : int, optional
        Initial boxes per segment.
    max_boxes : int, optional
        Budget of box evaluations.
    factor : float, optional
        Bound ``trajectory.scaled(factor)`` instead (without building it).
    decide_only : bool, optional
        Refine only to decide against ``limits`` and stop at the first proven violation
        (then the bounds are those reached so far).

    Returns
    -------
    BodyBounds
    """
    limits = {k: v for k, v in (limits or {}).items() if k in _NAMES}
    pos, yaw = trajectory.position, trajectory.yaw
    edges = _box_edges(pos, yaw, boxes_per_segment) * factor
    active = np.column_stack([edges[:-1], edges[1:]])
    min_width = 1e-12 * max(abs(edges[-1]), 1.0)
    done = []
    smin = {k: np.inf for k in _NAMES}
    smax = {k: -np.inf for k in _NAMES}
    evaluated, refined = 0, True
    while active.size:
        lo, hi, centre = _evaluate_boxes(pos, yaw, params, active, factor)
        evaluated += len(active)
        for k in _NAMES:
            smin[k], smax[k] = min(smin[k], centre[k][0]), max(smax[k], centre[k][1])
        tol = _tolerances(smin, smax, limits, rtol, decide_only)
        pieces = np.where(active[:, 1] - active[:, 0] > min_width, _pieces(lo, hi, smin, smax, tol, limits), 1)
        split = pieces > 1
        violated = any(smax[k] > limits[k][1] or smin[k] < limits[k][0] for k in limits)
        if (decide_only and violated) or evaluated + int(pieces[split].sum()) > max_boxes:
            refined = not split.any() or (decide_only and violated)
            split[:] = False
        done.append((active[~split], {k: lo[k][~split] for k in _NAMES}, {k: hi[k][~split] for k in _NAMES}))
        if not split.any():
            break
        active = _subdivide(active[split], pieces[split])
    box_lo = {k: np.concatenate([d[1][k] for d in done]) for k in _NAMES}
    box_hi = {k: np.concatenate([d[2][k] for d in done]) for k in _NAMES}
    return BodyBounds({k: float(np.min(box_lo[k])) for k in _NAMES}, {k: float(np.max(box_hi[k])) for k in _NAMES},
                      smin, smax, np.concatenate([d[0] for d in done]), box_lo, box_hi, tol, refined)


def _pieces(lo, hi, smin, smax, tol, limits):
    """Pieces to cut each box into: 1 when decided, else enough to close the gap in one step.

    A box's bound is undecided when it exceeds the largest sample by more than the tolerance,
    or the limit while no sample does. The over-estimate shrinks like the width squared, so a
    bound ``ratio`` times too far needs about ``sqrt(ratio)`` pieces (between 2 and 16).
    """
    ratio = np.zeros(lo[_NAMES[0]].shape)
    with np.errstate(invalid="ignore"):                  # inf - inf on unbounded boxes: NaN, read as unbounded
        for k in _NAMES:
            ratio = _largest_overshoot(ratio, k, lo, hi, smin, smax, tol, limits)
    return np.where(ratio > 1.0, np.clip(np.ceil(np.sqrt(np.nan_to_num(ratio, nan=np.inf, posinf=256.0))), 2, 16), 1)\
        .astype(int)


def _largest_overshoot(ratio, k, lo, hi, smin, smax, tol, limits):
    """``ratio`` raised to the overshoots of quantity ``k``'s bounds (see :func:`_pieces`)."""
    low_limit, high_limit = limits.get(k, (-np.inf, np.inf))
    ratio = np.maximum(ratio, _overshoot(hi[k] - smax[k], tol[k]))
    if k in _TIGHT_MINIMA:
        ratio = np.maximum(ratio, _overshoot(smin[k] - lo[k], tol[k]))
    if smax[k] <= high_limit:
        ratio = np.maximum(ratio, _overshoot(hi[k] - smax[k], high_limit - smax[k]))
    if smin[k] >= low_limit:
        ratio = np.maximum(ratio, _overshoot(smin[k] - lo[k], smin[k] - low_limit))
    return ratio


def _overshoot(excess, allowed):
    """``excess / allowed`` where the excess is beyond what is allowed, else 0 (inf for unbounded)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(excess > allowed, np.where(allowed > 0, excess / allowed, np.inf), 0.0)


def _subdivide(boxes, pieces):
    """Cut box ``i`` of ``boxes`` (B, 2) into ``pieces[i]`` equal parts: (sum(pieces), 2)."""
    owner = np.repeat(np.arange(len(boxes)), pieces)
    first = np.cumsum(pieces) - pieces
    k = np.arange(owner.size) - first[owner]
    width = (boxes[:, 1] - boxes[:, 0])[owner] / pieces[owner]
    start = boxes[owner, 0] + k * width
    end = np.where(k == pieces[owner] - 1, boxes[owner, 1], start + width)
    return np.column_stack([start, end])


def _box_edges(pos, yaw, per_segment):
    """Initial box edges (s, unscaled): every knot of position and yaw, each segment cut evenly."""
    knots = pos.breakpoints
    if isinstance(yaw, PiecewisePolynomial):
        knots = np.union1d(knots, yaw.breakpoints[(yaw.breakpoints > knots[0]) & (yaw.breakpoints < knots[-1])])
    u = np.linspace(0.0, 1.0, per_segment + 1)[:-1]
    edges = (knots[:-1, None] + np.diff(knots)[:, None] * u[None, :]).ravel()
    return np.append(edges, knots[-1])


def _tolerances(smin, smax, limits, rtol, decide_only):
    out = {}
    for k in _NAMES:
        scale = max(abs(smin[k]), abs(smax[k]), *(abs(x) for x in limits.get(k, ()) if np.isfinite(x)), 1e-9)
        out[k] = np.inf if decide_only else rtol * scale
    return out


def _taylor_enclosures(pp, centre, radius, orders, factor):
    """Time models of derivatives ``orders`` of ``pp.scaled(factor)`` on ``[centre - radius, centre + radius]``.

    ``y^(j)(c + r tau) = y^(j)(c) + y^(j+1)(c) r tau + sum_{k >= 2} y^(j+k)(c) (r tau)^k / k!``
    exactly (a polynomial), so the slope is ``y^(j+1)(c) r`` and the error the sum of the
    magnitudes of the rest. ``centre`` in scaled time; returns a list (one per order) of tuples
    of ``dim`` TimeModels, and the values at the centre.
    """
    D = pp.degree
    derivs = pp.derivatives_at(centre / factor, D + 2) / factor ** np.arange(D + 2)[:, None, None]   # (D+2, K, dim)
    out, values = [], []
    for j in orders:
        zero = np.zeros_like(derivs[0])
        c = derivs[j] if j <= D else zero
        slope = (derivs[j + 1] if j + 1 <= D else zero) * radius[:, None]
        error = np.zeros_like(c)
        for k in range(2, D - j + 1):
            error += np.abs(derivs[j + k]) * (radius[:, None] ** k / factorial(k))
        out.append(tuple(TimeModel(c[:, d], slope[:, d], error[:, d]) for d in range(pp.dim)))
        values.append(tuple(c[:, d] for d in range(pp.dim)))
    return out, values


def _evaluate_boxes(pos, yaw, params, boxes, factor):
    """Bounds on each box and the (min, max) at the box centres of body rate and rotor thrusts.

    A centre where the map is singular (NaN) counts as an unbounded sample.
    """
    centre = 0.5 * (boxes[:, 0] + boxes[:, 1])
    radius = 0.5 * (boxes[:, 1] - boxes[:, 0])
    (a, j, s), (av, jv, sv) = _taylor_enclosures(pos, centre, radius, (2, 3, 4), factor)
    if isinstance(yaw, PiecewisePolynomial):
        y, yv = _taylor_enclosures(yaw, centre, radius, (0, 1, 2), factor)
        y, yv = tuple(e[0] for e in y), tuple(e[0] for e in yv)
    else:
        const = np.full(centre.size, float(yaw))
        zero = np.zeros(centre.size)
        y, yv = (TimeModel(const), TimeModel(zero), TimeModel(zero)), (const, zero, zero)
    with np.errstate(all="ignore"):
        rate_box, rotor_box = body_quantities(a, j, s, y, params)
        rate_c, rotor_c = body_quantities(av, jv, sv, yv, params)
    lo = {"body_rate": _nan_low(rate_box.lo), "rotor_thrust": _nan_low(np.min([r.lo for r in rotor_box], axis=0))}
    hi = {"body_rate": _nan_high(rate_box.hi), "rotor_thrust": _nan_high(np.max([r.hi for r in rotor_box], axis=0))}
    samples = {"body_rate": np.asarray(rate_c), "rotor_thrust": np.column_stack(rotor_c)}
    extremes = {}
    for k in _NAMES:
        finite = np.where(np.isfinite(lo[k]) & np.isfinite(hi[k]), np.maximum(np.abs(lo[k]), np.abs(hi[k])), 0.0)
        lo[k], hi[k] = lo[k] - ROUNDING * finite, hi[k] + ROUNDING * finite
        v = samples[k]
        extremes[k] = (-np.inf, np.inf) if np.isnan(v).any() else (float(v.min()), float(v.max()))
    lo["body_rate"] = np.maximum(lo["body_rate"], 0.0)     # a norm
    return lo, hi, extremes

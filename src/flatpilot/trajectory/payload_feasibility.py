"""Feasibility of a load trajectory for the quadrotor-with-load pair, with continuous-time bounds.

What is **certified** (holds at every time, not only at samples), from exact extrema of
polynomials of the load's polynomial trajectory ``x_L(t)`` (per segment, in normalized time: the
extrema of a polynomial lie at the ends or at real roots of its derivative):

- the cable tension ``T = m_L |x_L'' + g e3|`` (its square is a polynomial): exact min and max;
- the cable angle from the downward vertical, ``cos = t_z / |t|`` with ``t = x_L'' + g e3``: the
  derivative's numerator ``t_z' |t|^2 - t_z (t . t')`` is a polynomial, so the largest angle is exact;
- the load speed ``|x_L'|`` exactly, and an upper bound on the quadrotor's speed
  ``|v_Q| = |v_L - L q'| <= max |x_L'| + L max |x_L'''| / min |t|`` (``|d/dt (t/|t|)| <= |t'|/|t|``).

What is **sampled** (every ``dt`` of the reference, reported as such): the quadrotor's thrust,
rotor thrusts, tilt and body rates, which go through unit vectors of the quadrotor's trajectory
and are not polynomials of time.

Examples
--------
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.payload import PayloadParams
>>> from flatpilot.trajectory.payload_flatness import load_reference
>>> from flatpilot.trajectory.payload_feasibility import payload_feasibility
>>> p = PayloadParams(preset("hector"), load_mass=0.3, cable_length=1.0)
>>> rep = payload_feasibility(load_reference([[0, 0, 1], [2, 0, 1]], [3.0]), p, min_tension=0.5)
>>> bool(rep), rep.violations
(True, [])
>>> bool(rep.min_tension > 0.5 and rep.max_cable_angle < 0.3)
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import factorial

import numpy as np

from flatpilot.errors import InvalidInput, check_positive
from flatpilot.trajectory.payload_flatness import LoadReference, payload_flat_state
from flatpilot.vehicles.payload import PayloadParams

__all__ = ["PayloadFeasibility", "payload_feasibility", "segment_norm_extrema", "cable_angle_max",
           "speed_bounds"]


@dataclass(frozen=True, eq=False)
class PayloadFeasibility:
    """Extremes of a load trajectory for the pair; truthy when no limit is violated.

    Attributes
    ----------
    min_tension, max_tension : float
        Certified cable tension extremes (N).
    max_cable_angle : float
        Certified largest cable angle from the downward vertical (rad).
    max_load_speed, max_quad_speed : float
        Certified load speed maximum and quadrotor speed upper bound (m/s).
    max_thrust, max_tilt, max_body_rate : float or None
        Sampled quadrotor thrust (N), tilt (rad) and body-rate norm (rad/s) maxima; None when the
        tension vanishes somewhere (the quadrotor's motion is then not defined by the load's).
    min_rotor_thrust, max_rotor_thrust : float or None
        Sampled rotor thrust extremes (N); None likewise.
    violations : list of str
        The limits that are exceeded, by name.
    """

    min_tension: float
    max_tension: float
    max_cable_angle: float
    max_load_speed: float
    max_quad_speed: float
    max_thrust: float | None
    max_tilt: float | None
    max_body_rate: float | None
    min_rotor_thrust: float | None
    max_rotor_thrust: float | None
    violations: list = field(default_factory=list)

    def __bool__(self) -> bool:
        return not self.violations


def _segment_coefficients(pp, derivative):
    """Normalized-time coefficients of a time derivative, (N, D - j + 1, dim), in units per s^j."""
    c = pp.coefficients
    D = c.shape[1] - 1
    j = int(derivative)
    if j > D:
        return np.zeros((c.shape[0], 1, c.shape[2]))
    k = np.arange(j, D + 1)
    fall = np.array([factorial(i) // factorial(i - j) for i in k], dtype=float)
    return c[:, j:, :] * fall[None, :, None] / pp.durations[:, None, None] ** j


def _real_roots_in_unit(poly):
    """Real roots in [0, 1] of a polynomial with ascending coefficients (1-D)."""
    p = np.trim_zeros(np.asarray(poly, dtype=float), "b")
    if p.size <= 1:
        return np.empty(0)
    r = np.polynomial.polynomial.polyroots(p)
    r = r[np.abs(r.imag) <= 1e-7 * (1 + np.abs(r.real))].real
    return r[(r >= 0.0) & (r <= 1.0)]


def _candidates(poly):
    return np.concatenate([[0.0, 1.0], _real_roots_in_unit(poly), np.linspace(0, 1, 5)])


def segment_norm_extrema(pp, derivative: int, offset=None):
    """Exact min and max over each segment of ``|x^(j)(t) + offset|``.

    Parameters
    ----------
    pp : PiecewisePolynomial
    derivative : int
        Time-derivative order ``j``.
    offset : array_like, shape (dim,), optional
        Constant added before the norm (``g e3`` for the tension).

    Returns
    -------
    lo, hi : numpy.ndarray, shape (N,)
    """
    V = _segment_coefficients(pp, derivative).copy()
    if offset is not None:
        V[:, 0, :] += np.asarray(offset, dtype=float)
    P = np.polynomial.polynomial
    lo, hi = np.empty(V.shape[0]), np.empty(V.shape[0])
    for i, Vi in enumerate(V):
        sq = sum(P.polymul(Vi[:, d], Vi[:, d]) for d in range(Vi.shape[1]))
        s = _candidates(P.polyder(sq))
        vals = np.linalg.norm(np.stack([P.polyval(s, Vi[:, d]) for d in range(Vi.shape[1])], axis=-1), axis=-1)
        lo[i], hi[i] = vals.min(), vals.max()
    return lo, hi


def cable_angle_max(pp, gravity: float) -> float:
    """Exact largest angle (rad) between ``-q`` and ``e3``, i.e. of ``t = x_L'' + g e3`` from vertical.

    Parameters
    ----------
    pp : PiecewisePolynomial
        The load trajectory (3 outputs).
    gravity : float
        ``g`` (m/s^2).
    """
    P = np.polynomial.polynomial
    V = _segment_coefficients(pp, 2).copy()
    V[:, 0, 2] += gravity
    worst = 0.0
    for Vi in V:
        t2 = sum(P.polymul(Vi[:, d], Vi[:, d]) for d in range(3))
        tz = Vi[:, 2]
        num = P.polysub(P.polymul(P.polyder(tz), t2), P.polymul(tz, 0.5 * P.polyder(t2)))
        s = _candidates(num)
        t = np.stack([P.polyval(s, Vi[:, d]) for d in range(3)], axis=-1)
        cos = np.clip(t[:, 2] / np.linalg.norm(t, axis=-1), -1.0, 1.0)
        worst = max(worst, float(np.arccos(cos).max()))
    return worst


def speed_bounds(pp, params: PayloadParams) -> tuple[float, float]:
    """Certified ``max |v_L|`` and an upper bound of ``max |v_Q|`` (m/s) over the whole trajectory.

    Parameters
    ----------
    pp : PiecewisePolynomial
    params : PayloadParams
    """
    g = params.quad.gravity
    _, vmax = segment_norm_extrema(pp, 1)
    _, jmax = segment_norm_extrema(pp, 3)
    tmin, _ = segment_norm_extrema(pp, 2, offset=[0.0, 0.0, g])
    vq = vmax + params.cable_length * jmax / np.maximum(tmin, 1e-300)
    return float(vmax.max()), float(vq.max())


def payload_feasibility(reference: LoadReference, params: PayloadParams, *, min_tension: float = 0.0,
                        max_cable_angle: float | None = None, max_tilt: float | None = None,
                        max_body_rate: float | None = None, dt: float = 0.005) -> PayloadFeasibility:
    """Check a load trajectory against the pair's limits (module docstring: what is certified).

    Parameters
    ----------
    reference : LoadReference
    params : PayloadParams
    min_tension : float, optional
        Lowest acceptable cable tension (N), >= 0: the cable must stay taut with this margin.
    max_cable_angle, max_tilt, max_body_rate : float, optional
        Limits (rad, rad, rad/s); unchecked when None.
    dt : float, optional
        Sampling step of the sampled quantities (s).

    Returns
    -------
    PayloadFeasibility
    """
    if not isinstance(reference, LoadReference):
        raise InvalidInput(f"reference: expected LoadReference, got {type(reference).__name__}")
    if not isinstance(params, PayloadParams):
        raise InvalidInput(f"params: expected PayloadParams, got {type(params).__name__}")
    min_tension = check_positive("min_tension", min_tension, allow_zero=True)
    dt = check_positive("dt", dt)
    pp, g = reference.position, params.quad.gravity
    tlo, thi = segment_norm_extrema(pp, 2, offset=[0.0, 0.0, g])
    T_lo, T_hi = params.load_mass * float(tlo.min()), params.load_mass * float(thi.max())
    angle = cable_angle_max(pp, g)
    v_l, v_q = speed_bounds(pp, params)
    violations = []
    if T_lo <= min_tension:
        violations.append("tension")
        # no tension at all: the flatness map is undefined, nothing else can be said
        if T_lo <= 0.0:
            return PayloadFeasibility(T_lo, T_hi, angle, v_l, v_q, None, None, None, None, None, violations)
    n = max(int(np.ceil(reference.duration / dt)), 1) + 1
    t = reference.t0 + np.linspace(0.0, reference.duration, n)
    fs = payload_flat_state(reference.load_outputs(t), params)
    rates = np.linalg.norm(fs.omega, axis=1)
    f = fs.rotor_thrusts
    quad = params.quad
    if f.max() > quad.rotor_thrust_max or f.min() < quad.rotor_thrust_min:
        violations.append("rotor_thrust")
    for name, value, limit in (("cable_angle", angle, max_cable_angle), ("tilt", fs.tilt.max(), max_tilt),
                               ("body_rate", rates.max(), max_body_rate)):
        if limit is not None and value > check_positive(name, limit):
            violations.append(name)
    return PayloadFeasibility(T_lo, T_hi, angle, v_l, v_q, float(fs.thrust.max()), float(fs.tilt.max()),
                              float(rates.max()), float(f.min()), float(f.max()), violations)

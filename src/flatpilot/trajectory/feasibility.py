"""Feasibility of a reference for a vehicle: rotor thrusts, body rates, tilt, speed, acceleration.

For a :class:`~flatpilot.trajectory.reference.Trajectory` every extreme is certified in
continuous time over ``[t0, t0 + duration]``:

- speed, acceleration, jerk, collective thrust and tilt are exact (:mod:`.extrema`: roots of the
  derivative of a polynomial, per segment);
- body rates and rotor thrusts are proven bounds within ``rtol`` of the true extreme
  (:mod:`.bounds`: interval arithmetic on the flatness map with subdivision).

A limit counts as violated unless the bound proves it met (so a trajectory within ``rtol`` of a
limit may be reported as violating it). Other references (primitives) are only sampled every
``dt``; their report says ``certified=False``. Rotor thrust limits come from the parameter set;
the others are optional.

Examples
--------
>>> from flatpilot.trajectory import min_snap_trajectory
>>> from flatpilot.trajectory.feasibility import feasibility
>>> from flatpilot.vehicles import preset
>>> traj = min_snap_trajectory([[0, 0, 1], [2, 0, 1]], [2.0])
>>> rep = feasibility(traj, preset("hector"), max_speed=1.0)
>>> bool(rep), list(rep.violations), rep.certified    # peak speed 2 m / 2 s * 35/16 > 1 m/s
(False, ['speed'], True)
>>> round(rep.maxima["speed"], 12)
2.1875
>>> [(round(a, 4), round(b, 4)) for a, b in rep.violations["speed"]]    # exactly where |v| > 1
[(0.5208, 1.4792)]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flatpilot.errors import InvalidInput, check_positive
from flatpilot.trajectory.bounds import bound_body_quantities
from flatpilot.trajectory.extrema import (derivative_coefficients, excursions, norm_extrema, product_coefficients,
                                          tilt_extrema)
from flatpilot.trajectory.flatness import FlatState, flat_state
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.vehicles.layout import FLAT_ACC, FLAT_JERK, FLAT_VEL
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["FeasibilityReport", "feasibility", "sample_times", "vehicle_limits", "limit_excess",
           "certified_extrema", "is_certifiable", "meets_limits"]

#: Quantities that are polynomial norms: name -> time-derivative order of the position.
_NORMS = {"speed": 1, "acceleration": 2, "jerk": 3}


@dataclass(frozen=True, eq=False)
class FeasibilityReport:
    """Extremes and violations of a reference.

    Attributes
    ----------
    times : numpy.ndarray, shape (K,)
        Sample times (s) of ``state``.
    minima, maxima : dict of str to float
        Extremes of ``rotor_thrust`` (N), ``body_rate`` (norm, rad/s), ``tilt`` (rad),
        ``speed`` (m/s), ``acceleration`` (norm, m/s^2), ``jerk`` (norm, m/s^3), ``thrust``
        (total, N). Certified (see the module docstring): body rate and rotor thrust maxima are
        upper bounds (minima lower bounds) within ``rtol``, the others exact.
    limits : dict of str to (float, float)
        ``(lower, upper)`` limit of each checked quantity.
    violations : dict of str to list of (float, float)
        Time intervals (s) that contain every time where a limit is exceeded.
    state : FlatState
        The flatness map at the samples.
    certified : bool
        True when the extremes hold in continuous time; False for a sampled-only reference.
    """

    times: np.ndarray
    minima: dict
    maxima: dict
    limits: dict
    violations: dict = field(default_factory=dict)
    state: FlatState | None = None
    certified: bool = False

    @property
    def ok(self) -> bool:
        """True when no limit is violated (proven for a certified report, at the samples otherwise)."""
        return not self.violations

    def __bool__(self) -> bool:
        return self.ok

    def summary(self) -> str:
        """One line per checked quantity: range, limit, violations."""
        lines = []
        for k, (lo, hi) in self.limits.items():
            bad = self.violations.get(k, [])
            where = "; ".join(f"{a:.3f}-{b:.3f} s" for a, b in bad[:5]) if bad else "ok"
            lines.append(f"{k}: {self.minima[k]:.4g} .. {self.maxima[k]:.4g} (limit {lo:.4g} .. {hi:.4g}): {where}")
        return "\n".join(lines)


def sample_times(reference, dt: float) -> np.ndarray:
    """Times ``(K,)`` (s) covering ``[t0, t0 + duration]`` at spacing at most ``dt``, ends included.

    Parameters
    ----------
    reference : object with ``duration``
        The sampled reference.
    dt : float
        Largest spacing (s), positive.
    """
    dt = check_positive("dt", dt)
    dur = float(reference.duration)
    if not np.isfinite(dur):
        raise InvalidInput("reference: open-ended (infinite duration); sample it over a finite window")
    t0 = float(getattr(reference, "t0", 0.0))
    return t0 + np.linspace(0.0, dur, max(2, int(np.ceil(dur / dt)) + 1))


def _quantities(fs: FlatState) -> dict:
    F = fs.flat
    return {
        "rotor_thrust": fs.rotor_thrusts,
        "thrust": fs.thrust,
        "body_rate": np.linalg.norm(fs.omega, axis=1),
        "tilt": fs.tilt,
        "speed": np.linalg.norm(F[:, FLAT_VEL], axis=1),
        "acceleration": np.linalg.norm(F[:, FLAT_ACC], axis=1),
        "jerk": np.linalg.norm(F[:, FLAT_JERK], axis=1),
    }


def vehicle_limits(params: QuadrotorParams, max_body_rate=None, max_tilt=None, max_speed=None,
                   max_accel=None) -> dict:
    """``{quantity: (lower, upper)}``: the rotor thrust range of ``params`` (N) and the optional limits.

    Units: body rate rad/s, tilt rad, speed m/s, acceleration m/s^2 (see :func:`feasibility`).

    Parameters
    ----------
    params : QuadrotorParams
        The vehicle; its rotor thrust range is always a limit.
    max_body_rate : float, optional
        rad/s.
    max_tilt : float, optional
        rad.
    max_speed : float, optional
        m/s.
    max_accel : float, optional
        m/s^2.
    """
    lim = {"rotor_thrust": (params.rotor_thrust_min, params.rotor_thrust_max)}
    for k, v in (("body_rate", max_body_rate), ("tilt", max_tilt), ("speed", max_speed), ("acceleration", max_accel)):
        if v is not None:
            lim[k] = (0.0, check_positive(f"max_{k}", v))
    return lim


def limit_excess(fs: FlatState, limits: dict) -> float:
    """Largest relative excess over all limits at the samples (``<= 0`` when every one is within).

    Parameters
    ----------
    fs : FlatState
        The flat state at the samples.
    limits : dict
        ``{quantity: (lower, upper)}`` as :func:`vehicle_limits` gives it.
    """
    q = _quantities(fs)
    worst = -np.inf
    for k, (lo, hi) in limits.items():
        v = q[k]
        scale = max(abs(hi), 1e-300)
        worst = max(worst, float(np.max(v - hi)) / scale, float(np.max(lo - v)) / scale)
    return worst


def is_certifiable(reference) -> bool:
    """Whether ``reference`` is a polynomial trajectory (position spline and yaw) that can be certified.

    Parameters
    ----------
    reference : object
        Any reference.
    """
    return isinstance(getattr(reference, "position", None), PiecewisePolynomial) and hasattr(reference, "yaw")


def certified_extrema(trajectory, params: QuadrotorParams, limits: dict, *, rtol: float = 1e-4,
                      factor: float = 1.0, decide_only: bool = False):
    """Continuous-time extremes of every quantity of :class:`FeasibilityReport` and their proofs.

    Parameters
    ----------
    trajectory : Trajectory
        Position spline (m) and yaw.
    params : QuadrotorParams
        The vehicle.
    limits : dict of str to (float, float)
        As :func:`vehicle_limits`; the body bounds are refined until decided against them.
    rtol : float, optional
        Tolerance of the body-rate and rotor-thrust bounds (relative).
    factor : float, optional
        Certify ``trajectory.scaled(factor)`` instead.
    decide_only : bool, optional
        Refine the body bounds only as far as the limits need (see
        :func:`flatpilot.trajectory.bounds.bound_body_quantities`).

    Returns
    -------
    (dict, dict, BodyBounds)
        Minima, maxima, and the body-rate and rotor-thrust proof.
    """
    pos = trajectory.position
    minima, maxima = {}, {}
    for k, j in _NORMS.items():
        lo, hi = norm_extrema(pos, j, factor=factor)
        minima[k], maxima[k] = float(lo.min()), float(hi.max())
    lo, hi = norm_extrema(pos, 2, factor=factor, offset=[0.0, 0.0, params.gravity])
    minima["thrust"], maxima["thrust"] = params.mass * float(lo.min()), params.mass * float(hi.max())
    lo, hi = tilt_extrema(pos, params.gravity, factor=factor)
    minima["tilt"], maxima["tilt"] = float(np.min(lo)), float(np.max(hi))
    body = bound_body_quantities(trajectory, params, limits=limits, rtol=rtol, factor=factor, decide_only=decide_only)
    minima["body_rate"], maxima["body_rate"] = max(body.lower["body_rate"], 0.0), body.upper["body_rate"]
    minima["rotor_thrust"], maxima["rotor_thrust"] = body.lower["rotor_thrust"], body.upper["rotor_thrust"]
    return minima, maxima, body


def meets_limits(trajectory, params: QuadrotorParams, limits: dict, factor: float = 1.0) -> bool:
    """Whether ``trajectory.scaled(factor)`` provably meets ``limits`` at every instant.

    Parameters
    ----------
    trajectory : Trajectory
        Position spline (m) and yaw.
    params : QuadrotorParams
        The vehicle.
    limits : dict of str to (float, float)
        As :func:`vehicle_limits`.
    factor : float, optional
        Time scaling (new duration / old duration).

    Returns
    -------
    bool
        True only when proven: exact extremes for speed, acceleration and tilt, bounds refined
        until decided for body rate and rotor thrust (undecided counts as not met).
    """
    pos = trajectory.position
    for k, j in _NORMS.items():
        if k in limits and norm_extrema(pos, j, factor=factor)[1].max() > limits[k][1]:
            return False
    if "tilt" in limits and not np.max(tilt_extrema(pos, params.gravity, factor=factor)[1]) <= limits["tilt"][1]:
        return False
    body = bound_body_quantities(trajectory, params, limits=limits, factor=factor, decide_only=True)
    return all(limits[k][0] <= body.lower[k] and body.upper[k] <= limits[k][1] for k in body.lower if k in limits)


def feasibility(reference, params: QuadrotorParams, *, dt: float = 0.01, max_body_rate=None, max_tilt=None,
                max_speed=None, max_accel=None, rtol: float = 1e-4) -> FeasibilityReport:
    """Check a reference against a vehicle's rotor limits and optional kinematic limits.

    Parameters
    ----------
    reference : object with ``duration`` and ``flat_outputs(t)``
        A trajectory (certified in continuous time) or a primitive (sampled) of finite duration.
    params : QuadrotorParams
        Vehicle: mass, inertia, mixing and rotor thrust limits (N).
    dt : float, optional
        Sample spacing (s) of ``state``, default 0.01 (and of the check of a primitive).
    max_body_rate : float, optional
        Limit on the body-rate norm (rad/s).
    max_tilt : float, optional
        Limit on the angle between body z and world z (rad).
    max_speed, max_accel : float, optional
        Limits on speed (m/s) and acceleration norm (m/s^2).
    rtol : float, optional
        Tolerance of the body-rate and rotor-thrust bounds, relative to the limit (or to the
        largest value), default 1e-4.

    Returns
    -------
    FeasibilityReport
        Truthy when every limit is met.
    """
    t = sample_times(reference, dt)
    rtol = check_positive("rtol", rtol)
    fs = flat_state(reference.flat_outputs(t), params)
    limits = vehicle_limits(params, max_body_rate, max_tilt, max_speed, max_accel)
    if not is_certifiable(reference):
        return _sampled_report(t, fs, limits)
    minima, maxima, body = certified_extrema(reference, params, limits, rtol=rtol)
    violations = {}
    for k, (lo, hi) in limits.items():
        if maxima[k] > hi or minima[k] < lo:
            if k in body.box_upper:
                violations[k] = body.violations(k, (lo, hi))
            else:
                violations[k] = _excursions(reference.position, params, k, hi)
    return FeasibilityReport(t, minima, maxima, limits, violations, fs, certified=True)


def _excursions(pos, params, name, limit):
    """Exact intervals where a polynomial quantity exceeds ``limit`` (speed, acceleration, tilt)."""
    if name == "tilt":
        t = derivative_coefficients(pos, 2).copy()
        t[:, 0, 2] += params.gravity
        tz = t[:, :, 2:3]
        cut = product_coefficients(t, t) * np.cos(limit) ** 2 - product_coefficients(tz, tz)

        def above(seg, s):
            a = pos.evaluate_segments(seg, s, 2) + [0.0, 0.0, params.gravity]
            return np.arccos(np.clip(a[:, 2] / np.linalg.norm(a, axis=1), -1.0, 1.0)) > limit

        return excursions(pos, [tz[:, :, 0], cut], above)
    j = _NORMS[name]
    V = derivative_coefficients(pos, j)
    cut = product_coefficients(V, V)
    cut[:, 0] -= limit**2
    return excursions(pos, [cut], lambda seg, s: np.linalg.norm(pos.evaluate_segments(seg, s, j), axis=1) > limit)


def _sampled_report(t, fs, limits):
    q = _quantities(fs)
    minima = {k: float(np.min(v)) for k, v in q.items()}
    maxima = {k: float(np.max(v)) for k, v in q.items()}
    violations = {}
    for k, (lo, hi) in limits.items():
        v = q[k].reshape(t.size, -1)
        bad = np.any((v > hi) | (v < lo), axis=1)
        if bad.any():
            violations[k] = _intervals(t, bad)
    return FeasibilityReport(t, minima, maxima, limits, violations, fs, certified=False)


def _intervals(t, bad):
    edges = np.diff(np.concatenate([[0], bad.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]

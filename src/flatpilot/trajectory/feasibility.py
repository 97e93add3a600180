"""Feasibility of a reference for a vehicle: rotor thrusts, body rates, tilt, speed, acceleration.

The reference is sampled, mapped through differential flatness
(:func:`flatpilot.trajectory.flatness.flat_state`), and every quantity is compared with its
limit. Rotor thrust limits come from the parameter set; the others are optional. The report says
the extreme values and the time intervals where each limit is violated.

Examples
--------
>>> from flatpilot.trajectory import min_snap_trajectory
>>> from flatpilot.trajectory.feasibility import feasibility
>>> from flatpilot.vehicles import preset
>>> traj = min_snap_trajectory([[0, 0, 1], [2, 0, 1]], [2.0])
>>> rep = feasibility(traj, preset("hector"), max_speed=1.0)
>>> bool(rep), list(rep.violations)                 # peak speed 2 m / 2 s * 35/16 > 1 m/s
(False, ['speed'])
>>> round(rep.maxima["speed"], 4)
2.1875
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flatpilot.errors import InvalidInput, check_positive
from flatpilot.trajectory.flatness import FlatState, flat_state
from flatpilot.vehicles.layout import FLAT_ACC, FLAT_VEL
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["FeasibilityReport", "feasibility", "sample_times", "vehicle_limits", "limit_excess"]


@dataclass(frozen=True, eq=False)
class FeasibilityReport:
    """Extremes and violations of a sampled reference.

    Attributes
    ----------
    times : numpy.ndarray, shape (K,)
        Sample times (s).
    minima, maxima : dict of str to float
        Extremes of ``rotor_thrust`` (N), ``body_rate`` (norm, rad/s), ``tilt`` (rad),
        ``speed`` (m/s), ``acceleration`` (norm, m/s^2), ``thrust`` (total, N).
    limits : dict of str to (float, float)
        ``(lower, upper)`` limit of each checked quantity.
    violations : dict of str to list of (float, float)
        Time intervals (s) where each violated limit is exceeded at the samples.
    state : FlatState
        The flatness map at the samples.
    """

    times: np.ndarray
    minima: dict
    maxima: dict
    limits: dict
    violations: dict = field(default_factory=dict)
    state: FlatState | None = None

    @property
    def ok(self) -> bool:
        """True when no limit is violated at any sample."""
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
    """Times ``(K,)`` (s) covering ``[t0, t0 + duration]`` at spacing at most ``dt``, ends included."""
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
    }


def vehicle_limits(params: QuadrotorParams, max_body_rate=None, max_tilt=None, max_speed=None,
                   max_accel=None) -> dict:
    """``{quantity: (lower, upper)}``: the rotor thrust range of ``params`` (N) and the optional limits.

    Units: body rate rad/s, tilt rad, speed m/s, acceleration m/s^2 (see :func:`feasibility`).
    """
    lim = {"rotor_thrust": (params.rotor_thrust_min, params.rotor_thrust_max)}
    for k, v in (("body_rate", max_body_rate), ("tilt", max_tilt), ("speed", max_speed), ("acceleration", max_accel)):
        if v is not None:
            lim[k] = (0.0, check_positive(f"max_{k}", v))
    return lim


def limit_excess(fs: FlatState, limits: dict) -> float:
    """Largest relative excess over all limits (``<= 0`` when every sample is within limits)."""
    q = _quantities(fs)
    worst = -np.inf
    for k, (lo, hi) in limits.items():
        v = q[k]
        scale = max(abs(hi), 1e-300)
        worst = max(worst, float(np.max(v - hi)) / scale, float(np.max(lo - v)) / scale)
    return worst


def feasibility(reference, params: QuadrotorParams, *, dt: float = 0.01, max_body_rate=None, max_tilt=None,
                max_speed=None, max_accel=None) -> FeasibilityReport:
    """Check a reference against a vehicle's rotor limits and optional kinematic limits.

    Parameters
    ----------
    reference : object with ``duration`` and ``flat_outputs(t)``
        A trajectory or primitive of finite duration.
    params : QuadrotorParams
        Vehicle: mass, inertia, mixing and rotor thrust limits (N).
    dt : float, optional
        Sample spacing (s), default 0.01.
    max_body_rate : float, optional
        Limit on the body-rate norm (rad/s).
    max_tilt : float, optional
        Limit on the angle between body z and world z (rad).
    max_speed, max_accel : float, optional
        Limits on speed (m/s) and acceleration norm (m/s^2).

    Returns
    -------
    FeasibilityReport
        Truthy when every sample is within every limit.
    """
    t = sample_times(reference, dt)
    fs = flat_state(reference.flat_outputs(t), params)
    limits = vehicle_limits(params, max_body_rate, max_tilt, max_speed, max_accel)
    q = _quantities(fs)
    minima = {k: float(np.min(v)) for k, v in q.items()}
    maxima = {k: float(np.max(v)) for k, v in q.items()}
    violations = {}
    for k, (lo, hi) in limits.items():
        v = q[k].reshape(t.size, -1)
        bad = np.any((v > hi) | (v < lo), axis=1)
        if bad.any():
            violations[k] = _intervals(t, bad)
    return FeasibilityReport(t, minima, maxima, limits, violations, fs)


def _intervals(t, bad):
    edges = np.diff(np.concatenate([[0], bad.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]

"""Tuning costs from a batched simulation: finite for every flight, crashed or not.

For vehicle ``j`` flying scenario ``s`` (cost window ``T_s``), with the recorded rows
``t_k <= T_s``:

- tracking: position RMSE ``sqrt(mean_k |p_k - p_ref,k|^2)`` (m), seed 001's cost;
- attitude: RMS rotation angle between the body and the reference heading ``Rz(yaw_ref)``,
  ``2 arccos |q . q_ref|`` (rad), times ``attitude_weight`` (m/rad);
- plus ``saturation_weight * saturated_fraction`` (m) for the steps in which rotor allocation
  had to give;
- a vehicle that stopped before ``T_s`` (diverged, non-finite command) or strayed farther than
  ``lost_distance`` from its reference (flew away, typically saturated) costs
  ``crash_cost * (2 - t_end / T_s)``, ``t_end`` the time it stopped or strayed: at least
  ``crash_cost``, more for an earlier crash.

Every flight that finished costs at most ``crash_cost`` (its cost is capped there), so any
finished flight ranks above any crash. A particle's cost is the weighted mean over scenarios.

Examples
--------
>>> import numpy as np
>>> from flatpilot.tuning.costs import CostModel, crash_cost
>>> crash_cost(np.array([0.0, 1.0, 3.0]), np.array([2.0, 2.0, 2.0]), CostModel(crash_cost=100.0)).tolist()
[200.0, 150.0, 100.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import check_positive
from flatpilot.sim.result import ExitStatus
from flatpilot.vehicles.layout import FLAT_POS, FLAT_YAW, POS, QUAT

__all__ = ["CostModel", "flight_costs", "particle_costs", "tracking_rmse", "attitude_rmse", "crash_cost"]


@dataclass(frozen=True)
class CostModel:
    """Weights of the tuning cost.

    Parameters
    ----------
    attitude_weight : float
        Metres of position error one radian of RMS attitude error is worth (m/rad).
    saturation_weight : float
        Penalty for flying saturated all the time (m); proportional to the saturated fraction.
    crash_cost : float
        Cost of a flight that ends early (m-equivalent); the cap of every finished flight.
    lost_distance : float
        Position error (m) beyond which a flight counts as a crash.
    """

    attitude_weight: float = 0.5
    saturation_weight: float = 0.2
    crash_cost: float = 100.0
    lost_distance: float = 2.0

    def __post_init__(self):
        check_positive("attitude_weight", self.attitude_weight, allow_zero=True)
        check_positive("saturation_weight", self.saturation_weight, allow_zero=True)
        check_positive("crash_cost", self.crash_cost)
        check_positive("lost_distance", self.lost_distance)


def tracking_rmse(result, window) -> np.ndarray:
    """Position RMSE (m) of each vehicle over ``t <= window``.

    Parameters
    ----------
    result : SimulationResult
        A batch of ``N`` vehicles.
    window : array_like, shape (N,)
        Cost window per vehicle (s).

    Returns
    -------
    numpy.ndarray, shape (N,)
    """
    return _windowed_rms(_position_error_sq(result), result, window)


def attitude_rmse(result, window) -> np.ndarray:
    """RMS angle (rad) between each body and its reference heading over ``t <= window``, shape (N,).

    Parameters
    ----------
    result : SimulationResult
        A batch of N flights.
    window : float
        End of the measured interval (s).
    """
    yaw = result.refs[:, :, FLAT_YAW][result.ref_index].T                       # (K, N)
    q = result.states_batch[..., QUAT]                                          # (K, N, 4) xyzw
    dot = np.abs(q[..., 2] * np.sin(yaw / 2) + q[..., 3] * np.cos(yaw / 2))
    angle = 2.0 * np.arccos(np.minimum(dot, 1.0))
    return _windowed_rms(angle**2, result, window)


def crash_cost(end_time, window, model: CostModel) -> np.ndarray:
    """Cost of flights that stopped at ``end_time`` (s) before their ``window`` (s), shape (N,).

    Parameters
    ----------
    end_time : ndarray, shape (N,)
        When each flight stopped (s).
    window : float
        How long each should have flown (s).
    model : CostModel
        Its crash penalty.
    """
    flown = np.clip(np.asarray(end_time, dtype=float) / np.asarray(window, dtype=float), 0.0, 1.0)
    return model.crash_cost * (2.0 - flown)


def flight_costs(result, scenarios, model: CostModel) -> np.ndarray:
    """Cost of every flight of a batch laid out particle-major (vehicle ``j = p S + s``).

    Parameters
    ----------
    result : SimulationResult
        ``N = P S`` vehicles.
    scenarios : sequence of TuningFlight
        The ``S`` scenarios, in the order each particle flew them.
    model : CostModel

    Returns
    -------
    numpy.ndarray, shape (P, S)
        Finite costs (m-equivalent).
    """
    S = len(scenarios)
    window = np.tile([s.duration for s in scenarios], result.n_vehicles // S)
    attitude = np.tile([s.kind == "attitude" for s in scenarios], result.n_vehicles // S)
    error_sq = _position_error_sq(result)
    metric = np.where(attitude, model.attitude_weight * attitude_rmse(result, window),
                      _windowed_rms(error_sq, result, window))
    lost_at = _first_time_beyond(error_sq, model.lost_distance**2, result, window)
    stopped = (result.status_codes != ExitStatus.COMPLETE) & (result.end_time < window)
    end = np.minimum(np.where(stopped, result.end_time, np.inf), lost_at)
    cost = np.minimum(metric + model.saturation_weight * result.saturated_fraction, model.crash_cost)
    cost = np.where(np.isfinite(end) | ~np.isfinite(cost), crash_cost(np.where(np.isfinite(end), end, 0.0), window,
                                                                      model), cost)
    return cost.reshape(-1, S)


def particle_costs(flights, scenarios) -> np.ndarray:
    """Weighted mean over scenarios of :func:`flight_costs`: ``(P, S) -> (P,)``.

    Parameters
    ----------
    flights : ndarray, shape (P, S)
        Cost of each particle's flight of each scenario.
    scenarios : sequence of TuningFlight
        The S flights; their weights weigh the mean.
    """
    w = np.array([s.weight for s in scenarios])
    return (flights * w).sum(axis=1) / w.sum()


def _position_error_sq(result):
    ref = np.swapaxes(result.refs[:, :, FLAT_POS][result.ref_index], 0, 1)       # (K, N, 3)
    return np.sum((result.states_batch[..., POS] - ref) ** 2, axis=-1)          # (K, N), m^2


def _first_time_beyond(values, limit, result, window):
    """First recorded time inside the window at which ``values > limit``, ``inf`` if never; (N,)."""
    beyond = (values > limit) & (result.time[:, None] <= np.asarray(window)[None, :] + 1e-9)
    first = np.argmax(beyond, axis=0)
    return np.where(beyond.any(axis=0), result.time[first], np.inf)


def _windowed_rms(values, result, window):
    t = result.time[:, None]
    inside = (t <= np.asarray(window)[None, :] + 1e-9) & (t <= result.end_time[None, :] + 1e-9)
    count = np.maximum(inside.sum(axis=0), 1)
    return np.sqrt(np.where(inside, values, 0.0).sum(axis=0) / count)

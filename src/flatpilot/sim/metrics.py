"""Flight metrics computed from a :class:`~flatpilot.sim.result.SimulationResult`."""

from __future__ import annotations

import numpy as np
from scipy.integrate import trapezoid

__all__ = ["flight_metrics"]


def flight_metrics(result) -> dict:
    """Per-vehicle metrics; see :meth:`SimulationResult.metrics` for the keys and units."""
    t = result.time
    err = np.linalg.norm(
        result.states_batch[..., 0:3] - np.swapaxes(result.refs[result.ref_index][:, :, 0:3], 0, 1), axis=-1
    )  # (K, N)
    flown = t[:, None] <= result.end_time[None, :] + 1e-12
    count = flown.sum(axis=0)
    rmse = np.sqrt((err**2 * flown).sum(axis=0) / count)
    max_err = np.where(flown, err, 0.0).max(axis=0)
    last = np.maximum(count - 1, 0)
    final = err[last, np.arange(err.shape[1])]
    psi = result.control_batch[..., 4]
    thrust_sq = (result.thrusts_batch**2).sum(axis=-1)
    effort = trapezoid(thrust_sq * flown, t, axis=0) if t.size > 1 else np.zeros(err.shape[1])
    out = {
        "position_rmse": rmse,
        "max_position_error": max_err,
        "final_position_error": final,
        "max_psi": np.where(flown, psi, 0.0).max(axis=0),
        "mean_psi": (psi * flown).sum(axis=0) / count,
        "control_effort": effort,
        "saturated_fraction": result.saturated_fraction,
        "end_time": result.end_time,
    }
    if result.single:
        out = {k: float(v[0]) for k, v in out.items()}
    return out

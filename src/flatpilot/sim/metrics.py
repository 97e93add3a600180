"""Flight metrics computed from a :class:`~flatpilot.sim.result.SimulationResult`.

Every metric is over the time each vehicle flew (up to its ``end_time``), per vehicle: floats for
a single-vehicle result, arrays of shape (N,) for a batch.

=======================  ======  ============================================================
key                      unit    meaning
=======================  ======  ============================================================
position_rmse            m       RMS of ``|p - p_ref|`` (seed 001's cost)
max_position_error       m       max of ``|p - p_ref|``
final_position_error     m       ``|p - p_ref|`` at the last flown sample
max_psi, mean_psi        1       attitude error function ``Psi`` reported by the controller
max_attitude_error       rad     ``arccos(1 - Psi)`` at its max: the rotation angle to ``R_d``
rms_attitude_error       rad     RMS of that angle
control_effort           N^2 s   time integral of the summed squared rotor thrusts
thrust_effort            N^2 s   time integral of the squared commanded total thrust
moment_effort            N^2m^2s time integral of the squared commanded moment
peak_rotor_thrust        N       largest applied rotor thrust
saturated_fraction       1       fraction of the steps in which allocation had to give
saturated_time           s       that fraction times the simulated duration
end_time                 s       when the vehicle stopped (the duration when complete)
=======================  ======  ============================================================

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import Quadrotor, preset
>>> from flatpilot.control import SE3Controller
>>> from flatpilot.sim import Hover, simulate
>>> p = preset("crazyflie")
>>> res = simulate(Quadrotor(p), SE3Controller(p), Hover([0, 0, 1.0]), duration=1.0)
>>> m = res.metrics()
>>> m["max_attitude_error"], round(m["thrust_effort"], 6) == round(p.weight**2 * 1.0, 6)
(0.0, True)
"""

from __future__ import annotations

import numpy as np

__all__ = ["flight_metrics"]


def flight_metrics(result) -> dict:
    """Per-vehicle metrics of ``result`` (keys and units in the module docstring).

    Parameters
    ----------
    result : SimulationResult

    Returns
    -------
    dict
        Floats for a single-vehicle result, arrays of shape (N,) for a batch.
    """
    t = result.time
    err = np.linalg.norm(
        result.states_batch[..., 0:3] - np.swapaxes(result.refs[result.ref_index][:, :, 0:3], 0, 1), axis=-1
    )  # (K, N)
    flown = t[:, None] <= result.end_time[None, :] + 1e-12
    count = flown.sum(axis=0)
    last = np.maximum(count - 1, 0)
    psi = result.control_batch[..., 4]
    angle = np.arccos(np.clip(1.0 - psi, -1.0, 1.0))
    integral = lambda y: np.trapezoid(y * flown, t, axis=0) if t.size > 1 else np.zeros(err.shape[1])  # noqa: E731
    duration = t[-1] - t[0] if t.size > 1 else 0.0
    out = {
        "position_rmse": np.sqrt((err**2 * flown).sum(axis=0) / count),
        "max_position_error": np.where(flown, err, 0.0).max(axis=0),
        "final_position_error": err[last, np.arange(err.shape[1])],
        "max_psi": np.where(flown, psi, 0.0).max(axis=0),
        "mean_psi": (psi * flown).sum(axis=0) / count,
        "max_attitude_error": np.where(flown, angle, 0.0).max(axis=0),
        "rms_attitude_error": np.sqrt((angle**2 * flown).sum(axis=0) / count),
        "control_effort": integral((result.thrusts_batch**2).sum(axis=-1)),
        "thrust_effort": integral(result.control_batch[..., 0] ** 2),
        "moment_effort": integral((result.control_batch[..., 1:4] ** 2).sum(axis=-1)),
        "peak_rotor_thrust": np.where(flown, result.thrusts_batch.max(axis=-1), 0.0).max(axis=0),
        "saturated_fraction": result.saturated_fraction,
        "saturated_time": result.saturated_fraction * duration,
        "end_time": result.end_time,
    }
    if result.single:
        out = {k: float(v[0]) for k, v in out.items()}
    return out

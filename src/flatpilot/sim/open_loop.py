"""Open-loop simulation: rotor inputs given in advance, held over each step (zero-order hold).

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import Quadrotor, preset
>>> from flatpilot.sim import simulate_open_loop
>>> quad = Quadrotor(preset("crazyflie"))
>>> x0 = quad.hover_state([0.0, 0.0, 1.0])
>>> states = simulate_open_loop(quad, np.zeros((100, 4)), dt=0.01, initial_state=x0)   # free fall
>>> round(float(states[-1, 2]), 6)               # z(1 s) = 1 - g / 2
-3.905
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.sim.integrate import quad_rk4_one
from flatpilot.vehicles.quadrotor import Quadrotor

__all__ = ["simulate_open_loop"]


@nb.njit(cache=True, error_model="numpy", parallel=True)
def _open_loop(x0, inputs, plant, wind, force, torque, motors, dt, out):
    n_vehicles, n = x0.shape
    for v in nb.prange(n_vehicles):
        work = np.empty((5, n))
        x = x0[v].copy()
        out[0, v] = x
        for k in range(inputs.shape[0]):
            quad_rk4_one(x, inputs[k, v], plant, wind[v], force[v], torque[v], motors, dt, out[k + 1, v], work)
            x[:] = out[k + 1, v]


def simulate_open_loop(vehicle: Quadrotor, inputs, dt: float, initial_state, *, wind=None, force=None,
                       torque=None) -> np.ndarray:
    """Integrate the quadrotor under given inputs with fixed-step RK4.

    Parameters
    ----------
    vehicle : Quadrotor
    inputs : array_like, shape (K, 4) or (K, N, 4)
        Rotor thrusts (N) — or commanded rotor speeds (rad/s) with motor dynamics — held over
        step ``k``. Not clipped to the rotor limits: this is the plant alone.
    dt : float
        Step (s).
    initial_state : array_like, shape (n,) or (N, n)
    wind, force, torque : array_like, shape (3,) or (N, 3), optional
        Constant world wind (m/s), world force (N), body torque (N m).

    Returns
    -------
    numpy.ndarray, shape (K + 1, n) or (K + 1, N, n)
        States at ``t = 0, dt, ..., K dt``.
    """
    if not isinstance(vehicle, Quadrotor):
        raise InvalidInput(f"vehicle: expected Quadrotor, got {type(vehicle).__name__}")
    dt = check_positive("dt", dt)
    u = check_array("inputs", inputs)
    single = u.ndim == 2
    if single:
        u = u[:, None, :]
    if u.ndim != 3 or u.shape[2] != 4:
        raise InvalidInput(f"inputs: expected shape (K, 4) or (K, N, 4), got {np.shape(inputs)}")
    x0 = np.atleast_2d(check_array("initial_state", initial_state))
    if x0.shape[1] != vehicle.state_dim or x0.shape[0] not in (1, u.shape[1]):
        raise InvalidInput(f"initial_state: expected shape ({vehicle.state_dim},) or ({u.shape[1]}, {vehicle.state_dim}), got {np.shape(initial_state)}")
    n = u.shape[1]
    x0 = np.ascontiguousarray(np.broadcast_to(x0, (n, vehicle.state_dim)))
    dist = [np.ascontiguousarray(np.broadcast_to(check_array(k, np.zeros(3) if v is None else v), (n, 3)))
            for k, v in (("wind", wind), ("force", force), ("torque", torque))]
    out = np.empty((u.shape[0] + 1, n, vehicle.state_dim))
    _open_loop(x0, np.ascontiguousarray(u), vehicle.plant, *dist, vehicle.motor_dynamics, dt, out)
    return out[:, 0] if single and np.ndim(initial_state) == 1 else out

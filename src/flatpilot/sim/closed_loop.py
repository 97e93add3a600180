"""The compiled closed loop: controller -> rotor allocation -> RK4, for a batch of vehicles.

Per vehicle and step ``k`` (time ``t_k = k dt``): the controller sees the measured state (true
state plus sensor noise) and the reference at ``t_k``; its wrench is allocated to rotor thrusts
within limits (:func:`flatpilot.vehicles.mixing.allocate_one`), held over the step (with motor
dynamics: converted to commanded rotor speeds), and the plant advances one RK4 step with the
disturbances at ``t_k``. A vehicle whose command is non-finite, or whose state leaves the finite
range (``|p| > 1e6`` m, ``|v| > 1e4`` m/s, ``|w| > 1e4`` rad/s), stops there with its status; its
later rows repeat the last valid ones (never NaN).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.control.dispatch import controller_kernel
from flatpilot.sim.integrate import quad_rk4_one
from flatpilot.vehicles.mixing import allocate_one

__all__ = ["STATUS_COMPLETE", "STATUS_COLLIDED", "STATUS_DIVERGED", "STATUS_NONFINITE", "run_closed_loop"]

STATUS_COMPLETE, STATUS_COLLIDED, STATUS_DIVERGED, STATUS_NONFINITE = 0, 1, 2, 3

_A_INV, _FMIN, _FMAX, _KT = 43, 41, 42, 39


@nb.njit(cache=True, error_model="numpy")
def _row(arr, k):
    """Row ``k`` of a per-step disturbance array, or row 0 when the array is constant in time."""
    return arr[k] if arr.shape[0] > 1 else arr[0]


@nb.njit(cache=True, error_model="numpy")
def _state_ok(x):
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return False
    for i in range(3):
        if abs(x[i]) > 1e6 or abs(x[3 + i]) > 1e4 or abs(x[10 + i]) > 1e4:
            return False
    return True


@nb.njit(cache=True, error_model="numpy")
def _rotor_inputs(f, plant, motors, speed_min, speed_max, u):
    if motors:
        kt = plant[_KT]
        for i in range(4):
            u[i] = min(max(np.sqrt(max(f[i], 0.0) / kt), speed_min), speed_max)
    else:
        for i in range(4):
            u[i] = f[i]


@nb.njit(cache=True, error_model="numpy", parallel=True)
def run_closed_loop(kind, x0, refs, ref_index, gains, models, plants, wind, wind_index,
                    force, force_index, torque, torque_index, noise, noise_index,
                    motors, speed_min, speed_max, dt, steps, stride,
                    states_out, control_out, thrust_out, status, end_step, saturated_steps):
    """Run ``steps`` steps for every vehicle (in parallel over vehicles).

    ``x0`` (N, n); ``refs`` (R, steps + 1, 18) with ``ref_index`` (N,); ``gains`` (N, G);
    ``models``/``plants`` (N, PLANT_DIM); disturbances (S, steps + 1 or 1, 3 | 13) with an index
    (N,) each. Outputs, vehicle-major so each vehicle writes contiguous
    memory: ``states_out`` (N, M, n), ``control_out`` (N, M, 5), ``thrust_out`` (N, M, 4) with
    ``M = steps // stride + 1``; ``status``, ``end_step``, ``saturated_steps`` (N,).
    """
    for v in nb.prange(x0.shape[0]):
        _fly_one(v, kind, x0, refs[ref_index[v]], gains[v], models[v], plants[v], wind[wind_index[v]],
                 force[force_index[v]], torque[torque_index[v]], noise[noise_index[v]],
                 motors, speed_min, speed_max, dt, steps, stride,
                 states_out, control_out, thrust_out, status, end_step, saturated_steps)


@nb.njit(cache=True, error_model="numpy")
def _fly_one(v, kind, x0, ref_v, gains_v, model_v, plant, wind_v, force_v, torque_v, noise_v,
             motors, speed_min, speed_max, dt, steps, stride,
             states_out, control_out, thrust_out, status, end_step, saturated_steps):
    """The closed loop of vehicle ``v``; writes its column of the outputs."""
    n = x0.shape[1]
    A_inv = np.empty((4, 4))
    x = np.empty(n)
    x_next = np.empty(n)
    meas = np.empty(n)
    ctrl = np.empty(5)
    f = np.empty(4)
    u = np.empty(4)
    work = np.empty((5, n))
    for r in range(4):
        for c in range(4):
            A_inv[r, c] = plant[_A_INV + 4 * r + c]
    fmin, fmax = plant[_FMIN], plant[_FMAX]
    for i in range(n):
        x[i] = x0[v, i]
    status[v] = STATUS_COMPLETE
    end_step[v] = steps
    saturated_steps[v] = 0
    last_row = 0
    for k in range(steps + 1):
        record = k % stride == 0
        row = k // stride
        if record:
            for i in range(n):
                states_out[v, row, i] = x[i]
            last_row = row
        nk = _row(noise_v, k)
        for i in range(n):
            meas[i] = x[i] + (nk[i] if i < 13 else 0.0)
        controller_kernel(kind, meas, ref_v[k], gains_v, model_v, ctrl)
        finite = True
        for i in range(5):
            if not np.isfinite(ctrl[i]):
                finite = False
        if not finite:
            status[v] = STATUS_NONFINITE
            end_step[v] = k
            if record:  # the command that failed is not kept; the row holds the last valid one
                for i in range(5):
                    control_out[v, row, i] = control_out[v, row - 1, i] if row > 0 else 0.0
                for i in range(4):
                    thrust_out[v, row, i] = thrust_out[v, row - 1, i] if row > 0 else 0.0
            break
        if allocate_one(ctrl, A_inv, fmin, fmax, f) and k < steps:
            saturated_steps[v] += 1
        if record:
            for i in range(5):
                control_out[v, row, i] = ctrl[i]
            for i in range(4):
                thrust_out[v, row, i] = f[i]
        if k == steps:
            break
        _rotor_inputs(f, plant, motors, speed_min, speed_max, u)
        quad_rk4_one(x, u, plant, _row(wind_v, k), _row(force_v, k), _row(torque_v, k), motors, dt, x_next, work)
        if not _state_ok(x_next):
            status[v] = STATUS_DIVERGED
            end_step[v] = k
            break
        for i in range(n):
            x[i] = x_next[i]
    for row in range(last_row + 1, states_out.shape[1]):
        for i in range(n):
            states_out[v, row, i] = states_out[v, last_row, i]
        for i in range(5):
            control_out[v, row, i] = control_out[v, last_row, i]
        for i in range(4):
            thrust_out[v, row, i] = thrust_out[v, last_row, i]

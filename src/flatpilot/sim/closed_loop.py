"""The compiled closed loop: plant -> estimator -> controller -> actuation -> RK4, for a batch.

One loop serves every registered (plant, estimator, controller) combination: the three kinds'
keys are integer literals (:mod:`flatpilot.sim.kinds`, :mod:`flatpilot.control.dispatch`), so
numba compiles (and caches on disk) one specialization per combination, with no run-time branch.

Per vehicle and step ``k`` (time ``t_k = k dt``):

1. the state is recorded and the guards checked (:mod:`flatpilot.sim.guards`: ground plane,
   tracking limit, world);
2. the estimator turns the true state and the sampled sensor noise into the state the controller
   sees;
3. the controller writes its command row ``[F, Mx, My, Mz, Psi]`` for the reference at ``t_k``;
4. the plant's actuation allocates it within limits (held over the step) and the plant advances
   one step with the disturbances at ``t_k``.

A vehicle stops with its status when a guard trips (at ``t_k``), its command is non-finite, or its
next state leaves the finite range (``DIVERGED``: the last valid state is kept); its later rows
repeat the last recorded ones (never NaN).

Array arguments (N vehicles, n state entries, ``M = steps // stride + 1`` recorded rows):
``x0 (N, n)``; ``refs (R, steps + 1, D)`` with ``ref_index (N,)`` (``D`` the controller kind's
reference width: 18 for the flat reference); ``gains (N, G)``;
``models (N, P)``; ``ctrl_memory (N, W)`` the controller kind's memory (updated in place);
``plants (N, Q)``; ``actuators (N, R, C)``; ``est_params (N, E)``, ``est_memory (N, W)`` (updated in
place); disturbances ``(S, steps + 1 or 1, 3 | 13)`` each with an index ``(N,)`` (force: the plant
kind's ``force_dim``); ``limits (N, 3 + K)`` ``[floor z, tracking limit, body radius]`` then the
plant kind's guard row (its ``collides`` reads it); the packed world (:func:`flatpilot.sim.guards.pack_world`).
Outputs, vehicle-major so each vehicle writes its own memory: ``states_out (N, M, n)``,
``control_out (N, M, 5)``, ``applied_out (N, M, A)``, ``estimates_out (N, M or 1, m)`` (recorded
only when it has ``M`` rows), ``status``, ``end_step``, ``saturated_steps`` ``(N,)``,
``end_kinematics (N, 6)`` position and velocity at the end.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numba as nb
import numpy as np
from numba import literally

from flatpilot.control.dispatch import call_controller, specialized_entry
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.sim.kinds import (call_actuate, call_collides, call_estimate, call_free_distance, call_kinematics,
                                 call_state_ok, call_step)
from flatpilot.sim.result import ExitStatus

__all__ = ["run_closed_loop", "fly_batch", "before_control_batch", "after_control_batch"]

_COMPLETE, _COLLIDED, _DIVERGED = int(ExitStatus.COMPLETE), int(ExitStatus.COLLIDED), int(ExitStatus.DIVERGED)
_NONFINITE, _CRASHED, _LOST = int(ExitStatus.NONFINITE_COMMAND), int(ExitStatus.CRASHED), int(ExitStatus.LOST_TRACK)
_GOING = -1


@nb.njit(cache=True, error_model="numpy", inline="always")
def _row(arr, k):
    """Row ``k`` of a per-step disturbance array, or row 0 when the array is constant in time."""
    return arr[k] if arr.shape[0] > 1 else arr[0]


@nb.njit(cache=True, error_model="numpy", inline="always")
def _guard(plant_key, x, ref, limits, boxes, planes, faces, hulls, bounds, free):
    """The status a guard gives the state ``x`` against the reference row, or ``_GOING``.

    ``free (4,)`` is the vehicle's world-guard memory: a point and the distance the tracked point
    may move from it with no body touching (the plant kind's ``free_distance``; negative: none).
    Inside that ball the world check is skipped, exactly: the skipped checks would all be free.
    """
    px, py, pz, _, _, _ = call_kinematics(plant_key, x)
    if pz < limits[0]:
        return _CRASHED
    ex, ey, ez = px - ref[0], py - ref[1], pz - ref[2]
    if ex * ex + ey * ey + ez * ez > limits[1] * limits[1]:
        return _LOST
    dx, dy, dz = px - free[0], py - free[1], pz - free[2]
    if free[3] > 0.0 and dx * dx + dy * dy + dz * dz < free[3] * free[3]:
        return _GOING
    if call_collides(plant_key, x, limits, boxes, planes, faces, hulls, bounds):
        return _COLLIDED
    free[0], free[1], free[2] = px, py, pz
    free[3] = call_free_distance(plant_key, x, limits, boxes, planes, faces, hulls, bounds)
    return _GOING


@nb.njit(cache=True, error_model="numpy", inline="always")
def _keep_previous(v, row, control_out, applied_out):
    """The row of a step whose command is not kept holds the last valid command."""
    for i in range(control_out.shape[2]):
        control_out[v, row, i] = control_out[v, row - 1, i] if row > 0 else 0.0
    for i in range(applied_out.shape[2]):
        applied_out[v, row, i] = applied_out[v, row - 1, i] if row > 0 else 0.0


@nb.njit(cache=True, error_model="numpy", inline="always")
def _before_control(plant_key, estimator_key, v, k, x, ref, limits, world_boxes, world_planes, world_faces,
                    world_hulls, world_bounds, est_params, est_memory, inputs, noise_row, dt, stride,
                    states_out, control_out, applied_out, estimates_out, status, end_step, meas, free):
    """Steps 1-2 of the module docstring for vehicle ``v``; False when it stopped (``free``: :func:`_guard`)."""
    record = k % stride == 0
    row = k // stride
    if record:
        for i in range(x.shape[0]):
            states_out[v, row, i] = x[i]
    code = _guard(plant_key, x, ref, limits, world_boxes, world_planes, world_faces, world_hulls, world_bounds, free)
    if code != _GOING:
        status[v] = code
        end_step[v] = k
        if record:
            _keep_previous(v, row, control_out, applied_out)
        return False
    call_estimate(estimator_key, k, dt, x, noise_row, est_params, est_memory, inputs, meas)
    if record and estimates_out.shape[1] == states_out.shape[1]:
        for i in range(meas.shape[0]):
            estimates_out[v, row, i] = meas[i]
    return True


@nb.njit(cache=True, error_model="numpy", inline="always")
def _after_control(plant_key, v, k, x, ctrl, plant, actuator, inputs, applied, wind_row, force_row, torque_row, dt,
                   steps, stride, control_out, applied_out, status, end_step, saturated_steps, x_next, work):
    """Steps 3-4 for vehicle ``v`` given its command ``ctrl``; False when it stopped or finished.

    On success ``x`` holds the next state.
    """
    record = k % stride == 0
    row = k // stride
    for i in range(ctrl.shape[0]):
        if not np.isfinite(ctrl[i]):
            status[v] = _NONFINITE
            end_step[v] = k
            if record:
                _keep_previous(v, row, control_out, applied_out)
            return False
    if call_actuate(plant_key, ctrl, plant, actuator, inputs, applied) and k < steps:
        saturated_steps[v] += 1
    if record:
        for i in range(ctrl.shape[0]):
            control_out[v, row, i] = ctrl[i]
        for i in range(applied.shape[0]):
            applied_out[v, row, i] = applied[i]
    if k == steps:
        return False
    call_step(plant_key, x, inputs, plant, wind_row, force_row, torque_row, dt, x_next, work)
    if not call_state_ok(plant_key, x_next):
        status[v] = _DIVERGED
        end_step[v] = k
        return False
    for i in range(x.shape[0]):
        x[i] = x_next[i]
    return True


@nb.njit(cache=True, error_model="numpy", inline="always")
def _finish(plant_key, v, x, stride, states_out, control_out, applied_out, estimates_out, end_step,
            end_kinematics):
    """Repeat the last recorded row to the end; the end kinematics from the last valid state."""
    last = end_step[v] // stride
    for row in range(last + 1, states_out.shape[1]):
        for i in range(states_out.shape[2]):
            states_out[v, row, i] = states_out[v, last, i]
        for i in range(control_out.shape[2]):
            control_out[v, row, i] = control_out[v, last, i]
        for i in range(applied_out.shape[2]):
            applied_out[v, row, i] = applied_out[v, last, i]
        if estimates_out.shape[1] == states_out.shape[1]:
            for i in range(estimates_out.shape[2]):
                estimates_out[v, row, i] = estimates_out[v, last, i]
    kin = call_kinematics(plant_key, x)
    for i in range(6):
        end_kinematics[v, i] = kin[i]


@nb.njit(cache=True, error_model="numpy", inline="always")
def _start(v, x0, inputs, status, end_step, saturated_steps, steps, x):
    for i in range(x.shape[0]):
        x[i] = x0[v, i]
    for i in range(inputs.shape[0]):
        inputs[i] = 0.0
    status[v] = _COMPLETE
    end_step[v] = steps
    saturated_steps[v] = 0


def fly_batch(keys, n, *args):
    """Run :func:`run_closed_loop` for vehicles ``0..n-1`` on numba's thread count, in chunks of vehicles.

    One serial, GIL-free specialization serves every batch size (a ``prange`` loop would compile a
    second, parallel body: seconds of every first run); threads take chunks of vehicles, each
    vehicle writing only its own rows.

    Parameters
    ----------
    keys : tuple of int
        The (plant, estimator, controller) kind keys.
    n : int
        Number of vehicles.
    *args
        The arguments of :func:`run_closed_loop` after ``first, last`` (module docstring).
    """
    entry = specialized_entry(run_closed_loop, keys, 0, n, *args)
    workers = min(nb.get_num_threads(), n) if n > 1 else 1
    if workers <= 1:
        entry(*keys, 0, n, *args)
        return
    bounds = np.linspace(0, n, min(n, _CHUNKS_PER_THREAD * workers) + 1).astype(np.int64)
    chunks = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
    list(_pool(workers).map(lambda chunk: entry(*keys, chunk[0], chunk[1], *args), chunks))


#: Chunks of vehicles per thread: vehicles that stop early leave a thread idle less often.
_CHUNKS_PER_THREAD = 4
_POOLS: dict = {}


def _pool(workers):
    """A process-wide thread pool of ``workers`` threads (created once per size)."""
    pool = _POOLS.get(workers)
    if pool is None:
        pool = _POOLS[workers] = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="flatpilot-loop")
    return pool


@nb.njit(cache=True, error_model="numpy", nogil=True)
def run_closed_loop(plant_key, estimator_key, controller_key, first, last, x0, refs, ref_index, gains, models,
                    ctrl_memory, plants, actuators, est_params, est_memory, wind, wind_index, force, force_index, torque,
                    torque_index, noise, noise_index, limits, world_boxes, world_planes, world_faces, world_hulls,
                    world_bounds, dt, steps, stride, states_out, control_out, applied_out, estimates_out,
                    status, end_step, saturated_steps, end_kinematics):
    """Run ``steps`` steps for vehicles ``first .. last - 1`` (shapes in the module docstring), without the GIL."""
    literally(plant_key)
    literally(estimator_key)
    literally(controller_key)
    n = x0.shape[1]
    x = np.empty(n)
    x_next = np.empty(n)
    meas = np.empty(estimates_out.shape[2])
    ctrl = np.empty(control_out.shape[2])
    applied = np.empty(applied_out.shape[2])
    inputs = np.empty(applied_out.shape[2])
    work = np.empty((5, n))
    free = np.empty(4)
    for v in range(first, last):
        _fly_one(plant_key, estimator_key, controller_key, v, x0, refs[ref_index[v]], gains[v], models[v],
                 ctrl_memory[v], plants[v], actuators[v], est_params[v], est_memory[v], wind[wind_index[v]],
                 force[force_index[v]], torque[torque_index[v]],
                 noise[noise_index[v]], limits[v], world_boxes, world_planes, world_faces, world_hulls,
                 world_bounds, dt, steps, stride, states_out, control_out, applied_out, estimates_out,
                 status, end_step, saturated_steps, end_kinematics, x, x_next, meas, ctrl, applied, inputs, work, free)


@nb.njit(**LOOP_KERNEL)
def _fly_one(plant_key, estimator_key, controller_key, v, x0, ref_v, gains_v, model_v, ctrl_memory_v, plant, actuator,
             est_params_v, est_memory_v, wind_v, force_v, torque_v, noise_v, limits_v, world_boxes, world_planes,
             world_faces, world_hulls, world_bounds, dt, steps, stride, states_out, control_out, applied_out,
             estimates_out, status, end_step, saturated_steps, end_kinematics, x, x_next, meas, ctrl, applied, inputs,
             work, free):
    """The closed loop of vehicle ``v``; writes its rows of the outputs.

    The last eight arguments are scratch rows (state, next state, estimate, command, applied and
    plant inputs, RK4 stages ``(5, n)``, guard memory ``(4,)``) allocated by the caller: this
    function, like every kernel it calls (:data:`flatpilot.kernels.LOOP_KERNEL`), is compiled
    without numba's reference counting, which would otherwise cost an atomic increment and
    decrement of every array argument of every kernel call (about 300 per step, 40 % of the
    loop's time). Nothing in the loop may allocate.
    """
    free[:] = -1.0
    _start(v, x0, inputs, status, end_step, saturated_steps, steps, x)
    for k in range(steps + 1):
        if not _before_control(plant_key, estimator_key, v, k, x, ref_v[k], limits_v, world_boxes, world_planes,
                               world_faces, world_hulls, world_bounds, est_params_v, est_memory_v, inputs,
                               _row(noise_v, k), dt, stride, states_out, control_out, applied_out, estimates_out,
                               status, end_step, meas, free):
            break
        call_controller(controller_key, meas, ref_v[k], gains_v, model_v, ctrl_memory_v, dt, ctrl)
        if not _after_control(plant_key, v, k, x, ctrl, plant, actuator, inputs, applied, _row(wind_v, k), _row(force_v, k),
                              _row(torque_v, k), dt, steps, stride, control_out, applied_out, status, end_step,
                              saturated_steps, x_next, work):
            break
    _finish(plant_key, v, x, stride, states_out, control_out, applied_out, estimates_out, end_step, end_kinematics)


# ---- the slower path for a controller written in Python: the same steps, one batch call each -----

@nb.njit(cache=True, error_model="numpy")
def start_batch(x0, inputs, status, end_step, saturated_steps, steps, x):
    """Initialize every vehicle's state ``x (N, n)`` and inputs ``(N, U)`` for the Python path."""
    for v in range(x0.shape[0]):
        _start(v, x0, inputs[v], status, end_step, saturated_steps, steps, x[v])


@nb.njit(cache=True, error_model="numpy")
def before_control_batch(plant_key, estimator_key, k, active, x, refs, ref_index, limits, world_boxes,
                         world_planes, world_faces, world_hulls, world_bounds, est_params, est_memory, inputs,
                         noise, noise_index, dt, stride, states_out, control_out, applied_out, estimates_out,
                         status, end_step, meas, free):
    """Steps 1-2 for every vehicle still ``active`` (N,) bool (cleared when one stops); ``meas (N, m)``.

    ``free (N, 4)`` holds each vehicle's world-guard memory between steps (``-1`` at the start).
    """
    literally(plant_key)
    literally(estimator_key)
    for v in range(x.shape[0]):
        if active[v]:
            active[v] = _before_control(plant_key, estimator_key, v, k, x[v], refs[ref_index[v], k], limits[v],
                                        world_boxes, world_planes, world_faces, world_hulls, world_bounds,
                                        est_params[v], est_memory[v], inputs[v], _row(noise[noise_index[v]], k),
                                        dt, stride, states_out, control_out, applied_out, estimates_out, status,
                                        end_step, meas[v], free[v])


@nb.njit(cache=True, error_model="numpy")
def after_control_batch(plant_key, k, active, x, ctrl, plants, actuators, inputs, applied, wind, wind_index, force,
                        force_index, torque, torque_index, dt, steps, stride, control_out, applied_out, status,
                        end_step, saturated_steps):
    """Steps 3-4 for every ``active`` vehicle given the commands ``ctrl (N, 5)``."""
    literally(plant_key)
    n = x.shape[1]
    x_next = np.empty(n)
    work = np.empty((5, n))
    for v in range(x.shape[0]):
        if active[v]:
            active[v] = _after_control(plant_key, v, k, x[v], ctrl[v], plants[v], actuators[v], inputs[v], applied[v],
                                       _row(wind[wind_index[v]], k), _row(force[force_index[v]], k),
                                       _row(torque[torque_index[v]], k), dt, steps, stride, control_out,
                                       applied_out, status, end_step, saturated_steps, x_next, work)


@nb.njit(cache=True, error_model="numpy")
def finish_batch(plant_key, x, stride, states_out, control_out, applied_out, estimates_out, end_step,
                 end_kinematics):
    """Fill every vehicle's tail rows and end kinematics after the Python path's last step."""
    literally(plant_key)
    for v in range(x.shape[0]):
        _finish(plant_key, v, x[v], stride, states_out, control_out, applied_out, estimates_out, end_step,
                end_kinematics)

"""The quadrotor with a cable-suspended load as a plant of the closed loop.

Two plant kinds share these kernels (registered in :mod:`flatpilot.sim.kinds`): ``payload``
(rotor thrusts held over the step) and ``payload_motors`` (first-order motor dynamics: the
allocated thrusts become commanded rotor speeds ``sqrt(f / k_thrust)`` clipped to the speed
limits). The model and its hybrid step are :mod:`flatpilot.vehicles.payload`.

- Plant row (``LOOP_PAYLOAD_PLANT_DIM``): the packed payload plant, then the actuation constants
  (``LOOP_THRUST_MIN ... LOOP_SPEED_MAX`` in :mod:`flatpilot.vehicles.payload`).
- Tracked point (:func:`kinematics`, the ground and tracking guards, ``end_position``): the load.
  The reference rows are the payload controllers' control rows ``(37,)``, whose first three
  entries are the load's reference position.
- External force row ``(6,)``: the world force on the quadrotor (N), then on the load (N).
  Wind acts on both bodies: the quadrotor's linear body-frame drag (the preset's
  ``drag_coefficients``, N s/m) and the load's isotropic drag ``load_drag`` (N s/m), each on its
  own airspeed.
- Collision (:func:`collides`, only with a world): the quadrotor's sphere (radius the loop's body
  radius, 1.5 arm lengths), the load's sphere (``load_radius``) and the cable segment from the
  quadrotor's centre to the load's (radius 0; exact for boxes and polytopes by clipping). A
  slack cable is judged by that chord.

Kernel signatures (the plant contract of ``docs/develop.md``)::

    actuate(command (5,), plant (Q,), actuator (4, 4), inputs (4,), applied (4,)) -> saturated (bool)
    step(x (n,), inputs (4,), plant (Q,), wind (3,), force (6,), torque (3,), dt, out (n,), work (5, n))
    state_ok(x (n,)) -> bool
    kinematics(x (n,)) -> (px, py, pz, vx, vy, vz)
    collides(x (n,), limits (5,), boxes, planes, faces, hulls, bounds) -> bool

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad
>>> pair = SuspendedLoad(PayloadParams(preset("hector"), load_mass=0.3, cable_length=1.0))
>>> row, A_inv = plant_row(pair), actuator_matrix(pair)
>>> f, u = np.empty(4), np.empty(4)
>>> bool(actuate_thrusts(np.array([pair.params.weight, 0, 0, 0, 0.0]), row, A_inv, u, f))
False
>>> bool(np.allclose(f, pair.params.hover_thrust))
True
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.kernels import LOOP_KERNEL
from flatpilot.sim.guards import touches
from flatpilot.vehicles.layout import PLANT_MIXING_INV
from flatpilot.vehicles.mixing import allocate_one, allocate_to_speeds
from flatpilot.vehicles.payload import (
    GUARD_CABLE_LENGTH, GUARD_LOAD_RADIUS, LOOP_K_THRUST, LOOP_PAYLOAD_PLANT_DIM, LOOP_SPEED_MAX, LOOP_SPEED_MIN,
    LOOP_THRUST_MAX, LOOP_THRUST_MIN, PAYLOAD_PLANT_DIM, TAUT_TOL, derivative_kernel, step_kernel,
)

__all__ = ["plant_row", "actuator_matrix", "guard_row", "body_radius", "actuate_thrusts", "actuate_speeds",
           "step_thrusts", "step_speeds", "state_ok", "kinematics", "collides", "segment_touches",
           "tension_history", "FORCE_DIM", "MAX_POSITION", "MAX_SPEED", "MAX_BODY_RATE"]

#: Width of the external-force row: force on the quadrotor, then on the load (N, world).
FORCE_DIM = 6
#: The finite range of the state (m, m/s, rad/s): beyond it a flight has ``DIVERGED``.
MAX_POSITION, MAX_SPEED, MAX_BODY_RATE = 1e6, 1e4, 1e4


def plant_row(vehicle, speed_limits: bool = True) -> np.ndarray:
    """The loop's plant row of a :class:`~flatpilot.vehicles.payload.SuspendedLoad`, shape (LOOP_PAYLOAD_PLANT_DIM,).

    Parameters
    ----------
    vehicle : SuspendedLoad
    speed_limits : bool, optional
        Clip commanded rotor speeds to the preset's limits (default); without, to ``[0, inf)``.
    """
    quad = vehicle.params.quad
    row = np.zeros(LOOP_PAYLOAD_PLANT_DIM)
    row[:PAYLOAD_PLANT_DIM] = vehicle.plant
    row[LOOP_THRUST_MIN], row[LOOP_THRUST_MAX] = quad.rotor_thrust_min, quad.rotor_thrust_max
    row[LOOP_K_THRUST] = quad.k_thrust or 1.0
    row[LOOP_SPEED_MIN] = (quad.rotor_speed_min or 0.0) if speed_limits else 0.0
    row[LOOP_SPEED_MAX] = (quad.rotor_speed_max or np.inf) if speed_limits else np.inf
    return row


def actuator_matrix(vehicle) -> np.ndarray:
    """The quadrotor's inverse mixing matrix, shape (4, 4).

    Parameters
    ----------
    vehicle : SuspendedLoad
    """
    return vehicle.plant[PLANT_MIXING_INV:PLANT_MIXING_INV + 16].reshape(4, 4).copy()


def guard_row(vehicle) -> np.ndarray:
    """The guard constants after the loop's three: ``[cable length, load radius]`` (m).

    Parameters
    ----------
    vehicle : SuspendedLoad
    """
    return np.array([vehicle.params.cable_length, vehicle.params.load_radius])


def body_radius(vehicle) -> float:
    """Radius (m) of the quadrotor's sphere: 1.5 arm lengths, as the quadrotor plant's.

    Parameters
    ----------
    vehicle : SuspendedLoad
    """
    return 1.5 * vehicle.params.quad.arm_length


@nb.njit(**LOOP_KERNEL)
def actuate_thrusts(command, plant, A_inv, inputs, applied):
    """Allocate the wrench; the inputs are the rotor thrusts themselves (N)."""
    saturated = allocate_one(command, A_inv, plant[LOOP_THRUST_MIN], plant[LOOP_THRUST_MAX], applied)
    for i in range(4):
        inputs[i] = applied[i]
    return saturated


@nb.njit(**LOOP_KERNEL)
def actuate_speeds(command, plant, A_inv, inputs, applied):
    """Allocate the wrench; the inputs are commanded rotor speeds (rad/s) within the speed limits."""
    return allocate_to_speeds(command, A_inv, plant[LOOP_THRUST_MIN], plant[LOOP_THRUST_MAX], plant[LOOP_K_THRUST],
                              plant[LOOP_SPEED_MIN], plant[LOOP_SPEED_MAX], inputs, applied)


@nb.njit(**LOOP_KERNEL)
def step_thrusts(x, inputs, plant, wind, force, torque, dt, out, work):
    """One hybrid RK4 step with rotor thrusts held (``force`` (6,): quadrotor, load)."""
    step_kernel(x, inputs, plant, wind, force[0:3], torque, force[3:6], False, dt, work, out)


@nb.njit(**LOOP_KERNEL)
def step_speeds(x, inputs, plant, wind, force, torque, dt, out, work):
    """One hybrid RK4 step with first-order motor dynamics toward the commanded speeds."""
    step_kernel(x, inputs, plant, wind, force[0:3], torque, force[3:6], True, dt, work, out)


@nb.njit(**LOOP_KERNEL)
def state_ok(x):
    """Whether ``x`` is finite and within the finite range (module constants)."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return False
    for i in range(3):
        if abs(x[i]) > MAX_POSITION or abs(x[3 + i]) > MAX_SPEED or abs(x[16 + i]) > MAX_BODY_RATE:
            return False
    return True


@nb.njit(**LOOP_KERNEL)
def kinematics(x):
    """Position (m) and velocity (m/s) of the load, world frame."""
    return x[0], x[1], x[2], x[3], x[4], x[5]


@nb.njit(**LOOP_KERNEL)
def _clip(num, den, enter, leave):
    """Cyrus-Beck update of ``[enter, leave]`` by the half-line condition ``den s <= num``."""
    if den == 0.0:
        return (enter, leave) if num >= 0.0 else (1.0, 0.0)
    if den < 0.0:
        return max(enter, num / den), leave
    return enter, min(leave, num / den)


@nb.njit(**LOOP_KERNEL)
def segment_touches(ax, ay, az, bx, by, bz, boxes, planes, faces, hulls):
    """Whether the segment ``a -> b`` (m) meets a box or a polytope of the packed world (touching counts).

    Exact: a box or a polytope is the intersection of half-spaces, and the segment meets it iff
    the parameter interval clipped by every half-space is not empty.
    """
    d = (bx - ax, by - ay, bz - az)
    a = (ax, ay, az)
    for k in range(boxes.shape[0]):
        enter, leave = 0.0, 1.0
        for i in range(3):
            enter, leave = _clip(a[i] - boxes[k, i], -d[i], enter, leave)      # x_i >= lower_i
            enter, leave = _clip(boxes[k, 3 + i] - a[i], d[i], enter, leave)   # x_i <= upper_i
        if enter <= leave:
            return True
    for j in range(hulls.shape[0]):
        enter, leave = 0.0, 1.0
        for h in range(faces[j], faces[j + 1]):
            n0, n1, n2 = planes[h, 0], planes[h, 1], planes[h, 2]
            enter, leave = _clip(planes[h, 3] - (n0 * ax + n1 * ay + n2 * az), n0 * d[0] + n1 * d[1] + n2 * d[2],
                                 enter, leave)
            if enter > leave:
                break
        if enter <= leave:
            return True
    return False


@nb.njit(**LOOP_KERNEL)
def collides(x, limits, boxes, planes, faces, hulls, bounds):
    """Whether the quadrotor's sphere, the load's sphere or the cable touches the packed world.

    ``limits`` is the loop's guard row ``[floor, tracking limit, quadrotor radius, cable length,
    load radius]``.
    """
    L = limits[GUARD_CABLE_LENGTH]
    qx, qy, qz = x[0] - L * x[6], x[1] - L * x[7], x[2] - L * x[8]
    if touches(qx, qy, qz, limits[2], boxes, planes, faces, hulls, bounds):
        return True
    if touches(x[0], x[1], x[2], limits[GUARD_LOAD_RADIUS], boxes, planes, faces, hulls, bounds):
        return True
    return segment_touches(qx, qy, qz, x[0], x[1], x[2], boxes, planes, faces, hulls)


@nb.njit(cache=True, error_model="numpy")
def tension_history(states, applied, plant, wind, force, motors, out):
    """Cable tension (N, 0 when slack) at each recorded state, as the hybrid step judges it.

    ``states (K, n)``, the applied rotor thrusts ``applied (K, 4)``, the wind ``(3,)`` and the
    force row ``(6,)`` held over the flight; ``out (K,)``. The tension is the taut equations'
    when ``|q| >= 1 - TAUT_TOL`` and it is not negative (:func:`flatpilot.vehicles.payload.step_kernel`).
    It does not depend on the body torque.
    """
    n = states.shape[1]
    deriv = np.empty(n)
    zero = np.zeros(3)
    for k in range(states.shape[0]):
        x = states[k]
        out[k] = 0.0
        if x[6] * x[6] + x[7] * x[7] + x[8] * x[8] >= 1.0 - TAUT_TOL:
            T = derivative_kernel(x, applied[k], plant, wind, force[0:3], zero, force[3:6], motors, True, deriv)
            out[k] = T if T >= 0.0 else 0.0

"""The 3-D quadrotor as a plant of the closed loop: its actuation, step, range check and kinematics.

The plant row is :func:`flatpilot.vehicles.quadrotor.pack_plant` with the rotor speed limits
appended (``LOOP_SPEED_MIN``, ``LOOP_SPEED_MAX`` in :mod:`flatpilot.vehicles.layout`). Two kinds
share these kernels: ``quadrotor`` (rotor thrusts held over the step) and ``quadrotor_motors``
(first-order motor dynamics: the allocated thrusts become commanded rotor speeds
``sqrt(f / k_thrust)`` clipped to the speed limits).

Kernel signatures (the plant contract of ``docs/develop.md``)::

    actuate(command (5,), plant (Q,), actuator (4, 4), inputs (4,), applied (4,)) -> saturated (bool)
    step(x (n,), inputs (4,), plant (Q,), wind (3,), force (3,), torque (3,), dt, out (n,), work (5, n))
    state_ok(x (n,)) -> bool
    kinematics(x (n,)) -> (px, py, pz, vx, vy, vz)

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import Quadrotor, preset
>>> quad = Quadrotor(preset("crazyflie"))
>>> row, A_inv = plant_row(quad), actuator_matrix(quad)
>>> f, u = np.empty(4), np.empty(4)
>>> bool(actuate_thrusts(np.array([quad.params.weight, 0, 0, 0, 0.0]), row, A_inv, u, f)), np.allclose(f, quad.params.hover_thrust)
(False, True)
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.kernels import LOOP_KERNEL
from flatpilot.sim.integrate import quad_rk4_one
from flatpilot.vehicles.layout import (
    LOOP_PLANT_DIM, LOOP_SPEED_MAX, LOOP_SPEED_MIN, PLANT_DIM, PLANT_K_THRUST, PLANT_MIXING_INV,
    PLANT_THRUST_MAX, PLANT_THRUST_MIN,
)
from flatpilot.vehicles.mixing import allocate_one, allocate_to_speeds

__all__ = ["plant_row", "actuator_matrix", "actuate_thrusts", "actuate_speeds", "step_thrusts", "step_speeds", "state_ok",
           "kinematics", "MAX_POSITION", "MAX_SPEED", "MAX_BODY_RATE"]

#: The finite range of the state (m, m/s, rad/s): beyond it a flight has ``DIVERGED``.
MAX_POSITION, MAX_SPEED, MAX_BODY_RATE = 1e6, 1e4, 1e4


def plant_row(vehicle) -> np.ndarray:
    """The loop's plant row of a :class:`~flatpilot.vehicles.Quadrotor`, shape (LOOP_PLANT_DIM,).

    Parameters
    ----------
    vehicle : Quadrotor
    """
    row = np.zeros(LOOP_PLANT_DIM)
    row[:PLANT_DIM] = vehicle.plant
    row[LOOP_SPEED_MIN] = vehicle.params.rotor_speed_min or 0.0
    row[LOOP_SPEED_MAX] = vehicle.params.rotor_speed_max or 0.0
    return row


def actuator_matrix(vehicle) -> np.ndarray:
    """The inverse mixing matrix of the plant row (``PLANT_MIXING_INV``), shape (4, 4).

    Parameters
    ----------
    vehicle : Quadrotor
    """
    return vehicle.plant[PLANT_MIXING_INV:PLANT_MIXING_INV + 16].reshape(4, 4).copy()


@nb.njit(**LOOP_KERNEL)
def actuate_thrusts(command, plant, A_inv, inputs, applied):
    """Allocate the wrench; the inputs are the rotor thrusts themselves (N)."""
    saturated = allocate_one(command, A_inv, plant[PLANT_THRUST_MIN], plant[PLANT_THRUST_MAX], applied)
    for i in range(4):
        inputs[i] = applied[i]
    return saturated


@nb.njit(**LOOP_KERNEL)
def actuate_speeds(command, plant, A_inv, inputs, applied):
    """Allocate the wrench; the inputs are commanded rotor speeds (rad/s) within the speed limits."""
    return allocate_to_speeds(command, A_inv, plant[PLANT_THRUST_MIN], plant[PLANT_THRUST_MAX], plant[PLANT_K_THRUST],
                              plant[LOOP_SPEED_MIN], plant[LOOP_SPEED_MAX], inputs, applied)


@nb.njit(**LOOP_KERNEL)
def step_thrusts(x, inputs, plant, wind, force, torque, dt, out, work):
    """One RK4 step with rotor thrusts held."""
    quad_rk4_one(x, inputs, plant, wind, force, torque, False, dt, out, work)


@nb.njit(**LOOP_KERNEL)
def step_speeds(x, inputs, plant, wind, force, torque, dt, out, work):
    """One RK4 step with first-order motor dynamics toward the commanded speeds."""
    quad_rk4_one(x, inputs, plant, wind, force, torque, True, dt, out, work)


@nb.njit(**LOOP_KERNEL)
def state_ok(x):
    """Whether ``x`` is finite and within the finite range (module constants)."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return False
    for i in range(3):
        if abs(x[i]) > MAX_POSITION or abs(x[3 + i]) > MAX_SPEED or abs(x[10 + i]) > MAX_BODY_RATE:
            return False
    return True


@nb.njit(**LOOP_KERNEL)
def kinematics(x):
    """Position (m) and velocity (m/s) of the body centre, world frame."""
    return x[0], x[1], x[2], x[3], x[4], x[5]

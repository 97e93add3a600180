"""Vector layouts shared by models, controllers, trajectories and the simulator, documented once.

3-D quadrotor state, shape ``(13,)`` (or ``(N, 13)`` with a leading batch axis), SI units, world
frame z up, attitude scalar-last quaternion of the body-to-world rotation::

    [x, y, z,  vx, vy, vz,  qx, qy, qz, qw,  p, q, r]
     position   velocity     quaternion      body rates w_B (rad/s, body frame)
     (m, world) (m/s, world)

With first-order motor dynamics on, four rotor speeds (rad/s) follow: ``(17,)``.

Flat reference, shape ``(18,)`` (or ``(K, 18)``), the flat outputs and their derivatives::

    [x(3), x_dot(3), x_ddot(3), x_dddot(3), x_ddddot(3), yaw, yaw_dot, yaw_ddot]

The names follow RotorPy's ``flat_output`` keys so its users feel at home
(:data:`FLAT_FIELDS`). Control wrench, shape ``(4,)``: ``[F, Mx, My, Mz]`` — total thrust (N) along
body z and body-frame moments (N m).

Controller output row, shape ``(5,)``: the wrench and the attitude error function ``Psi``
(``CONTROL_WRENCH``, ``CONTROL_PSI``, ``CONTROL_OUT_DIM``).

Packed quadrotor plant vector, shape ``(PLANT_DIM,)``, the parameters compiled kernels read
(:func:`flatpilot.vehicles.quadrotor.pack_plant`); each name is the offset of its block::

    PLANT_MASS (1)  PLANT_GRAVITY (1)  PLANT_INERTIA (9, row-major)  PLANT_INERTIA_INV (9)
    PLANT_MIXING (16, row-major A)  PLANT_DRAG (3, body-frame linear drag)  PLANT_K_THRUST (1)
    PLANT_MOTOR_TAU (1)  PLANT_THRUST_MIN (1)  PLANT_THRUST_MAX (1)  PLANT_MIXING_INV (16)

The simulator's quadrotor plant row appends the rotor speed limits (rad/s) to it:
``LOOP_SPEED_MIN``, ``LOOP_SPEED_MAX``, ``LOOP_PLANT_DIM`` wide.
"""

from __future__ import annotations

__all__ = [
    "POS", "VEL", "QUAT", "OMEGA", "ROTOR_SPEEDS", "STATE_DIM", "STATE_DIM_WITH_MOTORS",
    "FLAT_POS", "FLAT_VEL", "FLAT_ACC", "FLAT_JERK", "FLAT_SNAP", "FLAT_YAW", "FLAT_YAW_RATE",
    "FLAT_YAW_ACC", "FLAT_DIM", "FLAT_FIELDS", "CONTROL_WRENCH", "CONTROL_PSI", "CONTROL_OUT_DIM",
    "PLANT_MASS", "PLANT_GRAVITY", "PLANT_INERTIA", "PLANT_INERTIA_INV", "PLANT_MIXING", "PLANT_DRAG",
    "PLANT_K_THRUST", "PLANT_MOTOR_TAU", "PLANT_THRUST_MIN", "PLANT_THRUST_MAX", "PLANT_MIXING_INV",
    "PLANT_DIM", "LOOP_SPEED_MIN", "LOOP_SPEED_MAX", "LOOP_PLANT_DIM",
]

POS = slice(0, 3)
VEL = slice(3, 6)
QUAT = slice(6, 10)
OMEGA = slice(10, 13)
ROTOR_SPEEDS = slice(13, 17)
STATE_DIM = 13
STATE_DIM_WITH_MOTORS = 17

FLAT_POS = slice(0, 3)
FLAT_VEL = slice(3, 6)
FLAT_ACC = slice(6, 9)
FLAT_JERK = slice(9, 12)
FLAT_SNAP = slice(12, 15)
FLAT_YAW = 15
FLAT_YAW_RATE = 16
FLAT_YAW_ACC = 17
FLAT_DIM = 18

#: RotorPy-compatible names of the flat-output fields, with their slices in the flat vector.
FLAT_FIELDS = {
    "x": FLAT_POS,
    "x_dot": FLAT_VEL,
    "x_ddot": FLAT_ACC,
    "x_dddot": FLAT_JERK,
    "x_ddddot": FLAT_SNAP,
    "yaw": FLAT_YAW,
    "yaw_dot": FLAT_YAW_RATE,
    "yaw_ddot": FLAT_YAW_ACC,
}

CONTROL_WRENCH = slice(0, 4)
CONTROL_PSI = 4
CONTROL_OUT_DIM = 5

PLANT_MASS = 0
PLANT_GRAVITY = 1
PLANT_INERTIA = 2
PLANT_INERTIA_INV = 11
PLANT_MIXING = 20
PLANT_DRAG = 36
PLANT_K_THRUST = 39
PLANT_MOTOR_TAU = 40
PLANT_THRUST_MIN = 41
PLANT_THRUST_MAX = 42
PLANT_MIXING_INV = 43
PLANT_DIM = 59

LOOP_SPEED_MIN = PLANT_DIM
LOOP_SPEED_MAX = PLANT_DIM + 1
LOOP_PLANT_DIM = PLANT_DIM + 2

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

Packed plant vector, shape ``(PLANT_DIM,)``, what the compiled kernels read of a parameter set
(:func:`flatpilot.vehicles.quadrotor.pack_plant`)::

    [m, g, J (9, row-major), J^-1 (9), A (16, mixing matrix), linear drag (3), k_thrust, tau_m,
     f_min, f_max, A^-1 (16), rotor hub positions (4 x 3, body frame), parasitic drag c_D (3),
     k_d, k_z, k_h, k_flap, aero flag]

``k_thrust`` and ``tau_m`` are 0 when unknown; the aero flag is 1 when any of the parasitic or
per-rotor coefficients is non-zero (with 0 the plant skips them, bit for bit the rigid body).
"""

from __future__ import annotations

__all__ = [
    "POS", "VEL", "QUAT", "OMEGA", "ROTOR_SPEEDS", "STATE_DIM", "STATE_DIM_WITH_MOTORS",
    "FLAT_POS", "FLAT_VEL", "FLAT_ACC", "FLAT_JERK", "FLAT_SNAP", "FLAT_YAW", "FLAT_YAW_RATE",
    "FLAT_YAW_ACC", "FLAT_DIM", "FLAT_FIELDS", "WRENCH_DIM",
    "PLANT_MASS", "PLANT_GRAVITY", "PLANT_INERTIA", "PLANT_INERTIA_INV", "PLANT_MIXING", "PLANT_LINEAR_DRAG",
    "PLANT_K_THRUST", "PLANT_MOTOR_TAU", "PLANT_THRUST_MIN", "PLANT_THRUST_MAX", "PLANT_MIXING_INV",
    "PLANT_ROTOR_POSITIONS", "PLANT_PARASITIC_DRAG", "PLANT_ROTOR_DRAG", "PLANT_INFLOW", "PLANT_LIFT",
    "PLANT_FLAPPING", "PLANT_AERO", "PLANT_DIM",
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

WRENCH_DIM = 4

PLANT_MASS = 0
PLANT_GRAVITY = 1
PLANT_INERTIA = slice(2, 11)
PLANT_INERTIA_INV = slice(11, 20)
PLANT_MIXING = slice(20, 36)
PLANT_LINEAR_DRAG = slice(36, 39)
PLANT_K_THRUST = 39
PLANT_MOTOR_TAU = 40
PLANT_THRUST_MIN = 41
PLANT_THRUST_MAX = 42
PLANT_MIXING_INV = slice(43, 59)
PLANT_ROTOR_POSITIONS = slice(59, 71)
PLANT_PARASITIC_DRAG = slice(71, 74)
PLANT_ROTOR_DRAG = 74
PLANT_INFLOW = 75
PLANT_LIFT = 76
PLANT_FLAPPING = 77
PLANT_AERO = 78
PLANT_DIM = 79

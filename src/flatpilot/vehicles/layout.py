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
"""

from __future__ import annotations

__all__ = [
    "POS", "VEL", "QUAT", "OMEGA", "ROTOR_SPEEDS", "STATE_DIM", "STATE_DIM_WITH_MOTORS",
    "FLAT_POS", "FLAT_VEL", "FLAT_ACC", "FLAT_JERK", "FLAT_SNAP", "FLAT_YAW", "FLAT_YAW_RATE",
    "FLAT_YAW_ACC", "FLAT_DIM", "FLAT_FIELDS", "WRENCH_DIM",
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

"""3-D quadrotor, Newton-Euler (seed 000/001 eq. 5-7, z up), vectorized over a leading batch axis.

::

    p' = v
    m v' = -m g e3 + F R e3 + F_ext - R D R^T (v - v_wind) + R F_aero
    q' = 1/2 q (x) [w_B, 0]                      (scalar-last quaternion product)
    J w_B' = M + tau_ext + M_aero - w_B x J w_B

``F`` and ``M`` come from the rotor thrusts through the mixing matrix. With motor dynamics on,
the state carries rotor speeds ``w_i`` (rad/s), the inputs are commanded speeds, ``w_i' =
(w_cmd_i - w_i) / tau_m`` and ``f_i = k_thrust w_i^2``; with them off the inputs are the rotor
thrusts and the rotor speeds are ``w_i = sqrt(f_i / k_thrust)``. State layout:
:mod:`flatpilot.vehicles.layout`.

Aerodynamics (body frame, the model of RotorPy's ``Multirotor`` with ``aero=True``). With the
body airspeed ``v_a = R^T (v - v_wind)`` and rotor ``i`` at hub ``r_i`` moving through the air at
``u_i = v_a + w_B x r_i``::

    D      = -|v_a| diag(c_D) v_a                           parasitic drag, at the centre of mass
    H_i    = -w_i [k_d u_ix, k_d u_iy, k_z u_iz]            rotor drag and induced inflow, at the hub
    L_i    = k_h (u_ix^2 + u_iy^2) e3                       translational lift, at the hub
    Mf_i   = -k_flap w_i (u_i x e3)                         blade flapping
    F_aero = D + sum_i (H_i + L_i),   M_aero = sum_i (r_i x (H_i + L_i) + Mf_i)

Rotor drag acts at the hubs, so it turns the vehicle as well as slowing it (a linear drag at the
centre of mass cannot reproduce it). Wind enters only through ``v_a`` and ``u_i``. With every
coefficient zero the plant skips these terms: the rigid body alone, bit for bit.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import Quadrotor, preset
>>> quad = Quadrotor(preset("crazyflie"))
>>> x = quad.hover_state([0.0, 0.0, 1.0])
>>> f = np.full(4, quad.params.hover_thrust)
>>> float(np.abs(quad.derivative(x, f)).max())     # hover is an exact equilibrium
0.0
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.vehicles import layout as L
from flatpilot.vehicles.layout import (
    PLANT_DIM, PLANT_DRAG as _DRAG, PLANT_GRAVITY as _G, PLANT_INERTIA as _J, PLANT_INERTIA_INV as _JINV,
    PLANT_K_THRUST as _KT, PLANT_MASS as _M, PLANT_MIXING as _MIX, PLANT_MIXING_INV as _AINV,
    PLANT_MOTOR_TAU as _TAU, STATE_DIM, STATE_DIM_WITH_MOTORS,
)
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["Quadrotor", "pack_plant", "PLANT_DIM", "aero_wrench", "aero_wrench_at"]

# Packed plant vector for compiled kernels: offsets named in flatpilot.vehicles.layout.
_RPOS, _CD = L.PLANT_ROTOR_POSITIONS, L.PLANT_PARASITIC_DRAG
_KD, _KZ, _KH, _KF, _AERO = L.PLANT_ROTOR_DRAG, L.PLANT_INFLOW, L.PLANT_LIFT, L.PLANT_FLAPPING, L.PLANT_AERO


def pack_plant(params: QuadrotorParams) -> np.ndarray:
    """Pack ``params`` into the flat float vector the compiled kernels read, shape (PLANT_DIM,).

    Layout: :mod:`flatpilot.vehicles.layout` (``PLANT_*``).
    """
    v = np.zeros(PLANT_DIM)
    v[L.PLANT_MASS], v[L.PLANT_GRAVITY] = params.mass, params.gravity
    v[_J:_J + 9] = params.inertia.ravel()
    v[_JINV:_JINV + 9] = np.linalg.inv(params.inertia).ravel()
    v[_MIX:_MIX + 16] = params.mixing_matrix.ravel()
    v[_DRAG:_DRAG + 3] = params.drag_coefficients
    v[L.PLANT_K_THRUST] = params.k_thrust or 0.0
    v[L.PLANT_MOTOR_TAU] = params.motor_time_constant or 0.0
    v[L.PLANT_THRUST_MIN], v[L.PLANT_THRUST_MAX] = params.rotor_thrust_min, params.rotor_thrust_max
    v[_AINV:_AINV + 16] = np.linalg.inv(params.mixing_matrix).ravel()
    v[_RPOS:_RPOS + 12] = params.rotor_positions.ravel()
    v[_CD:_CD + 3] = params.parasitic_drag
    v[L.PLANT_ROTOR_DRAG] = params.rotor_drag_coefficient
    v[L.PLANT_INFLOW] = params.induced_inflow_coefficient
    v[L.PLANT_LIFT] = params.translational_lift_coefficient
    v[L.PLANT_FLAPPING] = params.flapping_coefficient
    v[L.PLANT_AERO] = float(params.has_rotor_aerodynamics or bool(np.any(params.parasitic_drag > 0)))
    return v


@nb.njit(**LOOP_KERNEL)
def rotmat_of_state(x):
    """Rotation matrix of the quaternion ``x[6:10]`` (any non-zero norm) as a row-major 9-tuple.

    Uses ``s = 2 / |q|^2`` instead of normalizing (exact for any norm, no square root), and a
    tuple, not an array, so kernels that call it every step allocate nothing.
    """
    qx, qy, qz, qw = x[6], x[7], x[8], x[9]
    s = 2.0 / (qx * qx + qy * qy + qz * qz + qw * qw)
    return (1 - s * (qy * qy + qz * qz), s * (qx * qy - qz * qw), s * (qx * qz + qy * qw),
            s * (qx * qy + qz * qw), 1 - s * (qx * qx + qz * qz), s * (qy * qz - qx * qw),
            s * (qx * qz - qy * qw), s * (qy * qz + qx * qw), 1 - s * (qx * qx + qy * qy))


@nb.njit(**LOOP_KERNEL)
def aero_wrench(x, w, plant, wind, R):
    """Body-frame aerodynamic force (N) and moment (N m) as a 6-tuple (module docstring's model).

    ``x`` the state, ``w`` the four rotor speeds (rad/s, a 4-tuple), ``wind`` (3,) world wind
    (m/s), ``R`` the attitude as a row-major 9-tuple. Scalar arithmetic only.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    ax, ay, az = x[3] - wind[0], x[4] - wind[1], x[5] - wind[2]
    airspeed = (r00 * ax + r10 * ay + r20 * az, r01 * ax + r11 * ay + r21 * az, r02 * ax + r12 * ay + r22 * az)
    return aero_wrench_at(airspeed, (x[10], x[11], x[12]), w, plant)


@nb.njit(**LOOP_KERNEL)
def aero_wrench_at(airspeed, rates, w, plant):
    """Body-frame aerodynamic force (N) and moment (N m), a 6-tuple, at a body airspeed.

    ``airspeed`` the body-frame air velocity ``v_a`` (m/s), ``rates`` the body rates ``w_B``
    (rad/s), ``w`` the four rotor speeds (rad/s), all tuples; ``plant`` the packed plant vector.
    """
    vx, vy, vz = airspeed
    speed = np.sqrt(vx * vx + vy * vy + vz * vz)
    Fx = -speed * plant[_CD] * vx
    Fy = -speed * plant[_CD + 1] * vy
    Fz = -speed * plant[_CD + 2] * vz
    Mx = My = Mz = 0.0
    p, q, r = rates
    kd, kz, kh, kf = plant[_KD], plant[_KZ], plant[_KH], plant[_KF]
    for i in range(4):
        rx, ry, rz = plant[_RPOS + 3 * i], plant[_RPOS + 3 * i + 1], plant[_RPOS + 3 * i + 2]
        ux = vx + q * rz - r * ry
        uy = vy + r * rx - p * rz
        uz = vz + p * ry - q * rx
        hx = -w[i] * kd * ux
        hy = -w[i] * kd * uy
        hz = -w[i] * kz * uz + kh * (ux * ux + uy * uy)
        Fx += hx
        Fy += hy
        Fz += hz
        Mx += ry * hz - rz * hy - kf * w[i] * uy
        My += rz * hx - rx * hz + kf * w[i] * ux
        Mz += rx * hy - ry * hx
    return Fx, Fy, Fz, Mx, My, Mz


@nb.njit(**LOOP_KERNEL)
def _rotor_speeds(x, f0, f1, f2, f3, plant, motors):
    """Rotor speeds (rad/s): the state's with motor dynamics, else ``sqrt(f_i / k_thrust)``."""
    if motors:
        return x[13], x[14], x[15], x[16]
    kt = plant[_KT]
    return (np.sqrt(max(f0, 0.0) / kt), np.sqrt(max(f1, 0.0) / kt), np.sqrt(max(f2, 0.0) / kt),
            np.sqrt(max(f3, 0.0) / kt))


@nb.njit(**LOOP_KERNEL)
def derivative_kernel(x, u, plant, wind, force, torque, motors, out):
    """State derivative of one vehicle (scalar arithmetic only: no allocation in the hot loop).

    ``x`` (13,) or (17,); ``u`` rotor thrusts (N) or, with ``motors``, commanded rotor speeds
    (rad/s); ``wind``, ``force``, ``torque`` (3,) world-frame wind (m/s), external force (N) and
    body-frame external torque (N m). Writes ``out`` like ``x``.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotmat_of_state(x)
    qx, qy, qz, qw = x[6], x[7], x[8], x[9]  # q' = 1/2 q (x) w keeps |q| constant: no normalizing
    if motors:
        kt, tau = plant[_KT], plant[_TAU]
        f0, f1, f2, f3 = kt * x[13] ** 2, kt * x[14] ** 2, kt * x[15] ** 2, kt * x[16] ** 2
        for i in range(4):
            out[13 + i] = (u[i] - x[13 + i]) / tau
    else:
        f0, f1, f2, f3 = u[0], u[1], u[2], u[3]
    A = plant[_MIX:_MIX + 16]
    F = A[0] * f0 + A[1] * f1 + A[2] * f2 + A[3] * f3
    Mx = A[4] * f0 + A[5] * f1 + A[6] * f2 + A[7] * f3
    My = A[8] * f0 + A[9] * f1 + A[10] * f2 + A[11] * f3
    Mz = A[12] * f0 + A[13] * f1 + A[14] * f2 + A[15] * f3
    m = plant[_M]
    # linear drag on the body-frame airspeed: F_drag = -R D R^T (v - v_wind)
    ax, ay, az = x[3] - wind[0], x[4] - wind[1], x[5] - wind[2]
    bx = -plant[_DRAG] * (r00 * ax + r10 * ay + r20 * az)
    by = -plant[_DRAG + 1] * (r01 * ax + r11 * ay + r21 * az)
    bz = -plant[_DRAG + 2] * (r02 * ax + r12 * ay + r22 * az)
    if plant[_AERO] != 0.0:
        w = _rotor_speeds(x, f0, f1, f2, f3, plant, motors)
        ex, ey, ez, ea, eb, ec = aero_wrench(x, w, plant, wind, (r00, r01, r02, r10, r11, r12, r20, r21, r22))
        bx, by, bz = bx + ex, by + ey, bz + ez
        Mx, My, Mz = Mx + ea, My + eb, Mz + ec
    out[0], out[1], out[2] = x[3], x[4], x[5]
    out[3] = (F * r02 + force[0] + r00 * bx + r01 * by + r02 * bz) / m
    out[4] = (F * r12 + force[1] + r10 * bx + r11 * by + r12 * bz) / m
    out[5] = (F * r22 + force[2] + r20 * bx + r21 * by + r22 * bz) / m - plant[_G]
    p, q, r = x[10], x[11], x[12]
    # q' = 1/2 q (x) [w, 0]
    out[6] = 0.5 * (qw * p + qy * r - qz * q)
    out[7] = 0.5 * (qw * q + qz * p - qx * r)
    out[8] = 0.5 * (qw * r + qx * q - qy * p)
    out[9] = -0.5 * (qx * p + qy * q + qz * r)
    J = plant[_J:_J + 9]
    Jw0 = J[0] * p + J[1] * q + J[2] * r
    Jw1 = J[3] * p + J[4] * q + J[5] * r
    Jw2 = J[6] * p + J[7] * q + J[8] * r
    t0 = Mx + torque[0] - (q * Jw2 - r * Jw1)
    t1 = My + torque[1] - (r * Jw0 - p * Jw2)
    t2 = Mz + torque[2] - (p * Jw1 - q * Jw0)
    Ji = plant[_JINV:_JINV + 9]
    out[10] = Ji[0] * t0 + Ji[1] * t1 + Ji[2] * t2
    out[11] = Ji[3] * t0 + Ji[4] * t1 + Ji[5] * t2
    out[12] = Ji[6] * t0 + Ji[7] * t1 + Ji[8] * t2


@nb.njit(cache=True, error_model="numpy")
def derivative_batch(x, u, plant, wind, force, torque, motors, out):
    """:func:`derivative_kernel` over a batch: ``x`` (N, n), ``u`` (N, 4), disturbances (N, 3)."""
    for n in range(x.shape[0]):
        derivative_kernel(x[n], u[n], plant, wind[n], force[n], torque[n], motors, out[n])


class Quadrotor:
    """The 3-D quadrotor model for a parameter set.

    Parameters
    ----------
    params : QuadrotorParams
    motor_dynamics : bool, optional
        Add four rotor speeds (rad/s) to the state with a first-order lag; the inputs become
        commanded rotor speeds. Needs ``k_thrust`` and ``motor_time_constant`` in ``params``.
    """

    def __init__(self, params: QuadrotorParams, motor_dynamics: bool = False):
        if not isinstance(params, QuadrotorParams):
            raise InvalidInput(f"params: expected QuadrotorParams, got {type(params).__name__}")
        if motor_dynamics and (params.k_thrust is None or params.motor_time_constant is None):
            raise InvalidInput(
                f"motor_dynamics: parameter set {params.name!r} has no k_thrust / motor_time_constant"
            )
        self.params = params
        self.motor_dynamics = bool(motor_dynamics)
        self.state_dim = STATE_DIM_WITH_MOTORS if motor_dynamics else STATE_DIM
        self.plant = pack_plant(params)

    def hover_state(self, position, yaw: float = 0.0) -> np.ndarray:
        """Equilibrium state at ``position`` (m) with heading ``yaw`` (rad), shape (state_dim,)."""
        pos = check_array("position", position, shape=(3,))
        x = np.zeros(self.state_dim)
        x[0:3] = pos
        x[6:10] = [0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]
        if self.motor_dynamics:
            x[13:17] = np.sqrt(self.params.hover_thrust / self.params.k_thrust)
        return x

    def derivative(self, state, inputs, wind=None, force=None, torque=None) -> np.ndarray:
        """State derivative, shapes ``(state_dim,)`` or ``(N, state_dim)``.

        Parameters
        ----------
        state : array_like, shape (..., state_dim)
        inputs : array_like, shape (..., 4)
            Rotor thrusts (N), or commanded rotor speeds (rad/s) with motor dynamics.
        wind, force, torque : array_like, shape (3,) or (N, 3), optional
            World-frame wind velocity (m/s), world-frame external force (N), body-frame external
            torque (N m).
        """
        x = check_array("state", state)
        single = x.ndim == 1
        x = np.atleast_2d(x)
        if x.shape[1] != self.state_dim:
            raise InvalidInput(f"state: expected last dimension {self.state_dim}, got {x.shape}")
        n = x.shape[0]
        u = np.broadcast_to(check_array("inputs", inputs), (n, 4)).copy()
        dist = [np.broadcast_to(check_array(k, np.zeros(3) if v is None else v), (n, 3)).copy()
                for k, v in (("wind", wind), ("force", force), ("torque", torque))]
        out = np.empty_like(x)
        derivative_batch(x, u, self.plant, dist[0], dist[1], dist[2], self.motor_dynamics, out)
        return out[0] if single else out

"""Quadrotor with a cable-suspended point-mass load: hybrid taut/slack dynamics, compiled and batched.

Model (Sreenath, Lee & Kumar, CDC 2013; hybrid form of Sreenath, Michael & Kumar, ICRA 2013),
world frame z up, gravity ``-g e3``. The quadrotor (mass ``m_Q``, inertia ``J``) at ``x_Q`` carries a
point load ``m_L`` at ``x_L`` on a massless cable of length ``L`` attached at its centre of mass.
``q = (x_L - x_Q) / L`` points from the quadrotor to the load; ``|q| = 1`` while the cable is taut,
``|q| < 1`` while it is slack. With thrust ``f`` along ``b3 = R e3``, the other forces ``D_Q`` on
the quadrotor and ``D_L`` on the load (drag, external forces) and the cable tension ``T >= 0``::

    m_L x_L'' = -T q - m_L g e3 + D_L
    m_Q x_Q'' =  f b3 + T q - m_Q g e3 + D_Q
    J W' = M - W x J W,        R' = R hat(W)

Taut, the tension is the constraint force keeping ``|q| = 1`` (``d^2/dt^2 |q|^2 / 2 = 0``)::

    T = mu (L |q'|^2 + q . (D_L / m_L - (f b3 + D_Q) / m_Q)) / |q|^2,   mu = m_Q m_L / (m_Q + m_L)

(with ``D = 0`` this is the paper's ``(m_Q + m_L)(x_L'' + g e3) = (q . f b3 - m_Q L q'.q') q`` and
``m_Q L (q'' + (q'.q') q) = q x (q x f b3)``). Slack, ``T = 0``: the load falls freely and the
quadrotor flies alone. In both modes ``q'' = (x_L'' - x_Q'') / L``.

Switching (:func:`step_kernel`, fixed-step RK4, the mode held over a step):

- *taut -> slack* when the tension the taut equations give at the start of a step is negative;
- *slack -> taut* when ``|q|`` reaches 1 inside a step: the step is cut at the crossing (the
  cable vector interpolated linearly over the step), the **impact law** applied, and the rest of
  the step integrated taut.

Impact law (inelastic cable jerk): an impulse ``P q`` along the cable (``-P q`` on the load,
``+P q`` on the quadrotor) with ``P = mu w`` removes the relative velocity along the cable,
``w = q . (v_L - v_Q) = L q . q'`` (only when ``w > 0``: the cable is being stretched)::

    v_L+ = v_L - (m_Q / (m_Q + m_L)) w q,   v_Q+ = v_Q + (m_L / (m_Q + m_L)) w q,   q'+ = q' - (w / L) q

Total momentum and each body's velocity orthogonal to the cable are unchanged; the kinetic energy
drops by ``mu w^2 / 2``; attitude and body rates are untouched (the cable acts at the centre of mass).

Drag and wind act on both bodies, each on its own airspeed (the world wind ``v_wind`` is the same
at both): the quadrotor's linear body-frame drag ``-R D R^T (v_Q - v_wind)`` with
``D = diag(drag_coefficients)`` of its parameter set (N s/m per body axis, as the linear drag of
:mod:`flatpilot.vehicles.quadrotor`; the rotor-drag and lift terms of the quadrotor's full
aerodynamic model are not part of this model), and on the load an isotropic
``-c_L (v_L - v_wind)`` with ``c_L = PayloadParams.load_drag`` (N s/m, default 0). A load of
radius ``r`` moving at airspeeds near ``v0`` has ``c_L ~ rho C_d pi r^2 v0`` (the quadratic drag
``rho C_d pi r^2 |v| v / 2`` linearized in slope at ``v0``; a sphere: ``C_d ~ 0.47``, air
``rho = 1.225 kg/m^3``).

State layout, shape ``(19,)`` (``(23,)`` with motor dynamics; a batch axis first), SI units::

    [x_L (3), v_L (3), q (3), q' (3), quat_xyzw (4), W_B (3), rotor speeds (4, optional)]
     load       load     cable    cable  quadrotor body      quadrotor body
     position   velocity (unit    rate   to world            rates (rad/s,
     (m, world) (m/s)     taut)   (1/s)                      body frame)

Named slices: :data:`LOAD_POS`, :data:`LOAD_VEL`, :data:`CABLE`, :data:`CABLE_RATE`, :data:`QUAT`,
:data:`OMEGA`, :data:`ROTOR_SPEEDS`. The quadrotor's position is ``x_L - L q``, its velocity
``v_L - L q'``.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad
>>> sys = SuspendedLoad(PayloadParams(preset("hector"), load_mass=0.3, cable_length=1.0))
>>> x = sys.hover_state([0.0, 0.0, 1.0])
>>> f = np.full(4, sys.params.hover_thrust)
>>> bool(np.abs(sys.derivative(x, f)).max() < 1e-12)      # hanging still is an equilibrium
True
>>> round(float(sys.tension(x, f)), 6) == round(0.3 * 9.81, 6)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.vehicles.params import QuadrotorParams
from flatpilot.vehicles.quadrotor import PLANT_DIM, pack_plant

__all__ = [
    "PayloadParams", "SuspendedLoad", "pack_payload_plant", "PAYLOAD_PLANT_DIM",
    "LOOP_THRUST_MIN", "LOOP_THRUST_MAX", "LOOP_K_THRUST", "LOOP_SPEED_MIN", "LOOP_SPEED_MAX",
    "LOOP_PAYLOAD_PLANT_DIM", "GUARD_CABLE_LENGTH", "GUARD_LOAD_RADIUS", "TAUT_TOL",
    "LOAD_POS", "LOAD_VEL", "CABLE", "CABLE_RATE", "QUAT", "OMEGA", "ROTOR_SPEEDS",
    "PAYLOAD_STATE_DIM", "PAYLOAD_STATE_DIM_WITH_MOTORS",
    "derivative_kernel", "step_kernel", "step_batch", "impact", "quad_position_velocity",
    "CONTROL_REF_DIM", "REF_LOAD", "REF_YAW", "REF_QUAD", "REF_THRUST", "REF_CENTRIPETAL",
]

LOAD_POS = slice(0, 3)
LOAD_VEL = slice(3, 6)
CABLE = slice(6, 9)
CABLE_RATE = slice(9, 12)
QUAT = slice(12, 16)
OMEGA = slice(16, 19)
ROTOR_SPEEDS = slice(19, 23)
PAYLOAD_STATE_DIM = 19
PAYLOAD_STATE_DIM_WITH_MOTORS = 23

# Packed plant: the quadrotor's packed vector (flatpilot.vehicles.quadrotor) then the load's.
_M, _G, _J, _JINV, _MIX, _DRAG, _KT, _TAU = 0, 1, 2, 11, 20, 36, 39, 40
_ML, _L, _CL = PLANT_DIM, PLANT_DIM + 1, PLANT_DIM + 2
PAYLOAD_PLANT_DIM = PLANT_DIM + 3

#: The closed loop's plant row (:mod:`flatpilot.sim.payload_plant`): the packed payload plant,
#: then the actuation constants: rotor thrust limits (N), ``k_thrust`` (N s^2/rad^2) and rotor
#: speed limits (rad/s) that commanded speeds are clipped to with motor dynamics.
LOOP_THRUST_MIN, LOOP_THRUST_MAX, LOOP_K_THRUST = PAYLOAD_PLANT_DIM, PAYLOAD_PLANT_DIM + 1, PAYLOAD_PLANT_DIM + 2
LOOP_SPEED_MIN, LOOP_SPEED_MAX = PAYLOAD_PLANT_DIM + 3, PAYLOAD_PLANT_DIM + 4
LOOP_PAYLOAD_PLANT_DIM = PAYLOAD_PLANT_DIM + 5
#: The loop's guard row after ``[floor, tracking limit, quadrotor radius]``: cable length (m),
#: load radius (m).
GUARD_CABLE_LENGTH, GUARD_LOAD_RADIUS = 3, 4

#: ``|q|`` within this of 1 counts as a taut cable.
TAUT_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class PayloadParams:
    """A quadrotor parameter set with a cable-suspended point load.

    Parameters
    ----------
    quad : QuadrotorParams
        The quadrotor (its ``mass`` excludes the load).
    load_mass : float
        Mass of the load (kg), > 0.
    cable_length : float
        Cable length (m), > 0.
    load_radius : float, optional
        Radius of the load's collision sphere (m), >= 0. Default 0.05.
    load_drag : float, optional
        Isotropic linear drag of the load on its airspeed (N s/m), >= 0. Default 0.

    Raises
    ------
    InvalidInput
        For non-positive mass or length, or a pair heavier than the rotors can lift.
    """

    quad: QuadrotorParams
    load_mass: float
    cable_length: float
    load_radius: float = 0.05
    load_drag: float = 0.0

    def __post_init__(self):
        if not isinstance(self.quad, QuadrotorParams):
            raise InvalidInput(f"quad: expected QuadrotorParams, got {type(self.quad).__name__}")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("load_mass", check_positive("load_mass", self.load_mass))
        set_("cable_length", check_positive("cable_length", self.cable_length))
        set_("load_radius", check_positive("load_radius", self.load_radius, allow_zero=True))
        set_("load_drag", check_positive("load_drag", self.load_drag, allow_zero=True))
        lift = 4.0 * self.quad.rotor_thrust_max
        if lift <= self.weight:
            raise InvalidInput(
                f"load_mass: quadrotor and load weigh {self.weight:.4g} N, more than the rotors lift ({lift:.4g} N)")

    @property
    def total_mass(self) -> float:
        """``m_Q + m_L`` (kg)."""
        return self.quad.mass + self.load_mass

    @property
    def weight(self) -> float:
        """``(m_Q + m_L) g`` (N)."""
        return self.total_mass * self.quad.gravity

    @property
    def hover_thrust(self) -> float:
        """Per-rotor thrust holding the pair still (N)."""
        return self.weight / 4.0

    @property
    def reduced_mass(self) -> float:
        """``m_Q m_L / (m_Q + m_L)`` (kg), the mass of the relative motion along the cable."""
        return self.quad.mass * self.load_mass / self.total_mass


def pack_payload_plant(params: PayloadParams) -> np.ndarray:
    """Packed float vector the kernels read, shape (PAYLOAD_PLANT_DIM,): quadrotor's, then ``m_L, L, c_L``."""
    v = np.zeros(PAYLOAD_PLANT_DIM)
    v[:PLANT_DIM] = pack_plant(params.quad)
    v[_ML], v[_L], v[_CL] = params.load_mass, params.cable_length, params.load_drag
    return v


@nb.njit(**LOOP_KERNEL)
def _rotmat(x):
    """Row-major rotation 9-tuple of the quaternion ``x[12:16]`` (any non-zero norm)."""
    qx, qy, qz, qw = x[12], x[13], x[14], x[15]
    s = 2.0 / (qx * qx + qy * qy + qz * qz + qw * qw)
    return (1 - s * (qy * qy + qz * qz), s * (qx * qy - qz * qw), s * (qx * qz + qy * qw),
            s * (qx * qy + qz * qw), 1 - s * (qx * qx + qz * qz), s * (qy * qz - qx * qw),
            s * (qx * qz - qy * qw), s * (qy * qz + qx * qw), 1 - s * (qx * qx + qy * qy))


@nb.njit(**LOOP_KERNEL)
def derivative_kernel(x, u, plant, wind, force_q, torque, force_l, motors, taut, out):
    """State derivative of one vehicle in a fixed mode; returns the cable tension (N).

    Parameters
    ----------
    x : ndarray (19,) or (23,)
        State (module layout).
    u : ndarray (4,)
        Rotor thrusts (N) or, with ``motors``, commanded rotor speeds (rad/s).
    plant : ndarray (PAYLOAD_PLANT_DIM,)
        :func:`pack_payload_plant`.
    wind, force_q, torque, force_l : ndarray (3,)
        World wind (m/s), world force on the quadrotor (N), body torque (N m), world force on the
        load (N).
    motors : bool
        Rotor speeds in the state.
    taut : bool
        Taut mode (tension from the constraint, may come out negative) or slack (``T = 0``).
    out : ndarray like ``x``
        Written with the derivative.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _rotmat(x)
    if motors:
        kt, tau = plant[_KT], plant[_TAU]
        f0, f1, f2, f3 = kt * x[19] ** 2, kt * x[20] ** 2, kt * x[21] ** 2, kt * x[22] ** 2
        for i in range(4):
            out[19 + i] = (u[i] - x[19 + i]) / tau
    else:
        f0, f1, f2, f3 = u[0], u[1], u[2], u[3]
    A = plant[_MIX:_MIX + 16]
    F = A[0] * f0 + A[1] * f1 + A[2] * f2 + A[3] * f3
    Mx = A[4] * f0 + A[5] * f1 + A[6] * f2 + A[7] * f3
    My = A[8] * f0 + A[9] * f1 + A[10] * f2 + A[11] * f3
    Mz = A[12] * f0 + A[13] * f1 + A[14] * f2 + A[15] * f3
    mq, g, ml, L, cl = plant[_M], plant[_G], plant[_ML], plant[_L], plant[_CL]
    q0, q1, q2 = x[6], x[7], x[8]
    w0, w1, w2 = x[9], x[10], x[11]
    # quadrotor velocity and its body-frame linear drag on the airspeed
    ax, ay, az = x[3] - L * w0 - wind[0], x[4] - L * w1 - wind[1], x[5] - L * w2 - wind[2]
    bx = -plant[_DRAG] * (r00 * ax + r10 * ay + r20 * az)
    by = -plant[_DRAG + 1] * (r01 * ax + r11 * ay + r21 * az)
    bz = -plant[_DRAG + 2] * (r02 * ax + r12 * ay + r22 * az)
    # everything but tension and gravity, per unit mass
    pq0 = (F * r02 + force_q[0] + r00 * bx + r01 * by + r02 * bz) / mq
    pq1 = (F * r12 + force_q[1] + r10 * bx + r11 * by + r12 * bz) / mq
    pq2 = (F * r22 + force_q[2] + r20 * bx + r21 * by + r22 * bz) / mq
    pl0 = (force_l[0] - cl * (x[3] - wind[0])) / ml
    pl1 = (force_l[1] - cl * (x[4] - wind[1])) / ml
    pl2 = (force_l[2] - cl * (x[5] - wind[2])) / ml
    T = 0.0
    if taut:
        mu = mq * ml / (mq + ml)
        qq = q0 * q0 + q1 * q1 + q2 * q2
        T = mu * (L * (w0 * w0 + w1 * w1 + w2 * w2)
                  + q0 * (pl0 - pq0) + q1 * (pl1 - pq1) + q2 * (pl2 - pq2)) / qq
    aL0, aL1, aL2 = pl0 - T * q0 / ml, pl1 - T * q1 / ml, pl2 - T * q2 / ml - g
    aQ0, aQ1, aQ2 = pq0 + T * q0 / mq, pq1 + T * q1 / mq, pq2 + T * q2 / mq - g
    out[0], out[1], out[2] = x[3], x[4], x[5]
    out[3], out[4], out[5] = aL0, aL1, aL2
    out[6], out[7], out[8] = w0, w1, w2
    out[9], out[10], out[11] = (aL0 - aQ0) / L, (aL1 - aQ1) / L, (aL2 - aQ2) / L
    qx, qy, qz, qw = x[12], x[13], x[14], x[15]
    p, qr, r = x[16], x[17], x[18]
    out[12] = 0.5 * (qw * p + qy * r - qz * qr)
    out[13] = 0.5 * (qw * qr + qz * p - qx * r)
    out[14] = 0.5 * (qw * r + qx * qr - qy * p)
    out[15] = -0.5 * (qx * p + qy * qr + qz * r)
    J = plant[_J:_J + 9]
    Jw0 = J[0] * p + J[1] * qr + J[2] * r
    Jw1 = J[3] * p + J[4] * qr + J[5] * r
    Jw2 = J[6] * p + J[7] * qr + J[8] * r
    t0 = Mx + torque[0] - (qr * Jw2 - r * Jw1)
    t1 = My + torque[1] - (r * Jw0 - p * Jw2)
    t2 = Mz + torque[2] - (p * Jw1 - qr * Jw0)
    Ji = plant[_JINV:_JINV + 9]
    out[16] = Ji[0] * t0 + Ji[1] * t1 + Ji[2] * t2
    out[17] = Ji[3] * t0 + Ji[4] * t1 + Ji[5] * t2
    out[18] = Ji[6] * t0 + Ji[7] * t1 + Ji[8] * t2
    return T


@nb.njit(**LOOP_KERNEL)
def impact(x, plant):
    """Apply the inelastic cable jerk in place (``|q| = 1`` assumed); returns the impulse ``P`` (N s).

    Removes the stretching relative velocity ``w = L q . q' > 0`` along the cable with the impulse
    ``P = mu w`` (module docstring); does nothing when the cable is not being stretched.
    """
    L, mq, ml = plant[_L], plant[_M], plant[_ML]
    wr = x[6] * x[9] + x[7] * x[10] + x[8] * x[11]  # q . q' (1/s)
    if wr <= 0.0:
        return 0.0
    share = mq / (mq + ml)
    for i in range(3):
        x[3 + i] -= share * L * wr * x[6 + i]
        x[9 + i] -= wr * x[6 + i]
    return mq * ml / (mq + ml) * L * wr


@nb.njit(**LOOP_KERNEL)
def _rk4(x, u, plant, wind, fq, tq, fl, motors, taut, h, k1, k2, k3, k4, tmp, out, have_k1=False, T=0.0):
    """One classical RK4 step of length ``h`` in a fixed mode; returns the tension at its start.

    With ``have_k1``, ``k1`` already holds the derivative at ``x`` (and ``T`` its tension).
    """
    n = x.shape[0]
    if not have_k1:
        T = derivative_kernel(x, u, plant, wind, fq, tq, fl, motors, taut, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    derivative_kernel(tmp, u, plant, wind, fq, tq, fl, motors, taut, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    derivative_kernel(tmp, u, plant, wind, fq, tq, fl, motors, taut, k3)
    for i in range(n):
        tmp[i] = x[i] + h * k3[i]
    derivative_kernel(tmp, u, plant, wind, fq, tq, fl, motors, taut, k4)
    for i in range(n):
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return T


@nb.njit(**LOOP_KERNEL)
def _normalize(x, taut):
    """Unit quaternion; taut: unit ``q`` and ``q'`` orthogonal to it (projection onto the constraint)."""
    s = 1.0 / np.sqrt(x[12] ** 2 + x[13] ** 2 + x[14] ** 2 + x[15] ** 2)
    for i in range(12, 16):
        x[i] *= s
    if taut:
        c = 1.0 / np.sqrt(x[6] ** 2 + x[7] ** 2 + x[8] ** 2)
        x[6], x[7], x[8] = x[6] * c, x[7] * c, x[8] * c
        d = x[6] * x[9] + x[7] * x[10] + x[8] * x[11]
        x[9], x[10], x[11] = x[9] - d * x[6], x[10] - d * x[7], x[11] - d * x[8]


@nb.njit(**LOOP_KERNEL)
def step_kernel(x, u, plant, wind, fq, tq, fl, motors, dt, scratch, out):
    """One hybrid RK4 step of ``dt`` (s) for one vehicle; returns the tension (N, 0 when slack).

    ``scratch`` is a (5, n) work array (no allocation). Inputs are held over the step. The mode
    rule and the impact law are in the module docstring; ``out`` (like ``x``) gets the new state,
    with a unit quaternion and, when taut, ``|q| = 1`` and ``q . q' = 0``.
    """
    k1, k2, k3, k4, tmp = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    qq = x[6] * x[6] + x[7] * x[7] + x[8] * x[8]
    taut = qq >= 1.0 - TAUT_TOL
    have_k1 = False
    T = 0.0
    if taut:
        T = derivative_kernel(x, u, plant, wind, fq, tq, fl, motors, True, k1)
        taut = have_k1 = T >= 0.0
    T = _rk4(x, u, plant, wind, fq, tq, fl, motors, taut, dt, k1, k2, k3, k4, tmp, out, have_k1, T)
    if taut or out[6] ** 2 + out[7] ** 2 + out[8] ** 2 < 1.0:
        _normalize(out, taut)
        return T
    # the cable came taut inside the step: cut it where the interpolated cable vector has |q| = 1
    a = b = 0.0
    for i in range(3):
        d = out[6 + i] - x[6 + i]
        a += d * d
        b += 2.0 * d * x[6 + i]
    c = qq - 1.0
    s = (-b + np.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a) if a > 0.0 else 1.0
    s = min(max(s, 0.0), 1.0)
    # ``out`` holds the state at the crossing, then (each entry read before it is written) the end
    _rk4(x, u, plant, wind, fq, tq, fl, motors, False, s * dt, k1, k2, k3, k4, tmp, out)
    _normalize(out, False)
    c = 1.0 / np.sqrt(out[6] ** 2 + out[7] ** 2 + out[8] ** 2)  # onto |q| = 1 (interpolation error only)
    out[6], out[7], out[8] = out[6] * c, out[7] * c, out[8] * c
    impact(out, plant)
    _rk4(out, u, plant, wind, fq, tq, fl, motors, True, (1.0 - s) * dt, k1, k2, k3, k4, tmp, out)
    _normalize(out, True)
    return T


@nb.njit(cache=True, error_model="numpy")
def step_batch(x, u, plant, wind, fq, tq, fl, motors, dt, steps, out, tension):
    """``steps`` hybrid steps of each vehicle of a batch, inputs held: ``x`` (N, n) -> ``out``.

    ``u`` (N, 4), disturbances (N, 3); ``tension`` (N,) gets the tension of the last step.
    """
    n = x.shape[1]
    scratch = np.empty((5, n))
    cur = np.empty(n)
    for k in range(x.shape[0]):
        for i in range(n):
            cur[i] = x[k, i]
        for _ in range(steps):
            tension[k] = step_kernel(cur, u[k], plant, wind[k], fq[k], tq[k], fl[k], motors, dt, scratch, out[k])
            for i in range(n):
                cur[i] = out[k, i]


@nb.njit(cache=True, error_model="numpy")
def quad_position_velocity(x, plant):
    """Quadrotor position ``x_L - L q`` (m) and velocity ``v_L - L q'`` (m/s) as two 3-tuples."""
    L = plant[_L]
    return ((x[0] - L * x[6], x[1] - L * x[7], x[2] - L * x[8]),
            (x[3] - L * x[9], x[4] - L * x[10], x[5] - L * x[11]))


class SuspendedLoad:
    """The quadrotor-with-load model for a parameter set (module docstring: equations, layout).

    Parameters
    ----------
    params : PayloadParams
    motor_dynamics : bool, optional
        Four rotor speeds (rad/s) in the state with a first-order lag; inputs are then commanded
        rotor speeds. Needs ``k_thrust`` and ``motor_time_constant`` in ``params.quad``.
    """

    def __init__(self, params: PayloadParams, motor_dynamics: bool = False):
        if not isinstance(params, PayloadParams):
            raise InvalidInput(f"params: expected PayloadParams, got {type(params).__name__}")
        quad = params.quad
        if motor_dynamics and (quad.k_thrust is None or quad.motor_time_constant is None):
            raise InvalidInput(f"motor_dynamics: parameter set {quad.name!r} has no k_thrust / motor_time_constant")
        self.params = params
        self.motor_dynamics = bool(motor_dynamics)
        self.state_dim = PAYLOAD_STATE_DIM_WITH_MOTORS if motor_dynamics else PAYLOAD_STATE_DIM
        self.plant = pack_payload_plant(params)

    def hover_state(self, load_position, yaw: float = 0.0) -> np.ndarray:
        """The load hanging still at ``load_position`` (m) under the quadrotor, heading ``yaw`` (rad)."""
        pos = check_array("load_position", load_position, shape=(3,))
        x = np.zeros(self.state_dim)
        x[LOAD_POS] = pos
        x[CABLE] = [0.0, 0.0, -1.0]
        x[QUAT] = [0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]
        if self.motor_dynamics:
            x[ROTOR_SPEEDS] = np.sqrt(self.params.hover_thrust / self.params.quad.k_thrust)
        return x

    def _batch(self, state, inputs, disturbances):
        x = check_array("state", state)
        single = x.ndim == 1
        x = np.ascontiguousarray(np.atleast_2d(x))
        if x.ndim != 2 or x.shape[1] != self.state_dim:
            raise InvalidInput(f"state: expected last dimension {self.state_dim}, got {x.shape}")
        n = x.shape[0]
        u = np.ascontiguousarray(np.broadcast_to(check_array("inputs", inputs), (n, 4)))
        dist = [np.ascontiguousarray(np.broadcast_to(check_array(k, np.zeros(3) if v is None else v), (n, 3)))
                for k, v in disturbances.items()]
        return single, x, u, dist

    def derivative(self, state, inputs, *, taut=None, wind=None, force=None, torque=None, load_force=None):
        """State derivative, shape like ``state``.

        Parameters
        ----------
        state : array_like, shape (state_dim,) or (N, state_dim)
        inputs : array_like, shape (4,) or (N, 4)
            Rotor thrusts (N), or commanded rotor speeds (rad/s) with motor dynamics.
        taut : bool, optional
            Force the mode; by default taut when ``|q| >= 1 - TAUT_TOL`` and the tension is >= 0.
        wind, force, torque, load_force : array_like, shape (3,) or (N, 3), optional
            World wind (m/s), world force on the quadrotor (N), body torque (N m), world force on
            the load (N).
        """
        single, x, u, d = self._batch(state, inputs, {"wind": wind, "force": force, "torque": torque,
                                                      "load_force": load_force})
        out = np.empty_like(x)
        for k in range(x.shape[0]):
            mode = self._mode(x[k], u[k], d, k) if taut is None else bool(taut)
            derivative_kernel(x[k], u[k], self.plant, d[0][k], d[1][k], d[2][k], d[3][k],
                              self.motor_dynamics, mode, out[k])
        return out[0] if single else out

    def _mode(self, x, u, d, k):
        if x[6] ** 2 + x[7] ** 2 + x[8] ** 2 < 1.0 - TAUT_TOL:
            return False
        scratch = np.empty_like(x)
        T = derivative_kernel(x, u, self.plant, d[0][k], d[1][k], d[2][k], d[3][k], self.motor_dynamics, True, scratch)
        return T >= 0.0

    def tension(self, state, inputs, *, wind=None, force=None, torque=None, load_force=None):
        """Cable tension (N) in the mode the state is in (0 when slack), shape () or (N,).

        Parameters
        ----------
        state, inputs, wind, force, torque, load_force
            As in :meth:`derivative`.
        """
        single, x, u, d = self._batch(state, inputs, {"wind": wind, "force": force, "torque": torque,
                                                      "load_force": load_force})
        T = np.zeros(x.shape[0])
        scratch = np.empty(x.shape[1])
        for k in range(x.shape[0]):
            if self._mode(x[k], u[k], d, k):
                T[k] = derivative_kernel(x[k], u[k], self.plant, d[0][k], d[1][k], d[2][k], d[3][k],
                                         self.motor_dynamics, True, scratch)
        return T[0] if single else T

    def step(self, state, inputs, dt: float, steps: int = 1, *, wind=None, force=None, torque=None, load_force=None):
        """Advance ``steps`` hybrid RK4 steps of ``dt`` (s) with the inputs held; shape like ``state``.

        Parameters
        ----------
        state, inputs, wind, force, torque, load_force
            As in :meth:`derivative`.
        dt : float
            Step (s), > 0.
        steps : int, optional
            Number of steps (default 1).
        """
        dt = check_positive("dt", dt)
        single, x, u, d = self._batch(state, inputs, {"wind": wind, "force": force, "torque": torque,
                                                      "load_force": load_force})
        out = np.empty_like(x)
        tension = np.empty(x.shape[0])
        step_batch(x, u, self.plant, d[0], d[1], d[2], d[3], self.motor_dynamics, dt, int(steps), out, tension)
        return out[0] if single else out

    def quad_state(self, state) -> np.ndarray:
        """Quadrotor states ``[x_Q, v_Q, quat, W_B]`` (:mod:`flatpilot.vehicles.layout`), shape (..., 13)."""
        x = check_array("state", state)
        L = self.params.cable_length
        return np.concatenate([x[..., LOAD_POS] - L * x[..., CABLE], x[..., LOAD_VEL] - L * x[..., CABLE_RATE],
                               x[..., QUAT], x[..., OMEGA]], axis=-1)

    def energy(self, state) -> np.ndarray:
        """Mechanical energy (J): both bodies' kinetic and potential energy and the rotation's, shape (...)."""
        x = check_array("state", state)
        p = self.params
        xq = self.quad_state(x)
        kin = 0.5 * p.load_mass * np.sum(x[..., LOAD_VEL] ** 2, -1) + 0.5 * p.quad.mass * np.sum(xq[..., 3:6] ** 2, -1)
        w = x[..., OMEGA]
        rot = 0.5 * np.einsum("...i,ij,...j->...", w, p.quad.inertia, w)
        pot = p.quad.gravity * (p.load_mass * x[..., 2] + p.quad.mass * xq[..., 2])
        return kin + rot + pot

    def momentum(self, state) -> np.ndarray:
        """Total linear momentum ``m_L v_L + m_Q v_Q`` (kg m/s), shape (..., 3)."""
        x = check_array("state", state)
        return self.params.load_mass * x[..., LOAD_VEL] + self.params.quad.mass * self.quad_state(x)[..., 3:6]


# ---- the control reference row -----------------------------------------------------------------
#: Length of a control reference row (what the payload controllers read at one time)::
#:
#:     [x_L, x_L', x_L'', x_L''', x_L'''' (15), psi, psi', psi'' (3), x_Q, v_Q (6),
#:      f b3 and its first two derivatives (9), m_Q L d/dt (q'.q') (1), m_Q L d^2/dt^2 ((q'.q') q) (3)]
#:
#: the load's flat outputs to snap, the heading, and from the flatness map the quadrotor's
#: position and velocity, the thrust vector (N, N/s, N/s^2, world frame) and derivatives of the
#: cable's centripetal term (N/s, N/s^2) that the cable controller feeds forward.
CONTROL_REF_DIM = 37
REF_LOAD = slice(0, 15)
REF_YAW = slice(15, 18)
REF_QUAD = slice(18, 24)
REF_THRUST = slice(24, 33)
REF_CENTRIPETAL = slice(33, 37)

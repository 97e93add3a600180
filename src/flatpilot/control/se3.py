"""Lee, Leok & McClamroch (CDC 2010) geometric tracking control on SE(3), written for z up.

With ``e_x = p - p_d``, ``e_v = v - v_d`` (world frame) and the reference's yaw giving
``b1d = [cos psi, sin psi, 0]``::

    A   = -k_x e_x - k_v e_v + m g e3 + m p_d''         (desired force, N, world)
    f   = A . R e3                                      (total thrust, N)
    b3d = A / |A|,  b2d = (b3d x b1d) / |b3d x b1d|,  R_d = [b2d x b3d, b2d, b3d]
    Psi = 1/2 tr(I - R_d^T R),  e_R = 1/2 vee(R_d^T R - R^T R_d),  e_W = w - R^T R_d W_d
    M   = -k_R e_R - k_W e_W + w x J w - J (hat(w) R^T R_d W_d - R^T R_d W_d')

``W_d`` and ``W_d'`` are exact: ``A'`` and ``A''`` use the reference jerk and snap and the
acceleration and jerk the model predicts from the current thrust and body rates
(``e_a = -g e3 + (f/m) R e3 - p_d''``, ``e_j = (f'/m) R e3 + (f/m) R hat(w) e3 - p_d'''``), the unit
vectors are differentiated twice in closed form, and ``hat(W_d) = R_d^T R_d'``,
``hat(W_d') = skew(R_d^T R_d'')``. Nothing is differenced.

Drag feed-forward. When the controller's model carries aerodynamic terms (parasitic drag, rotor
drag, induced inflow, translational lift: :mod:`flatpilot.vehicles.quadrotor`), the desired force
also cancels the force that model predicts at the reference velocity in still air, with the
current attitude and equal rotor speeds sharing the thrust: ``A <- A - R F_aero(R^T v_d)``
(:func:`expected_aero_force`); the predicted acceleration ``e_a`` includes it. The law does not
know the wind, and the drag's own rate of change is left out of ``A'`` and ``A''`` (it follows the
reference velocity, slowly next to the feedback terms). A model without aerodynamics
(``params.without_aerodynamics()``) gives Lee 2010's law bit for bit.

The paper's frame is z down (``m v' = m g e3 - f R e3``). Its quantities map to these by
``S = diag(1, -1, -1)`` (a half turn about x): ``p_up = S p_down``, ``R_up = S R_down S``,
``w_up = S w_down``, ``M_up = S M_down``; ``f``, ``Psi`` and ``|e_x|`` are unchanged. The paper's
example flies on total thrust and moments with no rotor model; its recovery from nearly upside
down starts with negative total thrust (about ``-m g``), and its yaw moments need rotor thrusts of
both signs. The tests reproduce it on the unconstrained wrench, as the paper does, and also in the
simulator, whose allocation keeps every rotor within ``[f_min, f_max]`` but gives roll and pitch
before collective thrust, so the vehicle still turns upright (then climbs back) when the law asks
for negative thrust. The paper's gains are :data:`LEE2010_GAINS`.

Large attitude errors. Lee 2010's ``e_R = sin(theta) n`` (rotation ``theta`` about ``n`` from
``R_d`` to ``R``) vanishes at 180 degrees, so exactly upside down is an equilibrium of the law and
near it the law turns slowly. Past 90 degrees ``e_R`` is held at unit magnitude along ``n``: the
attitude potential becomes ``1 - cos(theta)`` up to 90 degrees and ``theta - pi/2 + 1`` beyond, still
increasing in ``theta``, and ``-k_R e_R - k_W e_W`` is its gradient feedback with damping, so the
energy argument of the paper still gives decay away from the one antipodal point (where ``n`` is
chosen, SO(3) admitting no continuous choice). Up to 90 degrees the law is the paper's.

Degenerate cases are explicit, so the kernel never writes a non-finite number: when ``|A|`` is
(nearly) zero the current thrust axis is kept as ``b3d`` with zero rates; when ``b3d`` is (nearly)
parallel to ``b1d`` the body x (or y) axis, whichever is farther from ``b3d``, stands in for
``b1d``.

Derivatives of the reference. These controllers need position derivatives up to snap
(``needs = 4``). A reference advertises how many it provides with an optional integer attribute
``derivatives`` (default 4: position, velocity, acceleration, jerk, snap); see
:func:`flatpilot.control.check_reference`.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset, Quadrotor
>>> from flatpilot.control import SE3Controller
>>> p = preset("crazyflie")
>>> ctrl = SE3Controller(p)
>>> x = Quadrotor(p).hover_state([0.0, 0.0, 1.0])
>>> ref = np.zeros(18); ref[2] = 1.0
>>> np.allclose(ctrl.wrench(x, ref), [p.weight, 0, 0, 0, 0])
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from flatpilot.control.base import QuadController
from flatpilot.errors import InvalidInput, check_array
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.vehicles.layout import (
    FLAT_DIM, PLANT_AERO, PLANT_GRAVITY, PLANT_INERTIA, PLANT_K_THRUST, PLANT_MASS, STATE_DIM,
)
from flatpilot.vehicles.quadrotor import aero_wrench_at, rotmat_of_state

__all__ = ["SE3Controller", "se3_kernel", "desired_attitude", "expected_aero_force", "advance_integral",
           "LEE2010_GAINS", "INTEGRAL_SHARE"]

#: Lee, Leok & McClamroch (CDC 2010), numerical example: ``k_x = 16 m``, ``k_v = 5.6 m`` with the
#: paper's ``m = 4.34`` kg (N/m, N s/m), ``k_R = 8.81`` (N m/rad), ``k_Omega = 2.54`` (N m s/rad).
LEE2010_GAINS = {"k_x": 16.0 * 4.34, "k_v": 5.6 * 4.34, "k_R": 8.81, "k_Omega": 2.54}

#: Below this fraction of the weight, the desired force gives no thrust direction.
_FORCE_TINY = 1e-9
#: Below this ``|b3d x b1d|`` (sine of the angle), ``b1d`` gives no heading.
_CROSS_TINY = 1e-3
#: The integral term's share of the model's weight, per axis: ``|k_i I_j| <= INTEGRAL_SHARE m g``.
INTEGRAL_SHARE = 0.5


@dataclass(frozen=True, eq=False)
class SE3Controller(QuadController):
    """Lee geometric SE(3) tracking controller (kind ``"se3"``), gains as in the paper.

    Parameters
    ----------
    model : QuadrotorParams
    k_x : float, optional
        Position gain (N/m). Default ``m * 9`` (3 rad/s natural frequency). The paper's gains for
        the ``lee2010`` preset are :data:`LEE2010_GAINS` (``SE3Controller(p, **LEE2010_GAINS)``).
    k_v : float, optional
        Velocity gain (N s/m). Default ``m * 5.4`` (damping 0.9).
    k_R : float, optional
        Attitude gain (N m/rad). Default ``lambda_min(J) * 625`` (25 rad/s on the lightest axis).
    k_Omega : float, optional
        Angular-rate gain (N m s/rad). Default ``lambda_min(J) * 45``.
    k_i : float, optional
        Integral gain (N/(m s)) on the position error, default 0: Lee 2010's law, bit for bit.
        Positive, the desired force also carries ``-k_i I`` with ``I' = e_x`` (m s, world frame;
        the memory of the kernel), which removes the steady offset a constant disturbance leaves
        (wind the law does not know, a mass it does not know: ``Delta m g / k_x`` without it).
        Anti-windup: each component of ``k_i I`` is held within :data:`INTEGRAL_SHARE` of the
        model's weight, and ``I`` stops growing against that bound. The exact rates use
        ``I' = e_x`` and ``I'' = e_v`` (zero on a held component). At or above
        :meth:`integral_limit` (``k_x k_v / m``) the position loop is unstable: ``simulate`` and
        the scenario checks refuse it (:meth:`unstable_reason`).

    Examples
    --------
    >>> from flatpilot.vehicles import preset
    >>> SE3Controller(preset("lee2010"), **LEE2010_GAINS).gains_vector()   # 16 m, 5.6 m, 8.81, 2.54, no integral
    array([69.44 , 24.304,  8.81 ,  2.54 ,  0.   ])
    """

    k_x: float | None = None
    k_v: float | None = None
    k_R: float | None = None
    k_Omega: float | None = None
    k_i: float = 0.0

    kind: ClassVar[str] = "se3"
    gain_names: ClassVar[tuple[str, ...]] = ("k_x", "k_v", "k_R", "k_Omega", "k_i")
    zero_allowed: ClassVar[tuple[str, ...]] = ("k_i",)
    gain_length: ClassVar[int] = 1
    needs: ClassVar[int] = 4

    def unstable_reason(self):
        """Why the linearized position loop with integral action is unstable, or ``None`` (:meth:`integral_limit`)."""
        limit = self.integral_limit()
        if self.k_i < limit:
            return None
        return (f"k_i: {self.k_i:g} N/(m s) makes the position loop unstable; Routh-Hurwitz on "
                f"m s^3 + k_v s^2 + k_x s + k_i needs k_i < k_x k_v / m = {limit:g}")

    def integral_limit(self) -> float:
        """The largest stable ``k_i`` (exclusive) of the linearized position loop: ``k_x k_v / m`` (N/(m s)).

        Per axis about hover the position error obeys ``m s^3 + k_v s^2 + k_x s + k_i = 0``;
        Routh-Hurwitz gives stability exactly when ``k_i < k_x k_v / m``. The attitude loop's lag
        lowers the true bound.
        """
        return self.k_x * self.k_v / self.model.mass

    @staticmethod
    def default_gains(model) -> dict:
        """Gains scaled by the vehicle's mass (kg) and smallest principal inertia (kg m^2)."""
        j = float(np.linalg.eigvalsh(model.inertia).min())
        return {"k_x": model.mass * 9.0, "k_v": model.mass * 5.4, "k_R": j * 625.0, "k_Omega": j * 45.0}

    def loop_gains(self) -> np.ndarray:
        """``[k_x / m, k_v / m]`` and ``[k_R / J_i, k_Omega / J_i]`` per principal inertia, shape (4, 2)."""
        j = np.linalg.eigvalsh(self.model.inertia)
        m = self.model.mass
        return np.array([[self.k_x / m, self.k_v / m]] + [[self.k_R / ji, self.k_Omega / ji] for ji in j])

    def desired(self, states, refs):
        """The desired attitude and its exact body rates, for analysis and plots.

        Parameters
        ----------
        states : array_like, shape (N, 13) or (13,)
        refs : array_like, shape (N, 18) or (18,)

        Returns
        -------
        R_d : numpy.ndarray, shape (N, 3, 3) or (3, 3)
            Desired attitude (body to world).
        W_d, W_d_dot : numpy.ndarray, shape (N, 3) or (3,)
            ``vee(R_d^T R_d')`` (rad/s) and its time derivative (rad/s^2), desired body frame.
        """
        x = check_array("states", states)
        single = x.ndim == 1
        x = np.ascontiguousarray(np.atleast_2d(x)[:, :STATE_DIM])
        r = check_array("refs", refs)
        if r.shape[-1] != FLAT_DIM:
            raise InvalidInput(f"refs: expected last dimension {FLAT_DIM}, got {r.shape}")
        n = x.shape[0]
        r = np.ascontiguousarray(np.broadcast_to(r, (n, FLAT_DIM)))
        gains = np.ascontiguousarray(np.broadcast_to(self.gains_vector(), (n, self.gains_vector().size)))
        R_d, W, W1 = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
        se3_desired_batch(x, r, gains, self.packed_model(), R_d, W, W1)
        return (R_d[0], W[0], W1[0]) if single else (R_d, W, W1)


# ---- scalar 3-vector helpers (tuples: no allocation) -------------------------------------------
@nb.njit(**LOOP_KERNEL)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@nb.njit(**LOOP_KERNEL)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@nb.njit(**LOOP_KERNEL)
def _lin(a, x, b, y):
    """``a x + b y`` for scalars ``a, b`` and 3-tuples ``x, y``."""
    return (a * x[0] + b * y[0], a * x[1] + b * y[1], a * x[2] + b * y[2])


@nb.njit(**LOOP_KERNEL)
def _lin3(a, x, b, y, c, z):
    return (a * x[0] + b * y[0] + c * z[0], a * x[1] + b * y[1] + c * z[1], a * x[2] + b * y[2] + c * z[2])


@nb.njit(**LOOP_KERNEL)
def _unit(q, q1, q2):
    """``u = q / |q|`` and its first two time derivatives from ``q, q', q''``."""
    i1 = 1.0 / np.sqrt(_dot(q, q))
    i2 = i1 * i1
    i3 = i2 * i1
    s = _dot(q, q1)
    c = (_dot(q1, q1) + _dot(q, q2) - 3.0 * s * s * i2) * i3
    u = (i1 * q[0], i1 * q[1], i1 * q[2])
    u1 = _lin(i1, q1, -s * i3, q)
    u2 = _lin3(i1, q2, -2.0 * s * i3, q1, -c, q)
    return u, u1, u2


@nb.njit(**LOOP_KERNEL)
def _cross_d(a, a1, a2, b, b1, b2):
    """``a x b`` and its first two derivatives."""
    c = _cross(a, b)
    c1 = _lin(1.0, _cross(a1, b), 1.0, _cross(a, b1))
    c2 = _lin3(1.0, _cross(a2, b), 2.0, _cross(a1, b1), 1.0, _cross(a, b2))
    return c, c1, c2


@nb.njit(**LOOP_KERNEL)
def desired_attitude(A, A1, A2, psi, psi1, psi2, R, weight):
    """Desired frame ``R_d = [b1c, b2d, b3d]`` from the desired force and yaw, with ``W_d``, ``W_d'``.

    Parameters
    ----------
    A, A1, A2 : 3-tuples
        Desired force (N, world) and its first two time derivatives (N/s, N/s^2).
    psi, psi1, psi2 : float
        Yaw (rad) and its derivatives (rad/s, rad/s^2); ``b1d = [cos psi, sin psi, 0]``.
    R : 9-tuple
        Current attitude, row-major; its axes stand in when ``A`` or ``b1d`` is degenerate.
    weight : float
        ``m g`` (N), the scale of "nearly zero" force.

    Returns
    -------
    (b1c, b2d, b3d, W_d, W_d1) : 3-tuples
        Columns of ``R_d``, desired body rates (rad/s) and their derivative (rad/s^2), body frame.
    """
    z = (0.0, 0.0, 0.0)
    if _dot(A, A) > (_FORCE_TINY * weight) ** 2:
        b3, b31, b32 = _unit(A, A1, A2)
    else:
        b3, b31, b32 = (R[2], R[5], R[8]), z, z
    c, s = np.cos(psi), np.sin(psi)
    b1 = (c, s, 0.0)
    b11 = (-s * psi1, c * psi1, 0.0)
    b12 = (-s * psi2 - c * psi1 * psi1, c * psi2 - s * psi1 * psi1, 0.0)
    C, C1, C2 = _cross_d(b3, b31, b32, b1, b11, b12)
    if _dot(C, C) < _CROSS_TINY * _CROSS_TINY:
        ex, ey = (R[0], R[3], R[6]), (R[1], R[4], R[7])
        cx, cy = _cross(b3, ex), _cross(b3, ey)
        alt = ex if _dot(cx, cx) >= _dot(cy, cy) else ey
        C, C1, C2 = _cross_d(b3, b31, b32, alt, z, z)
    b2, b21, b22 = _unit(C, C1, C2)
    a, a1, a2 = _cross_d(b2, b21, b22, b3, b31, b32)
    # hat(W) = R_d^T R_d' and R_d^T R_d'' = hat(W') + hat(W)^2 for the orthonormal columns (a, b2, b3)
    W = (_dot(b3, b21), _dot(a, b31), _dot(b2, a1))
    W1 = (_dot(b3, b22) - W[1] * W[2], _dot(a, b32) - W[2] * W[0], _dot(b2, a2) - W[0] * W[1])
    return a, b2, b3, W, W1


@nb.njit(**LOOP_KERNEL)
def _large_angle_error(d1, d2, d3, c0, c1, c2, cos_angle, eR):
    """``e_R`` past 90 degrees of attitude error: the unit rotation axis ``n`` of ``R_d^T R``.

    Lee 2010's ``e_R = sin(theta) n`` fades to zero as the error ``theta`` nears 180 degrees (and is
    exactly zero upside down, an equilibrium of the law). Past 90 degrees, where ``sin`` would start
    to fall, its magnitude is held at 1 (continuous at 90 degrees). ``n`` comes from the symmetric
    part ``S = cos(theta) I + (1 - cos(theta)) n n^T``, well conditioned there, and takes the sign of
    ``eR`` (any sign when ``eR`` is zero: exactly inverted, the one point where no continuous choice
    exists on SO(3)).
    """
    E = ((_dot(d1, c0), _dot(d1, c1), _dot(d1, c2)), (_dot(d2, c0), _dot(d2, c1), _dot(d2, c2)),
         (_dot(d3, c0), _dot(d3, c1), _dot(d3, c2)))
    scale = 1.0 / (1.0 - cos_angle)
    k = 0
    best = -1.0
    for i in range(3):
        nn = (E[i][i] - cos_angle) * scale
        if nn > best:
            best, k = nn, i
    col = (0.5 * (E[0][k] + E[k][0]) * scale, 0.5 * (E[1][k] + E[k][1]) * scale, 0.5 * (E[2][k] + E[k][2]) * scale)
    col = (col[0] - (cos_angle * scale if k == 0 else 0.0), col[1] - (cos_angle * scale if k == 1 else 0.0),
           col[2] - (cos_angle * scale if k == 2 else 0.0))
    inv = 1.0 / np.sqrt(_dot(col, col))
    sign = -1.0 if _dot(col, eR) < 0.0 else 1.0
    return (sign * inv * col[0], sign * inv * col[1], sign * inv * col[2])


@nb.njit(**LOOP_KERNEL)
def attitude_moment(R, w, d1, d2, d3, f1, f2, f3, W, W1, kR, kW, J, scaled, out):
    """Attitude errors against ``R_d`` (columns ``d1..d3``) and the moment, written to ``out[1:5]``.

    ``M = u + w x J w - J (hat(w) R^T F W - R^T F W')`` with the feedback ``u = -kR e_R - kW e_W``
    (per-axis 3-tuples of gains; N m, or rad/s^2 multiplied by ``J`` when ``scaled``),
    ``e_W = w - R^T F W``. The feed-forward ``W, W'`` are the body rates (rad/s) and angular
    acceleration (rad/s^2) of the frame ``F`` with columns ``f1..f3`` (``R_d`` itself for SE(3)).
    ``J`` is the row-major inertia (kg m^2). ``out[4]`` gets ``Psi(R, R_d)``.

    Past 90 degrees of attitude error ``e_R`` is the unit rotation axis (:func:`_large_angle_error`)
    instead of Lee 2010's ``sin(theta) n``, so the law turns an inverted vehicle upright at full
    attitude gain instead of resting on the upside-down equilibrium (where ``e_R = 0``).
    """
    c0, c1, c2 = (R[0], R[3], R[6]), (R[1], R[4], R[7]), (R[2], R[5], R[8])
    eR = (0.5 * (_dot(d3, c1) - _dot(d2, c2)), 0.5 * (_dot(d1, c2) - _dot(d3, c0)),
          0.5 * (_dot(d2, c0) - _dot(d1, c1)))
    cos_angle = 0.5 * (_dot(d1, c0) + _dot(d2, c1) + _dot(d3, c2) - 1.0)
    if cos_angle < 0.0:
        eR = _large_angle_error(d1, d2, d3, c0, c1, c2, cos_angle, eR)
    # R^T F W for the feed-forward frame F = [f1 f2 f3]: component i is c_i . (F W)
    FW = _lin3(W[0], f1, W[1], f2, W[2], f3)
    FW1 = _lin3(W1[0], f1, W1[1], f2, W1[2], f3)
    wd = (_dot(c0, FW), _dot(c1, FW), _dot(c2, FW))
    wd1 = (_dot(c0, FW1), _dot(c1, FW1), _dot(c2, FW1))
    Jw = (J[0] * w[0] + J[1] * w[1] + J[2] * w[2], J[3] * w[0] + J[4] * w[1] + J[5] * w[2],
          J[6] * w[0] + J[7] * w[1] + J[8] * w[2])
    gyro = _cross(w, Jw)
    k = _cross(w, wd)
    u = (-kR[0] * eR[0] - kW[0] * (w[0] - wd[0]), -kR[1] * eR[1] - kW[1] * (w[1] - wd[1]),
         -kR[2] * eR[2] - kW[2] * (w[2] - wd[2]))
    # h = hat(w) R^T F W - R^T F W', minus the feedback when it is in acceleration units
    h = (k[0] - wd1[0], k[1] - wd1[1], k[2] - wd1[2])
    if scaled:
        h = (h[0] - u[0], h[1] - u[1], h[2] - u[2])
        u = (0.0, 0.0, 0.0)
    out[1] = u[0] + gyro[0] - (J[0] * h[0] + J[1] * h[1] + J[2] * h[2])
    out[2] = u[1] + gyro[1] - (J[3] * h[0] + J[4] * h[1] + J[5] * h[2])
    out[3] = u[2] + gyro[2] - (J[6] * h[0] + J[7] * h[1] + J[8] * h[2])
    out[4] = 0.5 * (3.0 - _dot(d1, c0) - _dot(d2, c1) - _dot(d3, c2))


@nb.njit(**LOOP_KERNEL)
def expected_aero_force(x, ref, A, R, model):
    """World-frame aerodynamic force (N) the model expects at the reference velocity, a 3-tuple.

    The body airspeed is ``R^T v_d`` (still air: the law does not know the wind), the body rates
    are the state's, and each rotor turns at the speed that shares the thrust ``A . R e3``
    equally (``sqrt(f / (4 k_thrust))``). Zero, without arithmetic, for a model with no
    aerodynamic terms (``PLANT_AERO`` 0).
    """
    if model[PLANT_AERO] == 0.0:
        return 0.0, 0.0, 0.0
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    vx, vy, vz = ref[3], ref[4], ref[5]
    airspeed = (r00 * vx + r10 * vy + r20 * vz, r01 * vx + r11 * vy + r21 * vz, r02 * vx + r12 * vy + r22 * vz)
    kt = model[PLANT_K_THRUST]
    thrust = A[0] * r02 + A[1] * r12 + A[2] * r22
    w = np.sqrt(max(thrust, 0.0) / (4.0 * kt)) if kt > 0.0 else 0.0
    fx, fy, fz, _, _, _ = aero_wrench_at(airspeed, (x[10], x[11], x[12]), (w, w, w, w), model)
    return (r00 * fx + r01 * fy + r02 * fz, r10 * fx + r11 * fy + r12 * fz, r20 * fx + r21 * fy + r22 * fz)


@nb.njit(**LOOP_KERNEL)
def _integral_rate(held, e):
    """``I'`` of one component: the error, or 0 while the component is held at its bound."""
    return 0.0 if held else e


@nb.njit(**LOOP_KERNEL)
def _integral_terms(ex, ev, gains, model, memory):
    """The integral force ``-k_i I`` (N) and its first two derivatives, 3-tuples each."""
    ki = gains[4]
    if ki == 0.0:
        z = (0.0, 0.0, 0.0)
        return z, z, z
    bound = INTEGRAL_SHARE * model[PLANT_MASS] * model[PLANT_GRAVITY] / ki
    held = (abs(memory[0]) >= bound and memory[0] * ex[0] > 0.0, abs(memory[1]) >= bound and memory[1] * ex[1] > 0.0,
            abs(memory[2]) >= bound and memory[2] * ex[2] > 0.0)
    F = (-ki * memory[0], -ki * memory[1], -ki * memory[2])
    F1 = (-ki * _integral_rate(held[0], ex[0]), -ki * _integral_rate(held[1], ex[1]),
          -ki * _integral_rate(held[2], ex[2]))
    F2 = (-ki * _integral_rate(held[0], ev[0]), -ki * _integral_rate(held[1], ev[1]),
          -ki * _integral_rate(held[2], ev[2]))
    return F, F1, F2


@nb.njit(**LOOP_KERNEL)
def advance_integral(x, ref, bounds, memory, dt):
    """``I += e_x dt`` (forward Euler over the step, m s, world), component ``i`` held within ``+-bounds[i]``.

    ``x`` and ``ref`` start with the position and its reference; ``bounds`` is a 3-tuple (m s).
    """
    for i in range(3):
        memory[i] = min(max(memory[i] + (x[i] - ref[i]) * dt, -bounds[i]), bounds[i])


@nb.njit(**LOOP_KERNEL)
def _integrate(x, ref, gains, model, memory, dt):
    """Advance ``I`` over the step, each component within ``INTEGRAL_SHARE m g / k_i``."""
    ki = gains[4]
    if ki == 0.0 or dt == 0.0:
        return
    bound = INTEGRAL_SHARE * model[PLANT_MASS] * model[PLANT_GRAVITY] / ki
    advance_integral(x, ref, (bound, bound, bound), memory, dt)


@nb.njit(**LOOP_KERNEL)
def _se3_targets(x, ref, gains, model, memory):
    """Thrust (N), attitude ``R`` (9-tuple) and the desired frame with its exact rates."""
    m, g = model[PLANT_MASS], model[PLANT_GRAVITY]
    kx, kv = gains[0], gains[1]
    R = rotmat_of_state(x)
    b3 = (R[2], R[5], R[8])
    w = (x[10], x[11], x[12])
    ex = (x[0] - ref[0], x[1] - ref[1], x[2] - ref[2])
    ev = (x[3] - ref[3], x[4] - ref[4], x[5] - ref[5])
    ad = (ref[6], ref[7], ref[8])
    Fi, Fi1, Fi2 = _integral_terms(ex, ev, gains, model, memory)
    A = (-kx * ex[0] - kv * ev[0] + m * ad[0] + Fi[0], -kx * ex[1] - kv * ev[1] + m * ad[1] + Fi[1],
         -kx * ex[2] - kv * ev[2] + m * (g + ad[2]) + Fi[2])
    # drag feed-forward: the rotors also push against the aerodynamic force expected on the path
    D = expected_aero_force(x, ref, A, R, model)
    A = (A[0] - D[0], A[1] - D[1], A[2] - D[2])
    f = _dot(A, b3)
    # b3' = R hat(w) e3 = w_y R e1 - w_x R e2
    b3dot = (w[1] * R[0] - w[0] * R[1], w[1] * R[3] - w[0] * R[4], w[1] * R[6] - w[0] * R[7])
    fm = f / m
    ea = (fm * b3[0] + D[0] / m - ad[0], fm * b3[1] + D[1] / m - ad[1], fm * b3[2] + D[2] / m - g - ad[2])
    A1 = (-kx * ev[0] - kv * ea[0] + m * ref[9] + Fi1[0], -kx * ev[1] - kv * ea[1] + m * ref[10] + Fi1[1],
          -kx * ev[2] - kv * ea[2] + m * ref[11] + Fi1[2])
    fdot = _dot(A1, b3) + _dot(A, b3dot)
    jerk = _lin(fdot / m, b3, fm, b3dot)
    A2 = (-kx * ea[0] - kv * (jerk[0] - ref[9]) + m * ref[12] + Fi2[0],
          -kx * ea[1] - kv * (jerk[1] - ref[10]) + m * ref[13] + Fi2[1],
          -kx * ea[2] - kv * (jerk[2] - ref[11]) + m * ref[14] + Fi2[2])
    d1, d2, d3, W, W1 = desired_attitude(A, A1, A2, ref[15], ref[16], ref[17], R, m * g)
    return f, R, w, d1, d2, d3, W, W1


@nb.njit(**LOOP_KERNEL)
def se3_kernel(x, ref, gains, model, memory, dt, out):
    """Compiled :class:`SE3Controller` law; ``gains = [k_x, k_v, k_R, k_Omega, k_i]`` (5,).

    ``x`` (13,) state, ``ref`` (18,) flat reference, ``model`` (PLANT_DIM,) packed parameters,
    ``memory`` (3,) the position-error integral ``I`` (m s, world), advanced over ``dt`` (s) after
    the command (``dt = 0``: no update); writes ``[F, Mx, My, Mz, Psi]`` into ``out`` (5,).
    """
    f, R, w, d1, d2, d3, W, W1 = _se3_targets(x, ref, gains, model, memory)
    _integrate(x, ref, gains, model, memory, dt)
    kR = (gains[2], gains[2], gains[2])
    kW = (gains[3], gains[3], gains[3])
    out[0] = f
    attitude_moment(R, w, d1, d2, d3, d1, d2, d3, W, W1, kR, kW, model[PLANT_INERTIA:PLANT_INERTIA + 9], False, out)


@nb.njit(cache=True, error_model="numpy")
def se3_desired_batch(states, refs, gains, model, R_d, W_d, W_d1):
    """Desired attitudes ``R_d`` (N, 3, 3) and their exact body rates ``W_d``, ``W_d'`` (N, 3)."""
    memory = np.zeros(3)
    for n in range(states.shape[0]):
        _, _, _, d1, d2, d3, W, W1 = _se3_targets(states[n], refs[n], gains[n], model, memory)
        for i in range(3):
            R_d[n, i, 0], R_d[n, i, 1], R_d[n, i, 2] = d1[i], d2[i], d3[i]
            W_d[n, i], W_d1[n, i] = W[i], W1[i]

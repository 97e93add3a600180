"""Mellinger & Kumar (ICRA 2011) nonlinear SO(3) controller, z up, with exact flatness feed-forward.

Position loop with per-axis gains in acceleration units (1/s^2, 1/s)::

    a_c  = p_T'' + K_d (v_T - v) + K_p (p_T - p)
    F_d  = m (a_c + g e3),   u1 = F_d . R e3
    z_Bd = F_d / |F_d|,  x_C = [cos psi_T, sin psi_T, 0],  y_Bd = z_Bd x x_C / |.|,  R_d = [y_Bd x z_Bd, y_Bd, z_Bd]

Attitude loop on the full rotation (no small-angle step), per-axis gains in 1/s^2 and 1/s
scaled by the inertia::

    e_R = 1/2 vee(R_d^T R - R^T R_d),  e_w = w - R^T R_T w_T
    M   = J (-K_R e_R - K_w e_w) + w x J w - J (hat(w) R^T R_T w_T - R^T R_T w_T')

The feed-forward ``R_T``, ``w_T``, ``w_T'`` is the attitude, body rates and angular acceleration
of the *reference* itself through the flatness map (thrust direction ``p_T'' + g e3``, yaw
``psi_T``), computed exactly from its jerk and snap. Unlike :class:`~flatpilot.control.SE3Controller`
it does not differentiate the feedback terms; on the reference (zero error) both controllers give
the same wrench. ``Psi`` is reported against ``R_d``. Both subtract the aerodynamic force their model
expects at the reference velocity from ``F_d`` and from the reference's thrust direction
(:func:`flatpilot.control.se3.expected_aero_force`); without aerodynamics in the model the law is
Mellinger & Kumar's exactly.

The reference needs position derivatives up to snap (``needs = 4``; a reference's optional
``derivatives`` attribute, see :func:`flatpilot.control.check_reference`). Degenerate thrust
directions and headings are handled as in :mod:`flatpilot.control.se3`.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset, Quadrotor
>>> from flatpilot.control import SO3Controller
>>> p = preset("hummingbird")
>>> x = Quadrotor(p).hover_state([0.0, 0.0, 1.0])
>>> ref = np.zeros(18); ref[2] = 1.0
>>> np.allclose(SO3Controller(p).wrench(x, ref), [p.weight, 0, 0, 0, 0])
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numba as nb
import numpy as np

from flatpilot.control.base import QuadController
from flatpilot.control.se3 import (INTEGRAL_SHARE, advance_integral, attitude_moment, desired_attitude,
                                   expected_aero_force)
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.vehicles.layout import PLANT_GRAVITY, PLANT_INERTIA, PLANT_MASS
from flatpilot.vehicles.quadrotor import rotmat_of_state

__all__ = ["SO3Controller", "so3_kernel"]


@dataclass(frozen=True, eq=False)
class SO3Controller(QuadController):
    """Mellinger-Kumar SO(3) controller (kind ``"so3"``); gains in acceleration units, per axis.

    Parameters
    ----------
    model : QuadrotorParams
    kp_position, kd_position : array_like, shape (3,) or scalar
        Position gains (1/s^2, 1/s) per world axis. Default 3 rad/s, damping 0.9 on x, y and
        4 rad/s, damping 1 on z.
    kp_attitude, kd_attitude : array_like, shape (3,) or scalar
        Attitude gains (1/s^2, 1/s) per body axis, multiplied by ``J``. Default 25 rad/s, damping
        0.9 on roll and pitch, 12 rad/s, damping 1 on yaw.
    ki_position : array_like, shape (3,) or scalar
        Integral gains (1/s^3) per world axis, default 0 (Mellinger & Kumar's law): positive, the
        commanded acceleration also carries ``-K_i I`` with ``I' = e_x`` (m s; the kernel's memory),
        each component of ``K_i I`` held within ``INTEGRAL_SHARE g``
        (:data:`flatpilot.control.se3.INTEGRAL_SHARE`). The feed-forward is the reference's, so
        the integral does not enter it. Stable (linearized, per axis) only below
        ``kp_position kd_position`` (:meth:`unstable_reason`).

    Examples
    --------
    >>> from flatpilot.vehicles import preset
    >>> SO3Controller(preset("crazyflie"), kp_position=4.0).kp_position
    array([4., 4., 4.])
    """

    kp_position: np.ndarray = field(default_factory=lambda: np.array([9.0, 9.0, 16.0]))
    kd_position: np.ndarray = field(default_factory=lambda: np.array([5.4, 5.4, 8.0]))
    kp_attitude: np.ndarray = field(default_factory=lambda: np.array([625.0, 625.0, 144.0]))
    kd_attitude: np.ndarray = field(default_factory=lambda: np.array([45.0, 45.0, 24.0]))
    ki_position: np.ndarray = field(default_factory=lambda: np.zeros(3))

    kind: ClassVar[str] = "so3"
    gain_names: ClassVar[tuple[str, ...]] = ("kp_position", "kd_position", "kp_attitude", "kd_attitude",
                                             "ki_position")
    zero_allowed: ClassVar[tuple[str, ...]] = ("ki_position",)
    needs: ClassVar[int] = 4

    def unstable_reason(self):
        """Why an axis of the linearized position loop is unstable (``ki >= kp kd``: Routh-Hurwitz), or ``None``."""
        limit = self.kp_position * self.kd_position
        bad = np.flatnonzero(self.ki_position >= limit)
        if not bad.size:
            return None
        i = int(bad[0])
        return (f"ki_position: {self.ki_position[i]:g} 1/s^3 on axis {'xyz'[i]} makes the position loop unstable; "
                f"Routh-Hurwitz on s^3 + kd s^2 + kp s + ki needs ki < kp kd = {limit[i]:g}")


@nb.njit(**LOOP_KERNEL)
def so3_kernel(x, ref, gains, model, memory, dt, out):
    """Compiled :class:`SO3Controller` law; ``gains`` as :meth:`SO3Controller.gains_vector` (15,).

    ``x`` (13,), ``ref`` (18,), ``model`` (PLANT_DIM,), ``memory`` (3,) the position-error integral
    (m s), advanced over ``dt`` after the command; writes ``[F, Mx, My, Mz, Psi]`` to ``out``.
    """
    m, g = model[PLANT_MASS], model[PLANT_GRAVITY]
    R = rotmat_of_state(x)
    w = (x[10], x[11], x[12])
    z = (0.0, 0.0, 0.0)
    F = (m * (ref[6] + gains[3] * (ref[3] - x[3]) + gains[0] * (ref[0] - x[0])),
         m * (ref[7] + gains[4] * (ref[4] - x[4]) + gains[1] * (ref[1] - x[1])),
         m * (g + ref[8] + gains[5] * (ref[5] - x[5]) + gains[2] * (ref[2] - x[2])))
    if gains[12] != 0.0 or gains[13] != 0.0 or gains[14] != 0.0:
        F = (F[0] - m * gains[12] * memory[0], F[1] - m * gains[13] * memory[1], F[2] - m * gains[14] * memory[2])
        if dt != 0.0:
            share = INTEGRAL_SHARE * g
            bounds = (share / gains[12] if gains[12] > 0.0 else 0.0, share / gains[13] if gains[13] > 0.0 else 0.0,
                      share / gains[14] if gains[14] > 0.0 else 0.0)
            advance_integral(x, ref, bounds, memory, dt)
    D = expected_aero_force(x, ref, F, R, model)  # drag feed-forward, as in SE3Controller
    F = (F[0] - D[0], F[1] - D[1], F[2] - D[2])
    out[0] = F[0] * R[2] + F[1] * R[5] + F[2] * R[8]
    d1, d2, d3, _, _ = desired_attitude(F, z, z, ref[15], 0.0, 0.0, R, m * g)
    A = (m * ref[6] - D[0], m * ref[7] - D[1], m * (g + ref[8]) - D[2])
    A1 = (m * ref[9], m * ref[10], m * ref[11])
    A2 = (m * ref[12], m * ref[13], m * ref[14])
    t1, t2, t3, W, W1 = desired_attitude(A, A1, A2, ref[15], ref[16], ref[17], R, m * g)
    kR = (gains[6], gains[7], gains[8])
    kW = (gains[9], gains[10], gains[11])
    attitude_moment(R, w, d1, d2, d3, t1, t2, t3, W, W1, kR, kW, model[PLANT_INERTIA:PLANT_INERTIA + 9], True, out)

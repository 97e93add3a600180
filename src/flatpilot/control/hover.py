"""Linearized hover / trajectory PD with feed-forward (seeds 000 and 001), Z-X-Y Euler angles.

Position loop: ``a_c = a_T + K_d (v_T - v) + K_p (p_T - p)`` (per axis). Near hover, with yaw
``psi_T``::

    phi_c   = (a_c1 sin psi_T - a_c2 cos psi_T) / g
    theta_c = (a_c1 cos psi_T + a_c2 sin psi_T) / g
    F       = m (g + a_c3)

Attitude loop on Z-X-Y angles ``(phi, theta, psi)`` of the current attitude and body rates
``w = [p, q, r]``, commanded rates ``[0, 0, psi_T']``::

    M = J [k_p_phi (phi_c - phi) + k_d_phi (0 - p),
           k_p_theta (theta_c - theta) + k_d_theta (0 - q),
           k_p_psi wrap(psi_T - psi) + k_d_psi (psi_T' - r)]

Gains are in acceleration units (1/s^2, 1/s), so they carry across vehicles: each axis of the
linearized loop is ``e'' + k_d e' + k_p e = 0`` with natural frequency ``sqrt(k_p)`` and damping
``k_d / (2 sqrt(k_p))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numba as nb
import numpy as np

from flatpilot.control.base import QuadController
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.vehicles.layout import PLANT_GRAVITY, PLANT_INERTIA, PLANT_MASS
from flatpilot.vehicles.quadrotor import rotmat_of_state

__all__ = ["HoverPD"]


@dataclass(frozen=True, eq=False)
class HoverPD(QuadController):
    """Feed-forward + PD about hover (seed 001's path following and attitude control).

    Parameters
    ----------
    model : QuadrotorParams
    kp_position, kd_position : array_like, shape (3,)
        Position gains (1/s^2, 1/s), per world axis.
    kp_attitude, kd_attitude : array_like, shape (3,)
        Roll, pitch, yaw gains (1/s^2, 1/s).

    Examples
    --------
    >>> import numpy as np
    >>> from flatpilot.vehicles import preset, Quadrotor
    >>> from flatpilot.control import HoverPD
    >>> p = preset("crazyflie")
    >>> ctrl = HoverPD(p)
    >>> x = Quadrotor(p).hover_state([0, 0, 1.0])
    >>> ref = np.zeros(18); ref[2] = 1.0
    >>> np.allclose(ctrl.wrench(x, ref), [p.weight, 0, 0, 0, 0])
    True
    """

    kp_position: np.ndarray = field(default_factory=lambda: np.array([7.5, 7.5, 12.0]))
    kd_position: np.ndarray = field(default_factory=lambda: np.array([4.4, 4.4, 5.6]))
    kp_attitude: np.ndarray = field(default_factory=lambda: np.array([250.0, 250.0, 60.0]))
    kd_attitude: np.ndarray = field(default_factory=lambda: np.array([25.0, 25.0, 12.0]))

    kind: ClassVar[str] = "hover"
    gain_names: ClassVar[tuple[str, ...]] = ("kp_position", "kd_position", "kp_attitude", "kd_attitude")
    needs: ClassVar[int] = 2

    def closed_loop_poles(self) -> dict:
        """Poles of the hover linearization in closed loop, per channel (complex arrays, 1/s).

        ``x`` and ``y``: the position PD nested around the pitch / roll PD (``x'' = g theta``,
        ``y'' = -g phi`` at zero yaw), ``s^4 + k_d,att s^3 + k_p,att s^2 + k_p,att k_d s + k_p,att k_p``;
        ``z`` and ``yaw``: ``s^2 + k_d s + k_p``. With a fast attitude loop the slow pair of ``x``
        and ``y`` approaches the roots of ``s^2 + k_d s + k_p``.

        Examples
        --------
        >>> from flatpilot.vehicles import preset
        >>> poles = HoverPD(preset("crazyflie")).closed_loop_poles()
        >>> bool(all((p.real < 0).all() for p in poles.values()))
        True
        """
        kp, kd, ka, kb = self.kp_position, self.kd_position, self.kp_attitude, self.kd_attitude
        lateral = lambda i, j: np.roots([1.0, kb[j], ka[j], ka[j] * kd[i], ka[j] * kp[i]]).astype(complex)  # noqa: E731
        return {"x": lateral(0, 1), "y": lateral(1, 0),
                "z": np.roots([1.0, kd[2], kp[2]]).astype(complex), "yaw": np.roots([1.0, kb[2], ka[2]]).astype(complex)}


@nb.njit(**LOOP_KERNEL)
def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@nb.njit(**LOOP_KERNEL)
def hover_pd_kernel(x, ref, gains, model, out):
    """Compiled :class:`HoverPD` law; ``gains`` as :meth:`HoverPD.gains_vector` (12,)."""
    m, g = model[PLANT_MASS], model[PLANT_GRAVITY]
    J = model[PLANT_INERTIA:PLANT_INERTIA + 9]
    a0 = ref[6] + gains[3] * (ref[3] - x[3]) + gains[0] * (ref[0] - x[0])
    a1 = ref[7] + gains[4] * (ref[4] - x[4]) + gains[1] * (ref[1] - x[1])
    a2 = ref[8] + gains[5] * (ref[5] - x[5]) + gains[2] * (ref[2] - x[2])
    psi_t, r_t = ref[15], ref[16]
    s, c = np.sin(psi_t), np.cos(psi_t)
    phi_c = (a0 * s - a1 * c) / g
    theta_c = (a0 * c + a1 * s) / g
    R = rotmat_of_state(x)
    phi = np.arcsin(min(max(R[7], -1.0), 1.0))
    theta = np.arctan2(-R[6], R[8])
    psi = np.arctan2(-R[1], R[4])
    e0 = gains[6] * (phi_c - phi) - gains[9] * x[10]
    e1 = gains[7] * (theta_c - theta) - gains[10] * x[11]
    e2 = gains[8] * _wrap(psi_t - psi) + gains[11] * (r_t - x[12])
    out[0] = m * (g + a2)
    out[1] = J[0] * e0 + J[1] * e1 + J[2] * e2
    out[2] = J[3] * e0 + J[4] * e1 + J[5] * e2
    out[3] = J[6] * e0 + J[7] * e1 + J[8] * e2
    # Psi against the commanded attitude R_c = Rz(psi_t) Rx(phi_c) Ry(theta_c)
    cf, sf, ct, st = np.cos(phi_c), np.sin(phi_c), np.cos(theta_c), np.sin(theta_c)
    tr = ((c * ct - sf * s * st) * R[0] - cf * s * R[1] + (c * st + ct * sf * s) * R[2]
          + (ct * s + c * sf * st) * R[3] + cf * c * R[4] + (s * st - ct * sf * c) * R[5]
          - cf * st * R[6] + sf * R[7] + cf * ct * R[8])
    out[4] = 0.5 * (3.0 - tr)

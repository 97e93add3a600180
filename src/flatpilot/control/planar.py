"""Nested PD for the planar quadrotor (seed 000); the model is :mod:`flatpilot.vehicles.planar`.

The model and its hover linearization (``y'' = -g phi``, ``z'' = -g + u1 / m``,
``phi'' = u2 / I_xx``; state ``[y, z, phi, y', z', phi']``, input ``[u1, u2]``) are in
:mod:`flatpilot.vehicles.planar`, re-exported here.

Nested PD (the notes' "control equations", with velocities where the OCR shows accelerations)::

    u1    = m (g + z_T'' + K_dz (z_T' - z') + K_pz (z_T - z))
    phi_c = -(y_T'' + K_dy (y_T' - y') + K_py (y_T - y)) / g
    u2    = I_xx (phi_c'' + K_pphi (phi_c - phi) + K_dphi (phi_c' - phi'))

with the reference feed-forward ``phi_c' = -y_T''' / g``, ``phi_c'' = -y_T'''' / g``. About hover the
closed loop splits into ``s^2 + K_dz s + K_pz`` (height) and the lateral-roll quartic
``s^4 + K_dphi s^3 + K_pphi s^2 + K_pphi K_dy s + K_pphi K_py``. With positive gains, Routh-Hurwitz
says the quartic is Hurwitz exactly when ``K_pphi K_dy (K_dphi - K_dy) > K_dphi^2 K_py``
(:meth:`PlanarPD.gain_conditions`); positive gains alone are not enough.

Planar reference, shape ``(8,)`` or ``(K, 8)``: ``[y, z, y', z', y'', z'', y''', y'''']``;
:func:`planar_reference` takes it from a 3-D flat reference (its y and z axes).

Examples
--------
>>> from flatpilot.control.planar import PlanarQuadrotor, PlanarPD
>>> ctrl = PlanarPD(PlanarQuadrotor(mass=0.18, inertia_xx=2.5e-4))
>>> ctrl.gain_conditions()["stable"], ctrl.is_hurwitz()
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.vehicles.planar import PLANAR_STATE_DIM, PlanarQuadrotor, check_state

__all__ = ["PlanarQuadrotor", "PlanarPD", "planar_reference", "PLANAR_STATE_DIM", "PLANAR_REF_DIM"]

PLANAR_REF_DIM = 8


@dataclass(frozen=True)
class PlanarPD:
    """Nested PD for the planar quadrotor (seed 000); gains in acceleration units.

    Parameters
    ----------
    model : PlanarQuadrotor
    kp_y, kd_y : float
        Lateral gains (1/s^2, 1/s).
    kp_z, kd_z : float
        Height gains (1/s^2, 1/s).
    kp_phi, kd_phi : float
        Roll gains (1/s^2, 1/s).
    """

    model: PlanarQuadrotor
    kp_y: float = 4.0
    kd_y: float = 3.0
    kp_z: float = 16.0
    kd_z: float = 8.0
    kp_phi: float = 400.0
    kd_phi: float = 40.0

    GAINS = ("kp_y", "kd_y", "kp_z", "kd_z", "kp_phi", "kd_phi")

    def __post_init__(self):
        if not isinstance(self.model, PlanarQuadrotor):
            raise InvalidInput(f"model: expected PlanarQuadrotor, got {type(self.model).__name__}")
        for name in self.GAINS:
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))

    def control(self, state, reference) -> np.ndarray:
        """The control law.

        Parameters
        ----------
        state : array_like, shape (..., 6)
        reference : array_like, shape (..., 8)
            ``[y, z, y', z', y'', z'', y''', y'''']`` (m, m/s, m/s^2, m/s^3, m/s^4).

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            ``[u1, u2]`` (N, N m).
        """
        x = check_state(state)
        r = check_array("reference", reference)
        if r.shape[-1:] != (PLANAR_REF_DIM,):
            raise InvalidInput(f"reference: expected shape (..., {PLANAR_REF_DIM}), got {r.shape}")
        m, g = self.model.mass, self.model.gravity
        u1 = m * (g + r[..., 5] + self.kd_z * (r[..., 3] - x[..., 4]) + self.kp_z * (r[..., 1] - x[..., 1]))
        phi_c = -(r[..., 4] + self.kd_y * (r[..., 2] - x[..., 3]) + self.kp_y * (r[..., 0] - x[..., 0])) / g
        u2 = self.model.inertia_xx * (-r[..., 7] / g + self.kp_phi * (phi_c - x[..., 2])
                                      + self.kd_phi * (-r[..., 6] / g - x[..., 5]))
        return np.stack(np.broadcast_arrays(u1, u2), axis=-1)

    def gain_matrix(self) -> np.ndarray:
        """``K`` (2, 6) of the law about hover with a zero reference: ``u - u_hover = K x``."""
        m, I, g = self.model.mass, self.model.inertia_xx, self.model.gravity
        K = np.zeros((2, 6))
        K[0, 1], K[0, 4] = -m * self.kp_z, -m * self.kd_z
        K[1, 0], K[1, 3] = I * self.kp_phi * self.kp_y / g, I * self.kp_phi * self.kd_y / g
        K[1, 2], K[1, 5] = -I * self.kp_phi, -I * self.kd_phi
        return K

    def closed_loop_matrix(self) -> np.ndarray:
        """``A + B K`` (6, 6): the hover linearization in closed loop."""
        A, B = self.model.linearize()
        return A + B @ self.gain_matrix()

    def poles(self) -> np.ndarray:
        """Eigenvalues of :meth:`closed_loop_matrix`, complex, shape (6,)."""
        return np.linalg.eigvals(self.closed_loop_matrix())

    def is_hurwitz(self) -> bool:
        """Whether every closed-loop pole has a negative real part (from the eigenvalues)."""
        return bool(np.all(self.poles().real < 0.0))

    def characteristic_polynomials(self) -> dict:
        """Coefficients (highest power first) of the height and lateral-roll closed loops."""
        return {"height": np.array([1.0, self.kd_z, self.kp_z]),
                "lateral": np.array([1.0, self.kd_phi, self.kp_phi, self.kp_phi * self.kd_y, self.kp_phi * self.kp_y])}

    def gain_conditions(self) -> dict:
        """Routh-Hurwitz conditions on the gains, with no eigenvalue computed.

        Returns
        -------
        dict
            ``height``: ``K_pz > 0 and K_dz > 0``; ``lateral``: ``K_pphi K_dy (K_dphi - K_dy) >
            K_dphi^2 K_py``; ``lateral_margin``: the left side minus the right (1/s^5);
            ``stable``: both.
        """
        margin = self.kp_phi * self.kd_y * (self.kd_phi - self.kd_y) - self.kd_phi ** 2 * self.kp_y
        height = self.kp_z > 0 and self.kd_z > 0
        return {"height": height, "lateral": margin > 0, "lateral_margin": margin, "stable": height and margin > 0}


def planar_reference(flat) -> np.ndarray:
    """Planar reference ``(K, 8)`` from 3-D flat outputs ``(K, 18)``: their y and z axes (and y jerk, snap)."""
    f = check_array("flat", flat)
    if f.shape[-1:] != (18,):
        raise InvalidInput(f"flat: expected shape (..., 18), got {f.shape}")
    return f[..., [1, 2, 4, 5, 7, 8, 10, 13]]

"""Planar quadrotor in the (y, z) plane with roll ``phi`` (seed 000) and its hover linearization.

Model (world z up, roll about the world x axis)::

    y'' = -(u1 / m) sin phi,   z'' = -g + (u1 / m) cos phi,   phi'' = u2 / I_xx

State ``x = [y, z, phi, y', z', phi']`` (m, m, rad, m/s, m/s, rad/s), input ``u = [u1, u2]``
(thrust N, moment N m). Sign check against the physics: a positive roll turns the thrust axis
``R_x(phi) e3 = [0, -sin phi, cos phi]`` toward ``-y``, so accelerating toward ``+y`` takes a negative
roll. The notes are inconsistent here (one line has ``u2`` in ``y''``, ``phi`` instead of ``phi''``);
the form above is the one that agrees with :class:`flatpilot.vehicles.Quadrotor`, and the tests
check it against the 3-D model.

Hover (``phi = 0``, ``u = [m g, 0]``) linearization: ``y'' = -g phi``, ``z'' = -g + u1 / m``,
``phi'' = u2 / I_xx``. The nested PD that flies it is :class:`flatpilot.control.planar.PlanarPD`.

Examples
--------
>>> from flatpilot.vehicles.planar import PlanarQuadrotor
>>> A, B = PlanarQuadrotor(mass=0.18, inertia_xx=2.5e-4).linearize()
>>> float(A[3, 2])                        # y'' = -g phi
-9.81
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["PlanarQuadrotor", "PLANAR_STATE_DIM", "check_state"]

PLANAR_STATE_DIM = 6


@dataclass(frozen=True)
class PlanarQuadrotor:
    """The planar quadrotor of seed 000.

    Parameters
    ----------
    mass : float
        Mass (kg).
    inertia_xx : float
        Moment of inertia about the roll axis (kg m^2).
    gravity : float
        Gravitational acceleration (m/s^2).
    """

    mass: float
    inertia_xx: float
    gravity: float = 9.81

    def __post_init__(self):
        for name in ("mass", "inertia_xx", "gravity"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))

    @classmethod
    def from_params(cls, params: QuadrotorParams) -> "PlanarQuadrotor":
        """The (y, z) slice of a 3-D parameter set: its mass, ``J[0, 0]`` and gravity."""
        if not isinstance(params, QuadrotorParams):
            raise InvalidInput(f"params: expected QuadrotorParams, got {type(params).__name__}")
        return cls(params.mass, float(params.inertia[0, 0]), params.gravity)

    @property
    def hover_input(self) -> np.ndarray:
        """``[m g, 0]`` (N, N m), shape (2,)."""
        return np.array([self.mass * self.gravity, 0.0])

    def derivative(self, state, inputs) -> np.ndarray:
        """Nonlinear dynamics ``x' = f(x, u)``.

        Parameters
        ----------
        state : array_like, shape (..., 6)
        inputs : array_like, shape (..., 2)
            ``[u1, u2]`` (N, N m).

        Returns
        -------
        numpy.ndarray, shape (..., 6)
        """
        x, u = check_state(state), _inputs(inputs)
        m, g = self.mass, self.gravity
        phi = x[..., 2]
        u1, u2 = u[..., 0], u[..., 1]
        acc = np.stack(np.broadcast_arrays(-u1 / m * np.sin(phi), -g + u1 / m * np.cos(phi), u2 / self.inertia_xx), -1)
        return np.concatenate([np.broadcast_to(x[..., 3:6], acc.shape), acc], axis=-1)

    def jacobians(self, state, inputs) -> tuple[np.ndarray, np.ndarray]:
        """Analytic Jacobians ``df/dx`` (6, 6) and ``df/du`` (6, 2) at one state ``(6,)`` and input ``(2,)``."""
        x = check_array("state", state, shape=(PLANAR_STATE_DIM,))
        u = check_array("inputs", inputs, shape=(2,))
        m = self.mass
        s, c = np.sin(x[2]), np.cos(x[2])
        A = np.zeros((6, 6))
        A[0:3, 3:6] = np.eye(3)
        A[3, 2] = -u[0] / m * c
        A[4, 2] = -u[0] / m * s
        B = np.zeros((6, 2))
        B[3, 0], B[4, 0], B[5, 1] = -s / m, c / m, 1.0 / self.inertia_xx
        return A, B

    def linearize(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` of the hover linearization (``x = 0``, ``u = [m g, 0]``): shapes (6, 6), (6, 2)."""
        return self.jacobians(np.zeros(PLANAR_STATE_DIM), self.hover_input)


def check_state(state) -> np.ndarray:
    """Validate a planar state (..., 6) and return it as a float array."""
    x = check_array("state", state)
    if x.shape[-1:] != (PLANAR_STATE_DIM,):
        raise InvalidInput(f"state: expected shape (..., {PLANAR_STATE_DIM}), got {x.shape}")
    return x


def _inputs(inputs):
    u = check_array("inputs", inputs)
    if u.shape[-1:] != (2,):
        raise InvalidInput(f"inputs: expected shape (..., 2), got {u.shape}")
    return u

"""Continuous-time models for direct optimal control, written in CasADi's symbolic algebra.

Each model is an :class:`OCPModel`: the state and input dimensions, a CasADi function
``f(x, u) -> x_dot`` and box limits on the inputs. The quadrotor model is flatpilot's rigid body
(:mod:`flatpilot.vehicles.quadrotor`, no aerodynamics) with the four rotor thrusts as inputs;
the ground robots are the kinematic models of :mod:`flatpilot.vehicles.ground`.

States follow :mod:`flatpilot.vehicles.layout` (quadrotor ``[p, v, q_xyzw, w_B]``, 13); units SI.

Examples
--------
>>> import numpy as np
>>> from flatpilot.optimal.models import double_integrator
>>> model = double_integrator(1, max_accel=2.0)
>>> np.asarray(model.dynamics([0.0, 3.0], [2.0])).ravel().tolist()
[3.0, 2.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, MissingDependency, check_positive
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["OCPModel", "casadi_module", "double_integrator", "quadrotor", "unicycle", "kinematic_car"]


def casadi_module():
    """The ``casadi`` module, or :class:`~flatpilot.errors.MissingDependency` naming the package."""
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - casadi is a core dependency
        raise MissingDependency("optimal control needs CasADi: pip install casadi") from exc
    return casadi


@dataclass(frozen=True, eq=False)
class OCPModel:
    """A model ``x' = f(x, u)`` for the direct methods of :mod:`flatpilot.optimal`.

    Parameters
    ----------
    name : str
        Label for messages.
    state_dim, input_dim : int
        ``n`` and ``m``.
    dynamics : casadi.Function
        ``f(x (n,), u (m,)) -> x_dot (n,)``.
    input_lower, input_upper : numpy.ndarray, shape (m,)
        Box limits on the inputs (``-inf`` / ``inf`` where unbounded).
    """

    name: str
    state_dim: int
    input_dim: int
    dynamics: object
    input_lower: np.ndarray
    input_upper: np.ndarray


def double_integrator(dim: int = 1, *, max_accel: float = 1.0) -> OCPModel:
    """``p'' = u`` in ``dim`` axes, ``|u_i| <= max_accel``; state ``[p (dim), v (dim)]``.

    Parameters
    ----------
    dim : int
        Number of axes (1 to 3).
    max_accel : float
        Acceleration bound per axis (m/s^2).
    """
    if dim not in (1, 2, 3):
        raise InvalidInput(f"dim: expected 1, 2 or 3, got {dim!r}")
    a = check_positive("max_accel", max_accel)
    ca = casadi_module()
    x, u = ca.SX.sym("x", 2 * dim), ca.SX.sym("u", dim)
    f = ca.Function("double_integrator", [x, u], [ca.vertcat(x[dim:], u)])
    return OCPModel("double integrator", 2 * dim, dim, f, -a * np.ones(dim), a * np.ones(dim))


def quaternion_rotation(ca, q):
    """Body-to-world rotation matrix of the quaternion ``q = [x, y, z, w]`` (any norm), CasADi."""
    qx, qy, qz, qw = q[0], q[1], q[2], q[3]
    s = 2.0 / (qx * qx + qy * qy + qz * qz + qw * qw)
    return ca.vertcat(
        ca.horzcat(1 - s * (qy * qy + qz * qz), s * (qx * qy - qz * qw), s * (qx * qz + qy * qw)),
        ca.horzcat(s * (qx * qy + qz * qw), 1 - s * (qx * qx + qz * qz), s * (qy * qz - qx * qw)),
        ca.horzcat(s * (qx * qz - qy * qw), s * (qy * qz + qx * qw), 1 - s * (qx * qx + qy * qy)),
    )


def quadrotor(params: QuadrotorParams, *, thrust_max: float | None = None) -> OCPModel:
    """The 3-D rigid-body quadrotor with rotor thrusts ``f (4,)`` (N) as inputs.

    ``p' = v``, ``v' = R e3 F / m - g e3``, ``q' = q (x) [w, 0] / 2``,
    ``J w' = M - w x J w`` with ``[F, M] = A f`` (the parameter set's mixing matrix). The rotation
    uses ``s = 2 / |q|^2``, so it is exact for any quaternion norm.

    Parameters
    ----------
    params : QuadrotorParams
        Mass, inertia, gravity, mixing and rotor limits.
    thrust_max : float, optional
        Per-rotor thrust limit the plan may use (N); ``params.rotor_thrust_max`` by default.
    """
    if not isinstance(params, QuadrotorParams):
        raise InvalidInput(f"params: expected QuadrotorParams, got {type(params).__name__}")
    fmax = params.rotor_thrust_max if thrust_max is None else check_positive("thrust_max", thrust_max)
    if 4 * fmax <= params.weight:
        raise InvalidInput(f"thrust_max: four rotors at {fmax:.4g} N cannot hold hover ({params.weight:.4g} N)")
    ca = casadi_module()
    x, f = ca.SX.sym("x", 13), ca.SX.sym("f", 4)
    A = ca.DM(np.asarray(params.mixing_matrix))
    J = ca.DM(np.asarray(params.inertia))
    J_inv = ca.DM(np.linalg.inv(params.inertia))
    wrench = A @ f
    v, q, w = x[3:6], x[6:10], x[10:13]
    R = quaternion_rotation(ca, q)
    acc = R[:, 2] * wrench[0] / params.mass - ca.vertcat(0, 0, params.gravity)
    qx, qy, qz, qw = q[0], q[1], q[2], q[3]
    wx, wy, wz = w[0], w[1], w[2]
    q_dot = 0.5 * ca.vertcat(qw * wx + qy * wz - qz * wy,
                             qw * wy + qz * wx - qx * wz,
                             qw * wz + qx * wy - qy * wx,
                             -qx * wx - qy * wy - qz * wz)
    w_dot = J_inv @ (wrench[1:] - ca.cross(w, J @ w))
    dyn = ca.Function("quadrotor", [x, f], [ca.vertcat(v, acc, q_dot, w_dot)])
    return OCPModel(f"quadrotor {params.name}", 13, 4, dyn,
                    np.full(4, params.rotor_thrust_min), np.full(4, float(fmax)))


def unicycle(*, max_speed: float = 1.0, max_turn_rate: float = 1.0) -> OCPModel:
    """``[x, y, theta]' = [v cos theta, v sin theta, w]`` with ``|v| <= max_speed``, ``|w| <= max_turn_rate``.

    Parameters
    ----------
    max_speed : float
        Speed bound (m/s).
    max_turn_rate : float
        Turn-rate bound (rad/s).
    """
    vmax, wmax = check_positive("max_speed", max_speed), check_positive("max_turn_rate", max_turn_rate)
    ca = casadi_module()
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    f = ca.Function("unicycle", [x, u], [ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1])])
    return OCPModel("unicycle", 3, 2, f, np.array([-vmax, -wmax]), np.array([vmax, wmax]))


def kinematic_car(*, wheelbase: float = 1.0, max_speed: float = 1.0, max_steer: float = np.pi / 4) -> OCPModel:
    """``[x, y, theta]' = [v cos theta, v sin theta, v tan(phi) / L]``, inputs ``[v, phi]``.

    Parameters
    ----------
    wheelbase : float
        ``L`` (m).
    max_speed : float
        ``|v|`` bound (m/s).
    max_steer : float
        ``|phi|`` bound (rad), below ``pi / 2``.
    """
    L, vmax = check_positive("wheelbase", wheelbase), check_positive("max_speed", max_speed)
    steer = check_positive("max_steer", max_steer)
    if steer >= np.pi / 2:
        raise InvalidInput(f"max_steer: must be below pi/2 rad, got {steer!r}")
    ca = casadi_module()
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    f = ca.Function("car", [x, u], [ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[0] * ca.tan(u[1]) / L)])
    return OCPModel("kinematic car", 3, 2, f, np.array([-vmax, -steer]), np.array([vmax, steer]))

"""Fixed-step integrators: forward Euler (the notes' discretization) and classical RK4.

Generic over any model ``f(x, u) -> x_dot`` with arrays of any leading batch shape; the input
``u`` is held constant over the step (zero-order hold). The quadrotor has its own compiled RK4
(:func:`quad_rk4_batch`) with quaternion renormalization.

Examples
--------
>>> import numpy as np
>>> from flatpilot.sim.integrate import rk4_step, euler_step
>>> f = lambda x, u: -x + u                      # x' = -x + u
>>> float(rk4_step(f, np.array([1.0]), 0.0, 0.1)[0])   # exp(-0.1) = 0.904837418...
0.9048375
>>> float(euler_step(f, np.array([1.0]), 0.0, 0.1)[0])
0.9
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.errors import check_positive
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.vehicles.quadrotor import derivative_kernel

__all__ = ["euler_step", "rk4_step", "integrate", "quad_rk4_batch", "quad_rk4_one"]


def euler_step(f, x, u, dt):
    """``x_{i+1} = x_i + dt f(x_i, u_i)`` (seed 002's discretization)."""
    return x + dt * f(x, u)


def rk4_step(f, x, u, dt):
    """One classical Runge-Kutta step of ``x' = f(x, u)`` with ``u`` held over the step."""
    k1 = f(x, u)
    k2 = f(x + 0.5 * dt * k1, u)
    k3 = f(x + 0.5 * dt * k2, u)
    k4 = f(x + dt * k3, u)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate(f, x0, inputs, dt, *, method: str = "rk4"):
    """Integrate ``x' = f(x, u)`` over a sequence of held inputs.

    Parameters
    ----------
    f : callable ``f(x, u) -> x_dot``
    x0 : array_like, shape (..., n)
    inputs : array_like, shape (K, ..., m), or a callable ``u(k, t, x)`` called once per step
        (then ``len`` is given by ``steps`` inferred from ``inputs`` being an int: pass
        ``(callable, K)``).
    dt : float
        Step (s), positive.
    method : {"rk4", "euler"}

    Returns
    -------
    numpy.ndarray, shape (K + 1, ..., n)
        States at ``t = 0, dt, ..., K dt``.
    """
    from flatpilot.errors import InvalidInput

    dt = check_positive("dt", dt)
    step = {"rk4": rk4_step, "euler": euler_step}.get(method)
    if step is None:
        raise InvalidInput(f"method: expected 'rk4' or 'euler', got {method!r}")
    if isinstance(inputs, tuple) and callable(inputs[0]):
        law, steps = inputs
        u_at = lambda k, x: law(k, k * dt, x)  # noqa: E731
    else:
        arr = np.asarray(inputs, dtype=float)
        steps = arr.shape[0]
        u_at = lambda k, x: arr[k]  # noqa: E731
    x = np.array(x0, dtype=float)
    out = np.empty((steps + 1,) + x.shape)
    out[0] = x
    for k in range(steps):
        x = step(f, x, u_at(k, x), dt)
        out[k + 1] = x
    return out


@nb.njit(**LOOP_KERNEL)
def quad_rk4_one(x, u, plant, wind, force, torque, motors, dt, out, work):
    """One RK4 step of one quadrotor (``x`` (n,) -> ``out`` (n,)), quaternion renormalized.

    ``work`` is scratch space of shape (5, n), so the hot loop allocates nothing.
    """
    n = x.shape[0]
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    derivative_kernel(x, u, plant, wind, force, torque, motors, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    derivative_kernel(tmp, u, plant, wind, force, torque, motors, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    derivative_kernel(tmp, u, plant, wind, force, torque, motors, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    derivative_kernel(tmp, u, plant, wind, force, torque, motors, k4)
    for i in range(n):
        out[i] = x[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    qn = np.sqrt(out[6] ** 2 + out[7] ** 2 + out[8] ** 2 + out[9] ** 2)
    for i in range(6, 10):
        out[i] /= qn


@nb.njit(cache=True, error_model="numpy")
def quad_rk4_batch(x, u, plant, wind, force, torque, motors, dt, out):
    """:func:`quad_rk4_one` over a batch ``(N, n)``; disturbances ``(N, 3)``."""
    work = np.empty((5, x.shape[1]))
    for m in range(x.shape[0]):
        quad_rk4_one(x[m], u[m], plant, wind[m], force[m], torque[m], motors, dt, out[m], work)

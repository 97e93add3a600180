"""Error-state (multiplicative) extended Kalman filter on SO(3) for the quadrotor (Sola 2017, sec. 5-7).

Nominal state ``x`` (16,)::

    [p (3), v (3), q_xyzw (4), b_g (3), b_a (3)]
     m, world  m/s, world  body->world  gyro bias rad/s  accelerometer bias m/s^2

Error state (15,): ``[dp, dv, dtheta, db_g, db_a]`` with the attitude error in the body frame,
``R_true = R_hat Exp(dtheta)``. Covariance ``P`` (15, 15).

IMU model (:mod:`flatpilot.estimation.sensors`): ``gyro = w_B + b_g + n_g``,
``accel = R^T (a_W + g e3) + b_a + n_a`` (specific force in the body frame), white noise densities
``sigma_g`` (rad/s/sqrt(Hz)), ``sigma_a`` (m/s^2/sqrt(Hz)), bias random walks ``sigma_bg``,
``sigma_ba`` (per sqrt(s)), packed as ``noise = [sigma_g^2, sigma_a^2, sigma_bg^2, sigma_ba^2]``.

Prediction over ``dt`` with ``w = gyro - b_g``, ``f = accel - b_a``, ``a = R f - g e3``::

    p += v dt + a dt^2 / 2,   v += a dt,   q = q (x) Exp(w dt)
    F = I + [dp/dv: I dt;  dv/dtheta: -R [f]x dt;  dv/db_a: -R dt;
             dtheta/dtheta: Exp(w dt)^T - I;  dtheta/db_g: -I dt]
    P = F P F^T + diag(0, sigma_a^2 dt, sigma_g^2 dt, sigma_bg^2 dt, sigma_ba^2 dt)

Updates are sequential scalar updates in Joseph form (for a scalar measurement with row ``h``,
innovation variance ``s = h P h^T + r`` and any gain ``k``,
``(I - k h) P (I - k h)^T + r k k^T = P - k (P h)^T - (P h) k^T + s k k^T``, symmetric by
construction and O(n^2)); after the updates the error is injected into the nominal state and the
covariance reset with ``G = I - [dtheta / 2]x`` on the attitude block (Sola eq. 287).

Kernel signatures (all float64, C-contiguous; ``ws`` from :func:`mekf_workspace`):

- ``mekf_predict(x (16,), P (15, 15), gyro (3,), accel (3,), noise (4,), gravity, dt, ws)``, or
  in two parts: ``mekf_propagate_state(x, gyro, accel, gravity, dt, ws)`` every IMU sample and
  ``mekf_propagate_covariance(x, P, noise, ws)`` once per covariance period (before any update)
- ``mekf_update_position(x (16,), P (15, 15), z (3,), variance, ws) -> NIS``
- ``mekf_update_heading(x (16,), P (15, 15), z, variance, ws) -> NIS``
- ``mekf_error(x_hat (16,), p, v, q (4,), b_g (3,), b_a (3,), out (15,), ws)``: the true error state
- ``mekf_nees(P (15, 15), e (15,), ws) -> NEES``

Examples
--------
A vehicle at rest, level, with exact IMU readings: the filter stays put and its position
uncertainty shrinks with each fix.

>>> import numpy as np
>>> from flatpilot.estimation.mekf import initial_covariance, mekf_predict, mekf_update_position, mekf_workspace
>>> x = np.zeros(16); x[9] = 1.0
>>> P = initial_covariance(0.1, 0.1, 0.05, 0.01, 0.05)
>>> ws = mekf_workspace()
>>> noise = np.array([1e-6, 1e-4, 1e-10, 1e-8])
>>> for _ in range(100):
...     mekf_predict(x, P, np.zeros(3), np.array([0.0, 0.0, 9.81]), noise, 9.81, 0.01, ws)
...     nis = mekf_update_position(x, P, np.zeros(3), 1e-4, ws)
>>> bool(np.abs(x).max() <= 1.0 and np.sqrt(P[0, 0]) < 0.01)
True
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.errors import check_positive
from flatpilot.estimation._so3 import normalize4, quat_exp, quat_log, quat_multiply, quat_rotmat, yaw_zxy

__all__ = [
    "MEKF_STATE_DIM", "MEKF_ERROR_DIM", "mekf_workspace", "initial_covariance", "mekf_predict",
    "mekf_update_position", "mekf_propagate_state", "mekf_propagate_covariance", "mekf_update_heading", "mekf_error", "mekf_nees", "mekf_inject",
]

MEKF_STATE_DIM, MEKF_ERROR_DIM = 16, 15
_N = MEKF_ERROR_DIM


@nb.njit(cache=True, error_model="numpy")
def mekf_workspace():
    """Scratch memory for one filter's kernels, shape (4, 15, 15) (reuse it for every step)."""
    return np.zeros((4, _N, _N))


def initial_covariance(position_std, velocity_std, attitude_std, gyro_bias_std, accel_bias_std) -> np.ndarray:
    """Diagonal initial covariance (15, 15) from standard deviations per block.

    Parameters
    ----------
    position_std : float
        m.
    velocity_std : float
        m/s.
    attitude_std : float
        rad, each body axis.
    gyro_bias_std : float
        rad/s.
    accel_bias_std : float
        m/s^2.
    """
    stds = [check_positive(name, value) for name, value in (
        ("position_std", position_std), ("velocity_std", velocity_std), ("attitude_std", attitude_std),
        ("gyro_bias_std", gyro_bias_std), ("accel_bias_std", accel_bias_std))]
    return np.diag(np.repeat(np.square(stds), 3))


@nb.njit(cache=True, error_model="numpy")
def _apply_transition(X, transpose, A, Rdt, E, dt, out):
    """``out = F X`` (or ``F X^T``) for the sparse transition ``F`` over ``dt`` (module docstring).

    ``A = -R [f]x dt`` (3, 3), ``Rdt = R dt`` (sums over the interval), ``E = Exp(w dt)^T``;
    the position rows get the second-order terms ``dt / 2 (A dtheta - Rdt db_a)``.
    """
    for c in range(_N):
        for r in range(_N):
            out[r, c] = X[c, r] if transpose else X[r, c]
    for c in range(_N):
        t6, t7, t8 = out[6, c], out[7, c], out[8, c]
        for i in range(3):
            out[i, c] += dt * out[3 + i, c] + 0.5 * dt * (A[i, 0] * t6 + A[i, 1] * t7 + A[i, 2] * t8
                                                         - Rdt[i, 0] * out[12, c] - Rdt[i, 1] * out[13, c]
                                                         - Rdt[i, 2] * out[14, c])
        for i in range(3):
            out[3 + i, c] = (out[3 + i, c] + A[i, 0] * t6 + A[i, 1] * t7 + A[i, 2] * t8
                             - Rdt[i, 0] * out[12, c] - Rdt[i, 1] * out[13, c] - Rdt[i, 2] * out[14, c])
        for i in range(3):
            out[6 + i, c] = E[i, 0] * t6 + E[i, 1] * t7 + E[i, 2] * t8 - dt * out[9 + i, c]


@nb.njit(cache=True, error_model="numpy")
def mekf_predict(x, P, gyro, accel, noise, gravity, dt, ws):
    """Propagate the nominal state and covariance over ``dt`` (s) with one IMU sample (in place)."""
    mekf_propagate_state(x, gyro, accel, gravity, dt, ws)
    mekf_propagate_covariance(x, P, noise, ws)


@nb.njit(cache=True, error_model="numpy")
def mekf_propagate_state(x, gyro, accel, gravity, dt, ws):
    """Propagate the nominal state over ``dt`` and accumulate the transition's blocks in ``ws``.

    The covariance follows at :func:`mekf_propagate_covariance`, which may come after several
    state steps (the accumulated interval ``T``): the transition over ``T`` to first order is
    ``I + sum_k G_k dt`` with the attitude block ``(R(q_0)^T R(q_T))^T``, plus the second-order
    position terms ``T / 2 (dv/dtheta, dv/db_a)``.
    """
    R = ws[2, 0:3, 0:3]
    A = ws[2, 3:6, 0:3]
    Rdt = ws[2, 6:9, 0:3]
    acc = ws[3, 9]
    dq = ws[3, 0, 0:4]
    qn = ws[3, 1, 0:4]
    w = ws[3, 2, 0:3]
    if acc[4] == 0.0:
        for i in range(4):
            acc[i] = x[6 + i]
        for i in range(3):
            for j in range(3):
                A[i, j] = 0.0
                Rdt[i, j] = 0.0
    acc[4] += dt
    quat_rotmat(x[6:10], R)
    f0, f1, f2 = accel[0] - x[13], accel[1] - x[14], accel[2] - x[15]
    for i in range(3):
        w[i] = (gyro[i] - x[10 + i]) * dt
    for i in range(3):
        a = R[i, 0] * f0 + R[i, 1] * f1 + R[i, 2] * f2 - (gravity if i == 2 else 0.0)
        x[i] += x[3 + i] * dt + 0.5 * a * dt * dt
        x[3 + i] += a * dt
        # -R [f]x: column j of [f]x is e_j x f
        A[i, 0] -= (R[i, 1] * f2 - R[i, 2] * f1) * dt
        A[i, 1] -= (R[i, 2] * f0 - R[i, 0] * f2) * dt
        A[i, 2] -= (R[i, 0] * f1 - R[i, 1] * f0) * dt
        for j in range(3):
            Rdt[i, j] += R[i, j] * dt
    quat_exp(w, dq)
    quat_multiply(x[6:10], dq, qn)
    normalize4(qn)
    for i in range(4):
        x[6 + i] = qn[i]


@nb.njit(cache=True, error_model="numpy")
def mekf_propagate_covariance(x, P, noise, ws):
    """Propagate ``P`` over the interval accumulated since the last call (no-op when empty)."""
    acc = ws[3, 9]
    T = acc[4]
    if T == 0.0:
        return
    A = ws[2, 3:6, 0:3]
    Rdt = ws[2, 6:9, 0:3]
    E = ws[2, 9:12, 0:3]
    R0 = ws[2, 12:15, 0:3]
    R1 = ws[2, 0:3, 0:3]
    quat_rotmat(acc[0:4], R0)
    quat_rotmat(x[6:10], R1)
    for i in range(3):  # E = (R0^T R1)^T = R1^T R0
        for j in range(3):
            E[i, j] = R1[0, i] * R0[0, j] + R1[1, i] * R0[1, j] + R1[2, i] * R0[2, j]
    _apply_transition(P, False, A, Rdt, E, T, ws[0])
    _apply_transition(ws[0], True, A, Rdt, E, T, ws[1])
    q_block = (0.0, noise[1] * T, noise[0] * T, noise[2] * T, noise[3] * T)
    for r in range(_N):
        for c in range(r, _N):
            v = 0.5 * (ws[1, r, c] + ws[1, c, r])
            P[r, c] = v
            P[c, r] = v
        P[r, r] += q_block[r // 3]
    acc[4] = 0.0


@nb.njit(cache=True, error_model="numpy")
def _scalar_update(P, dx, h, residual, variance, ph):
    """One Joseph-form scalar update of ``P`` and the error estimate ``dx``; returns ``innov^2 / s``."""
    s = variance
    innov = residual
    for r in range(_N):
        acc = 0.0
        for c in range(_N):
            acc += P[r, c] * h[c]
        ph[r] = acc
        innov -= h[r] * dx[r]
    for r in range(_N):
        s += h[r] * ph[r]
    inv_s = 1.0 / s
    for r in range(_N):
        dx[r] += ph[r] * inv_s * innov
    # k = ph / s:  P - k ph^T - ph k^T + s k k^T
    for r in range(_N):
        kr = ph[r] * inv_s
        for c in range(r, _N):
            kc = ph[c] * inv_s
            v = P[r, c] - kr * ph[c] - ph[r] * kc + s * kr * kc
            P[r, c] = v
            P[c, r] = v
    return innov * innov * inv_s


@nb.njit(cache=True, error_model="numpy")
def _unit_update(P, dx, i, residual, variance, ph):
    """:func:`_scalar_update` for the row ``h = e_i`` (a directly measured component): ``P h`` is column i."""
    for r in range(_N):
        ph[r] = P[r, i]
    s = P[i, i] + variance
    innov = residual - dx[i]
    inv_s = 1.0 / s
    for r in range(_N):
        dx[r] += ph[r] * inv_s * innov
    for r in range(_N):
        kr = ph[r] * inv_s
        for c in range(r, _N):
            kc = ph[c] * inv_s
            v = P[r, c] - kr * ph[c] - ph[r] * kc + s * kr * kc
            P[r, c] = v
            P[c, r] = v
    return innov * innov * inv_s


@nb.njit(cache=True, error_model="numpy")
def mekf_inject(x, P, dx, ws):
    """Add the error estimate ``dx`` (15,) to the nominal state and reset the covariance (in place)."""
    dq = ws[3, 0, 0:4]
    qn = ws[3, 1, 0:4]
    for i in range(3):
        x[i] += dx[i]
        x[3 + i] += dx[3 + i]
        x[10 + i] += dx[9 + i]
        x[13 + i] += dx[12 + i]
    quat_exp(dx[6:9], dq)
    quat_multiply(x[6:10], dq, qn)
    normalize4(qn)
    for i in range(4):
        x[6 + i] = qn[i]
    G = ws[2, 0:3, 0:3]
    h0, h1, h2 = 0.5 * dx[6], 0.5 * dx[7], 0.5 * dx[8]
    G[0, 0], G[0, 1], G[0, 2] = 1.0, h2, -h1
    G[1, 0], G[1, 1], G[1, 2] = -h2, 1.0, h0
    G[2, 0], G[2, 1], G[2, 2] = h1, -h0, 1.0
    T = ws[0]
    for c in range(_N):  # rows 6:9 <- G P[6:9, :]
        a, b, d = P[6, c], P[7, c], P[8, c]
        for i in range(3):
            T[i, c] = G[i, 0] * a + G[i, 1] * b + G[i, 2] * d
    for c in range(_N):
        for i in range(3):
            P[6 + i, c] = T[i, c]
    for r in range(_N):  # columns 6:9 <- P[:, 6:9] G^T
        a, b, d = P[r, 6], P[r, 7], P[r, 8]
        for i in range(3):
            T[r, i] = G[i, 0] * a + G[i, 1] * b + G[i, 2] * d
    for r in range(_N):
        for i in range(3):
            P[r, 6 + i] = T[r, i]
    for r in range(_N):
        for c in range(r + 1, _N):
            v = 0.5 * (P[r, c] + P[c, r])
            P[r, c] = v
            P[c, r] = v
        dx[r] = 0.0


@nb.njit(cache=True, error_model="numpy")
def mekf_update_position(x, P, z, variance, ws):
    """Fuse a position fix ``z`` (3,) (m, world) with per-axis noise ``variance`` (m^2); returns its NIS."""
    dx = ws[3, 4]
    ph = ws[3, 5]
    nis = 0.0
    for r in range(_N):
        dx[r] = 0.0
    for i in range(3):
        nis += _unit_update(P, dx, i, z[i] - x[i], variance, ph)
    mekf_inject(x, P, dx, ws)
    return nis


@nb.njit(cache=True, error_model="numpy")
def mekf_update_heading(x, P, z, variance, ws):
    """Fuse a heading (Z-X-Y yaw) fix ``z`` (rad) with noise ``variance`` (rad^2); returns its NIS.

    With ``a = R01``, ``b = R11`` and ``psi = atan2(-a, b)``, a body-frame error ``dtheta`` moves
    the body y axis by ``R (dtheta x e2)``, so ``dpsi/dtheta = [a R12 - b R02, 0, b R00 - a R10] / (a^2 + b^2)``.
    """
    R = ws[2, 0:3, 0:3]
    h = ws[3, 3]
    dx = ws[3, 4]
    ph = ws[3, 5]
    quat_rotmat(x[6:10], R)
    a, b = R[0, 1], R[1, 1]
    n2 = a * a + b * b
    for r in range(_N):
        h[r] = 0.0
        dx[r] = 0.0
    h[6] = (a * R[1, 2] - b * R[0, 2]) / n2
    h[8] = (b * R[0, 0] - a * R[1, 0]) / n2
    residual = z - yaw_zxy(R)
    residual = (residual + np.pi) % (2.0 * np.pi) - np.pi
    nis = _scalar_update(P, dx, h, residual, variance, ph)
    mekf_inject(x, P, dx, ws)
    return nis


@nb.njit(cache=True, error_model="numpy")
def mekf_error(x_hat, p, v, q, b_g, b_a, out, ws):
    """True error state (15,) of the estimate ``x_hat``: ``[p - p_hat, v - v_hat, Log(q_hat^-1 q), ...]``."""
    qi = ws[3, 7, 0:4]
    d = ws[3, 8, 0:4]
    for i in range(3):
        out[i] = p[i] - x_hat[i]
        out[3 + i] = v[i] - x_hat[3 + i]
        out[9 + i] = b_g[i] - x_hat[10 + i]
        out[12 + i] = b_a[i] - x_hat[13 + i]
        qi[i] = -x_hat[6 + i]
    qi[3] = x_hat[9]
    quat_multiply(qi, q, d)
    quat_log(d, out[6:9])


@nb.njit(cache=True, error_model="numpy")
def mekf_nees(P, e, ws):
    """Normalized estimation error squared ``e^T P^-1 e`` by Cholesky (``ws`` from :func:`mekf_workspace`)."""
    L = ws[0]
    y = ws[3, 6]
    for j in range(_N):
        acc = P[j, j]
        for k in range(j):
            acc -= L[j, k] * L[j, k]
        if acc <= 0.0:
            return np.inf
        L[j, j] = np.sqrt(acc)
        for i in range(j + 1, _N):
            acc = P[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / L[j, j]
    total = 0.0
    for i in range(_N):
        acc = e[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
        total += y[i] * y[i]
    return total

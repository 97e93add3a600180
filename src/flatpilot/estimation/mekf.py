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

``F`` is block-sparse (3 x 3 blocks), and the covariance is propagated by its closed-form blocks
rather than by dense products: the rows of ``Y = F P`` are ``Y_v = P_v + A P_theta - B P_ba``,
``Y_p = P_p + T / 2 (P_v + Y_v)``, ``Y_theta = E P_theta - T P_bg`` (bias rows unchanged), and the
same column operations on ``Y`` give the upper triangle of ``F P F^T``, mirrored (exactly
symmetric); the bias-bias block is untouched. About 900 multiply-adds instead of two dense
15 x 15 products.

Updates are sequential scalar updates in Joseph form (for a scalar measurement with row ``h``,
innovation variance ``s = h P h^T + r`` and any gain ``k``,
``(I - k h) P (I - k h)^T + r k k^T = P - k (P h)^T - (P h) k^T + s k k^T``, symmetric by
construction and O(n^2)); each row has at most two non-zeros (a position axis; the heading's two
attitude components), so ``P h`` is two columns of ``P``. After the updates the error is injected
into the nominal state and the covariance reset with ``G = I - [dtheta / 2]x`` on the attitude
block (Sola eq. 287): only the attitude rows and columns change.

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
from flatpilot.kernels import LOOP_KERNEL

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


@nb.njit(**LOOP_KERNEL)
def _transition_rows(P, A, B, E, T, Y):
    """Rows 0:9 of ``Y = F P`` for the block-sparse transition ``F`` over ``T`` (module docstring).

    With ``A = sum -R [f]x dt``, ``B = sum R dt`` and ``E = Exp(w T)^T`` (3, 3) the rows are
    ``Y_v = P_v + A P_theta - B P_ba``, ``Y_p = P_p + T / 2 (P_v + Y_v)`` (that is
    ``P_p + T P_v + T / 2 (A P_theta - B P_ba)``) and ``Y_theta = E P_theta - T P_bg``; the bias rows
    of ``F P`` are those of ``P``.
    """
    for i in range(3):  # column index innermost: contiguous rows, vectorizable
        a0, a1, a2 = A[i, 0], A[i, 1], A[i, 2]
        b0, b1, b2 = B[i, 0], B[i, 1], B[i, 2]
        e0, e1, e2 = E[i, 0], E[i, 1], E[i, 2]
        for c in range(_N):
            yv = P[3 + i, c] + a0 * P[6, c] + a1 * P[7, c] + a2 * P[8, c] - b0 * P[12, c] - b1 * P[13, c] - b2 * P[14, c]
            Y[3 + i, c] = yv
            Y[i, c] = P[i, c] + 0.5 * T * (P[3 + i, c] + yv)
            Y[6 + i, c] = e0 * P[6, c] + e1 * P[7, c] + e2 * P[8, c] - T * P[9 + i, c]


@nb.njit(**LOOP_KERNEL)
def _transition_columns(P, Y, A, B, E, T, q_block, row):
    """``P = Y F^T + Q`` from the rows :func:`_transition_rows` left in ``Y`` (in place, exactly symmetric).

    Only the upper triangle of rows 0:9 is computed (the same closed form on the columns) and
    mirrored; the bias-bias block of ``F P F^T`` is the old one. ``row`` is scratch (15,).
    """
    for r in range(9):
        for c in range(_N):
            row[c] = Y[r, c]
        t0, t1, t2 = row[6], row[7], row[8]
        a0, a1, a2 = row[12], row[13], row[14]
        for i in range(3):
            zv = row[3 + i] + A[i, 0] * t0 + A[i, 1] * t1 + A[i, 2] * t2 - B[i, 0] * a0 - B[i, 1] * a1 - B[i, 2] * a2
            row[i] = row[i] + 0.5 * T * (row[3 + i] + zv)
            row[3 + i] = zv
            row[6 + i] = E[i, 0] * t0 + E[i, 1] * t1 + E[i, 2] * t2 - T * row[9 + i]
        for c in range(r, _N):
            P[r, c] = row[c]
            P[c, r] = row[c]
    for r in range(3, _N):
        P[r, r] += q_block[r // 3]


@nb.njit(cache=True, error_model="numpy")
def mekf_predict(x, P, gyro, accel, noise, gravity, dt, ws):
    """Propagate the nominal state and covariance over ``dt`` (s) with one IMU sample (in place)."""
    mekf_propagate_state(x, gyro, accel, gravity, dt, ws)
    mekf_propagate_covariance(x, P, noise, ws)


@nb.njit(**LOOP_KERNEL)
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


@nb.njit(**LOOP_KERNEL)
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
    q_block = (0.0, noise[1] * T, noise[0] * T, noise[2] * T, noise[3] * T)
    _transition_rows(P, A, Rdt, E, T, ws[0])
    _transition_columns(P, ws[0], A, Rdt, E, T, q_block, ws[3, 10])
    acc[4] = 0.0


@nb.njit(**LOOP_KERNEL)
def _scalar_update(P, dx, i, h_i, j, h_j, residual, variance, scratch):
    """One Joseph-form scalar update of ``P`` and the error estimate ``dx`` for the row ``h`` with
    the two non-zeros ``h_i`` at ``i`` and ``h_j`` at ``j`` (``h_j = 0`` for a single one); returns
    ``innov^2 / s``.

    ``P h`` is two columns of ``P``; with ``k = P h / s`` the Joseph product is
    ``P_rc - k_r (P h)_c - (P h)_r k_c + s k_r k_c = P_rc + k_r w_c - (P h)_r k_c`` with
    ``w = s k - P h`` (the rounding error of the gain), computed on the upper triangle and mirrored.
    ``scratch`` (3, 15) holds ``P h``, ``k`` and ``w``.
    """
    ph, k, w = scratch[0], scratch[1], scratch[2]
    for r in range(_N):
        ph[r] = h_i * P[r, i] + h_j * P[r, j]
    s = variance + h_i * ph[i] + h_j * ph[j]
    innov = residual - h_i * dx[i] - h_j * dx[j]
    inv_s = 1.0 / s
    for r in range(_N):
        k[r] = ph[r] * inv_s
        dx[r] += k[r] * innov
    for c in range(_N):
        w[c] = s * k[c] - ph[c]
    for r in range(_N):
        kr, pr = k[r], ph[r]
        for c in range(r, _N):
            v = P[r, c] + kr * w[c] - pr * k[c]
            P[r, c] = v
            P[c, r] = v
    return innov * innov * inv_s


@nb.njit(**LOOP_KERNEL)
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
    for c in range(_N):  # the attitude rows and columns outside the attitude block: G P[6:9, c]
        if 6 <= c < 9:
            continue
        a, b, d = P[6, c], P[7, c], P[8, c]
        for i in range(3):
            v = G[i, 0] * a + G[i, 1] * b + G[i, 2] * d
            P[6 + i, c] = v
            P[c, 6 + i] = v
    M = ws[1, 0:3, 0:3]  # the attitude block: G P[6:9, 6:9] G^T
    for i in range(3):
        for j in range(3):
            M[i, j] = G[i, 0] * P[6, 6 + j] + G[i, 1] * P[7, 6 + j] + G[i, 2] * P[8, 6 + j]
    for i in range(3):
        for j in range(i, 3):
            v = 0.5 * (M[i, 0] * G[j, 0] + M[i, 1] * G[j, 1] + M[i, 2] * G[j, 2]
                       + M[j, 0] * G[i, 0] + M[j, 1] * G[i, 1] + M[j, 2] * G[i, 2])
            P[6 + i, 6 + j] = v
            P[6 + j, 6 + i] = v
    for r in range(_N):
        dx[r] = 0.0


@nb.njit(**LOOP_KERNEL)
def mekf_update_position(x, P, z, variance, ws):
    """Fuse a position fix ``z`` (3,) (m, world) with per-axis noise ``variance`` (m^2); returns its NIS."""
    dx = ws[3, 4]
    nis = 0.0
    for r in range(_N):
        dx[r] = 0.0
    for i in range(3):
        nis += _scalar_update(P, dx, i, 1.0, i, 0.0, z[i] - x[i], variance, ws[3, 11:14])
    mekf_inject(x, P, dx, ws)
    return nis


@nb.njit(**LOOP_KERNEL)
def mekf_update_heading(x, P, z, variance, ws):
    """Fuse a heading (Z-X-Y yaw) fix ``z`` (rad) with noise ``variance`` (rad^2); returns its NIS.

    With ``a = R01``, ``b = R11`` and ``psi = atan2(-a, b)``, a body-frame error ``dtheta`` moves
    the body y axis by ``R (dtheta x e2)``, so ``dpsi/dtheta = [a R12 - b R02, 0, b R00 - a R10] / (a^2 + b^2)``.
    """
    R = ws[2, 0:3, 0:3]
    dx = ws[3, 4]
    quat_rotmat(x[6:10], R)
    a, b = R[0, 1], R[1, 1]
    n2 = a * a + b * b
    for r in range(_N):
        dx[r] = 0.0
    residual = z - yaw_zxy(R)
    residual = (residual + np.pi) % (2.0 * np.pi) - np.pi
    nis = _scalar_update(P, dx, 6, (a * R[1, 2] - b * R[0, 2]) / n2, 8, (b * R[0, 0] - a * R[1, 0]) / n2,
                         residual, variance, ws[3, 11:14])
    mekf_inject(x, P, dx, ws)
    return nis


@nb.njit(**LOOP_KERNEL)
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


@nb.njit(**LOOP_KERNEL)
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

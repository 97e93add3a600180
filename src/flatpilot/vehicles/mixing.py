"""Rotor mixing: ``(F, M) <-> (f1..f4)`` and saturation to per-rotor limits with a stated priority.

``[F, Mx, My, Mz] = A @ f`` with ``A`` the parameter set's :attr:`~QuadrotorParams.mixing_matrix`
(``+`` frame: ``M = [d (f2 - f4), d (f3 - f1), c (f1 - f2 + f3 - f4)]``).

Saturation (:func:`allocate`): the exact inverse whenever it is within the limits; otherwise, by
priority (Faessler, Falanga & Scaramuzza, "Thrust mixing, saturation, and body-rate control for
accurate aggressive quadrotor flight", IEEE RA-L 2(2), 2017, Sec. IV: roll and pitch before
collective thrust before yaw):

1. roll/pitch: the moments ``(Mx, My)`` scaled down together (direction kept) by the largest factor
   ``beta`` in [0, 1] for which *some* collective thrust puts every rotor within its limits;
2. collective thrust: the wanted ``F`` clipped to the interval of thrusts that admit that moment;
3. yaw: ``Mz`` scaled down by the largest factor that fits in the margin left.

Attitude therefore comes before thrust: when the wanted collective thrust is below what the rotors
can give with the moment (e.g. an inverted vehicle whose controller asks for negative thrust, or a
rotor minimum of zero at zero thrust), the thrust rises to the least collective that carries the
moment instead of the moment collapsing to zero, and the vehicle keeps the authority to turn
upright. Tilt is what points the thrust; yaw is the first thing to give.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.mixing import wrench_to_rotor_thrusts, rotor_thrusts_to_wrench
>>> p = preset("hector")
>>> f = wrench_to_rotor_thrusts([p.weight, 0.1, -0.2, 0.01], p)
>>> np.allclose(rotor_thrusts_to_wrench(f, p), [p.weight, 0.1, -0.2, 0.01])
True
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.errors import check_array
from flatpilot.kernels import LOOP_KERNEL

__all__ = ["rotor_thrusts_to_wrench", "wrench_to_rotor_thrusts", "allocate"]


def rotor_thrusts_to_wrench(rotor_thrusts, params) -> np.ndarray:
    """``[F, Mx, My, Mz]`` from rotor thrusts ``(..., 4)`` (N) for ``params``; shape (..., 4)."""
    f = check_array("rotor_thrusts", rotor_thrusts)
    if f.shape[-1:] != (4,):
        _raise_shape("rotor_thrusts", f.shape)
    return f @ params.mixing_matrix.T


def wrench_to_rotor_thrusts(wrench, params) -> np.ndarray:
    """Exact inverse of :func:`rotor_thrusts_to_wrench`, no limits applied; shape (..., 4)."""
    w = check_array("wrench", wrench)
    if w.shape[-1:] != (4,):
        _raise_shape("wrench", w.shape)
    return w @ np.linalg.inv(params.mixing_matrix).T


def allocate(wrench, params):
    """Rotor thrusts within ``[rotor_thrust_min, rotor_thrust_max]`` for a wanted wrench.

    Parameters
    ----------
    wrench : array_like, shape (..., 4)
        Wanted ``[F, Mx, My, Mz]`` (N, N m).
    params : QuadrotorParams

    Returns
    -------
    rotor_thrusts : numpy.ndarray, shape (..., 4)
        Thrusts (N), equal to the exact inverse whenever that is within limits.
    saturated : numpy.ndarray of bool, shape (...)
        True where any part of the wrench had to give.
    """
    w = check_array("wrench", wrench)
    if w.shape[-1:] != (4,):
        _raise_shape("wrench", w.shape)
    flat = w.reshape(-1, 4)
    out = np.empty_like(flat)
    sat = np.empty(flat.shape[0], dtype=np.bool_)
    A_inv = np.ascontiguousarray(np.linalg.inv(params.mixing_matrix))
    allocate_batch(flat, A_inv, params.rotor_thrust_min, params.rotor_thrust_max, out, sat)
    return out.reshape(w.shape), sat.reshape(w.shape[:-1])


def _raise_shape(name, shape):
    from flatpilot.errors import InvalidInput

    raise InvalidInput(f"{name}: expected shape (..., 4), got {shape}")


@nb.njit(**LOOP_KERNEL)
def _room(base, delta, f_min, f_max, s):
    """Shrink ``s`` so that ``f_min <= base + s delta <= f_max`` (``base`` assumed inside)."""
    if delta > 0.0:
        return min(s, (f_max - base) / delta)
    if delta < 0.0:
        return min(s, (f_min - base) / delta)
    return s


@nb.njit(**LOOP_KERNEL)
def _moment_scale(A_inv, Mx, My, f_min, f_max):
    """Largest ``beta`` in [0, 1] such that some collective thrust fits ``beta (Mx, My)`` in the limits.

    Rotor ``i`` gets ``a_i F + beta m_i`` with ``a_i = A_inv[i, 0] > 0`` and ``m_i`` its share of the
    moment; a common ``F`` exists iff ``(f_min - beta m_i) / a_i <= (f_max - beta m_j) / a_j`` for all
    pairs ``(i, j)``, each a bound on ``beta``.
    """
    beta = 1.0
    for i in range(4):
        mi = (A_inv[i, 1] * Mx + A_inv[i, 2] * My) / A_inv[i, 0]
        for j in range(4):
            mj = (A_inv[j, 1] * Mx + A_inv[j, 2] * My) / A_inv[j, 0]
            room = f_max / A_inv[j, 0] - f_min / A_inv[i, 0]
            if mj - mi > 0.0:
                beta = min(beta, room / (mj - mi))
    return max(beta, 0.0)


@nb.njit(**LOOP_KERNEL)
def allocate_one(wrench, A_inv, f_min, f_max, out):
    """Numba kernel of :func:`allocate` for one wrench ``(4,)``; writes ``out`` and returns saturated.

    Scalar arithmetic only (no allocation): it runs once per vehicle and step.
    """
    inside = True
    for i in range(4):
        out[i] = A_inv[i, 0] * wrench[0] + A_inv[i, 1] * wrench[1] + A_inv[i, 2] * wrench[2] + A_inv[i, 3] * wrench[3]
        inside = inside and f_min <= out[i] <= f_max
    if inside:
        return False
    beta = _moment_scale(A_inv, wrench[1], wrench[2], f_min, f_max)
    lo, hi = -np.inf, np.inf
    for i in range(4):
        rp = beta * (A_inv[i, 1] * wrench[1] + A_inv[i, 2] * wrench[2])
        lo = max(lo, (f_min - rp) / A_inv[i, 0])
        hi = min(hi, (f_max - rp) / A_inv[i, 0])
    F = min(max(wrench[0], lo), max(hi, lo))
    alpha = 1.0
    for i in range(4):
        base = A_inv[i, 0] * F + beta * (A_inv[i, 1] * wrench[1] + A_inv[i, 2] * wrench[2])
        alpha = _room(min(max(base, f_min), f_max), A_inv[i, 3] * wrench[3], f_min, f_max, alpha)
    alpha = max(alpha, 0.0)
    for i in range(4):
        f = A_inv[i, 0] * F + beta * (A_inv[i, 1] * wrench[1] + A_inv[i, 2] * wrench[2]) + alpha * A_inv[i, 3] * wrench[3]
        out[i] = min(max(f, f_min), f_max)
    return F != wrench[0] or beta < 1.0 or alpha < 1.0


@nb.njit(cache=True, error_model="numpy")
def allocate_batch(wrenches, A_inv, f_min, f_max, out, saturated):
    """:func:`allocate_one` over a batch ``(N, 4)``."""
    for n in range(wrenches.shape[0]):
        saturated[n] = allocate_one(wrenches[n], A_inv, f_min, f_max, out[n])


@nb.njit(**LOOP_KERNEL)
def allocate_to_speeds(wrench, A_inv, f_min, f_max, k_thrust, speed_min, speed_max, speeds, thrusts):
    """:func:`allocate_one` into ``thrusts`` (4,) (N), and the rotor speeds (rad/s) that give them,
    ``sqrt(f / k_thrust)`` clipped to ``[speed_min, speed_max]``, into ``speeds`` (4,); returns saturated.

    The input of a plant whose motors follow commanded speeds.
    """
    saturated = allocate_one(wrench, A_inv, f_min, f_max, thrusts)
    for i in range(4):
        speeds[i] = min(max(np.sqrt(max(thrusts[i], 0.0) / k_thrust), speed_min), speed_max)
    return saturated

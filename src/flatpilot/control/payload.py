"""Controllers for the quadrotor with a cable-suspended load (model: :mod:`flatpilot.vehicles.payload`).

**Cable controller** (:class:`CableController`), the geometric controller of Sreenath, Lee &
Kumar (CDC 2013), z up, three nested loops: load position -> cable direction -> attitude. With
``M = m_Q + m_L``, ``e_x = x_L - x_L,d``, ``e_v = v_L - v_L,d``::

    A   = -k_x e_x - k_v e_v + M (x_L,d'' + g e3) + m_Q L (q'.q') q
    q_c = -A / |A|,        F_n = (A . q) q                     (load position -> cable direction)
    e_q = q x (q x q_c),   e_q' = q' - (q_c x q_c') x q
    F_pd = -k_q e_q - k_w e_q'
    F_ff = m_Q L (q . (q_c x q_c')) (q x q') + m_Q L (q_c x q_c'') x q
    F   = F_n - F_pd - F_ff,   f = F . R e3                    (cable direction -> thrust vector)
    b3c = F / |F|,  R_c from b3c and the heading,  M = Lee's SE(3) attitude law on R_c.

Why it works (derived here, z up): taut, ``(m_Q + m_L)(x_L'' + g e3) = (q . f b3 - m_Q L q'.q') q``
and ``m_Q L q''_perp = -(f b3)_perp``. With ``f b3 = F`` the load sees ``(A . q - m_Q L q'.q') q``,
which is the wanted ``A - m_Q L q'.q' q`` once ``q = q_c``; and the cable sees
``m_Q L q''_perp = (F_pd + F_ff)_perp = k_q (q_c)_perp - k_w e_q' + m_Q L (q_c'')_perp`` at
``q = q_c``: a PD law on the sphere with the desired cable acceleration fed forward.

The derivatives ``q_c'``, ``q_c''`` come from ``A'``, ``A''``: ``A'`` uses the measured ``e_v``, the
load acceleration the cable force ``F_n`` would give (``e_a``), the measured ``(q'.q') q'`` and the
reference's rate of ``m_Q L q'.q'``; ``A''`` keeps ``-k_x e_a + M x_L,d''''`` plus the reference's
second derivative of ``m_Q L (q'.q') q`` and drops the load-jerk error. Both are exact on the
reference (every error zero). The attitude loop's feed-forward ``b3c'``, ``b3c''``
use the reference's thrust-vector derivatives (flatness), likewise exact on the reference.

**Flatness-fed SE(3)** (:class:`PayloadSE3Controller`), for comparison: Lee's SE(3) law on the
quadrotor's position from the flatness map, with the reference thrust vector ``f b3`` (which
includes the cable tension) as feed-forward::

    A = -k_x (x_Q - x_Q,d) - k_v (v_Q - v_Q,d) + (f b3)_d,   A' ~ (f b3)_d' - k_x e_v,   A'' ~ (f b3)_d''

It does not see the load: a swing the reference does not plan is neither damped nor corrected.

Both kernels read a state ``(19,)`` (or ``(23,)``), a control reference row ``(37,)``
(:data:`flatpilot.vehicles.payload.CONTROL_REF_DIM`; built by :func:`controller_rows`), the
gains and the packed payload plant, and write ``[F, Mx, My, Mz, Psi]``; they never write a
non-finite number. Both are registered controller kinds (``payload_cable``, ``payload_se3``,
:mod:`flatpilot.control.dispatch`) reading the ``payload`` state, so
:func:`flatpilot.sim.simulate` flies them on a :class:`~flatpilot.vehicles.payload.SuspendedLoad`
with a load reference (anything with ``duration`` and ``load_outputs(t) -> (K, 24)``).

Stability conditions (:func:`stability_conditions`): the paper proves exponential stability of
the zero tracking error by a cascade of three Lyapunov functions of Lee's type, with conditions on
the initial errors of the two inner loops (``Psi_q = 1 - q . q_c``, ``Psi_R``)::

    Psi_q(0) < 1,   m_Q L |e_q'(0)|^2 < 2 k_q (1 - Psi_q(0))            (cable loop)
    Psi_R(0) < 1,   lambda_min(J) |e_W(0)|^2 < 2 k_R (1 - Psi_R(0))      (attitude loop)

and positive gains. Each loop's energy ``k Psi + |rate error|^2 / 2`` (inertia-weighted) then stays
below ``k``, so ``Psi < 1``: the error never reaches the far hemisphere where the law degenerates.
These are checked exactly; the coupling bounds of the full theorem (how large the outer loops'
errors may be against the inner gains) are not reduced to numbers here, so a passing check is
necessary for the paper's theorem to apply, not a certificate of it.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad
>>> from flatpilot.control.payload import CableController, hover_row
>>> p = PayloadParams(preset("hector"), load_mass=0.3, cable_length=1.0)
>>> ctrl = CableController(p)
>>> x = SuspendedLoad(p).hover_state([0.0, 0.0, 1.0])
>>> out = ctrl.wrench(x, hover_row(p, [0.0, 0.0, 1.0]))
>>> np.allclose(out, [p.weight, 0, 0, 0, 0])
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numba as nb
import numpy as np

from flatpilot.control.dispatch import controller_batch, controller_kind, specialized
from flatpilot.control.se3 import _cross, _dot, _lin, _lin3, _unit, attitude_moment, desired_attitude
from flatpilot.errors import InvalidInput, check_array
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.vehicles.payload import (
    CONTROL_REF_DIM, PAYLOAD_PLANT_DIM, PayloadParams, _rotmat, pack_payload_plant,
)

__all__ = [
    "CableController", "PayloadSE3Controller", "StabilityConditions", "stability_conditions",
    "cable_kernel", "payload_se3_kernel", "controller_rows", "hover_row",
]

_L, _ML = PAYLOAD_PLANT_DIM - 2, PAYLOAD_PLANT_DIM - 3
#: Below this fraction of the weight a force gives no direction.
_TINY = 1e-9


@dataclass(frozen=True, eq=False)
class _PayloadController:
    """Common part: the model the controller believes in and positive scalar gains."""

    model: PayloadParams
    kind: ClassVar[str] = ""
    gain_names: ClassVar[tuple[str, ...]] = ()
    #: The highest load-position derivative the law reads from its rows (snap, through the flatness map).
    needs: ClassVar[int] = 4

    def __post_init__(self):
        if not isinstance(self.model, PayloadParams):
            raise InvalidInput(f"model: expected PayloadParams, got {type(self.model).__name__}")
        defaults = self.default_gains(self.model)
        for name in self.gain_names:
            value = getattr(self, name)
            value = defaults[name] if value is None else value
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InvalidInput(f"{name}: expected a number, got {value!r}") from None
            if not np.isfinite(value) or value <= 0:
                raise InvalidInput(f"{name}: gains must be positive and finite, got {value}")
            object.__setattr__(self, name, value)

    @staticmethod
    def default_gains(model: PayloadParams) -> dict:
        """Gains used where a field is ``None``."""
        return {}

    def gains_vector(self) -> np.ndarray:
        """The gains in ``gain_names`` order, shape (G,)."""
        return np.array([getattr(self, n) for n in self.gain_names])

    def packed_model(self) -> np.ndarray:
        """The controller's model packed for the kernels, shape (PAYLOAD_PLANT_DIM,)."""
        return pack_payload_plant(self.model)

    def wrench(self, states, rows) -> np.ndarray:
        """Batched control law.

        Parameters
        ----------
        states : array_like, shape (N, 19) or (19,)
            Payload states (extra rotor speeds are ignored).
        rows : array_like, shape (N, 37) or (37,)
            Control reference rows, broadcast against ``states``.

        Returns
        -------
        numpy.ndarray, shape (N, 5) or (5,)
            ``[F, Mx, My, Mz, Psi]`` (N, N m, dimensionless).
        """
        x = check_array("states", states)
        single = x.ndim == 1
        x = np.ascontiguousarray(np.atleast_2d(x))
        if x.shape[1] < 19:
            raise InvalidInput(f"states: expected last dimension 19 or 23, got {x.shape}")
        r = check_array("rows", rows)
        if r.shape[-1] != CONTROL_REF_DIM:
            raise InvalidInput(f"rows: expected last dimension {CONTROL_REF_DIM}, got {r.shape}")
        n = x.shape[0]
        r = np.ascontiguousarray(np.broadcast_to(r, (n, CONTROL_REF_DIM)))
        out = np.empty((n, 5))
        gains = np.ascontiguousarray(np.broadcast_to(self.gains_vector(), (n, len(self.gain_names))))
        models = np.ascontiguousarray(np.broadcast_to(self.packed_model(), (n, PAYLOAD_PLANT_DIM)))
        specialized(controller_batch, (controller_kind(self).key,), x, r, gains, models, out)
        return out[0] if single else out


@dataclass(frozen=True, eq=False)
class CableController(_PayloadController):
    """The CDC 2013 geometric controller: load position -> cable direction -> attitude (kind ``payload_cable``).

    Parameters
    ----------
    model : PayloadParams
    k_x, k_v : float, optional
        Load position (N/m) and velocity (N s/m) gains. Default ``M w_x^2`` and ``2 0.9 M w_x``
        with ``M = m_Q + m_L`` and ``w_x = 1.5 rad/s``.
    k_q, k_w : float, optional
        Cable direction (N) and rate (N s) gains. Default ``m_Q L w_q^2`` and ``2 0.9 m_Q L w_q``,
        ``w_q = 4.5 rad/s`` (the cable loop three times faster than the load loop).
    k_R, k_Omega : float, optional
        Attitude gains (N m/rad, N m s/rad). Default ``lambda_min(J) 625`` and ``lambda_min(J) 45``
        (25 rad/s, as :class:`flatpilot.control.SE3Controller`).
    """

    k_x: float | None = None
    k_v: float | None = None
    k_q: float | None = None
    k_w: float | None = None
    k_R: float | None = None
    k_Omega: float | None = None

    kind: ClassVar[str] = "payload_cable"
    gain_names: ClassVar[tuple[str, ...]] = ("k_x", "k_v", "k_q", "k_w", "k_R", "k_Omega")

    @staticmethod
    def default_gains(model: PayloadParams) -> dict:
        """Time-scale separated gains: load 1.5 rad/s, cable 4.5 rad/s, attitude 25 rad/s (damping 0.9).

        Twice as fast outer loops (2 and 6 rad/s) converge too with unlimited thrust, but from a
        60 degree cable angle they saturate the rotors of a thrust-to-weight 1.7 pair and diverge.
        """
        M, mL = model.total_mass, model.quad.mass * model.cable_length
        j = float(np.linalg.eigvalsh(model.quad.inertia).min())
        wx, wq = 1.5, 4.5
        return {"k_x": M * wx**2, "k_v": 1.8 * M * wx, "k_q": mL * wq**2, "k_w": 1.8 * mL * wq,
                "k_R": j * 625.0, "k_Omega": j * 45.0}


@dataclass(frozen=True, eq=False)
class PayloadSE3Controller(_PayloadController):
    """Lee's SE(3) law on the quadrotor, fed the load flatness map's thrust vector (kind ``payload_se3``).

    Parameters
    ----------
    model : PayloadParams
    k_x, k_v : float, optional
        Quadrotor position (N/m) and velocity (N s/m) gains. Default ``M 9`` and ``M 5.4``
        (``M = m_Q + m_L``).
    k_R, k_Omega : float, optional
        Attitude gains. Default as :class:`CableController`.
    """

    k_x: float | None = None
    k_v: float | None = None
    k_R: float | None = None
    k_Omega: float | None = None

    kind: ClassVar[str] = "payload_se3"
    gain_names: ClassVar[tuple[str, ...]] = ("k_x", "k_v", "k_R", "k_Omega")

    @staticmethod
    def default_gains(model: PayloadParams) -> dict:
        """SE(3) defaults scaled by the total mass (3 rad/s, damping 0.9) and the smallest inertia."""
        M = model.total_mass
        j = float(np.linalg.eigvalsh(model.quad.inertia).min())
        return {"k_x": M * 9.0, "k_v": M * 5.4, "k_R": j * 625.0, "k_Omega": j * 45.0}


@dataclass(frozen=True, eq=False)
class StabilityConditions:
    """The initial-error and gain conditions of :class:`CableController`'s stability proof.

    Truthy when every condition holds; ``failed`` names the first that does not.

    Attributes
    ----------
    psi_q, psi_R : float
        ``1 - q . q_c`` and ``Psi(R, R_c)`` at the given state (both in [0, 2]).
    cable_energy, cable_bound : float
        ``m_Q L |e_q'|^2`` (J) and ``2 k_q (1 - psi_q)``.
    attitude_energy, attitude_bound : float
        ``lambda_min(J) |e_W|^2`` and ``2 k_R (1 - psi_R)``.
    failed : str or None
    """

    psi_q: float
    psi_R: float
    cable_energy: float
    cable_bound: float
    attitude_energy: float
    attitude_bound: float
    failed: str | None = field(default=None)

    def __bool__(self) -> bool:
        return self.failed is None


def stability_conditions(controller: CableController, state, row) -> StabilityConditions:
    """Check the stability proof's conditions for ``controller`` at ``state`` and reference ``row``.

    Parameters
    ----------
    controller : CableController
    state : array_like, shape (19,) or (23,)
        Payload state (taut cable).
    row : array_like, shape (37,)
        Control reference row at the same time.

    Returns
    -------
    StabilityConditions
    """
    if not isinstance(controller, CableController):
        raise InvalidInput(f"controller: expected CableController, got {type(controller).__name__}")
    x = check_array("state", state, ndim=1)
    r = check_array("row", row, shape=(CONTROL_REF_DIM,))
    diag = np.empty(8)
    _cable_diagnostics(x, r, controller.gains_vector(), controller.packed_model(), diag)
    p = controller.model
    j = float(np.linalg.eigvalsh(p.quad.inertia).min())
    psi_q, eq1, psi_R, ew = diag[0], diag[1], diag[2], diag[3]
    cable = (p.quad.mass * p.cable_length * eq1, 2 * controller.k_q * (1 - psi_q))
    att = (j * ew, 2 * controller.k_R * (1 - psi_R))
    failed = None
    for ok, what in ((psi_q < 1, "Psi_q(0) < 1 (cable within 90 degrees of q_c)"),
                     (cable[0] < cable[1], "m_Q L |e_q'(0)|^2 < 2 k_q (1 - Psi_q(0))"),
                     (psi_R < 1, "Psi_R(0) < 1 (attitude within 90 degrees of R_c)"),
                     (att[0] < att[1], "lambda_min(J) |e_W(0)|^2 < 2 k_R (1 - Psi_R(0))")):
        if not ok:
            failed = what
            break
    return StabilityConditions(float(psi_q), float(psi_R), float(cable[0]), float(cable[1]),
                               float(att[0]), float(att[1]), failed)


def controller_rows(controller, reference, times) -> np.ndarray:
    """The control reference rows of a load reference for ``controller``'s model, shape (K, 37).

    The reference sampler of the payload controller kinds (:mod:`flatpilot.control.dispatch`):
    the load's flat outputs through the flatness map of the model the controller believes in
    (:func:`flatpilot.trajectory.payload_flatness.payload_flat_state`).

    Parameters
    ----------
    controller : CableController or PayloadSE3Controller
    reference : object
        A load reference: ``load_outputs(t) -> (K, 24)`` (:mod:`flatpilot.trajectory.payload_flatness`).
    times : array_like, shape (K,)
        Times (s).

    Raises
    ------
    InvalidInput
        When ``reference`` has no ``load_outputs`` or gives rows of another shape or non-finite ones.
    """
    from flatpilot.trajectory.payload_flatness import LOAD_REF_DIM, payload_flat_state

    if not callable(getattr(reference, "load_outputs", None)):
        raise InvalidInput(f"reference: {type(controller).__name__} follows a load reference with "
                           f"load_outputs(t); {type(reference).__name__} has none")
    t = check_array("times", times, ndim=1)
    outputs = check_array("reference.load_outputs(t)", reference.load_outputs(t), shape=(t.size, LOAD_REF_DIM))
    return payload_flat_state(outputs, controller.model).control_rows()


def hover_row(params: PayloadParams, load_position, yaw: float = 0.0) -> np.ndarray:
    """The control reference row of the load hanging still at ``load_position`` (m), shape (37,).

    Parameters
    ----------
    params : PayloadParams
    load_position : array_like, shape (3,)
    yaw : float, optional
        Heading (rad).
    """
    pos = check_array("load_position", load_position, shape=(3,))
    row = np.zeros(CONTROL_REF_DIM)
    row[0:3] = pos
    row[15] = float(yaw)
    row[18:21] = pos + [0.0, 0.0, params.cable_length]
    row[26] = params.weight
    return row


# ---- kernels -------------------------------------------------------------------------------------
@nb.njit(**LOOP_KERNEL)
def _cable_targets(x, r, gains, plant):
    """Thrust vector ``F`` and the cable-loop quantities of the CDC 2013 law (module docstring)."""
    kx, kv, kq, kw = gains[0], gains[1], gains[2], gains[3]
    mq, g, L, ml = plant[0], plant[1], plant[_L], plant[_ML]
    M = mq + ml
    n = np.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8])
    q = (x[6] / n, x[7] / n, x[8] / n)
    dq = (x[9], x[10], x[11])
    rad = _dot(q, dq)
    dq = _lin(1.0, dq, -rad, q)                          # the cable rate orthogonal to q
    qq = _dot(dq, dq)
    ex = (x[0] - r[0], x[1] - r[1], x[2] - r[2])
    ev = (x[3] - r[3], x[4] - r[4], x[5] - r[5])
    A = (-kx * ex[0] - kv * ev[0] + M * r[6] + mq * L * qq * q[0],
         -kx * ex[1] - kv * ev[1] + M * r[7] + mq * L * qq * q[1],
         -kx * ex[2] - kv * ev[2] + M * (r[8] + g) + mq * L * qq * q[2])
    # load acceleration under F_n: (M)(a_L + g e3) = (A . q - m_Q L q'.q') q
    s = (_dot(A, q) - mq * L * qq) / M
    ea = (s * q[0] - r[6], s * q[1] - r[7], s * q[2] - g - r[8])
    # m_Q L d/dt ((q'.q') q) = m_Q L (q'.q') q' + m_Q L d/dt (q'.q') q, the last rate from the reference
    c = r[33]
    A1 = (-kx * ev[0] - kv * ea[0] + M * r[9] + mq * L * qq * dq[0] + c * q[0],
          -kx * ev[1] - kv * ea[1] + M * r[10] + mq * L * qq * dq[1] + c * q[1],
          -kx * ev[2] - kv * ea[2] + M * r[11] + mq * L * qq * dq[2] + c * q[2])
    A2 = (-kx * ea[0] + M * r[12] + r[34], -kx * ea[1] + M * r[13] + r[35], -kx * ea[2] + M * r[14] + r[36])
    if _dot(A, A) > (_TINY * M * g) ** 2:
        u, u1, u2 = _unit(A, A1, A2)
    else:
        u, u1, u2 = (-q[0], -q[1], -q[2]), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    qc, qc1, qc2 = (-u[0], -u[1], -u[2]), (-u1[0], -u1[1], -u1[2]), (-u2[0], -u2[1], -u2[2])
    An = _dot(A, q)
    eq = _cross(q, _cross(q, qc))
    wc = _cross(qc, qc1)
    wcq = _cross(wc, q)
    eq1 = (dq[0] - wcq[0], dq[1] - wcq[1], dq[2] - wcq[2])
    c1 = mq * L * _dot(q, wc)
    qxdq = _cross(q, dq)
    ff2 = _cross(_cross(qc, qc2), q)
    F = (An * q[0] + kq * eq[0] + kw * eq1[0] - c1 * qxdq[0] - mq * L * ff2[0],
         An * q[1] + kq * eq[1] + kw * eq1[1] - c1 * qxdq[1] - mq * L * ff2[1],
         An * q[2] + kq * eq[2] + kw * eq1[2] - c1 * qxdq[2] - mq * L * ff2[2])
    return F, q, qc, eq1


@nb.njit(**LOOP_KERNEL)
def cable_kernel(x, r, gains, plant, out):
    """Compiled :class:`CableController`; ``gains = [k_x, k_v, k_q, k_w, k_R, k_Omega]``.

    ``x`` payload state, ``r`` control reference row (37,), ``plant`` the packed payload model;
    writes ``[F, Mx, My, Mz, Psi]`` into ``out`` (5,).
    """
    F, q, qc, eq1 = _cable_targets(x, r, gains, plant)
    _attitude(x, r, F, gains[4], gains[5], plant, out)


@nb.njit(**LOOP_KERNEL)
def _attitude(x, r, F, kR, kO, plant, out):
    """Thrust ``F . b3`` and Lee's attitude law towards ``b3c = F / |F|``, feed-forward from the reference."""
    R = _rotmat(x)
    b3 = (R[2], R[5], R[8])
    w = (x[16], x[17], x[18])
    F1 = (r[27], r[28], r[29])
    F2 = (r[30], r[31], r[32])
    d1, d2, d3, W, W1 = desired_attitude(F, F1, F2, r[15], r[16], r[17], R, (plant[0] + plant[_ML]) * plant[1])
    out[0] = _dot(F, b3)
    attitude_moment(R, w, d1, d2, d3, d1, d2, d3, W, W1, (kR, kR, kR), (kO, kO, kO), plant[2:11], False, out)


@nb.njit(**LOOP_KERNEL)
def payload_se3_kernel(x, r, gains, plant, out):
    """Compiled :class:`PayloadSE3Controller`; ``gains = [k_x, k_v, k_R, k_Omega]``."""
    kx, kv = gains[0], gains[1]
    L = plant[_L]
    ex = (x[0] - L * x[6] - r[18], x[1] - L * x[7] - r[19], x[2] - L * x[8] - r[20])
    ev = (x[3] - L * x[9] - r[21], x[4] - L * x[10] - r[22], x[5] - L * x[11] - r[23])
    A = (-kx * ex[0] - kv * ev[0] + r[24], -kx * ex[1] - kv * ev[1] + r[25], -kx * ex[2] - kv * ev[2] + r[26])
    R = _rotmat(x)
    b3 = (R[2], R[5], R[8])
    w = (x[16], x[17], x[18])
    A1 = (r[27] - kx * ev[0], r[28] - kx * ev[1], r[29] - kx * ev[2])
    A2 = (r[30], r[31], r[32])
    d1, d2, d3, W, W1 = desired_attitude(A, A1, A2, r[15], r[16], r[17], R, (plant[0] + plant[_ML]) * plant[1])
    out[0] = _dot(A, b3)
    attitude_moment(R, w, d1, d2, d3, d1, d2, d3, W, W1, (gains[2], gains[2], gains[2]),
                    (gains[3], gains[3], gains[3]), plant[2:11], False, out)


@nb.njit(cache=True, error_model="numpy")
def _cable_diagnostics(x, r, gains, plant, out):
    """``[Psi_q, |e_q'|^2, Psi_R, |e_W|^2]`` of the cable controller at one state, into ``out[:4]``."""
    F, q, qc, eq1 = _cable_targets(x, r, gains, plant)
    out[0] = 1.0 - _dot(q, qc)
    out[1] = _dot(eq1, eq1)
    R = _rotmat(x)
    d1, d2, d3, W, W1 = desired_attitude(F, (r[27], r[28], r[29]), (r[30], r[31], r[32]), r[15], r[16], r[17],
                                         R, (plant[0] + plant[_ML]) * plant[1])
    c0, c1, c2 = (R[0], R[3], R[6]), (R[1], R[4], R[7]), (R[2], R[5], R[8])
    out[2] = 0.5 * (3.0 - _dot(d1, c0) - _dot(d2, c1) - _dot(d3, c2))
    FW = _lin3(W[0], d1, W[1], d2, W[2], d3)
    ew = (x[16] - _dot(c0, FW), x[17] - _dot(c1, FW), x[18] - _dot(c2, FW))
    out[3] = _dot(ew, ew)

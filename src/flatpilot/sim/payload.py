"""Compiled, batched closed loop of the quadrotor with a cable-suspended load.

Per step of ``dt``: the controller (:mod:`flatpilot.control.payload`) reads the state and the
control reference row of that time, its wrench is allocated to rotor thrusts within limits
(:func:`flatpilot.vehicles.mixing.allocate_one`; with motor dynamics the commanded rotor speeds
are ``sqrt(f_i / k_thrust)``), and the hybrid model (:func:`flatpilot.vehicles.payload.step_kernel`)
advances one RK4 step with the thrusts held, wind and drag acting on both bodies. A vehicle whose
state or command stops being finite stops with ``DIVERGED`` / ``NONFINITE_COMMAND``.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad
>>> from flatpilot.control.payload import CableController, hover_row
>>> from flatpilot.sim.payload import simulate_payload
>>> p = PayloadParams(preset("hector"), load_mass=0.3, cable_length=1.0)
>>> sys = SuspendedLoad(p)
>>> rows = np.tile(hover_row(p, [1.0, 0.0, 1.0]), (2001, 1))
>>> fl = simulate_payload(sys, CableController(p), rows, sys.hover_state([0.0, 0.0, 1.0]), 2e-3, every=10)
>>> fl.states.shape, bool(fl.status)
((201, 19), True)
>>> bool(np.linalg.norm(fl.states[-1, :3] - [1, 0, 1]) < 0.05)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from flatpilot.control.payload import CableController, PayloadSE3Controller, control_kernel
from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.sim.result import ExitStatus
from flatpilot.vehicles.mixing import allocate_one
from flatpilot.vehicles.payload import CONTROL_REF_DIM, SuspendedLoad, step_kernel

__all__ = ["PayloadFlight", "simulate_payload", "fly_kernel", "reference_rows"]


@dataclass(frozen=True, eq=False)
class PayloadFlight:
    """Histories of a payload closed loop, recorded every ``every`` steps.

    Attributes
    ----------
    time : numpy.ndarray, shape (K,)
        Recorded times (s).
    states : numpy.ndarray, shape (K, N, n) or (K, n)
        Payload states (:mod:`flatpilot.vehicles.payload` layout).
    tension : numpy.ndarray, shape (K, N) or (K,)
        Cable tension at the start of the step from each time (N; 0 slack; the last record
        repeats the last step's).
    control : numpy.ndarray, shape (K, N, 5) or (K, 5)
        Controller output ``[F, Mx, My, Mz, Psi]``.
    rows : numpy.ndarray, shape (K, 37)
        The control reference rows at the recorded times.
    status : numpy.ndarray of ExitStatus values, shape (N,), or one ExitStatus
    cable_length : float
        ``L`` (m), for the quadrotor's position ``x_L - L q``.
    """

    time: np.ndarray
    states: np.ndarray
    tension: np.ndarray
    control: np.ndarray
    rows: np.ndarray
    status: object
    cable_length: float

    @property
    def load_error(self) -> np.ndarray:
        """``|x_L - x_L,d|`` (m), shape (K, N) or (K,)."""
        d = self.states[..., 0:3] - (self.rows[:, None, 0:3] if self.states.ndim == 3 else self.rows[:, 0:3])
        return np.linalg.norm(d, axis=-1)

    @property
    def cable_angle(self) -> np.ndarray:
        """Angle of the cable from the downward vertical (rad), shape (K, N) or (K,)."""
        q = self.states[..., 6:9]
        return np.arccos(np.clip(-q[..., 2] / np.linalg.norm(q, axis=-1), -1.0, 1.0))

    @property
    def quad_positions(self) -> np.ndarray:
        """Quadrotor positions ``x_L - L q`` (m), shape (K, N, 3) or (K, 3)."""
        return self.states[..., 0:3] - self.cable_length * self.states[..., 6:9]

    @property
    def slack(self) -> np.ndarray:
        """True where the cable is slack (``|q| < 1``), shape (K, N) or (K,)."""
        return np.linalg.norm(self.states[..., 6:9], axis=-1) < 1.0 - 1e-9


def reference_rows(reference, params, times) -> np.ndarray:
    """Control reference rows of a load reference at ``times`` (s), shape (K, 37).

    Parameters
    ----------
    reference : LoadReference
        Anything with ``load_outputs(t) -> (K, 24)`` (:mod:`flatpilot.trajectory.payload_flatness`).
    params : PayloadParams
        The model whose flatness map turns the load trajectory into quadrotor feed-forward.
    times : array_like, shape (K,)
    """
    from flatpilot.trajectory.payload_flatness import payload_flat_state

    t = check_array("times", times, ndim=1)
    return payload_flat_state(reference.load_outputs(t), params).control_rows()


def simulate_payload(system: SuspendedLoad, controller, rows, initial_state, dt: float, *, every: int = 1,
                     wind=None, force=None, torque=None, load_force=None, gains=None) -> PayloadFlight:
    """Fly one vehicle or a batch through the compiled payload closed loop.

    Parameters
    ----------
    system : SuspendedLoad
        The plant (its parameters may differ from the controller's model).
    controller : CableController or PayloadSE3Controller
    rows : array_like, shape (S + 1, 37)
        Control reference rows at times ``0, dt, ..., S dt``: ``S`` steps are flown.
    initial_state : array_like, shape (n,) or (N, n)
    dt : float
        Step (s), > 0.
    every : int, optional
        Record every ``every``-th step (``S`` must be a multiple).
    wind, force, torque, load_force : array_like, shape (3,) or (N, 3), optional
        Constant world wind (m/s), force on the quadrotor (N, world), torque (N m, body), force
        on the load (N, world).
    gains : array_like, shape (N, G), optional
        Per-vehicle gains (default the controller's).

    Returns
    -------
    PayloadFlight
    """
    if not isinstance(system, SuspendedLoad):
        raise InvalidInput(f"system: expected SuspendedLoad, got {type(system).__name__}")
    if not isinstance(controller, (CableController, PayloadSE3Controller)):
        raise InvalidInput(f"controller: expected a payload controller, got {type(controller).__name__}")
    dt = check_positive("dt", dt)
    r = np.ascontiguousarray(check_array("rows", rows, shape=(None, CONTROL_REF_DIM)))
    steps = r.shape[0] - 1
    every = int(every)
    if every < 1 or steps < 1 or steps % every:
        raise InvalidInput(f"every: must divide the number of steps ({steps}), got {every}")
    x0 = check_array("initial_state", initial_state)
    single = x0.ndim == 1
    x0 = np.ascontiguousarray(np.atleast_2d(x0))
    if x0.shape[1] != system.state_dim:
        raise InvalidInput(f"initial_state: expected last dimension {system.state_dim}, got {x0.shape}")
    n = x0.shape[0]
    dist = [np.ascontiguousarray(np.broadcast_to(check_array(k, np.zeros(3) if v is None else v), (n, 3)))
            for k, v in (("wind", wind), ("force", force), ("torque", torque), ("load_force", load_force))]
    G = controller.gains_vector()
    g = np.ascontiguousarray(np.broadcast_to(G if gains is None else check_array("gains", gains), (n, G.size)))
    quad = system.params.quad
    K = steps // every + 1
    states = np.empty((K, n, x0.shape[1]))
    tension = np.empty((K, n))
    control = np.empty((K, n, 5))
    status = np.zeros(n, dtype=np.int64)
    fly_kernel(controller.kind, x0, r, g, controller.packed_model(), system.plant,
               np.ascontiguousarray(np.linalg.inv(quad.mixing_matrix)), quad.rotor_thrust_min, quad.rotor_thrust_max,
               quad.k_thrust or 1.0, system.motor_dynamics, dist[0], dist[1], dist[2], dist[3], dt, every,
               states, tension, control, status)
    stat = [ExitStatus(int(s)) for s in status]
    time = np.arange(K) * every * dt
    rec = r[::every]
    if single:
        return PayloadFlight(time, states[:, 0], tension[:, 0], control[:, 0], rec, stat[0], system.params.cable_length)
    return PayloadFlight(time, states, tension, control, rec, np.array(stat, dtype=object), system.params.cable_length)


@nb.njit(cache=True, error_model="numpy", parallel=True)
def fly_kernel(kind, x0, rows, gains, model, plant, A_inv, f_min, f_max, k_thrust, motors,
               wind, fq, tq, fl, dt, every, states, tension, control, status):
    """The compiled loop of :func:`simulate_payload` (argument meanings there); fills the histories.

    Vehicles run in parallel; each has its own scratch arrays (allocated once per vehicle, not
    per step). A vehicle that stops keeps its last state in the remaining records, with zero
    tension and control.
    """
    for v in nb.prange(x0.shape[0]):
        _fly_one(v, kind, x0, rows, gains, model, plant, A_inv, f_min, f_max, k_thrust, motors,
                 wind, fq, tq, fl, dt, every, states, tension, control, status)


@nb.njit(cache=True, error_model="numpy")
def _fly_one(v, kind, x0, rows, gains, model, plant, A_inv, f_min, f_max, k_thrust, motors,
             wind, fq, tq, fl, dt, every, states, tension, control, status):
    """One vehicle of :func:`fly_kernel`."""
    n = x0.shape[1]
    steps = rows.shape[0] - 1
    scratch = np.empty((6, n))
    x = np.empty(n)
    nxt = np.empty(n)
    out = np.empty(5)
    f = np.empty(4)
    u = np.empty(4)
    for i in range(n):
        x[i] = x0[v, i]
    status[v] = 0
    j = 0
    T = 0.0
    for k in range(steps + 1):
        control_kernel(kind, x, rows[k], gains[v], model, out)
        finite = True
        for i in range(5):
            finite = finite and np.isfinite(out[i])
        if not finite:
            status[v] = 3
        if finite and k < steps:
            allocate_one(out, A_inv, f_min, f_max, f)
            if motors:
                for i in range(4):
                    u[i] = np.sqrt(f[i] / k_thrust)
            else:
                for i in range(4):
                    u[i] = f[i]
            T = step_kernel(x, u, plant, wind[v], fq[v], tq[v], fl[v], motors, dt, scratch, nxt)
        if k % every == 0:
            for i in range(n):
                states[j, v, i] = x[i]
            for i in range(5):
                control[j, v, i] = out[i] if finite else 0.0
            tension[j, v] = T
            j += 1
        if not finite or k == steps:
            break
        for i in range(n):
            if not np.isfinite(nxt[i]) or abs(nxt[i]) > 1e9:
                status[v] = 2
        if status[v] != 0:
            break
        for i in range(n):
            x[i] = nxt[i]
    while j < states.shape[0]:
        for i in range(n):
            states[j, v, i] = x[i]
        for i in range(5):
            control[j, v, i] = 0.0
        tension[j, v] = 0.0
        j += 1

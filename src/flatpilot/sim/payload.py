"""Closed loop of the quadrotor with a cable-suspended load on precomputed control rows.

:func:`simulate_payload` and :func:`fly_kernel` fly the pair through the generic compiled
closed loop (:mod:`flatpilot.sim.closed_loop`) as the ``payload`` / ``payload_motors`` plant
kinds (:mod:`flatpilot.sim.payload_plant`) with the payload controller kinds
(:mod:`flatpilot.control.payload`), from control reference rows given directly, without the
loop's guards (no ground plane, tracking limit or world; :func:`flatpilot.sim.simulate` flies the
same kinds with them, from a load reference). Per step of ``dt``: the controller reads the state
and the control row of that time, its wrench is allocated to rotor thrusts within limits (with
motor dynamics the commanded rotor speeds are ``sqrt(f_i / k_thrust)``), and the hybrid model
(:func:`flatpilot.vehicles.payload.step_kernel`) advances one RK4 step with the thrusts held,
wind and drag acting on both bodies. A vehicle whose state or command stops being finite stops
with ``DIVERGED`` / ``NONFINITE_COMMAND``; its later records repeat its last recorded state and
command, with zero tension.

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

import numpy as np

from flatpilot.control.dispatch import memory_width, registered_controllers
from flatpilot.control.payload import CableController, PayloadSE3Controller, controller_rows
from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.sim.closed_loop import fly_batch
from flatpilot.sim.guards import empty_world
from flatpilot.sim.kinds import Measured, estimator_kind, registered_plants
from flatpilot.sim.payload_plant import FORCE_DIM, tension_history
from flatpilot.sim.result import ExitStatus
from flatpilot.vehicles.layout import CONTROL_OUT_DIM
from flatpilot.vehicles.payload import (
    CONTROL_REF_DIM, LOOP_K_THRUST, LOOP_PAYLOAD_PLANT_DIM, LOOP_SPEED_MAX, LOOP_SPEED_MIN, LOOP_THRUST_MAX,
    LOOP_THRUST_MIN, PAYLOAD_PLANT_DIM, SuspendedLoad,
)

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
    return controller_rows(CableController(params), reference, times)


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
    control = np.empty((K, n, CONTROL_OUT_DIM))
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


def fly_kernel(kind, x0, rows, gains, model, plant, A_inv, f_min, f_max, k_thrust, motors,
               wind, fq, tq, fl, dt, every, states, tension, control, status):
    """The loop of :func:`simulate_payload` on prepared arrays; fills the histories in place.

    Parameters
    ----------
    kind : str or int
        The controller kind (``CableController.kind`` or ``PayloadSE3Controller.kind``; the
        integers 0 and 1 name them too).
    x0 : ndarray (N, n)
        Initial states.
    rows : ndarray (S + 1, 37)
        Control reference rows: ``S`` steps are flown.
    gains : ndarray (N, G)
        Per-vehicle controller gains.
    model : ndarray (PAYLOAD_PLANT_DIM,)
        The controller's packed model.
    plant : ndarray (PAYLOAD_PLANT_DIM,)
        The packed plant (:func:`flatpilot.vehicles.payload.pack_payload_plant`).
    A_inv : ndarray (4, 4)
        Inverse mixing matrix.
    f_min, f_max : float
        Rotor thrust limits (N).
    k_thrust : float
        Rotor thrust coefficient (N s^2/rad^2): commanded speeds ``sqrt(f / k_thrust)`` with motors.
    motors : bool
        Motor dynamics (the state holds rotor speeds).
    wind, fq, tq, fl : ndarray (N, 3)
        World wind (m/s), force on the quadrotor (N, world), torque (N m, body), force on the load (N).
    dt : float
        Step (s).
    every : int
        Record every ``every``-th step.
    states : ndarray (K, N, n)
        Out: the recorded states.
    tension : ndarray (K, N)
        Out: cable tension at the start of the step from each recorded time (the last record:
        of the final state under the last command).
    control : ndarray (K, N, 5)
        Out: controller output ``[F, Mx, My, Mz, Psi]``.
    status : ndarray (N,) of int
        Out: :class:`~flatpilot.sim.ExitStatus` codes.
    """
    control_kind = _payload_controller_kind(kind)
    plant_kind = registered_plants()["payload_motors" if motors else "payload"]
    measured = estimator_kind(Measured())
    n, dim = x0.shape
    steps = rows.shape[0] - 1
    loop_plant = np.zeros(LOOP_PAYLOAD_PLANT_DIM)
    loop_plant[:PAYLOAD_PLANT_DIM] = plant
    loop_plant[LOOP_THRUST_MIN], loop_plant[LOOP_THRUST_MAX], loop_plant[LOOP_K_THRUST] = f_min, f_max, k_thrust
    loop_plant[LOOP_SPEED_MIN], loop_plant[LOOP_SPEED_MAX] = 0.0, np.inf
    each = lambda a: np.array(np.broadcast_to(a, (n,) + np.shape(a)), order="C")  # noqa: E731  (writable: one loop type)
    force = np.ascontiguousarray(np.concatenate([fq, fl], axis=1).reshape(n, 1, FORCE_DIM))
    index = np.arange(n, dtype=np.int64)
    limits = np.tile([-np.inf, np.inf, 0.0, 0.0, 0.0], (n, 1))
    M = steps // every + 1
    states_v = np.empty((n, M, dim))
    control_v = np.empty((n, M, CONTROL_OUT_DIM))
    applied = np.empty((n, M, 4))
    end_step = np.empty(n, dtype=np.int64)
    fly_batch((plant_kind.key, measured.key, control_kind.key), n,
              np.ascontiguousarray(x0), np.ascontiguousarray(rows)[None], np.zeros(n, dtype=np.int64),
              np.ascontiguousarray(gains), each(model), np.zeros((n, memory_width(control_kind))), each(loop_plant),
              each(A_inv), np.zeros((n, 1)), np.zeros((n, 1)), np.ascontiguousarray(wind.reshape(n, 1, 3)), index,
              force, index, np.ascontiguousarray(tq.reshape(n, 1, 3)), index, np.zeros((1, 1, 13)),
              np.zeros(n, dtype=np.int64), limits, *empty_world(), dt, steps, every, states_v, control_v, applied,
              np.empty((n, 1, dim)), status, end_step, np.empty(n, dtype=np.int64), np.empty((n, 6)))
    states[:] = states_v.swapaxes(0, 1)
    control[:] = control_v.swapaxes(0, 1)
    for v in range(n):
        tension_history(states_v[v], applied[v], plant, wind[v], force[v, 0], motors, tension[:, v])
        if status[v] != ExitStatus.COMPLETE:  # no command or tension after the stop
            stop = end_step[v] // every + (status[v] == ExitStatus.DIVERGED or end_step[v] % every != 0)
            control[stop:, v] = 0.0
            tension[stop:, v] = 0.0


def _payload_controller_kind(kind):
    """The registered payload controller kind named by ``kind`` (its name, or 0 / 1)."""
    names = {0: CableController.kind, 1: PayloadSE3Controller.kind}
    name = names.get(kind, kind) if not isinstance(kind, bool) else kind
    found = registered_controllers().get(name) if isinstance(name, str) else None
    if found is None or found.reads != "payload":
        raise InvalidInput(f"kind: expected a payload controller kind ({', '.join(names.values())}), got {kind!r}")
    return found

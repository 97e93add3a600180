"""Closed-loop simulation of one quadrotor or a batch: :func:`simulate`.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import Quadrotor, preset
>>> from flatpilot.control import HoverPD
>>> from flatpilot.sim import simulate, Hover
>>> p = preset("crazyflie")
>>> quad = Quadrotor(p)
>>> x0 = quad.hover_state([0.5, 0.0, 1.0])          # 0.5 m off the set point
>>> res = simulate(quad, HoverPD(p), Hover([0.0, 0.0, 1.0]), duration=4.0, dt=0.002, initial_state=x0)
>>> bool(res.status), res.states.shape
(True, (2001, 13))
>>> bool(np.linalg.norm(res.positions[-1] - [0, 0, 1]) < 1e-3)
True
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flatpilot.control.base import CONTROL_OUT_DIM, QuadController
from flatpilot.control.dispatch import check_reference
from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.sim.closed_loop import run_closed_loop
from flatpilot.sim.disturbances import Disturbances
from flatpilot.sim.reference import evaluate_reference
from flatpilot.sim.result import SimulationResult
from flatpilot.vehicles.layout import FLAT_POS, FLAT_YAW
from flatpilot.vehicles.quadrotor import Quadrotor

__all__ = ["simulate"]


def _as_list(name, value, kind):
    items = list(value) if isinstance(value, Sequence) and not isinstance(value, (str, np.ndarray)) else [value]
    if not items:
        raise InvalidInput(f"{name}: empty sequence")
    for item in items:
        if kind is not None and not isinstance(item, kind):
            raise InvalidInput(f"{name}: expected {kind.__name__}, got {type(item).__name__}")
    return items


def _batch_size(**lengths):
    n = max(lengths.values())
    for name, length in lengths.items():
        if length not in (1, n):
            raise InvalidInput(f"{name}: has {length} entries; expected 1 or {n} (the batch size)")
    return n


def _initial_states(initial_state, vehicles, ref_starts, n):
    if initial_state is None:
        return np.stack([vehicles[i % len(vehicles)].hover_state(ref_starts[i % len(ref_starts)][FLAT_POS],
                                                                 ref_starts[i % len(ref_starts)][FLAT_YAW])
                         for i in range(n)])
    x0 = check_array("initial_state", initial_state)
    dim = vehicles[0].state_dim
    x0 = np.atleast_2d(x0)
    if x0.ndim != 2 or x0.shape[1] != dim:
        raise InvalidInput(f"initial_state: expected shape ({dim},) or (N, {dim}), got {np.shape(initial_state)}")
    q = np.linalg.norm(x0[:, 6:10], axis=1)
    if np.any(q < 1e-9):
        raise InvalidInput("initial_state: quaternion part is zero")
    x0 = np.broadcast_to(x0, (n, dim)).copy()
    x0[:, 6:10] /= np.linalg.norm(x0[:, 6:10], axis=1, keepdims=True)
    return x0


def simulate(vehicle, controller, reference, duration=None, dt: float = 0.002, *, initial_state=None,
             disturbances: Disturbances | None = None, record_every: int = 1) -> SimulationResult:
    """Fly one vehicle, or a batch, in closed loop with fixed-step RK4.

    Parameters
    ----------
    vehicle : Quadrotor or sequence of Quadrotor
        The plant(s). A sequence gives each vehicle of the batch its own parameters (all with the
        same ``motor_dynamics``).
    controller : QuadController or sequence of QuadController
        A sequence must hold controllers of one class (per-vehicle gains or models).
    reference : reference or sequence of references
        Objects with ``duration`` and ``flat_outputs(t) -> (K, 18)``.
    duration : float, optional
        Simulated time (s); defaults to the longest finite reference duration.
    dt : float
        Integration and control step (s).
    initial_state : array_like, shape (n,) or (N, n), optional
        Default: at rest on each reference's start position and yaw.
    disturbances : Disturbances, optional
        Wind, gusts, impulses and sensor noise (seeded).
    record_every : int
        Keep every ``record_every``-th step in the result (the last step is always reachable when
        it divides the step count).

    Returns
    -------
    SimulationResult
        Vehicle axis dropped when every argument described a single vehicle.

    Raises
    ------
    InvalidInput
        For wrong types, shapes, non-finite values, ``dt <= 0``, mismatched batch sizes, or a
        missing duration, before anything is simulated.
    """
    vehicles = _as_list("vehicle", vehicle, Quadrotor)
    controllers = _as_list("controller", controller, QuadController)
    references = _as_list("reference", reference, None)
    if len({type(c) for c in controllers}) > 1:
        raise InvalidInput("controller: a batch must use one controller class")
    if len({v.motor_dynamics for v in vehicles}) > 1:
        raise InvalidInput("vehicle: a batch must agree on motor_dynamics")
    for ref in references:
        check_reference(controllers[0], ref)
    dt = check_positive("dt", dt)
    if not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise InvalidInput(f"record_every: expected a positive integer, got {record_every!r}")
    if duration is None:
        finite = [r.duration for r in references if np.isfinite(getattr(r, "duration", np.inf))]
        if not finite:
            raise InvalidInput("duration: required when every reference is open-ended")
        duration = max(finite)
    duration = check_positive("duration", duration)
    steps = int(round(duration / dt))
    if steps < 1:
        raise InvalidInput(f"duration: {duration} s is shorter than one step dt = {dt} s")
    t = np.arange(steps + 1) * dt
    n_states = 1 if initial_state is None else np.atleast_2d(np.asarray(initial_state)).shape[0]
    n = _batch_size(vehicle=len(vehicles), controller=len(controllers), reference=len(references),
                    initial_state=n_states)
    refs, ref_index = _distinct_references(references, t, n)
    x0 = _initial_states(initial_state, vehicles, refs[ref_index, 0], n)
    single = n == 1 and (initial_state is None or np.ndim(initial_state) == 1)
    dist = (disturbances or Disturbances()).sample(t, n)
    return _run(vehicles, controllers, refs, ref_index, x0, dist, dt, steps, int(record_every), t, single)


def _distinct_references(references, t, n):
    """Each distinct reference object evaluated once on ``t``: ``(R, K, 18)`` and an index (N,)."""
    slot = {}
    for r in references:
        slot.setdefault(id(r), (len(slot), r))
    refs = np.stack([evaluate_reference(r, t) for _, r in slot.values()])
    index = np.array([slot[id(r)][0] for r in references], dtype=np.int64)
    return refs, np.broadcast_to(index, (n,)).copy() if len(index) == 1 else index


def _index(count, n):
    return np.arange(n, dtype=np.int64) if count > 1 else np.zeros(n, dtype=np.int64)


def _run(vehicles, controllers, refs, ref_index, x0, dist, dt, steps, stride, t, single):
    n, dim = x0.shape
    gains = np.stack([c.gains_vector() for c in controllers])
    models = np.stack([c.packed_model() for c in controllers])
    plants = np.stack([v.plant for v in vehicles])
    take = lambda a: np.ascontiguousarray(np.broadcast_to(a, (n,) + a.shape[1:]))  # noqa: E731
    rows = steps // stride + 1
    states = np.empty((n, rows, dim))
    control = np.empty((n, rows, CONTROL_OUT_DIM))
    thrusts = np.empty((n, rows, 4))
    status = np.empty(n, dtype=np.int64)
    end_step = np.empty(n, dtype=np.int64)
    sat = np.empty(n, dtype=np.int64)
    p0 = vehicles[0].params
    motors = vehicles[0].motor_dynamics
    run_closed_loop(
        controllers[0].kind, x0, refs, ref_index, take(gains), take(models), take(plants),
        dist["wind"], _index(len(dist["wind"]), n), dist["force"], _index(len(dist["force"]), n),
        dist["torque"], _index(len(dist["torque"]), n), dist["noise"], _index(len(dist["noise"]), n),
        motors, p0.rotor_speed_min or 0.0, p0.rotor_speed_max or 0.0, dt, steps, stride,
        states, control, thrusts, status, end_step, sat,
    )
    return SimulationResult(
        time=t[::stride][:rows], states_batch=states.swapaxes(0, 1), control_batch=control.swapaxes(0, 1),
        thrusts_batch=thrusts.swapaxes(0, 1),
        refs=np.ascontiguousarray(refs[:, ::stride][:, :rows]), ref_index=ref_index,
        status_codes=status, end_time=end_step * dt, saturated_fraction=sat / steps, dt=dt, single=single,
    )

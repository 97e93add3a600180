"""Closed-loop simulation of one vehicle or a batch: :func:`simulate`.

The plant, the estimator and the controller are registered kinds (:mod:`flatpilot.sim.kinds`,
:mod:`flatpilot.control.dispatch`) flown by one compiled loop (:mod:`flatpilot.sim.closed_loop`).
A controller that is not a registered kind but has a method ``wrench(states, refs)`` is flown
through a slower path: the same compiled plant, estimator and guards, with one Python call to
``wrench`` per step for the whole batch.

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

from flatpilot.control.base import QuadController
from flatpilot.control.dispatch import check_reference, controller_kind, memory_width, specialized
from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.sim.closed_loop import (after_control_batch, before_control_batch, finish_batch, fly_batch,
                                       start_batch)
from flatpilot.sim.disturbances import Disturbances
from flatpilot.sim.guards import pack_world
from flatpilot.sim.kinds import Measured, estimator_kind, plant_kind
from flatpilot.sim.reference import evaluate_reference
from flatpilot.sim.result import SimulationResult
from flatpilot.sim.stability import check_step as refuse_unstable_step
from flatpilot.vehicles.layout import CONTROL_OUT_DIM, FLAT_POS, FLAT_YAW, QUAT

__all__ = ["simulate", "TRACK_LIMIT_DIAMETERS"]

#: The default tracking limit, in body diameters (2 x the plant kind's body radius).
TRACK_LIMIT_DIAMETERS = 10.0


def _as_list(name, value, kind=None):
    items = list(value) if isinstance(value, Sequence) and not isinstance(value, (str, np.ndarray)) else [value]
    if not items:
        raise InvalidInput(f"{name}: empty sequence")
    return items


def _batch_size(**lengths):
    n = max(lengths.values())
    for name, length in lengths.items():
        if length not in (1, n):
            raise InvalidInput(f"{name}: has {length} entries; expected 1 or {n} (the batch size)")
    return n


def _initial_states(initial_state, vehicles, ref_starts, n, quat=QUAT):
    if initial_state is None:
        return np.stack([vehicles[i % len(vehicles)].hover_state(ref_starts[i % len(ref_starts)][FLAT_POS],
                                                                 ref_starts[i % len(ref_starts)][FLAT_YAW])
                         for i in range(n)])
    x0 = check_array("initial_state", initial_state)
    dim = vehicles[0].state_dim
    x0 = np.atleast_2d(x0)
    if x0.ndim != 2 or x0.shape[1] != dim:
        raise InvalidInput(f"initial_state: expected shape ({dim},) or (N, {dim}), got {np.shape(initial_state)}")
    q = np.linalg.norm(x0[:, quat], axis=1)
    if np.any(q < 1e-9):
        raise InvalidInput("initial_state: quaternion part is zero")
    x0 = np.broadcast_to(x0, (n, dim)).copy()
    x0[:, quat] /= np.linalg.norm(x0[:, quat], axis=1, keepdims=True)
    return x0


def simulate(vehicle, controller, reference, duration=None, dt: float = 0.002, *, initial_state=None,
             disturbances: Disturbances | None = None, record_every: int = 1, world=None, floor="auto",
             track_limit="auto", estimator=None, check_step: bool = True, radius=None, plant_rows=None,
             gain_rows=None) -> SimulationResult:
    """Fly one vehicle, or a batch, in closed loop with fixed-step RK4.

    Parameters
    ----------
    vehicle : Quadrotor (or another registered plant kind), or a sequence of them
        The plant(s). A sequence gives each vehicle of the batch its own parameters (all of one
        plant kind, e.g. the same ``motor_dynamics``).
    controller : QuadController, sequence of QuadController, or an object with ``wrench``
        A sequence must hold controllers of one class (per-vehicle gains or models). Any other
        object with a method ``wrench(states (N, m), refs (N, 18)) -> (N, 5) or (N, 4)``
        (``[F, Mx, My, Mz(, Psi)]``, N and N m; m the estimator's output width, 13 or 17 for the
        quadrotor) is flown for the whole batch through the slower Python path; its optional
        attribute ``needs`` (0..4) is checked against the references.
    reference : reference or sequence of references
        Objects with ``duration`` and ``flat_outputs(t) -> (K, 18)``, or what the controller
        kind's own sampler reads (the payload controllers: a load reference with
        ``load_outputs(t)``); each distinct object is evaluated once and shared through an index.
        A single reference's writable, contiguous array is read in place, not copied, and the
        result keeps it: a reference must not change an array it returned.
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
    world : World, optional
        A 3-D world: a vehicle whose body sphere touches an obstacle or leaves the bounds stops
        with ``COLLIDED``. Without a world that status is never produced.
    floor : float, None or "auto"
        Height (m) of the ground plane: a vehicle whose centre goes below it stops with
        ``CRASHED``. ``"auto"``: the world's lower z bound, or 0 without a world; ``None``: no
        ground.
    track_limit : float, None or "auto"
        Distance (m) from the reference beyond which a vehicle stops with ``LOST_TRACK``.
        ``"auto"``: 10 body diameters (:data:`TRACK_LIMIT_DIAMETERS`; the quadrotor's body radius
        is 1.5 arm lengths); ``None``: no limit.
    estimator : object, optional
        A registered estimator kind between the plant and the controller; default
        :class:`~flatpilot.sim.kinds.Measured` (the true state plus the sampled sensor noise).
    check_step : bool
        Refuse a ``dt`` above the largest stable step of the plant and controller
        (:mod:`flatpilot.sim.stability`); on by default.
    radius : float, optional
        Radius (m) of the body sphere the world guard checks; default the plant kind's body radius.
    plant_rows : array_like, shape (N, Q), optional
        Each vehicle's packed plant row in place of its vehicle's own (the plant kind's ``pack``):
        a batch of one vehicle perturbed per vehicle (mass, inertia) without an object each. The
        vehicles still give the kind, the state layout, the actuator matrix and the step limit.
    gain_rows : array_like, shape (N, G), optional
        Each vehicle's controller gains in place of ``gains_vector()`` (one controller class);
        the step-size check covers every distinct row.

    Returns
    -------
    SimulationResult
        Vehicle axis dropped when every argument described a single vehicle. ``end_time``,
        ``end_position`` and ``end_velocity`` say when, where and how fast each vehicle stopped.

    Raises
    ------
    InvalidInput
        For wrong types, shapes, non-finite values, ``dt <= 0``, a ``dt`` above the largest stable
        step (the message gives that step), mismatched batch sizes, or a missing duration, before
        anything is simulated.
    """
    vehicles = _as_list("vehicle", vehicle)
    plant = plant_kind(vehicles[0])
    if any(plant_kind(v) is not plant for v in vehicles):
        raise InvalidInput("vehicle: a batch must be of one plant kind (e.g. agree on motor_dynamics)")
    python_law = _python_law(controller)
    controllers = [controller] if python_law else _as_list("controller", controller)
    if not python_law:
        if len({type(c) for c in controllers}) > 1:
            raise InvalidInput("controller: a batch must use one controller class")
        control = controller_kind(controllers[0])
        if control.reads != plant.provides:
            raise InvalidInput(f"controller: {control.cls.__name__} reads a {control.reads!r} state; "
                               f"the plant kind {plant.name!r} provides {plant.provides!r}")
    references = _as_list("reference", reference)
    sampler = None if python_law else control.rows
    for ref in references:
        if sampler is None:
            check_reference(controllers[0], ref)
    dt = check_positive("dt", dt)
    if not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise InvalidInput(f"record_every: expected a positive integer, got {record_every!r}")
    duration = _duration(duration, references)
    steps = int(round(duration / dt))
    if steps < 1:
        raise InvalidInput(f"duration: {duration} s is shorter than one step dt = {dt} s")
    t = np.arange(steps + 1) * dt
    n_states = 1 if initial_state is None else np.atleast_2d(np.asarray(initial_state)).shape[0]
    n = _batch_size(vehicle=len(vehicles), controller=len(controllers), reference=len(references),
                    initial_state=n_states)
    estimator = Measured() if estimator is None else estimator
    estimate = estimator_kind(estimator)
    packed_world = pack_world(world)
    limits = _limits(plant, vehicles, world, floor, track_limit, n, radius)
    plant_rows = _rows("plant_rows", plant_rows, n, lambda: plant.pack(vehicles[0]).size)
    if python_law and gain_rows is not None:
        raise InvalidInput("gain_rows: only for a registered controller kind (it has a gains vector)")
    gain_rows = _rows("gain_rows", gain_rows, n, lambda: controllers[0].gains_vector().size)
    if check_step and not python_law:
        refuse_unstable_step(vehicles, _with_gain_rows(controllers, gain_rows), dt)
    refs, ref_index = _distinct_references(references, t, n, _rows_of(sampler, controllers[0], t))
    x0 = _initial_states(initial_state, vehicles, refs[ref_index, 0], n, plant.quaternion)
    single = n == 1 and (initial_state is None or np.ndim(initial_state) == 1)
    dist = _plant_disturbances(plant, (disturbances or Disturbances()).sample(t, n))
    flight = _Flight(plant, estimate, estimator, vehicles, refs, ref_index, x0, dist, limits, packed_world, dt,
                     steps, int(record_every), plant_rows)
    if python_law:
        flight.fly_python(controller)
    else:
        flight.fly_compiled(control, controllers, gain_rows)
    return flight.result(t, single)


def _python_law(controller) -> bool:
    """Whether ``controller`` goes through the Python path (not a registered kind, has ``wrench``)."""
    if isinstance(controller, Sequence) and not isinstance(controller, (str, np.ndarray)):
        return False
    try:
        controller_kind(controller)
        return False
    except InvalidInput:
        if callable(getattr(controller, "wrench", None)):
            return True
        raise


def _duration(duration, references):
    if duration is None:
        finite = [r.duration for r in references if np.isfinite(getattr(r, "duration", np.inf))]
        if not finite:
            raise InvalidInput("duration: required when every reference is open-ended")
        duration = max(finite)
    return check_positive("duration", duration)


def _rows(name, rows, n, width):
    """Per-vehicle parameter rows checked: None, or (N, width()) finite floats."""
    if rows is None:
        return None
    rows, width = check_array(name, rows, ndim=2), width()
    if rows.shape != (n, width):
        raise InvalidInput(f"{name}: expected shape ({n}, {width}), got {rows.shape}")
    return np.ascontiguousarray(rows)


def _with_gain_rows(controllers, gain_rows):
    """The controllers the step-size check sees: one per distinct gain row when rows are given."""
    if gain_rows is None:
        return controllers
    return [controllers[0].with_gains_vector(row) for row in np.unique(gain_rows, axis=0)]


def _limits(plant, vehicles, world, floor, track_limit, n, body_radius=None):
    """``(N, 3 + K)`` ``[floor z, tracking limit, body radius]`` then the plant kind's guard row, per vehicle."""
    radius = np.array([plant.size(v) for v in vehicles], dtype=float)
    if isinstance(floor, str) and floor == "auto":
        floor = float(world.bounds.lower[2]) if world is not None else 0.0
    floor = -np.inf if floor is None else check_array("floor", floor, shape=())
    if isinstance(track_limit, str) and track_limit == "auto":
        track = TRACK_LIMIT_DIAMETERS * 2.0 * radius
    elif track_limit is None:
        track = np.full(radius.shape, np.inf)
    else:
        track = np.full(radius.shape, check_positive("track_limit", track_limit))
    extra = np.stack([np.atleast_1d(plant.guard_row(v)) for v in vehicles])
    out = np.empty((n, 3 + extra.shape[1]))
    out[:, 0] = floor
    out[:, 1] = np.broadcast_to(track, (n,)) if track.size in (1, n) else track[0]
    out[:, 2] = np.broadcast_to(radius, (n,)) if radius.size in (1, n) else radius[0]
    if body_radius is not None:
        out[:, 2] = check_positive("radius", body_radius)
    out[:, 3:] = extra if len(extra) in (1, n) else extra[:1]
    return out


def _rows_of(sampler, controller, t):
    """The reference sampler ``reference -> (K, D)`` rows: the controller kind's, or the flat reference."""
    if sampler is None:
        return lambda reference: evaluate_reference(reference, t)
    return lambda reference: sampler(controller, reference, t)


def _plant_disturbances(plant, dist):
    """The sampled disturbances as the plant kind reads them: force zero-padded to ``force_dim``."""
    if plant.provides != "quadrotor" and np.any(dist["noise"]):
        raise InvalidInput(f"disturbances: sensor noise is defined on the quadrotor state; the plant kind "
                           f"{plant.name!r} has another layout")
    force = dist["force"]
    if force.shape[2] < plant.force_dim:
        pad = np.zeros(force.shape[:2] + (plant.force_dim - force.shape[2],))
        dist = {**dist, "force": np.ascontiguousarray(np.concatenate([force, pad], axis=2))}
    return dist


def _distinct_references(references, t, n, rows_of):
    """Each distinct reference object sampled once on ``t``: ``(R, K, D)`` and an index (N,)."""
    slot = {}
    for r in references:
        slot.setdefault(id(r), (len(slot), r))
    rows = [rows_of(r) for _, r in slot.values()]
    one = rows[0]
    if len(rows) == 1 and one.dtype == np.float64 and one.flags.c_contiguous and one.flags.writeable:
        refs = one[None]        # the loop only reads it: no copy (a read-only one would type another loop)
    else:
        refs = np.stack(rows)
    index = np.array([slot[id(r)][0] for r in references], dtype=np.int64)
    return refs, np.broadcast_to(index, (n,)).copy() if len(index) == 1 else index


def _index(count, n):
    return np.arange(n, dtype=np.int64) if count > 1 else np.zeros(n, dtype=np.int64)


class _Flight:
    """The arrays of one simulate call, flown by the compiled loop or the Python path."""

    def __init__(self, plant, estimate, estimator, vehicles, refs, ref_index, x0, dist, limits, world, dt, steps,
                 stride, plant_rows=None):
        n, dim = x0.shape
        # a writable copy: a read-only view (one vehicle) would type a second specialization of the loop
        take = lambda a: np.array(np.broadcast_to(a, (n,) + a.shape[1:]), order="C")  # noqa: E731
        self.take = take
        self.plant, self.estimate = plant, estimate
        self.refs, self.ref_index, self.x0, self.dist, self.limits, self.world = refs, ref_index, x0, dist, limits, world
        self.dt, self.steps, self.stride = dt, steps, stride
        self.plants = take(np.stack([plant.pack(v) for v in vehicles])) if plant_rows is None else plant_rows
        self.actuators = take(np.stack([plant.actuator(v) for v in vehicles]))
        self.est_params = take(np.atleast_2d(estimate.params(estimator)))
        self.est_memory = np.ascontiguousarray(estimate.memory(estimator, x0))
        self.rows = steps // stride + 1
        m = estimate.output_dim(estimator, dim)
        self.states = np.empty((n, self.rows, dim))
        self.control = np.empty((n, self.rows, CONTROL_OUT_DIM))
        self.applied = np.empty((n, self.rows, plant.applied_dim))
        self.estimates = np.empty((n, self.rows if estimate.name != "measured" else 1, m))
        self.status = np.empty(n, dtype=np.int64)
        self.end_step = np.empty(n, dtype=np.int64)
        self.sat = np.empty(n, dtype=np.int64)
        self.end_kinematics = np.empty((n, 6))
        self.disturbance_args = []
        for name in ("wind", "force", "torque", "noise"):
            self.disturbance_args += [dist[name], _index(len(dist[name]), n)]

    def fly_compiled(self, control, controllers, gain_rows=None):
        """The whole flight in the compiled loop (``gain_rows`` (N, G) in place of the controllers' gains)."""
        gains = self.take(np.stack([c.gains_vector() for c in controllers])) if gain_rows is None else gain_rows
        models = self.take(np.stack(_packed_models(controllers)))
        n = self.x0.shape[0]
        fly_batch(
            (self.plant.key, self.estimate.key, control.key), n, self.x0, self.refs, self.ref_index, gains, models,
            np.zeros((n, memory_width(control))), self.plants, self.actuators, self.est_params, self.est_memory,
            *self.disturbance_args, self.limits, *self.world,
            self.dt, self.steps, self.stride, self.states, self.control, self.applied, self.estimates,
            self.status, self.end_step, self.sat, self.end_kinematics)

    def fly_python(self, law):
        """The flight with ``law.wrench`` called from Python once per step for every flying vehicle."""
        n = self.x0.shape[0]
        x = self.x0.copy()
        inputs = np.zeros((n, self.plant.input_dim))
        applied = np.zeros((n, self.plant.applied_dim))
        meas = np.zeros((n, self.estimates.shape[2]))
        ctrl = np.zeros((n, CONTROL_OUT_DIM))
        active = np.ones(n, dtype=np.bool_)
        free = np.full((n, 4), -1.0)
        wind, wind_i, force, force_i, torque, torque_i, noise, noise_i = self.disturbance_args
        specialized(start_batch, (), self.x0, inputs, self.status, self.end_step, self.sat, self.steps, x)
        for k in range(self.steps + 1):
            specialized(before_control_batch, (self.plant.key, self.estimate.key), k, active, x, self.refs, self.ref_index,
                                 self.limits, *self.world, self.est_params, self.est_memory, inputs, noise, noise_i,
                                 self.dt, self.stride, self.states, self.control, self.applied, self.estimates,
                                 self.status, self.end_step, meas, free)
            if not active.any():
                break
            ctrl[active] = _law_output(law, meas[active], self.refs[self.ref_index[active], k])
            specialized(after_control_batch, (self.plant.key,), k, active, x, ctrl, self.plants, self.actuators, inputs, applied, wind, wind_i,
                                force, force_i, torque, torque_i, self.dt, self.steps, self.stride, self.control,
                                self.applied, self.status, self.end_step, self.sat)
            if not active.any():
                break
        specialized(finish_batch, (self.plant.key,), x, self.stride, self.states, self.control, self.applied, self.estimates,
                     self.end_step, self.end_kinematics)

    def result(self, t, single):
        """The :class:`SimulationResult` of the flight."""
        rows, stride = self.rows, self.stride
        return SimulationResult(
            time=t[::stride][:rows], states_batch=self.states.swapaxes(0, 1), control_batch=self.control.swapaxes(0, 1),
            thrusts_batch=self.applied.swapaxes(0, 1),
            refs=np.ascontiguousarray(self.refs[:, ::stride][:, :rows]), ref_index=self.ref_index,
            status_codes=self.status, end_time=self.end_step * self.dt, saturated_fraction=self.sat / self.steps,
            dt=self.dt, end_position=self.end_kinematics[:, :3].copy(), end_velocity=self.end_kinematics[:, 3:].copy(),
            estimates_batch=self.estimates.swapaxes(0, 1) if self.estimates.shape[1] == rows else None,
            single=single,
        )


def _packed_models(controllers):
    """Each controller's ``packed_model()``; packed once per distinct ``model`` object (a swarm shares one)
    when the class packs its model alone (:meth:`QuadController.packed_model`)."""
    packed = {}
    rows = []
    for c in controllers:
        key = id(c.model) if type(c).packed_model is QuadController.packed_model else id(c)
        if key not in packed:
            packed[key] = c.packed_model()
        rows.append(packed[key])
    return rows


def _law_output(law, states, refs):
    """``law.wrench(states, refs)`` checked: shape (N, 4) or (N, 5); Psi 0 when not given."""
    out = np.asarray(law.wrench(states, refs), dtype=float)
    if out.ndim != 2 or out.shape[0] != states.shape[0] or out.shape[1] not in (4, CONTROL_OUT_DIM):
        raise InvalidInput(f"controller.wrench: expected shape ({states.shape[0]}, 4) or "
                           f"({states.shape[0]}, {CONTROL_OUT_DIM}), got {out.shape}")
    if out.shape[1] == 4:
        out = np.hstack([out, np.zeros((out.shape[0], 1))])
    return out

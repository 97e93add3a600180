"""The plant and estimator registries: the kinds the compiled closed loop composes.

The loop (:mod:`flatpilot.sim.closed_loop`) is specialized at compile time for one
(plant, estimator, controller) combination; each role's kernels are looked up here (plants,
estimators) and in :mod:`flatpilot.control.dispatch` (controllers) while numba types the loop,
and numba's on-disk cache keeps one compiled loop per combination. Adding a kind is its own
module plus one registration line (:func:`register_plant`, :func:`register_estimator`,
:func:`~flatpilot.control.dispatch.register_controller`); contract and shapes in
``docs/develop.md``.

Registered here:

====================  =====================================================================
plant kind            vehicle
====================  =====================================================================
``quadrotor``         :class:`~flatpilot.vehicles.Quadrotor` with rotor thrusts held over a step
``quadrotor_motors``  :class:`~flatpilot.vehicles.Quadrotor` with ``motor_dynamics=True``
``payload``           :class:`~flatpilot.vehicles.payload.SuspendedLoad` (:mod:`flatpilot.sim.payload_plant`)
``payload_motors``    :class:`~flatpilot.vehicles.payload.SuspendedLoad` with ``motor_dynamics=True``
====================  =====================================================================

====================  =====================================================================
estimator kind        what the controller sees
====================  =====================================================================
``measured``          :class:`Measured`: the true state plus the sampled sensor noise
====================  =====================================================================

Examples
--------
>>> from flatpilot.vehicles import Quadrotor, preset
>>> plant_kind(Quadrotor(preset("crazyflie"), motor_dynamics=True)).name
'quadrotor_motors'
>>> estimator_kind(Measured()).name
'measured'
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numba as nb
import numpy as np
from numba import types
from numba.extending import overload

from flatpilot.control.dispatch import kernel_key
from flatpilot.errors import InvalidInput
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.sim.guards import clearance, touches
from flatpilot.vehicles.layout import QUAT

__all__ = ["PlantKind", "EstimatorKind", "Measured", "register_plant", "register_estimator", "plant_kind",
           "estimator_kind", "registered_plants", "registered_estimators", "call_actuate", "call_step",
           "call_state_ok", "call_kinematics", "call_collides", "call_free_distance", "call_estimate",
           "centre_sphere_collides", "centre_sphere_free_distance", "no_free_distance",
           "NOISE_DIM"]

#: Width of a sensor-noise row (:meth:`flatpilot.sim.Disturbances.sample`): the first 13 state entries.
NOISE_DIM = 13


@dataclass(frozen=True, eq=False)
class PlantKind:
    """A registered plant: how to pack a vehicle and the kernels that fly it.

    Attributes
    ----------
    name : str
        Unique kind name.
    accepts : callable ``(vehicle) -> bool``
        Whether a vehicle object is of this kind (the first registered kind that accepts wins).
    pack : callable ``(vehicle) -> ndarray (Q,)``
        The vehicle's plant row, read by the kernels.
    actuator : callable ``(vehicle) -> ndarray (R, C)``
        A per-vehicle constant matrix handed to ``actuate`` (the quadrotor's inverse mixing matrix).
    size : callable ``(vehicle) -> float``
        Radius (m) of the sphere that holds the body: collisions, and the default tracking limit.
    lag : callable ``(vehicle) -> float``
        Actuator time constant (s) for the step-size limit, 0 when inputs act at once.
    provides : str
        The state layout of the first entries of its state (what controllers ``read``).
    input_dim, applied_dim : int
        Widths of the plant inputs and of the recorded applied actuation (rotor thrusts).
    actuate, step, state_ok, kinematics : numba dispatchers
        ``actuate(command (5,), plant (Q,), actuator (R, C), inputs (U,), applied (A,)) -> bool`` (saturated);
        ``step(x (n,), inputs (U,), plant (Q,), wind (3,), force (3,), torque (3,), dt, out (n,), work (5, n))``;
        ``state_ok(x (n,)) -> bool`` (within the finite range);
        ``kinematics(x (n,)) -> (px, py, pz, vx, vy, vz)`` of the tracked point (m, m/s, world).
    collides : numba dispatcher, optional
        ``collides(x (n,), limits (3 + K,), boxes, planes, faces, hulls, bounds) -> bool``: whether
        the vehicle's bodies touch the packed world (:mod:`flatpilot.sim.guards`); ``limits`` is
        ``[floor, tracking limit, body radius]`` then :attr:`guard_row`. Default
        :func:`centre_sphere_collides` (the body sphere at the state's first three entries).
    guard_row : callable ``(vehicle) -> ndarray (K,)``, optional
        Constants ``collides`` reads after the three (default none).
    free_distance : numba dispatcher, optional
        ``free_distance(x (n,), limits, boxes, planes, faces, hulls, bounds) -> float``: a distance
        (m) the tracked point (``kinematics``) may move, in any direction, with no body touching
        the world, or 0 when none is known. The loop skips ``collides`` while the point stays
        that close to where it was computed. Default: with the default ``collides``, the body
        sphere's clearance minus its radius (:func:`centre_sphere_free_distance`); with another
        ``collides``, 0 (checked every step).
    quaternion : slice
        Where the state holds its unit quaternion (normalized in initial states).
    force_dim : int
        Width of the external-force row ``step`` reads (3; more when the plant has more bodies,
        zero-padded from :class:`~flatpilot.sim.Disturbances`' force on the first).
    """

    name: str
    accepts: Callable
    pack: Callable
    actuator: Callable
    size: Callable
    lag: Callable
    provides: str
    input_dim: int
    applied_dim: int
    actuate: object
    step: object
    state_ok: object
    kinematics: object
    collides: object = None
    guard_row: Callable | None = None
    free_distance: object = None
    quaternion: slice = field(default_factory=lambda: QUAT)
    force_dim: int = 3
    key: int = 0


@dataclass(frozen=True, eq=False)
class EstimatorKind:
    """A registered estimator: what stands between the plant's state and the controller.

    Attributes
    ----------
    name : str
    cls : type
        The estimator class; the instance gives :attr:`memory` and :attr:`params`.
    memory : callable ``(estimator, x0 (N, n)) -> ndarray (N, M)``
        Initial per-vehicle memory (estimate, covariance, filter state; ``M >= 1``), updated in place.
    params : callable ``(estimator) -> ndarray (E,)``
        Constant parameters of the filter (``E >= 1``).
    output_dim : callable ``(estimator, n) -> int``
        Width of the state the controller is given, for a plant state of width ``n``.
    kernel : numba dispatcher
        ``estimate(k, dt, x (n,), noise (13,), params (E,), memory (M,), inputs (U,), out (m,))``:
        at step ``k`` (time ``k dt``), from the true state, the sampled sensor noise row and the
        inputs applied over the previous step, writes the estimate the controller sees.
    """

    name: str
    cls: type
    memory: Callable
    params: Callable
    output_dim: Callable
    kernel: object
    key: int = 0


_PLANTS: dict[str, PlantKind] = {}
_ESTIMATORS: dict[str, EstimatorKind] = {}
_BY_KEY: dict[str, object] = {}


def register_plant(kind: PlantKind) -> PlantKind:
    """Register a plant kind (name unique); returns it with its specialization key set.

    Parameters
    ----------
    kind : PlantKind

    Raises
    ------
    InvalidInput
        When the name is taken.
    """
    if kind.name in _PLANTS:
        raise InvalidInput(f"plant kind: {kind.name!r} is already registered")
    collides = centre_sphere_collides if kind.collides is None else kind.collides
    free = kind.free_distance or (centre_sphere_free_distance if kind.collides is None else no_free_distance)
    guard_row = kind.guard_row or (lambda vehicle: np.zeros(0))
    key = kernel_key(kind.name, kind.actuate, kind.step, kind.state_ok, kind.kinematics, collides, free)
    kind = PlantKind(**{**kind.__dict__, "collides": collides, "free_distance": free, "guard_row": guard_row,
                        "key": key})
    _PLANTS[kind.name] = _BY_KEY[kind.key] = kind
    return kind


def register_estimator(kind: EstimatorKind) -> EstimatorKind:
    """Register an estimator kind (name unique); returns it with its specialization key set.

    Parameters
    ----------
    kind : EstimatorKind

    Raises
    ------
    InvalidInput
        When the name is taken.
    """
    if kind.name in _ESTIMATORS:
        raise InvalidInput(f"estimator kind: {kind.name!r} is already registered")
    kind = EstimatorKind(**{**kind.__dict__, "key": kernel_key(kind.name, kind.kernel)})
    _ESTIMATORS[kind.name] = _BY_KEY[kind.key] = kind
    return kind


def registered_plants() -> dict[str, PlantKind]:
    """Every registered plant kind by name."""
    return dict(_PLANTS)


def registered_estimators() -> dict[str, EstimatorKind]:
    """Every registered estimator kind by name."""
    return dict(_ESTIMATORS)


def plant_kind(vehicle) -> PlantKind:
    """The first registered plant kind that accepts ``vehicle``.

    Parameters
    ----------
    vehicle : object

    Raises
    ------
    InvalidInput
        When no registered kind accepts it.
    """
    for kind in _PLANTS.values():
        if kind.accepts(vehicle):
            return kind
    raise InvalidInput(f"vehicle: no registered plant kind accepts a {type(vehicle).__name__} "
                       f"(known: {', '.join(_PLANTS)})")


def estimator_kind(estimator) -> EstimatorKind:
    """The registered kind of an estimator instance (by class, nearest registered base).

    Parameters
    ----------
    estimator : object

    Raises
    ------
    InvalidInput
        When its class is not registered.
    """
    for base in type(estimator).__mro__:
        for kind in _ESTIMATORS.values():
            if kind.cls is base:
                return kind
    raise InvalidInput(f"estimator: {type(estimator).__name__} is not a registered estimator kind "
                       f"(known: {', '.join(_ESTIMATORS)})")


# ---- compiled-code entries: resolved from a string-literal key while numba types the loop -----

def call_actuate(key, command, plant, actuator, inputs, applied):
    """Compiled-code entry: the plant kind ``key``'s ``actuate``."""
    raise NotImplementedError("compiled code only")


def call_step(key, x, inputs, plant, wind, force, torque, dt, out, work):
    """Compiled-code entry: the plant kind ``key``'s ``step``."""
    raise NotImplementedError("compiled code only")


def call_state_ok(key, x):
    """Compiled-code entry: the plant kind ``key``'s ``state_ok``."""
    raise NotImplementedError("compiled code only")


def call_kinematics(key, x):
    """Compiled-code entry: the plant kind ``key``'s ``kinematics``."""
    raise NotImplementedError("compiled code only")


def call_collides(key, x, limits, boxes, planes, faces, hulls, bounds):
    """Compiled-code entry: the plant kind ``key``'s ``collides``."""
    raise NotImplementedError("compiled code only")


def call_free_distance(key, x, limits, boxes, planes, faces, hulls, bounds):
    """Compiled-code entry: the plant kind ``key``'s ``free_distance``."""
    raise NotImplementedError("compiled code only")


def call_estimate(key, k, dt, x, noise, params, memory, inputs, out):
    """Compiled-code entry: the estimator kind ``key``'s kernel."""
    raise NotImplementedError("compiled code only")


def _kernel(key, role):
    if not isinstance(key, types.IntegerLiteral):
        return None
    return getattr(_BY_KEY[key.literal_value], role)


@overload(call_actuate, inline="always")
def _actuate(key, command, plant, actuator, inputs, applied):
    kernel = _kernel(key, "actuate")
    if kernel is None:
        return None
    return lambda key, command, plant, actuator, inputs, applied: kernel(command, plant, actuator, inputs, applied)


@overload(call_step, inline="always")
def _step(key, x, inputs, plant, wind, force, torque, dt, out, work):
    kernel = _kernel(key, "step")
    if kernel is None:
        return None

    def impl(key, x, inputs, plant, wind, force, torque, dt, out, work):
        kernel(x, inputs, plant, wind, force, torque, dt, out, work)

    return impl


@overload(call_state_ok, inline="always")
def _state_ok(key, x):
    kernel = _kernel(key, "state_ok")
    if kernel is None:
        return None
    return lambda key, x: kernel(x)


@overload(call_kinematics, inline="always")
def _kinematics(key, x):
    kernel = _kernel(key, "kinematics")
    if kernel is None:
        return None
    return lambda key, x: kernel(x)


def _world_role(role):
    """The overload of a plant kernel that reads the state, the limits row and the packed world."""

    def typer(key, x, limits, boxes, planes, faces, hulls, bounds):
        kernel = _kernel(key, role)
        if kernel is None:
            return None
        return lambda key, x, limits, boxes, planes, faces, hulls, bounds: kernel(x, limits, boxes, planes, faces,
                                                                                 hulls, bounds)

    return typer


overload(call_collides, inline="always")(_world_role("collides"))
overload(call_free_distance, inline="always")(_world_role("free_distance"))


@overload(call_estimate, inline="always")
def _estimate(key, k, dt, x, noise, params, memory, inputs, out):
    kernel = _kernel(key, "kernel")
    if kernel is None:
        return None

    def impl(key, k, dt, x, noise, params, memory, inputs, out):
        kernel(k, dt, x, noise, params, memory, inputs, out)

    return impl


# ---- the built-in kinds ------------------------------------------------------------------------

@nb.njit(**LOOP_KERNEL)
def centre_sphere_collides(x, limits, boxes, planes, faces, hulls, bounds):
    """The default ``collides``: the sphere of radius ``limits[2]`` at ``x[0:3]`` touches the world."""
    return touches(x[0], x[1], x[2], limits[2], boxes, planes, faces, hulls, bounds)


@nb.njit(**LOOP_KERNEL)
def centre_sphere_free_distance(x, limits, boxes, planes, faces, hulls, bounds):
    """The default ``free_distance``: the clearance of ``x[0:3]`` minus the sphere's radius ``limits[2]``.

    The clearance (:func:`~flatpilot.sim.guards.clearance`) is 1-Lipschitz (a minimum of
    distances to planes and boxes, and of maxima of such), and a point whose clearance exceeds
    the radius never touches; so within this distance of ``x[0:3]`` the sphere is free. A
    billionth of a metre is kept back for rounding.
    """
    free = clearance(x[0], x[1], x[2], boxes, planes, faces, hulls, bounds) - limits[2]
    return free - 1e-9 * (1.0 + abs(free))


@nb.njit(**LOOP_KERNEL)
def no_free_distance(x, limits, boxes, planes, faces, hulls, bounds):
    """``free_distance`` of a plant kind that does not give one: 0, its ``collides`` runs every step."""
    return 0.0


class Measured:
    """The controller sees the true state plus the sampled sensor noise (no filter).

    The noise row (:class:`~flatpilot.sim.Disturbances`, ``noise`` of width 13) is added to the
    first 13 state entries; rotor speeds, when present, are passed through.
    """


@nb.njit(**LOOP_KERNEL)
def measured_kernel(k, dt, x, noise, params, memory, inputs, out):
    """:class:`Measured`: ``out = x + noise`` on the first 13 entries (``out`` like ``x``)."""
    for i in range(x.shape[0]):
        out[i] = x[i] + (noise[i] if i < noise.shape[0] else 0.0)


def _register_builtin():
    from flatpilot.sim import quadrotor_plant as qp
    from flatpilot.vehicles.quadrotor import Quadrotor

    size = lambda v: 1.5 * v.params.arm_length  # noqa: E731  (the planner's default body radius)
    common = dict(pack=qp.plant_row, actuator=qp.actuator_matrix, size=size, provides="quadrotor", input_dim=4, applied_dim=4,
                  state_ok=qp.state_ok, kinematics=qp.kinematics)
    register_plant(PlantKind(
        name="quadrotor", accepts=lambda v: isinstance(v, Quadrotor) and not v.motor_dynamics,
        lag=lambda v: 0.0, actuate=qp.actuate_thrusts, step=qp.step_thrusts, **common))
    register_plant(PlantKind(
        name="quadrotor_motors", accepts=lambda v: isinstance(v, Quadrotor) and v.motor_dynamics,
        lag=lambda v: float(v.params.motor_time_constant), actuate=qp.actuate_speeds, step=qp.step_speeds,
        **common))
    _register_payload()
    register_estimator(EstimatorKind(
        name="measured", cls=Measured, memory=lambda est, x0: np.zeros((x0.shape[0], 1)),
        params=lambda est: np.zeros(1), output_dim=lambda est, n: n, kernel=measured_kernel))


def _register_payload():
    from flatpilot.sim import payload_plant as pp
    from flatpilot.vehicles.payload import QUAT, SuspendedLoad

    common = dict(pack=pp.plant_row, actuator=pp.actuator_matrix, size=pp.body_radius, provides="payload",
                  input_dim=4, applied_dim=4, state_ok=pp.state_ok, kinematics=pp.kinematics, collides=pp.collides,
                  guard_row=pp.guard_row, quaternion=QUAT, force_dim=pp.FORCE_DIM)
    register_plant(PlantKind(
        name="payload", accepts=lambda v: isinstance(v, SuspendedLoad) and not v.motor_dynamics,
        lag=lambda v: 0.0, actuate=pp.actuate_thrusts, step=pp.step_thrusts, **common))
    register_plant(PlantKind(
        name="payload_motors", accepts=lambda v: isinstance(v, SuspendedLoad) and v.motor_dynamics,
        lag=lambda v: float(v.params.quad.motor_time_constant), actuate=pp.actuate_speeds, step=pp.step_speeds,
        **common))


_register_builtin()

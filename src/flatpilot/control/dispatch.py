"""The controller registry: each controller class names its compiled kernel once, by ``kind``.

A *controller kind* is a class (a :class:`~flatpilot.control.QuadController` subclass, or any
class following the contract in ``docs/develop.md``) with a compiled kernel::

    kernel(state (n,), ref (D,), gains (G,), model (P,), out (CONTROL_OUT_DIM,)) -> None

writing ``[F, Mx, My, Mz, Psi]`` (:mod:`flatpilot.vehicles.layout`). A kind with internal state
(an integrator, a filter of its own) registers its width ``memory = W`` and a kernel that also
takes its per-vehicle memory and the step::

    kernel(state (n,), ref (D,), gains (G,), model (P,), memory (W,), dt, out (CONTROL_OUT_DIM,)) -> None

called once per step at ``t_k`` with the memory it left at ``t_{k-1}`` (zeros at the start),
which it updates in place; ``dt = 0`` asks for the command alone, with no update (a single
evaluation, :meth:`~flatpilot.control.QuadController.wrench`). ``ref`` is one row of the
kind's reference layout, the flat reference ``(18,)`` unless the kind declares its own width
and the sampler that builds its rows from a reference object. It is registered with one
line, :func:`register_controller`; the simulator's compiled loop is specialized per kind at
compile time (:func:`call_controller` resolves the kernel from the registry, by the kind's
integer-literal key, while numba types the loop, so there is no run-time branch and numba's
on-disk cache keeps each specialization):

=========== ========================================== ==============================
kind        class                                      kernel
=========== ========================================== ==============================
``hover``   :class:`~flatpilot.control.HoverPD`        :func:`~flatpilot.control.hover.hover_pd_kernel`
``so3``     :class:`~flatpilot.control.SO3Controller`  :func:`~flatpilot.control.so3.so3_kernel`
``se3``     :class:`~flatpilot.control.SE3Controller`  :func:`~flatpilot.control.se3.se3_kernel`
=========== ========================================== ==============================

and, reading the suspended-load state and its control rows ``(37,)``
(:mod:`flatpilot.control.payload`): ``payload_cable`` (``CableController``) and ``payload_se3``
(``PayloadSE3Controller``).

The specialization key is a digest of the kind's name and its kernel's source, so editing a
registered kernel compiles a new loop instead of loading a stale one (kernels it calls in turn
follow numba's usual rule: clear the cache after editing them).

A reference advertises the highest position derivative it provides with an optional integer
attribute ``derivatives`` (0 position ... 4 snap; default 4, as every polynomial trajectory and
:class:`~flatpilot.sim.Hover` provide). :func:`check_reference` compares it with a controller's
``needs``.

Examples
--------
>>> from flatpilot.control import SE3Controller, check_reference
>>> from flatpilot.vehicles import preset
>>> controller_kind(SE3Controller(preset("crazyflie"))).name
'se3'
>>> class Coarse:
...     duration, derivatives = 1.0, 2
...     def flat_outputs(self, t): ...
>>> try:
...     check_reference(SE3Controller(preset("crazyflie")), Coarse())
... except ValueError as err:
...     print(err)
reference: SE3Controller needs position derivatives up to snap; Coarse provides up to acceleration (missing jerk, snap)
"""

from __future__ import annotations

import hashlib
import inspect
import numbers
from dataclasses import dataclass

import numba as nb
import numpy as np
from numba import literally, types
from numba.extending import overload

from flatpilot.errors import InvalidInput
from flatpilot.vehicles.layout import FLAT_DIM

__all__ = ["ControllerKind", "register_controller", "controller_kind", "registered_controllers",
           "call_controller", "controller_batch", "memory_width", "specialized", "specialized_entry", "check_reference",
           "wrench_batch", "DERIVATIVE_NAMES", "kernel_key"]

#: Names of the position derivatives 0..4 in the flat reference.
DERIVATIVE_NAMES = ("position", "velocity", "acceleration", "jerk", "snap")


@dataclass(frozen=True, eq=False)
class ControllerKind:
    """A registered controller class and its compiled kernel.

    Attributes
    ----------
    name : str
        The class's ``kind``: unique among registered controllers.
    cls : type
        The controller class; instances provide ``gains_vector()`` (G,), ``packed_model()`` (P,)
        and ``needs`` (highest reference derivative used).
    kernel : numba dispatcher
        ``kernel(state, ref, gains, model, out)`` as in the module docstring.
    reads : str
        The state layout the kernel reads (the first entries of the state it is given):
        ``"quadrotor"`` is the 13-entry layout of :mod:`flatpilot.vehicles.layout`.
    key : int
        The compiled loop's specialization key (digest of the name and the kernel's source).
    width : int
        Width of a reference row the kernel reads (18, the flat reference, by default).
    rows : callable ``(controller, reference, t (K,)) -> ndarray (K, width)``, optional
        Builds the rows from a reference object, checking it (:class:`InvalidInput` when it does
        not fit); ``None``: the flat reference ``reference.flat_outputs(t)``, checked by
        :func:`check_reference`.
    memory : int
        Width ``W`` of the per-vehicle state the kernel keeps between steps; 0 for a stateless law
        (the five-argument kernel).
    """

    name: str
    cls: type
    kernel: object
    reads: str
    key: int
    width: int = FLAT_DIM
    rows: object = None
    memory: int = 0


_BY_CLASS: dict[type, ControllerKind] = {}
_BY_KEY: dict[str, ControllerKind] = {}


def kernel_key(name: str, *kernels) -> int:
    """A kind's specialization key: a 62-bit digest of its name and its kernels' Python source.

    An integer, not a string: a literal integer costs nothing at run time, where a string literal
    would be materialized at every call of a kernel.

    Parameters
    ----------
    name : str
        The kind's name.
    *kernels : numba dispatchers
        Its compiled kernels (``py_func`` is read for the source).
    """
    digest = hashlib.sha1(name.encode())
    for kernel in kernels:
        func = getattr(kernel, "py_func", kernel)
        try:
            digest.update(inspect.getsource(func).encode())
        except (OSError, TypeError):
            digest.update(func.__qualname__.encode())
    return int(digest.hexdigest()[:15], 16) >> 2


def register_controller(cls, kernel, *, reads: str = "quadrotor", width: int = FLAT_DIM, rows=None,
                        memory: int = 0) -> ControllerKind:
    """Register ``cls`` (named by its ``kind`` attribute) with its compiled ``kernel``.

    Parameters
    ----------
    cls : type
        Controller class with a string class attribute ``kind``.
    kernel : numba dispatcher
        ``kernel(state, ref, gains, model, out)`` (module docstring).
    reads : str
        State layout the kernel reads (default ``"quadrotor"``).
    width : int
        Width of its reference rows (default 18, the flat reference).
    rows : callable, optional
        ``rows(controller, reference, t) -> (K, width)``, the sampler of its rows
        (:class:`ControllerKind`); default the flat reference.
    memory : int
        Width of the kernel's per-vehicle memory (default 0: a stateless kernel of five arguments;
        otherwise the seven-argument kernel of the module docstring).

    Returns
    -------
    ControllerKind

    Raises
    ------
    InvalidInput
        When ``kind`` is not a non-empty string, is taken by another class, ``kernel`` is not
        a numba-compiled function, or ``memory`` is not a non-negative integer.
    """
    name = getattr(cls, "kind", None)
    if not isinstance(name, str) or not name:
        raise InvalidInput(f"kind: {getattr(cls, '__name__', cls)!r} needs a non-empty string class attribute kind")
    if not hasattr(kernel, "py_func"):
        raise InvalidInput(f"kernel: expected a numba-compiled function for {name!r}")
    if isinstance(memory, bool) or not isinstance(memory, numbers.Integral) or memory < 0:
        raise InvalidInput(f"memory: expected a non-negative integer width for {name!r}, got {memory!r}")
    for other in _BY_CLASS.values():
        if other.name == name and other.cls is not cls:
            raise InvalidInput(f"kind: {name!r} is already registered for {other.cls.__name__}")
    kind = ControllerKind(name, cls, kernel, reads, kernel_key(name, kernel), int(width), rows, int(memory))
    _BY_CLASS[cls] = kind
    _BY_KEY[kind.key] = kind
    return kind


def registered_controllers() -> dict[str, ControllerKind]:
    """Every registered controller kind by name."""
    return {k.name: k for k in _BY_CLASS.values()}


def controller_kind(controller) -> ControllerKind:
    """The registered kind of a controller instance or class (nearest registered base class).

    Parameters
    ----------
    controller : object or type

    Raises
    ------
    InvalidInput
        When neither the class nor a base class is registered.
    """
    cls = controller if isinstance(controller, type) else type(controller)
    for base in cls.__mro__:
        if base in _BY_CLASS and _BY_CLASS[base].name == getattr(cls, "kind", None):
            return _BY_CLASS[base]
    raise InvalidInput(f"controller: {cls.__name__} is not a registered controller kind "
                       "(register_controller(cls, kernel), or give simulate an object with wrench(states, refs))")


_ENTRIES: dict = {}


def specialized(dispatcher, keys, *args):
    """Call ``dispatcher(*keys, *args)`` through its compiled specialization for the literal ``keys``.

    A function that forces its leading arguments to be literals retypes itself on every call
    from Python before it finds the literal specialization; this compiles (or loads from the
    disk cache) the specialization once and then calls it directly.

    Parameters
    ----------
    dispatcher : numba dispatcher
        A compiled function whose leading ``len(keys)`` arguments are integer-literal keys.
    keys : tuple of int
        The keys.
    *args
        The remaining arguments.
    """
    return specialized_entry(dispatcher, keys, *args)(*keys, *args)


def specialized_entry(dispatcher, keys, *args):
    """The compiled entry :func:`specialized` calls, for arguments typed as ``args``: call it as ``entry(*keys, *args)``.

    Parameters
    ----------
    dispatcher, keys
        As in :func:`specialized`.
    *args
        Arguments of the types the entry will be called with.
    """
    sig = tuple(types.literal(k) for k in keys) + tuple(nb.typeof(a) for a in args)
    entry = _ENTRIES.get((dispatcher, sig))
    if entry is None:
        entry = _ENTRIES[(dispatcher, sig)] = dispatcher.compile(sig)
    return entry


def call_controller(key, x, ref, gains, model, memory, dt, out):
    """Compiled-code entry: the kernel registered under ``key`` (an integer literal) on one vehicle.

    ``memory (max(W, 1),)`` and ``dt`` reach only a kernel registered with ``memory = W > 0``.
    """
    raise NotImplementedError("call_controller runs inside compiled code only")


@overload(call_controller, inline="always")
def _call_controller(key, x, ref, gains, model, memory, dt, out):
    if not isinstance(key, types.IntegerLiteral):
        return None
    kind = _BY_KEY[key.literal_value]
    kernel = kind.kernel
    if kind.memory:
        def impl(key, x, ref, gains, model, memory, dt, out):
            kernel(x, ref, gains, model, memory, dt, out)
    else:
        def impl(key, x, ref, gains, model, memory, dt, out):
            kernel(x, ref, gains, model, out)

    return impl


def memory_width(kind: ControllerKind) -> int:
    """Columns of the per-vehicle controller memory the loop allocates for ``kind`` (at least 1)."""
    return max(kind.memory, 1)


def fresh_memory(key):
    """Compiled-code entry: zeroed memory ``(max(W, 1),)`` for the kind registered under ``key``."""
    raise NotImplementedError("fresh_memory runs inside compiled code only")


@overload(fresh_memory)
def _fresh_memory(key):
    if not isinstance(key, types.IntegerLiteral):
        return None
    width = memory_width(_BY_KEY[key.literal_value])

    def impl(key):
        return np.zeros(width)

    return impl


@nb.njit(cache=True, error_model="numpy")
def controller_batch(key, states, refs, gains, models, out):
    """The kernel of ``key`` over a batch: ``states`` (N, n), ``refs`` (N, D), ``gains`` (N, G), ``models`` (N, P).

    One evaluation each: a stateful kernel sees zero memory and ``dt = 0`` (no update).
    """
    literally(key)
    memory = fresh_memory(key)
    for n in range(states.shape[0]):
        memory[:] = 0.0
        call_controller(key, states[n], refs[n], gains[n], models[n], memory, 0.0, out[n])


def check_reference(controller, reference) -> None:
    """Check that ``reference`` provides the derivatives ``controller`` needs.

    Parameters
    ----------
    controller : QuadController
        Its class attribute ``needs`` (0..4) is the highest position derivative it uses.
    reference : object
        A reference (``duration``, ``flat_outputs``); ``reference.derivatives`` (int, default 4)
        is the highest position derivative it provides.

    Raises
    ------
    InvalidInput
        When ``reference`` has no ``flat_outputs``, ``derivatives`` is not an integer in 0..4,
        or it is below ``controller.needs`` (the message names the missing derivatives).
    """
    who = type(reference).__name__
    if not callable(getattr(reference, "flat_outputs", None)):
        raise InvalidInput(f"reference: {who} has no flat_outputs(t) method")
    have = getattr(reference, "derivatives", 4)
    if isinstance(have, bool) or not isinstance(have, numbers.Integral) or not 0 <= have <= 4:
        raise InvalidInput(f"reference.derivatives: expected an integer 0..4, got {have!r}")
    have, need = int(have), int(getattr(controller, "needs", 0))
    if have < need:
        missing = ", ".join(DERIVATIVE_NAMES[have + 1:need + 1])
        raise InvalidInput(
            f"reference: {type(controller).__name__} needs position derivatives up to {DERIVATIVE_NAMES[need]}; "
            f"{who} provides up to {DERIVATIVE_NAMES[have]} (missing {missing})")


def wrench_batch(controllers, states, refs):
    """Evaluate N controllers of one class, each with its own gains and model, on N states.

    Parameters
    ----------
    controllers : sequence of QuadController, length N
        One class (one ``kind``); gains and models may differ per vehicle.
    states : array_like, shape (N, 13)
    refs : array_like, shape (N, 18) or (18,)

    Returns
    -------
    numpy.ndarray, shape (N, 5)
        ``[F, Mx, My, Mz, Psi]`` per vehicle, row ``i`` equal to ``controllers[i].wrench(states[i], refs[i])``.

    Raises
    ------
    InvalidInput
        For mixed classes, an empty sequence or mismatched lengths and shapes.
    """
    from flatpilot.control.base import QuadController
    from flatpilot.errors import check_array
    from flatpilot.vehicles.layout import CONTROL_OUT_DIM, FLAT_DIM, STATE_DIM

    controllers = list(controllers)
    if not controllers or not all(isinstance(c, QuadController) for c in controllers):
        raise InvalidInput("controllers: expected a non-empty sequence of QuadController")
    if len({type(c) for c in controllers}) > 1:
        raise InvalidInput("controllers: a batch must use one controller class")
    n = len(controllers)
    x = check_array("states", states, shape=(n, None))
    if x.shape[1] < STATE_DIM:
        raise InvalidInput(f"states: expected shape ({n}, {STATE_DIM}), got {x.shape}")
    r = check_array("refs", refs)
    if r.shape[-1:] != (FLAT_DIM,):
        raise InvalidInput(f"refs: expected shape ({n}, {FLAT_DIM}) or ({FLAT_DIM},), got {r.shape}")
    r = np.ascontiguousarray(np.broadcast_to(r, (n, FLAT_DIM)))
    gains = np.stack([c.gains_vector() for c in controllers])
    models = np.stack([c.packed_model() for c in controllers])
    out = np.empty((n, CONTROL_OUT_DIM))
    specialized(controller_batch, (controller_kind(controllers[0]).key,), np.ascontiguousarray(x[:, :STATE_DIM]), r,
                gains, models, out)
    return out


def _register_builtin():
    from flatpilot.control.hover import HoverPD, hover_pd_kernel
    from flatpilot.control.se3 import SE3Controller, se3_kernel
    from flatpilot.control.so3 import SO3Controller, so3_kernel

    register_controller(HoverPD, hover_pd_kernel)
    register_controller(SO3Controller, so3_kernel, memory=3)
    register_controller(SE3Controller, se3_kernel, memory=3)
    _register_payload()


def _register_payload():
    from flatpilot.control import payload as pc
    from flatpilot.vehicles.payload import CONTROL_REF_DIM

    register_controller(pc.CableController, pc.cable_kernel, reads="payload", width=CONTROL_REF_DIM,
                        rows=pc.controller_rows)
    register_controller(pc.PayloadSE3Controller, pc.payload_se3_kernel, reads="payload", width=CONTROL_REF_DIM,
                        rows=pc.controller_rows)


_register_builtin()

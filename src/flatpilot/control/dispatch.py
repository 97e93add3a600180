"""Dispatch from a controller's ``kind`` to its compiled kernel, and what each needs of a reference.

numba cannot cache functions that take other compiled functions as arguments, so the simulator's
closed loop calls :func:`controller_kernel` with the integer ``kind`` of the controller class:

===== ========================================== ==============================
kind  class                                      kernel
===== ========================================== ==============================
0     :class:`~flatpilot.control.HoverPD`        :func:`~flatpilot.control.hover.hover_pd_kernel`
1     :class:`~flatpilot.control.SO3Controller`  :func:`~flatpilot.control.so3.so3_kernel`
2     :class:`~flatpilot.control.SE3Controller`  :func:`~flatpilot.control.se3.se3_kernel`
===== ========================================== ==============================

Adding a controller: give the class the next free ``kind``, write its kernel with the signature
``kernel(state (13,), ref (18,), gains (G,), model (PLANT_DIM,), out (5,))``, add its branch here.

A reference advertises the highest position derivative it provides with an optional integer
attribute ``derivatives`` (0 position ... 4 snap; default 4, as every polynomial trajectory and
:class:`~flatpilot.sim.Hover` provide). :func:`check_reference` compares it with a controller's
``needs``.

Examples
--------
>>> from flatpilot.control import SE3Controller, check_reference
>>> from flatpilot.vehicles import preset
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

import numbers

import numba as nb

from flatpilot.control.hover import hover_pd_kernel
from flatpilot.control.se3 import se3_kernel
from flatpilot.control.so3 import so3_kernel
from flatpilot.errors import InvalidInput

__all__ = ["controller_kernel", "controller_batch", "check_reference", "wrench_batch", "DERIVATIVE_NAMES"]

#: Names of the position derivatives 0..4 in the flat reference.
DERIVATIVE_NAMES = ("position", "velocity", "acceleration", "jerk", "snap")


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
    have, need = int(have), controller.needs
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
    import numpy as np

    from flatpilot.control.base import CONTROL_OUT_DIM, QuadController
    from flatpilot.errors import check_array

    controllers = list(controllers)
    if not controllers or not all(isinstance(c, QuadController) for c in controllers):
        raise InvalidInput("controllers: expected a non-empty sequence of QuadController")
    if len({type(c) for c in controllers}) > 1:
        raise InvalidInput("controllers: a batch must use one controller class")
    n = len(controllers)
    x = check_array("states", states, shape=(n, None))
    if x.shape[1] < 13:
        raise InvalidInput(f"states: expected shape ({n}, 13), got {x.shape}")
    r = check_array("refs", refs)
    if r.shape[-1:] != (18,):
        raise InvalidInput(f"refs: expected shape ({n}, 18) or (18,), got {r.shape}")
    r = np.ascontiguousarray(np.broadcast_to(r, (n, 18)))
    gains = np.stack([c.gains_vector() for c in controllers])
    models = np.stack([c.packed_model() for c in controllers])
    out = np.empty((n, CONTROL_OUT_DIM))
    controller_batch(controllers[0].kind, np.ascontiguousarray(x[:, :13]), r, gains, models, out)
    return out


@nb.njit(cache=True, error_model="numpy")
def controller_kernel(kind, x, ref, gains, model, out):
    """Evaluate controller ``kind`` for one vehicle, writing ``[F, Mx, My, Mz, Psi]`` into ``out``."""
    if kind == 2:
        se3_kernel(x, ref, gains, model, out)
    elif kind == 1:
        so3_kernel(x, ref, gains, model, out)
    elif kind == 0:
        hover_pd_kernel(x, ref, gains, model, out)
    else:
        raise ValueError("unknown controller kind")


@nb.njit(cache=True, error_model="numpy")
def controller_batch(kind, states, refs, gains, models, out):
    """:func:`controller_kernel` over a batch: ``states`` (N, 13), ``refs`` (N, 18), ``gains`` (N, G), ``models`` (N, P)."""
    for n in range(states.shape[0]):
        controller_kernel(kind, states[n], refs[n], gains[n], models[n], out[n])

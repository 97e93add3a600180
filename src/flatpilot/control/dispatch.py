"""Dispatch from a controller's ``kind`` to its compiled kernel.

numba cannot cache functions that take other compiled functions as arguments, so the simulator's
closed loop calls :func:`controller_kernel` with the integer ``kind`` of the controller class.
Adding a controller: give the class the next free ``kind``, write its kernel with the signature
``kernel(state (13,), ref (18,), gains (G,), model (PLANT_DIM,), out (5,))``, add its branch here.
"""

from __future__ import annotations

import numba as nb

from flatpilot.control.hover import hover_pd_kernel

__all__ = ["controller_kernel", "controller_batch"]


@nb.njit(cache=True, error_model="numpy")
def controller_kernel(kind, x, ref, gains, model, out):
    """Evaluate controller ``kind`` for one vehicle, writing ``[F, Mx, My, Mz, Psi]`` into ``out``."""
    if kind == 0:
        hover_pd_kernel(x, ref, gains, model, out)
    else:
        raise ValueError("unknown controller kind")


@nb.njit(cache=True, error_model="numpy")
def controller_batch(kind, states, refs, gains, model, out):
    """:func:`controller_kernel` over a batch: ``states`` (N, 13), ``refs`` (N, 18), ``gains`` (N, G)."""
    for n in range(states.shape[0]):
        controller_kernel(kind, states[n], refs[n], gains[n], model, out[n])

"""A binary min-heap for compiled searches, ordered by ``(key, tie)``.

The heap is one float array of shape ``(capacity, 3)`` holding ``[key, tie, item]`` per entry
(items are integers below 2**53, stored exactly), so one entry is one memory access. The caller
keeps the current size. Entries are never decreased: a search pushes a node again when its cost
improves and skips stale entries when it pops them.

Priorities are quantized to multiples of 2**-30 (:func:`quantize`) so that path costs that are
equal in exact arithmetic (sums of 1, sqrt 2 and sqrt 3 reached in different orders) compare
equal and the tie-break applies. Distinct exact costs of grid paths up to 10^4 moves differ by
far more than the quantum, so the order of distinct costs, and optimality, are unaffected.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["heap_new", "heap_grow", "heap_push", "heap_pop", "quantize"]

_SCALE = float(2**30)


@njit(cache=True)
def quantize(value):
    """Round a priority to the heap's quantum (2**-30)."""
    return np.floor(value * _SCALE + 0.5)


@njit(cache=True)
def heap_new(capacity):
    return np.empty((max(capacity, 16), 3))


@njit(cache=True)
def heap_grow(heap):
    """A heap of twice the capacity holding the same entries."""
    bigger = np.empty((2 * heap.shape[0], 3))
    bigger[: heap.shape[0]] = heap
    return bigger


@njit(cache=True, inline="always")
def heap_push(heap, size, key, tie, item):
    """Insert an entry into a heap of ``size`` entries (capacity must allow); returns the new size."""
    n = size
    while n > 0:
        parent = (n - 1) >> 1
        pk = heap[parent, 0]
        if pk < key or (pk == key and heap[parent, 1] <= tie):
            break
        heap[n, 0], heap[n, 1], heap[n, 2] = pk, heap[parent, 1], heap[parent, 2]
        n = parent
    heap[n, 0], heap[n, 1], heap[n, 2] = key, tie, item
    return size + 1


@njit(cache=True, inline="always")
def heap_pop(heap, size):
    """Remove the smallest entry; returns ``(item, new size)``. The heap must not be empty."""
    item = np.int64(heap[0, 2])
    n = size - 1
    key, tie, last = heap[n, 0], heap[n, 1], heap[n, 2]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        ck, ct = heap[child, 0], heap[child, 1]
        if child + 1 < n:
            rk, rt = heap[child + 1, 0], heap[child + 1, 1]
            if rk < ck or (rk == ck and rt < ct):
                child += 1
                ck, ct = rk, rt
        if key < ck or (key == ck and tie <= ct):
            break
        heap[i, 0], heap[i, 1], heap[i, 2] = ck, ct, heap[child, 2]
        i = child
    if n > 0:
        heap[i, 0], heap[i, 1], heap[i, 2] = key, tie, last
    return item, n

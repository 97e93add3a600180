"""A binary min-heap for compiled searches: one int64 key and one int64 item per entry.

The heap is an ``(capacity, 2)`` int64 array of ``[key, item]`` rows; the caller keeps the size.
Entries are never decreased: a search pushes a node again when its cost improves and skips stale
entries when it pops them.

:func:`priority` packs ``(f, h)`` into one key: ``f`` rounded to 2**-24 in the high bits and ``h``
rounded to 2**-6 in the low 20 bits, so that ties in ``f`` go to the node nearer the goal.
Rounding makes path costs that are equal in exact arithmetic (sums of 1, sqrt 2 and sqrt 3 added
in different orders) compare equal, so the tie-break applies; distinct costs closer than 2**-24
may be taken in either order, which bounds the sub-optimality by that amount. Keys hold
``f < 2**19`` (cells).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["heap_new", "heap_grow", "heap_push", "heap_pop", "priority"]

_F_SCALE = float(2**24)
_H_SCALE = float(2**6)
_H_BITS = 20
_H_MAX = 2**_H_BITS - 1


@njit(cache=True, inline="always")
def priority(f, h):
    """The heap key of a node with ``f = g + h`` and heuristic ``h`` (cells)."""
    return (np.int64(f * _F_SCALE + 0.5) << _H_BITS) | min(np.int64(h * _H_SCALE), _H_MAX)


@njit(cache=True)
def heap_new(capacity):
    return np.empty((max(capacity, 16), 2), np.int64)


@njit(cache=True)
def heap_grow(heap):
    """A heap of twice the capacity holding the same entries."""
    bigger = np.empty((2 * heap.shape[0], 2), np.int64)
    for row in range(heap.shape[0]):  # element loops: slice assignment would take seconds to compile
        bigger[row, 0] = heap[row, 0]
        bigger[row, 1] = heap[row, 1]
    return bigger


@njit(cache=True, inline="always")
def heap_push(heap, size, key, item):
    """Insert an entry into a heap of ``size`` entries (capacity must allow); returns the new size."""
    n = size
    while n > 0:
        parent = (n - 1) >> 1
        if heap[parent, 0] <= key:
            break
        heap[n, 0] = heap[parent, 0]
        heap[n, 1] = heap[parent, 1]
        n = parent
    heap[n, 0] = key
    heap[n, 1] = item
    return size + 1


@njit(cache=True, inline="always")
def heap_pop(heap, size):
    """Remove the smallest entry; returns ``(item, new size)``. The heap must not be empty."""
    item = heap[0, 1]
    n = size - 1
    key, last = heap[n, 0], heap[n, 1]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        child_key = heap[child, 0]
        if child + 1 < n and heap[child + 1, 0] < child_key:
            child += 1
            child_key = heap[child, 0]
        if key <= child_key:
            break
        heap[i, 0] = child_key
        heap[i, 1] = heap[child, 1]
        i = child
    if n > 0:
        heap[i, 0] = key
        heap[i, 1] = last
    return item, n

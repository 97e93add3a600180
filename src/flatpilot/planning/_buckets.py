"""A bucket queue for compiled searches whose priorities never fall below the last one taken.

A* with a consistent heuristic (and Dijkstra) takes nodes in non-decreasing ``f``, and a node
pushed while expanding one of priority ``f`` has priority in ``[f, f + span]`` (``span`` = twice
the longest move, the most ``g + h`` can grow along one edge). So the open nodes fit a ring of
:data:`RING` buckets of width ``1 / BUCKETS_PER_CELL`` cell; push and pop are O(1) instead of the
O(log n) of a binary heap, which on 512 x 512 grids makes a search 2-3 times faster.

Within a bucket the order is last in, first out: a node is taken before others up to one bucket
width cheaper. The search must therefore accept improvements of already expanded nodes
(re-expanding them) and, once it has reached the goal, finish the goal's bucket before it stops;
:func:`flatpilot.planning.astar` does both, which keeps its costs exact.

The queue is a set of arrays so that it can live in compiled code:

- ``head`` (RING,) int64: first entry of each bucket's list, -1 when the bucket is empty;
- ``entries`` (capacity, 2) int64: ``[node, next entry]`` rows, linked per bucket;
- ``entry_g`` (capacity,) float64: the node's ``g`` when it was pushed (a later, smaller ``g``
  makes the entry stale);
- ``counters`` (3,) int64: ``[rows in use, first free row or -1, entries queued]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["BUCKETS_PER_CELL", "RING", "queue_new", "queue_length", "bucket_empty", "queue_room", "queue_grown",
           "queue_push", "queue_pop", "bucket_of"]

BUCKETS_PER_CELL = 64.0
RING = 256  # > 2 sqrt(3) * BUCKETS_PER_CELL: the widest priority range of open nodes in 3-D
_ROWS, _FREE, _QUEUED = 0, 1, 2


@njit(cache=True, inline="always")
def bucket_of(f):
    """The (unwrapped) bucket number of priority ``f`` (cells)."""
    return np.int64(f * BUCKETS_PER_CELL)


@njit(cache=True)
def queue_new(capacity):
    """An empty queue: ``(head, entries, entry_g, counters)``."""
    capacity = max(capacity, 16)
    head = np.empty(RING, np.int64)
    head[:] = -1
    counters = np.zeros(3, np.int64)
    counters[_FREE] = -1
    return head, np.empty((capacity, 2), np.int64), np.empty(capacity), counters


@njit(cache=True, inline="always")
def queue_length(counters):
    """Entries queued (stale ones included)."""
    return counters[_QUEUED]


@njit(cache=True, inline="always")
def bucket_empty(head, bucket):
    """Whether ``bucket`` holds no entry."""
    return head[bucket & (RING - 1)] < 0


@njit(cache=True, inline="always")
def queue_room(entries, counters):
    """How many pushes the queue takes before it must grow."""
    return entries.shape[0] - counters[_ROWS]


@njit(cache=True)
def queue_grown(entries, entry_g):
    """``(entries, entry_g)`` of twice the capacity, holding the same rows."""
    rows = entries.shape[0]
    bigger, bigger_g = np.empty((2 * rows, 2), np.int64), np.empty(2 * rows)
    for row in range(rows):  # element loops: slice assignment would take seconds to compile
        bigger[row, 0] = entries[row, 0]
        bigger[row, 1] = entries[row, 1]
        bigger_g[row] = entry_g[row]
    return bigger, bigger_g


@njit(cache=True, inline="always")
def queue_push(head, entries, entry_g, counters, bucket, node, g):
    """Queue ``node`` (reached with cost ``g``) in ``bucket``. The caller makes sure there is
    room (:func:`queue_room`, :func:`queue_grown`) before a round of pushes: growing here would
    hand back new arrays on every push, which costs more than the push."""
    row = counters[_FREE]
    if row >= 0:
        counters[_FREE] = entries[row, 1]
    else:
        row = counters[_ROWS]
        counters[_ROWS] = row + 1
    slot = bucket & (RING - 1)
    entries[row, 0] = node
    entries[row, 1] = head[slot]
    entry_g[row] = g
    head[slot] = row
    counters[_QUEUED] += 1


@njit(cache=True, inline="always")
def queue_pop(head, entries, entry_g, counters, bucket):
    """Take the last entry pushed into ``bucket`` (which must not be empty): ``(node, g)``."""
    slot = bucket & (RING - 1)
    row = head[slot]
    head[slot] = entries[row, 1]
    entries[row, 1] = counters[_FREE]
    counters[_FREE] = row
    counters[_QUEUED] -= 1
    return entries[row, 0], entry_g[row]

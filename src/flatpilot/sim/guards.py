"""What ends a flight early besides divergence: the ground plane, lost tracking, and a world's obstacles.

Checked at every step on the tracked point of the plant (the body centre of a quadrotor), in this
order:

- ``CRASHED``: the centre is below the ground plane ``z = floor`` (the world's lower z bound
  when a world is given, else ``z = 0``; ``floor=None`` switches it off);
- ``LOST_TRACK``: ``|p - p_ref| > track_limit`` (default 10 times the vehicle's body diameter;
  ``None`` switches it off);
- ``COLLIDED`` (only with a world): the body sphere of radius ``r`` touches an obstacle or leaves
  the bounds, exactly as :meth:`flatpilot.world.World.is_free` judges it (exact for boxes and the
  bounds; near a polytope's edge the distance is the same lower bound, so a graze there may count
  as a touch). The world's floor is the ground plane, so crossing it is ``CRASHED``.

Without a world the status ``COLLIDED`` is never produced.

:func:`clearance` is the distance the guard judges by: the sphere of radius ``r`` touches when
the clearance of its centre is below ``r`` and is free when it is above (the floor excluded, as
in the guard).

The packed world (:func:`pack_world`): ``boxes (B, 6)`` rows ``[lower (3), upper (3)]``;
``planes (H, 4)`` unit normal and offset of every polytope face; ``faces (P + 1,)`` where
polytope ``j`` owns planes ``faces[j]:faces[j + 1]``; ``hulls (P, 6)`` each polytope's bounding
box; ``bounds (6,)`` ``[lower, upper]`` (infinite without a world, lower z open: the floor is
judged separately).

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import World, Bounds, Box
>>> world = World(Bounds([0, 0, 0], [10, 10, 4]), [Box([4, 0, 0], [5, 10, 4])])
>>> packed = pack_world(world)
>>> bool(touches(3.8, 5.0, 1.0, 0.25, *packed)), bool(touches(3.0, 5.0, 1.0, 0.25, *packed))
(True, False)
>>> round(clearance(3.0, 5.0, 1.0, *packed), 6)
1.0
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.kernels import LOOP_KERNEL

__all__ = ["pack_world", "touches", "clearance", "empty_world"]


def empty_world():
    """The packed form of "no world": no obstacles, unbounded (see the module docstring)."""
    inf = np.inf
    return (np.zeros((0, 6)), np.zeros((0, 4)), np.zeros(1, dtype=np.int64), np.zeros((0, 6)),
            np.array([-inf, -inf, -inf, inf, inf, inf]))


def pack_world(world):
    """Pack a 3-D :class:`~flatpilot.world.World` for :func:`touches` (module docstring).

    Parameters
    ----------
    world : World or None
        ``None`` gives :func:`empty_world`.

    Raises
    ------
    InvalidInput
        When the world is not 3-D.
    """
    if world is None:
        return empty_world()
    if getattr(world, "dim", None) != 3:
        raise InvalidInput(f"world: expected a 3-D World, got {type(world).__name__} of dim {getattr(world, 'dim', None)}")
    lo, hi = world.box_arrays()
    boxes = np.ascontiguousarray(np.hstack([lo, hi]).reshape(-1, 6))
    polys = world.polytopes()
    planes = np.zeros((sum(len(q.b) for q in polys), 4))
    faces = np.zeros(len(polys) + 1, dtype=np.int64)
    hulls = np.zeros((len(polys), 6))
    for j, q in enumerate(polys):
        faces[j + 1] = faces[j] + len(q.b)
        planes[faces[j]:faces[j + 1], :3] = q.A
        planes[faces[j]:faces[j + 1], 3] = q.b
        hulls[j, :3], hulls[j, 3:] = q.aabb()
    bounds = np.concatenate([world.bounds.lower, world.bounds.upper])
    bounds[2] = -np.inf
    return boxes, planes, faces, hulls, bounds


@nb.njit(**LOOP_KERNEL)
def _box_sqdist(px, py, pz, box):
    dx = max(box[0] - px, 0.0, px - box[3])
    dy = max(box[1] - py, 0.0, py - box[4])
    dz = max(box[2] - pz, 0.0, pz - box[5])
    return dx * dx + dy * dy + dz * dz


@nb.njit(**LOOP_KERNEL)
def touches(px, py, pz, radius, boxes, planes, faces, hulls, bounds):
    """Whether the sphere of ``radius`` (m) at ``(px, py, pz)`` collides with the packed world."""
    if (px - bounds[0] < radius or py - bounds[1] < radius or pz - bounds[2] < radius
            or bounds[3] - px < radius or bounds[4] - py < radius or bounds[5] - pz < radius):
        return True
    r2 = radius * radius
    for b in range(boxes.shape[0]):
        if _box_sqdist(px, py, pz, boxes[b]) <= r2:
            return True
    for j in range(hulls.shape[0]):
        face = -np.inf
        for h in range(faces[j], faces[j + 1]):
            face = max(face, planes[h, 0] * px + planes[h, 1] * py + planes[h, 2] * pz - planes[h, 3])
        if max(face, 0.0) <= radius and _box_sqdist(px, py, pz, hulls[j]) <= r2:
            return True
    return False


@nb.njit(**LOOP_KERNEL)
def clearance(px, py, pz, boxes, planes, faces, hulls, bounds):
    """Clearance (m) of the point ``(px, py, pz)`` in the packed world: what :func:`touches` compares with the radius.

    The smallest of the distances to the bounds' faces (the floor excluded), to every box
    (minus the depth inside one) and, for every polytope, the larger of its face distance and its
    bounding box's distance (a lower bound of the distance near edges, exact at faces); ``inf``
    without a world.
    """
    best = min(px - bounds[0], py - bounds[1], pz - bounds[2], bounds[3] - px, bounds[4] - py, bounds[5] - pz)
    for b in range(boxes.shape[0]):
        d2 = _box_sqdist(px, py, pz, boxes[b])
        if d2 > 0.0:
            best = min(best, np.sqrt(d2))
        else:
            best = min(best, max(boxes[b, 0] - px, px - boxes[b, 3], boxes[b, 1] - py, py - boxes[b, 4],
                                 boxes[b, 2] - pz, pz - boxes[b, 5]))
    for j in range(hulls.shape[0]):
        face = -np.inf
        for h in range(faces[j], faces[j + 1]):
            face = max(face, planes[h, 0] * px + planes[h, 1] * py + planes[h, 2] * pz - planes[h, 3])
        best = min(best, max(face, np.sqrt(_box_sqdist(px, py, pz, hulls[j]))))
    return best

"""Convex polyhedral obstacles known by their faces, and the robot-box offset of those faces.

An obstacle is a closed convex polyhedron given by its vertices ``(V, 3)`` (m) and its faces
(lists of vertex indices). Each face ``f`` carries a unit outward normal ``a_f`` and an offset
``b_f``: the solid is ``{x : a_f . x <= b_f for every f}``. In the notation of Mellinger,
Kushleyev & Kumar, the robot is outside when ``n_f . r <= s_f`` holds for at least one face with
the inward normal ``n_f = -a_f`` and ``s_f = -b_f``.

A robot is an axis-aligned box of half widths ``h`` (m) around its position ``r``. The box meets
the obstacle only if ``r`` lies in the Minkowski sum of the obstacle and the box, which is
contained in the polyhedron with every face pushed out by the box's support
``|a_f| . h`` (:meth:`ConvexPolyhedron.offset_halfspaces`). For box obstacles the two sets are
the same; for other polyhedra the offset one is larger (conservative near edges).

Examples
--------
>>> import numpy as np
>>> from flatpilot.world import Box
>>> cube = ConvexPolyhedron.from_obstacle(Box([0, 0, 0], [1, 1, 1]))
>>> cube.n_faces, cube.is_box
(6, True)
>>> A, b = cube.offset_halfspaces([0.1, 0.1, 0.2])
>>> bool(np.all(A @ [1.05, 0.5, 0.5] <= b))    # box robot at x = 1.05 touches the cube
True
>>> ConvexPolyhedron.from_faces([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
...                             [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]).n_faces
4
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array

__all__ = ["ConvexPolyhedron", "as_polyhedra"]

#: Vertices this close (m) to a face's plane count as lying on it.
PLANE_TOLERANCE = 1e-7


@dataclass(frozen=True, eq=False)
class ConvexPolyhedron:
    """A closed convex polyhedron: vertices, faces and their outward half-spaces (m).

    Build it with :meth:`from_faces` (validated) or :meth:`from_obstacle`.

    Attributes
    ----------
    vertices : numpy.ndarray, shape (V, 3)
        Corner points (m).
    faces : tuple of tuple of int
        Each face's vertex indices in counter-clockwise order seen from outside.
    A : numpy.ndarray, shape (F, 3)
        Unit outward face normals.
    b : numpy.ndarray, shape (F,)
        Face offsets (m): face ``f`` is ``A[f] . x = b[f]``.
    is_box : bool
        Whether the polyhedron is an axis-aligned box.
    """

    vertices: np.ndarray
    faces: tuple
    A: np.ndarray
    b: np.ndarray
    is_box: bool = False

    @classmethod
    def from_faces(cls, vertices, faces, name: str = "obstacle") -> "ConvexPolyhedron":
        """Validate a polyhedral mesh and build the polyhedron.

        Parameters
        ----------
        vertices : array_like, shape (V, 3)
            Corner points (m), ``V >= 4``.
        faces : sequence of sequence of int
            Vertex indices of each face (at least 3, any winding). Every edge must be shared by
            exactly two faces (a closed surface).
        name : str, optional
            Used in error messages.

        Raises
        ------
        InvalidInput
            When a face has fewer than 3 vertices or a bad index, is not planar, the surface is
            not closed, the solid has no volume, or it is not convex (vertices on both sides of
            a face's plane).
        """
        pts = check_array(f"{name}: vertices", vertices, shape=(None, 3))
        if len(pts) < 4:
            raise InvalidInput(f"{name}: a polyhedron needs at least 4 vertices, got {len(pts)}")
        loops = [_face_indices(name, i, face, len(pts)) for i, face in enumerate(faces)]
        if len(loops) < 4:
            raise InvalidInput(f"{name}: a polyhedron needs at least 4 faces, got {len(loops)}")
        _check_closed(name, loops)
        planes = [_face_plane(name, i, pts, loop) for i, loop in enumerate(loops)]
        A, b = np.array([a for a, _ in planes]), np.array([off for _, off in planes])
        loops = [loop if np.dot(_newell(pts[loop]), a) > 0 else loop[::-1] for loop, a in zip(loops, A)]
        return cls(pts, tuple(tuple(int(i) for i in loop) for loop in loops), A, b, _axis_aligned(A, len(loops)))

    @classmethod
    def from_obstacle(cls, obstacle) -> "ConvexPolyhedron":
        """The polyhedron of a :class:`flatpilot.world.Box` or a 3-D :class:`flatpilot.world.Polytope`.

        Repeated half-spaces (a hull's triangles on one face) are merged and redundant ones
        (touching the solid in fewer than 3 vertices) dropped.
        """
        from flatpilot.world import Box, Polytope

        if isinstance(obstacle, Box):
            if obstacle.dim != 3:
                raise InvalidInput(f"obstacle: teams plan in 3-D, got a {obstacle.dim}-D box")
            obstacle = obstacle.to_polytope()
        if not isinstance(obstacle, Polytope):
            raise InvalidInput(f"obstacle: expected a Box, Polytope or ConvexPolyhedron, got {type(obstacle).__name__}")
        if obstacle.dim != 3:
            raise InvalidInput(f"obstacle: teams plan in 3-D, got a {obstacle.dim}-D polytope")
        return cls._from_halfspaces(obstacle.vertices, obstacle.A, obstacle.b)

    @classmethod
    def _from_halfspaces(cls, vertices, A, b) -> "ConvexPolyhedron":
        loops, normals, offsets = [], [], []
        for a, off in _distinct_planes(A, b):
            on_face = np.flatnonzero(np.abs(vertices @ a - off) <= 1e-9 * max(1.0, abs(off)) + PLANE_TOLERANCE)
            if on_face.size >= 3:
                loops.append(_counter_clockwise(vertices, on_face, a))
                normals.append(a)
                offsets.append(off)
        A, b = np.array(normals), np.array(offsets)
        return cls(vertices, tuple(loops), A, b, _axis_aligned(A, len(loops)))

    @property
    def n_faces(self) -> int:
        """Number of faces ``F``."""
        return len(self.faces)

    @property
    def lower(self) -> np.ndarray:
        """Lower corner of the bounding box, shape (3,) (m)."""
        return self.vertices.min(axis=0)

    @property
    def upper(self) -> np.ndarray:
        """Upper corner of the bounding box, shape (3,) (m)."""
        return self.vertices.max(axis=0)

    def offset_halfspaces(self, half_size, margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Faces pushed out by a box robot's support plus ``margin``: ``(A (F, 3), b' (F,))``.

        ``b'_f = b_f + |a_f| . half_size + margin`` (m). A box of ``half_size`` centred at ``r``
        keeps ``margin`` away from the obstacle along ``a_f`` when ``a_f . r >= b'_f`` for some
        face; it meets the obstacle only if ``A r <= b' - margin`` holds on every face.
        """
        h = check_array("half_size", half_size, shape=(3,))
        return self.A, self.b + np.abs(self.A) @ h + float(margin)

    def separation(self, points, half_size) -> np.ndarray:
        """``max_f (a_f . r - b'_f)`` with ``margin = 0`` for positions ``(N, 3)`` -> ``(N,)`` (m).

        Positive when the robot box at ``r`` is clear of the obstacle (the value is a lower bound
        of the gap along the best face), non-positive when it may touch.
        """
        A, b = self.offset_halfspaces(half_size)
        return np.max(np.asarray(points, dtype=float) @ A.T - b, axis=1)


def as_polyhedra(obstacles) -> tuple[ConvexPolyhedron, ...]:
    """Convex polyhedra from a World, or from Boxes, Polytopes, Unions and ConvexPolyhedra.

    A :class:`flatpilot.world.Union` contributes each of its convex parts.

    Parameters
    ----------
    obstacles : World or iterable of Box, Polytope, Union, ConvexPolyhedron
        The obstacles.
    """
    from flatpilot.world import Union, World

    items = obstacles.obstacles if isinstance(obstacles, World) else obstacles
    out = []
    for item in items:
        parts = item.parts if isinstance(item, Union) else (item,)
        out.extend(p if isinstance(p, ConvexPolyhedron) else ConvexPolyhedron.from_obstacle(p) for p in parts)
    return tuple(out)


def _face_indices(name, i, face, n_vertices) -> np.ndarray:
    try:
        loop = np.asarray(face, dtype=int).ravel()
    except (TypeError, ValueError):
        raise InvalidInput(f"{name}: face {i} is not a list of vertex indices") from None
    if loop.size < 3:
        raise InvalidInput(f"{name}: face {i} has {loop.size} vertices; a face needs at least 3")
    if loop.min() < 0 or loop.max() >= n_vertices or len(set(loop.tolist())) != loop.size:
        raise InvalidInput(f"{name}: face {i} has a repeated or out-of-range vertex index (0..{n_vertices - 1})")
    return loop


def _check_closed(name, loops) -> None:
    edges: dict = {}
    for loop in loops:
        for u, v in zip(loop, np.roll(loop, -1)):
            key = (min(u, v), max(u, v))
            edges[key] = edges.get(key, 0) + 1
    open_edges = [e for e, count in edges.items() if count != 2]
    if open_edges:
        raise InvalidInput(f"{name}: the faces do not close a solid (edge {open_edges[0]} is shared by "
                           f"{edges[open_edges[0]]} faces, not 2)")


def _newell(points) -> np.ndarray:
    nxt = np.roll(points, -1, axis=0)
    return np.array([np.sum((points[:, 1] - nxt[:, 1]) * (points[:, 2] + nxt[:, 2])),
                     np.sum((points[:, 2] - nxt[:, 2]) * (points[:, 0] + nxt[:, 0])),
                     np.sum((points[:, 0] - nxt[:, 0]) * (points[:, 1] + nxt[:, 1]))])


def _face_plane(name, i, vertices, loop) -> tuple[np.ndarray, float]:
    """Unit normal and offset of face ``i``, oriented away from the other vertices.

    The solid is convex exactly when every face's plane has all vertices on one side.
    """
    normal = _newell(vertices[loop])
    length = np.linalg.norm(normal)
    if length <= 1e-12:
        raise InvalidInput(f"{name}: face {i} has no area")
    a = normal / length
    off = float(np.mean(vertices[loop] @ a))
    bend = np.max(np.abs(vertices[loop] @ a - off))
    if bend > PLANE_TOLERANCE:
        raise InvalidInput(f"{name}: face {i} is not planar (a vertex is {bend:.3g} m off its plane)")
    side = vertices @ a - off
    if side.max() > PLANE_TOLERANCE and side.min() < -PLANE_TOLERANCE:
        raise InvalidInput(f"{name}: not convex: vertices lie on both sides of the plane of face {i} "
                           f"(up to {min(side.max(), -side.min()):.3g} m); split it into convex parts")
    if side.min() >= -PLANE_TOLERANCE:
        if side.max() <= PLANE_TOLERANCE:
            raise InvalidInput(f"{name}: every vertex lies on the plane of face {i} (the solid has no volume)")
        a, off = -a, -off
    return a, off


def _distinct_planes(A, b) -> list[tuple[np.ndarray, float]]:
    kept: list = []
    for a, off in zip(A, b):
        if not any(np.allclose(a, a2, atol=1e-9) and abs(off - off2) <= 1e-9 * max(1.0, abs(off)) for a2, off2 in kept):
            kept.append((a, float(off)))
    return kept


def _counter_clockwise(vertices, indices, normal) -> tuple:
    pts = vertices[indices]
    centre = pts.mean(axis=0)
    u = pts[0] - centre
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    angle = np.arctan2((pts - centre) @ w, (pts - centre) @ u)
    return tuple(int(i) for i in indices[np.argsort(angle)])


def _axis_aligned(A, n_faces) -> bool:
    return n_faces == 6 and bool(np.all(np.isclose(np.abs(A).max(axis=1), 1.0)))

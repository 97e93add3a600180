"""Obstacle shapes: world bounds, axis-aligned boxes, convex polytopes and their unions.

Every shape works in 2-D or 3-D (``dim`` is 2 or 3) and answers, vectorized over points,
``contains(points)`` and ``distance(points)``. Coordinates are in metres.

Convex polytopes are half-space intersections ``A x <= b`` (the faces ``n_f . x <= s_f``).
Their ``distance`` is the larger of the *face distance* ``max_f (a_f . x - b_f) / |a_f|`` and the
distance to their bounding box, clipped at 0: it is exact inside and in front of a face, and a
lower bound near edges and corners, so tests
``distance < r`` built on it are conservative (they may report a collision that is not there,
never miss one). Box distances are exact Euclidean distances.

Examples
--------
>>> import numpy as np
>>> box = Box([0, 0, 0], [1, 1, 1])
>>> box.contains(np.array([[0.5, 0.5, 0.5], [2.0, 0.5, 0.5]])).tolist()
[True, False]
>>> float(box.distance(np.array([[4.0, 5.0, 0.5]]))[0])
5.0
>>> wedge = Polytope([[1, 0], [0, 1], [-1, -1]], [1, 1, 0])
>>> wedge.contains(np.array([[0.5, 0.0], [-1.0, -1.0]])).tolist()
[True, False]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flatpilot.errors import InvalidInput, check_array

__all__ = ["Bounds", "Box", "Polytope", "Union", "Obstacle"]


def _check_dim(dim: int) -> None:
    if dim not in (2, 3):
        raise InvalidInput(f"shapes live in 2-D or 3-D, got dimension {dim}")


def _points(points, dim: int) -> np.ndarray:
    pts = check_array("points", points, ndim=None)
    if pts.ndim == 1:
        pts = pts[None, :]
    if pts.ndim != 2 or pts.shape[1] != dim:
        raise InvalidInput(f"points: expected shape (N, {dim}), got {pts.shape}")
    return pts


@dataclass(frozen=True, eq=False)
class Box:
    """Axis-aligned box ``lower <= x <= upper`` (m), closed.

    Parameters
    ----------
    lower, upper : array_like, shape (d,)
        Opposite corners, ``lower < upper`` component-wise, ``d`` in {2, 3}.
    color : tuple of float, optional
        RGB in [0, 1], kept for file round trips and plots.
    """

    lower: np.ndarray
    upper: np.ndarray
    color: tuple | None = None

    def __post_init__(self):
        lo = check_array("lower", self.lower, ndim=1)
        hi = check_array("upper", self.upper, ndim=1)
        _check_dim(lo.size)
        if hi.shape != lo.shape:
            raise InvalidInput(f"Box: lower {lo.shape} and upper {hi.shape} differ in shape")
        if np.any(hi <= lo):
            raise InvalidInput(f"Box: need lower < upper on every axis, got {lo.tolist()} and {hi.tolist()}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @classmethod
    def from_extents(cls, extents, color=None) -> "Box":
        """Box from RotorPy extents ``[xmin, xmax, ymin, ymax(, zmin, zmax)]`` (m)."""
        ext = check_array("extents", extents, ndim=1)
        if ext.size not in (4, 6):
            raise InvalidInput(f"extents: expected 4 or 6 numbers, got {ext.size}")
        return cls(ext[0::2], ext[1::2], color)

    @property
    def dim(self) -> int:
        """Number of axes, 2 or 3."""
        return self.lower.size

    @property
    def extents(self) -> np.ndarray:
        """``[xmin, xmax, ymin, ymax(, zmin, zmax)]`` (m), RotorPy's order, shape (2 d,)."""
        return np.stack([self.lower, self.upper], axis=1).ravel()

    @property
    def center(self) -> np.ndarray:
        """Centre (m), shape (d,)."""
        return 0.5 * (self.lower + self.upper)

    def boxes(self) -> list["Box"]:
        """The boxes this obstacle is made of: itself."""
        return [self]

    def polytopes(self) -> list["Polytope"]:
        """The polytopes this obstacle is made of: none."""
        return []

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box ``(lower, upper)``."""
        return self.lower, self.upper

    def contains(self, points) -> np.ndarray:
        """Whether each point lies in the closed box; points (N, d) -> (N,) bool."""
        pts = _points(points, self.dim)
        return np.all((pts >= self.lower) & (pts <= self.upper), axis=1)

    def distance(self, points) -> np.ndarray:
        """Euclidean distance (m) from each point to the box, 0 inside; (N, d) -> (N,)."""
        pts = _points(points, self.dim)
        gap = np.maximum(np.maximum(self.lower - pts, pts - self.upper), 0.0)
        return np.sqrt(np.sum(gap * gap, axis=1))

    def to_polytope(self) -> "Polytope":
        """The same box as half-spaces."""
        eye = np.eye(self.dim)
        return Polytope(np.vstack([eye, -eye]), np.concatenate([self.upper, -self.lower]), self.color)


@dataclass(frozen=True, eq=False)
class Polytope:
    """Convex polytope ``{x : A x <= b}`` (m), closed and bounded.

    Parameters
    ----------
    A : array_like, shape (F, d)
        Outward face normals (any length, no zero rows).
    b : array_like, shape (F,)
        Offsets: face ``f`` is ``A[f] . x = b[f]``.
    color : tuple of float, optional
        RGB in [0, 1].
    """

    A: np.ndarray
    b: np.ndarray
    color: tuple | None = None
    _vertices: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        A = check_array("A", self.A, ndim=2)
        _check_dim(A.shape[1])
        b = check_array("b", self.b, shape=(A.shape[0],))
        norms = np.linalg.norm(A, axis=1)
        if np.any(norms == 0):
            raise InvalidInput("Polytope: A has a zero row (a face without a normal)")
        object.__setattr__(self, "A", A / norms[:, None])
        object.__setattr__(self, "b", b / norms)
        object.__setattr__(self, "_vertices", _halfspace_vertices(self.A, self.b))

    @classmethod
    def from_points(cls, points, color=None) -> "Polytope":
        """Convex hull of points (N, d) as half-spaces (scipy.spatial.ConvexHull).

        The hull's own vertices are kept, so no vertex enumeration (linear programs) is needed.
        """
        from scipy.spatial import ConvexHull

        pts = check_array("points", points, ndim=2)
        _check_dim(pts.shape[1])
        hull = ConvexHull(pts)
        poly = object.__new__(cls)  # a hull is solid and bounded (Qhull refuses flat sets); normals are unit
        for name, value in (("A", hull.equations[:, :-1]), ("b", -hull.equations[:, -1]), ("color", color),
                            ("_vertices", np.unique(pts[hull.vertices], axis=0))):
            object.__setattr__(poly, name, value)
        return poly

    @property
    def dim(self) -> int:
        """Number of axes, 2 or 3."""
        return self.A.shape[1]

    @property
    def vertices(self) -> np.ndarray:
        """Corner points, shape (V, d)."""
        return self._vertices

    def boxes(self) -> list[Box]:
        """The boxes this obstacle is made of: none."""
        return []

    def polytopes(self) -> list["Polytope"]:
        """The polytopes this obstacle is made of: itself."""
        return [self]

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box ``(lower, upper)`` of the vertices (m)."""
        return self._vertices.min(axis=0), self._vertices.max(axis=0)

    def face_distance(self, points) -> np.ndarray:
        """``max_f (a_f . x - b_f)`` with unit normals (m): negative inside; (N, d) -> (N,)."""
        pts = _points(points, self.dim)
        return np.max(pts @ self.A.T - self.b, axis=1)

    def contains(self, points) -> np.ndarray:
        """Whether each point satisfies ``A x <= b``; (N, d) -> (N,) bool."""
        return self.face_distance(points) <= 0.0

    def distance(self, points) -> np.ndarray:
        """Lower bound of the distance (m) to the polytope, 0 inside.

        The larger of the face distance and the distance to the bounding box, both distances to
        supersets: exact in front of a face, a lower bound near edges and corners.
        """
        pts = _points(points, self.dim)
        lo, hi = self.aabb()
        gap = np.maximum(np.maximum(lo - pts, pts - hi), 0.0)
        return np.maximum(np.maximum(self.face_distance(pts), 0.0), np.sqrt(np.sum(gap * gap, axis=1)))


@dataclass(frozen=True, eq=False)
class Union:
    """A non-convex obstacle: the union of boxes and polytopes.

    Parameters
    ----------
    parts : tuple of Box or Polytope
        The pieces, at least one.
    """

    parts: tuple

    def __post_init__(self):
        parts = tuple(self.parts)
        if not parts:
            raise InvalidInput("Union: needs at least one part")
        dims = {p.dim for p in parts}
        if len(dims) != 1:
            raise InvalidInput(f"Union: parts of different dimensions {sorted(dims)}")
        object.__setattr__(self, "parts", parts)

    @property
    def dim(self) -> int:
        """Number of axes, 2 or 3."""
        return self.parts[0].dim

    def boxes(self) -> list[Box]:
        """Every box among the parts (nested unions flattened)."""
        return [b for p in self.parts for b in p.boxes()]

    def polytopes(self) -> list[Polytope]:
        """Every polytope among the parts (nested unions flattened)."""
        return [q for p in self.parts for q in p.polytopes()]

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box ``(lower, upper)`` of all parts (m)."""
        corners = [p.aabb() for p in self.parts]
        return np.min([c[0] for c in corners], axis=0), np.max([c[1] for c in corners], axis=0)

    def contains(self, points) -> np.ndarray:
        """Whether each point (N, d) lies in some part -> (N,) bool."""
        return np.any([p.contains(points) for p in self.parts], axis=0)

    def distance(self, points) -> np.ndarray:
        """Smallest part distance (m) of each point (N, d) -> (N,); exactness as the parts'."""
        return np.min([p.distance(points) for p in self.parts], axis=0)


Obstacle = Box | Polytope | Union


@dataclass(frozen=True, eq=False)
class Bounds:
    """The rectangular region a robot may occupy, ``lower <= x <= upper`` (m).

    Parameters
    ----------
    lower : array_like, shape (3,)
        Lower corner (m).
    upper : array_like, shape (3,)
        Upper corner (m).
    """

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        box = Box(self.lower, self.upper)
        object.__setattr__(self, "lower", box.lower)
        object.__setattr__(self, "upper", box.upper)

    @classmethod
    def from_extents(cls, extents) -> "Bounds":
        """Bounds from ``[xmin, xmax, ymin, ymax(, zmin, zmax)]`` (m)."""
        box = Box.from_extents(extents)
        return cls(box.lower, box.upper)

    @property
    def dim(self) -> int:
        """Number of axes, 2 or 3."""
        return self.lower.size

    @property
    def extents(self) -> np.ndarray:
        """``[xmin, xmax, ymin, ymax(, zmin, zmax)]`` (m), shape (2 d,)."""
        return np.stack([self.lower, self.upper], axis=1).ravel()

    @property
    def size(self) -> np.ndarray:
        """Edge lengths ``upper - lower`` (m), shape (d,)."""
        return self.upper - self.lower

    def contains(self, points) -> np.ndarray:
        """Whether each point (N, d) is inside the closed bounds -> (N,) bool."""
        pts = _points(points, self.dim)
        return np.all((pts >= self.lower) & (pts <= self.upper), axis=1)

    def margin(self, points) -> np.ndarray:
        """Distance (m) from each point to the nearest bound face; negative outside."""
        pts = _points(points, self.dim)
        return np.min(np.minimum(pts - self.lower, self.upper - pts), axis=1)


def _halfspace_vertices(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    from scipy.optimize import linprog
    from scipy.spatial import HalfspaceIntersection

    dim = A.shape[1]
    # Chebyshev centre: the interior point HalfspaceIntersection needs.
    res = linprog(np.r_[np.zeros(dim), -1.0], A_ub=np.c_[A, np.ones(len(b))], b_ub=b,
                  bounds=[(None, None)] * dim + [(0, None)], method="highs")
    if res.status == 0 and res.x[-1] <= 1e-12 or res.status not in (0, 3):
        raise InvalidInput("Polytope: empty or flat (A x <= b has no interior)")
    for direction in np.vstack([np.eye(dim), -np.eye(dim)]):
        if linprog(direction, A_ub=A, b_ub=b, bounds=[(None, None)] * dim, method="highs").status == 3:
            raise InvalidInput("Polytope: unbounded (A x <= b must describe a bounded set)")
    if res.status == 3:
        raise InvalidInput("Polytope: unbounded (A x <= b must describe a bounded set)")
    hs = HalfspaceIntersection(np.c_[A, -b], res.x[:dim])
    return np.unique(np.round(hs.intersections, 12), axis=0)

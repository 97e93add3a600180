"""The scene: one JSON-serializable dict that every picture of a flight is drawn from.

The report's plots, animation and interactive viewer all read the same *scene*, so a flight is
described once. World frame z up, metres, seconds; quaternions scalar-last ``[x, y, z, w]``,
body to world (scipy's order).

Format
------
::

    scene = {
      "title": str,
      "bounds": [xmin, xmax, ymin, ymax, zmin, zmax],
      "boxes": [[xmin, xmax, ymin, ymax, zmin, zmax], ...],
      "polytopes": [{"vertices": [[x, y, z], ...], "faces": [[i, j, k, ...], ...]}, ...],
      "markers": [{"name": "pad", "position": [x, y, z], "radius": r}, ...],
      "robots": [{
          "name": str,
          "arm_length": float, "frame": "+", "x" or "ground",
          "path": [[x, y, z], ...],
          "planned": {"t": [...], "p": [[x, y, z], ...]},
          "flown": {"t": [...], "p": [[x, y, z], ...], "q": [[qx, qy, qz, qw], ...]},
          "load": {"t": [...], "p": [[x, y, z], ...]},
          "load_radius": float,
          "estimate": {"t": [...], "p": [[x, y, z], ...]},
          "ellipses": [[[x, y, z], ...], ...], "ellipse_scale": float,
      }, ...],
      "status": str,
    }

Required: ``bounds``. Optional with defaults: ``title`` (``"flatpilot"``), ``boxes``,
``polytopes``, ``markers`` and ``robots`` (empty), ``status`` (``""``). In a robot, ``name``,
``arm_length`` and ``frame`` are required; ``path``, ``planned``, ``flown``, ``load``, ``estimate``
(the position a filter estimated) and ``ellipses`` (closed outlines of its position uncertainty,
each at least two points, drawn ``ellipse_scale`` times their true size: default 1) are optional.
``load`` is a load hanging from the robot on a cable (flown positions of the load, m); it is drawn
as a ball of ``load_radius`` (m, default 0.05) and a cable from the vehicle. A
``"ground"`` robot (unicycle, car) is drawn as a chassis of half-length ``arm_length`` pointing
along its body x axis; a quadrotor (``"+"`` or ``"x"``, rotor layout as in the vehicle
conventions) as its arms and rotors. Markers' ``radius`` (m) defaults to 0.1; a marker's optional ``robot`` (index)
draws it in that robot's colour (a goal).

Polytopes are convex; their faces list vertex indices around the face (at least 3), and
coplanar faces (a triangulated hull's) are merged into one polygon. Time stamps must not
decrease. Arrays may be given as numpy arrays or nested lists. Unknown keys are rejected.

Building a scene
----------------
Every producer of scenes (the scenario report, team and swarm plans) builds them with the same
functions: :func:`box_extents` (axis-aligned boxes), :func:`polytope_mesh` (convex polytopes),
:func:`occupancy_boxes` (a 2-D occupancy map as boxes of a given height), :func:`marker`,
:func:`robot` (and :func:`robot_estimate` for a filter's estimate and uncertainty), and :func:`build_scene` to assemble them into a JSON-friendly dict (plain lists,
floats, non-finite numbers as ``None``). This module reads only numbers, so any layer may use it.

Examples
--------
>>> from flatpilot.viz.scene import build_scene, marker, validate_scene
>>> built = build_scene("demo", [0, 1, 0, 1, 0, 1], markers=[marker("goal", [0.5, 0.5, 0.5])])
>>> built["markers"]
[{'name': 'goal', 'position': [0.5, 0.5, 0.5], 'radius': 0.1}]
>>> scene = validate_scene({"bounds": [0, 10, 0, 5, 0, 3], "boxes": [[4, 5, 1, 2, 0, 3]]})
>>> scene["title"], len(scene["boxes"]), scene["robots"]
('flatpilot', 1, [])
>>> try:
...     validate_scene({"bounds": [0, 10, 0, 5, 0, 3], "boxes": [[5, 4, 1, 2, 0, 3]]})
... except ValueError as err:
...     print(err)
scene["boxes"][0]: each minimum must not exceed its maximum, got [5.0, 4.0, 1.0, 2.0, 0.0, 3.0]
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from flatpilot.errors import InvalidInput, check_array

__all__ = ["validate_scene", "downsample_indices", "downsample_scene", "scene_time_range",
           "build_scene", "box_extents", "polytope_mesh", "occupancy_boxes", "occupancy_rectangles", "marker", "robot",
           "robot_estimate", "jsonable"]

_SCENE_KEYS = {"title", "bounds", "boxes", "polytopes", "markers", "robots", "status"}
_ROBOT_KEYS = {"name", "arm_length", "frame", "path", "planned", "flown", "load", "load_radius", "estimate",
               "ellipses", "ellipse_scale"}
_FRAMES = ("+", "x", "ground")


def validate_scene(scene) -> dict:
    """Check a scene dict and return a normalized copy with defaults filled in.

    Parameters
    ----------
    scene : Mapping
        A scene in the format of this module's docstring.

    Returns
    -------
    dict
        A new scene with every optional key present and every array a numpy float array:
        ``bounds (6,)``, ``boxes (M, 6)``, polytope ``vertices (V, 3)`` (faces lists of int),
        marker ``position (3,)``, robot ``path (P, 3)``, ``planned`` ``t (K,)``, ``p (K, 3)``,
        ``flown`` ``t (K,)``, ``p (K, 3)``, ``q (K, 4)`` (normalized), ``load`` ``t (K,)``,
        ``p (K, 3)``, ``load_radius`` a float. Absent robot series are ``None``.

    Raises
    ------
    InvalidInput
        Naming the offending key, e.g. ``scene["robots"][0]["flown"]["q"]``.
    """
    _check_mapping("scene", scene, _SCENE_KEYS, required=("bounds",))
    bounds = _check_bounds(scene["bounds"])
    return {
        "title": _check_str('scene["title"]', scene.get("title", "flatpilot")),
        "bounds": bounds,
        "boxes": _check_boxes(scene.get("boxes", [])),
        "polytopes": [_check_polytope(f'scene["polytopes"][{i}]', p)
                      for i, p in enumerate(_check_list('scene["polytopes"]', scene.get("polytopes", [])))],
        "markers": [_check_marker(f'scene["markers"][{i}]', m)
                    for i, m in enumerate(_check_list('scene["markers"]', scene.get("markers", [])))],
        "robots": [_check_robot(f'scene["robots"][{i}]', r)
                   for i, r in enumerate(_check_list('scene["robots"]', scene.get("robots", [])))],
        "status": _check_str('scene["status"]', scene.get("status", "")),
    }


def downsample_indices(t, max_samples: int) -> np.ndarray:
    """Indices of at most ``max_samples`` samples spread evenly in time, first and last kept.

    Parameters
    ----------
    t : array_like, shape (K,)
        Non-decreasing time stamps (s).
    max_samples : int
        At least 2.

    Returns
    -------
    numpy.ndarray of int, shape (min(K, max_samples),)
        Strictly increasing indices into ``t``.

    Examples
    --------
    >>> import numpy as np
    >>> downsample_indices(np.linspace(0.0, 1.0, 11), 3).tolist()
    [0, 5, 10]
    """
    t = check_array("t", t, ndim=1)
    if int(max_samples) < 2:
        raise InvalidInput(f"max_samples: must be at least 2, got {max_samples!r}")
    if t.size <= max_samples:
        return np.arange(t.size)
    wanted = np.linspace(t[0], t[-1], int(max_samples))
    idx = np.searchsorted(t, wanted).clip(0, t.size - 1)
    idx[0], idx[-1] = 0, t.size - 1
    return np.unique(idx)


def downsample_scene(scene, max_samples: int = 4000) -> dict:
    """Validate ``scene`` and thin every planned and flown time series to ``max_samples``.

    Parameters
    ----------
    scene : Mapping
        A scene (see the module docstring).
    max_samples : int, optional
        Largest number of samples kept per series (default 4000).

    Returns
    -------
    dict
        A validated scene (as :func:`validate_scene`) with shorter series.
    """
    scene = validate_scene(scene)
    for robot in scene["robots"]:
        for key in ("planned", "flown", "load", "estimate"):
            series = robot[key]
            if series is not None:
                idx = downsample_indices(series["t"], max_samples)
                robot[key] = {k: v[idx] for k, v in series.items()}
    return scene


def scene_time_range(scene) -> tuple[float, float]:
    """First and last time stamp (s) over every robot's planned and flown series.

    Parameters
    ----------
    scene : dict
        A validated scene.

    Returns
    -------
    tuple of float
        ``(t0, t1)``; ``(0.0, 0.0)`` when no robot has a time series.
    """
    stamps = [s["t"][[0, -1]] for r in scene["robots"] for s in (r["planned"], r["flown"], r["load"]) if s is not None]
    if not stamps:
        return 0.0, 0.0
    stamps = np.concatenate(stamps)
    return float(stamps.min()), float(stamps.max())


def _check_mapping(name, value, allowed, required=()):
    if not isinstance(value, Mapping):
        raise InvalidInput(f"{name}: expected a dict, got {type(value).__name__}")
    unknown = sorted(str(k) for k in value if k not in allowed)
    if unknown:
        raise InvalidInput(f"{name}: unknown key {unknown[0]!r} (expected one of {', '.join(sorted(allowed))})")
    for key in required:
        if key not in value:
            raise InvalidInput(f'{name}["{key}"]: missing')


def _check_list(name, value):
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__"):
        raise InvalidInput(f"{name}: expected a list, got {type(value).__name__}")
    return list(value)


def _check_str(name, value):
    if not isinstance(value, str):
        raise InvalidInput(f"{name}: expected a string, got {type(value).__name__}")
    return value


def _first_inverted(extents):
    """Index of the first row of ``extents (M, 6)`` with a minimum above its maximum, or None."""
    bad = np.flatnonzero(np.any(extents[:, 0::2] > extents[:, 1::2], axis=1))
    return int(bad[0]) if bad.size else None


def _check_bounds(value):
    name = 'scene["bounds"]'
    bounds = check_array(name, value, shape=(6,))
    if _first_inverted(bounds[None]) is not None or np.any(bounds[0::2] == bounds[1::2]):
        raise InvalidInput(f"{name}: expected a positive extent on every axis, got {bounds.tolist()}")
    return bounds


def _check_boxes(value):
    name = 'scene["boxes"]'
    boxes = _check_list(name, value)
    for i, box in enumerate(boxes):
        check_array(f"{name}[{i}]", box, shape=(6,))
    boxes = check_array(name, boxes, shape=(None, 6)) if boxes else np.zeros((0, 6))
    row = _first_inverted(boxes)
    if row is not None:
        raise InvalidInput(f"{name}[{row}]: each minimum must not exceed its maximum, got {boxes[row].tolist()}")
    return boxes


def _check_polytope(name, value):
    _check_mapping(name, value, {"vertices", "faces"}, required=("vertices", "faces"))
    vertices = check_array(f'{name}["vertices"]', value["vertices"], shape=(None, 3))
    faces = []
    for i, face in enumerate(_check_list(f'{name}["faces"]', value["faces"])):
        fname = f'{name}["faces"][{i}]'
        idx = check_array(fname, _check_list(fname, face), shape=(None,), dtype=np.int64)
        if idx.size < 3 or idx.min() < 0 or idx.max() >= len(vertices):
            raise InvalidInput(f"{fname}: expected at least 3 vertex indices in [0, {len(vertices) - 1}], got {idx.tolist()}")
        faces.append(idx.tolist())
    if not faces:
        raise InvalidInput(f'{name}["faces"]: must not be empty')
    return {"vertices": vertices, "faces": _merge_coplanar(vertices, faces)}


def _merge_coplanar(vertices, faces):
    """Faces of a convex polytope with coplanar ones (e.g. a triangulated hull's) merged into one polygon each.

    Each returned face lists its vertices counter-clockwise seen from outside; degenerate faces
    (no area) are dropped.
    """
    centre = vertices.mean(axis=0)
    tol = 1e-9 * max(1.0, float(np.ptp(vertices, axis=0).max()))
    face_normals, middles = _face_normals(vertices, faces)
    face_normals[np.einsum("ij,ij->i", face_normals, middles - centre) < 0] *= -1
    face_offsets = np.einsum("ij,ij->i", face_normals, vertices[[face[0] for face in faces]])
    normals, offsets, members = np.empty((len(faces), 3)), np.empty(len(faces)), []  # one row per plane found
    for face, normal, offset in zip(faces, face_normals, face_offsets):
        if np.isnan(normal[0]):
            continue
        n = len(members)
        same = np.flatnonzero(np.all(np.abs(normals[:n] - normal) <= 1e-9 + 1e-5 * np.abs(normal), axis=1)
                              & (np.abs(offsets[:n] - offset) <= tol))
        if same.size:
            members[same[0]].update(face)
        else:
            normals[n], offsets[n] = normal, offset
            members.append(set(face))
    return [_ordered_polygon(vertices, sorted(idx), normals[k]) for k, idx in enumerate(members)]


def _face_normals(vertices, faces):
    """Unit normals ``(F, 3)`` of planar polygons by Newell's method (NaN rows for faces without area)
    and the polygons' vertex means ``(F, 3)``; all faces at once."""
    sizes = np.array([len(face) for face in faces])
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    flat = np.concatenate(faces)
    points = vertices[flat]
    following = vertices[np.concatenate([np.roll(face, -1) for face in faces])]
    d, s = points - following, points + following
    normals = np.add.reduceat(np.column_stack([d[:, 1] * s[:, 2], d[:, 2] * s[:, 0], d[:, 0] * s[:, 1]]), starts)
    norms = np.linalg.norm(normals, axis=1)
    scale = np.maximum(1.0, np.maximum.reduceat(np.abs(points).max(axis=1), starts)) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        normals = np.where((norms > 1e-12 * scale)[:, None], normals / norms[:, None], np.nan)
    return normals, np.add.reduceat(points, starts) / sizes[:, None]


def _ordered_polygon(vertices, idx, normal):
    """Indices ``idx`` of points on one plane, counter-clockwise about ``normal`` around their centroid."""
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    rel = vertices[idx] - vertices[idx].mean(axis=0)
    order = np.argsort(np.arctan2(rel @ v, rel @ u))
    return [int(idx[k]) for k in order]


def _check_marker(name, value):
    _check_mapping(name, value, {"name", "position", "radius", "robot"}, required=("name", "position"))
    radius = value.get("radius", 0.1)
    try:
        radius = float(radius)
    except (TypeError, ValueError):
        raise InvalidInput(f'{name}["radius"]: expected a number, got {radius!r}') from None
    if not np.isfinite(radius) or radius <= 0:
        raise InvalidInput(f'{name}["radius"]: must be finite and positive, got {radius!r}')
    return {
        "name": _check_str(f'{name}["name"]', value["name"]),
        "position": check_array(f'{name}["position"]', value["position"], shape=(3,)),
        "radius": radius,
        **({"robot": _check_robot_index(f'{name}["robot"]', value["robot"])} if "robot" in value else {}),
    }


def _check_robot_index(name, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise InvalidInput(f"{name}: expected the index of a robot (a non-negative integer), got {value!r}")
    return int(value)


def _check_robot(name, value):
    _check_mapping(name, value, _ROBOT_KEYS, required=("name", "arm_length", "frame"))
    arm = value["arm_length"]
    if isinstance(arm, bool) or not isinstance(arm, (int, float, np.floating, np.integer)) or not np.isfinite(arm) or arm <= 0:
        raise InvalidInput(f'{name}["arm_length"]: expected a finite positive number (m), got {arm!r}')
    if value["frame"] not in _FRAMES:
        raise InvalidInput(f'{name}["frame"]: expected "+", "x" or "ground", got {value["frame"]!r}')
    path = value.get("path")
    if path is not None:
        path = check_array(f'{name}["path"]', path, shape=(None, 3))
        if len(path) == 0:
            raise InvalidInput(f'{name}["path"]: must have at least one point')
    return {
        "name": _check_str(f'{name}["name"]', value["name"]),
        "arm_length": float(arm),
        "frame": value["frame"],
        "path": path,
        "planned": _check_series(f'{name}["planned"]', value.get("planned"), {"t": None, "p": 3}),
        "flown": _check_series(f'{name}["flown"]', value.get("flown"), {"t": None, "p": 3, "q": 4}),
        "load": _check_series(f'{name}["load"]', value.get("load"), {"t": None, "p": 3}),
        "load_radius": _check_load_radius(f'{name}["load_radius"]', value.get("load_radius", 0.05)),
        **_check_estimate(name, value),
    }


def _check_load_radius(name, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) or not np.isfinite(value) \
            or value <= 0:
        raise InvalidInput(f"{name}: expected a finite positive number (m), got {value!r}")
    return float(value)


def _check_estimate(name, value):
    """A robot's optional ``estimate`` series, uncertainty ``ellipses`` (list of (M, 3), M >= 2) and their scale."""
    scale = value.get("ellipse_scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, (int, float, np.floating, np.integer)) \
            or not np.isfinite(scale) or scale <= 0:
        raise InvalidInput(f'{name}["ellipse_scale"]: expected a finite positive number, got {scale!r}')
    outlines = []
    for i, outline in enumerate(_check_list(f'{name}["ellipses"]', value.get("ellipses", []))):
        outline = check_array(f'{name}["ellipses"][{i}]', outline, shape=(None, 3))
        if len(outline) < 2:
            raise InvalidInput(f'{name}["ellipses"][{i}]: expected at least 2 points, got {len(outline)}')
        outlines.append(outline)
    return {"estimate": _check_series(f'{name}["estimate"]', value.get("estimate"), {"t": None, "p": 3}),
            "ellipses": outlines, "ellipse_scale": float(scale)}


def _check_series(name, value, columns):
    if value is None:
        return None
    _check_mapping(name, value, set(columns), required=tuple(columns))
    t = check_array(f'{name}["t"]', value["t"], shape=(None,))
    if t.size == 0:
        raise InvalidInput(f'{name}["t"]: must have at least one sample')
    if np.any(np.diff(t) < 0):
        k = int(np.argmax(np.diff(t) < 0)) + 1
        raise InvalidInput(f'{name}["t"]: time stamps must not decrease (sample {k}: {t[k]} after {t[k - 1]})')
    out = {"t": t}
    for key, width in columns.items():
        if width is not None:
            out[key] = check_array(f'{name}["{key}"]', value[key], shape=(t.size, width))
    if "q" in out:
        norms = np.linalg.norm(out["q"], axis=1)
        if np.any(norms < 1e-9):
            raise InvalidInput(f'{name}["q"]: quaternion {int(np.argmin(norms))} has zero norm')
        out["q"] = out["q"] / norms[:, None]
    return out


# ----------------------------------------------------------------------------- builders


def build_scene(title: str, bounds, *, boxes=(), polytopes=(), markers=(), robots=(), status: str = "") -> dict:
    """Assemble a scene in this module's format, converted to plain JSON-friendly values.

    Parameters
    ----------
    title : str
        Shown above the plots.
    bounds : array_like, shape (6,)
        ``[xmin, xmax, ymin, ymax, zmin, zmax]`` (m).
    boxes : sequence of array_like, shape (6,), optional
        Box extents, as :func:`box_extents` or :func:`occupancy_boxes` give them.
    polytopes : sequence of dict, optional
        Meshes from :func:`polytope_mesh`.
    markers : sequence of dict, optional
        From :func:`marker`.
    robots : sequence of dict, optional
        From :func:`robot`.
    status : str, optional
        One line on what happened.

    Returns
    -------
    dict
        Keys ``title, bounds, boxes, polytopes, markers, robots, status``; numpy arrays become
        lists, numpy scalars Python numbers, non-finite floats ``None``.
    """
    return jsonable({"title": title, "bounds": bounds, "boxes": list(boxes), "polytopes": list(polytopes),
                      "markers": list(markers), "robots": list(robots), "status": status})


def box_extents(boxes) -> list:
    """Extents ``[xmin, xmax, ymin, ymax, zmin, zmax]`` of boxes.

    Parameters
    ----------
    boxes : iterable of objects with ``lower`` and ``upper`` (3,)
        Axis-aligned boxes (m), e.g. ``World.boxes()``.

    Returns
    -------
    list of ndarray, each shape (6,)
    """
    return [np.stack([np.asarray(b.lower, float), np.asarray(b.upper, float)], axis=1).ravel() for b in boxes]


def polytope_mesh(vertices, faces=None) -> dict:
    """A convex polytope as vertices and faces.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
        Vertices (m).
    faces : sequence of sequence of int, optional
        Vertex indices around each face; when absent, the triangles of the convex hull.

    Returns
    -------
    dict
        ``{"vertices": (V, 3), "faces": [[i, j, k, ...], ...]}``.
    """
    v = check_array("vertices", vertices, shape=(None, 3))
    if faces is None:
        from scipy.spatial import ConvexHull

        faces = ConvexHull(v).simplices
    return {"vertices": v, "faces": [list(map(int, f)) for f in faces]}


def occupancy_rectangles(occupied) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of a 2-D array with rectangles ``(i0, i1, j0, j1)`` (half-open).

    Runs along the second axis are merged with identical runs of the following rows, so walls
    and shelves come out as one rectangle each.

    Parameters
    ----------
    occupied : array_like of bool, shape (nx, ny)

    Returns
    -------
    list of (int, int, int, int)
        Disjoint rectangles whose union is exactly the True cells.
    """
    occupied = np.asarray(occupied, dtype=bool)
    done, open_ = [], {}
    for i, row in enumerate(np.vstack([occupied, np.zeros((1, occupied.shape[1]), bool)])):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], row.astype(np.int8), [0]])))
        runs = set(zip(edges[::2].tolist(), edges[1::2].tolist()))
        for run in list(open_):
            if run not in runs:
                done.append((open_.pop(run), i, *run))
        for run in runs - set(open_):
            open_[run] = i
    return done


def occupancy_boxes(occupied, origin, resolution: float, height: float) -> list:
    """The occupied cells of a 2-D map as box extents from the floor to ``height``.

    Parameters
    ----------
    occupied : array_like of bool, shape (nx, ny)
        Cell ``(i, j)`` covers ``origin + [i, j] * resolution`` to one cell further.
    origin : array_like, shape (2,)
        World position (m) of the map's lower corner.
    resolution : float
        Cell side (m).
    height : float
        Drawn height of the obstacles (m).

    Returns
    -------
    list of list, each ``[xmin, xmax, ymin, ymax, 0, height]``
        One box per rectangle of :func:`occupancy_rectangles`.
    """
    x0, y0 = (float(c) for c in np.asarray(origin, float)[:2])
    return [[x0 + i0 * resolution, x0 + i1 * resolution, y0 + j0 * resolution, y0 + j1 * resolution, 0.0, height]
            for i0, i1, j0, j1 in occupancy_rectangles(occupied)]


def marker(name: str, position, radius: float = 0.1, robot: int | None = None) -> dict:
    """A marker of the scene (a start, goal or pad).

    Parameters
    ----------
    name : str
        Its label.
    position : array_like, shape (3,)
        World position (m).
    radius : float, optional
        Drawn radius (m).
    robot : int, optional
        Index of the robot whose colour it takes.

    Returns
    -------
    dict
    """
    out = {"name": name, "position": np.asarray(position, float), "radius": float(radius)}
    if robot is not None:
        out["robot"] = int(robot)
    return out


def robot(name: str, arm_length: float, frame: str, *, path=None, planned=None, flown=None, load=None,
          load_radius: float | None = None) -> dict:
    """A robot of the scene with its optional path, planned and flown series.

    Parameters
    ----------
    name : str
        Its label.
    arm_length : float
        Arm length (m) of a quadrotor, half-length of a ground robot's chassis.
    frame : {"+", "x", "ground"}
        How it is drawn.
    path : array_like, shape (P, 3), optional
        Knot or waypoint path (m).
    planned : (t (K,), p (K, 3)), optional
        Planned positions (m) at times (s).
    flown : (t (K,), p (K, 3), q (K, 4)), optional
        Flown positions (m) and quaternions ``[x, y, z, w]`` at times (s).
    load : (t (K,), p (K, 3)), optional
        Flown positions (m) of a load hanging from the robot on a cable, at times (s).
    load_radius : float, optional
        The load's radius (m), with ``load``.

    Returns
    -------
    dict
    """
    out = {"name": name, "arm_length": float(arm_length), "frame": frame}
    if load is not None:
        out["load"] = dict(zip(("t", "p"), load))
        if load_radius is not None:
            out["load_radius"] = float(load_radius)
    if path is not None:
        out["path"] = path
    if planned is not None:
        out["planned"] = dict(zip(("t", "p"), planned))
    if flown is not None:
        out["flown"] = dict(zip(("t", "p", "q"), flown))
    return out


def robot_estimate(robot_dict: dict, t, positions, outlines=(), scale: float = 1.0) -> dict:
    """``robot_dict`` (from :func:`robot`) with a filter's estimated positions and uncertainty outlines.

    Parameters
    ----------
    robot_dict : dict
        The robot.
    t : array_like, shape (K,)
        Times of the estimates (s).
    positions : array_like, shape (K, 3)
        Estimated positions (m).
    outlines : sequence of array_like, shape (M, 3)
        Closed outlines of the position uncertainty (m), e.g. ellipses or ellipsoid sections.
    scale : float, optional
        How many times their true size the outlines are drawn (shown in the legend).

    Returns
    -------
    dict
        A new robot dict with ``estimate``, ``ellipses`` and ``ellipse_scale``.
    """
    return {**robot_dict, "estimate": {"t": t, "p": positions}, "ellipses": list(outlines),
            "ellipse_scale": float(scale)}


def jsonable(value):
    """``value`` with numpy arrays and scalars made plain Python, non-finite floats ``None`` (JSON).

    Parameters
    ----------
    value : object
        Nested dicts, lists and tuples of numbers, arrays and strings.
    """
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "biu" or (value.dtype.kind == "f" and np.isfinite(value).all()):
            return value.tolist()  # already plain Python numbers: no element needs a look
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value

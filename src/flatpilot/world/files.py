"""World files: RotorPy / MEAM620 world JSON and flatpilot's own format (JSON or TOML).

RotorPy format (boxes only)::

    {"bounds": {"extents": [xmin, xmax, ymin, ymax, zmin, zmax]},
     "blocks": [{"extents": [xmin, xmax, ymin, ymax, zmin, zmax], "color": [r, g, b]}, ...]}

flatpilot format (boxes, polytopes, unions, landmarks)::

    {"format": "flatpilot-world", "version": 1, "name": "...",
     "bounds": [xmin, xmax, ymin, ymax, zmin, zmax],
     "obstacles": [{"box": [xmin, xmax, ...]}, {"polytope": {"A": [[...]], "b": [...]}},
                   {"union": [<obstacle>, ...]}],
     "landmarks": {"start": [x, y, z], ...}}

The same flatpilot keys may be written in TOML (``format = "flatpilot-world"``, ``bounds = [...]``,
``[[obstacles]]`` tables); :func:`read_world` reads ``.toml`` files with ``tomllib`` and
:func:`world_from_dict` builds a world from an already parsed table (e.g. part of a scenario).
:func:`read_world` recognizes the format by its keys. Errors raise
:class:`~flatpilot.errors.FileFormatError` naming the file, the line (for JSON syntax errors) and
the JSON location of what was expected. A RotorPy world's ``start`` and ``goal`` (course worlds
carry them) become the world's landmarks of those names; its other planning hints
(``resolution``, ``margin``, ``expected_path_length``, ...) are ignored.

:func:`read_text` and :func:`read_bytes` are the readers every flatpilot file goes through: a
missing file, a folder, an unreadable file or (for text) bytes that are not UTF-8 raise
:class:`~flatpilot.errors.FileFormatError` naming the file and what is wrong.

Examples
--------
>>> import tempfile, pathlib
>>> from flatpilot.world import World, Bounds, Box
>>> world = World(Bounds([0, 0, 0], [5, 5, 3]), [Box([1, 1, 0], [2, 2, 3], color=(1, 0, 0))])
>>> with tempfile.TemporaryDirectory() as folder:
...     write_rotorpy_world(world, pathlib.Path(folder) / "w.json")
...     back = read_world(pathlib.Path(folder) / "w.json")
>>> back.boxes()[0].extents.tolist()
[1.0, 2.0, 1.0, 2.0, 0.0, 3.0]
"""

from __future__ import annotations

import json
import os

import numpy as np

from flatpilot.errors import FileFormatError, FlatpilotError, InvalidInput
from flatpilot.world.shapes import Bounds, Box, Polytope, Union
from flatpilot.world.world import World

__all__ = ["read_world", "world_from_dict", "write_world", "write_rotorpy_world", "read_text", "read_bytes"]

_FORMAT = "flatpilot-world"


def read_bytes(path, what: str = "file") -> bytes:
    """The bytes of the file ``path``, or :class:`FileFormatError` naming it and what is wrong.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is meant to be (e.g. ``"world file"``), for the message.

    Raises
    ------
    FileFormatError
        When ``path`` does not exist, is a folder, or cannot be read.
    """
    if os.path.isdir(path):
        raise FileFormatError(path, f"is a folder, expected a {what}")
    if not os.path.exists(path):
        raise FileFormatError(path, f"no such {what}")
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except OSError as exc:
        raise FileFormatError(path, f"cannot read the {what} ({exc.strerror or exc})") from None


def read_text(path, what: str = "file") -> str:
    """The UTF-8 text of the file ``path`` (see :func:`read_bytes`).

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is meant to be (e.g. ``"scenario file"``), for the message.

    Raises
    ------
    FileFormatError
        As :func:`read_bytes`, or when the bytes are not UTF-8 text (with the line of the first
        bad byte).
    """
    data = read_bytes(path, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise FileFormatError(path, f"not UTF-8 text (byte 0x{data[exc.start]:02x}); expected a {what} saved as UTF-8",
                              line) from None


def read_world(path) -> World:
    """Read a RotorPy JSON, flatpilot JSON or flatpilot TOML (``.toml``) world file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    World

    Raises
    ------
    FileFormatError
        A missing, unreadable or non-UTF-8 file, invalid JSON/TOML (with its line) or a missing /
        malformed key (with its location).
    """
    data = _load_toml(path) if str(path).endswith(".toml") else _load_json(path)
    return world_from_dict(data, source=path)


def world_from_dict(data, source="<data>") -> World:
    """Build a world from parsed RotorPy or flatpilot data (a dict as JSON or TOML give it).

    Parameters
    ----------
    data : dict
        The parsed file (see the module docstring for the keys).
    source : str, optional
        Named in error messages (a file, or the table of a scenario).

    Returns
    -------
    World

    Raises
    ------
    FileFormatError
        Naming ``source`` and the location of the missing or malformed key.
    """
    if not isinstance(data, dict):
        raise FileFormatError(source, "expected a JSON object (a table) at the top level", 1)
    try:
        if data.get("format") == _FORMAT:
            return _flatpilot_world(data)
        if "blocks" in data or isinstance(data.get("bounds"), dict):
            return _rotorpy_world(data)
    except _Expected as exc:
        raise FileFormatError(source, str(exc)) from None
    raise FileFormatError(source, f"expected RotorPy keys 'bounds'/'blocks' or \"format\": \"{_FORMAT}\"")


def _load_json(path):
    text = read_text(path, "world file")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise FileFormatError(path, f"expected valid JSON ({exc.msg})", exc.lineno) from None


def _load_toml(path):
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    text = read_text(path, "world file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None)
        raise FileFormatError(path, f"expected valid TOML ({exc})", line) from None


def write_world(world: World, path) -> None:
    """Write a world in flatpilot's JSON format (any obstacles, landmarks).

    Parameters
    ----------
    world : World
    path : str or Path
    """
    data = {
        "format": _FORMAT, "version": 1, "name": world.name,
        "bounds": world.bounds.extents.tolist(),
        "obstacles": [_obstacle_json(o) for o in world.obstacles],
        "landmarks": {k: v.tolist() for k, v in world.landmarks.items()},
    }
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=1)


def write_rotorpy_world(world: World, path) -> None:
    """Write a 3-D world of boxes in RotorPy's JSON format.

    Parameters
    ----------
    world : World
    path : str or Path

    Raises
    ------
    InvalidInput
        When the world is not 3-D or holds polytopes (RotorPy knows only boxes).
    """
    if world.dim != 3 or world.polytopes():
        raise InvalidInput("write_rotorpy_world: RotorPy worlds are 3-D and made of boxes only")
    blocks = []
    for box in world.boxes():
        block = {"extents": box.extents.tolist()}
        if box.color is not None:
            block["color"] = list(box.color)
        blocks.append(block)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump({"bounds": {"extents": world.bounds.extents.tolist()}, "blocks": blocks}, fh, indent=1)


class _Expected(Exception):
    """A structural problem, phrased as what was expected where."""


def _numbers(value, where, count=None):
    arr = np.asarray(value, dtype=object)
    if arr.ndim != 1 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in arr):
        raise _Expected(f"{where}: expected a list of numbers, got {value!r}")
    if count is not None and arr.size not in count:
        raise _Expected(f"{where}: expected {' or '.join(map(str, count))} numbers, got {arr.size}")
    out = arr.astype(float)
    if not np.all(np.isfinite(out)):
        raise _Expected(f"{where}: expected finite numbers")
    return out


def _build(where, factory, *args):
    try:
        return factory(*args)
    except FlatpilotError as exc:
        raise _Expected(f"{where}: {exc}") from None


#: RotorPy world keys that become landmarks (the other extra keys are planning hints, ignored).
_ROTORPY_POINTS = ("start", "goal")


def _rotorpy_world(data) -> World:
    bounds_obj = data.get("bounds")
    if not isinstance(bounds_obj, dict) or "extents" not in bounds_obj:
        raise _Expected("bounds: expected {\"extents\": [xmin, xmax, ymin, ymax, zmin, zmax]}")
    bounds = _build("bounds.extents", Bounds.from_extents, _numbers(bounds_obj["extents"], "bounds.extents", (6,)))
    blocks = data.get("blocks", [])
    if not isinstance(blocks, list):
        raise _Expected("blocks: expected a list")
    boxes = []
    for i, block in enumerate(blocks):
        where = f"blocks[{i}]"
        if not isinstance(block, dict) or "extents" not in block:
            raise _Expected(f"{where}: expected an object with 'extents'")
        color = tuple(_numbers(block["color"], f"{where}.color", (3, 4))) if "color" in block else None
        boxes.append(_build(where, Box.from_extents, _numbers(block["extents"], f"{where}.extents", (6,)), color))
    landmarks = {k: _numbers(data[k], k, (3,)) for k in _ROTORPY_POINTS if k in data}
    return _build("world", World, bounds, boxes, landmarks)


def _flatpilot_world(data) -> World:
    if data.get("version") != 1:
        raise _Expected(f"version: expected 1, got {data.get('version')!r}")
    bounds = _build("bounds", Bounds.from_extents, _numbers(data.get("bounds"), "bounds", (4, 6)))
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise _Expected("obstacles: expected a list")
    parsed = [_obstacle(o, f"obstacles[{i}]") for i, o in enumerate(obstacles)]
    marks = data.get("landmarks", {})
    if not isinstance(marks, dict):
        raise _Expected("landmarks: expected an object of name: [x, y(, z)]")
    landmarks = {k: _numbers(v, f"landmarks.{k}", (bounds.dim,)) for k, v in marks.items()}
    return _build("world", World, bounds, parsed, landmarks, str(data.get("name", "")))


def _obstacle(obj, where):
    if not isinstance(obj, dict) or len(obj) != 1 or next(iter(obj)) not in ("box", "polytope", "union"):
        raise _Expected(f"{where}: expected one of {{\"box\": ...}}, {{\"polytope\": ...}}, {{\"union\": [...]}}")
    kind, value = next(iter(obj.items()))
    if kind == "box":
        return _build(where, Box.from_extents, _numbers(value, f"{where}.box", (4, 6)))
    if kind == "polytope":
        if not isinstance(value, dict) or set(value) != {"A", "b"} or not isinstance(value["A"], list):
            raise _Expected(f"{where}.polytope: expected {{\"A\": [[...], ...], \"b\": [...]}}")
        rows = [_numbers(r, f"{where}.polytope.A[{j}]") for j, r in enumerate(value["A"])]
        if not rows or len({r.size for r in rows}) != 1:
            raise _Expected(f"{where}.polytope.A: expected rows of equal length")
        return _build(where, Polytope, np.array(rows), _numbers(value["b"], f"{where}.polytope.b", (len(rows),)))
    if not isinstance(value, list):
        raise _Expected(f"{where}.union: expected a list of obstacles")
    return _build(where, Union, tuple(_obstacle(p, f"{where}.union[{j}]") for j, p in enumerate(value)))


def _obstacle_json(obs):
    if isinstance(obs, Box):
        return {"box": obs.extents.tolist()}
    if isinstance(obs, Polytope):
        return {"polytope": {"A": obs.A.tolist(), "b": obs.b.tolist()}}
    return {"union": [_obstacle_json(p) for p in obs.parts]}

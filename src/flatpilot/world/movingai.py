"""Readers for N. Sturtevant's MovingAI grid benchmarks: ``.map``/``.scen`` and ``.3dmap``/``.3dscen``.

- ``.map``: ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W characters.
  ``.``, ``G``, ``S`` are passable; ``@``, ``O``, ``T`` and ``W`` (water) are blocked here.
  The grid is indexed ``(x, y)``: x the column, y the row, (0, 0) the upper-left corner.
- ``.scen``: ``version 1`` (tab-separated) or ``version 1.0`` (spaces) then rows
  ``bucket map width height start_x start_y goal_x goal_y optimal_length``. Lengths assume
  8-connected moves (1 and sqrt 2) without corner cutting.
- ``.3dmap``: ``voxel X Y Z`` then one occupied voxel ``x y z`` a line.
- ``.3dscen``: ``version 1``, the map name, then ``sx sy sz gx gy gz cost ratio``. Costs assume
  26-connected moves (1, sqrt 2, sqrt 3), legal only when every voxel of the move's bounding box
  is free.

Malformed files raise :class:`~flatpilot.errors.FileFormatError` with the file, the line and what
was expected.

Examples
--------
>>> import tempfile, pathlib
>>> with tempfile.TemporaryDirectory() as folder:
...     path = pathlib.Path(folder) / "tiny.map"
...     _ = path.write_text("type octile\\nheight 2\\nwidth 3\\nmap\\n..@\\n...\\n")
...     grid = read_map(path)
>>> grid.shape, bool(grid.occupied[2, 0])
((3, 2), True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import FileFormatError
from flatpilot.world.grid import OccupancyGrid

__all__ = ["BenchmarkQueries", "read_map", "read_scen", "read_3dmap", "read_3dscen"]

_PASSABLE = frozenset(".GS")
_BLOCKED = frozenset("@OTW")
_PASSABLE_CODES = np.frombuffer(b".GS", np.uint8)


@dataclass(frozen=True, eq=False)
class BenchmarkQueries:
    """Benchmark queries of one scenario file.

    Attributes
    ----------
    start, goal : ndarray of int, shape (N, d)
        Cell indices ``(x, y(, z))``.
    optimal : ndarray, shape (N,)
        Optimal path cost as printed in the file (cells).
    tolerance : ndarray, shape (N,)
        How far a correct cost may differ from the printed one: one unit of the last printed
        digit (the 3-D files truncate rather than round) plus ``1e-9`` times the cost (the
        files' own floating-point sums).
    bucket : ndarray of int, shape (N,)
        The file's bucket column (2-D); the row number for 3-D files.
    map_name : str
    """

    start: np.ndarray
    goal: np.ndarray
    optimal: np.ndarray
    tolerance: np.ndarray
    bucket: np.ndarray
    map_name: str

    def __len__(self) -> int:
        return len(self.optimal)


def _lines(path):
    try:
        with open(path, encoding="ascii", errors="strict") as fh:
            return fh.read().splitlines()
    except UnicodeDecodeError as exc:
        raise FileFormatError(path, f"expected ASCII text ({exc.reason})") from None


def _header_int(path, lines, index, key) -> int:
    if index >= len(lines):
        raise FileFormatError(path, f"expected '{key} <integer>', file ended", index + 1)
    words = lines[index].split()
    if len(words) != 2 or words[0] != key or not words[1].isdigit() or int(words[1]) < 1:
        raise FileFormatError(path, f"expected '{key} <positive integer>', got {lines[index]!r}", index + 1)
    return int(words[1])


def read_map(path) -> OccupancyGrid:
    """Read a MovingAI 2-D ``.map`` file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    OccupancyGrid
        Shape ``(width, height)``, resolution 1, origin 0; indexed ``(x, y)``.

    Raises
    ------
    FileFormatError
        On a bad header, a wrong row count or length, or an unknown terrain character.
    """
    lines = _lines(path)
    if not lines or lines[0].split() != ["type", "octile"]:
        raise FileFormatError(path, f"expected 'type octile', got {lines[0] if lines else 'an empty file'!r}", 1)
    height = _header_int(path, lines, 1, "height")
    width = _header_int(path, lines, 2, "width")
    if len(lines) < 4 or lines[3].strip() != "map":
        raise FileFormatError(path, "expected 'map'", 4)
    rows = lines[4:]
    while rows and not rows[-1].strip():
        rows.pop()
    if len(rows) != height:
        raise FileFormatError(path, f"expected {height} map rows, found {len(rows)}", 4 + min(len(rows), height) + 1)
    occupied = np.empty((width, height), bool)
    for y, row in enumerate(rows):
        line = 5 + y
        if len(row) != width:
            raise FileFormatError(path, f"expected a row of {width} characters, got {len(row)}", line)
        unknown = set(row) - _PASSABLE - _BLOCKED
        if unknown:
            raise FileFormatError(path, f"expected terrain characters from '.GS@OTW', got {sorted(unknown)}", line)
        occupied[:, y] = ~np.isin(np.frombuffer(row.encode(), np.uint8), _PASSABLE_CODES)
    return OccupancyGrid(occupied)


def read_scen(path) -> BenchmarkQueries:
    """Read a MovingAI 2-D ``.scen`` file (``version 1`` or ``version 1.0``).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    BenchmarkQueries
        ``start``/``goal`` (N, 2) as ``(x, y)``; ``optimal`` (N,) lengths.
    """
    lines = _lines(path)
    if not lines or lines[0].split() not in (["version", "1"], ["version", "1.0"]):
        raise FileFormatError(path, "expected 'version 1' or 'version 1.0'", 1)
    rows, map_name = [], ""
    for number, text in enumerate(lines[1:], start=2):
        words = text.split()
        if not words:
            continue
        if len(words) != 9:
            raise FileFormatError(path, f"expected 9 fields (bucket map width height sx sy gx gy length), got {len(words)}", number)
        try:
            ints = [int(w) for w in (words[0], *words[2:8])]
            length = float(words[8])
        except ValueError:
            raise FileFormatError(path, "expected integers for bucket, size and coordinates and a number for the length", number) from None
        map_name = words[1]
        rows.append((*ints, length, _half_last_digit(words[8])))
    data = np.array(rows, dtype=float).reshape(-1, 9)
    return BenchmarkQueries(
        start=data[:, 3:5].astype(np.int64), goal=data[:, 5:7].astype(np.int64),
        optimal=data[:, 7], tolerance=data[:, 8] + 1e-9 * data[:, 7], bucket=data[:, 0].astype(np.int64), map_name=map_name,
    )


def read_3dmap(path) -> OccupancyGrid:
    """Read a MovingAI ``.3dmap`` voxel file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    OccupancyGrid
        Shape ``(X, Y, Z)``, resolution 1, origin 0; indexed ``(x, y, z)``.
    """
    lines = _lines(path)
    words = lines[0].split() if lines else []
    if len(words) != 4 or words[0] != "voxel" or not all(w.isdigit() and int(w) > 0 for w in words[1:]):
        raise FileFormatError(path, "expected 'voxel X Y Z' with positive integers", 1)
    shape = tuple(int(w) for w in words[1:])
    try:
        voxels = np.loadtxt(lines[1:], dtype=np.int64, ndmin=2) if len(lines) > 1 else np.zeros((0, 3), np.int64)
    except ValueError:
        raise FileFormatError(path, "expected 'x y z' integer triples", _first_bad_triple(lines)) from None
    if voxels.size and voxels.shape[1] != 3:
        raise FileFormatError(path, "expected 'x y z' integer triples", _first_bad_triple(lines))
    outside = np.flatnonzero(np.any((voxels < 0) | (voxels >= np.array(shape)), axis=1)) if voxels.size else []
    if len(outside):
        raise FileFormatError(path, f"expected voxels inside {shape}, got {voxels[outside[0]].tolist()}", _data_line(lines, outside[0]))
    occupied = np.zeros(shape, bool)
    if voxels.size:
        occupied[tuple(voxels.T)] = True
    return OccupancyGrid(occupied)


def read_3dscen(path) -> BenchmarkQueries:
    """Read a MovingAI ``.3dscen`` file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    BenchmarkQueries
        ``start``/``goal`` (N, 3) as ``(x, y, z)``; ``optimal`` (N,) costs; ``bucket`` the row.
    """
    lines = _lines(path)
    if not lines or lines[0].split() != ["version", "1"]:
        raise FileFormatError(path, "expected 'version 1'", 1)
    if len(lines) < 2 or len(lines[1].split()) != 1:
        raise FileFormatError(path, "expected the map name", 2)
    rows = []
    for number, text in enumerate(lines[2:], start=3):
        words = text.split()
        if not words:
            continue
        if len(words) != 8:
            raise FileFormatError(path, f"expected 8 fields (sx sy sz gx gy gz cost ratio), got {len(words)}", number)
        try:
            rows.append((*(int(w) for w in words[:6]), float(words[6]), _half_last_digit(words[6])))
        except ValueError:
            raise FileFormatError(path, "expected six integers then the cost", number) from None
    data = np.array(rows, dtype=float).reshape(-1, 8)
    return BenchmarkQueries(
        start=data[:, 0:3].astype(np.int64), goal=data[:, 3:6].astype(np.int64), optimal=data[:, 6],
        tolerance=data[:, 7] + 1e-9 * data[:, 6], bucket=np.arange(len(data)), map_name=lines[1].strip(),
    )


def _half_last_digit(text: str) -> float:
    decimals = len(text.split(".")[1]) if "." in text else 0
    return 10.0 ** (-decimals)


def _data_line(lines, row: int) -> int:
    seen = -1
    for number, text in enumerate(lines[1:], start=2):
        if text.strip():
            seen += 1
            if seen == row:
                return number
    return len(lines)


def _first_bad_triple(lines) -> int:
    for number, text in enumerate(lines[1:], start=2):
        words = text.split()
        if words and (len(words) != 3 or not all(w.lstrip("-").isdigit() for w in words)):
            return number
    return len(lines)

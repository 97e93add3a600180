"""A memory bound: estimate what a scenario's grids and flight history need, refuse above a limit.

The limit is half of the physical memory unless the environment variable
``FLATPILOT_MEMORY_LIMIT`` (or the command line's ``--memory-limit``) says otherwise, as bytes or
with a unit (``512MB``, ``8GiB``). An estimate above it raises
:class:`~flatpilot.errors.InvalidInput` with the estimate, the limit, the scenario key that drives
it and the knob that raises the limit, before the memory is allocated.

Examples
--------
>>> parse_memory_size("1.5GiB")
1610612736
>>> parse_memory_size("200 MB")
200000000
>>> check_memory("the flight history", 10 * 2**30, "[simulation] dt", limit=2**30)
Traceback (most recent call last):
...
flatpilot.errors.InvalidInput: [simulation] dt: the flight history needs about 10.0 GiB, above the memory limit of 1.0 GiB; raise [simulation] dt, or the limit with --memory-limit / FLATPILOT_MEMORY_LIMIT
"""

from __future__ import annotations

import os
import re

import numpy as np

from flatpilot.errors import InvalidInput

__all__ = ["LIMIT_VARIABLE", "DEFAULT_FRACTION", "HISTORY_BYTES_PER_STEP", "GRID_BYTES_PER_CELL",
           "parse_memory_size", "memory_limit", "physical_memory", "check_memory", "grid_bytes", "history_bytes"]

#: The environment variable that overrides the limit.
LIMIT_VARIABLE = "FLATPILOT_MEMORY_LIMIT"
#: Share of the physical memory allowed by default.
DEFAULT_FRACTION = 0.5
#: Bytes per simulated step: state, commands, thrusts, the reference (18), disturbances and noise
#: as float64, and the metrics' working copies; the peak measured (tracemalloc, one quadrotor,
#: simulate + metrics) is about 500 B per step, rounded up for the report's copies.
HISTORY_BYTES_PER_STEP = 8 * 75
#: Bytes per grid cell of a search: occupancy, move masks, cost, parent, queue; the peak measured
#: (tracemalloc, A* over a 3-D room of 0.24 M and 1.9 M cells) is 32-34 B per cell.
GRID_BYTES_PER_CELL = 40

_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12,
          "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


def parse_memory_size(text) -> int:
    """Bytes of a size written as a number with an optional unit (B, kB, MB, GB, KiB, MiB, GiB, ...).

    Parameters
    ----------
    text : str or int

    Raises
    ------
    ValueError
        When the text is not a positive size.
    """
    match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*", str(text))
    if not match or match.group(2).lower() not in _UNITS:
        raise ValueError(f"expected a memory size such as 8GiB or 512MB, got {text!r}")
    size = int(float(match.group(1)) * _UNITS[match.group(2).lower()])
    if size <= 0:
        raise ValueError(f"expected a positive memory size, got {text!r}")
    return size


def physical_memory() -> int | None:
    """Bytes of physical memory, or None when the system does not say."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return None


def memory_limit() -> int | None:
    """The limit in bytes (see the module docstring); None when no limit can be known.

    Raises
    ------
    InvalidInput
        When ``FLATPILOT_MEMORY_LIMIT`` is set but not a size.
    """
    text = os.environ.get(LIMIT_VARIABLE)
    if text:
        try:
            return parse_memory_size(text)
        except ValueError as exc:
            raise InvalidInput(f"{LIMIT_VARIABLE}: {exc}") from None
    total = physical_memory()
    return None if total is None else int(DEFAULT_FRACTION * total)


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.1f} GiB"


def check_memory(what: str, nbytes: float, key: str, *, limit: int | None = None) -> None:
    """Refuse an allocation estimated at ``nbytes`` above the limit.

    Parameters
    ----------
    what : str
        What needs the memory (e.g. ``"the flight history"``).
    nbytes : float
        The estimate.
    key : str
        The scenario key to change (named in the message).
    limit : int, optional
        Bytes; default :func:`memory_limit`.

    Raises
    ------
    InvalidInput
        When the estimate exceeds the limit.
    """
    limit = memory_limit() if limit is None else limit
    if limit is not None and nbytes > limit:
        raise InvalidInput(f"{key}: {what} needs about {_gib(nbytes)}, above the memory limit of {_gib(limit)}; "
                           f"raise {key}, or the limit with --memory-limit / {LIMIT_VARIABLE}")


def history_bytes(duration: float, dt: float) -> float:
    """Estimated bytes of a simulation of ``duration`` s at step ``dt`` s.

    Parameters
    ----------
    duration : float
    dt : float
    """
    return (duration / dt + 1) * HISTORY_BYTES_PER_STEP


def grid_bytes(size, resolution: float) -> float:
    """Estimated bytes of a search grid over a box of edge lengths ``size`` (m) at ``resolution`` m.

    Parameters
    ----------
    size : array_like
        Edge lengths of the world's bounds (m).
    resolution : float
    """
    cells = np.prod(np.ceil(np.asarray(size, dtype=float) / resolution), dtype=float)
    return float(cells) * GRID_BYTES_PER_CELL

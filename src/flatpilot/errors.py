"""One exception hierarchy for flatpilot, and the one helper that validates array arguments.

Every exception subclasses both :class:`FlatpilotError` and the built-in exception whose meaning
it carries, so ``except ValueError`` keeps working for callers that do not know flatpilot.

Examples
--------
>>> import numpy as np
>>> from flatpilot.errors import check_array, InvalidInput
>>> check_array("position", [1.0, 2.0, 3.0], shape=(3,)).shape
(3,)
>>> try:
...     check_array("position", [1.0, float("nan"), 3.0], shape=(3,))
... except InvalidInput as err:
...     print(err)
position: must be finite (found 1 non-finite value)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "FlatpilotError",
    "InvalidInput",
    "InfeasibleProblem",
    "FileFormatError",
    "SolverError",
    "MissingDependency",
    "check_array",
    "check_positive",
]


class FlatpilotError(Exception):
    """Base class of every error flatpilot raises on purpose."""


class InvalidInput(FlatpilotError, ValueError):
    """An argument, scenario key or parameter is wrong (shape, value, type, unknown name)."""


class InfeasibleProblem(FlatpilotError, RuntimeError):
    """The problem is well-formed but has no solution (no path, limits cannot be met)."""


class FileFormatError(FlatpilotError, ValueError):
    """A file could not be read: carries the file, the line (1-based, when known) and what was expected."""

    def __init__(self, path, message: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        self.reason = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class SolverError(FlatpilotError, RuntimeError):
    """A numerical solver failed for a reason other than infeasibility."""


class MissingDependency(FlatpilotError, ImportError):
    """An optional dependency is needed; the message names the extra that installs it."""


def check_array(
    name: str,
    value,
    shape: Sequence[int | None] | None = None,
    *,
    dtype=float,
    finite: bool = True,
    ndim: int | None = None,
) -> np.ndarray:
    """Convert ``value`` to an array and validate it, naming the argument on failure.

    Parameters
    ----------
    name : str
        The argument's name, used in the error message.
    value : array_like
        What the caller passed.
    shape : sequence of int or None, optional
        Expected shape; ``None`` entries match any length. ``-1`` is not special.
    dtype : numpy dtype, optional
        Target dtype (default float64). Values that cannot be converted raise.
    finite : bool, optional
        Require every element finite (default True).
    ndim : int, optional
        Expected number of dimensions, when ``shape`` is not given.

    Returns
    -------
    numpy.ndarray
        A contiguous array of ``dtype`` (a copy only when needed).

    Raises
    ------
    InvalidInput
        On wrong type, number of dimensions, shape, or non-finite values.
    """
    try:
        arr = np.asarray(value, dtype=dtype)
        if not arr.flags.c_contiguous:
            arr = np.ascontiguousarray(arr)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name}: expected an array of {np.dtype(dtype).name}, got {type(value).__name__} ({exc})") from None
    if shape is not None:
        shape = tuple(shape)
        ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape))
        if not ok:
            want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
            raise InvalidInput(f"{name}: expected shape {want}, got {arr.shape}")
    elif ndim is not None and arr.ndim != ndim:
        raise InvalidInput(f"{name}: expected {ndim}-D array, got shape {arr.shape}")
    if finite and np.issubdtype(arr.dtype, np.floating):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        if bad:
            raise InvalidInput(f"{name}: must be finite (found {bad} non-finite value{'s' if bad > 1 else ''})")
    return arr


def check_positive(name: str, value, *, allow_zero: bool = False) -> float:
    """Validate a finite positive scalar (or non-negative with ``allow_zero``) and return it as float.

    Parameters
    ----------
    name : str
        Argument name used in the message.
    value : object
        The value to check.
    allow_zero : bool, optional
        Accept 0 as well.

    Raises
    ------
    InvalidInput
        When ``value`` is not a real number, not finite, or not positive.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name}: expected a number, got {value!r}") from None
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise InvalidInput(f"{name}: must be finite and {kind}, got {value!r}")
    return x

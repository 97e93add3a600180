"""Crazyflie / Crazyswarm piecewise-polynomial CSV: write a trajectory, read one back.

The format of Crazyswarm's ``uav_trajectory`` (and the Crazyflie's high-level commander): a header
row, then one row per piece: ``duration`` (s) followed by 8 coefficients each of x, y, z (m) and
yaw (rad), ascending powers of the local time ``t - t_piece`` (7th-order polynomials). Position
and yaw pieces are merged on the union of their breakpoints; each piece is re-expanded exactly
around its own start, so any trajectory of degree at most 7 exports without approximation.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_snap_trajectory
>>> from flatpilot.trajectory.export import to_crazyflie_csv, from_crazyflie_csv
>>> traj = min_snap_trajectory([[0, 0, 0], [1, 0, 1], [2, 1, 1]], [1.0, 2.0], yaw=0.5)
>>> text = to_crazyflie_csv(traj)
>>> text.splitlines()[0].split(",")[:3]
['Duration', 'x^0', 'x^1']
>>> back = from_crazyflie_csv(text)
>>> t = np.linspace(0, 3, 7)
>>> bool(np.allclose(back.flat_outputs(t), traj.flat_outputs(t), atol=1e-9))
True
"""

from __future__ import annotations

import io
from math import factorial
from pathlib import Path

import numpy as np

from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.reference import Trajectory

__all__ = ["to_crazyflie_csv", "from_crazyflie_csv", "CRAZYFLIE_DEGREE"]

#: Degree of the Crazyflie's polynomial pieces.
CRAZYFLIE_DEGREE = 7


def _header() -> str:
    return ",".join(["Duration"] + [f"{a}^{k}" for a in ("x", "y", "z", "yaw") for k in range(CRAZYFLIE_DEGREE + 1)])


def to_crazyflie_csv(trajectory: Trajectory, path=None) -> str:
    """The trajectory as Crazyswarm CSV text; also written to ``path`` when given.

    Parameters
    ----------
    trajectory : Trajectory
        Position and yaw of degree at most 7.
    path : str or path-like, optional

    Returns
    -------
    str
        Header plus one row of 33 numbers per piece.

    Raises
    ------
    InvalidInput
        When a polynomial has degree above 7.
    """
    if not isinstance(trajectory, Trajectory):
        raise InvalidInput(f"trajectory: expected a Trajectory, got {type(trajectory).__name__}")
    parts = [trajectory.position] + ([trajectory.yaw] if isinstance(trajectory.yaw, PiecewisePolynomial) else [])
    for p in parts:
        if p.degree > CRAZYFLIE_DEGREE:
            raise InvalidInput(f"trajectory: degree {p.degree} exceeds the Crazyflie's {CRAZYFLIE_DEGREE}")
    breaks = np.unique(np.concatenate([p.breakpoints for p in parts]))
    span = max(1.0, trajectory.duration)
    breaks = breaks[np.concatenate([[True], np.diff(breaks) > 1e-12 * span])]
    starts, T = breaks[:-1], np.diff(breaks)
    rows = np.zeros((T.size, 1 + 4 * (CRAZYFLIE_DEGREE + 1)))
    rows[:, 0] = T
    mid = starts + 0.5 * T
    for k in range(CRAZYFLIE_DEGREE + 1):
        col = 1 + k + np.arange(4) * (CRAZYFLIE_DEGREE + 1)
        rows[:, col[:3]] = _taylor(trajectory.position, starts, mid, k)
        if isinstance(trajectory.yaw, PiecewisePolynomial):
            rows[:, col[3]] = _taylor(trajectory.yaw, starts, mid, k)[:, 0]
        elif k == 0:
            rows[:, col[3]] = trajectory.yaw
    buf = io.StringIO()
    np.savetxt(buf, rows, delimiter=",", header=_header(), comments="", fmt="%.17g")
    text = buf.getvalue()
    if path is not None:
        Path(path).write_text(text)
    return text


def _taylor(pp: PiecewisePolynomial, starts, mid, k):
    """``p^(k)(start) / k!`` taken on the piece that contains ``mid``: shape (P, dim)."""
    seg, _ = pp.locate(mid)
    s0 = (starts - pp.breakpoints[seg]) / pp.durations[seg]
    return pp.evaluate_segments(seg, s0, k) / factorial(k)


def from_crazyflie_csv(source) -> Trajectory:
    """Read Crazyswarm CSV into a :class:`Trajectory`.

    Reads the files as Crazyswarm's own tools write them: an optional header row, rows that may
    end with a trailing comma, blank lines, ``\\r\\n`` line ends, spaces around the numbers.

    Parameters
    ----------
    source : str or path-like
        CSV text (a string holding a line break) or the path of a CSV file.

    Returns
    -------
    Trajectory
        Position and yaw on the file's pieces (degree 7).

    Raises
    ------
    FileFormatError
        When the file is missing, a folder or not UTF-8, a row does not hold 33 finite numbers,
        or a duration is not positive (with the line).
    """
    from flatpilot.world.files import read_text

    is_text = isinstance(source, str) and "\n" in source
    text = source if is_text else read_text(source, "Crazyswarm trajectory CSV")
    name = "<csv text>" if is_text else str(source)
    width = 1 + 4 * (CRAZYFLIE_DEGREE + 1)
    rows = []
    for line_no, line in enumerate(text.splitlines(), start=1):
        fields = [f.strip() for f in line.split(",")]
        while fields and not fields[-1]:
            fields.pop()
        if not fields:
            continue
        try:
            vals = [float(v) for v in fields]
        except ValueError:
            if not rows and fields[0].lower() == "duration":
                continue  # the header row
            raise FileFormatError(name, "expected comma-separated numbers", line_no) from None
        if len(vals) != width or not np.all(np.isfinite(vals)) or not vals[0] > 0:
            raise FileFormatError(name, f"expected {width} finite numbers with a positive duration first, "
                                        f"got {len(vals)}", line_no)
        rows.append(vals)
    if not rows:
        raise FileFormatError(name, "no polynomial pieces")
    data = np.array(rows)
    T = data[:, 0]
    local = data[:, 1:].reshape(-1, 4, CRAZYFLIE_DEGREE + 1).transpose(0, 2, 1)    # (P, 8, 4)
    c = local * T[:, None, None] ** np.arange(CRAZYFLIE_DEGREE + 1)[None, :, None]
    return Trajectory(PiecewisePolynomial(T, c[:, :, :3]), PiecewisePolynomial(T, c[:, :, 3:]))

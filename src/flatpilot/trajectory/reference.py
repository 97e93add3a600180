"""The trajectory object: a position spline and a yaw profile behind the reference protocol.

``flat_outputs(t)`` returns ``(K, 18)`` rows laid out as :mod:`flatpilot.vehicles.layout`:
``[x, x_dot, x_ddot, x_dddot, x_ddddot (3 each), yaw, yaw_dot, yaw_ddot]`` (m, m/s, ..., rad,
rad/s, rad/s^2). Before the start the start state is held, after ``duration`` the end state:
the position (and yaw) of that end with every derivative zero. ``update(t)`` gives the same as
a RotorPy-style ``flat_output`` dictionary.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_snap_trajectory
>>> traj = min_snap_trajectory([[0, 0, 1], [1, 0, 1], [1, 1, 1.5]], [1.0, 1.0], yaw="facing")
>>> traj.flat_outputs(np.array([0.0, 1.0, 5.0])).shape
(3, 18)
>>> out = traj.update(3.0)                  # after the end: the end state, held
>>> out["x"].round(12).tolist(), float(out["x_dot"].max())
([1.0, 1.0, 1.5], 0.0)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from flatpilot.errors import FileFormatError, InvalidInput, check_array
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.spline import min_derivative
from flatpilot.trajectory.yaw import facing_yaw, yaw_through
from flatpilot.vehicles.layout import FLAT_DIM, FLAT_FIELDS

__all__ = ["Trajectory", "min_snap_trajectory", "FORMAT"]

#: The ``format`` tag of saved trajectory files.
FORMAT = "flatpilot.trajectory"


class Trajectory:
    """A quadrotor reference: position (3 outputs) and yaw (a profile or a constant).

    Parameters
    ----------
    position : PiecewisePolynomial
        Position (m), three outputs.
    yaw : PiecewisePolynomial or float, optional
        Yaw profile (rad, one output, spanning the same time interval) or a constant heading.
    derivatives : int, optional
        The highest position derivative the trajectory provides (0..4), inferred from the
        spline's continuity when not given. Give it for a trajectory whose higher derivatives are
        exact within each segment but jump at the knots by design, as a time-optimal
        trajectory's acceleration jumps with the held rotor thrusts
        (:func:`flatpilot.optimal.shooting_trajectory`).
    """

    def __init__(self, position: PiecewisePolynomial, yaw=0.0, *, derivatives: int | None = None):
        if not isinstance(position, PiecewisePolynomial) or position.dim != 3:
            raise InvalidInput("position: expected a PiecewisePolynomial with 3 outputs (x, y, z)")
        if isinstance(yaw, PiecewisePolynomial):
            if yaw.dim != 1:
                raise InvalidInput(f"yaw: expected one output, got {yaw.dim}")
            span = max(1.0, position.duration)
            if abs(yaw.t0 - position.t0) > 1e-9 * span or abs(yaw.duration - position.duration) > 1e-9 * span:
                raise InvalidInput("yaw: must span the same time interval as position")
        else:
            yaw = float(check_array("yaw", yaw, shape=()))
        if derivatives is not None and (not isinstance(derivatives, (int, np.integer)) or not 0 <= derivatives <= 4):
            raise InvalidInput(f"derivatives: expected an integer in 0..4, got {derivatives!r}")
        self.position = position
        self.yaw = yaw
        self._declared = None if derivatives is None else int(derivatives)
        self._derivatives = self._declared

    # ---- reference protocol ----------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Duration (s)."""
        return self.position.duration

    @property
    def t0(self) -> float:
        """Start time (s)."""
        return self.position.t0

    @property
    def durations(self) -> np.ndarray:
        """Position segment durations (s), shape (N,)."""
        return self.position.durations

    @property
    def breakpoints(self) -> np.ndarray:
        """Knot times of the position spline (s), shape (N + 1,)."""
        return self.position.breakpoints

    @property
    def derivatives(self) -> int:
        """Highest position derivative (0..4) the trajectory provides continuously (reference protocol).

        4 for minimum-snap and minimum-jerk splines; 2 for cubic splines (jerk jumps at knots).
        """
        if self._derivatives is None:
            self._derivatives = max(0, min(4, self.position.continuity()))
        return self._derivatives

    @property
    def cost(self) -> float | None:
        """Optimal cost of the position spline (sum over x, y, z), or None if unknown."""
        return self.position.cost

    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        """Position derivative ``derivative`` at times ``t`` ``(K,)``, held outside; shape (K, 3)."""
        t = np.atleast_1d(check_array("t", t))
        out = self.position.evaluate(t, derivative)
        if derivative > 0:
            out[self._outside(t)] = 0.0
        return out

    def yaw_outputs(self, t) -> np.ndarray:
        """``[yaw, yaw_dot, yaw_ddot]`` at times ``t`` ``(K,)``; shape (K, 3), rad, rad/s, rad/s^2."""
        t = np.atleast_1d(check_array("t", t))
        return self._yaw_rows(t, self._outside(t))

    def _yaw_rows(self, t, outside):
        out = np.zeros((t.size, 3))
        if isinstance(self.yaw, PiecewisePolynomial):
            out[:] = self.yaw.derivatives_at(t, 3)[:, :, 0].T
            out[outside, 1:] = 0.0
        else:
            out[:, 0] = self.yaw
        return out

    def flat_outputs(self, t) -> np.ndarray:
        """Flat outputs at times ``t`` ``(K,)`` (s): shape (K, 18), layout of the module docstring."""
        t = np.atleast_1d(check_array("t", t))
        if t.ndim != 1:
            raise InvalidInput(f"t: expected shape (K,), got {t.shape}")
        outside = self._outside(t)
        out = np.empty((t.size, FLAT_DIM))
        out[:, :15] = np.moveaxis(self.position.derivatives_at(t, 5), 0, 1).reshape(t.size, 15)
        out[outside, 3:15] = 0.0
        out[:, 15:18] = self._yaw_rows(t, outside)
        return out

    def update(self, t: float) -> dict:
        """RotorPy-style flat output at one time ``t`` (s): keys x, x_dot, ..., yaw_ddot."""
        row = self.flat_outputs(np.array([float(t)]))[0]
        return {k: (row[s].copy() if isinstance(s, slice) else float(row[s])) for k, s in FLAT_FIELDS.items()}

    def _outside(self, t):
        return (t < self.position.breakpoints[0]) | (t > self.position.breakpoints[-1])

    # ---- transforms and files ----------------------------------------------------------------
    def scaled(self, factor: float) -> "Trajectory":
        """The same path ``factor`` times slower (every duration times ``factor``)."""
        yaw = self.yaw.scaled(factor) if isinstance(self.yaw, PiecewisePolynomial) else self.yaw
        return Trajectory(self.position.scaled(factor), yaw, derivatives=self._declared)

    def to_dict(self) -> dict:
        """JSON-friendly dictionary with a ``format`` tag (see :meth:`from_dict`)."""
        yaw = self.yaw.to_dict() if isinstance(self.yaw, PiecewisePolynomial) else self.yaw
        out = {"format": FORMAT, "version": 1, "position": self.position.to_dict(), "yaw": yaw}
        if self._declared is not None:
            out["derivatives"] = self._declared
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "Trajectory":
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise InvalidInput(f"trajectory: expected a dictionary with format {FORMAT!r}")
        yaw = data.get("yaw", 0.0)
        yaw = PiecewisePolynomial.from_dict(yaw) if isinstance(yaw, dict) else yaw
        return cls(PiecewisePolynomial.from_dict(data["position"]), yaw, derivatives=data.get("derivatives"))

    def save(self, path) -> None:
        """Write the trajectory as JSON to ``path`` (exact round trip through :meth:`load`)."""
        Path(path).write_text(json.dumps(self.to_dict()))

    @classmethod
    def load(cls, path) -> "Trajectory":
        """Read a trajectory written by :meth:`save`.

        Raises
        ------
        FileFormatError
            When the file is not JSON or not a flatpilot trajectory.
        """
        try:
            data = json.loads(Path(path).read_text())
        except OSError as exc:
            raise InvalidInput(f"{path}: cannot read ({exc.strerror})") from None
        except json.JSONDecodeError as exc:
            raise FileFormatError(path, f"invalid JSON ({exc.msg})", exc.lineno) from None
        try:
            return cls.from_dict(data)
        except InvalidInput as exc:
            raise FileFormatError(path, str(exc)) from None

    def __repr__(self) -> str:
        yaw = "profile" if isinstance(self.yaw, PiecewisePolynomial) else f"{self.yaw:.6g}"
        return f"Trajectory(segments={self.position.n_segments}, duration={self.duration:.6g}, yaw={yaw})"


def min_snap_trajectory(waypoints, durations=None, *, times=None, yaw=0.0, order: int = 4,
                        yaw_order: int = 3, start="rest", end="rest", fixed=None,
                        solver: str = "banded") -> Trajectory:
    """Minimum-snap (or any ``order``) trajectory through 3-D waypoints, with a yaw mode.

    Parameters
    ----------
    waypoints : array_like, shape (M, 3) or (M, 4)
        Positions (m), ``M >= 2``; a fourth column gives the headings (rad) at the waypoints,
        as ``yaw`` would.
    durations : array_like, shape (M - 1,), optional
        Segment durations (s); or give ``times`` (M,).
    times : array_like, shape (M,), optional
        Knot times (s), instead of ``durations``.
    yaw : float, "facing" or array_like of shape (M,), optional
        Constant heading (rad, default 0), face the direction of travel, or headings at the
        waypoints (unwrapped and fitted).
    order, yaw_order : int, optional
        Minimum-derivative orders of position (default 4, snap) and yaw (default 3, jerk).
    start, end, fixed, solver
        As :func:`flatpilot.trajectory.min_derivative`.

    Returns
    -------
    Trajectory
    """
    W = check_array("waypoints", waypoints, ndim=2)
    if W.shape[1] == 4:
        if not (isinstance(yaw, (int, float)) and yaw == 0.0):
            raise InvalidInput("yaw: give headings either as the fourth waypoint column or as yaw, not both")
        W, yaw = W[:, :3], W[:, 3]
    if W.shape[1] != 3:
        raise InvalidInput(f"waypoints: expected shape (M, 3) or (M, 4), got {W.shape}")
    pos = min_derivative(W, durations, times=times, order=order, start=start, end=end, fixed=fixed,
                         solver=solver)
    if isinstance(yaw, str):
        if yaw != "facing":
            raise InvalidInput(f"yaw: expected a number, 'facing' or headings (M,), got {yaw!r}")
        return Trajectory(pos, facing_yaw(pos, yaw_order))
    y = check_array("yaw", yaw)
    if y.ndim == 0:
        return Trajectory(pos, float(y))
    if y.shape != (W.shape[0],):
        raise InvalidInput(f"yaw: expected one heading per waypoint ({W.shape[0]},), got {y.shape}")
    return Trajectory(pos, yaw_through(y, times=pos.breakpoints, order=yaw_order))

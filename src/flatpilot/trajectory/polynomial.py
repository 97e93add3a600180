"""Piecewise polynomials in per-segment normalized time: storage, evaluation, scaling, export forms.

Segment ``i`` runs over ``[t_i, t_i + T_i]`` and is ``p_i(s) = sum_k c[i, k] s^k`` with
``s = (t - t_i) / T_i``. Storing normalized coefficients keeps every segment well conditioned
whatever its duration (1e-2 s or 1e3 s alike) and makes uniform time scaling exact: scaling all
durations leaves the coefficients untouched.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.polynomial import PiecewisePolynomial
>>> pp = PiecewisePolynomial([2.0], [[[0.0], [0.0], [3.0], [-2.0]]])   # 3 s^2 - 2 s^3 on [0, 2]
>>> pp.evaluate([0.0, 1.0, 2.0]).ravel().tolist()
[0.0, 0.5, 1.0]
>>> pp.evaluate([1.0], derivative=1).ravel().tolist()                  # (6 s - 6 s^2) / T
[0.75]
"""

from __future__ import annotations

from functools import lru_cache
from math import factorial

import numba as nb
import numpy as np

from flatpilot.errors import InvalidInput, check_array

__all__ = ["PiecewisePolynomial"]


@lru_cache(maxsize=None)
def _falling_table(D: int, count: int) -> np.ndarray:
    """``fall[j, k] = k! / (k - j)!`` (0 for k < j), shape (count, D + 1), read-only."""
    fall = np.array([[factorial(k) // factorial(k - j) if k >= j else 0 for k in range(D + 1)]
                     for j in range(count)], dtype=float)
    fall.flags.writeable = False
    return fall


@nb.njit(cache=True)
def _evaluate(c, T, breaks, t, first, fall, out):
    """``out[j, q] = d^(first + j) p / dt^(first + j)`` at the clipped time ``t[q]``."""
    N, m, dim = c.shape
    count = out.shape[0]
    for q in range(t.size):
        tq = min(max(t[q], breaks[0]), breaks[-1])
        i = min(max(np.searchsorted(breaks, tq, side="right") - 1, 0), N - 1)
        s = min(max((tq - breaks[i]) / T[i], 0.0), 1.0)
        for jj in range(count):
            j = first + jj
            scale = T[i] ** (-j)
            for d in range(dim):
                acc = 0.0
                for k in range(m - 1, j - 1, -1):
                    acc = acc * s + fall[j, k] * c[i, k, d]
                out[jj, q, d] = acc * scale


class PiecewisePolynomial:
    """A piecewise polynomial of ``dim`` outputs over ``N`` consecutive segments.

    Parameters
    ----------
    durations : array_like, shape (N,)
        Segment durations ``T_i`` (s), positive.
    coefficients : array_like, shape (N, D + 1, dim)
        Normalized-time coefficients ``c[i, k]`` of ``s^k``, ascending powers.
    t0 : float, optional
        Start time (s), default 0.
    cost : float or None, optional
        Optimal cost (sum over outputs of the integral of the squared ``order``-th derivative),
        set by the solvers.
    order : int or None, optional
        The minimum-derivative order the solver used (4 = snap).

    Attributes
    ----------
    breakpoints : numpy.ndarray, shape (N + 1,)
        Absolute segment boundaries (s).
    """

    def __init__(self, durations, coefficients, t0: float = 0.0, cost: float | None = None,
                 order: int | None = None):
        T = check_array("durations", durations, ndim=1)
        c = check_array("coefficients", coefficients, ndim=3)
        if T.size == 0 or c.shape[0] != T.size:
            raise InvalidInput(f"coefficients: expected {T.size} segments (one per duration), got shape {c.shape}")
        if np.any(T <= 0):
            raise InvalidInput(f"durations: must be positive (segment {int(np.argmin(T))} is {T.min()})")
        self.durations = T
        self.coefficients = c
        self.t0 = float(t0)
        self.cost = None if cost is None else float(cost)
        self.order = order
        self.breakpoints = self.t0 + np.concatenate([[0.0], np.cumsum(T)])

    # ---- shape -----------------------------------------------------------------------------
    @property
    def n_segments(self) -> int:
        """Number of segments ``N``."""
        return self.durations.size

    @property
    def degree(self) -> int:
        """Polynomial degree ``D``."""
        return self.coefficients.shape[1] - 1

    @property
    def dim(self) -> int:
        """Number of outputs."""
        return self.coefficients.shape[2]

    @property
    def duration(self) -> float:
        """Total duration (s)."""
        return float(self.breakpoints[-1] - self.t0)

    # ---- evaluation ------------------------------------------------------------------------
    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        """The ``derivative``-th time derivative at times ``t``.

        Parameters
        ----------
        t : array_like, shape (K,) or scalar
            Times (s). Times outside ``[t0, t0 + duration]`` are clipped to the nearest end.
        derivative : int, optional
            Derivative order (0 = value); units of output per s^derivative.

        Returns
        -------
        numpy.ndarray, shape (K, dim)
        """
        t = np.atleast_1d(check_array("t", t))
        if t.ndim != 1:
            raise InvalidInput(f"t: expected shape (K,), got {t.shape}")
        j = int(derivative)
        if j < 0:
            raise InvalidInput(f"derivative: must be non-negative, got {derivative}")
        return self.derivatives_at(t, 1, j)[0]

    def derivatives_at(self, t: np.ndarray, count: int, first: int = 0) -> np.ndarray:
        """Derivatives ``first .. first+count-1`` at (clipped) times ``t`` ``(K,)``: (count, K, dim).

        Compiled: one segment search per time and Horner's rule in ``s`` for each derivative
        (``t`` is not validated: the callers have done it).
        """
        out = np.empty((count, t.size, self.dim))
        _evaluate(self.coefficients, self.durations, self.breakpoints, np.ascontiguousarray(t, dtype=float),
                  first, _falling_table(self.degree, first + count), out)
        return out

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Segment index ``(K,)`` and normalized time ``s`` in [0, 1] ``(K,)`` of (clipped) times ``t``."""
        tc = np.clip(t, self.breakpoints[0], self.breakpoints[-1])
        seg = np.clip(np.searchsorted(self.breakpoints, tc, side="right") - 1, 0, self.n_segments - 1)
        s = np.clip((tc - self.breakpoints[seg]) / self.durations[seg], 0.0, 1.0)
        return seg, s

    def evaluate_segments(self, seg, s, derivative: int = 0) -> np.ndarray:
        """Time derivative ``derivative`` on segments ``seg`` ``(K,)`` at normalized times ``s`` ``(K,)``.

        No clipping: ``s`` outside [0, 1] extrapolates the segment's polynomial. Shape (K, dim).
        """
        j = int(derivative)
        return self._eval_normalized(seg, np.asarray(s, dtype=float), j) / self.durations[seg, None] ** j

    def _eval_normalized(self, seg, s, j):
        D = self.degree
        out = np.zeros((s.size, self.dim))
        if j > D:
            return out
        c = self.coefficients[seg]                                        # (K, D+1, dim)
        for k in range(D, j - 1, -1):                                     # Horner in s
            out = out * s[:, None] + (factorial(k) // factorial(k - j)) * c[:, k, :]
        return out

    def knot_derivatives(self, derivative: int) -> tuple[np.ndarray, np.ndarray]:
        """Left and right limits of a derivative at the interior knots, each ``(N - 1, dim)``."""
        i = np.arange(self.n_segments - 1)
        return self.evaluate_segments(i, np.ones(i.size), derivative), self.evaluate_segments(i + 1, np.zeros(i.size), derivative)

    def continuity(self, rtol: float = 1e-7) -> int:
        """Highest derivative order continuous at every interior knot (``degree`` for one segment).

        A jump of derivative ``j`` at a knot counts when it exceeds ``rtol`` times the largest
        one-sided value of that derivative over all outputs at that knot, or ``P / T^j`` if larger
        (``P`` the largest value the outputs reach, sampled 20 times a segment: a float64
        polynomial that overshoots to ``P`` between knots carries rounding of ``eps P`` at them;
        ``T`` the longer adjacent duration: a short segment's own time scale does not excuse a jump
        its long neighbour sees).

        Parameters
        ----------
        rtol : float, optional
            Relative size of a jump that counts.
        """
        if self.n_segments < 2:
            return self.degree
        T_long = np.maximum(self.durations[:-1], self.durations[1:])
        segments = np.repeat(np.arange(self.n_segments), 20)
        local = np.tile(np.linspace(0.0, 1.0, 20), self.n_segments)
        P = max(float(np.abs(self.evaluate_segments(segments, local)).max()), 1e-300)
        for j in range(self.degree + 1):
            left, right = self.knot_derivatives(j)
            scale = np.maximum(np.maximum(np.abs(left), np.abs(right)).max(axis=1), P / T_long**j)
            if np.any(np.abs(left - right).max(axis=1) > rtol * scale):
                return j - 1
        return self.degree

    # ---- transforms ------------------------------------------------------------------------
    def scaled(self, factor: float) -> "PiecewisePolynomial":
        """The same path flown ``factor`` times slower: durations times ``factor``, same shape.

        The cost scales by ``factor ** (1 - 2 order)``.
        """
        factor = float(factor)
        if not np.isfinite(factor) or factor <= 0:
            raise InvalidInput(f"factor: must be finite and positive, got {factor}")
        cost = None if self.cost is None or self.order is None else self.cost * factor ** (1 - 2 * self.order)
        return PiecewisePolynomial(self.durations * factor, self.coefficients, self.t0 * factor, cost, self.order)

    def local_coefficients(self) -> np.ndarray:
        """Ascending monomial coefficients in local time ``t - t_i`` (s), shape (N, D + 1, dim)."""
        k = np.arange(self.degree + 1)
        return self.coefficients / self.durations[:, None, None] ** k[None, :, None]

    def to_ppoly(self):
        """The same function as a :class:`scipy.interpolate.PPoly` (local-time coefficients)."""
        from scipy.interpolate import PPoly

        c = np.moveaxis(self.local_coefficients()[:, ::-1, :], 1, 0)
        return PPoly(np.ascontiguousarray(c), self.breakpoints, extrapolate=False)

    def to_dict(self) -> dict:
        """JSON-friendly dictionary (see :meth:`from_dict`)."""
        return {"t0": self.t0, "durations": self.durations.tolist(),
                "coefficients": self.coefficients.tolist(), "cost": self.cost, "order": self.order}

    @classmethod
    def from_dict(cls, data: dict) -> "PiecewisePolynomial":
        """Inverse of :meth:`to_dict`; missing keys raise :class:`InvalidInput`."""
        try:
            return cls(data["durations"], data["coefficients"], data.get("t0", 0.0),
                       data.get("cost"), data.get("order"))
        except KeyError as exc:
            raise InvalidInput(f"polynomial: missing key {exc.args[0]!r}") from None

    def __repr__(self) -> str:
        return (f"PiecewisePolynomial(segments={self.n_segments}, degree={self.degree}, dim={self.dim}, "
                f"duration={self.duration:.6g})")

"""Basis families and boundary-condition fits for flat outputs of ground robots (seed 002).

Each flat output is ``z_j(t) = sum_i a_ji psi_i(t)`` with a polynomial
(:class:`PolynomialBasis`), Bernstein/Bezier (:class:`BezierBasis`) or B-spline
(:class:`BSplineBasis`) basis. Boundary conditions are linear in the coefficients,
``A a = b`` (:func:`solve_conditions`): solved exactly when ``A`` is square and of full rank,
by least squares / pseudo-inverse otherwise, and an inconsistent or rank-deficient system is
reported, never silently accepted. The fitted :class:`BasisTrajectory` gives flat outputs whose
states and inputs follow from :mod:`flatpilot.trajectory.planar_flatness`.

Units: m, s, rad. Time samples ``t`` have shape ``(K,)``; flat outputs ``(K, n_outputs)``.

Examples
--------
>>> from flatpilot.trajectory.planar_basis import Condition, PolynomialBasis, fit_basis_trajectory
>>> c = [Condition(0, 0, 0.0, 0.0), Condition(0, 0, 1.0, 2.0)]
>>> fit_basis_trajectory(PolynomialBasis(1), c, duration=1.0).evaluate([0.5]).round(12)
array([[1.]])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.interpolate
import scipy.linalg

from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array, check_positive

__all__ = [
    "PolynomialBasis",
    "BezierBasis",
    "BSplineBasis",
    "Condition",
    "LinearSolution",
    "solve_conditions",
    "BasisTrajectory",
    "fit_basis_trajectory",
    "chained_boundary_trajectory",
    "pose_boundary_trajectory",
]


# ----------------------------------------------------------------------------- bases


@dataclass(frozen=True)
class PolynomialBasis:
    """Monomials ``1, t, t^2, ..., t^degree`` (seed 002's ``psi_i``).

    Parameters
    ----------
    degree : int
        Highest power, ``>= 0``; the basis has ``degree + 1`` functions.

    Examples
    --------
    >>> PolynomialBasis(3).evaluate([2.0], order=1)        # d/dt [1, t, t^2, t^3] at t = 2
    array([[ 0.,  1.,  4., 12.]])
    """

    degree: int

    def __post_init__(self):
        _check_count("degree", self.degree, minimum=0)

    @property
    def size(self) -> int:
        """Number of basis functions."""
        return self.degree + 1

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """``order``-th derivatives of the basis functions at times ``t`` (K,); returns shape (K, size)."""
        t = check_array("t", t, ndim=1)
        order = _check_count("order", order, minimum=0)
        powers = np.arange(self.size)
        scale = np.array([math.perm(int(i), order) for i in powers], dtype=float)
        exponents = np.maximum(powers - order, 0)
        return scale * t[:, None] ** exponents


@dataclass(frozen=True)
class BezierBasis:
    """Bernstein polynomials of ``degree`` on ``[0, duration]`` (Bezier control-point weights).

    Coefficients are the Bezier control points: the curve starts at the first and ends at the
    last. Evaluated with :class:`scipy.interpolate.BPoly`.

    Parameters
    ----------
    degree : int
        ``>= 0``; ``degree + 1`` functions.
    duration : float
        Interval length ``T`` (s), positive.

    Examples
    --------
    >>> BezierBasis(2, 1.0).evaluate([0.5])                  # (1-s)^2, 2 s (1-s), s^2 at s = 1/2
    array([[0.25, 0.5 , 0.25]])
    """

    degree: int
    duration: float = 1.0

    def __post_init__(self):
        _check_count("degree", self.degree, minimum=0)
        object.__setattr__(self, "duration", check_positive("duration", self.duration))

    @property
    def size(self) -> int:
        """Number of basis functions."""
        return self.degree + 1

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """``order``-th derivatives of the basis functions at times ``t`` (K,); returns shape (K, size)."""
        t = check_array("t", t, ndim=1)
        order = _check_count("order", order, minimum=0)
        poly = scipy.interpolate.BPoly(np.eye(self.size)[:, None, :], [0.0, self.duration])
        return poly(t, nu=order)


@dataclass(frozen=True)
class BSplineBasis:
    """Clamped B-splines of ``degree`` with uniform knots on ``[0, duration]``.

    Evaluated with :class:`scipy.interpolate.BSpline`; the first and last coefficients are the
    values at the ends.

    Parameters
    ----------
    size : int
        Number of basis functions, ``> degree``.
    duration : float
        Interval length ``T`` (s), positive.
    degree : int, optional
        Polynomial degree of each piece (3, cubic, by default).

    Examples
    --------
    >>> basis = BSplineBasis(size=5, duration=2.0)
    >>> bool(np.allclose(basis.evaluate(np.linspace(0.0, 2.0, 7)).sum(axis=1), 1.0))   # partition of unity
    True
    """

    size: int
    duration: float = 1.0
    degree: int = 3

    def __post_init__(self):
        _check_count("degree", self.degree, minimum=0)
        _check_count("size", self.size, minimum=self.degree + 1)
        object.__setattr__(self, "duration", check_positive("duration", self.duration))

    @property
    def knots(self) -> np.ndarray:
        """Clamped uniform knot vector, shape (size + degree + 1,)."""
        inner = np.linspace(0.0, self.duration, self.size - self.degree + 1)
        return np.concatenate([np.zeros(self.degree), inner, np.full(self.degree, self.duration)])

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """``order``-th derivatives of the basis functions at times ``t`` (K,); returns shape (K, size)."""
        t = check_array("t", t, ndim=1)
        order = _check_count("order", order, minimum=0)
        spline = scipy.interpolate.BSpline(self.knots, np.eye(self.size), self.degree)
        return spline(t, nu=order)


# ----------------------------------------------------------------------------- A a = b


@dataclass(frozen=True)
class Condition:
    """One boundary condition ``d^order z_output / dt^order (time) = value``.

    Parameters
    ----------
    output : int
        Index of the flat output ``z_output``.
    order : int
        Derivative order (0 the value itself).
    time : float
        When it holds (s), within the trajectory's duration.
    value : float
        The required value (units of the output per s^order).

    Examples
    --------
    >>> Condition(output=0, order=1, time=0.0, value=1.0)   # z1'(0) = 1
    Condition(output=0, order=1, time=0.0, value=1.0)
    """

    output: int
    order: int
    time: float
    value: float


@dataclass(frozen=True, eq=False)
class LinearSolution:
    """How ``A a = b`` was solved.

    Attributes
    ----------
    coefficients : numpy.ndarray, shape (P,)
        ``a``.
    rank : int
        Numerical rank of ``A``.
    residual : float
        ``|A a - b|``.
    exact : bool
        The conditions hold (residual within tolerance).
    unique : bool
        ``rank == P``: no other coefficients meet the conditions equally well.
    method : str
        ``"solve"`` (square, full rank) or ``"lstsq"`` (least squares, minimum norm: the
        pseudo-inverse solution ``A^+ b``).
    """

    coefficients: np.ndarray
    rank: int
    residual: float
    exact: bool
    unique: bool
    method: str


def solve_conditions(A, b, *, least_squares: bool = False, minimum_norm: bool = False,
                     rtol: float = 1e-10) -> LinearSolution:
    """Solve boundary conditions ``A a = b`` exactly or, when asked, in the least-squares sense.

    A square ``A`` of full rank is solved exactly (LU). Anything else goes through
    :func:`scipy.linalg.lstsq` (the pseudo-inverse solution ``A^+ b``), and two outcomes must be
    accepted explicitly: conditions that cannot all hold (inconsistent) and conditions that do not
    pin the coefficients down (rank deficient, infinitely many solutions).

    Parameters
    ----------
    A : array_like, shape (M, P)
    b : array_like, shape (M,)
    least_squares : bool, optional
        Accept an inconsistent system's least-squares fit.
    minimum_norm : bool, optional
        Accept a rank-deficient system's minimum-norm solution.
    rtol : float, optional
        Relative tolerance for the rank and for the residual counting as zero.

    Returns
    -------
    LinearSolution

    Raises
    ------
    InfeasibleProblem
        Inconsistent conditions without ``least_squares``.
    InvalidInput
        Rank-deficient conditions without ``minimum_norm``; wrong shapes.

    Examples
    --------
    Seed 002's 4 x 4 system with two equal rows is singular; consistent values give the
    pseudo-inverse solution once it is accepted:

    >>> A = [[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]]
    >>> solve_conditions(A, [0.0, 0.0, 1.0, 1.0], minimum_norm=True).rank
    2
    >>> solve_conditions(A, [0.0, 5.0, 1.0, 1.0])
    Traceback (most recent call last):
    ...
    flatpilot.errors.InfeasibleProblem: conditions are inconsistent: 4 conditions of rank 2 on 4 coefficients ...
    """
    A = check_array("A", A, ndim=2)
    b = check_array("b", b, shape=(A.shape[0],))
    rtol = check_positive("rtol", rtol)
    rows, cols = A.shape
    singular = scipy.linalg.svdvals(A)
    rank = int(np.count_nonzero(singular > rtol * singular.max(initial=0.0)))
    if rows == cols and rank == cols:
        a = scipy.linalg.solve(A, b)
        method = "solve"
    else:
        a = scipy.linalg.lstsq(A, b, cond=rtol)[0]
        method = "lstsq"
    residual = float(np.linalg.norm(A @ a - b))
    exact = residual <= rtol * 1e2 * (np.linalg.norm(A, 2) * np.linalg.norm(a) + np.linalg.norm(b) + 1.0)
    if not exact and not least_squares:
        raise InfeasibleProblem(
            f"conditions are inconsistent: {rows} conditions of rank {rank} on {cols} coefficients leave "
            f"|A a - b| = {residual:.4g}; pass least_squares=True to accept the least-squares fit")
    if rank < cols and not minimum_norm:
        raise InvalidInput(
            f"conditions are rank deficient: rank {rank} < {cols} coefficients, so infinitely many "
            "trajectories meet them; add conditions, shrink the basis, or pass minimum_norm=True "
            "for the pseudo-inverse (minimum-norm) solution")
    return LinearSolution(coefficients=a, rank=rank, residual=residual, exact=bool(exact),
                          unique=rank == cols, method=method)


@dataclass(frozen=True, eq=False)
class BasisTrajectory:
    """Flat outputs ``z_j(t) = sum_i a_ji psi_i(t)`` on ``[0, duration]``.

    Attributes
    ----------
    basis : PolynomialBasis, BezierBasis or BSplineBasis
    coefficients : numpy.ndarray, shape (d, N)
        Row ``j`` holds the weights of output ``j``.
    duration : float
        ``T`` (s).
    solution : LinearSolution or None
        How the coefficients were found, when by :func:`fit_basis_trajectory`.
    """

    basis: object
    coefficients: np.ndarray
    duration: float
    solution: LinearSolution | None = field(default=None, repr=False)

    @property
    def n_outputs(self) -> int:
        """``d``, the number of flat outputs."""
        return self.coefficients.shape[0]

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """``order``-th time derivative of the flat outputs at ``t`` (K,); returns shape (K, d)."""
        return self.basis.evaluate(t, order) @ self.coefficients.T


def fit_basis_trajectory(basis, conditions, duration: float, *, n_outputs: int | None = None,
                         least_squares: bool = False, minimum_norm: bool = False) -> BasisTrajectory:
    """Coefficients of every flat output from boundary conditions, via :func:`solve_conditions`.

    Parameters
    ----------
    basis : PolynomialBasis, BezierBasis or BSplineBasis
        Shared by all outputs (N functions each).
    conditions : sequence of Condition
        One row of ``A a = b`` each; ``a`` stacks the outputs' coefficients.
    duration : float
        ``T`` (s).
    n_outputs : int, optional
        Number of flat outputs; one more than the largest ``Condition.output`` by default.
    least_squares, minimum_norm : bool, optional
        Passed to :func:`solve_conditions`.

    Returns
    -------
    BasisTrajectory

    Examples
    --------
    Rest-to-rest cubic from 0 to 1 in 2 s:

    >>> c = [Condition(0, 0, 0.0, 0.0), Condition(0, 1, 0.0, 0.0), Condition(0, 0, 2.0, 1.0), Condition(0, 1, 2.0, 0.0)]
    >>> traj = fit_basis_trajectory(PolynomialBasis(3), c, duration=2.0)
    >>> traj.evaluate([1.0]).round(12)
    array([[0.5]])
    """
    duration = check_positive("duration", duration)
    conditions = list(conditions)
    if not conditions:
        raise InvalidInput("conditions: need at least one")
    if n_outputs is None:
        n_outputs = 1 + max(int(c.output) for c in conditions)
    n = basis.size
    A = np.zeros((len(conditions), n_outputs * n))
    b = np.empty(len(conditions))
    for row, cond in enumerate(conditions):
        if not 0 <= cond.output < n_outputs:
            raise InvalidInput(f"conditions[{row}].output: expected 0..{n_outputs - 1}, got {cond.output}")
        if not 0.0 <= cond.time <= duration:
            raise InvalidInput(f"conditions[{row}].time: {cond.time} outside [0, {duration}]")
        A[row, cond.output * n:(cond.output + 1) * n] = basis.evaluate([cond.time], cond.order)[0]
        b[row] = cond.value
    solution = solve_conditions(A, b, least_squares=least_squares, minimum_norm=minimum_norm)
    return BasisTrajectory(basis, solution.coefficients.reshape(n_outputs, n), duration, solution)


def chained_boundary_trajectory(start, goal, duration: float, *, rate_start: float = 1.0,
                                rate_end: float = 1.0, basis=None, minimum_norm: bool = False) -> BasisTrajectory:
    """Seed 002's feasible trajectory of the chained system: cubic flat outputs, eight conditions.

    With ``z = (x1, x3)`` and ``x2 = z2' / z1'``, the states at both ends fix
    ``z1 = x1``, ``z2 = x3``, ``z2' = x2 z1'`` once ``z1' = u1`` is chosen there (the notes take
    ``u1 = 1``): eight conditions on eight cubic coefficients, solved exactly.

    Parameters
    ----------
    start, goal : array_like, shape (3,)
        ``[x1, x2, x3]`` at ``t = 0`` and ``t = duration``.
    duration : float
        ``T`` (s).
    rate_start, rate_end : float, optional
        ``u1 = x1'`` at the ends, non-zero.
    basis : PolynomialBasis, BezierBasis or BSplineBasis, optional
        Basis of both outputs; cubic monomials (the notes' choice) by default. A larger basis
        leaves freedom that ``minimum_norm=True`` must accept (pseudo-inverse solution).
    minimum_norm : bool, optional
        Passed to :func:`solve_conditions`.

    Returns
    -------
    BasisTrajectory
        Outputs ``(x1, x3)``; states and inputs by :func:`~flatpilot.trajectory.planar_flatness.chained_from_flat`.

    Examples
    --------
    >>> traj = chained_boundary_trajectory([0.0, 0.0, 0.0], [1.0, 0.0, 0.5], duration=1.0)
    >>> t = np.array([0.0, 1.0])
    >>> from flatpilot.trajectory.planar_flatness import chained_from_flat
    >>> states, inputs = chained_from_flat(traj.evaluate(t), traj.evaluate(t, 1), traj.evaluate(t, 2))
    >>> states.round(12)
    array([[0. , 0. , 0. ],
           [1. , 0. , 0.5]])
    """
    start = check_array("start", start, shape=(3,))
    goal = check_array("goal", goal, shape=(3,))
    duration = check_positive("duration", duration)
    for name, rate in (("rate_start", rate_start), ("rate_end", rate_end)):
        if not np.isfinite(rate) or rate == 0.0:
            raise InvalidInput(f"{name}: must be finite and non-zero (x2 = x3' / x1' needs x1' != 0), got {rate!r}")
    conditions = []
    for time, state, rate in ((0.0, start, rate_start), (duration, goal, rate_end)):
        conditions += [Condition(0, 0, time, state[0]), Condition(0, 1, time, rate),
                       Condition(1, 0, time, state[2]), Condition(1, 1, time, state[1] * rate)]
    basis = PolynomialBasis(3) if basis is None else basis
    return fit_basis_trajectory(basis, conditions, duration, minimum_norm=minimum_norm)


def pose_boundary_trajectory(start, goal, duration: float, *, start_speed: float = 1.0,
                             goal_speed: float = 1.0, basis=None, minimum_norm: bool = False) -> BasisTrajectory:
    """Cubic flat outputs ``(x, y)`` from one pose to another, driving forward at given end speeds.

    ``z(0) = p0``, ``z'(0) = v0 [cos theta0, sin theta0]``, likewise at ``T``: eight conditions,
    eight coefficients, solved exactly. Unicycle or car states follow by
    :func:`~flatpilot.trajectory.planar_flatness.unicycle_from_flat` / :func:`~flatpilot.trajectory.planar_flatness.car_from_flat` (which raise if the speed vanishes between
    the ends).

    Parameters
    ----------
    start, goal : array_like, shape (3,)
        Poses ``[x, y, theta]`` (m, m, rad).
    duration : float
        ``T`` (s).
    start_speed, goal_speed : float, optional
        Forward speed at the ends (m/s), positive.
    basis : PolynomialBasis, BezierBasis or BSplineBasis, optional
        Basis of ``x`` and ``y``; cubic monomials by default.
    minimum_norm : bool, optional
        Passed to :func:`solve_conditions` (needed for a basis of more than four functions).

    Returns
    -------
    BasisTrajectory

    Examples
    --------
    >>> traj = pose_boundary_trajectory([0.0, 0.0, 0.0], [2.0, 1.0, np.pi / 2], duration=3.0)
    >>> traj.evaluate([3.0], order=1).round(12)                 # leaves heading north at 1 m/s
    array([[0., 1.]])
    """
    start = check_array("start", start, shape=(3,))
    goal = check_array("goal", goal, shape=(3,))
    duration = check_positive("duration", duration)
    conditions = []
    for time, pose, speed in ((0.0, start, check_positive("start_speed", start_speed)),
                              (duration, goal, check_positive("goal_speed", goal_speed))):
        direction = (math.cos(pose[2]), math.sin(pose[2]))
        for axis in (0, 1):
            conditions += [Condition(axis, 0, time, pose[axis]), Condition(axis, 1, time, speed * direction[axis])]
    basis = PolynomialBasis(3) if basis is None else basis
    return fit_basis_trajectory(basis, conditions, duration, minimum_norm=minimum_norm)


# ----------------------------------------------------------------------------- helpers


def _check_count(name, value, *, minimum):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidInput(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)

"""Ground-robot trajectories by differential flatness (seed 002).

Flatness maps
    The unicycle and the kinematic car are flat with flat output ``(x, y)``::

        theta = atan2(y', x')                  (+ pi when reversing)
        v     = +/- sqrt(x'^2 + y'^2)          (negative when reversing)
        w     = (x' y'' - y' x'') / (x'^2 + y'^2)
        phi   = atan(L (x' y'' - y' x'') / (x'^2 + y'^2)^(3/2))   (sign flips when reversing)

    The heading is undefined where the speed vanishes: :func:`unicycle_from_flat` and
    :func:`car_from_flat` raise there. A geometric path with a timing law
    (:class:`TimedPath`) takes the heading from the path's tangent instead, so it stays defined
    when the robot is at rest. The chained system ``x1' = u1, x2' = u2, x3' = x2 u1`` is flat
    with flat output ``(x1, x3)`` (:func:`chained_from_flat`).

Feasible trajectories from basis functions
    Each flat output is ``z_j(t) = sum_i a_ji psi_i(t)`` with a polynomial
    (:class:`PolynomialBasis`), Bernstein/Bezier (:class:`BezierBasis`) or B-spline
    (:class:`BSplineBasis`) basis. Boundary conditions are linear in the coefficients,
    ``A a = b`` (:func:`solve_conditions`): solved exactly when ``A`` is square and of full rank,
    by least squares / pseudo-inverse otherwise, and an inconsistent or rank-deficient system is
    reported, never silently accepted.

Time scaling
    A geometric path ``p(s)`` and a timing law ``s(t) = S g(t / T)`` (:class:`TimeScaling`);
    every speed scales with ``1 / T`` and every acceleration with ``1 / T^2``, so
    :func:`minimum_duration` finds the shortest ``T`` meeting ``v_max``, ``a_max``, ``w_max`` and a
    steering-rate limit. The notes' example: 100 (km) at ``v_max = 5`` needs ``T >= 20``.

Units: m, s, rad. Time samples ``t`` have shape ``(K,)``; flat outputs ``(K, 2)``; unicycle and car
states ``(K, 3)`` ``[x, y, theta]``; inputs ``(K, 2)`` (``[v, w]`` or ``[v, phi]``).

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.ground import unicycle_from_flat
>>> t = np.linspace(0.0, 1.0, 5)
>>> p = np.stack([np.cos(t), np.sin(t)], axis=1)          # unit circle at 1 rad/s
>>> dp = np.stack([-np.sin(t), np.cos(t)], axis=1)
>>> states, inputs = unicycle_from_flat(p, dp, -p)
>>> inputs.round(12)[0]                                    # v = 1 m/s, w = 1 rad/s
array([1., 1.])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.interpolate
import scipy.linalg

from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array, check_positive

__all__ = [
    "unicycle_from_flat",
    "car_from_flat",
    "chained_from_flat",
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
    "SplinePath",
    "TimeScaling",
    "minimum_duration",
    "TimedPath",
]


# ----------------------------------------------------------------------------- flatness maps


def unicycle_from_flat(position, velocity, acceleration, *, reverse=False, min_speed: float = 1e-6):
    """Unicycle states and inputs from the flat output ``(x, y)`` and its first two derivatives.

    Parameters
    ----------
    position, velocity, acceleration : array_like, shape (K, 2)
        ``(x, y)`` (m), ``(x', y')`` (m/s), ``(x'', y'')`` (m/s^2) at K samples.
    reverse : bool or array_like of bool, shape (K,), optional
        Drive backward: heading ``atan2(y', x') + pi`` and ``v < 0``.
    min_speed : float, optional
        Speed (m/s) below which the heading counts as undefined.

    Returns
    -------
    states : numpy.ndarray, shape (K, 3)
        ``[x, y, theta]``; ``theta`` unwrapped along the samples (continuous).
    inputs : numpy.ndarray, shape (K, 2)
        ``[v, w]``.

    Raises
    ------
    InvalidInput
        When the speed is below ``min_speed`` at some sample (named): the heading is not a function
        of the flat outputs there. Use :class:`TimedPath` for paths that start or stop at rest.

    Examples
    --------
    >>> unicycle_from_flat([[0.0, 0.0]], [[0.0, 0.0]], [[1.0, 0.0]])
    Traceback (most recent call last):
    ...
    flatpilot.errors.InvalidInput: flat outputs: speed 0 m/s < min_speed at sample 0: the heading ...
    """
    p, dp, ddp = _flat_triplet(position, velocity, acceleration)
    speed, direction = _speed_and_direction(dp, reverse, min_speed)
    heading = np.unwrap(np.arctan2(dp[:, 1], dp[:, 0]) + np.where(direction < 0, np.pi, 0.0))
    yaw_rate = _cross(dp, ddp) / speed**2
    return np.column_stack([p, heading]), np.column_stack([direction * speed, yaw_rate])


def car_from_flat(position, velocity, acceleration, *, wheelbase: float, max_steer: float | None = None,
                  reverse=False, min_speed: float = 1e-6):
    """Kinematic-car states and inputs ``[v, phi]`` from the flat output ``(x, y)``.

    ``tan(phi) = L theta' / v = L (x' y'' - y' x'') / (x'^2 + y'^2)^(3/2)`` forward, with the sign
    flipped when reversing (``v < 0``).

    Parameters
    ----------
    position, velocity, acceleration : array_like, shape (K, 2)
        Flat output and derivatives (m, m/s, m/s^2).
    wheelbase : float
        ``L`` (m).
    max_steer : float, optional
        Steering limit (rad); exceeding it raises.
    reverse : bool or array_like of bool, shape (K,), optional
        Drive backward.
    min_speed : float, optional
        Speed (m/s) below which the heading counts as undefined.

    Returns
    -------
    states : numpy.ndarray, shape (K, 3)
        ``[x, y, theta]``.
    inputs : numpy.ndarray, shape (K, 2)
        ``[v, phi]``.

    Raises
    ------
    InvalidInput
        Zero speed (heading undefined), non-positive wheelbase.
    InfeasibleProblem
        When the path bends more tightly than ``max_steer`` allows (first sample named).

    Examples
    --------
    >>> p = [[1.0, 0.0]]; dp = [[0.0, 2.0]]; ddp = [[-4.0, 0.0]]      # circle of radius 1 m
    >>> _, inputs = car_from_flat(p, dp, ddp, wheelbase=1.0)
    >>> inputs.round(12)                                              # phi = atan(L / R) = pi/4
    array([[2.        , 0.78539816]])
    """
    wheelbase = check_positive("wheelbase", wheelbase)
    states, unicycle_inputs = unicycle_from_flat(position, velocity, acceleration, reverse=reverse,
                                                 min_speed=min_speed)
    v, w = unicycle_inputs[:, 0], unicycle_inputs[:, 1]
    steer = np.arctan(wheelbase * w / v)
    if max_steer is not None:
        max_steer = check_positive("max_steer", max_steer)
        over = np.flatnonzero(np.abs(steer) > max_steer)
        if over.size:
            i = int(over[0])
            raise InfeasibleProblem(
                f"steering angle {steer[i]:.4g} rad exceeds max_steer {max_steer:.4g} rad at sample {i} "
                f"(turn radius {abs(v[i] / w[i]):.4g} m < {wheelbase / math.tan(max_steer):.4g} m)")
    return states, np.column_stack([v, steer])


def chained_from_flat(flat, flat_rate, flat_accel, *, min_rate: float = 1e-9):
    """States and inputs of the chained system from its flat output ``z = (x1, x3)``.

    ``x1 = z1``, ``x3 = z2``, ``u1 = z1'``, ``x2 = x3' / x1' = z2' / z1'`` and
    ``u2 = x2' = (z2'' z1' - z2' z1'') / z1'^2``: states and inputs are functions of
    ``z, z', z''``, so the system is flat.

    Why ``(x2, x3)`` is not a flat output: from it one gets ``u2 = x2'`` and ``u1 = x3' / x2``,
    but ``x1 = x1(0) + integral u1 dt`` is an integral, not a function of ``(x2, x3)`` and
    finitely many derivatives. Indeed ``(x1 + c, x2, x3)`` solves the same equations with the
    same ``(x2, x3)`` for every constant ``c``, so ``x1`` cannot be recovered.

    Parameters
    ----------
    flat, flat_rate, flat_accel : array_like, shape (K, 2)
        ``z``, ``z'``, ``z''``.
    min_rate : float, optional
        ``|z1'|`` below which ``x2 = z2' / z1'`` counts as undefined.

    Returns
    -------
    states : numpy.ndarray, shape (K, 3)
        ``[x1, x2, x3]``.
    inputs : numpy.ndarray, shape (K, 2)
        ``[u1, u2]``.

    Raises
    ------
    InvalidInput
        When ``|z1'| < min_rate`` at some sample (named).

    Examples
    --------
    >>> states, inputs = chained_from_flat([[0.0, 0.0]], [[2.0, 6.0]], [[0.0, 4.0]])
    >>> states, inputs
    (array([[0., 3., 0.]]), array([[2., 2.]]))
    """
    z, dz, ddz = _flat_triplet(flat, flat_rate, flat_accel, names=("flat", "flat_rate", "flat_accel"))
    min_rate = check_positive("min_rate", min_rate)
    rate = dz[:, 0]
    slow = np.flatnonzero(np.abs(rate) < min_rate)
    if slow.size:
        i = int(slow[0])
        raise InvalidInput(f"flat outputs: x1' = {rate[i]:.3g} at sample {i}: "
                           "x2 = x3' / x1' is undefined where x1 stops")
    x2 = dz[:, 1] / rate
    u2 = (ddz[:, 1] * rate - dz[:, 1] * ddz[:, 0]) / rate**2
    return np.column_stack([z[:, 0], x2, z[:, 1]]), np.column_stack([rate, u2])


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
        Outputs ``(x1, x3)``; states and inputs by :func:`chained_from_flat`.

    Examples
    --------
    >>> traj = chained_boundary_trajectory([0.0, 0.0, 0.0], [1.0, 0.0, 0.5], duration=1.0)
    >>> t = np.array([0.0, 1.0])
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
    :func:`unicycle_from_flat` / :func:`car_from_flat` (which raise if the speed vanishes between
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


# ----------------------------------------------------------------------------- paths and timing


@dataclass(frozen=True, eq=False)
class SplinePath:
    """Planar geometric path ``p(s)``, a cubic spline through points, ``s`` the chord length.

    Attributes
    ----------
    spline : scipy.interpolate.BSpline
        ``p(s)``, values shape (2,).
    duration : float
        Parameter range ``S`` (m of chord length); ``s`` runs over ``[0, S]``.

    Examples
    --------
    >>> path = SplinePath.through([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    >>> path.duration, path.evaluate([1.0], order=1).round(12)
    (2.0, array([[1., 0.]]))
    """

    spline: scipy.interpolate.BSpline
    duration: float

    @classmethod
    def through(cls, points, *, start_heading: float | None = None, goal_heading: float | None = None) -> "SplinePath":
        """Interpolating cubic spline through ``points`` (M, 2), ``M >= 2``, no two consecutive equal.

        ``start_heading`` / ``goal_heading`` (rad) clamp the unit tangent at that end; an end
        without one is "natural" (zero second derivative). Two points give a straight segment.
        """
        pts = check_array("points", points, shape=(None, 2))
        if pts.shape[0] < 2:
            raise InvalidInput(f"points: need at least 2, got {pts.shape[0]}")
        chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(chord == 0.0):
            raise InvalidInput(f"points: consecutive duplicates at index {int(np.flatnonzero(chord == 0.0)[0])}")
        s = np.concatenate([[0.0], np.cumsum(chord)])
        ends = tuple([(2, np.zeros(2))] if h is None else [(1, np.array([math.cos(h), math.sin(h)]))]
                     for h in (start_heading, goal_heading))
        spline = scipy.interpolate.make_interp_spline(s, pts, k=3, bc_type=ends)
        return cls(spline, float(s[-1]))

    def evaluate(self, s, order: int = 0) -> np.ndarray:
        """``order``-th derivative with respect to ``s`` at ``s`` (K,); returns shape (K, 2)."""
        s = check_array("s", s, ndim=1)
        order = _check_count("order", order, minimum=0)
        if order > self.spline.k:
            return np.zeros((s.size, 2))
        return self.spline(s, nu=order)


_PROFILES = {
    "linear": (lambda u: u, lambda u: np.ones_like(u), lambda u: np.zeros_like(u)),
    "cubic": (lambda u: 3 * u**2 - 2 * u**3, lambda u: 6 * u - 6 * u**2, lambda u: 6 - 12 * u),
    "quintic": (lambda u: 10 * u**3 - 15 * u**4 + 6 * u**5,
                lambda u: 30 * u**2 - 60 * u**3 + 30 * u**4,
                lambda u: 60 * u - 180 * u**2 + 120 * u**3),
}


@dataclass(frozen=True)
class TimeScaling:
    """Timing law ``s(t) = S g(t / T)`` on a path of parameter range ``S``.

    Profiles ``g`` on ``[0, 1]``: ``"linear"`` (constant speed, ``g = u``), ``"cubic"``
    (``3u^2 - 2u^3``, rest to rest) and ``"quintic"`` (``10u^3 - 15u^4 + 6u^5``, rest to rest
    with zero acceleration at the ends).

    Parameters
    ----------
    length : float
        ``S``, the path's parameter range (m for arc or chord length), positive.
    duration : float
        ``T`` (s), positive.
    profile : {"linear", "cubic", "quintic"}, optional

    Examples
    --------
    >>> TimeScaling(100.0, 20.0, "linear").evaluate([10.0])      # 100 m in 20 s: 5 m/s
    (array([50.]), array([5.]), array([0.]))
    """

    length: float
    duration: float
    profile: str = "quintic"

    def __post_init__(self):
        object.__setattr__(self, "length", check_positive("length", self.length))
        object.__setattr__(self, "duration", check_positive("duration", self.duration))
        _profile(self.profile)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``s``, ``s'`` and ``s''`` at times ``t`` (K,), clipped to ``[0, T]``; each shape (K,)."""
        t = check_array("t", t, ndim=1)
        u = np.clip(t / self.duration, 0.0, 1.0)
        g, dg, ddg = _profile(self.profile)
        S, T = self.length, self.duration
        return S * g(u), S * dg(u) / T, S * ddg(u) / T**2


def minimum_duration(path, *, v_max: float, a_max: float | None = None, w_max: float | None = None,
                     steer_rate_max: float | None = None, wheelbase: float | None = None,
                     max_steer: float | None = None, profile: str = "quintic", samples: int = 2001) -> float:
    """Shortest duration ``T`` for which ``path`` timed by ``profile`` respects the limits.

    With ``s = S g(u)``, ``u = t / T``: speed ``|p_s| S g' / T``, acceleration
    ``|p_ss (S g')^2 + p_s S g''| / T^2``, yaw rate ``|theta_s| S g' / T`` and steering rate
    ``|phi_s| S g' / T``, so each limit gives a lower bound on ``T``, evaluated on ``samples`` values
    of ``u``. The notes' example: a 100 (km) path at ``v_max = 5`` with constant speed needs
    ``T >= 20``.

    Parameters
    ----------
    path : SplinePath, BasisTrajectory or any object with ``duration`` and ``evaluate(s, order)``
        returning shape (K, 2)
        Geometric path ``p(s)``, ``s`` in ``[0, path.duration]``, with a non-vanishing tangent.
    v_max : float
        Speed limit (m/s).
    a_max : float, optional
        Acceleration limit (m/s^2), on the magnitude of ``p''``.
    w_max : float, optional
        Yaw-rate limit (rad/s).
    steer_rate_max : float, optional
        Steering-rate limit (rad/s); needs ``wheelbase``.
    wheelbase : float, optional
        ``L`` (m) of the car, for the steering angle ``phi = atan(L kappa)``.
    max_steer : float, optional
        Steering limit (rad); a geometric property no timing can fix.
    profile : {"linear", "cubic", "quintic"}, optional
    samples : int, optional
        Number of ``u`` samples (>= 2).

    Returns
    -------
    float
        ``T`` (s).

    Raises
    ------
    InfeasibleProblem
        When the path is tighter than ``max_steer`` allows anywhere.
    InvalidInput
        Non-positive limits, a steering limit without ``wheelbase``, a path whose tangent vanishes.

    Examples
    --------
    >>> line = SplinePath.through([[0.0, 0.0], [100.0, 0.0]])
    >>> round(minimum_duration(line, v_max=5.0, profile="linear"), 9)
    20.0
    >>> round(minimum_duration(line, v_max=5.0, profile="cubic"), 9)      # peak speed 1.5 S / T
    30.0
    """
    v_max = check_positive("v_max", v_max)
    samples = _check_count("samples", samples, minimum=2)
    g, dg, ddg = _profile(profile)
    u = np.linspace(0.0, 1.0, samples)
    S = check_positive("path.duration", path.duration)
    s, q, r = S * g(u), S * dg(u), S * ddg(u)
    p1, p2, p3 = (path.evaluate(s, order) for order in (1, 2, 3))
    speed = np.linalg.norm(p1, axis=1)
    if np.any(speed <= 1e-12 * max(1.0, speed.max())):
        raise InvalidInput("path: its tangent vanishes somewhere, so the heading is undefined there")
    bounds = [float(np.max(speed * q)) / v_max]
    if a_max is not None:
        accel = np.linalg.norm(p2 * q[:, None] ** 2 + p1 * r[:, None], axis=1)
        bounds.append(math.sqrt(float(np.max(accel)) / check_positive("a_max", a_max)))
    cross = _cross(p1, p2)
    if w_max is not None:
        bounds.append(float(np.max(np.abs(cross / speed**2) * q)) / check_positive("w_max", w_max))
    if steer_rate_max is not None or max_steer is not None:
        if wheelbase is None:
            raise InvalidInput("wheelbase: needed for steering limits (phi = atan(L kappa))")
        L = check_positive("wheelbase", wheelbase)
        kappa = cross / speed**3
        if max_steer is not None:
            _check_steer(np.arctan(L * kappa), check_positive("max_steer", max_steer), s)
        if steer_rate_max is not None:
            dkappa = (_cross(p1, p3) * speed**2 - 3.0 * cross * np.sum(p1 * p2, axis=1)) / speed**5
            steer_rate = np.abs(L * dkappa / (1.0 + (L * kappa) ** 2)) * q
            bounds.append(float(np.max(steer_rate)) / check_positive("steer_rate_max", steer_rate_max))
    return max(bounds)


@dataclass(frozen=True, eq=False)
class TimedPath:
    """A geometric path followed with a timing law: flat outputs, states and inputs at any time.

    The heading comes from the path's tangent ``p_s``, so it is defined even where the robot
    rests (rest-to-rest profiles start and stop with zero speed).

    Parameters
    ----------
    path : SplinePath, BasisTrajectory or any object with ``duration`` and ``evaluate(s, order)``
    timing : TimeScaling
        Its ``length`` must equal ``path.duration``.
    reverse : bool, optional
        Drive the path backward (heading opposite to the tangent, ``v <= 0``).

    Examples
    --------
    >>> line = SplinePath.through([[0.0, 0.0], [10.0, 0.0]])
    >>> timed = TimedPath(line, TimeScaling(line.duration, 4.0, "cubic"))
    >>> states, inputs = timed.unicycle(np.array([0.0, 2.0]))
    >>> inputs.round(12)                                   # at rest, then 1.5 S / T = 3.75 m/s
    array([[0.  , 0.  ],
           [3.75, 0.  ]])
    """

    path: object
    timing: TimeScaling
    reverse: bool = False

    def __post_init__(self):
        if not math.isclose(self.timing.length, self.path.duration, rel_tol=1e-12, abs_tol=1e-12):
            raise InvalidInput(f"timing.length: {self.timing.length} must equal path.duration {self.path.duration}")

    @property
    def duration(self) -> float:
        """``T`` (s)."""
        return self.timing.duration

    def flat_outputs(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration of ``(x, y)`` at times ``t`` (K,); each shape (K, 2)."""
        s, ds, dds = self.timing.evaluate(t)
        p0, p1, p2 = (self.path.evaluate(s, order) for order in (0, 1, 2))
        return p0, p1 * ds[:, None], p2 * ds[:, None] ** 2 + p1 * dds[:, None]

    def unicycle(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Unicycle states ``[x, y, theta]`` (K, 3) and inputs ``[v, w]`` (K, 2) at times ``t`` (K,)."""
        s, ds, _ = self.timing.evaluate(t)
        p0, p1, p2 = (self.path.evaluate(s, order) for order in (0, 1, 2))
        tangent = np.linalg.norm(p1, axis=1)
        if np.any(tangent == 0.0):
            raise InvalidInput("path: its tangent vanishes, so the heading is undefined there")
        sign = -1.0 if self.reverse else 1.0
        heading = np.unwrap(np.arctan2(p1[:, 1], p1[:, 0]) + (np.pi if self.reverse else 0.0))
        yaw_rate = _cross(p1, p2) / tangent**2 * ds
        return np.column_stack([p0, heading]), np.column_stack([sign * tangent * ds, yaw_rate])

    def car(self, t, wheelbase: float, max_steer: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Car states ``[x, y, theta]`` (K, 3) and inputs ``[v, phi]`` (K, 2) at times ``t`` (K,).

        ``phi = atan(L kappa)`` from the path's curvature (sign flipped when reversing), defined at
        rest too. Raises :class:`~flatpilot.errors.InfeasibleProblem` beyond ``max_steer``.
        """
        L = check_positive("wheelbase", wheelbase)
        states, inputs = self.unicycle(t)
        s = self.timing.evaluate(t)[0]
        p1, p2 = self.path.evaluate(s, 1), self.path.evaluate(s, 2)
        steer = np.arctan(L * _cross(p1, p2) / np.linalg.norm(p1, axis=1) ** 3) * (-1.0 if self.reverse else 1.0)
        if max_steer is not None:
            _check_steer(steer, check_positive("max_steer", max_steer), s)
        return states, np.column_stack([inputs[:, 0], steer])


# ----------------------------------------------------------------------------- helpers


def _flat_triplet(position, velocity, acceleration, names=("position", "velocity", "acceleration")):
    p = check_array(names[0], position, shape=(None, 2))
    dp = check_array(names[1], velocity, shape=p.shape)
    ddp = check_array(names[2], acceleration, shape=p.shape)
    return p, dp, ddp


def _speed_and_direction(velocity, reverse, min_speed):
    min_speed = check_positive("min_speed", min_speed)
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    slow = np.flatnonzero(speed < min_speed)
    if slow.size:
        i = int(slow[0])
        raise InvalidInput(f"flat outputs: speed {speed[i]:.3g} m/s < min_speed at sample {i}: "
                           "the heading atan2(y', x') is undefined where the robot stops")
    reverse = np.broadcast_to(np.asarray(reverse, dtype=bool), speed.shape)
    return speed, np.where(reverse, -1.0, 1.0)


def _cross(a, b):
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _check_steer(steer, max_steer, s):
    over = np.flatnonzero(np.abs(steer) > max_steer)
    if over.size:
        i = int(over[0])
        raise InfeasibleProblem(f"path needs steering {steer[i]:.4g} rad beyond max_steer {max_steer:.4g} rad "
                                f"at s = {s[i]:.4g}: no timing can fix the curvature")


def _profile(name):
    if name not in _PROFILES:
        raise InvalidInput(f"profile: expected one of {sorted(_PROFILES)}, got {name!r}")
    return _PROFILES[name]


def _check_count(name, value, *, minimum):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidInput(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)

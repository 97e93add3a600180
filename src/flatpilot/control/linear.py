"""State feedback for linear systems: pole placement and LQR, on scipy's solvers.

Sign convention. The notes (seed 002) write the control law as ``u = K x``, so the closed loop is
``x' = (A + B K) x``. MATLAB, python-control and most textbooks write ``u = -K x`` and
``x' = (A - B K) x``; the two gains differ only in sign. Every function here takes
``convention="notes"`` (default, ``u = K x``) or ``convention="standard"`` (``u = -K x``).

Pole placement uses :func:`scipy.signal.place_poles`; LQR uses
:func:`scipy.linalg.solve_continuous_are`. Both check the pair ``(A, B)`` first and raise
:class:`~flatpilot.errors.InfeasibleProblem` naming the eigenvalues no input can move.

Examples
--------
Seed 002's worked example: poles -3 and -2 for ``A = [[-3, -2], [1, 0]]``, ``B = [1, 0]^T``.

>>> from flatpilot.control.linear import place
>>> place([[-3.0, -2.0], [1.0, 0.0]], [[1.0], [0.0]], [-3.0, -2.0]).round(9)
array([[-2., -4.]])
>>> place([[-3.0, -2.0], [1.0, 0.0]], [[1.0], [0.0]], [-3.0, -2.0], convention="standard").round(9)
array([[2., 4.]])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flatpilot.errors import InfeasibleProblem, InvalidInput, check_array
from flatpilot.vehicles.linear import LinearSystem

__all__ = ["LQRResult", "place", "lqr", "closed_loop_matrix"]

_CONVENTIONS = {"notes": 1.0, "standard": -1.0}


@dataclass(frozen=True, eq=False)
class LQRResult:
    """Solution of the infinite-horizon continuous LQR problem.

    Attributes
    ----------
    gain : numpy.ndarray, shape (m, n)
        ``K`` in the requested convention: ``-R^-1 B^T S`` for ``u = K x`` ("notes"),
        ``R^-1 B^T S`` for ``u = -K x`` ("standard").
    riccati : numpy.ndarray, shape (n, n)
        ``S``, the stabilizing solution of ``A^T S + S A - S B R^-1 B^T S + Q = 0``; the optimal
        cost from ``x0`` is ``x0^T S x0``.
    closed_loop_poles : numpy.ndarray, complex, shape (n,)
        Eigenvalues of the closed loop, all with negative real part.
    convention : str
        ``"notes"`` or ``"standard"``.
    """

    gain: np.ndarray
    riccati: np.ndarray
    closed_loop_poles: np.ndarray
    convention: str


def place(A, B, poles, *, convention: str = "notes") -> np.ndarray:
    """State-feedback gain that puts the closed-loop poles at ``poles``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m), or (n,) for one input
    poles : array_like, shape (n,)
        Desired closed-loop poles; complex ones in conjugate pairs, none repeated more often
        than ``rank(B)``.
    convention : {"notes", "standard"}, optional
        ``"notes"``: ``u = K x``, poles of ``A + B K`` (default). ``"standard"``: ``u = -K x``,
        poles of ``A - B K``.

    Returns
    -------
    numpy.ndarray, shape (m, n)
        ``K``.

    Raises
    ------
    InfeasibleProblem
        When ``(A, B)`` is not controllable (the message lists the uncontrollable eigenvalues).
    InvalidInput
        Wrong shapes, non-finite values, poles not in conjugate pairs or too often repeated.

    Examples
    --------
    >>> K = place([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], [-1.0, -2.0])   # double integrator
    >>> K.round(9)
    array([[-2., -3.]])
    """
    sign = _sign(convention)
    system = _controllable(A, B, "pole placement")
    poles = check_array("poles", poles, dtype=complex, ndim=1)
    if not np.all(np.isfinite(poles)):
        raise InvalidInput("poles: must be finite")
    if poles.size != system.state_dim:
        raise InvalidInput(f"poles: expected {system.state_dim} (one per state), got {poles.size}")
    if np.all(poles.imag == 0.0):
        poles = poles.real
    try:
        import scipy.signal  # here: importing scipy.signal costs about a second at every start

        placed = scipy.signal.place_poles(system.A, system.B, poles)
    except ValueError as exc:
        raise InvalidInput(f"poles: {exc}") from None
    return -sign * placed.gain_matrix


def lqr(A, B, Q, R, *, convention: str = "notes") -> LQRResult:
    """Infinite-horizon LQR: minimize ``integral (x^T Q x + u^T R u) dt`` subject to ``x' = A x + B u``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m), or (n,) for one input
    Q : array_like, shape (n, n)
        State weight, symmetric positive semi-definite.
    R : array_like, shape (m, m), or a scalar for one input
        Input weight, symmetric positive definite.
    convention : {"notes", "standard"}, optional
        Sign of the returned gain (see the module docstring).

    Returns
    -------
    LQRResult

    Raises
    ------
    InfeasibleProblem
        When ``(A, B)`` is not stabilizable (an uncontrollable eigenvalue with non-negative real
        part, named in the message), or no stabilizing Riccati solution exists (``(Q, A)`` not
        detectable).
    InvalidInput
        Wrong shapes, ``Q`` not symmetric positive semi-definite, ``R`` not positive definite.

    Examples
    --------
    Scalar integrator ``x' = u``: ``S = sqrt(Q R)``, ``K = S / R`` (``u = -K x``).

    >>> res = lqr([[0.0]], [[1.0]], [[4.0]], [[1.0]], convention="standard")
    >>> float(res.riccati[0, 0]), float(res.gain[0, 0])
    (2.0, 2.0)
    """
    sign = _sign(convention)
    system = LinearSystem(A, B)
    n, m = system.state_dim, system.input_dim
    Q = _symmetric("Q", Q, n, definite=False)
    R = _symmetric("R", R, m, definite=True)
    unstable = [lam for lam in system.uncontrollable_modes() if lam.real >= 0.0]
    if unstable:
        raise InfeasibleProblem(
            f"LQR: (A, B) is not stabilizable: uncontrollable eigenvalue(s) {_fmt(unstable)} "
            "with non-negative real part")
    try:
        S = scipy.linalg.solve_continuous_are(system.A, system.B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise InfeasibleProblem(f"LQR: no stabilizing Riccati solution ((Q, A) not detectable?): {exc}") from None
    K_standard = np.linalg.solve(R, system.B.T @ S)
    poles = scipy.linalg.eigvals(system.A - system.B @ K_standard)
    if not np.all(poles.real < 0.0):
        raise InfeasibleProblem(f"LQR: the Riccati solution does not stabilize: closed-loop poles {_fmt(poles)} "
                                "((Q, A) has an unobservable mode on the imaginary axis)")
    return LQRResult(gain=-sign * K_standard, riccati=S, closed_loop_poles=poles, convention=convention)


def closed_loop_matrix(A, B, K, *, convention: str = "notes") -> np.ndarray:
    """``A + B K`` (``u = K x``, "notes") or ``A - B K`` (``u = -K x``, "standard"), shape (n, n).

    Examples
    --------
    >>> import numpy as np
    >>> A, B = [[-3.0, -2.0], [1.0, 0.0]], [[1.0], [0.0]]
    >>> np.sort(np.linalg.eigvals(closed_loop_matrix(A, B, [[-2.0, -4.0]]))).round(9)
    array([-3., -2.])
    """
    sign = _sign(convention)
    system = LinearSystem(A, B)
    K = check_array("K", K)
    K = K.reshape(1, -1) if K.ndim == 1 else K
    if K.shape != (system.input_dim, system.state_dim):
        raise InvalidInput(f"K: expected shape ({system.input_dim}, {system.state_dim}), got {K.shape}")
    return system.A + sign * system.B @ K


def _sign(convention: str) -> float:
    if convention not in _CONVENTIONS:
        raise InvalidInput(f"convention: expected 'notes' (u = K x) or 'standard' (u = -K x), got {convention!r}")
    return _CONVENTIONS[convention]


def _controllable(A, B, purpose: str) -> LinearSystem:
    system = LinearSystem(A, B)
    if not system.is_controllable():
        modes = system.uncontrollable_modes()
        which = f"uncontrollable eigenvalue(s) {_fmt(modes)}" if modes.size else "an ill-conditioned pair"
        raise InfeasibleProblem(
            f"{purpose}: (A, B) is not controllable (controllability matrix rank "
            f"{system.controllability_rank()} < {system.state_dim}; {which}); those poles cannot be moved")
    return system


def _symmetric(name: str, value, size: int, *, definite: bool) -> np.ndarray:
    mat = check_array(name, np.atleast_2d(np.asarray(value, dtype=float)), shape=(size, size))
    if not np.allclose(mat, mat.T, rtol=1e-10, atol=1e-12):
        raise InvalidInput(f"{name}: must be symmetric")
    low = float(np.linalg.eigvalsh(mat).min())
    tol = 1e-12 * max(1.0, float(np.abs(mat).max()))
    if definite and low <= tol:
        raise InvalidInput(f"{name}: must be positive definite (smallest eigenvalue {low:.3g})")
    if not definite and low < -tol:
        raise InvalidInput(f"{name}: must be positive semi-definite (smallest eigenvalue {low:.3g})")
    return mat


def _fmt(values) -> str:
    return ", ".join(f"{complex(v).real:.6g}" if complex(v).imag == 0 else f"{complex(v):.6g}" for v in values)

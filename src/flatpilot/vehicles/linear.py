"""Linear time-invariant state-space systems ``x' = A x + B u``, ``y = C x + D u`` (seed 002).

An n-th order ODE ``a_n y^(n) + ... + a_1 y' + a_0 y = b u`` becomes a state-space system in
companion form with the state ``x = [y, y', ..., y^(n-1)]`` (:meth:`LinearSystem.from_ode`).
The poles are the eigenvalues of ``A``; the system is asymptotically stable when all of them
have negative real parts. Controllability is the rank test on ``[B, A B, ..., A^(n-1) B]``, and
:meth:`LinearSystem.uncontrollable_modes` names the eigenvalues no input can move (the
Popov-Belevitch-Hautus test). Simulation is exact for inputs held over each step (zero-order
hold, through the matrix exponential).

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles.linear import LinearSystem
>>> sys = LinearSystem.from_ode([1.0, 6.0, 11.0, 6.0])        # y''' + 6 y'' + 11 y' + 6 y = u
>>> sys.A
array([[  0.,   1.,   0.],
       [  0.,   0.,   1.],
       [ -6., -11.,  -6.]])
>>> np.sort(sys.poles().real).round(9)
array([-3., -2., -1.])
>>> sys.is_stable(), sys.is_controllable()
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = ["LinearSystem"]


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """``x' = A x + B u``, ``y = C x + D u``, validated and immutable.

    Parameters
    ----------
    A : array_like, shape (n, n)
        System matrix.
    B : array_like, shape (n, m), or (n,) for a single input
        Input matrix.
    C : array_like, shape (p, n), optional
        Output matrix; the identity (every state measured) when omitted.
    D : array_like, shape (p, m), optional
        Feed-through matrix; zero when omitted.

    Examples
    --------
    >>> LinearSystem([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0]).B.shape        # double integrator
    (2, 1)
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray | None = None
    D: np.ndarray | None = None

    def __post_init__(self):
        A = check_array("A", self.A, ndim=2)
        n = A.shape[0]
        if A.shape != (n, n) or n == 0:
            raise InvalidInput(f"A: expected a non-empty square matrix, got shape {A.shape}")
        B = check_array("B", self.B)
        if B.ndim == 1:
            B = B.reshape(-1, 1)
        if B.ndim != 2 or B.shape[0] != n or B.shape[1] == 0:
            raise InvalidInput(f"B: expected shape ({n}, m) to match A {A.shape}, got {B.shape}")
        C = np.eye(n) if self.C is None else check_array("C", self.C)
        if C.ndim == 1:
            C = C.reshape(1, -1)
        if C.ndim != 2 or C.shape[1] != n:
            raise InvalidInput(f"C: expected shape (p, {n}) to match A {A.shape}, got {C.shape}")
        D = np.zeros((C.shape[0], B.shape[1])) if self.D is None else check_array("D", self.D)
        D = np.atleast_2d(D)
        if D.shape != (C.shape[0], B.shape[1]):
            raise InvalidInput(f"D: expected shape ({C.shape[0]}, {B.shape[1]}) to match C and B, got {D.shape}")
        for name, mat in (("A", A), ("B", B), ("C", C), ("D", D)):
            mat = np.array(mat, dtype=float)
            mat.setflags(write=False)
            object.__setattr__(self, name, mat)

    @classmethod
    def from_ode(cls, coefficients, gain: float = 1.0) -> "LinearSystem":
        """Companion-form system of ``a_n y^(n) + ... + a_1 y' + a_0 y = gain u``.

        Parameters
        ----------
        coefficients : array_like, shape (n + 1,)
            ``[a_n, a_(n-1), ..., a_0]``, highest derivative first (numpy's polynomial order);
            ``a_n`` must be non-zero and ``n >= 1``.
        gain : float, optional
            ``b``, the input's coefficient.

        Returns
        -------
        LinearSystem
            State ``[y, y', ..., y^(n-1)]``, output ``y``: ``A`` has ones on its superdiagonal
            and last row ``-[a_0, ..., a_(n-1)] / a_n``; ``B = [0, ..., 0, b / a_n]^T``.

        Examples
        --------
        >>> LinearSystem.from_ode([2.0, 0.0, 8.0], gain=4.0).A      # 2 y'' + 8 y = 4 u
        array([[ 0.,  1.],
               [-4.,  0.]])
        """
        a = check_array("coefficients", coefficients, ndim=1)
        if a.size < 2:
            raise InvalidInput(f"coefficients: need at least two (a_1, a_0), got {a.size}")
        if a[0] == 0.0:
            raise InvalidInput("coefficients: the leading coefficient a_n must be non-zero")
        gain = float(check_array("gain", gain, shape=()))
        n = a.size - 1
        A = np.eye(n, k=1)
        A[-1, :] = 0.0 - a[:0:-1] / a[0]
        B = np.zeros((n, 1))
        B[-1, 0] = gain / a[0]
        C = np.eye(1, n)
        return cls(A, B, C)

    @property
    def state_dim(self) -> int:
        """``n``, the number of states."""
        return self.A.shape[0]

    @property
    def input_dim(self) -> int:
        """``m``, the number of inputs."""
        return self.B.shape[1]

    @property
    def output_dim(self) -> int:
        """``p``, the number of outputs."""
        return self.C.shape[0]

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` (the open-loop poles), complex, shape (n,)."""
        return scipy.linalg.eigvals(self.A)

    def eig(self) -> tuple[np.ndarray, np.ndarray]:
        """Eigen-decomposition ``A V = V diag(lambda)``.

        Returns
        -------
        eigenvalues : numpy.ndarray, complex, shape (n,)
        eigenvectors : numpy.ndarray, complex, shape (n, n)
            Column ``i`` belongs to ``eigenvalues[i]``, unit 2-norm.

        Examples
        --------
        >>> sys = LinearSystem([[-1.0, 0.0], [0.0, -2.0]], [1.0, 1.0])
        >>> lam, V = sys.eig()
        >>> bool(np.allclose(sys.A @ V, V * lam))
        True
        """
        return scipy.linalg.eig(self.A)

    def is_stable(self, margin: float = 0.0) -> bool:
        """True when every pole has real part below ``-margin`` (asymptotic stability)."""
        margin = check_positive("margin", margin, allow_zero=True)
        return bool(np.all(self.poles().real < -margin))

    def controllability_matrix(self) -> np.ndarray:
        """``[B, A B, A^2 B, ..., A^(n-1) B]``, shape (n, n m)."""
        blocks = [self.B]
        for _ in range(self.state_dim - 1):
            blocks.append(self.A @ blocks[-1])
        return np.hstack(blocks)

    def controllability_rank(self) -> int:
        """Numerical rank of :meth:`controllability_matrix` (SVD, numpy's default tolerance)."""
        return int(np.linalg.matrix_rank(self.controllability_matrix()))

    def is_controllable(self) -> bool:
        """True when the controllability matrix has full rank ``n``."""
        return self.controllability_rank() == self.state_dim

    def uncontrollable_modes(self, rtol: float = 1e-9) -> np.ndarray:
        """Eigenvalues ``lambda`` of ``A`` with ``rank [A - lambda I, B] < n`` (PBH test).

        Parameters
        ----------
        rtol : float, optional
            A mode is uncontrollable when the smallest singular value of ``[A - lambda I, B]``
            is below ``rtol`` times the norm of ``[A, B]`` (at least ``rtol``).

        Returns
        -------
        numpy.ndarray, complex, shape (k,)
            Empty exactly when the pair ``(A, B)`` is controllable (up to ``rtol``).

        Examples
        --------
        >>> LinearSystem([[1.0, 0.0], [0.0, -2.0]], [0.0, 1.0]).uncontrollable_modes()
        array([1.+0.j])
        """
        rtol = check_positive("rtol", rtol)
        n = self.state_dim
        scale = max(np.linalg.norm(np.hstack([self.A, self.B]), 2), 1.0)
        modes = []
        for lam in self.poles():
            pencil = np.hstack([self.A - lam * np.eye(n), self.B])
            if np.linalg.svd(pencil, compute_uv=False)[-1] < rtol * scale:
                modes.append(lam)
        return np.array(modes, dtype=complex)

    def derivative(self, x, u) -> np.ndarray:
        """``A x + B u`` for states ``(..., n)`` and inputs ``(..., m)``; returns shape (..., n)."""
        x, u = self._state_and_input(x, u)
        return x @ self.A.T + u @ self.B.T

    def output(self, x, u) -> np.ndarray:
        """``C x + D u`` for states ``(..., n)`` and inputs ``(..., m)``; returns shape (..., p)."""
        x, u = self._state_and_input(x, u)
        return x @ self.C.T + u @ self.D.T

    def discretize(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold discretization ``x_{k+1} = Ad x_k + Bd u_k``.

        Parameters
        ----------
        dt : float
            Sample time (s), positive.

        Returns
        -------
        Ad : numpy.ndarray, shape (n, n)
            ``expm(A dt)``.
        Bd : numpy.ndarray, shape (n, m)
            ``integral_0^dt expm(A s) ds B``.

        Examples
        --------
        >>> Ad, Bd = LinearSystem([[0.0]], [[1.0]]).discretize(0.5)     # integrator
        >>> float(Ad[0, 0]), float(Bd[0, 0])
        (1.0, 0.5)
        """
        dt = check_positive("dt", dt)
        n, m = self.state_dim, self.input_dim
        block = np.zeros((n + m, n + m))
        block[:n, :n] = self.A
        block[:n, n:] = self.B
        exp = scipy.linalg.expm(block * dt)
        return exp[:n, :n], exp[:n, n:]

    def simulate(self, initial_state, inputs, dt: float) -> np.ndarray:
        """States under inputs held over each step, exactly (zero-order hold).

        Parameters
        ----------
        initial_state : array_like, shape (..., n)
            State at ``t = 0``; leading axes form a batch.
        inputs : array_like, shape (K, ..., m)
            Input applied over ``[k dt, (k + 1) dt)``.
        dt : float
            Step (s), positive.

        Returns
        -------
        numpy.ndarray, shape (K + 1, ..., n)
            States at ``t = 0, dt, ..., K dt``.

        Examples
        --------
        >>> sys = LinearSystem([[-1.0]], [[1.0]])
        >>> x = sys.simulate([1.0], np.zeros((10, 1)), 0.1)
        >>> bool(np.isclose(x[-1, 0], np.exp(-1.0)))
        True
        """
        x = check_array("initial_state", initial_state)
        u = check_array("inputs", inputs)
        if x.ndim == 0 or x.shape[-1] != self.state_dim:
            raise InvalidInput(f"initial_state: expected shape (..., {self.state_dim}), got {x.shape}")
        if u.ndim < 2 or u.shape[-1] != self.input_dim:
            raise InvalidInput(f"inputs: expected shape (K, ..., {self.input_dim}), got {u.shape}")
        Ad, Bd = self.discretize(dt)
        out = np.empty((u.shape[0] + 1,) + np.broadcast_shapes(x.shape, u.shape[1:-1] + (self.state_dim,)))
        out[0] = x
        for k in range(u.shape[0]):
            out[k + 1] = out[k] @ Ad.T + u[k] @ Bd.T
        return out

    def _state_and_input(self, x, u) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        if x.ndim == 0 or x.shape[-1] != self.state_dim:
            raise InvalidInput(f"x: expected shape (..., {self.state_dim}), got {x.shape}")
        if u.ndim == 0 or u.shape[-1] != self.input_dim:
            raise InvalidInput(f"u: expected shape (..., {self.input_dim}), got {u.shape}")
        return x, u

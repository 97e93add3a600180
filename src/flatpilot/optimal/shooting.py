"""Direct multiple shooting over phases with free durations, solved by IPOPT through CasADi.

The horizon is split into phases ``p = 0..P-1`` of ``N_p`` shooting intervals each; phase ``p``
lasts ``T_p`` (a decision variable), so its intervals are ``h_p = T_p / N_p`` long. Decision
variables: the states at the ``K + 1`` nodes ``X (n, K+1)``, the inputs held over each interval
``U (m, K)`` (zero-order hold) and the durations ``T (P,)``. Continuity: ``X_{k+1} = Phi(X_k, U_k,
h_k)`` with ``Phi`` classical RK4 in ``substeps`` steps. Input limits are box constraints at every
interval. Path constraints go on :attr:`MultipleShooting.path_points`: the nodes and the inner RK4
substep states (``(n, K + 1 + K (substeps - 1))``), so they also hold inside every interval at
the substep spacing; :attr:`MultipleShooting.path_phase` says which phase each column is in.

Examples
--------
Minimum time of the double integrator from rest to rest over 1 m with ``|u| <= 1`` (the
bang-bang optimum is ``2 sqrt(d / a) = 2`` s):

>>> from flatpilot.optimal.models import double_integrator
>>> ocp = MultipleShooting(double_integrator(1, max_accel=1.0), [40])
>>> ocp.fix_state(0, [0.0, 0.0]); ocp.fix_state(-1, [1.0, 0.0])
>>> ocp.minimize(ocp.total_duration())
>>> solution = ocp.solve(durations=[3.0])
>>> bool(solution), round(solution.duration, 6)
(True, 2.0)
"""

from __future__ import annotations

import enum
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.optimal.models import OCPModel, casadi_module

__all__ = ["OCPStatus", "OCPSolution", "MultipleShooting"]

_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_INFEASIBLE = ("Infeasible_Problem_Detected",)


class OCPStatus(enum.Enum):
    """How a direct optimal-control solve ended."""

    SOLVED = "solved"
    INFEASIBLE = "infeasible"
    NOT_CONVERGED = "not converged"


@dataclass(frozen=True, eq=False)
class OCPSolution:
    """The result of :meth:`MultipleShooting.solve`; truthy only when solved.

    Attributes
    ----------
    status : OCPStatus
    message : str
        IPOPT's return status.
    times : numpy.ndarray, shape (K + 1,)
        Node times (s), from 0.
    states : numpy.ndarray, shape (K + 1, n)
        States at the nodes (the last iterate when not solved).
    inputs : numpy.ndarray, shape (K, m)
        Inputs held over each interval.
    durations : numpy.ndarray, shape (P,)
        Phase durations (s).
    phase_starts : numpy.ndarray, shape (P + 1,)
        Node index where each phase starts; the last entry is ``K``.
    objective : float
    constraint_violation : float
        Largest violation of any constraint at the returned iterate.
    iterations : int
    solve_time : float
        Wall time of the solve (s).
    """

    status: OCPStatus
    message: str
    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    durations: np.ndarray
    phase_starts: np.ndarray
    objective: float
    constraint_violation: float
    iterations: int
    solve_time: float

    def __bool__(self) -> bool:
        return self.status is OCPStatus.SOLVED

    @property
    def duration(self) -> float:
        """Total duration (s)."""
        return float(np.sum(self.durations))


class MultipleShooting:
    """A multiple-shooting transcription of ``x' = f(x, u)`` over phases with free durations.

    Parameters
    ----------
    model : OCPModel
        Dynamics and input limits.
    intervals : sequence of int
        ``N_p``, the number of shooting intervals of each phase (each at least 1).
    substeps : int, optional
        RK4 steps per shooting interval.
    duration_bounds : (float, float), optional
        Bounds on each phase duration (s).
    """

    def __init__(self, model: OCPModel, intervals: Sequence[int], *, substeps: int = 2,
                 duration_bounds: tuple[float, float] = (1e-3, 1e3)):
        if not isinstance(model, OCPModel):
            raise InvalidInput(f"model: expected OCPModel, got {type(model).__name__}")
        counts = [int(n) for n in intervals]
        if not counts or min(counts) < 1:
            raise InvalidInput(f"intervals: expected positive counts, got {list(intervals)!r}")
        if int(substeps) < 1:
            raise InvalidInput(f"substeps: expected a positive integer, got {substeps!r}")
        lo, hi = (check_positive("duration_bounds", b) for b in duration_bounds)
        if hi <= lo:
            raise InvalidInput(f"duration_bounds: need lower < upper, got {duration_bounds!r}")
        ca = self._ca = casadi_module()
        self.model, self.intervals, self.substeps = model, counts, int(substeps)
        self.phase_starts = np.concatenate([[0], np.cumsum(counts)]).astype(int)
        K, n, m = int(self.phase_starts[-1]), model.state_dim, model.input_dim
        self.opti = opti = ca.Opti()
        self.X, self.U, self.T = opti.variable(n, K + 1), opti.variable(m, K), opti.variable(len(counts))
        self._phase_of = np.repeat(np.arange(len(counts)), counts)
        h = ca.vertcat(*[self.T[p] / counts[p] for p in self._phase_of]).T
        step = self._step_function()
        ends, inner = step.map(K)(self.X[:, :-1], self.U, h)
        opti.subject_to(self.X[:, 1:] == ends)
        self.path_points = ca.horzcat(self.X, ca.reshape(inner, n, -1)) if self.substeps > 1 else self.X
        node_phase = np.append(self._phase_of, len(counts) - 1)
        self.path_phase = np.concatenate([node_phase, np.repeat(self._phase_of, self.substeps - 1)])
        for i in range(m):
            lower, upper = model.input_lower[i], model.input_upper[i]
            if np.isfinite(lower):
                opti.subject_to(self.U[i, :] >= lower)
            if np.isfinite(upper):
                opti.subject_to(self.U[i, :] <= upper)
        opti.subject_to(opti.bounded(lo, self.T, hi))
        self._objective = None

    # ---- building --------------------------------------------------------------------------------
    def _step_function(self):
        ca, f, n, m = self._ca, self.model.dynamics, self.model.state_dim, self.model.input_dim
        x, u, h = ca.SX.sym("x", n), ca.SX.sym("u", m), ca.SX.sym("h")
        dt, y, inner = h / self.substeps, x, []
        for i in range(self.substeps):
            if i:
                inner.append(y)
            k1 = f(y, u)
            k2 = f(y + 0.5 * dt * k1, u)
            k3 = f(y + 0.5 * dt * k2, u)
            k4 = f(y + dt * k3, u)
            y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        inner = ca.horzcat(*inner) if inner else ca.SX.zeros(n, 0)
        return ca.Function("rk4_step", [x, u, h], [y, ca.reshape(inner, -1, 1)])

    @property
    def node_count(self) -> int:
        """``K + 1``."""
        return int(self.phase_starts[-1]) + 1

    def fix_state(self, node: int, value, components=None) -> None:
        """Constrain (some components of) the state at ``node`` to ``value``.

        Parameters
        ----------
        node : int
            Node index; negative counts from the end.
        value : array_like
            The values, one per component.
        components : sequence of int, optional
            Which state components; all by default.
        """
        idx = list(range(self.model.state_dim)) if components is None else [int(c) for c in components]
        v = check_array("value", value, shape=(len(idx),))
        for i, vi in zip(idx, v):
            self.opti.subject_to(self.X[i, node] == float(vi))

    def total_duration(self):
        """The symbolic total duration ``sum_p T_p``."""
        return self._ca.sum1(self.T)

    def minimize(self, objective) -> None:
        """Set the (symbolic) objective."""
        self._objective = objective
        self.opti.minimize(objective)

    def interval_lengths(self):
        """Symbolic interval lengths ``h_k``, a (1, K) row."""
        return self._ca.vertcat(*[self.T[p] / self.intervals[p] for p in self._phase_of]).T

    # ---- solving ---------------------------------------------------------------------------------
    def solve(self, *, durations, states=None, inputs=None, max_iter: int = 3000, tol: float = 1e-8,
              verbose: bool = False) -> OCPSolution:
        """Solve with IPOPT from an initial guess.

        Parameters
        ----------
        durations : array_like, shape (P,)
            Initial phase durations (s).
        states : array_like, shape (K + 1, n), optional
            Initial node states; zeros by default.
        inputs : array_like, shape (K, m), optional
            Initial inputs; the middle of the input box (or zero) by default.
        max_iter : int, optional
            IPOPT iteration limit.
        tol : float, optional
            IPOPT's convergence tolerance.
        verbose : bool, optional
            Print IPOPT's iteration log.

        Returns
        -------
        OCPSolution
        """
        if self._objective is None:
            raise InvalidInput("objective: call minimize() before solve()")
        K, n, m = self.node_count - 1, self.model.state_dim, self.model.input_dim
        T0 = check_array("durations", durations, shape=(len(self.intervals),))
        X0 = np.zeros((K + 1, n)) if states is None else check_array("states", states, shape=(K + 1, n))
        if inputs is None:
            lo, hi = self.model.input_lower, self.model.input_upper
            U0 = np.tile(np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0), (K, 1))
        else:
            U0 = check_array("inputs", inputs, shape=(K, m))
        opti = self.opti
        opti.set_initial(self.T, T0)
        opti.set_initial(self.X, X0.T)
        opti.set_initial(self.U, U0.T)
        opti.solver("ipopt", {"print_time": False, "ipopt.sb": "yes"},
                    {"print_level": 5 if verbose else 0, "max_iter": int(max_iter), "tol": float(tol),
                     "acceptable_tol": 1e3 * float(tol)})
        start = _time.perf_counter()
        try:
            sol = opti.solve()
            values = sol.value
        except RuntimeError:
            values = opti.debug.value
        elapsed = _time.perf_counter() - start
        stats = opti.stats()
        message = str(stats.get("return_status", "unknown"))
        status = (OCPStatus.SOLVED if message in _SOLVED else
                  OCPStatus.INFEASIBLE if message in _INFEASIBLE else OCPStatus.NOT_CONVERGED)
        T = np.atleast_1d(np.asarray(values(self.T), dtype=float)).ravel()
        X = np.asarray(values(self.X), dtype=float).reshape(n, K + 1).T
        U = np.asarray(values(self.U), dtype=float).reshape(m, K).T
        h = np.repeat(T / np.asarray(self.intervals), self.intervals)
        times = np.concatenate([[0.0], np.cumsum(h)])
        violation = float(np.max(np.abs(np.asarray(values(opti.g)) - np.clip(
            np.asarray(values(opti.g)), np.asarray(values(opti.lbg)), np.asarray(values(opti.ubg))))))
        return OCPSolution(status, message, times, X, U, T, self.phase_starts.copy(),
                           float(values(self._objective)), violation, int(stats.get("iter_count", 0)), elapsed)

"""Mixed-integer back ends: SCIP through PySCIPOpt (MIQP) and HiGHS through highspy (MILP).

Both take a :class:`~flatpilot.teams.formulation.MixedIntegerProgram`, a time limit (s) and a
relative MIP gap, and return a :class:`SolverOutcome` whose :class:`TeamStatus` says how the
search ended. On a time limit the best solution found so far (the incumbent) is returned when
there is one.

SCIP handles the quadratic cost through one epigraph variable per term, ``z_g >= x_g' Q_g x_g``
(its objective must be linear), with its NLP-based heuristics off (:data:`NLP_HEURISTICS`); a
program's cost floors become rows on those epigraphs. HiGHS's MIP solver is linear only, so it
takes programs without quadratic terms. Both accept a start (an incumbent before the search) and
record their incumbent and bound over time.

Examples
--------
>>> import numpy as np, scipy.sparse as sp
>>> from flatpilot.teams.formulation import MixedIntegerProgram
>>> one_of_two = MixedIntegerProgram(c=np.array([1.0, 2.0]), quadratic=(),
...     A=sp.csr_matrix([[1.0, 1.0]]), row_lower=np.array([1.0]), row_upper=np.array([np.inf]),
...     lower=np.zeros(2), upper=np.ones(2), integrality=np.array([1, 1]), n_states=0)
>>> outcome = solve_program(one_of_two, "highs")
>>> outcome.status.name, outcome.x.round().astype(int).tolist(), outcome.objective
('OPTIMAL', [1, 0], 1.0)
"""

from __future__ import annotations

import contextlib
import enum
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, MissingDependency, SolverError, check_positive

__all__ = ["TeamStatus", "SolverOutcome", "solve_program", "SOLVERS", "OPTIMAL_GAP"]

#: The back ends by name.
SOLVERS = ("scip", "highs")
#: A relative gap at or below this counts as proven optimal.
OPTIMAL_GAP = 1e-4
#: Seconds between two progress records of a SCIP search without a new incumbent.
PROGRESS_EVERY = 1.0
#: SCIP heuristics that call the Ipopt NLP solver; switched off (the cost is a convex quadratic
#: under linear constraints, and Ipopt's bundled sparse solver can stall a long search).
NLP_HEURISTICS = ("subnlp", "nlpdiving", "mpec")


class TeamStatus(enum.Enum):
    """How a mixed-integer search ended; truthy for OPTIMAL and FEASIBLE_WITH_GAP."""

    OPTIMAL = "optimal"
    FEASIBLE_WITH_GAP = "feasible_with_gap"
    INFEASIBLE = "infeasible"
    TIMED_OUT = "timed_out"

    def __bool__(self) -> bool:
        return self in (TeamStatus.OPTIMAL, TeamStatus.FEASIBLE_WITH_GAP)


@dataclass(frozen=True, eq=False)
class SolverOutcome:
    """Result of one mixed-integer solve.

    Attributes
    ----------
    status : TeamStatus
    x : numpy.ndarray, shape (n,) or None
        Best solution found (the incumbent), None when there is none.
    objective : float
        Its cost (``inf`` without a solution).
    bound : float
        Best proven lower bound of the cost.
    gap : float
        Relative gap ``(objective - bound) / |objective|`` (``inf`` without a solution).
    seconds : float
        Wall-clock time of the solve (s), model building included.
    solver : str
    """

    status: TeamStatus
    x: np.ndarray | None
    objective: float
    bound: float
    gap: float
    seconds: float
    solver: str


def solve_program(program, solver: str = "scip", time_limit: float = 60.0, mip_gap: float = OPTIMAL_GAP,
                  verbose: bool = False, start=None, progress: list | None = None) -> SolverOutcome:
    """Solve a mixed-integer program with SCIP or HiGHS.

    Parameters
    ----------
    program : MixedIntegerProgram
    solver : {"scip", "highs"}
        SCIP accepts quadratic costs (MIQP); HiGHS only linear ones (MILP).
    time_limit : float
        Seconds before the search stops and returns its incumbent.
    mip_gap : float
        Relative gap at which the search stops (``OPTIMAL`` when at most :data:`OPTIMAL_GAP`,
        otherwise ``FEASIBLE_WITH_GAP``).
    verbose : bool
        Print the solver's log.
    start : numpy.ndarray, shape (n,), optional
        A feasible solution (a warm start, e.g. from
        :func:`~flatpilot.teams.planner.complete_start`): SCIP receives it as a partial solution
        and completes its own auxiliary variables (the cost epigraphs); HiGHS as its first
        incumbent (``Highs.setSolution``). Either keeps it when the limit comes first.
    progress : list, optional
        ``(seconds, incumbent, bound)`` tuples are appended to it as the search goes (at every
        new incumbent and at most every :data:`PROGRESS_EVERY` seconds otherwise; SCIP from its
        events, HiGHS from its MIP callbacks).

    Returns
    -------
    SolverOutcome

    Raises
    ------
    InvalidInput
        Unknown solver, non-positive limits, or a quadratic cost given to HiGHS.
    MissingDependency
        When PySCIPOpt (SCIP) or highspy (HiGHS) is not installed.
    SolverError
        When the solver stops for another reason (unbounded, numerical trouble).
    """
    if solver not in SOLVERS:
        raise InvalidInput(f"solver: expected one of {SOLVERS}, got {solver!r}")
    time_limit = check_positive("time_limit", time_limit)
    mip_gap = check_positive("mip_gap", mip_gap, allow_zero=True)
    if solver == "highs" and program.quadratic:
        raise InvalidInput("solver: HiGHS solves linear costs only; use cost='snap_l1' or solver='scip'")
    if solver == "scip":
        return _solve_scip(program, time_limit, mip_gap, verbose, start, progress)
    return _solve_highs(program, time_limit, mip_gap, verbose, start, progress)


def _status_with_solution(gap: float) -> TeamStatus:
    return TeamStatus.OPTIMAL if gap <= OPTIMAL_GAP else TeamStatus.FEASIBLE_WITH_GAP


def _relative_gap(objective: float, bound: float) -> float:
    return max(0.0, objective - bound) / max(abs(objective), 1e-9)


def _solve_highs(program, time_limit, mip_gap, verbose, initial=None, progress=None) -> SolverOutcome:
    try:
        import highspy
    except ImportError:
        raise MissingDependency("solver 'highs' needs highspy: pip install highspy") from None
    start = time.perf_counter()
    highs = highspy.Highs()
    highs.setOptionValue("output_flag", bool(verbose))
    highs.setOptionValue("time_limit", float(time_limit))
    highs.setOptionValue("mip_rel_gap", float(mip_gap))
    highs.passModel(_highs_model(highspy, program))
    if initial is not None:
        highs.setSolution(program.n_variables, np.arange(program.n_variables, dtype=np.int32),
                          np.asarray(initial, dtype=float))
    if progress is not None:
        _record_highs_progress(highs, highspy, progress, start)
    highs.run()
    seconds = time.perf_counter() - start
    status, info = highs.getModelStatus(), highs.getInfo()
    if progress is not None:
        progress.append((seconds, float(info.objective_function_value), float(info.mip_dual_bound)))
    if status == highspy.HighsModelStatus.kInfeasible:
        return SolverOutcome(TeamStatus.INFEASIBLE, None, np.inf, np.inf, np.inf, seconds, "highs")
    if status not in (highspy.HighsModelStatus.kOptimal, highspy.HighsModelStatus.kTimeLimit,
                      highspy.HighsModelStatus.kInterrupt):
        raise SolverError(f"HiGHS stopped without an answer: {highs.modelStatusToString(status)}")
    bound = float(info.mip_dual_bound) if program.n_binaries else float(info.objective_function_value)
    if info.primal_solution_status != 2:                          # 2: a feasible solution
        return SolverOutcome(TeamStatus.TIMED_OUT, None, np.inf, bound, np.inf, seconds, "highs")
    x = np.array(highs.getSolution().col_value)
    objective = float(info.objective_function_value)
    gap = _relative_gap(objective, bound)
    finished = status == highspy.HighsModelStatus.kOptimal
    return SolverOutcome(_status_with_solution(gap) if finished else TeamStatus.TIMED_OUT,
                         x, objective, bound, gap, seconds, "highs")


def _highs_model(highspy, program):
    """The program as a ``highspy.HighsLp`` (column-wise matrix, infinite bounds as HiGHS's infinity)."""
    def finite(v):
        return np.clip(np.asarray(v, dtype=float), -highspy.kHighsInf, highspy.kHighsInf)

    A = program.A.tocsc()
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = A.shape[1], A.shape[0]
    lp.col_cost_ = np.asarray(program.c, dtype=float)
    lp.col_lower_, lp.col_upper_ = finite(program.lower), finite(program.upper)
    lp.row_lower_, lp.row_upper_ = finite(program.row_lower), finite(program.row_upper)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = A.indptr, A.indices, A.data
    kinds = (highspy.HighsVarType.kContinuous, highspy.HighsVarType.kInteger)
    lp.integrality_ = [kinds[int(k)] for k in program.integrality]
    return lp


def _record_highs_progress(highs, highspy, progress, start) -> None:
    """Append ``(seconds, incumbent, bound)`` from HiGHS's MIP callbacks (throttled as SCIP's)."""
    def record(callback_type, message, data_out, data_in, user_data):
        now = time.perf_counter() - start
        new_best = callback_type == highspy.cb.HighsCallbackType.kCallbackMipImprovingSolution
        if new_best or not progress or now - progress[-1][0] >= PROGRESS_EVERY:
            progress.append((now, float(data_out.objective_function_value), float(data_out.mip_dual_bound)))

    highs.setCallback(record, None)
    highs.startCallback(highspy.cb.HighsCallbackType.kCallbackMipImprovingSolution)
    highs.startCallback(highspy.cb.HighsCallbackType.kCallbackMipInterrupt)


def _solve_scip(program, time_limit, mip_gap, verbose, initial=None, progress=None) -> SolverOutcome:
    try:
        import pyscipopt
    except ImportError:
        raise MissingDependency("solver 'scip' needs PySCIPOpt: pip install pyscipopt") from None
    start = time.perf_counter()
    with _c_stdout_silenced(not verbose):
        model = pyscipopt.Model()
        model.hideOutput(not verbose)
        x = _scip_variables(model, program)
        _scip_rows(model, program, x, pyscipopt.quicksum)
        _scip_objective(model, program, x, pyscipopt.quicksum)
        model.setParam("limits/time", max(time_limit - (time.perf_counter() - start), 1e-3))
        model.setParam("limits/gap", mip_gap)
        for heuristic in NLP_HEURISTICS:
            model.setParam(f"heuristics/{heuristic}/freq", -1)
        if initial is not None:
            partial = model.createPartialSol()
            for variable, value in zip(x, initial):
                model.setSolVal(partial, variable, float(value))
            model.addSol(partial)
        if progress is not None:
            _record_progress(model, pyscipopt, progress, start)
        model.optimize()
        if progress is not None:
            progress.append((time.perf_counter() - start, float(model.getPrimalbound()), float(model.getDualbound())))
    seconds = time.perf_counter() - start
    status = model.getStatus()
    if status == "infeasible":
        return SolverOutcome(TeamStatus.INFEASIBLE, None, np.inf, np.inf, np.inf, seconds, "scip")
    if status in ("unbounded", "inforunbd"):
        raise SolverError(f"SCIP stopped with status {status!r}")
    if model.getNSols() == 0:
        return SolverOutcome(TeamStatus.TIMED_OUT, None, np.inf, float(model.getDualbound()), np.inf, seconds, "scip")
    best = model.getBestSol()
    values = np.array([model.getSolVal(best, v) for v in x])
    objective, bound = float(model.getSolObjVal(best)), float(model.getDualbound())
    gap = _relative_gap(objective, bound)
    finished = status in ("optimal", "gaplimit")
    return SolverOutcome(_status_with_solution(gap) if finished else TeamStatus.TIMED_OUT,
                         values, objective, bound, gap, seconds, "scip")


def _record_progress(model, pyscipopt, progress, start) -> None:
    """Append ``(seconds, incumbent, bound)`` at new incumbents and solved nodes (throttled)."""

    class Recorder(pyscipopt.Eventhdlr):
        def eventinit(self):
            for kind in (pyscipopt.SCIP_EVENTTYPE.BESTSOLFOUND, pyscipopt.SCIP_EVENTTYPE.NODESOLVED):
                self.model.catchEvent(kind, self)

        def eventexec(self, event):
            now = time.perf_counter() - start
            new_best = event.getType() == pyscipopt.SCIP_EVENTTYPE.BESTSOLFOUND
            if new_best or not progress or now - progress[-1][0] >= PROGRESS_EVERY:
                progress.append((now, float(self.model.getPrimalbound()), float(self.model.getDualbound())))

    model.includeEventhdlr(Recorder(), "flatpilot_progress", "records incumbent and bound over time")


def _scip_variables(model, program) -> list:
    def finite(v):
        return None if not np.isfinite(v) else float(v)

    return [model.addVar(vtype="B" if kind else "C", lb=finite(lo), ub=finite(hi))
            for lo, hi, kind in zip(program.lower, program.upper, program.integrality)]


def _scip_rows(model, program, x, quicksum) -> None:
    A = program.A
    for r in range(A.shape[0]):
        lo, hi = program.row_lower[r], program.row_upper[r]
        s, e = A.indptr[r], A.indptr[r + 1]
        expr = quicksum(float(a) * x[i] for a, i in zip(A.data[s:e], A.indices[s:e]))
        if lo == hi:
            model.addCons(expr == float(lo))
        elif np.isfinite(lo):
            model.addCons(expr >= float(lo))
        else:
            model.addCons(expr <= float(hi))


def _scip_objective(model, program, x, quicksum) -> None:
    terms = [float(c) * x[i] for i, c in enumerate(program.c) if c]
    epigraphs = []
    for cols, weight in program.quadratic:
        epigraph = model.addVar(vtype="C", lb=0.0)
        model.addCons(quicksum(float(weight[a, b]) * x[cols[a]] * x[cols[b]]
                               for a in range(len(cols)) for b in range(len(cols)) if weight[a, b]) <= epigraph)
        epigraphs.append(epigraph)
    for indices, lower in program.cost_floors:                    # one robot's cost >= its proven floor
        model.addCons(quicksum(epigraphs[i] for i in indices) >= float(lower))
    model.setObjective(quicksum(terms + epigraphs), "minimize")


@contextlib.contextmanager
def _c_stdout_silenced(silence: bool):
    """Send file descriptors 1 and 2 to the null device: SCIP's LP solver prints notes there directly."""
    if not silence:
        yield
        return
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        os.dup2(null.fileno(), 2)
        try:
            yield
        finally:
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)

"""Plan a team: solve the mixed-integer program, check between the samples, refine, repeat.

:func:`plan_team` solves the program of :mod:`flatpilot.teams.formulation` (every step's chord
kept clear), then checks the continuous trajectories (:func:`~flatpilot.teams.checking.find_violations`,
tolerance half the clearance). Where a box still cuts a corner it inserts the worst time of that
step into the time grid of that robot and obstacle (or pair, or the bounds), which splits the
step's interval in two, and solves again, until the trajectories are clear or
``max_refinements`` rounds were added (then the plan is returned with its ``violations``).

With ``floors`` each robot is first planned alone and its proven cost bound added to the team's
program (:func:`robot_cost_floors`); with ``warm_start`` the prioritized plan is the search's
first incumbent (both back ends).

``INFEASIBLE`` means the program has no solution; since it keeps chords clear and limits
velocity and acceleration at the knots, that can happen slightly before the continuous problem
becomes impossible.

Examples
--------
>>> from flatpilot.world import Bounds, Box
>>> from flatpilot.teams import TeamRobot, TeamProblem, plan_team
>>> problem = TeamProblem(Bounds([0, 0, 0], [4, 2, 2]), [Box([1.8, 0.5, 0], [2.2, 1.5, 2])],
...                       [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=0.5)
>>> plan = plan_team(problem, solver="highs", time_limit=20)
>>> plan.status.name, bool(plan), plan.trajectories[0].flat_outputs([2.0]).shape
('OPTIMAL', True, (1, 18))
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_positive
from flatpilot.teams.checking import find_violations
from flatpilot.teams.formulation import Samples, build_program, default_samples, layout, split_solution
from flatpilot.teams.solvers import OPTIMAL_GAP, TeamStatus, solve_program

__all__ = ["TeamPlan", "plan_team", "prioritized_start", "complete_start", "polish_start", "improve_start",
           "robot_cost_floors", "COST_OF_SOLVER"]

#: Relative amount by which :func:`robot_cost_floors` lowers each proven bound (solver tolerance).
FLOOR_MARGIN = 1e-6
#: A bound at or below ``-NO_BOUND`` is a solver's "no bound proven yet" (SCIP's infinity).
NO_BOUND = 1e19
#: The cost each back end minimizes: SCIP the squared snap (MIQP), HiGHS its L1 norm (MILP).
COST_OF_SOLVER = {"scip": "snap_squared", "highs": "snap_l1"}


@dataclass(frozen=True, eq=False)
class TeamPlan:
    """Outcome of :func:`plan_team`; truthy when it has trajectories and they are clear.

    Attributes
    ----------
    problem : TeamProblem
    status : TeamStatus
        How the last solve ended.
    trajectories : tuple of Trajectory or None
        One per robot (reference protocol: ``duration``, ``flat_outputs(t) -> (K, 18)``); the
        incumbent on a time-out; None when no solution was found.
    states : numpy.ndarray, shape (R, K + 1, 15) or None
        Knot states ``[p, v, a, j, s]`` (m, m/s, m/s^2, m/s^3, m/s^4).
    crackles : numpy.ndarray, shape (R, K, 3) or None
        Crackle (fifth derivative) on each step (m/s^5).
    cost : float
        The solver's objective: ``integral |snap|^2 dt`` (m^2/s^7, SCIP) or
        ``h sum_k |s_k|_1`` (m/s^3, HiGHS, an upper bound of ``integral |snap|_1 dt``), summed
        over robots.
    snap_cost : float
        ``integral |snap|^2 dt`` summed over robots whatever the solver (m^2/s^7).
    gap : float
        Relative MIP gap of the last solve.
    solver : str
    seconds : float
        Total wall-clock time of all solves (s).
    rounds : int
        Number of solves (1 + refinement rounds).
    n_binaries : int
        Binaries in the last program.
    violations : tuple of Violation
        Places the last trajectories still come within the tolerance (empty when clear).
    """

    problem: object
    status: TeamStatus
    trajectories: tuple | None
    states: np.ndarray | None
    crackles: np.ndarray | None
    cost: float
    snap_cost: float
    gap: float
    solver: str
    seconds: float
    rounds: int
    n_binaries: int
    violations: tuple = ()

    def __bool__(self) -> bool:
        return self.trajectories is not None and not self.violations

    @property
    def clear(self) -> bool:
        """Whether the continuous check found no violation (False without trajectories)."""
        return bool(self)

    def positions(self, t) -> np.ndarray:
        """Every robot's planned position at times ``t`` (K,) (s): shape (R, K, 3) (m)."""
        if self.trajectories is None:
            raise InvalidInput(f"plan has no trajectories (status {self.status.name})")
        return np.stack([traj.evaluate(np.atleast_1d(np.asarray(t, dtype=float))) for traj in self.trajectories])

    def summary(self) -> dict:
        """JSON-friendly numbers: status, cost, snap_cost, gap, seconds, rounds, n_binaries, violations."""
        return {"status": self.status.value, "solver": self.solver, "cost": self.cost, "snap_cost": self.snap_cost,
                "gap": self.gap, "seconds": self.seconds, "rounds": self.rounds, "n_binaries": self.n_binaries,
                "violations": len(self.violations), "clear": self.clear}


def plan_team(problem, *, solver: str = "scip", time_limit: float = 60.0, mip_gap: float = OPTIMAL_GAP,
              max_refinements: int = 6, chords: bool = True, verbose: bool = False,
              warm_start: bool = False, floors: bool = False, local_search: bool = False) -> TeamPlan:
    """Mixed-integer trajectories for every robot of ``problem``, checked between the samples.

    Parameters
    ----------
    problem : TeamProblem
    solver : {"scip", "highs"}
        ``"scip"``: MIQP, integral of the squared snap (Mellinger et al.'s cost);
        ``"highs"``: MILP, integral of the snap's L1 norm.
    time_limit : float
        Total seconds for all solves; the last one stops at what is left and returns its
        incumbent (status ``TIMED_OUT``).
    mip_gap : float
        Relative gap at which each solve stops.
    max_refinements : int
        Rounds of added samples before giving up on a corner that is still cut.
    chords : bool
        Keep each step's chord clear (binaries shared by its two ends, the default), or impose
        avoidance at the knots only (the seed's formulation; corners are then cut more often
        and refinement adds the sample times).
    verbose : bool
        Print the solver's log.
    warm_start : bool
        Before the team's solve, plan the robots one at a time in order, each around the ones
        before it (:func:`prioritized_start`), and give that plan to the solver as a start. Its
        time (at most a quarter of ``time_limit``) counts against ``time_limit``.
    floors : bool
        Before the team's solve, bound each robot's cost from below by solving it alone
        (:func:`robot_cost_floors`, at most a quarter of ``time_limit``) and add
        ``cost_r >= floor_r`` to the team's program: the same optimum, a far better bound.
    local_search : bool
        With ``warm_start``: improve the prioritized plan before the team's solve, by the local
        search over pairs of robots of :func:`improve_start` (at most another quarter of
        ``time_limit``). The prioritized plan is always polished (:func:`polish_start`).

    Returns
    -------
    TeamPlan
        Truthy when it has trajectories and they are clear at every time.
    """
    if solver not in COST_OF_SOLVER:
        raise InvalidInput(f"solver: expected one of {sorted(COST_OF_SOLVER)}, got {solver!r}")
    time_limit = check_positive("time_limit", time_limit)
    if not isinstance(max_refinements, (int, np.integer)) or max_refinements < 0:
        raise InvalidInput(f"max_refinements: expected a non-negative integer, got {max_refinements!r}")
    deadline = time.perf_counter() + time_limit
    samples, round_, begin = default_samples(problem, chords), 1, time.perf_counter()
    cost_floors = robot_cost_floors(problem, solver, time_limit / 4, chords) if floors else None
    if cost_floors is not None and np.isposinf(cost_floors).any():         # a robot alone has no plan
        return TeamPlan(problem, TeamStatus.INFEASIBLE, None, None, None, np.inf, np.inf, np.inf, solver,
                        time.perf_counter() - begin, 0, 0)
    start = _warm_start(problem, time_limit, chords, local_search) if warm_start else None
    spent = time.perf_counter() - begin
    while True:
        program = build_program(problem, samples, COST_OF_SOLVER[solver], cost_floors)
        initial = complete_start(program, start) if start is not None and round_ == 1 else None
        outcome = solve_program(program, solver, max(deadline - time.perf_counter(), 1e-3), mip_gap, verbose, initial)
        spent += outcome.seconds
        plan = _plan_from(problem, outcome, program, spent, round_)
        out_of_time = outcome.status is TeamStatus.TIMED_OUT or time.perf_counter() >= deadline
        if plan.trajectories is None or not plan.violations or round_ > max_refinements or out_of_time:
            return plan
        _add_samples(samples, plan.violations)
        round_ += 1


def _warm_start(problem, time_limit, chords, local_search):
    """The prioritized plan, polished (and improved by the local search), as state variables."""
    states = prioritized_start(problem, time_limit / 4, chords)
    if states is None:
        return None
    program = build_program(problem, default_samples(problem, chords), COST_OF_SOLVER["highs"])
    x = complete_start(program, states)
    if x is None:
        return states
    x = improve_start(program, x, time_limit / 4) if local_search else polish_start(program, x)
    return x[:program.n_states]


def prioritized_start(problem, time_limit: float = 20.0, chords: bool = True, mip_gap: float = 0.05):
    """A feasible plan for a warm start: robot ``r`` planned around robots ``0 .. r - 1``, fixed.

    Each robot's program holds only the robots before it (their states fixed by their bounds)
    and is solved by HiGHS (the MILP has the MIQP's constraints, so its plans are feasible for
    both) to ``mip_gap`` or an equal share of what is left of ``time_limit``, keeping its incumbent,
    whose trajectory is then polished for the faces it chose (:func:`polish_start`).

    Parameters
    ----------
    problem : TeamProblem
    time_limit : float
        Seconds for all the robots together.
    chords : bool
        As :func:`plan_team`.
    mip_gap : float
        Relative gap at which each robot's search stops.

    Returns
    -------
    numpy.ndarray, shape (n_states,) or None
        The state variables of the team's program (:func:`~flatpilot.teams.formulation.layout`),
        None when a robot found no plan in its share.
    """
    from dataclasses import replace

    per_robot = layout(problem)[0]
    fixed = np.zeros(0)
    deadline = time.perf_counter() + time_limit
    for r in range(problem.n_robots):
        sub = replace(problem, robots=problem.robots[:r + 1])
        program = _with_states_fixed(build_program(sub, default_samples(sub, chords), COST_OF_SOLVER["highs"]), fixed)
        outcome = solve_program(program, "highs", max((deadline - time.perf_counter()) / (problem.n_robots - r), 1e-3),
                                mip_gap)
        if outcome.x is None:
            return None
        x = polish_start(program, outcome.x)                      # its best trajectory for the faces it chose
        fixed = np.concatenate([fixed, x[r * per_robot:(r + 1) * per_robot]])
    return fixed


def robot_cost_floors(problem, solver: str = "highs", time_limit: float = 20.0, chords: bool = True) -> np.ndarray:
    """A proven lower bound of each robot's cost in any plan of the team: its cost planned alone.

    Robot ``r``'s part of a team solution is a solution of ``r``'s program alone (the same
    dynamics, bounds and obstacle samples, without the other robots), so its cost is at least
    that program's optimum, and at least the solver's proven (dual) bound of it, reached or not.

    Parameters
    ----------
    problem : TeamProblem
    solver : {"scip", "highs"}
        The back end, and with it the cost form (:data:`COST_OF_SOLVER`).
    time_limit : float
        Seconds for all the robots together, shared equally.
    chords : bool
        As :func:`plan_team`.

    Returns
    -------
    numpy.ndarray, shape (R,)
        Each robot's floor; ``inf`` for a robot that has no plan even alone (the team has none),
        ``-inf`` where the search proved no bound in its share. Each bound is lowered by
        :data:`FLOOR_MARGIN` relative, below the solvers' tolerances, so that it cannot cut the
        team's optimum by a rounding error.
    """
    from dataclasses import replace

    floors = np.full(problem.n_robots, -np.inf)
    deadline = time.perf_counter() + check_positive("time_limit", time_limit)
    for r, robot in enumerate(problem.robots):
        alone = replace(problem, robots=(robot,))
        share = max((deadline - time.perf_counter()) / (problem.n_robots - r), 1e-3)
        outcome = solve_program(build_program(alone, default_samples(alone, chords), COST_OF_SOLVER[solver]),
                                solver, share, OPTIMAL_GAP)
        if outcome.status is TeamStatus.INFEASIBLE:
            floors[r] = np.inf
        elif outcome.bound > -NO_BOUND:                           # SCIP reports "none yet" as -1e20
            floors[r] = outcome.bound
    return floors - FLOOR_MARGIN * np.abs(np.where(np.isfinite(floors), floors, 0.0))


def complete_start(program, states) -> np.ndarray | None:
    """A whole solution vector of ``program`` from its state variables.

    Parameters
    ----------
    program : MixedIntegerProgram
        The team's program.
    states : numpy.ndarray, shape (n_states,)
        Values of its state variables (e.g. from :func:`prioritized_start`).

    Returns
    -------
    numpy.ndarray, shape (n,) or None
        The states with binaries (and the L1 cost's variables) chosen by HiGHS with the states
        fixed; None when the states admit no feasible binaries.
    """
    return _solve_fixed(program, states, 10.0, 0.05).x


def polish_start(program, x) -> np.ndarray:
    """The best solution of ``program`` with the binaries of ``x`` kept: a linear program.

    With every binary fixed, each obstacle sample keeps its face and each pair its separating
    half-space: the sides on which robots pass obstacles and each other, and the order in which
    they pass, stay as in ``x``; only the trajectories move. What is left is convex (linear with
    the L1 cost), and ``x`` is one of its solutions, so the result costs at most what ``x`` does.

    Parameters
    ----------
    program : MixedIntegerProgram
        A linear program (``cost="snap_l1"``); quadratic terms are not taken into account.
    x : numpy.ndarray, shape (n,)
        A feasible solution of ``program`` (e.g. from :func:`complete_start`).

    Returns
    -------
    numpy.ndarray, shape (n,)
        The polished solution (``x`` itself when the linear program fails).
    """
    from dataclasses import replace

    binaries = program.integrality == 1
    lower, upper = program.lower.copy(), program.upper.copy()
    lower[binaries] = upper[binaries] = np.round(x[binaries])
    fixed = replace(program, quadratic=(), lower=lower, upper=upper, integrality=np.zeros_like(program.integrality))
    outcome = solve_program(fixed, "highs", 30.0)
    return outcome.x if outcome.x is not None and program.c @ outcome.x <= program.c @ x else np.asarray(x)


def improve_start(program, x, time_limit: float = 20.0, share: float = 3.0) -> np.ndarray:
    """A cheaper solution of ``program`` near ``x``: a local search over pairs of robots.

    Each neighbourhood fixes some binaries at their values in the incumbent and lets HiGHS search
    the others, started from the incumbent, for ``share`` seconds: first every pair binary with
    the obstacle faces kept (who passes whom, and on which side, each robot's route and the
    steps it spends in each free region kept), then, for each pair of robots in turn, every
    binary that involves either of them (the two may reorder their passages and move their
    detours; the other robots keep their faces). An improvement is polished
    (:func:`polish_start`) and becomes the incumbent. The rounds go on until ``time_limit`` or
    a round without improvement. Every incumbent is a solution of ``program``.

    Parameters
    ----------
    program : MixedIntegerProgram
        A linear program (``cost="snap_l1"``).
    x : numpy.ndarray, shape (n,)
        A feasible solution of ``program``.
    time_limit : float
        Seconds for the whole search.
    share : float
        Seconds per neighbourhood (at most what is left).

    Returns
    -------
    numpy.ndarray, shape (n,)
        The best solution found, ``x`` polished at least.
    """
    from dataclasses import replace

    deadline = time.perf_counter() + check_positive("time_limit", time_limit)
    share = check_positive("share", share)
    binaries = program.integrality == 1
    best = polish_start(program, x)
    improved = True
    while improved and time.perf_counter() < deadline:
        improved = False
        for free in _neighbourhoods(program):
            left = deadline - time.perf_counter()
            if left <= 0:
                break
            kept = binaries & ~free
            lower, upper = program.lower.copy(), program.upper.copy()
            lower[kept] = upper[kept] = np.round(best[kept])
            outcome = solve_program(replace(program, lower=lower, upper=upper), "highs", min(share, left), 1e-3,
                                    start=best)
            if outcome.x is not None and outcome.objective < program.c @ best * (1 - 1e-6):
                best, improved = polish_start(program, outcome.x), True
    return best


def _neighbourhoods(program) -> list:
    """Masks of the binaries a local search frees: every pair binary (the obstacle faces kept),
    then for each pair of robots the binaries that involve either of them."""
    robots = sorted({r for key, _, _ in program.switch_groups for r in key[1:]})
    every_pair = np.zeros(program.n_variables, dtype=bool)
    for key, binaries, _ in program.switch_groups:
        every_pair[binaries] = key[0] == "pair"
    masks = [every_pair] if every_pair.any() else []
    for a, i in enumerate(robots):
        for j in robots[a + 1:]:
            mask = np.zeros(program.n_variables, dtype=bool)
            for key, binaries, _ in program.switch_groups:
                if set(key[1:]) & {i, j}:
                    mask[binaries] = True
            if not any(np.array_equal(mask, seen) for seen in masks):
                masks.append(mask)
    return masks


def _with_states_fixed(program, fixed):
    """``program`` with its first ``fixed.size`` variables held at ``fixed`` and no quadratic terms."""
    from dataclasses import replace

    lower, upper = program.lower.copy(), program.upper.copy()
    lower[:fixed.size] = upper[:fixed.size] = fixed
    return replace(program, quadratic=(), lower=lower, upper=upper)


def _solve_fixed(program, fixed, time_limit, mip_gap):
    return solve_program(_with_states_fixed(program, fixed), "highs", max(time_limit, 1e-3), mip_gap)


def _plan_from(problem, outcome, program, seconds, rounds) -> TeamPlan:
    n_binaries = program.n_binaries
    if outcome.x is None:
        return TeamPlan(problem, outcome.status, None, None, None, np.inf, np.inf, outcome.gap, outcome.solver,
                        seconds, rounds, n_binaries)
    states, crackles = split_solution(problem, outcome.x)
    trajectories = tuple(_trajectory(problem, s, c) for s, c in zip(states, crackles))
    violations = find_violations(problem, trajectories, states, crackles, tolerance=_tolerance(problem))
    snap_cost = sum(traj.cost for traj in trajectories)
    return TeamPlan(problem, outcome.status, trajectories, states, crackles, outcome.objective, snap_cost,
                    outcome.gap, outcome.solver, seconds, rounds, n_binaries, tuple(violations))


def _tolerance(problem) -> float:
    return problem.clearance / 2 if problem.clearance > 0 else 1e-3


def _trajectory(problem, states, crackles):
    """One robot's piecewise quintic, ``sum_m h^m x^(m)_k / m! s^m`` on step ``k`` (``x^(5)`` the crackle)."""
    from flatpilot.trajectory import PiecewisePolynomial, Trajectory

    h, K = problem.time_step, problem.n_steps
    scale = (h ** np.arange(6) / np.array([1.0, 1.0, 2.0, 6.0, 24.0, 120.0]))[None, :, None]
    derivatives = np.concatenate([states[:-1].reshape(K, 5, 3), crackles[:, None, :]], axis=1)   # (K, 6, 3)
    snap = states[:, 12:15]
    cost = float(h / 3 * np.sum(snap[:-1] ** 2 + snap[:-1] * snap[1:] + snap[1:] ** 2))
    return Trajectory(PiecewisePolynomial(np.full(K, h), derivatives * scale, cost=cost, order=4))


def _add_samples(samples: Samples, violations) -> None:
    for v in violations:
        if v.kind == "obstacle":
            samples.refine("obstacle", (v.robots[0], v.obstacle), v.time)
        elif v.kind == "robots":
            samples.refine("pair", v.robots, v.time)
        else:
            samples.refine("bounds", v.robots[0], v.time)

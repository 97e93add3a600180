"""The mixed-integer program of a team plan (Mellinger, Kushleyev & Kumar, ICRA 2012).

Each robot ``r`` is a chain of five integrators per axis: the state at knot ``k`` is
``x_rk = [p, v, a, j, s]`` (m, m/s, m/s^2, m/s^3, m/s^4; 15 numbers) and the crackle ``c_rk``
(m/s^5, 3 numbers) is constant on step ``[t_k, t_k + h]``. Then the position is a quintic on
every step, continuous with its derivatives up to snap (what SE(3) control needs),

    p(t_k + tau) = p_k + tau v_k + tau^2/2 a_k + tau^3/6 j_k + tau^4/24 s_k + tau^5/120 c_k,

linear in the unknowns at any time. The snap is linear on each step, so the snap cost is exact,
``integral |snap|^2 dt = sum_k h/3 (|s_k|^2 + s_k . s_{k+1} + |s_{k+1}|^2)`` (MIQP), and its L1
form ``h sum_k |s_k|_1`` (MILP) bounds ``integral |snap|_1 dt`` from above (equal when no snap
component changes sign within a step).

Constraints
-----------
- dynamics between knots (exact), start and goal at rest (fixed knots 0 and K);
- at every knot: each velocity and acceleration component within its bound, and the position
  inside :meth:`TeamProblem.reachable_box` (the bounds shrunk by the box and the clearance, cut by
  ``max_speed`` times the time from the start and to the goal);
- an **obstacle sample** ``(r, o, [t_a, t_b])``: one binary ``b_f`` per face of obstacle ``o``,
  shared by both times ``t`` of the interval, and

      a_f . p_r(t) >= b'_f - M_f b_f   (t = t_a, t_b),   sum_f b_f <= F - 1,

  with ``b'_f`` the face offset by robot ``r``'s box and the clearance
  (:meth:`ConvexPolyhedron.offset_halfspaces`) and ``M_f = b'_f - min a_f . p`` over the robot's
  reachable boxes on the interval, the smallest constant that lets ``b_f = 1`` switch the face
  off. One face separates both ends, so the chord between them is clear too (the seed's
  per-time-step constraint, made to hold on the step's chord rather than at one instant);
- a **pair sample** ``(i, j, [t_a, t_b])``: six binaries, one per separating half-space
  ``+-(p_i - p_j)_d >= h_i,d + h_j,d + clearance - M b`` (``d`` = x, y, z), shared by both
  times, at most five of them on, with ``M`` again from the reachable boxes;
- at a sample time between knots, the position is also kept inside the reachable box there.

By default every step ``[t_k, t_{k+1}]`` is an interval; refinement
(:mod:`flatpilot.teams.planner`) splits an interval where a corner is still cut. With
``Samples.chords = False`` each sample time has its own binaries instead (the seed's
formulation: constraints at the sample times only), and refinement adds sample times.

Samples whose binaries cannot matter (the reachable box misses the offset obstacle, or the two
reachable boxes are already apart) are left out, and so are faces no reachable position can
satisfy (a face against the bounds); a single remaining face is imposed without a binary.

Examples
--------
>>> from flatpilot.world import Bounds, Box
>>> from flatpilot.teams.problem import TeamRobot, TeamProblem
>>> problem = TeamProblem(Bounds([0, 0, 0], [4, 2, 2]), [Box([1.8, 0.5, 0], [2.2, 1.5, 2])],
...                       [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=0.5)
>>> program = build_program(problem, default_samples(problem))
>>> program.n_binaries      # 4 faces (not the top and bottom: the box is room high) on 6 steps
24
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from flatpilot.errors import InvalidInput

__all__ = ["STATE_SIZE", "COSTS", "Samples", "MixedIntegerProgram", "build_program", "default_samples", "layout",
           "split_solution"]

#: Numbers in a robot's knot state ``[p, v, a, j, s]``.
STATE_SIZE = 15
#: ``m!`` for ``m = 0 .. 5``.
_FACTORIALS = np.array([1.0, 1.0, 2.0, 6.0, 24.0, 120.0])
#: The two cost forms: integral of the squared snap (MIQP) or of its L1 norm (MILP).
COSTS = ("snap_squared", "snap_l1")


@dataclass
class Samples:
    """The time grids on which avoidance is imposed, one per robot-obstacle pair and robot pair.

    With ``chords`` (the default), consecutive times ``t_a < t_b`` of a grid share one set of
    binaries: one face (or one separating half-space) must hold at both, so the chord between
    the two positions is clear. Without, every time has its own binaries (the constraints hold
    at the sample times only, as in the seed's formulation).

    Attributes
    ----------
    obstacle : dict of (int, int) to list of float
        ``(robot, obstacle)`` to its sorted sample times (s).
    pair : dict of (int, int) to list of float
        ``(robot i, robot j)``, ``i < j``, to its sorted sample times (s).
    bounds : dict of int to list of float
        Robot to extra times (s) at which its position is kept inside the reachable box.
    chords : bool
        Whether consecutive times share binaries.
    """

    obstacle: dict = field(default_factory=dict)
    pair: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)
    chords: bool = True

    def groups(self, grid) -> list[tuple]:
        """The time tuples that share binaries: consecutive pairs with chords, else single times."""
        return list(zip(grid[:-1], grid[1:])) if self.chords else [(t,) for t in grid]

    def refine(self, kind: str, key, t: float) -> None:
        """Insert time ``t`` (s) into the grid of ``key`` (``kind`` obstacle, pair or bounds)."""
        grid = getattr(self, kind).setdefault(key, [])
        if not any(abs(t - s) <= 1e-9 for s in grid):
            grid.append(float(t))
            grid.sort()

    def __len__(self) -> int:
        return sum(len(g) for part in (self.obstacle, self.pair, self.bounds) for g in part.values())


@dataclass(frozen=True, eq=False)
class MixedIntegerProgram:
    """``min c . x + sum_g x_g' Q_g x_g`` s.t. ``row_lower <= A x <= row_upper``, ``lower <= x <= upper``.

    Attributes
    ----------
    c : numpy.ndarray, shape (n,)
        Linear cost weights.
    quadratic : tuple of (numpy.ndarray (m,), numpy.ndarray (m, m))
        Convex quadratic terms: the variables ``x_g`` of each and its positive semidefinite
        ``Q_g``; empty for a linear program.
    A : scipy.sparse.csr_matrix, shape (m, n)
    row_lower, row_upper : numpy.ndarray, shape (m,)
        Row bounds; every row is an equality or one-sided (the other side infinite).
    lower, upper : numpy.ndarray, shape (n,)
        Variable bounds (``+-inf`` when free).
    integrality : numpy.ndarray of int, shape (n,)
        1 for binaries, 0 for continuous variables.
    n_states : int
        Variables ``[0, n_states)`` hold the robots' knot states and crackles (see :func:`layout`).
    cost_floors : tuple of (numpy.ndarray of int, float)
        Quadratic programs only: ``(terms, lower)`` pairs, the indices into ``quadratic`` of one
        robot's terms and a proven lower bound of their sum (a linear program carries its floors
        as rows of ``A``); empty when none was given.
    switch_groups : tuple of (tuple, numpy.ndarray of int, numpy.ndarray)
        Which binaries belong to whom: ``(key, binaries, times)`` with ``key`` ``("robot", r)``
        (robot ``r``'s obstacle faces) or ``("pair", i, j)`` (the separating half-spaces of robots
        ``i < j``), the indices of those binaries and, for each, the first time (s) of its
        sample. Used to choose neighbourhoods of a local search
        (:func:`~flatpilot.teams.planner.improve_start`).
    """

    c: np.ndarray
    quadratic: tuple
    A: sp.csr_matrix
    row_lower: np.ndarray
    row_upper: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    integrality: np.ndarray
    n_states: int
    cost_floors: tuple = ()
    switch_groups: tuple = ()

    @property
    def n_binaries(self) -> int:
        """Number of binary variables."""
        return int(self.integrality.sum())

    @property
    def n_variables(self) -> int:
        """Number of variables ``n``."""
        return self.c.size


def default_samples(problem, chords: bool = True) -> Samples:
    """Every grid set to the knots: ``t_0 .. t_K`` with chords (each step's chord kept clear),
    the interior knots ``t_1 .. t_{K-1}`` without (start and goal are checked clear already).

    Parameters
    ----------
    problem : TeamProblem
        The team problem.
    chords : bool, optional
        Keep each step's chord clear as well.
    """
    times = [float(t) for t in (problem.knot_times if chords else problem.knot_times[1:-1])]
    R, O = problem.n_robots, len(problem.obstacles)
    return Samples({(r, o): list(times) for r in range(R) for o in range(O)},
                   {(i, j): list(times) for i in range(R) for j in range(i + 1, R)}, chords=chords)


def build_program(problem, samples: Samples, cost: str = "snap_squared", cost_floors=None,
                  linking: bool = False) -> MixedIntegerProgram:
    """The mixed-integer program of ``problem`` with avoidance imposed on the ``samples`` grids.

    Parameters
    ----------
    problem : TeamProblem
    samples : Samples
    cost : {"snap_squared", "snap_l1"}
        Integral of ``|snap|^2`` (a convex quadratic: MIQP) or ``h sum_k |s_k|_1`` (linear:
        MILP, through one extra variable per knot snap component).
    cost_floors : array_like, shape (R,), optional
        A proven lower bound of each robot's own cost (in the form ``cost``), e.g. from
        :func:`flatpilot.teams.planner.robot_cost_floors`: the program then holds
        ``cost_r >= floor_r`` for every robot, which removes no solution of the team (a robot's
        cost in a team plan is at least its cost alone) and lifts the relaxation's bound from the
        obstacle-free cost to at least the sum of the floors. ``-inf`` entries are left out.
    linking : bool, optional
        Add the conflict cuts between binaries that hold at one time: two faces (of one or two
        obstacles, in the same sample or in two samples sharing that time, such as consecutive
        steps with chords) whose offset half-spaces ``a . p >= b'_f`` and ``-a . p >= b'_g``
        cannot both hold (``b'_f + b'_g > 0``) are not both on, ``beta_f + beta_g >= 1``
        (``beta = 1`` switches a face off); likewise ``+-(p_i - p_j)_d`` of one pair. They
        remove no solution, only fractional points.

    Returns
    -------
    MixedIntegerProgram
    """
    if cost not in COSTS:
        raise InvalidInput(f"cost: expected one of {COSTS}, got {cost!r}")
    floors = _check_floors(problem, cost_floors)
    builder = _Builder(problem)
    builder.add_dynamics()
    for (r, o), grid in samples.obstacle.items():
        for times in samples.groups(grid):
            builder.add_obstacle_sample(r, o, times)
    for (i, j), grid in samples.pair.items():
        for times in samples.groups(grid):
            builder.add_pair_sample(i, j, times)
    for r, times in samples.bounds.items():
        for t in times:
            builder.add_position_bounds(r, t)
    if linking:
        builder.add_conflict_cuts()
    return builder.finish(cost, floors)


def _check_floors(problem, cost_floors) -> np.ndarray:
    if cost_floors is None:
        return np.full(problem.n_robots, -np.inf)
    floors = np.asarray(cost_floors, dtype=float)
    if floors.shape != (problem.n_robots,) or np.isnan(floors).any() or np.isposinf(floors).any():
        raise InvalidInput(f"cost_floors: expected {problem.n_robots} finite numbers or -inf (one per robot), "
                           f"got {np.asarray(cost_floors).tolist()}")
    return floors


def layout(problem) -> tuple[int, int]:
    """``(per_robot, first_input)``: variables per robot and the offset of its crackles in that block.

    Parameters
    ----------
    problem : TeamProblem
        The team problem.
    """
    K = problem.n_steps
    return (K + 1) * STATE_SIZE + 3 * K, (K + 1) * STATE_SIZE


def split_solution(problem, x) -> tuple[np.ndarray, np.ndarray]:
    """Knot states ``(R, K + 1, 15)`` and step crackles ``(R, K, 3)`` from a solution vector.

    Parameters
    ----------
    problem : TeamProblem
        The team problem.
    x : ndarray
        The solution vector, laid out as :func:`layout` says.
    """
    per_robot, first_input = layout(problem)
    K = problem.n_steps
    blocks = np.asarray(x[:per_robot * problem.n_robots]).reshape(problem.n_robots, per_robot)
    return (blocks[:, :first_input].reshape(-1, K + 1, STATE_SIZE),
            blocks[:, first_input:].reshape(-1, K, 3))


class _Builder:
    """Accumulates variables and rows (COO triplets) of the program."""

    def __init__(self, problem):
        self.problem = problem
        self.h = problem.time_step
        self.K = problem.n_steps
        self.per_robot, self.first_input = layout(problem)
        self.n = self.per_robot * problem.n_robots
        self.n_states = self.n
        self.lower, self.upper, self.integer = [], [], []
        self.rows, self.cols, self.vals, self.row_lower, self.row_upper = [], [], [], [], []
        # Per robot (obstacles) or pair: (times, normals (F, 3), offsets (F,), binaries (F,)) of each sample.
        self.switches = {}

    # ---- indices -------------------------------------------------------------------------
    def state(self, r, k, c):
        return r * self.per_robot + k * STATE_SIZE + c

    def crackle(self, r, k, d):
        return r * self.per_robot + self.first_input + 3 * k + d

    def new_binaries(self, count) -> np.ndarray:
        idx = np.arange(self.n, self.n + count)
        self.n += count
        self.lower.append(np.zeros(count))
        self.upper.append(np.ones(count))
        self.integer.append(np.ones(count, dtype=int))
        return idx

    def add_row(self, cols, vals, lo, hi) -> None:
        r = len(self.row_lower)
        self.rows.append(np.full(len(cols), r))
        self.cols.append(np.asarray(cols, dtype=int))
        self.vals.append(np.asarray(vals, dtype=float))
        self.row_lower.append(lo)
        self.row_upper.append(hi)

    def position_terms(self, r, t, d) -> tuple[list, np.ndarray]:
        """Columns and coefficients of position component ``d`` of robot ``r`` at time ``t``."""
        k = min(int(np.floor(t / self.h + 1e-9)), self.K)
        tau = t - k * self.h
        if abs(tau) <= 1e-9 * self.h:
            return [self.state(r, k, d)], np.ones(1)
        if k == self.K:
            k, tau = self.K - 1, t - (self.K - 1) * self.h
        cols = [self.state(r, k, 3 * m + d) for m in range(5)] + [self.crackle(r, k, d)]
        return cols, tau ** np.arange(6) / _FACTORIALS

    def is_knot(self, t) -> bool:
        steps = t / self.h
        return abs(steps - round(steps)) <= 1e-9 * max(1.0, steps)

    # ---- constraints ---------------------------------------------------------------------
    def add_dynamics(self) -> None:
        h, K, p = self.h, self.K, self.problem
        powers = h ** np.arange(6) / _FACTORIALS                              # h^m / m!
        for r, robot in enumerate(p.robots):
            for k in range(K):
                for d in range(3):
                    for m in range(5):                       # derivative m of the state
                        cols = [self.state(r, k + 1, 3 * m + d)] + [self.state(r, k, 3 * i + d) for i in range(m, 5)]
                        cols.append(self.crackle(r, k, d))
                        vals = np.concatenate([[1.0], -powers[:5 - m], [-powers[5 - m]]])
                        self.add_row(cols, vals, 0.0, 0.0)
            self.add_knot_bounds(r, robot)

    def add_knot_bounds(self, r, robot) -> None:
        p = self.problem
        lower = np.empty((self.K + 1, STATE_SIZE))
        upper = np.empty_like(lower)
        for k, t in enumerate(p.knot_times):
            lower[k, :3], upper[k, :3] = p.reachable_box(r, t)
        lower[:, 3:6], upper[:, 3:6] = -p.max_speed, p.max_speed
        lower[:, 6:9], upper[:, 6:9] = -p.max_acceleration, p.max_acceleration
        lower[:, 9:], upper[:, 9:] = -np.inf, np.inf
        for k, position in ((0, robot.start), (self.K, robot.goal)):
            lower[k] = upper[k] = np.concatenate([position, np.zeros(STATE_SIZE - 3)])
        free_inputs = np.full(3 * self.K, np.inf)
        self.lower.append(np.concatenate([lower.ravel(), -free_inputs]))
        self.upper.append(np.concatenate([upper.ravel(), free_inputs]))
        self.integer.append(np.zeros(self.per_robot, dtype=int))

    def hull_of_reach(self, r, times) -> tuple[np.ndarray, np.ndarray]:
        boxes = [self.problem.reachable_box(r, t) for t in times]
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def add_obstacle_sample(self, r, o, times) -> None:
        p = self.problem
        robot, obstacle = p.robots[r], p.obstacles[o]
        lo, hi = self.hull_of_reach(r, times)
        A, b = obstacle.offset_halfspaces(robot.half_size, p.clearance)
        big_m = b - np.minimum(A * lo, A * hi).sum(axis=1)
        grown = robot.half_size + p.clearance
        if np.any(big_m <= 0) or not _boxes_meet(lo, hi, obstacle.lower - grown, obstacle.upper + grown):
            return
        faces = _satisfiable_faces(A, b, lo, hi)
        binaries = self.new_binaries(faces.size) if faces.size > 1 else np.zeros(faces.size, dtype=int)
        for t in times:
            terms = [self.position_terms(r, t, d) for d in range(3)]
            for f, binary in zip(faces, binaries):
                cols = [c for d in range(3) for c in terms[d][0]]
                vals = np.concatenate([A[f, d] * terms[d][1] for d in range(3)])
                if faces.size > 1:
                    cols, vals = cols + [binary], np.append(vals, big_m[f])
                self.add_row(cols, vals, b[f], np.inf)
            self.bound_if_between_knots(r, t)
        if faces.size > 1:
            self.add_row(binaries, np.ones(faces.size), -np.inf, faces.size - 1.0)
            self.switches.setdefault(("robot", r), []).append((times, A[faces], b[faces], binaries))

    def add_pair_sample(self, i, j, times) -> None:
        p = self.problem
        lo_i, hi_i = self.hull_of_reach(i, times)
        lo_j, hi_j = self.hull_of_reach(j, times)
        gap = p.robots[i].half_size + p.robots[j].half_size + p.clearance
        big_m = np.concatenate([gap + hi_j - lo_i, gap + hi_i - lo_j])   # for +(p_i - p_j) and -(p_i - p_j)
        if np.any(big_m <= 0):
            return
        binaries = self.new_binaries(6)
        for t in times:
            terms_i = [self.position_terms(i, t, d) for d in range(3)]
            terms_j = [self.position_terms(j, t, d) for d in range(3)]
            for s, sign in enumerate((1.0, -1.0)):
                for d in range(3):
                    cols = list(terms_i[d][0]) + list(terms_j[d][0]) + [binaries[3 * s + d]]
                    vals = np.concatenate([sign * terms_i[d][1], -sign * terms_j[d][1], [big_m[3 * s + d]]])
                    self.add_row(cols, vals, gap[d], np.inf)
            self.bound_if_between_knots(i, t)
            self.bound_if_between_knots(j, t)
        self.add_row(binaries, np.ones(6), -np.inf, 5.0)
        normals = np.concatenate([np.eye(3), -np.eye(3)])                 # on p_i - p_j
        self.switches.setdefault(("pair", i, j), []).append((times, normals, gap[[0, 1, 2, 0, 1, 2]], binaries))

    def add_conflict_cuts(self) -> None:
        """``beta_f + beta_g >= 1`` for faces that cannot both hold at a time their samples share."""
        for samples in self.switches.values():
            for a, (times_a, A_a, b_a, beta_a) in enumerate(samples):
                for times_b, A_b, b_b, beta_b in samples[a:]:
                    if not any(abs(s - t) <= 1e-9 for s in times_a for t in times_b):
                        continue
                    opposite = np.all(np.abs(A_a[:, None, :] + A_b[None, :, :]) <= 1e-12, axis=2)
                    clash = opposite & (b_a[:, None] + b_b[None, :] > 1e-9)
                    for f, g in zip(*np.nonzero(clash)):
                        if beta_a[f] != beta_b[g]:
                            self.add_row([beta_a[f], beta_b[g]], [1.0, 1.0], 1.0, np.inf)

    def bound_if_between_knots(self, r, t) -> None:
        if not self.is_knot(t):
            self.add_position_bounds(r, t)

    def add_position_bounds(self, r, t) -> None:
        lo, hi = self.problem.reachable_box(r, t)
        for d in range(3):
            cols, vals = self.position_terms(r, t, d)
            self.add_row(cols, vals, lo[d], np.inf)
            self.add_row(cols, vals, -np.inf, hi[d])

    # ---- assembly ------------------------------------------------------------------------
    def finish(self, cost, floors) -> MixedIntegerProgram:
        R = self.problem.n_robots
        snaps = np.array([[[self.state(r, k, 12 + d) for d in range(3)] for k in range(self.K + 1)]
                          for r in range(R)])                                       # (R, K + 1, 3)
        cost_floors = ()
        if cost == "snap_squared":
            c, quadratic = np.zeros(self.n), self.snap_squared(snaps)
            per_robot = len(quadratic) // R                                        # terms are robot-major
            cost_floors = tuple((np.arange(r * per_robot, (r + 1) * per_robot), float(floors[r]))
                                for r in range(R) if np.isfinite(floors[r]))
        else:
            c, quadratic = self.add_l1_cost(snaps[:, 1:-1].ravel()), ()
            per_robot = 3 * (self.K - 1)
            first = self.n - R * per_robot
            for r in np.flatnonzero(np.isfinite(floors)):                          # h sum |s| >= floor
                self.add_row(first + r * per_robot + np.arange(per_robot), np.full(per_robot, self.h), floors[r], np.inf)
        lower, upper, integer = (np.concatenate(v) for v in (self.lower, self.upper, self.integer))
        A = sp.csr_matrix((np.concatenate(self.vals), (np.concatenate(self.rows), np.concatenate(self.cols))),
                          shape=(len(self.row_lower), self.n))
        groups = tuple((key, np.concatenate([s[3] for s in samples]),
                        np.concatenate([np.full(len(s[3]), s[0][0]) for s in samples]))
                       for key, samples in self.switches.items())
        return MixedIntegerProgram(c, quadratic, A, np.array(self.row_lower), np.array(self.row_upper),
                                   lower, upper, integer, self.n_states, cost_floors, groups)

    def snap_squared(self, snaps) -> tuple:
        """``h/3 (s_k^2 + s_k s_{k+1} + s_{k+1}^2)`` per robot, step and axis: the exact integral."""
        weight = self.h / 3.0 * np.array([[1.0, 0.5], [0.5, 1.0]])
        pairs = np.stack([snaps[:, :-1], snaps[:, 1:]], axis=-1).reshape(-1, 2)
        return tuple((cols, weight) for cols in pairs)

    def add_l1_cost(self, snaps) -> np.ndarray:
        first = self.n
        self.n += snaps.size
        self.lower.append(np.zeros(snaps.size))
        self.upper.append(np.full(snaps.size, np.inf))
        self.integer.append(np.zeros(snaps.size, dtype=int))
        for w, u in zip(range(first, self.n), snaps):               # w >= |s|
            self.add_row([w, u], [1.0, -1.0], 0.0, np.inf)
            self.add_row([w, u], [1.0, 1.0], 0.0, np.inf)
        c = np.zeros(self.n)
        c[first:] = self.h
        return c


def _satisfiable_faces(A, b, lo, hi) -> np.ndarray:
    """Faces some point of the box ``[lo, hi]`` can satisfy (``a_f . p >= b_f``); all when none can."""
    best = np.maximum(A * lo, A * hi).sum(axis=1)
    faces = np.flatnonzero(best >= b)
    return faces if faces.size else np.arange(len(b))


def _boxes_meet(lo_a, hi_a, lo_b, hi_b) -> bool:
    return bool(np.all(lo_a < hi_b) and np.all(lo_b < hi_a))

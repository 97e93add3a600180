"""Multi-agent path finding on a 3-D occupancy grid: Enhanced Conflict-Based Search (ECBS).

After Barer, Sharon, Stern & Felner, "Suboptimal variants of the conflict-based search algorithm
for the multi-agent pathfinding problem" (SoCS 2014), with the robots-as-ellipsoids conflicts of
Hönig, Preiss, Kumar, Sukhatme & Ayanian, "Trajectory planning for quadrotor swarms" (IEEE T-RO
2018).

Every robot moves on the free cells of an occupancy grid, one step per time unit: to one of the
six face neighbours or staying (cost 1 per step until it rests at its goal for good). Robot
positions are the cell centres and a move is the straight segment between them. Two robots
**conflict** at step ``t`` when their segments of that step come closer than 2 in the scaled
coordinates ``q = E^-1 p`` of their ellipsoid (:mod:`flatpilot.teams.separation`), whatever the
timing along the segments: this covers vertex, swap and following conflicts, and a robot below
another's downwash. A conflict-free plan thus leaves every pair of same-step segments separable
by a plane with a margin of one scaled radius on each side (what the corridor stage needs).

Search: a constraint tree over forbidden ``(step, cell, move)`` triples; the low level is a focal
search in space-time (true grid distance as heuristic, fewest conflicts with the other robots'
paths inside the focal bound). **Bound**: the sum of arrival steps of the returned plan is at
most ``suboptimality`` times the optimal sum of costs (``w`` of ECBS; 1 is CBS).

Examples
--------
>>> import numpy as np
>>> free = np.ones((5, 3, 1), bool); free[2, [0, 2], 0] = False     # a 1-cell doorway at (2, 1)
>>> result = plan_paths(free, [[0, 1, 0], [4, 1, 0]], [[4, 1, 0], [0, 1, 0]], cell_scaled=[2.5, 2.5, 1.0])
>>> result.status, result.cost <= 1.5 * result.lower_bound, result.paths.shape[0]
('solved', True, 2)
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.teams.separation import segment_distances

__all__ = ["MapfResult", "plan_paths", "MOVES", "WAIT", "conflict_table", "find_conflicts"]

#: Unit moves between face neighbours, and staying (the last, :data:`WAIT`), in cells.
MOVES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [0, 0, 0]])
WAIT = 6


@dataclass(frozen=True, eq=False)
class MapfResult:
    """Outcome of :func:`plan_paths`.

    Attributes
    ----------
    status : str
        ``"solved"``, ``"no_path"`` (a goal out of reach, or no plan within ``max_steps``) or
        ``"timed_out"``.
    paths : numpy.ndarray of int, shape (R, T + 1, 3) or None
        Every robot's cell at steps ``0 .. T`` (``T`` the makespan), resting at its goal after it
        arrived.
    cost : int
        Sum over robots of the arrival step (-1 without a plan).
    lower_bound : int
        A lower bound of the optimal sum of costs (the cost is at most ``suboptimality`` times it).
    expansions : int
        Constraint-tree nodes expanded.
    seconds : float
        Wall-clock time (s).
    """

    status: str
    paths: np.ndarray | None
    cost: int
    lower_bound: int
    expansions: int
    seconds: float


def conflict_table(cell_scaled, reach: int | None = None) -> np.ndarray:
    """Which same-step moves of two robots conflict, by their moves and the offset of their cells.

    Parameters
    ----------
    cell_scaled : array_like, shape (3,)
        A cell's edge in scaled coordinates, ``resolution / e`` per axis (``e`` the semi-axes).
    reach : int, optional
        Largest offset (cells) per axis tabulated; default the smallest that holds every conflict.

    Returns
    -------
    numpy.ndarray of bool, shape (7, 7, 2 L + 1, 2 L + 1, 2 L + 1)
        ``table[m1, m2, L + dx, L + dy, L + dz]``: robot 1 moving by ``MOVES[m1]`` from cell
        ``c`` and robot 2 by ``MOVES[m2]`` from ``c + (dx, dy, dz)`` come closer than 2.
    """
    scale = check_array("cell_scaled", cell_scaled, shape=(3,))
    L = int(np.max(np.ceil(2.0 / scale))) + 1 if reach is None else int(reach)
    offsets = np.array(list(itertools.product(range(-L, L + 1), repeat=3)), dtype=float)
    table = np.zeros((7, 7) + (2 * L + 1,) * 3, bool)
    for m1, m2 in itertools.product(range(7), repeat=2):
        p0 = np.zeros_like(offsets)
        p1 = np.broadcast_to(MOVES[m1] * scale, offsets.shape)
        q0 = offsets * scale
        q1 = q0 + MOVES[m2] * scale
        close = segment_distances(p0, p1, q0, q1) < 2.0
        table[m1, m2][tuple((offsets[close] + L).astype(int).T)] = True
    return table


def find_conflicts(paths, table) -> tuple[int, tuple | None]:
    """Count the conflicting (pair, step)s of a plan and return the earliest.

    Parameters
    ----------
    paths : numpy.ndarray of int, shape (R, T + 1, 3)
        Cells per robot and step.
    table : numpy.ndarray of bool
        From :func:`conflict_table`.

    Returns
    -------
    count : int
    first : tuple or None
        ``(step, i, j)`` of the earliest conflict, ``i < j``.
    """
    L = table.shape[2] // 2
    start, move = paths[:, :-1], _move_index(paths)                      # (R, T, 3), (R, T)
    delta = start[None, :] - start[:, None]                              # (R, R, T, 3): j's cell - i's
    inside = np.all(np.abs(delta) <= L, axis=3)
    index = np.clip(delta + L, 0, 2 * L)
    hit = table[move[:, None], move[None, :], index[..., 0], index[..., 1], index[..., 2]] & inside
    hit &= np.triu(np.ones(hit.shape[:2], bool), 1)[:, :, None]
    count = int(hit.sum())
    if not count:
        return 0, None
    i, j, t = np.nonzero(hit)
    k = int(np.argmin(t))
    return count, (int(t[k]), int(i[k]), int(j[k]))


def plan_paths(free, starts, goals, cell_scaled, *, suboptimality: float = 1.5, max_steps: int | None = None,
               time_limit: float = 60.0, max_expansions: int = 100_000) -> MapfResult:
    """Conflict-free grid paths for every robot (ECBS with the bound ``suboptimality``).

    Parameters
    ----------
    free : array_like of bool, shape (nx, ny, nz)
        Cells a robot's centre may occupy (the whole cell clear of obstacles).
    starts, goals : array_like of int, shape (R, 3)
        Distinct free cells.
    cell_scaled : array_like, shape (3,)
        A cell's edge over the ellipsoid's semi-axes (see :func:`conflict_table`).
    suboptimality : float, optional
        ``w >= 1``: the plan's sum of costs is at most ``w`` times the optimum.
    max_steps : int, optional
        Longest plan considered (steps); default twice the longest start-goal distance plus 20.
    time_limit : float, optional
        Seconds before giving up (status ``"timed_out"``).
    max_expansions : int, optional
        Constraint-tree nodes before giving up.

    Returns
    -------
    MapfResult
    """
    begin = time.perf_counter()
    free = np.asarray(free, bool)
    starts, goals = (np.asarray(check_array(n, v, ndim=2), dtype=np.int64) for n, v in (("starts", starts), ("goals", goals)))
    if suboptimality < 1.0:
        raise InvalidInput(f"suboptimality: must be at least 1, got {suboptimality}")
    graph = _Graph(free)
    table = conflict_table(cell_scaled)
    start_ids, goal_ids = graph.ids(starts), graph.ids(goals)
    distance = graph.distances(goal_ids)                                   # (R, cells)
    to_go = distance[np.arange(len(goal_ids)), start_ids]
    if np.any(~np.isfinite(to_go)):
        return MapfResult("no_path", None, -1, -1, 0, time.perf_counter() - begin)
    H = int(2 * to_go.max() + 20) if max_steps is None else int(max_steps)
    search = _Search(graph, table, start_ids, goal_ids, distance.astype(np.int64), suboptimality, H,
                     begin + time_limit, max_expansions)
    status, node, expansions = search.run()
    seconds = time.perf_counter() - begin
    if node is None:
        return MapfResult(status, None, -1, -1, expansions, seconds)
    T = max(len(p) for p in node.paths) - 1
    cells = np.stack([graph.coordinates(np.concatenate([p, np.full(T + 1 - len(p), p[-1])])) for p in node.paths])
    return MapfResult("solved", cells, node.cost, search.lower_bound, expansions, seconds)


def _move_index(paths) -> np.ndarray:
    """Index into :data:`MOVES` of every step of ``paths`` (R, T + 1, 3) -> (R, T)."""
    step = np.diff(paths, axis=1)
    code = (step[..., 0] + 1) * 9 + (step[..., 1] + 1) * 3 + (step[..., 2] + 1)
    lookup = np.full(27, -1)
    for m, d in enumerate(MOVES):
        lookup[(d[0] + 1) * 9 + (d[1] + 1) * 3 + d[2] + 1] = m
    moves = lookup[code]
    if np.any(moves < 0):
        raise InvalidInput("paths: consecutive cells must be face neighbours or equal")
    return moves


class _Graph:
    """Free cells numbered ``0 .. n - 1`` with their seven moves (-1 where blocked)."""

    def __init__(self, free):
        self.shape = free.shape
        self.cells = np.argwhere(free)                                     # (n, 3)
        self.number = np.full(free.shape, -1, dtype=np.int64)
        self.number[tuple(self.cells.T)] = np.arange(len(self.cells))
        target = self.cells[:, None, :] + MOVES[None]                      # (n, 7, 3)
        inside = np.all((target >= 0) & (target < np.array(free.shape)), axis=2)
        clipped = np.clip(target, 0, np.array(free.shape) - 1)
        self.neighbours = np.where(inside, self.number[clipped[..., 0], clipped[..., 1], clipped[..., 2]], -1)

    def ids(self, cells) -> np.ndarray:
        return self.number[tuple(cells.T)]

    def coordinates(self, ids) -> np.ndarray:
        return self.cells[ids]

    def distances(self, sources) -> np.ndarray:
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import shortest_path

        rows = np.repeat(np.arange(len(self.cells)), 6)
        cols = self.neighbours[:, :6].ravel()
        keep = cols >= 0
        adjacency = csr_matrix((np.ones(keep.sum()), (rows[keep], cols[keep])), shape=(len(self.cells),) * 2)
        return shortest_path(adjacency, unweighted=True, indices=sources)


@dataclass(eq=False)
class _Node:
    """A constraint-tree node: per robot its forbidden ``(step, cell, move)`` and path (cell ids)."""

    constraints: list
    paths: list
    bounds: list
    cost: int
    conflicts: int
    first: tuple | None

    @property
    def lower_bound(self) -> int:
        return int(sum(self.bounds))


class _Search:
    """High level of ECBS: the focal list over constraint-tree nodes."""

    def __init__(self, graph, table, starts, goals, distance, w, H, deadline, max_expansions):
        self.graph, self.table, self.starts, self.goals = graph, table, starts, goals
        self.distance, self.w, self.H = distance, w, H
        self.deadline, self.max_expansions = deadline, max_expansions
        self.lower_bound = 0
        L = table.shape[2] // 2
        self.footprint = np.argwhere(table[WAIT, WAIT]) - L

    def run(self):
        R = len(self.starts)
        root = _Node([set() for _ in range(R)], [None] * R, [0] * R, 0, 0, None)
        occupancy = np.zeros((self.H + 1, len(self.graph.cells)), np.int32)
        for r in range(R):
            found = self.low_level(r, root.constraints[r], occupancy)
            if found is None:
                return "no_path", None, 0
            root.paths[r], root.bounds[r] = found
            _mark(occupancy, found[0], self.H, 1, self.graph, self.footprint)
        self.evaluate(root)
        open_nodes, expansions = [root], 0
        while open_nodes:
            if time.perf_counter() > self.deadline or expansions >= self.max_expansions:
                return "timed_out", None, expansions
            floor = min(n.lower_bound for n in open_nodes)
            self.lower_bound = max(self.lower_bound, floor)
            focal = [n for n in open_nodes if n.cost <= self.w * floor]
            node = min(focal, key=lambda n: (n.conflicts, n.cost))
            open_nodes.remove(node)
            if node.first is None:
                return "solved", node, expansions
            expansions += 1
            occupancy = np.zeros((self.H + 1, len(self.graph.cells)), np.int32)
            for path in node.paths:
                _mark(occupancy, path, self.H, 1, self.graph, self.footprint)
            t, i, j = node.first
            for r in (i, j):
                path = node.paths[r]
                cell, nxt = path[min(t, len(path) - 1)], path[min(t + 1, len(path) - 1)]
                move = int(np.flatnonzero(self.graph.neighbours[cell] == nxt)[-1])
                constraints = list(node.constraints)
                constraints[r] = constraints[r] | {(t, int(cell), move)}
                _mark(occupancy, path, self.H, -1, self.graph, self.footprint)
                found = self.low_level(r, constraints[r], occupancy)
                _mark(occupancy, path, self.H, 1, self.graph, self.footprint)
                if found is None:
                    continue
                paths, bounds = list(node.paths), list(node.bounds)
                paths[r], bounds[r] = found
                child = _Node(constraints, paths, bounds, 0, 0, None)
                self.evaluate(child)
                open_nodes.append(child)
        return "no_path", None, expansions

    def evaluate(self, node) -> None:
        node.cost = int(sum(len(p) - 1 for p in node.paths))
        T = max(len(p) for p in node.paths)
        ids = np.stack([np.concatenate([p, np.full(T - len(p), p[-1])]) for p in node.paths])
        node.conflicts, node.first = find_conflicts(self.graph.coordinates(ids), self.table)

    def low_level(self, r, constraints, occupancy):
        """Focal search in space-time for robot ``r``: (path of cell ids, lower bound) or None."""
        start, goal, h, H, w = int(self.starts[r]), int(self.goals[r]), self.distance[r], self.H, self.w
        neighbours = self.graph.neighbours
        at_goal = [t for (t, c, m) in constraints if c == goal and m == WAIT]
        rest_from = max(at_goal) + 1 if at_goal else 0
        cells, times, parents, conflicts = [start], [0], [-1], [0]
        f0 = int(h[start])
        open_count = {f0: 1}
        waiting = {}                                                   # f -> node ids above the focal bound
        focal = [(0, f0, 0, 0)]
        f_values = [f0]
        seen = {(start, 0)}
        f_min = f0
        bound = w * f_min
        while focal:
            c_count, f, _, node = heapq.heappop(focal)
            open_count[f] -= 1
            cell, t = cells[node], times[node]
            if cell == goal and t >= rest_from:
                return self.unwind(cells, parents, node), min(f_min, f)
            if t < H:
                for move in range(7):
                    nxt = int(neighbours[cell, move])
                    if nxt < 0 or (t + 1, nxt) in seen or (t, cell, move) in constraints:
                        continue
                    seen.add((t + 1, nxt))
                    f_new = t + 1 + int(h[nxt])
                    if f_new > H:
                        continue
                    k = len(cells)
                    cells.append(nxt)
                    times.append(t + 1)
                    parents.append(node)
                    conflicts.append(c_count + int(occupancy[t, cell]) + int(occupancy[t, nxt]))
                    if not open_count.get(f_new, 0):
                        heapq.heappush(f_values, f_new)
                    open_count[f_new] = open_count.get(f_new, 0) + 1
                    if f_new <= bound:
                        heapq.heappush(focal, (conflicts[k], f_new, -(t + 1), k))
                    else:
                        waiting.setdefault(f_new, []).append(k)
            while f_values and open_count.get(f_values[0], 0) == 0:
                heapq.heappop(f_values)
            if not f_values:
                if not focal:
                    return None
                continue
            if f_values[0] > f_min:
                f_min = f_values[0]
                bound = w * f_min
                for g in sorted(k for k in waiting if k <= bound):
                    for k in waiting.pop(g):
                        heapq.heappush(focal, (conflicts[k], g, -times[k], k))
        return None

    @staticmethod
    def unwind(cells, parents, node) -> np.ndarray:
        out = []
        while node >= 0:
            out.append(cells[node])
            node = parents[node]
        return np.array(out[::-1], dtype=np.int64)


def _mark(occupancy, path, H, sign, graph, footprint) -> None:
    """Add ``sign`` at step ``t`` to every cell near either end of the path's step-``t`` move.

    "Near" is ``footprint`` (offsets (F, 3) of the cells where a robot at rest would conflict);
    the path rests at its end up to step ``H``. A robot moving between cells ``c`` and ``c'``
    at step ``t`` then counts ``occupancy[t, c] + occupancy[t, c']`` conflicts, a guide for the
    focal search (the constraint tree checks conflicts exactly).
    """
    full = np.concatenate([path, np.full(H + 2 - len(path), path[-1])]) if len(path) < H + 2 else path[:H + 2]
    ends = graph.coordinates(np.stack([full[:-1], full[1:]], axis=1))                   # (H + 1, 2, 3)
    near = ends[:, :, None, :] + footprint[None, None]                                  # (H + 1, 2, F, 3)
    inside = np.all((near >= 0) & (near < np.array(graph.shape)), axis=3)
    ids = np.where(inside, graph.number[tuple(np.clip(near, 0, np.array(graph.shape) - 1).transpose(3, 0, 1, 2))], -1)
    t = np.broadcast_to(np.arange(H + 1)[:, None, None], ids.shape)
    keys = np.unique((t * occupancy.shape[1] + ids)[ids >= 0])
    occupancy.ravel()[keys] += sign

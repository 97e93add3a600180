"""Sampling planners in continuous 2-D/3-D space: PRM, RRT and RRT*.

The planners never see obstacles: they call a state validity test ``is_valid(points (N, d)) ->
(N,) bool`` and a motion validator ``motion_valid(p0 (M, d), p1 (M, d)) -> (M,) bool``. Without
a motion validator, :func:`discretized_motion_validator` checks points spaced at most
``resolution`` apart along each motion (endpoints included). :func:`world_validators` builds the
exact pair for a ball robot in a :class:`~flatpilot.world.World`.

Randomness comes only from ``seed`` (an int or a ``numpy.random.Generator``): the same seed and
budget give the same result. RRT* is Karaman & Frazzoli (IJRR 2011): neighbours within
``r_n = min(step, gamma (log n / n)^(1/d))`` with
``gamma = rewire_factor * 2 (1 + 1/d)^(1/d) (vol / zeta_d)^(1/d)``, ``vol`` the volume of the
sampling box (an upper bound of the free volume) and ``zeta_d`` the unit ball's volume; with
``rewire_factor >= 1`` the radius exceeds their asymptotic-optimality threshold.

Examples
--------
>>> import numpy as np
>>> free = lambda p: np.linalg.norm(p - [5.0, 5.0], axis=1) > 2.0     # a round obstacle
>>> result = rrt_star(free, [0, 0], [10, 10], [1, 1], [9, 9], resolution=0.05, step=1.0,
...                   max_iterations=1500, seed=1)
>>> result.status.name, 11.3 < result.cost < 12.5
('FOUND', True)
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra
from scipy.spatial import cKDTree

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.planning.result import PlanStatus, SampledPath
from flatpilot.world.collision import segments_collide

__all__ = ["prm", "rrt", "rrt_star", "discretized_motion_validator", "world_validators"]


def discretized_motion_validator(is_valid, resolution: float):
    """A motion validator that tests points at most ``resolution`` apart along each segment.

    Parameters
    ----------
    is_valid : callable
        ``is_valid(points (N, d)) -> (N,) bool``.
    resolution : float
        Largest spacing (m) between tested points; both endpoints are tested.

    Returns
    -------
    callable
        ``motion_valid(p0 (M, d), p1 (M, d)) -> (M,) bool``.
    """
    resolution = check_positive("resolution", resolution)

    def motion_valid(p0, p1):
        p0, p1 = np.atleast_2d(p0), np.atleast_2d(p1)
        steps = max(1, int(np.ceil(np.max(np.linalg.norm(p1 - p0, axis=1), initial=0.0) / resolution)))
        s = np.linspace(0.0, 1.0, steps + 1)
        pts = p0[:, None, :] + s[None, :, None] * (p1 - p0)[:, None, :]
        return np.asarray(is_valid(pts.reshape(-1, p0.shape[1])), bool).reshape(len(p0), -1).all(axis=1)

    return motion_valid


def world_validators(world, radius: float = 0.0):
    """Validity and motion tests for a ball robot in a world (exact swept-sphere checks).

    Parameters
    ----------
    world : World
    radius : float, optional
        Ball radius (m).

    Returns
    -------
    tuple of callable
        ``is_valid(points (N, d)) -> (N,) bool`` and ``motion_valid(p0 (M, d), p1 (M, d)) -> (M,) bool``.
    """
    radius = check_positive("radius", radius, allow_zero=True)
    return (lambda p: world.is_free(p, radius)), (lambda a, b: ~segments_collide(world, a, b, radius))


class _Problem:
    """Validated inputs shared by the planners."""

    def __init__(self, is_valid, lower, upper, start, goal, motion_valid, resolution, seed):
        self.lower = check_array("lower", lower, ndim=1)
        self.dim = self.lower.size
        if self.dim not in (2, 3):
            raise InvalidInput(f"lower: sampling planners work in 2-D or 3-D, got {self.dim}-D")
        self.upper = check_array("upper", upper, shape=(self.dim,))
        if np.any(self.upper <= self.lower):
            raise InvalidInput("upper: must exceed lower on every axis")
        self.start = check_array("start", start, shape=(self.dim,))
        self.goal = check_array("goal", goal, shape=(self.dim,))
        if not callable(is_valid):
            raise InvalidInput(f"is_valid: expected a callable, got {type(is_valid).__name__}")
        if motion_valid is not None and not callable(motion_valid):
            raise InvalidInput(f"motion_valid: expected a callable, got {type(motion_valid).__name__}")
        self.is_valid = _checked("is_valid", is_valid)
        if motion_valid is None:
            if resolution is None:
                raise InvalidInput("resolution: needed (m) when no motion_valid is given")
            self.motion_valid = discretized_motion_validator(self.is_valid, resolution)
        else:
            self.motion_valid = _checked("motion_valid", motion_valid)
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    def endpoint_failure(self) -> SampledPath | None:
        for name, p, status in (("start", self.start, PlanStatus.INVALID_START), ("goal", self.goal, PlanStatus.INVALID_GOAL)):
            inside = np.all((p >= self.lower) & (p <= self.upper))
            if not inside or not bool(np.asarray(self.is_valid(p[None]))[0]):
                where = "outside the sampling box" if not inside else "not valid (in collision)"
                return SampledPath.failure(status, self.dim, f"{name} {p.tolist()} is {where}")
        return None

    def sample(self, count: int) -> np.ndarray:
        return self.rng.uniform(self.lower, self.upper, size=(count, self.dim))

    def valid_motion(self, a, b) -> bool:
        return bool(np.asarray(self.motion_valid(a[None], b[None]))[0])


def _checked(name, test):
    """``test`` whose answer must be one bool (or 0 / 1 integer) per query point: (N,) bool.

    A callback answering in another shape (a scalar, (N, 1), (1,) for many points) or with other
    values would otherwise be broadcast or indexed into a silently wrong plan.
    """

    def call(first, *rest):
        count = len(first)
        out = np.asarray(test(first, *rest))
        if out.shape != (count,):
            raise InvalidInput(f"{name}: must return one value per point, shape ({count},), got shape {out.shape}")
        if out.dtype != bool:
            if not np.issubdtype(out.dtype, np.integer) or np.any((out != 0) & (out != 1)):
                raise InvalidInput(f"{name}: must return booleans, got dtype {out.dtype}")
            out = out.astype(bool)
        return out

    return call


def _budget(max_iterations, time_limit):
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise InvalidInput(f"max_iterations: expected a positive integer, got {max_iterations!r}")
    deadline = np.inf if time_limit is None else time.perf_counter() + check_positive("time_limit", time_limit)
    return int(max_iterations), deadline


def _polyline_cost(points: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def prm(is_valid, lower, upper, start, goal, *, motion_valid=None, resolution=None, samples: int = 1000,
        neighbors: int = 10, time_limit=None, seed=None) -> SampledPath:
    """Probabilistic roadmap (k-nearest, ``scipy.spatial.cKDTree``) and Dijkstra on it.

    Parameters
    ----------
    is_valid : callable
        ``is_valid(points (N, d)) -> (N,) bool``.
    lower, upper : array_like, shape (d,)
        Sampling box (m).
    start, goal : array_like, shape (d,)
    motion_valid : callable, optional
        ``motion_valid(p0 (M, d), p1 (M, d)) -> (M,) bool``; else discretized at ``resolution``.
    resolution : float, optional
        Spacing (m) of the default motion validator.
    samples : int, optional
        Valid milestones to draw (draws at most 20 times as many candidates).
    neighbors : int, optional
        k of the k-nearest connection.
    time_limit : float, optional
        Seconds for sampling; the roadmap built so far is searched when it runs out.
    seed : int or numpy.random.Generator, optional

    Returns
    -------
    SampledPath
        ``NO_PATH`` when the roadmap does not connect start and goal.
    """
    prob = _Problem(is_valid, lower, upper, start, goal, motion_valid, resolution, seed)
    failure = prob.endpoint_failure()
    if failure is not None:
        return failure
    wanted, deadline = _budget(samples, time_limit)
    milestones, drawn = [], 0
    while sum(len(m) for m in milestones) < wanted and drawn < 20 * wanted and time.perf_counter() < deadline:
        batch = prob.sample(min(wanted, 1024))
        drawn += len(batch)
        milestones.append(batch[np.asarray(prob.is_valid(batch), bool)])
    nodes = np.vstack([prob.start[None], prob.goal[None], *milestones])[: wanted + 2]
    k = min(int(neighbors) + 1, len(nodes))
    dist, idx = cKDTree(nodes).query(nodes, k=k)
    rows = np.repeat(np.arange(len(nodes)), k - 1)
    cols, lengths = idx[:, 1:].ravel(), dist[:, 1:].ravel()
    ok = np.asarray(prob.motion_valid(nodes[rows], nodes[cols]), bool)
    graph = coo_matrix((lengths[ok], (rows[ok], cols[ok])), shape=(len(nodes), len(nodes))).tocsr()
    costs, pred = csgraph_dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(costs[1]):
        return SampledPath.failure(PlanStatus.NO_PATH, prob.dim, "PRM: the roadmap does not connect start and goal", drawn, len(nodes))
    chain = [1]
    while chain[-1] != 0:
        chain.append(pred[chain[-1]])
    points = nodes[chain[::-1]]
    return SampledPath(PlanStatus.FOUND, points, _polyline_cost(points), drawn, len(nodes), "PRM: found")


def rrt(is_valid, lower, upper, start, goal, *, motion_valid=None, resolution=None, step: float = 0.5,
        goal_bias: float = 0.05, max_iterations: int = 5000, time_limit=None, seed=None) -> SampledPath:
    """Rapidly-exploring random tree; stops at the first connection to the goal.

    Parameters
    ----------
    is_valid : callable
        ``is_valid(points (N, d)) -> (N,) bool``.
    lower, upper : array_like, shape (d,)
        Sampling box (m).
    start, goal : array_like, shape (d,)
    motion_valid : callable, optional
        ``motion_valid(p0 (M, d), p1 (M, d)) -> (M,) bool``; else discretized at ``resolution``.
    resolution : float, optional
        Spacing (m) of the default motion validator.
    step : float, optional
        Longest extension (m); the goal is connected from vertices within one step.
    goal_bias : float, optional
        Probability of sampling the goal instead of a uniform point.
    max_iterations : int, optional
        Samples to draw at most.
    time_limit : float, optional
        Seconds; the search stops when they run out.
    seed : int or numpy.random.Generator, optional

    Returns
    -------
    SampledPath
        ``BUDGET_EXHAUSTED`` when the budget ends without a path.
    """
    return _tree_search(is_valid, lower, upper, start, goal, motion_valid, resolution, step, goal_bias,
                        max_iterations, time_limit, seed, rewire_factor=None)


def rrt_star(is_valid, lower, upper, start, goal, *, motion_valid=None, resolution=None, step: float = 0.5,
             goal_bias: float = 0.05, max_iterations: int = 5000, time_limit=None, rewire_factor: float = 1.1,
             seed=None) -> SampledPath:
    """RRT* (asymptotically optimal): uses the whole budget and returns the cheapest path found.

    Parameters
    ----------
    is_valid : callable
        ``is_valid(points (N, d)) -> (N,) bool``.
    lower, upper : array_like, shape (d,)
        Sampling box (m).
    start, goal : array_like, shape (d,)
    motion_valid : callable, optional
        ``motion_valid(p0 (M, d), p1 (M, d)) -> (M,) bool``; else discretized at ``resolution``.
    resolution : float, optional
        Spacing (m) of the default motion validator.
    step : float, optional
        Longest extension (m); the goal is connected from vertices within one step.
    goal_bias : float, optional
        Probability of sampling the goal instead of a uniform point.
    max_iterations : int, optional
        Samples to draw at most.
    time_limit : float, optional
        Seconds; the search stops when they run out.
    rewire_factor : float, optional
        Multiplies the Karaman-Frazzoli radius constant; >= 1 keeps their guarantee.
    seed : int or numpy.random.Generator, optional

    Returns
    -------
    SampledPath
        The cheapest path through the tree; with the same seed a larger ``max_iterations``
        never returns a costlier one.
    """
    rewire_factor = check_positive("rewire_factor", rewire_factor)
    return _tree_search(is_valid, lower, upper, start, goal, motion_valid, resolution, step, goal_bias,
                        max_iterations, time_limit, seed, rewire_factor=rewire_factor)


def _tree_search(is_valid, lower, upper, start, goal, motion_valid, resolution, step, goal_bias,
                 max_iterations, time_limit, seed, rewire_factor):
    prob = _Problem(is_valid, lower, upper, start, goal, motion_valid, resolution, seed)
    step = check_positive("step", step)
    if not 0.0 <= goal_bias <= 1.0:
        raise InvalidInput(f"goal_bias: must lie in [0, 1], got {goal_bias}")
    failure = prob.endpoint_failure()
    if failure is not None:
        return failure
    iterations, deadline = _budget(max_iterations, time_limit)
    name = "RRT" if rewire_factor is None else "RRT*"
    if prob.valid_motion(prob.start, prob.goal):               # the straight line is the optimum
        points = np.vstack([prob.start, prob.goal])
        return SampledPath(PlanStatus.FOUND, points, _polyline_cost(points), 0, 1, f"{name}: found (direct)")
    tree = _Tree(prob.start, min(iterations + 1, 4096))
    gamma = None if rewire_factor is None else rewire_factor * _gamma_rrt_star(prob)
    goal_parents = []  # tree nodes with a valid motion to the goal within one step
    done = 0
    while done < iterations and time.perf_counter() <= deadline:
        done += 1
        target = prob.goal if prob.rng.random() < goal_bias else prob.sample(1)[0]
        near = tree.nearest(target)
        new = _steer(tree.points[near], target, step)
        if not bool(np.asarray(prob.is_valid(new[None]))[0]) or not prob.valid_motion(tree.points[near], new):
            continue
        if gamma is None:
            node = tree.add(new, near)
        else:
            n = tree.size + 1
            radius = min(step, gamma * (math.log(n) / n) ** (1.0 / prob.dim))
            node = _insert_and_rewire(tree, prob, new, near, radius)
        if np.linalg.norm(new - prob.goal) <= step and prob.valid_motion(new, prob.goal):
            goal_parents.append(node)
            if gamma is None:
                break
    if not goal_parents:
        return SampledPath.failure(PlanStatus.BUDGET_EXHAUSTED, prob.dim,
                                   f"{name}: no path after {done} iterations", done, tree.size)
    ends = np.array(goal_parents)
    total = tree.cost[ends] + np.linalg.norm(tree.points[ends] - prob.goal, axis=1)
    points = np.vstack([tree.path_to(int(ends[np.argmin(total)])), prob.goal[None]])
    return SampledPath(PlanStatus.FOUND, points, _polyline_cost(points), done, tree.size, f"{name}: found")


class _Tree:
    """Vertices, parents and costs-to-come of a search tree, with child lists for rewiring."""

    def __init__(self, root: np.ndarray, capacity: int):
        """A tree holding only ``root``, with room for ``capacity`` vertices before it grows."""
        self.points = np.empty((capacity, root.size))
        self.points[0] = root
        self.parent = np.full(capacity, -1, np.int64)
        self.cost = np.zeros(capacity)
        self.children: list[set] = [set()]
        self.size = 1

    def nearest(self, target: np.ndarray) -> int:
        return int(np.argmin(np.sum((self.points[: self.size] - target) ** 2, axis=1)))

    def within(self, target: np.ndarray, radius: float) -> np.ndarray:
        d2 = np.sum((self.points[: self.size] - target) ** 2, axis=1)
        return np.flatnonzero(d2 <= radius * radius)

    def add(self, point: np.ndarray, parent: int) -> int:
        node = self.size
        if node == len(self.points):
            self.points = np.vstack([self.points, np.empty_like(self.points)])
            self.parent = np.concatenate([self.parent, np.full(node, -1, np.int64)])
            self.cost = np.concatenate([self.cost, np.zeros(node)])
        self.points[node] = point
        self.parent[node] = parent
        self.cost[node] = self.cost[parent] + np.linalg.norm(point - self.points[parent])
        self.children.append(set())
        self.children[parent].add(node)
        self.size += 1
        return node

    def reparent(self, node: int, parent: int) -> None:
        self.children[self.parent[node]].discard(node)
        self.parent[node] = parent
        self.children[parent].add(node)
        delta = self.cost[parent] + np.linalg.norm(self.points[node] - self.points[parent]) - self.cost[node]
        stack = [node]
        while stack:
            n = stack.pop()
            self.cost[n] += delta
            stack.extend(self.children[n])

    def path_to(self, node: int) -> np.ndarray:
        chain = [node]
        while self.parent[chain[-1]] >= 0:
            chain.append(int(self.parent[chain[-1]]))
        return self.points[chain[::-1]]


def _steer(origin: np.ndarray, target: np.ndarray, step: float) -> np.ndarray:
    delta = target - origin
    dist = float(np.linalg.norm(delta))
    return target.copy() if dist <= step else origin + delta * (step / dist)


def _gamma_rrt_star(prob: _Problem) -> float:
    d = prob.dim
    volume = float(np.prod(prob.upper - prob.lower))
    unit_ball = math.pi ** (d / 2) / math.gamma(d / 2 + 1)
    return 2.0 * (1.0 + 1.0 / d) ** (1.0 / d) * (volume / unit_ball) ** (1.0 / d)


def _insert_and_rewire(tree: _Tree, prob: _Problem, new: np.ndarray, nearest: int, radius: float) -> int:
    near = tree.within(new, radius)
    if near.size == 0:
        near = np.array([nearest])
    dist = np.linalg.norm(tree.points[near] - new, axis=1)
    order = np.argsort(tree.cost[near] + dist)
    ok = np.asarray(prob.motion_valid(tree.points[near], np.repeat(new[None], near.size, 0)), bool)
    best = next((int(near[i]) for i in order if ok[i]), nearest)
    node = tree.add(new, best)
    improves = ok & (tree.cost[node] + dist < tree.cost[near] - 1e-12)
    for i in np.flatnonzero(improves):
        if near[i] != best:
            tree.reparent(int(near[i]), node)
    return node

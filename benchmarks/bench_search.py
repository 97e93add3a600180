"""Grid search speed, side by side with peers in one process: flatpilot A* (plain and with 8
landmarks) / JPS / Dijkstra, pyastar2d (C++), python-motion-planning's A* and
scipy.sparse.csgraph.dijkstra.

2-D: every 512 x 512 MovingAI map in ../shared/data/movingai/2d, its 10 longest scenarios.
3-D: the Warframe maps Simple and Complex (10 longest scenarios each), and a synthetic
100 x 100 x 100 random map (10^6 voxels, 20 % blocked) corner to corner.
Sampling: flatpilot RRT / RRT* and OMPL's RRT* (when installed) on one 2-D map.

pyastar2d uses other movement rules (diagonal moves of cost 1 through any corner); its time is
reported with whether its path is legal under MovingAI's rules (no corner cutting) and its length
under MovingAI costs. Each query's time is the best of 3 runs (python-motion-planning: 1 run);
tables show the median over the queries, after one warm-up query (numba compilation is cached
and excluded). Building a graph (move masks, dead ends; for "A*+L" also 8 landmarks, 8 Dijkstras
over the map) happens once per map and is reported apart, and as "b+10q": the build plus the ten
A* queries, what a user answering those ten queries waits. Every answer is checked: flatpilot's
searches and csgraph against the published optimum, pyastar2d's path for legality and length,
python-motion-planning's for reaching the query's end.

Run: ``/work/venv/bin/python benchmarks/bench_search.py [--pmp-queries N]``.
"""

from __future__ import annotations

import argparse
import subprocess
import time
from pathlib import Path

import numpy as np

from flatpilot.planning import GridGraph, astar, dijkstra, jps
from flatpilot.planning.landmarks import farthest_landmarks
from flatpilot.world import read_3dmap, read_3dscen, read_map, read_scen

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "movingai"
SQRT2 = np.sqrt(2.0)
REPEAT = 3  # timings are the best of this many runs of each query (the machine is shared)


def machine() -> str:
    try:
        info = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        model = next(line.split(":", 1)[1].strip() for line in info.splitlines() if line.startswith("Model name"))
    except (OSError, subprocess.CalledProcessError, StopIteration):
        model = "unknown CPU"
    import os

    return f"{model}, {os.cpu_count()} cores"


def timed(fn, *args, repeat: int = 1, **kwargs):
    """Best wall time (s) of ``repeat`` calls, and the last result."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        best = min(best, time.perf_counter() - t0)
    return best, out


def movingai_length(occupied: np.ndarray, cells: np.ndarray) -> tuple[float, bool]:
    """Length under MovingAI costs and whether every move is legal without corner cutting."""
    steps = np.diff(cells, axis=0)
    diagonal = np.all(steps != 0, axis=1)
    legal = bool(np.all(np.abs(steps) <= 1)) and not occupied[tuple(cells.T)].any()
    if legal and diagonal.any():
        a = cells[:-1][diagonal]
        s = steps[diagonal]
        legal = not (occupied[a[:, 0] + s[:, 0], a[:, 1]].any() or occupied[a[:, 0], a[:, 1] + s[:, 1]].any())
    return float(np.sum(np.where(diagonal, SQRT2, 1.0))), legal


def csgraph_of(occupied: np.ndarray):
    """The 8-connected no-corner-cutting graph as a sparse matrix (built once per map)."""
    from scipy.sparse import coo_matrix

    nx, ny = occupied.shape
    index = np.arange(nx * ny).reshape(nx, ny)
    padded = np.pad(~occupied, 1)

    def free_at(dx, dy):
        return padded[1 + dx : 1 + dx + nx, 1 + dy : 1 + dy + ny]

    rows, cols, vals = [], [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            if dx == dy == 0:
                continue
            ok = free_at(0, 0) & free_at(dx, dy) & free_at(dx, 0) & free_at(0, dy)
            src = index[ok]
            rows.append(src)
            cols.append(src + dx * ny + dy)
            vals.append(np.full(src.size, SQRT2 if dx and dy else 1.0))
    n = nx * ny
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def bench_2d(pmp_queries: int) -> None:
    import pyastar2d
    from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

    try:
        from python_motion_planning.common import TYPES, Grid
        from python_motion_planning.path_planner import AStar as PmpAStar
    except ImportError:
        PmpAStar = None
    GridGraph(np.zeros((4, 4), bool), landmarks=1)  # loads the compiled kernels before timing builds
    print("\n## 2-D MovingAI 512 x 512, 10 longest scenarios per map (median ms per query; build, +L: ms per map)")
    print(f"{'map':16s} {'build':>6s} {'+L':>5s} {'b+10q':>6s} {'A*':>7s} {'A*+L':>6s} {'JPS':>7s} {'Dijk':>7s} {'csgraph':>8s}"
          f" {'pyastar2d':>9s} {'pmp A*':>9s}  {'A*/pya':>6s} {'A*+L/pya':>8s} {'A*/JPS':>6s} {'pmp/A*':>7s}"
          f" {'pmp/JPS':>7s} {'pya legal':>9s} {'pya len/opt':>11s}")
    totals = {"astar": [], "landmarks": [], "jps": [], "pya": [], "pmp_ratio": [], "pmp_jps": []}
    for path in sorted((DATA / "2d").glob("*.map")):
        grid = read_map(path)
        if grid.shape != (512, 512):
            continue
        scen = read_scen(f"{path}.scen")
        longest = np.argsort(scen.optimal)[-10:]
        build, graph = timed(GridGraph, grid)
        guided = GridGraph(grid)
        build_landmarks, guided.landmark_distances = timed(farthest_landmarks, guided, 8)
        astar(graph, scen.start[longest[0]], scen.goal[longest[0]])
        jps(graph, scen.start[longest[0]], scen.goal[longest[0]])
        weights = np.where(grid.occupied, np.inf, 1.0).astype(np.float32)
        sparse = csgraph_of(grid.occupied)
        t_a, t_l, t_j, t_d, t_c, t_p, legal, ratio = [], [], [], [], [], [], [], []
        for i in longest:
            s, g, opt = scen.start[i], scen.goal[i], scen.optimal[i]
            dt, res = timed(astar, graph, s, g, repeat=REPEAT)
            assert abs(res.cost - opt) <= scen.tolerance[i]
            t_a.append(dt)
            dt, res = timed(astar, guided, s, g, repeat=REPEAT)
            assert abs(res.cost - opt) <= scen.tolerance[i]
            t_l.append(dt)
            dt, res = timed(jps, graph, s, g, repeat=REPEAT)
            assert abs(res.cost - opt) <= scen.tolerance[i]
            t_j.append(dt)
            dt, res = timed(dijkstra, graph, s, g, repeat=REPEAT)
            assert abs(res.cost - opt) <= scen.tolerance[i]
            t_d.append(dt)
            dt, dist = timed(csgraph_dijkstra, sparse, indices=int(s[0] * 512 + s[1]), min_only=True, repeat=REPEAT)
            assert abs(dist[g[0] * 512 + g[1]] - opt) <= scen.tolerance[i]
            t_c.append(dt)
            dt, p = timed(pyastar2d.astar_path, weights, tuple(map(int, s)), tuple(map(int, g)), allow_diagonal=True, repeat=REPEAT)
            t_p.append(dt)
            length, ok = movingai_length(grid.occupied, np.asarray(p))
            legal.append(ok)
            ratio.append(length / opt)
        t_pmp = []
        if PmpAStar is not None:
            type_map = np.where(grid.occupied, TYPES.OBSTACLE, TYPES.FREE).astype(np.int8)
            pmp_grid = Grid(bounds=[[0, 512], [0, 512]], resolution=1.0, type_map=type_map)
            for i in longest[::-1][:pmp_queries]:
                dt, answer = timed(PmpAStar(map_=pmp_grid, start=tuple(map(int, scen.start[i])), goal=tuple(map(int, scen.goal[i]))).plan)
                found = answer[0] if isinstance(answer, tuple) else answer
                assert len(found) >= 2 and tuple(map(int, found[-1])) in (tuple(map(int, scen.goal[i])), tuple(map(int, scen.start[i]))), \
                    "python-motion-planning did not answer the same query"
                t_pmp.append(dt)
        med = {k: float(np.median(v)) * 1e3 for k, v in (("a", t_a), ("l", t_l), ("j", t_j), ("d", t_d), ("c", t_c), ("p", t_p))}
        pmp_ms = float(np.median(t_pmp)) * 1e3 if t_pmp else float("nan")
        # pmp ran on the longest queries only: compare with our A* on the same ones.
        ours_same = float(np.median(np.array(t_a)[::-1][: len(t_pmp)])) * 1e3 if t_pmp else float("nan")
        jps_same = float(np.median(np.array(t_j)[::-1][: len(t_pmp)])) * 1e3 if t_pmp else float("nan")
        print(f"{path.stem:16s} {build * 1e3:6.0f} {build_landmarks * 1e3:5.0f} {(build + sum(t_a)) * 1e3:6.0f} {med['a']:7.2f} {med['l']:6.2f}"
              f" {med['j']:7.3f} {med['d']:7.2f} {med['c']:8.2f} {med['p']:9.2f} {pmp_ms:9.0f}"
              f"  {med['a'] / med['p']:6.2f} {med['l'] / med['p']:8.2f} {med['a'] / med['j']:6.1f} {pmp_ms / ours_same:7.0f}"
              f" {pmp_ms / jps_same:7.0f} {sum(legal):4d}/{len(legal):<4d} {np.mean(ratio):11.4f}")
        totals["astar"] += t_a
        totals["landmarks"] += t_l
        totals["jps"] += t_j
        totals["pya"] += t_p
        if t_pmp:
            totals["pmp_ratio"].append(pmp_ms / ours_same)
            totals["pmp_jps"].append(pmp_ms / jps_same)
    a, L, j, p = (float(np.sum(totals[k])) for k in ("astar", "landmarks", "jps", "pya"))
    print(f"all 512 maps: sum A* {a * 1e3:.1f} ms, A*+L {L * 1e3:.1f} ms, JPS {j * 1e3:.1f} ms, pyastar2d {p * 1e3:.1f} ms; "
          f"A*/pyastar2d {a / p:.2f}, A*+L/pyastar2d {L / p:.2f}, A*/JPS {a / j:.1f}, pmp/A* min {min(totals['pmp_ratio'], default=float('nan')):.0f}, "
          f"pmp/JPS min {min(totals['pmp_jps'], default=float('nan')):.0f}")


def bench_den312d() -> None:
    """The map on which the issue quotes Warthog (C++): about 0.4 ms for A*, 15 us for JPS."""
    path = DATA / "2d" / "den312d.map"
    grid, scen = read_map(path), read_scen(f"{path}.scen")
    graph = GridGraph(grid)
    longest = np.argsort(scen.optimal)[-10:]
    astar(graph, scen.start[longest[0]], scen.goal[longest[0]])
    jps(graph, scen.start[longest[0]], scen.goal[longest[0]])
    t_a = [timed(astar, graph, scen.start[i], scen.goal[i], repeat=REPEAT)[0] for i in longest]
    t_j = [timed(jps, graph, scen.start[i], scen.goal[i], repeat=REPEAT)[0] for i in longest]
    print(f"\n## den312d (65 x 81), 10 longest scenarios: A* median {np.median(t_a) * 1e3:.3f} ms, "
          f"JPS median {np.median(t_j) * 1e6:.0f} us (each including about 14 us of Python argument checks and result building)")


def bench_3d() -> None:
    print("\n## 3-D, 26-connected, bounding-box corner rule (median / max ms per query)")
    for name in ("Simple", "Complex"):
        path = DATA / "3d" / f"{name}.3dmap"
        grid, scen = read_3dmap(path), read_3dscen(f"{path}.3dscen")
        build, graph = timed(GridGraph, grid, 26)
        longest = np.argsort(scen.optimal)[-10:]
        astar(graph, scen.start[longest[0]], scen.goal[longest[0]])
        times, expansions = [], []
        for i in longest:
            dt, res = timed(astar, graph, scen.start[i], scen.goal[i], repeat=REPEAT)
            assert abs(res.cost - scen.optimal[i]) <= scen.tolerance[i]
            times.append(dt)
            expansions.append(res.expansions)
        print(f"{name:8s} {grid.shape} ({grid.occupied.size / 1e6:.1f} M voxels): graph {build * 1e3:.0f} ms, "
              f"A* median {np.median(times) * 1e3:.1f} ms, max {np.max(times) * 1e3:.1f} ms, "
              f"median expansions {int(np.median(expansions))}")
    rng = np.random.default_rng(0)
    occupied = rng.random((100, 100, 100)) < 0.2
    occupied[0, 0, 0] = occupied[-1, -1, -1] = False
    build, graph = timed(GridGraph, occupied, 26)
    astar(graph, (0, 0, 0), (1, 1, 1))
    dt, res = timed(astar, graph, (0, 0, 0), (99, 99, 99), repeat=REPEAT)
    dd, _ = timed(dijkstra, graph, (0, 0, 0), (99, 99, 99), repeat=REPEAT)
    print(f"random 100^3 (20 % blocked): graph {build * 1e3:.0f} ms, corner-to-corner A* {dt * 1e3:.1f} ms "
          f"({res.expansions} expansions, cost {res.cost:.2f}), Dijkstra {dd * 1e3:.0f} ms")
    bench_3d_landmarks(graph, occupied, rng)
    bench_3d_csgraph(rng)


def bench_3d_landmarks(graph: GridGraph, occupied: np.ndarray, rng) -> None:
    """A* with and without 8 landmarks on 20 random pairs of free cells (the corners would be
    the best case: the farthest-first landmarks sit there)."""
    free = np.argwhere(~occupied)
    pairs = free[rng.choice(len(free), (20, 2))]
    plain = [timed(astar, graph, s, g, repeat=REPEAT) for s, g in pairs]
    build, graph.landmark_distances = timed(farthest_landmarks, graph, 8)
    guided = [timed(astar, graph, s, g, repeat=REPEAT) for s, g in pairs]
    graph.landmark_distances = graph.landmark_distances[:, :0]
    assert all(abs(a[1].cost - b[1].cost) < 1e-9 for a, b in zip(plain, guided))
    print(f"random 100^3, 20 random pairs: A* median {np.median([t for t, _ in plain]) * 1e3:.1f} ms "
          f"({int(np.median([r.expansions for _, r in plain]))} expansions); with 8 landmarks (built in {build:.1f} s) "
          f"{np.median([t for t, _ in guided]) * 1e3:.2f} ms ({int(np.median([r.expansions for _, r in guided]))} expansions)")


def csgraph_of_3d(occupied: np.ndarray):
    """The 26-connected bounding-box-rule graph of a 3-D grid as a sparse matrix."""
    import itertools

    from scipy.sparse import coo_matrix

    shape = occupied.shape
    index = np.arange(occupied.size).reshape(shape)
    padded = np.pad(~occupied, 1)

    def free_at(d):
        return padded[tuple(slice(1 + k, 1 + k + n) for k, n in zip(d, shape))]

    rows, cols, vals = [], [], []
    for d in itertools.product((-1, 0, 1), repeat=3):
        if not any(d):
            continue
        ok = free_at((0, 0, 0)).copy()
        for corner in itertools.product(*[(0, k) if k else (0,) for k in d]):
            ok &= free_at(corner)
        src = index[ok]
        rows.append(src)
        cols.append(src + int(np.dot(d, [shape[1] * shape[2], shape[2], 1])))
        vals.append(np.full(src.size, np.sqrt(np.count_nonzero(d))))
    n = occupied.size
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def bench_3d_csgraph(rng) -> None:
    from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

    occupied = rng.random((60, 60, 60)) < 0.2
    occupied[0, 0, 0] = occupied[-1, -1, -1] = False
    graph = GridGraph(occupied, 26)
    sparse = csgraph_of_3d(occupied)
    astar(graph, (0, 0, 0), (1, 1, 1))
    ta, res = timed(astar, graph, (0, 0, 0), (59, 59, 59), repeat=REPEAT)
    td, _ = timed(dijkstra, graph, (0, 0, 0), (59, 59, 59), repeat=REPEAT)
    tc, dist = timed(csgraph_dijkstra, sparse, indices=0, min_only=True, repeat=REPEAT)
    assert abs(dist[-1] - res.cost) < 1e-9
    print(f"random 60^3 (20 % blocked), corner to corner: A* {ta * 1e3:.1f} ms, Dijkstra {td * 1e3:.1f} ms, "
          f"scipy csgraph.dijkstra {tc * 1e3:.1f} ms (same graph, {sparse.nnz} edges); csgraph/A* {tc / ta:.0f}")


def bench_sampling() -> None:
    """RRT / RRT* on a 10 m x 10 m map with three walls, flatpilot vs OMPL (same validity test)."""
    from flatpilot.planning import plan_with_ompl, rrt, rrt_star, world_validators
    from flatpilot.world import Bounds, Box, World

    world = World(Bounds([0, 0], [10, 10]), [Box([2, 0], [3, 7]), Box([5, 3], [6, 10]), Box([7.5, 0], [8.5, 6])])
    valid, motion = world_validators(world, 0.2)
    start, goal = np.array([1.0, 1.0]), np.array([9.0, 9.0])
    print("\n## Sampling planners, 2-D three-wall map, radius 0.2 m (median of 5 seeds)")
    t_rrt = [timed(rrt, valid, [0, 0], [10, 10], start, goal, motion_valid=motion, step=0.7, seed=s)[0] for s in range(5)]
    star = [timed(rrt_star, valid, [0, 0], [10, 10], start, goal, motion_valid=motion, step=1.0, max_iterations=1500, seed=s)
            for s in range(5)]
    t_star = float(np.median([t for t, _ in star]))
    print(f"flatpilot RRT first solution {np.median(t_rrt) * 1e3:.0f} ms; RRT* 1500 iterations {t_star * 1e3:.0f} ms, "
          f"cost {np.median([r.cost for _, r in star]):.3f} m")
    try:
        ompl = [plan_with_ompl(valid, [0, 0], [10, 10], start, goal, resolution=0.02, planner="RRTstar", time_limit=t_star, seed=s)
                for s in range(5)]
    except ImportError as exc:
        print(f"OMPL not available: {exc}")
        return
    costs = [r.cost for r in ompl if r]
    print(f"OMPL RRTstar with the same time: {len(costs)}/5 exact solutions, median cost "
          f"{np.median(costs) if costs else float('nan'):.3f} m (OMPL calls the Python validity test per state)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pmp-queries", type=int, default=1, help="python-motion-planning queries per map (slow)")
    args = parser.parse_args()
    print(f"# bench_search on {machine()}")
    bench_2d(args.pmp_queries)
    bench_den312d()
    bench_3d()
    bench_sampling()


if __name__ == "__main__":
    main()

"""Minimum-snap through N random 3-D waypoints at fixed times: flatpilot beside the Python peers.

Problem: N segments, waypoints uniform in a 10 m cube, durations ``distance / 1 m/s`` (RotorPy's
own time allocation, so every solver gets the same times), rest to rest (velocity, acceleration,
jerk zero at both ends), degree 7. Every peer's answer is converted to flatpilot's normalized
form and checked against flatpilot's exact optimum: cost (integral of squared snap, by exact
Gauss-Legendre quadrature), waypoint error and the largest jump of derivatives 0..6 at the knots.

Peers (whichever are installed; each skipped with a printed reason otherwise):

- minsnap-trajectories, closed form (Bry & Roy) with ``num_continuous_orders=4`` (position
  through jerk continuous: the true optimum) and with its default 3 (not the optimum),
- mistgen (cvxopt QP; position/velocity/acceleration continuity and end conditions only),
- RotorPy's ``MinSnap`` (cvxopt QP; midpoint speed limit disabled).

A peer is not run at an N where its time extrapolated quadratically from the previous N (a lower
bound for these dense solvers) exceeds the budget (``--budget`` seconds); the skip is printed.

Beside flatpilot's time, the previous default (the banded Cholesky alone, before the check of the
natural conditions and its coefficient-space fallback were added: the same compiled kernel, called
directly) is timed on the same problem in the same process, and the ratio printed.

Then following a reference (20 segments): ``update(t)`` one time at a time beside RotorPy's
``MinSnap.update``, and ``flat_outputs`` of 10,000 times at once. And time allocation alone: ``optimize_durations`` (L-BFGS on log-durations with the analytic
gradient, from trapezoidal durations at 2 m/s and 2 m/s^2, ``c_tau = 10``) at N = 20 and 1000.

Run: ``python benchmarks/bench_trajectory.py [--quick] [--budget 120] [--peer NAME]``, or
``--ratio-only N --rounds R`` for the default beside the previous one alone at size N, R rounds
in a row (each round's ratios and their medians: on a shared machine single ratios move by tens
of per cent).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import time
import warnings

import numpy as np

from flatpilot.trajectory import (
    PiecewisePolynomial,
    Trajectory,
    min_derivative,
    optimize_durations,
    trapezoidal_durations,
    waypoint_problem,
)
from flatpilot.trajectory import banded
from flatpilot.trajectory.banded import Solution, solve_banded
from flatpilot.trajectory.basis import hermite_cost, hermite_cost_factor, hermite_inverse

PEER_N = (5, 20, 100, 1000)
SOLO_N = (10_000, 100_000)


def problem(N, seed=0):
    rng = np.random.default_rng(seed + N)
    while True:
        W = rng.uniform(0.0, 10.0, (N + 1, 3))
        T = np.linalg.norm(np.diff(W, axis=0), axis=1) / 1.0
        if T.min() > 0.2:                       # RotorPy merges waypoints closer than 0.1 m
            return W, T


def run_times(fn, repeats, min_total=0.2):
    """Wall times (s) of ``fn()`` over at least ``repeats`` runs (more for fast calls), after one warm-up."""
    fn()
    times = []
    t_start = time.perf_counter()
    while len(times) < repeats or (time.perf_counter() - t_start < min_total and len(times) < 2000):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return np.array(times)


def median_time(fn, repeats, min_total=0.2):
    """Median of :func:`run_times`."""
    return float(np.median(run_times(fn, repeats, min_total)))


# ---- the previous default, side by side ----------------------------------------------------------
def previous_solve(prob):
    """The default solver as it was before the optimality check and its coefficient-space fallback:
    the banded Cholesky of the knot-derivative normal equations alone (the same compiled kernel)."""
    n, N, dim = prob.order, prob.n_segments, prob.dim
    coeffs, knots, costs = np.empty((N, 2 * n, dim)), np.empty((N + 1, n, dim)), np.zeros(dim)
    unknowns = (N + 1) * n
    status = banded._solve(prob.durations, prob.fixed, prob.values, hermite_cost(n), hermite_cost_factor(n),
                           hermite_inverse(n), False, coeffs, knots, costs, np.empty(0),
                           banded._scratch("band", 2 * n * unknowns, np.float64),
                           banded._scratch("rhs", unknowns * dim, np.float64),
                           banded._scratch("index", unknowns, np.int64))
    if status != 0:
        raise RuntimeError("previous solver: Hessian not positive definite")
    return Solution(coeffs, knots, costs)


def previous_min_derivative(W, T):
    """``min_derivative(W, T)`` with :func:`previous_solve`."""
    prob = waypoint_problem(W, T)
    sol = previous_solve(prob)
    return PiecewisePolynomial(prob.durations, sol.coefficients, prob.t0, sol.cost, prob.order)


# ---- checks against the optimum --------------------------------------------------------------
def from_local(T, local):
    """PiecewisePolynomial from ascending local-time coefficients (N, 8, 3)."""
    k = np.arange(local.shape[1])
    return PiecewisePolynomial(T, local * T[:, None, None] ** k[None, :, None])


def snap_cost(pp):
    x, w = np.polynomial.legendre.leggauss(8)
    s = 0.5 * (x + 1)
    N = pp.n_segments
    i = np.repeat(np.arange(N), s.size)
    snap = pp.evaluate_segments(i, np.tile(s, N), 4).reshape(N, s.size, -1)
    return float(np.einsum("q,iqd,i->", 0.5 * w, snap**2, pp.durations))


def check(pp, W, J_opt):
    T_local = np.minimum(pp.durations[:-1], pp.durations[1:])[:, None]
    span = np.ptp(W)
    wp = np.abs(pp.evaluate(pp.breakpoints) - W).max() / span
    jumps = []
    for j in range(7):
        left, right = pp.knot_derivatives(j)
        scale = np.maximum(np.maximum(np.abs(left), np.abs(right)), span / T_local**j)
        jumps.append(float(np.max(np.abs(left - right) / scale)))
    return {"cost_ratio": snap_cost(pp) / J_opt, "waypoint": wp, "jump_0_3": max(jumps[:4]), "jump_4_6": max(jumps[4:])}


# ---- peers -----------------------------------------------------------------------------------
def peer_minsnap_trajectories(continuous):
    import minsnap_trajectories as ms

    def run(W, T):
        t = np.concatenate([[0.0], np.cumsum(T)])
        z = np.zeros(3)
        refs = [ms.Waypoint(time=t[i], position=W[i], **({"velocity": z, "acceleration": z, "jerk": z}
                                                          if i in (0, len(T)) else {})) for i in range(len(W))]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return ms.generate_trajectory(refs, degree=7, idx_minimized_orders=4, num_continuous_orders=continuous)

    def convert(out, W, T):
        return from_local(T, np.asarray(out.coefficients))

    return run, convert


def peer_mistgen():
    from mistgen.mist import mist_generator

    gen = mist_generator(n_order=7, n_deri=4)

    def run(W, T):
        t = np.concatenate([[0.0], np.cumsum(T)])
        with contextlib.redirect_stdout(io.StringIO()):
            return [gen.minimum_snap_single(W[:, d], t, 0.0, 0.0, 0.0, 0.0) for d in range(3)]

    def convert(out, W, T):
        t = np.concatenate([[0.0], np.cumsum(T)])
        local = np.empty((len(T), 8, 3))
        for d, polys in enumerate(out):
            for i in range(len(T)):                     # absolute-time monomials -> local time
                shifted = np.polynomial.Polynomial(polys[:, i])(np.polynomial.Polynomial([t[i], 1.0]))
                local[i, :, d] = np.pad(shifted.coef, (0, 8 - shifted.coef.size))
        return from_local(T, local)

    return run, convert


def peer_rotorpy():
    from rotorpy.trajectories.minsnap import MinSnap

    def run(W, T):
        with contextlib.redirect_stdout(io.StringIO()):
            return MinSnap(points=W, v_avg=1.0, v_max=1e9, verbose=False)

    def convert(out, W, T):
        if not np.allclose(out.delta_t, T, rtol=1e-12):
            raise RuntimeError("RotorPy changed the segment times")
        return from_local(T, np.transpose(out.x_poly[:, :, ::-1], (0, 2, 1)))

    return run, convert


PEERS = {
    "minsnap-trajectories (cont=4, optimal)": lambda: peer_minsnap_trajectories(4),
    "minsnap-trajectories (default cont=3)": lambda: peer_minsnap_trajectories(3),
    "mistgen": peer_mistgen,
    "rotorpy MinSnap": peer_rotorpy,
}


def machine():
    cpu = platform.processor() or "unknown CPU"
    with contextlib.suppress(OSError):
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return f"{cpu}, {os.cpu_count()} logical cores, Python {platform.python_version()}, numpy {np.__version__}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 5, 20, 100 only, fewer repeats")
    ap.add_argument("--peer", default="", help="run only the peers whose name contains this text")
    ap.add_argument("--budget", type=float, default=120.0, help="skip a peer whose extrapolated time exceeds this (s)")
    ap.add_argument("--ratio-only", type=int, default=0, metavar="N",
                    help="time only the default beside the previous one at this N")
    ap.add_argument("--rounds", type=int, default=5, help="rounds of --ratio-only")
    args = ap.parse_args()
    if args.ratio_only:
        print(f"machine: {machine()}")
        ratio_rounds(args.ratio_only, args.rounds)
        return
    peer_n = PEER_N[:3] if args.quick else PEER_N
    solo_n = () if args.quick else SOLO_N
    print(f"machine: {machine()}")
    peers = {}
    for name, make in PEERS.items():
        if args.peer not in name:
            continue
        try:
            peers[name] = make()
        except ImportError as exc:
            print(f"skip {name}: not installed ({exc})")
    last = {name: None for name in peers}
    rows = []
    best = {}
    for N in peer_n + solo_n:
        W, T = problem(N)
        prob = waypoint_problem(W, T)
        reps = 20 if N <= 10_000 else 9
        runs = run_times(lambda: min_derivative(W, T), reps)
        t_fp, best[N] = float(np.median(runs)), float(runs.min())
        t_kernel = median_time(lambda: solve_banded(prob), reps)
        t_prev = median_time(lambda: previous_min_derivative(W, T), reps)
        t_prev_kernel = median_time(lambda: previous_solve(prob), reps)
        t_fp = median_time(lambda: min_derivative(W, T), reps)          # again, right after the previous one
        pp = min_derivative(W, T)
        c = check(pp, W, pp.cost)
        print(f"\nN = {N}: flatpilot {t_fp * 1e3:.4f} ms (min {best[N] * 1e3:.4f}; solve only {t_kernel * 1e3:.4f} ms), "
              f"cost {pp.cost:.6g}, quadrature/solver cost - 1 = {c['cost_ratio'] - 1:.1e}, "
              f"waypoint {c['waypoint']:.1e}, jumps 0-3 {c['jump_0_3']:.1e}, 4-6 {c['jump_4_6']:.1e}")
        print(f"  previous default (banded Cholesky, no optimality check): {t_prev * 1e3:.4f} ms "
              f"(solve only {t_prev_kernel * 1e3:.4f} ms); now / previous = {t_fp / t_prev:.2f} "
              f"(solve only {t_kernel / t_prev_kernel:.2f})")
        rows.append(("flatpilot", N, t_fp, c))
        if N not in peer_n:
            continue
        for name, (run, convert) in peers.items():
            prev = last[name]
            if prev is not None and not np.isfinite(prev[1]):
                print(f"  skip {name}: failed at N = {prev[0]}")
                continue
            if prev is not None and prev[1] * (N / prev[0]) ** 2 > args.budget:
                print(f"  skip {name}: extrapolated {prev[1] * (N / prev[0]) ** 2:.0f} s > budget {args.budget:.0f} s")
                continue
            try:
                t0 = time.perf_counter()
                out = run(W, T)
                first = time.perf_counter() - t0
                t_peer = first if first > 5.0 else median_time(lambda: run(W, T), 3 if first > 0.5 else 7, 0.0)
                cp = check(convert(out, W, T), W, pp.cost)
            except Exception as exc:  # a peer failing is a result, not a crash of the benchmark
                print(f"  {name}: FAILED ({type(exc).__name__}: {str(exc)[:120]})")
                last[name] = (N, np.inf)
                continue
            last[name] = (N, t_peer)
            rows.append((name, N, t_peer, cp))
            print(f"  {name}: {t_peer * 1e3:.3f} ms = {t_peer / t_fp:.0f}x flatpilot; cost/optimum {cp['cost_ratio']:.9f}, "
                  f"waypoint {cp['waypoint']:.1e}, jumps 0-3 {cp['jump_0_3']:.1e}, 4-6 {cp['jump_4_6']:.1e}")
    times = {N: t for name, N, t, _ in rows if name == "flatpilot"}
    if 10_000 in times and 100_000 in times:
        print(f"\nscaling: time(100,000) / time(10,000) = {times[100_000] / times[10_000]:.2f} on medians, "
              f"{best[100_000] / best[10_000]:.2f} on minima (target < 12)")
    time_allocation(20 if args.quick else 1000)
    evaluation("rotorpy MinSnap" in peers)


def ratio_rounds(N, rounds):
    """The default beside the previous one at size ``N``, ``rounds`` times; medians of the ratios."""
    W, T = problem(N)
    prob = waypoint_problem(W, T)
    whole, solve = [], []
    for r in range(rounds):
        t_now = median_time(lambda: min_derivative(W, T), 20)
        t_prev = median_time(lambda: previous_min_derivative(W, T), 20)
        k_now = median_time(lambda: solve_banded(prob), 20)
        k_prev = median_time(lambda: previous_solve(prob), 20)
        whole.append(t_now / t_prev)
        solve.append(k_now / k_prev)
        print(f"N = {N}, round {r + 1}: whole call {t_now * 1e3:.4f} ms vs previous {t_prev * 1e3:.4f} ms = "
              f"{whole[-1]:.2f}; solve only {k_now * 1e3:.4f} vs {k_prev * 1e3:.4f} ms = {solve[-1]:.2f}")
    print(f"median now / previous over {rounds} rounds: whole call {np.median(whole):.2f}, solve only {np.median(solve):.2f}")


def evaluation(with_rotorpy):
    """Following a reference: one ``update(t)`` at a time, and 10,000 times at once."""
    W, T = problem(20)
    traj = Trajectory(min_derivative(W, T))
    times = np.linspace(0.0, traj.duration, 10_000)
    t_one = median_time(lambda: [traj.update(t) for t in times[:1000]], 3) / 1000
    t_all = median_time(lambda: traj.flat_outputs(times), 5)
    print(f"\nevaluation, 20 segments: flatpilot update(t) {t_one * 1e6:.1f} us, "
          f"flat_outputs of 10,000 times {t_all * 1e3:.2f} ms")
    if with_rotorpy:
        from rotorpy.trajectories.minsnap import MinSnap

        with contextlib.redirect_stdout(io.StringIO()):
            ref = MinSnap(points=W, v_avg=1.0, v_max=1e9, verbose=False)
        t_r = median_time(lambda: [ref.update(t) for t in times[:1000]], 3) / 1000
        print(f"  rotorpy MinSnap.update(t) {t_r * 1e6:.1f} us = {t_r / t_one:.1f}x flatpilot's update; "
              f"10,000 updates {t_r * 1e4 * 1e3:.1f} ms = {t_r * 1e4 / t_all:.0f}x flatpilot's flat_outputs")


def time_allocation(largest):
    print("\ntime allocation (optimize_durations, c_tau = 10):")
    for N in sorted({20, largest}):
        W, _ = problem(N, seed=1)
        T0 = trapezoidal_durations(W, v_max=2.0, a_max=2.0)
        res = optimize_durations(W, T0, time_weight=10.0)
        t = median_time(lambda: optimize_durations(W, T0, time_weight=10.0), 5 if N <= 100 else 3, 0.0)
        print(f"  N = {N}: {t * 1e3:.1f} ms, {res.iterations} iterations, converged {res.converged}, "
              f"objective {res.objective:.6g}, total time {T0.sum():.1f} s -> {res.durations.sum():.1f} s")


if __name__ == "__main__":
    main()

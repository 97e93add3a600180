"""Mixed-integer team planning: solve time against the number of robots and of time steps.

The ``window_swap`` scenario (4 wall boxes around one narrow window, robots trading places
across the wall) for 2, 3 and 4 robots and 10 and 20 time steps, planned by SCIP (MIQP, squared
snap) and by HiGHS (MILP, L1 snap) in one process, each with a 60 s limit and a 1e-4 relative
gap. The headline case is 4 robots x 20 steps x 4 obstacles: solved to optimality within the
limit, or the gap reached at 60 s. Every plan is checked between the samples; ``clear`` says
whether its boxes keep apart at every time.

Run: ``python benchmarks/bench_teams.py [--time-limit S] [--json FILE]`` (about 15 minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import platform

from flatpilot.teams import plan_team, team_scenario

ROBOTS = (2, 3, 4)
STEPS = (10, 20)
SOLVERS = ("scip", "highs")


def run_case(n_robots: int, n_steps: int, solver: str, time_limit: float) -> dict:
    problem = team_scenario("window_swap", n_robots=n_robots, n_steps=n_steps)
    plan = plan_team(problem, solver=solver, time_limit=time_limit)
    return {"robots": n_robots, "steps": n_steps, "obstacles": len(problem.obstacles), **plan.summary()}


def row(case: dict) -> str:
    gap = f"{case['gap']:.1%}" if case["gap"] != float("inf") else "-"
    cost = f"{case['snap_cost']:.3g}" if case["snap_cost"] != float("inf") else "-"
    return (f"| {case['robots']} | {case['steps']} | {case['solver']} | {case['n_binaries']} | {case['status']} | "
            f"{case['seconds']:.1f} | {gap} | {cost} | {case['rounds']} | {'yes' if case['clear'] else 'no'} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=60.0, help="seconds per plan (default 60)")
    parser.add_argument("--json", help="also write the cases to this JSON file")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}")
    print("| robots | steps | solver | binaries | status | seconds | gap | snap cost | solves | clear |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    cases = []
    for n_robots in ROBOTS:
        for n_steps in STEPS:
            for solver in SOLVERS:
                cases.append(run_case(n_robots, n_steps, solver, args.time_limit))
                print(row(cases[-1]), flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(cases, fh, indent=1)


if __name__ == "__main__":
    main()

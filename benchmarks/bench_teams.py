"""Mixed-integer team planning: solve time against the number of robots and of time steps.

The ``window_swap`` scenario (4 wall boxes around one narrow window, robots trading places
across the wall) for 2, 3 and 4 robots and 10 and 20 time steps, planned by SCIP (MIQP, squared
snap) and by HiGHS (MILP, L1 snap) in one process, each with a 60 s limit and a 1e-4 relative
gap. The headline case is 4 robots x 20 steps x 4 obstacles: solved to optimality within the
limit, or the gap reached at 60 s. Every plan is checked between the samples; ``clear`` says
whether its boxes keep apart at every time.

The corridor planner (``flatpilot.teams.plan_swarm``: ECBS on the grid, minimum snap in safe
corridors, the exact ellipsoid check) swaps 8, 16, 32, 64 and 100 robots across the ``swarm``
world (8 x 8 x 3 m, 20 pillars); ``--fly`` also flies each team in one batched simulation.

Run: ``python benchmarks/bench_teams.py [--time-limit S] [--json FILE] [--corridor-only] [--fly]``
(about 15 minutes for the MIQP cases); ``--progress`` for the incumbent and bound over time of
window_swap 4 and 6 x 20 with and without the cost floors, the warm start, its polish and the
pair local search (``--teams``, ``--variants`` to choose), ``--ingredients`` for each
strengthening's effect on 4 x 20, ``--diagnosis`` for where its bound is lost.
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


SWARM_SIZES = (8, 16, 32, 64, 100)
#: Times (s) at which the incumbent and bound of a search are reported.
CHECKPOINTS = (5, 10, 20, 30, 45, 60)
#: (solver, cost floors, warm start, local search) of the ``--progress`` runs: each ingredient's
#: effect. Warm start ``"raw"``: the prioritized plan as it comes; ``True``: polished as a whole
#: (its binaries kept, the rest re-solved: a linear program).
PROGRESS_VARIANTS = (("highs", False, False, False), ("highs", True, False, False), ("highs", True, "raw", False),
                     ("highs", True, True, False), ("highs", True, True, True), ("scip", False, False, False),
                     ("scip", True, True, True))


def run_progress(n_robots: int, solver: str, floors: bool, warm, local_search: bool, time_limit: float) -> dict:
    """One solve of window_swap n x 20 (no refinement), its incumbent and bound over time.

    With ``floors`` each robot is first solved alone (up to a quarter of ``time_limit``) and its
    bound added as a floor of its cost; with ``warm`` the prioritized start takes up to another
    quarter (``"raw"``: as it comes, else polished), with ``local_search`` the pair local search
    up to a third quarter. Their time counts: the search's clock is shifted by it.
    """
    import time

    from flatpilot.teams.formulation import build_program, default_samples
    from flatpilot.teams.planner import (COST_OF_SOLVER, complete_start, improve_start, polish_start,
                                         prioritized_start, robot_cost_floors)
    from flatpilot.teams.solvers import solve_program

    problem = team_scenario("window_swap", n_robots=n_robots, n_steps=20)
    begin = time.perf_counter()
    cost_floors = robot_cost_floors(problem, solver, time_limit / 4) if floors else None
    program = build_program(problem, default_samples(problem), COST_OF_SOLVER[solver], cost_floors)
    start, stages = None, []
    if warm:
        states = prioritized_start(problem, time_limit / 4)
        linear = build_program(problem, default_samples(problem), "snap_l1")
        x = complete_start(linear, states) if states is not None else None
        if x is not None:
            stages.append(("prioritized", time.perf_counter() - begin, float(linear.c @ x)))
            if warm != "raw":
                x = polish_start(linear, x)
                stages.append(("polished", time.perf_counter() - begin, float(linear.c @ x)))
            if local_search:
                x = improve_start(linear, x, time_limit / 4)
                stages.append(("local search", time.perf_counter() - begin, float(linear.c @ x)))
            start = complete_start(program, x[:program.n_states])
    offset = time.perf_counter() - begin
    progress = []
    outcome = solve_program(program, solver, max(time_limit - offset, 1.0), 0.01, start=start, progress=progress)
    return {"robots": n_robots, "solver": solver, "floors": floors, "warm": warm, "local_search": local_search,
            "stages": stages, "start_seconds": offset,
            "had_start": start is not None, "floor_sum": None if cost_floors is None else float(sum(cost_floors)),
            "status": outcome.status.value, "objective": outcome.objective, "bound": outcome.bound,
            "gap": outcome.gap, "progress": [(t + offset, inc, bound) for t, inc, bound in progress]}


def progress_row(case: dict) -> str:
    cells = []
    for checkpoint in CHECKPOINTS:
        seen = [p for p in case["progress"] if p[0] <= checkpoint]
        if not seen:
            cells.append("-")
            continue
        _, incumbent, bound = seen[-1]
        gap = (incumbent - bound) / abs(incumbent) if incumbent < 1e19 else float("inf")
        cells.append(f"{incumbent:.4g} / {bound:.4g} ({min(gap, 1.0):.0%})" if incumbent < 1e19 else f"none / {bound:.4g}")
    start = ("; ".join(f"{name} {cost:.4g} at {t:.0f} s" for name, t, cost in case["stages"]) if case["had_start"]
             else ("failed" if case["warm"] else "no"))
    before = f"{case['start_seconds']:.0f} s" if case["floors"] or case["warm"] else "-"
    end = case["progress"][-1] if case["progress"] else (float("nan"), float("inf"), float("nan"))
    final = (f"{end[1]:.4g} / {end[2]:.4g} at {end[0]:.0f} s ({min(case['gap'], 1.0):.1%})" if end[1] < 1e19
             else f"none / {end[2]:.4g} at {end[0]:.0f} s")
    floors = f"{case['floor_sum']:.4g}" if case["floors"] else "no"
    return (f"| {case['robots']} x 20 | {case['solver']} | {floors} | {start} | {before} | " + " | ".join(cells)
            + f" | {final} |")





def run_ingredients(time_limit: float) -> None:
    """Each strengthening's effect on window_swap 4 x 20 (HiGHS, L1 cost), printed as it goes.

    The root relaxation with and without the cost floors; each robot alone with and without the
    conflict cuts (``linking``); the head-on pair q0 / q2 alone with its floors, for 15 times
    ``time_limit``.
    """
    import dataclasses
    import time

    import numpy as np

    from flatpilot.teams.formulation import build_program, default_samples
    from flatpilot.teams.planner import robot_cost_floors
    from flatpilot.teams.solvers import solve_program

    def relaxed(program):
        return dataclasses.replace(program, integrality=np.zeros_like(program.integrality))

    problem = team_scenario("window_swap", n_robots=4, n_steps=20)
    begin = time.perf_counter()
    floors = robot_cost_floors(problem, "highs", 4 * time_limit)
    print(f"floors {np.round(floors, 4).tolist()} in {time.perf_counter() - begin:.1f} s")
    for label, cost_floors in (("without floors", None), ("with floors", floors)):
        program = build_program(problem, default_samples(problem), "snap_l1", cost_floors)
        print(f"root relaxation {label}: {solve_program(relaxed(program), 'highs', time_limit).objective:.4g}")
    for r, robot in enumerate(problem.robots):
        alone = dataclasses.replace(problem, robots=(robot,))
        for linking in (False, True):
            program = build_program(alone, default_samples(alone), "snap_l1", linking=linking)
            root = solve_program(relaxed(program), "highs", time_limit).objective
            outcome = solve_program(program, "highs", time_limit)
            print(f"robot {robot.name} alone, linking {linking}: root {root:.4g}, {outcome.status.value} "
                  f"{outcome.objective:.4g} / {outcome.bound:.4g} in {outcome.seconds:.1f} s", flush=True)
    pair = dataclasses.replace(problem, robots=(problem.robots[0], problem.robots[2]))
    program = build_program(pair, default_samples(pair), "snap_l1", floors[[0, 2]])
    outcome = solve_program(program, "highs", 15 * time_limit)
    print(f"pair q0 / q2 with floors {floors[0] + floors[2]:.4g}: {outcome.status.value} {outcome.objective:.4g} / "
          f"{outcome.bound:.4g} (gap {outcome.gap:.1%}) in {outcome.seconds:.0f} s")


def run_diagnosis(time_limit: float) -> None:
    """Where the bound of window_swap 4 x 20 is lost: the relaxation with parts of an incumbent's binaries kept.

    The cost floors (``4 time_limit``), a prioritized start (``time_limit``) polished and improved
    by the pair local search (``time_limit``), then the linear relaxation of the team's program
    (with the floors) four times: no binary fixed, the pair binaries fixed at the incumbent's
    (who passes whom, and on which side), the obstacle binaries fixed (each robot's faces: its
    route and when it is in the window), and all fixed (the incumbent's own linear program).
    """
    import dataclasses
    import time

    import numpy as np

    from flatpilot.teams.formulation import build_program, default_samples
    from flatpilot.teams.planner import complete_start, improve_start, prioritized_start, robot_cost_floors
    from flatpilot.teams.solvers import solve_program

    problem = team_scenario("window_swap", n_robots=4, n_steps=20)
    begin = time.perf_counter()
    floors = robot_cost_floors(problem, "highs", 4 * time_limit)
    program = build_program(problem, default_samples(problem), "snap_l1", floors)
    x = complete_start(program, prioritized_start(problem, time_limit))
    print(f"floors {floors.sum():.4g}, prioritized start {program.c @ x:.4g} at {time.perf_counter() - begin:.0f} s")
    x = improve_start(program, x, time_limit)
    print(f"after the pair local search {program.c @ x:.4g} at {time.perf_counter() - begin:.0f} s")
    kind = {"pair": np.zeros(program.n_variables, bool), "robot": np.zeros(program.n_variables, bool)}
    for key, binaries, _ in program.switch_groups:
        kind[key[0]][binaries] = True
    binaries = program.integrality == 1
    for label, fixed in (("no binary fixed", np.zeros_like(binaries)), ("pair binaries fixed", kind["pair"]),
                         ("obstacle binaries fixed", kind["robot"]), ("all binaries fixed", binaries)):
        lower, upper = program.lower.copy(), program.upper.copy()
        lower[fixed] = upper[fixed] = np.round(x[fixed])
        relaxed = dataclasses.replace(program, lower=lower, upper=upper,
                                      integrality=np.zeros_like(program.integrality))
        print(f"relaxation, {label} ({int(fixed.sum())}): {solve_program(relaxed, 'highs', 60).objective:.4g}")


def run_swarm(n_robots: int, fly: bool) -> dict:
    from flatpilot.teams.flight import fly_swarm
    from flatpilot.teams.swarm import swarm_problem
    from flatpilot.teams.swarm_planner import plan_swarm

    plan = plan_swarm(swarm_problem("swarm", n_robots, pattern="swap"))
    case = plan.summary()
    if fly and plan.trajectories is not None:
        flight = fly_swarm(plan)
        case["flight"] = {k: v for k, v in flight.summary().items() if k != "rmse"}
        case["flight"]["clear"] = bool(flight)
    return case


def swarm_row(case: dict) -> str:
    s = case["seconds"]
    flight = case.get("flight")
    flown = (f"{'yes' if flight['clear'] else 'no'} ({flight['min_pair_scaled']:.3f}, RMSE {flight['max_rmse']:.1g} m)"
             if flight else "-")
    return (f"| {case['robots']} | {case['status']} | {s.get('paths', 0):.1f} | {s.get('smoothing', 0):.1f} | "
            f"{s.get('check', 0):.1f} | {s['total']:.1f} | {case['sum_of_costs']} / {case['lower_bound']} | "
            f"{case['makespan']:.1f} | {case['min_pair_distance']:.3f} | {case['min_pair_scaled']:.3f} | "
            f"{case['min_clearance']:.3f} | {flown} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=60.0, help="seconds per plan (default 60)")
    parser.add_argument("--json", help="also write the cases to this JSON file")
    parser.add_argument("--corridor-only", action="store_true", help="only the corridor planner's cases")
    parser.add_argument("--fly", action="store_true", help="also fly every corridor plan")
    parser.add_argument("--progress", action="store_true",
                        help="only the incumbent / bound over time on window_swap 4 and 6 x 20, per ingredient")
    parser.add_argument("--diagnosis", action="store_true",
                        help="only the relaxation of window_swap 4 x 20 with parts of an incumbent fixed (~7 x limit)")
    parser.add_argument("--teams", default="4,6", help="--progress: team sizes (default 4,6)")
    parser.add_argument("--variants", help="--progress: indices into PROGRESS_VARIANTS (default all)")
    parser.add_argument("--ingredients", action="store_true",
                        help="only each strengthening's effect on window_swap 4 x 20 (about 20 x the time limit)")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}")
    if args.diagnosis:
        run_diagnosis(args.time_limit)
        return
    if args.ingredients:
        run_ingredients(args.time_limit)
        return
    if args.progress:
        print("| team | solver | floors (sum) | warm start | before the search | "
              + " | ".join(f"{t} s: incumbent / bound (gap)" for t in CHECKPOINTS) + " | at the end: incumbent / bound (gap) |")
        print("|---|---|---|---|---|" + "---|" * (len(CHECKPOINTS) + 1))
        chosen = ([PROGRESS_VARIANTS[int(i)] for i in args.variants.split(",")] if args.variants
                  else PROGRESS_VARIANTS)
        for n_robots in (int(n) for n in args.teams.split(",")):
            for solver, floors, warm, local_search in chosen:
                case = run_progress(n_robots, solver, floors, warm, local_search, args.time_limit)
                print(progress_row(case), flush=True)
        return
    print("| robots | status | paths s | smoothing s | check s | total s | sum of costs / bound | makespan s | "
          "min pair m | min scaled | min clearance m | flown clear (scaled, RMSE) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    cases = []
    for n_robots in SWARM_SIZES:
        cases.append(run_swarm(n_robots, args.fly))
        print(swarm_row(cases[-1]), flush=True)
    print("| robots | steps | solver | binaries | status | seconds | gap | snap cost | solves | clear |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n_robots in ROBOTS if not args.corridor_only else ():
        for n_steps in STEPS:
            for solver in SOLVERS:
                cases.append(run_case(n_robots, n_steps, solver, args.time_limit))
                print(row(cases[-1]), flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(cases, fh, indent=1)


if __name__ == "__main__":
    main()

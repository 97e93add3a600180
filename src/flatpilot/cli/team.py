"""``flatpilot team``: plan a quadrotor team by mixed-integer programming, fly it, write a report.

::

    flatpilot team [SCENARIO] [--robots N] [--method miqp|corridor] [--pattern swap|circle|random]
                   [--steps K] [--solver scip|highs] [--time-limit S] [--mip-gap G] [--out DIR]
                   [--seed S] [--quiet] [--json]

``--method corridor`` (the default above 4 robots, or for a ``.toml`` file) plans a swarm by
grid search and safe corridors (:mod:`flatpilot.teams.swarm_report`): ``SCENARIO`` is then a
built-in world (default ``swarm``) or a scenario file with a ``[team]`` table.

``SCENARIO`` is a built-in team scenario (``window_swap``, the default, or ``cluttered_field``;
see :mod:`flatpilot.teams.scenarios`). Writes ``plan.json`` (status, costs, every robot's
trajectory), ``scene.json``, ``index.html`` (the interactive viewer) and ``scene.png`` to
``DIR`` (default ``flatpilot-out/team-<scenario>``; it follows :mod:`flatpilot.output`
and is checked before any work). Exit codes (:mod:`flatpilot.cli.common`): 0 every robot flew
its plan without a box meeting an obstacle or another box, 1 the mission failed (no plan, a
corner still cut, a contact in flight), 2 bad input (one line on stderr).

Examples
--------
>>> import argparse
>>> from flatpilot.cli.team import add_team_parser
>>> sub = argparse.ArgumentParser(prog="flatpilot").add_subparsers(dest="command")
>>> args = add_team_parser(sub).parse_args(["cluttered_field", "--robots", "3"])
>>> args.scenario, args.robots, args.solver
('cluttered_field', 3, 'scip')
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from flatpilot.cli.common import (EXIT_MISSION_FAILED, EXIT_OK, add_shared_options, guarded, non_negative_float,
                                  positive_float, positive_int)

__all__ = ["add_team_parser", "run_team"]


def add_team_parser(subparsers, parents=()) -> argparse.ArgumentParser:
    """Add the ``team`` subcommand to an ``argparse`` subparsers object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers()``.
    parents : sequence of argparse.ArgumentParser
        Shared option parsers; the options of :func:`flatpilot.cli.common.add_shared_options` are
        added here only when no parent defines them.

    Returns
    -------
    argparse.ArgumentParser
        The ``team`` parser; its ``func`` default is :func:`run_team`.
    """
    p = subparsers.add_parser("team", parents=list(parents), help="plan and fly a quadrotor team (mixed-integer)",
                              description="Plan a quadrotor team by mixed-integer programming and fly it.")
    p.add_argument("scenario", nargs="?", default=None,
                   help="miqp: built-in team scenario window_swap (default) or cluttered_field; corridor: a built-in "
                        "world (default swarm) or a scenario file with a [team] table")
    p.add_argument("--robots", type=positive_int, default=2, metavar="N",
                   help="team size (default: 2); miqp takes 2 to 6, corridor any number the world holds")
    p.add_argument("--method", choices=("miqp", "corridor"), default=None,
                   help="miqp: mixed-integer program (default up to 4 robots); corridor: grid search (ECBS) and "
                        "smoothing in safe corridors (default above 4)")
    p.add_argument("--pattern", choices=("swap", "circle", "random"), default="swap",
                   help="corridor: where the robots start and go (default: swap)")
    p.add_argument("--steps", type=positive_int, default=10, metavar="K", help="time steps over the horizon (default: 10)")
    p.add_argument("--solver", choices=("scip", "highs"), default="scip",
                   help="scip: MIQP, squared snap (default); highs: MILP, L1 snap")
    p.add_argument("--time-limit", type=positive_float, default=60.0, metavar="S", help="seconds for the solver (default: 60)")
    p.add_argument("--mip-gap", type=non_negative_float, default=0.01, metavar="G", help="relative gap to stop at (default: 0.01)")
    add_shared_options(p)
    p.set_defaults(func=run_team)
    return p


def run_team(args) -> int:
    """Run ``flatpilot team`` from parsed arguments; returns the exit code (see the module docstring).

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_team_parser`.
    """
    return guarded(_team, args, "flatpilot team")


def _team(args) -> int:
    from flatpilot.output import check_name, check_output_folder
    from flatpilot.teams import fly_team, plan_team, team_scenario

    quiet = getattr(args, "quiet", False) or getattr(args, "json", False)
    seed = getattr(args, "seed", None)
    method = args.method or ("corridor" if args.robots > 4 or str(args.scenario).endswith(".toml") else "miqp")
    if method == "corridor":
        from flatpilot.teams.swarm_report import run_corridor

        return run_corridor(args, quiet, _say)
    args.scenario = args.scenario or "window_swap"
    default = Path("flatpilot-out") / check_name(f"team-{args.scenario}", "SCENARIO")
    out = check_output_folder(getattr(args, "out", None) or default, "--out")
    problem = team_scenario(args.scenario, args.robots, n_steps=args.steps, seed=0 if seed is None else seed)
    _say(quiet, f"planning {args.scenario}: {problem.n_robots} robots, {problem.n_steps} steps of "
                f"{problem.time_step:.3g} s, {len(problem.obstacles)} obstacles ({args.solver})")
    plan = plan_team(problem, solver=args.solver, time_limit=args.time_limit, mip_gap=args.mip_gap)
    flight = fly_team(plan) if plan.trajectories is not None else None
    written = _write_report(out, plan, flight, args.scenario)
    ok = bool(plan) and bool(flight)
    if getattr(args, "json", False):
        print(json.dumps({"scenario": args.scenario, "ok": ok, "plan": plan.summary(),
                          "flight": flight.summary() if flight is not None else None, "out": str(out)}))
    _say(quiet, _verdict(plan, flight, ok), *(f"wrote {path}" for path in written))
    return EXIT_OK if ok else EXIT_MISSION_FAILED


def _verdict(plan, flight, ok) -> str:
    gap = f"gap {plan.gap:.2%}" if math.isfinite(plan.gap) else "no solution"
    line = f"plan {plan.status.value} in {plan.seconds:.1f} s ({plan.rounds} solve(s), {gap}"
    line += f", snap cost {plan.snap_cost:.4g})" if plan.trajectories is not None else ")"
    if flight is not None:
        line += (f"; flight {'clear' if flight else 'failed'}: closest obstacle {flight.min_obstacle_gap:.3f} m, "
                 f"closest robots {flight.min_robot_gap:.3f} m, tracking error <= {flight.max_tracking_error:.2g} m")
    if not ok:
        reasons = list(flight.contacts) if flight is not None else [f"no trajectories ({plan.status.value})"]
        reasons += [f"{len(plan.violations)} corner(s) still cut"] if plan.violations else []
        line += "\nmission failed: " + "; ".join(reasons)
    return line


def _write_report(out: Path, plan, flight, scenario) -> list[Path]:
    from flatpilot.output import claim_output_folder, record_outputs
    from flatpilot.teams import team_scene

    claim_output_folder(out, "--out")
    record_outputs(out, ["plan.json", "scene.json", "index.html", "scene.png"])
    trajectories = [t.to_dict() for t in plan.trajectories] if plan.trajectories is not None else None
    (out / "plan.json").write_text(json.dumps({"scenario": scenario, "summary": plan.summary(),
                                               "robots": [r.name for r in plan.problem.robots],
                                               "trajectories": trajectories}))
    scene = team_scene(plan, flight, title=f"{scenario}: team of {plan.problem.n_robots}")
    (out / "scene.json").write_text(json.dumps(scene))
    written = [out / "plan.json", out / "scene.json"]
    written += _draw(scene, out)
    return written


def _draw(scene, out: Path) -> list[Path]:
    """The viewer and the picture, when :mod:`flatpilot.viz` provides them (else only scene.json)."""
    try:
        from flatpilot.viz.viewer import write_viewer
        from flatpilot.viz.world_plot import plot_scene
    except ImportError:
        return []
    return [write_viewer(scene, out / "index.html"), plot_scene(scene, out / "scene.png")]


def _say(quiet, *lines) -> None:
    if not quiet:
        for line in lines:
            print(line)

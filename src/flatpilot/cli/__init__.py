"""The ``flatpilot`` command: a thin layer over library calls.

Exit codes: 0 success, 1 the mission failed (no path, collision, divergence, missed goal),
2 bad input (a one-line message, never a traceback). Heavy imports happen inside the
subcommands, so ``flatpilot --help`` answers at once.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

__all__ = ["main"]

EXIT_OK, EXIT_MISSION_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


def _common(parser, suppress: bool):
    """Global options, accepted before or after the subcommand."""
    default = (lambda v: argparse.SUPPRESS) if suppress else (lambda v: v)
    parser.add_argument("--seed", type=int, default=default(None), help="seed of every random draw (overrides the scenario's)")
    parser.add_argument("--out", default=default(None), metavar="DIR", help="report folder (default: flatpilot-out/<scenario>)")
    parser.add_argument("--quiet", action="store_true", default=default(False), help="print nothing but errors")
    parser.add_argument("--json", action="store_true", default=default(False), help="print a machine-readable summary on stdout")


def _parser() -> argparse.ArgumentParser:
    from flatpilot import __version__

    parser = argparse.ArgumentParser(prog="flatpilot", description="Plan and fly robots through obstacle-dense worlds.")
    parser.add_argument("--version", action="version", version=f"flatpilot {__version__}")
    _common(parser, suppress=False)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    _common(common, suppress=True)

    fly = sub.add_parser("fly", parents=[common], help="plan and fly a scenario, write a report")
    fly.add_argument("scenario", nargs="?", help="a scenario TOML file or a built-in name (default: rubble)")
    plan = sub.add_parser("plan", parents=[common], help="plan only: write the trajectory JSON and Crazyflie CSV")
    plan.add_argument("scenario", nargs="?", help="a scenario TOML file or a built-in name (default: rubble)")
    worlds = sub.add_parser("worlds", parents=[common], help="list the built-in worlds, or describe one")
    worlds.add_argument("name", nargs="?")
    sub.add_parser("scenarios", parents=[common], help="list the built-in scenarios")
    scen = sub.add_parser("scenario", parents=[common], help="scenario files")
    scen_sub = scen.add_subparsers(dest="action", metavar="ACTION", required=True)
    new = scen_sub.add_parser("new", parents=[common], help="write a commented scenario template")
    new.add_argument("path", nargs="?", default="scenario.toml")
    new.add_argument("--from", dest="base", default="rubble", help="built-in scenario to start from (default: rubble)")
    new.add_argument("--force", action="store_true", help="overwrite an existing file")
    view = sub.add_parser("view", parents=[common], help="open a report's interactive viewer")
    view.add_argument("report_dir")
    view.add_argument("--no-browser", action="store_true", help="only print the viewer's path")
    from flatpilot.cli.team import add_team_parser
    from flatpilot.cli.tune import add_tune_parser

    add_tune_parser(sub, parents=[common])
    add_team_parser(sub, parents=[common])
    return parser


def _say(args, *lines):
    if not args.quiet and not args.json:
        for line in lines:
            print(line)


def _scenario(args):
    from flatpilot.scenario import resolve_scenario
    from flatpilot.scenario.builtin import builtin_scenario_text

    scenario = resolve_scenario(args.scenario)
    if args.seed is not None:
        scenario = scenario.replace(seed=args.seed)
    if args.scenario is None or not (os.path.exists(args.scenario) or str(args.scenario).endswith(".toml")):
        text = builtin_scenario_text(scenario.name)
    else:
        with open(args.scenario) as fh:
            text = fh.read()
    return scenario, text


def _cmd_fly(args) -> int:
    from flatpilot.scenario.pipeline import fly
    from flatpilot.scenario.report import summary_of, write_report

    scenario, text = _scenario(args)
    _say(args, f"flying {scenario.name}: {scenario.description}")
    report = fly(scenario, progress=not (args.quiet or args.json))
    out = write_report(report, args.out or os.path.join("flatpilot-out", scenario.name), scenario_text=text)
    if args.json:
        print(json.dumps(summary_of(report)))
    verdict = "success" if report.status else f"mission failed ({report.status.value})"
    _say(args, f"{verdict}: {report.message}",
         "stages: " + ", ".join(f"{k} {v:.2f} s" for k, v in report.timings.items()),
         f"report: {out}  (open {out / 'index.html'} or run: flatpilot view {out})")
    return EXIT_OK if report.status else EXIT_MISSION_FAILED


def _cmd_plan(args) -> int:
    from pathlib import Path

    from flatpilot.scenario.pipeline import plan
    from flatpilot.trajectory import to_crazyflie_csv

    scenario, _ = _scenario(args)
    report = plan(scenario, progress=not (args.quiet or args.json))
    if report.trajectory is None:
        print(f"flatpilot: mission failed ({report.status.value}): {report.message}", file=sys.stderr)
        return EXIT_MISSION_FAILED
    out = Path(args.out or os.path.join("flatpilot-out", scenario.name + "-plan"))
    out.mkdir(parents=True, exist_ok=True)
    report.trajectory.save(out / "trajectory.json")
    to_crazyflie_csv(report.trajectory, out / "trajectory.csv")
    if args.json:
        print(json.dumps({"scenario": scenario.name, "duration": report.trajectory.duration,
                          "segments": len(report.trajectory.durations), "out": str(out)}))
    _say(args, f"planned {scenario.name}: {len(report.trajectory.durations)} segments, "
               f"{report.trajectory.duration:.2f} s; wrote {out / 'trajectory.json'} and {out / 'trajectory.csv'}")
    return EXIT_OK


def _cmd_worlds(args) -> int:
    from flatpilot.world import builtin_world, builtin_world_names

    names = builtin_world_names()
    if args.name is None:
        if args.json:
            print(json.dumps(names))
        for name, text in names.items():
            _say(args, f"{name:8s} {text}")
        return EXIT_OK
    world = builtin_world(args.name, seed=args.seed or 0)
    b = world.bounds
    info = {"name": args.name, "description": names[args.name], "bounds": [b.lower.tolist(), b.upper.tolist()],
            "obstacles": len(world.obstacles), "landmarks": {k: v.tolist() for k, v in world.landmarks.items()}}
    if args.json:
        print(json.dumps(info))
    _say(args, f"{args.name}: {info['description']}", f"  bounds {info['bounds'][0]} .. {info['bounds'][1]} m",
         f"  {info['obstacles']} obstacles", *(f"  {k}: {v}" for k, v in info["landmarks"].items()))
    return EXIT_OK


def _cmd_scenarios(args) -> int:
    from flatpilot.scenario import builtin_scenario_names

    names = builtin_scenario_names()
    if args.json:
        print(json.dumps(names))
    for name, text in names.items():
        _say(args, f"{name:8s} {text}")
    return EXIT_OK


def _cmd_scenario(args) -> int:
    from pathlib import Path

    from flatpilot.errors import InvalidInput
    from flatpilot.scenario.builtin import builtin_scenario_text

    path = Path(args.path)
    if path.exists() and not args.force:
        raise InvalidInput(f"{path}: exists; pass --force to overwrite")
    path.write_text(builtin_scenario_text(args.base))
    _say(args, f"wrote {path} (from the built-in {args.base!r}); fly it with: flatpilot fly {path}")
    return EXIT_OK


def _cmd_view(args) -> int:
    from pathlib import Path

    from flatpilot.errors import InvalidInput

    index = Path(args.report_dir) / "index.html"
    if not index.is_file():
        raise InvalidInput(f"{args.report_dir}: no index.html; is this a flatpilot report folder?")
    _say(args, f"viewer: {index.resolve()}")
    if not args.no_browser:
        import webbrowser

        webbrowser.open(index.resolve().as_uri())
    return EXIT_OK


_COMMANDS = {"fly": _cmd_fly, "plan": _cmd_plan, "worlds": _cmd_worlds, "scenarios": _cmd_scenarios,
             "scenario": _cmd_scenario, "view": _cmd_view}


def main(argv=None) -> int:
    """Run the command line; returns the exit code (also used as the console script's status)."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_OK
    from flatpilot.errors import FlatpilotError, InfeasibleProblem

    handler = _COMMANDS.get(args.command) or args.func
    try:
        return handler(args)
    except InfeasibleProblem as exc:
        print(f"flatpilot: mission failed: {exc}", file=sys.stderr)
        return EXIT_MISSION_FAILED
    except FlatpilotError as exc:
        print(f"flatpilot: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("flatpilot: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, not a user error: still one line, the traceback on request
        if os.environ.get("FLATPILOT_DEBUG"):
            raise
        print(f"flatpilot: internal error: {type(exc).__name__}: {exc} (set FLATPILOT_DEBUG=1 for the traceback)",
              file=sys.stderr)
        return EXIT_INTERNAL


"""The ``flatpilot`` command: a thin layer over library calls.

Every subcommand shares the options of :mod:`flatpilot.cli.common` and its exit codes: 0 success,
1 the mission failed (no path, collision, divergence, missed goal), 2 bad input (one line naming
the file, table, key or option, never a traceback), 130 interrupted, 3 a bug. Output folders
follow :mod:`flatpilot.output`: flatpilot writes only into folders it created, and checks
them before any work. Heavy imports happen inside the subcommands, so ``flatpilot --help``
answers at once.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from contextlib import contextmanager

from flatpilot.cli.common import EXIT_BAD_INPUT, EXIT_MISSION_FAILED, EXIT_OK, add_shared_options, guarded

__all__ = ["main", "console"]


def _parser() -> argparse.ArgumentParser:
    from flatpilot import __version__

    parser = argparse.ArgumentParser(prog="flatpilot", description="Plan and fly robots through obstacle-dense worlds.")
    parser.add_argument("--version", action="version", version=f"flatpilot {__version__}")
    add_shared_options(parser, suppress=False)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    add_shared_options(common, suppress=True)

    fly = sub.add_parser("fly", parents=[common], help="plan and fly a scenario, write a report")
    fly.add_argument("scenario", nargs="?", help="a scenario TOML file or a built-in name (default: rubble)")
    fly.add_argument("--trajectory", metavar="FILE",
                     help="fly this trajectory JSON (written by flatpilot plan) in the scenario's world instead of planning")
    fly.add_argument("--replay", nargs=2, metavar=("REPORT_DIR", "RUN"),
                     help="fly run RUN of the campaign whose report is REPORT_DIR (flatpilot sweep)")
    fly.add_argument("--animation", action=argparse.BooleanOptionalAction, default=False,
                     help="also write flight.gif (and flight.mp4 when ffmpeg is on PATH), the slowest part of the "
                          "report; index.html animates the flight either way (default: --no-animation)")
    plan = sub.add_parser("plan", parents=[common], help="plan only: write the trajectory JSON and Crazyflie CSV")
    plan.add_argument("scenario", nargs="?", help="a scenario TOML file or a built-in name (default: rubble)")
    for p in (fly, plan):
        p.add_argument("--optimal", choices=("time",), help="time: replace minimum snap by the time-optimal "
                       "trajectory through the same waypoints and limits (direct optimal control)")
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
    from flatpilot.cli.sweep import add_sweep_parser
    from flatpilot.cli.team import add_team_parser
    from flatpilot.cli.tune import add_tune_parser

    add_tune_parser(sub, parents=[common])
    add_team_parser(sub, parents=[common])
    add_sweep_parser(sub, parents=[common])
    return parser


def _say(args, *lines):
    if not args.quiet and not args.json:
        for line in lines:
            print(line)


def _scenario(args):
    """The scenario the arguments name (with ``--seed`` applied) and its TOML text."""
    from flatpilot.scenario import resolve_scenario
    from flatpilot.scenario.builtin import builtin_scenario_text
    from flatpilot.world.files import read_text

    scenario = resolve_scenario(args.scenario)
    if args.seed is not None:
        scenario = scenario.replace(seed=args.seed)
    if getattr(args, "optimal", None) == "time":
        import dataclasses

        scenario = scenario.replace(trajectory=dataclasses.replace(scenario.trajectory, method="time-optimal"))
    if args.scenario is None or not (os.path.exists(args.scenario) or str(args.scenario).endswith(".toml")):
        text = builtin_scenario_text(scenario.name)
    else:
        text = read_text(args.scenario, "scenario file")
    return scenario, text


def _out(args, default: str):
    """The output folder: ``--out``, else ``flatpilot-out/<default>``, checked before any work."""
    from flatpilot.output import check_name, check_output_folder

    if args.out is not None:
        return check_output_folder(args.out, "--out")
    return check_output_folder(os.path.join("flatpilot-out", check_name(default, "report name")), "--out (default)")


def _cmd_fly(args) -> int:
    from flatpilot.scenario.pipeline import fly
    from flatpilot.scenario.report import preload, summary_of, write_report

    if args.replay:
        from flatpilot.cli.sweep import run_replay
        from flatpilot.errors import InvalidInput

        if args.scenario is not None:
            raise InvalidInput("--replay takes the scenario from the campaign; drop SCENARIO")
        return run_replay(args)
    scenario, text = _scenario(args)
    target = _out(args, scenario.name)
    given = None
    if args.trajectory:
        from flatpilot.trajectory import Trajectory

        given = Trajectory.load(args.trajectory)
    _say(args, f"flying {scenario.name}: {scenario.description}")
    report = fly(scenario, progress=not (args.quiet or args.json), trajectory=given, warmup=True,
                 while_waiting=preload)
    out = write_report(report, target, scenario_text=text, animation=args.animation)
    if args.json:
        print(json.dumps(summary_of(report)))
    verdict = "success" if report.status else f"mission failed ({report.status.value})"
    _say(args, f"{verdict}: {report.message}",
         "stages: " + ", ".join(f"{k} {v:.2f} s" for k, v in report.timings.items()),
         f"report: {out}  (open {out / 'index.html'} or run: flatpilot view {out})")
    return EXIT_OK if report.status else EXIT_MISSION_FAILED


def _cmd_plan(args) -> int:
    from flatpilot.output import claim_output_folder, record_outputs
    from flatpilot.scenario.pipeline import plan
    from flatpilot.trajectory import to_crazyflie_csv

    scenario, _ = _scenario(args)
    target = _out(args, scenario.name + "-plan")
    report = plan(scenario, progress=not (args.quiet or args.json))
    if report.trajectory is None or not report.status:
        print(f"flatpilot: mission failed ({report.status.value}): {report.message}", file=sys.stderr)
        if report.trajectory is None:
            return EXIT_MISSION_FAILED
    out = claim_output_folder(target, "--out")
    record_outputs(out, ["trajectory.json", "trajectory.csv"])
    report.trajectory.save(out / "trajectory.json")
    to_crazyflie_csv(report.trajectory, out / "trajectory.csv")
    if args.json:
        print(json.dumps({"scenario": scenario.name, "duration": report.trajectory.duration,
                          "segments": len(report.trajectory.durations), "out": str(out)}))
    optimal = report.metrics.get("time_optimal")
    if optimal and report.status:
        _say(args, f"time-optimal: {optimal['lap_time']:.2f} s against {optimal['min_snap_time']:.2f} s for minimum "
                   f"snap on the same limits (solved in {optimal['solve_time']:.1f} s)")
    _say(args, f"planned {scenario.name}: {len(report.trajectory.durations)} segments, "
               f"{report.trajectory.duration:.2f} s; wrote {out / 'trajectory.json'} and {out / 'trajectory.csv'}")
    return EXIT_OK if report.status else EXIT_MISSION_FAILED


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
    text = builtin_scenario_text(args.base)
    if path.is_dir():
        raise InvalidInput(f"{path}: is a folder; give the scenario file's name, e.g. {path / 'scenario.toml'}")
    if path.exists() and not args.force:
        raise InvalidInput(f"{path}: exists; pass --force to overwrite")
    if not path.parent.is_dir():
        raise InvalidInput(f"{path}: the folder {path.parent} does not exist; create it first")
    if not os.access(path.parent, os.W_OK):
        raise InvalidInput(f"{path}: the folder {path.parent} is not writable")
    path.write_text(text, encoding="utf-8")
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


@contextmanager
def _memory_limit(limit):
    """``--memory-limit`` for the duration of one command (through the variable the checks read)."""
    from flatpilot.scenario.memory import LIMIT_VARIABLE

    before = os.environ.get(LIMIT_VARIABLE)
    if limit is not None:
        os.environ[LIMIT_VARIABLE] = str(limit)
    try:
        yield
    finally:
        if limit is not None:
            if before is None:
                os.environ.pop(LIMIT_VARIABLE, None)
            else:
                os.environ[LIMIT_VARIABLE] = before


def main(argv=None) -> int:
    """Run the command line; returns the exit code (also used as the console script's status).

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).
    """
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or argparse's usage error (exit 2, one message)
        return EXIT_OK if exc.code is None else exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    if args.command is None:
        parser.print_help()
        return EXIT_OK
    handler = _COMMANDS.get(args.command) or args.func
    with _memory_limit(args.memory_limit):
        return guarded(handler, args, "flatpilot")


def console() -> None:
    """The ``flatpilot`` command's entry point: :func:`main` on ``sys.argv``, then a quick exit.

    Once the command is done (every file written and closed), standard output and error are
    flushed and the process ends with :func:`os._exit`: the interpreter's teardown (unloading the
    compiled kernels, scipy and matplotlib) took 0.5 to 1 s of every run. Under a profiler or a
    tracer (coverage), which write their results at exit, the process exits normally.
    :func:`main` itself returns normally, for use inside other programs and tests.
    """
    code = main()
    if sys.getprofile() is not None or sys.gettrace() is not None:
        sys.exit(code)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed or broken pipe: nothing more can be said
            pass
    os._exit(code)

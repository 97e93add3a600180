"""``flatpilot team --method corridor``: a swarm from a world or a ``[team]`` file, planned, flown, reported.

A scenario file's ``[team]`` table (TOML)::

    [team]
    world = "swarm"            # a built-in world (default "swarm")
    seed = 0                   # its layout, and the "random" pattern
    robots = 32                # with a pattern ...
    pattern = "swap"           # "swap" | "circle" | "random"
    # starts = [[x, y, z], ...]  ... or explicit starts and goals (m), as many of each
    # goals = [[x, y, z], ...]
    step_duration = 0.5        # optional: s per grid step
    resolution = 0.3           # optional: m per grid cell
    suboptimality = 1.5        # optional: ECBS bound
    time_limit = 300           # optional: s for the grid search

The report folder gets ``plan.json`` (summary and every trajectory), ``summary.json``
(``min_pair_distance``, ``min_pair_scaled``, ``min_clearance``, ``makespan``, per-robot ``rmse``),
``scene.json``, ``index.html`` and ``scene.png``, and ``crazyswarm/`` (:func:`write_crazyswarm`).

Examples
--------
>>> import tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "team.toml"
>>> _ = path.write_text('[team]\\nworld = "swarm"\\nrobots = 4\\npattern = "swap"\\n')
>>> settings = read_team_file(path)
>>> settings["problem"].n_robots, settings["suboptimality"]
(4, 1.5)
>>> _ = path.write_text('[team]\\nrobots = 4\\nspeed = 2\\n')
>>> read_team_file(path)
Traceback (most recent call last):
...
flatpilot.errors.FileFormatError: ...team.toml: [team]: unknown key 'speed'; known: goals, pattern, resolution, robots, seed, starts, step_duration, suboptimality, time_limit, world
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from flatpilot.errors import FileFormatError

__all__ = ["read_team_file", "run_corridor", "write_crazyswarm", "swarm_summary"]

_KEYS = ("world", "seed", "robots", "pattern", "starts", "goals", "step_duration", "resolution", "suboptimality",
         "time_limit")


def read_team_file(path) -> dict:
    """The swarm problem and planner settings of a scenario file's ``[team]`` table.

    Parameters
    ----------
    path : str or path-like
        A TOML file.

    Returns
    -------
    dict
        ``problem`` (SwarmProblem), ``suboptimality``, ``time_limit``, ``name``.

    Raises
    ------
    FileFormatError
        Unreadable TOML, no ``[team]`` table, an unknown key or a value of the wrong type,
        naming the file, the table and the key.
    InvalidInput
        When the problem itself is bad (see :class:`~flatpilot.teams.swarm.SwarmProblem`).
    """
    import tomllib

    from flatpilot.teams.swarm import SwarmProblem, swarm_problem
    from flatpilot.world import builtin_world

    path = Path(path)
    try:
        table = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise FileFormatError(path, f"cannot read the scenario: {exc}") from None
    team = table.get("team")
    if not isinstance(team, dict):
        raise FileFormatError(path, "expected a [team] table")
    for key in team:
        if key not in _KEYS:
            raise FileFormatError(path, f"[team]: unknown key {key!r}; known: {', '.join(sorted(_KEYS))}")
    where = "[team]"
    options = {k: _number(path, where, k, team[k]) for k in ("step_duration", "resolution") if k in team}
    seed = int(_number(path, where, "seed", team.get("seed", 0)))
    world = team.get("world", "swarm")
    if not isinstance(world, str):
        raise FileFormatError(path, f"{where}: world: expected a built-in world name, got {world!r}")
    if ("starts" in team) != ("goals" in team):
        raise FileFormatError(path, f"{where}: give both starts and goals, or neither (then robots and pattern)")
    if "starts" in team:
        problem = SwarmProblem(builtin_world(world, seed), _points(path, where, "starts", team["starts"]),
                               _points(path, where, "goals", team["goals"]), **options)
    else:
        robots = team.get("robots", 8)
        if isinstance(robots, bool) or not isinstance(robots, int):
            raise FileFormatError(path, f"{where}: robots: expected an integer, got {robots!r}")
        problem = swarm_problem(world, robots, pattern=team.get("pattern", "swap"), seed=seed, **options)
    return {"problem": problem, "suboptimality": _number(path, where, "suboptimality", team.get("suboptimality", 1.5)),
            "time_limit": _number(path, where, "time_limit", team.get("time_limit", 300.0)), "name": path.stem}


def swarm_summary(plan, flight) -> dict:
    """``summary.json``: the plan's and the flight's closest approaches, makespan and per-robot RMSE.

    Parameters
    ----------
    plan : SwarmPlan
        The plan.
    flight : SwarmFlight or None
        Its flight, when flown.
    """
    out = {"status": plan.status.value, "robots": plan.problem.n_robots, "makespan": plan.makespan,
           "min_pair_distance": plan.min_pair_distance, "min_pair_scaled": plan.min_pair_scaled,
           "min_clearance": plan.min_clearance, "planning_seconds": plan.seconds, "message": plan.message}
    if flight is not None:
        out["flight"] = flight.summary()
        out["rmse"] = dict(zip(plan.problem.names, flight.rmse.tolist()))
    return out


def write_crazyswarm(plan, folder) -> list[Path]:
    """Every trajectory for a Crazyswarm show: ``crazyflies.yaml`` and one CSV per robot.

    ``crazyflies.yaml`` lists each robot's id, name and initial position (Crazyswarm's layout);
    ``<name>.csv`` has a header and one row per piece: its duration (s) then the ascending
    coefficients of the local time for x, y, z (m) and yaw (rad). The pieces are of degree 9
    (:data:`flatpilot.teams.corridors.DEGREE`), so each axis has 10 columns; the Crazyflie's
    on-board format takes degree 7 (:func:`flatpilot.trajectory.to_crazyflie_csv`).

    Parameters
    ----------
    plan : SwarmPlan
        A plan with trajectories.
    folder : str or path-like
        Created if missing.

    Returns
    -------
    list of Path
        The files written.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["crazyflies:"]
    written = []
    for i, (name, start, traj) in enumerate(zip(plan.problem.names, plan.problem.starts, plan.trajectories)):
        lines += [f"  - id: {i + 1}", f"    name: {name}", f"    initialPosition: [{start[0]:.4f}, {start[1]:.4f}, "
                  f"{start[2]:.4f}]", "    trajectory: " + f"{name}.csv"]
        pp = traj.position
        D = pp.degree
        scale = (1.0 / pp.durations[:, None]) ** np.arange(D + 1)[None, :]              # s^k -> (t - t_k)^k
        header = ",".join(["Duration"] + [f"{a}^{k}" for a in ("x", "y", "z", "yaw") for k in range(D + 1)])
        rows = [header]
        for k in range(pp.n_segments):
            c = pp.coefficients[k] * scale[k][:, None]
            yaw = np.zeros(D + 1)
            yaw[0] = traj.yaw if isinstance(traj.yaw, float) else 0.0
            rows.append(",".join(f"{v:.10g}" for v in [pp.durations[k], *c[:, 0], *c[:, 1], *c[:, 2], *yaw]))
        (folder / f"{name}.csv").write_text("\n".join(rows) + "\n")
        written.append(folder / f"{name}.csv")
    (folder / "crazyflies.yaml").write_text("\n".join(lines) + "\n")
    return [folder / "crazyflies.yaml"] + written


def run_corridor(args, quiet: bool, say) -> int:
    """``flatpilot team`` with the corridor planner; returns the exit code (0, 1, 2).

    Parameters
    ----------
    args : argparse.Namespace
        ``scenario`` (world name or ``.toml`` file), ``robots``, ``pattern``, and optionally
        ``seed``, ``out``, ``json``.
    quiet : bool
        Print nothing but errors.
    say : callable
        ``say(quiet, *lines)`` prints lines unless quiet.
    """
    from flatpilot.output import check_name, check_output_folder
    from flatpilot.teams.flight import fly_swarm
    from flatpilot.teams.swarm import swarm_problem
    from flatpilot.teams.swarm_planner import plan_swarm

    scenario = args.scenario or "swarm"
    if str(scenario).endswith(".toml"):
        settings = read_team_file(scenario)
    else:
        seed = getattr(args, "seed", None) or 0
        settings = {"problem": swarm_problem(scenario, args.robots, pattern=args.pattern, seed=seed),
                    "suboptimality": 1.5, "time_limit": 300.0, "name": scenario}
    default = Path("flatpilot-out") / check_name(f"team-{settings['name']}", "SCENARIO")
    out = check_output_folder(getattr(args, "out", None) or default, "--out")
    problem = settings["problem"]
    say(quiet, f"planning {settings['name']}: {problem.n_robots} robots (corridor: ECBS w = "
               f"{settings['suboptimality']:g}, minimum snap in safe corridors)")
    plan = plan_swarm(problem, suboptimality=settings["suboptimality"], time_limit=settings["time_limit"])
    flight = fly_swarm(plan) if plan.trajectories is not None else None
    written = _write(out, plan, flight, settings["name"])
    ok = bool(plan) and bool(flight)
    summary = swarm_summary(plan, flight)
    if getattr(args, "json", False):
        print(json.dumps({"scenario": settings["name"], "ok": ok, "summary": summary, "out": str(out)}))
    line = f"plan {plan.status.value} in {plan.seconds['total']:.1f} s"
    if plan.trajectories is not None:
        line += (f": makespan {plan.makespan:.1f} s, closest pair {plan.min_pair_distance:.3f} m (ellipsoid scaled "
                 f"{plan.min_pair_scaled:.3f} >= 2), clearance {plan.min_clearance:.3f} m")
    if flight is not None:
        line += (f"; flight {'clear' if flight else 'failed'}: closest pair {flight.min_pair_distance:.3f} m (scaled "
                 f"{flight.min_pair_scaled:.3f}), clearance {flight.min_clearance:.3f} m, RMSE <= {flight.rmse.max():.2g} m")
    if not ok:
        line += "\nmission failed: " + (plan.message or "a robot came too close in flight or did not complete")
    say(quiet, line, *(f"wrote {p}" for p in written))
    return 0 if ok else 1


def _write(out: Path, plan, flight, name) -> list[Path]:
    from flatpilot.output import claim_output_folder, record_outputs
    from flatpilot.teams.scene import swarm_scene

    claim_output_folder(out, "--out")
    record_outputs(out, ["plan.json", "summary.json", "scene.json", "index.html", "scene.png", "crazyswarm"])
    trajectories = [t.to_dict() for t in plan.trajectories] if plan.trajectories is not None else None
    (out / "plan.json").write_text(json.dumps({"scenario": name, "summary": plan.summary(),
                                               "robots": list(plan.problem.names), "trajectories": trajectories}))
    (out / "summary.json").write_text(json.dumps(swarm_summary(plan, flight), indent=1))
    scene = swarm_scene(plan, flight, title=f"{name}: swarm of {plan.problem.n_robots}")
    (out / "scene.json").write_text(json.dumps(scene))
    written = [out / "plan.json", out / "summary.json", out / "scene.json"]
    try:
        from flatpilot.viz.viewer import write_viewer
        from flatpilot.viz.world_plot import plot_scene
    except ImportError:
        pass
    else:
        written += [write_viewer(scene, out / "index.html"), plot_scene(scene, out / "scene.png")]
    if plan.trajectories is not None:
        written += write_crazyswarm(plan, out / "crazyswarm")[:1]
    return written


def _number(path, where, key, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FileFormatError(path, f"{where}: {key}: expected a number, got {value!r}")
    return float(value)


def _points(path, where, key, value) -> np.ndarray:
    try:
        points = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise FileFormatError(path, f"{where}: {key}: expected a list of [x, y, z] points (m)") from None
    if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
        raise FileFormatError(path, f"{where}: {key}: expected a list of finite [x, y, z] points (m)")
    return points

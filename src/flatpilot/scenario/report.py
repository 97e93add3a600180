"""The report folder of a flight, written atomically (a temporary folder, then one rename).

Contents: ``summary.json`` (status, message, metrics, stage timings, seed, versions),
``scenario.toml`` (what was flown), ``trajectory.json`` and ``trajectory.csv`` (Crazyflie /
Crazyswarm piecewise polynomial), ``flight.npz`` and ``flight.csv``, ``world.png`` (3-D world,
path, planned and flown trajectories), ``views.png`` (top and side views), ``tracking.png``
(position against the reference, error, ``Psi``, rotor thrusts), ``flight.gif`` (and
``flight.mp4`` when ffmpeg is on the PATH; neither without ``animation``), ``limits.png`` (with
``[trajectory] method = "time-optimal"``: speed and rotor thrusts of minimum snap and time-optimal
against the limits), and ``index.html``, the interactive viewer,
self-contained and offline, and the marker :data:`~flatpilot.scenario.output.MARKER` listing them.

A failed mission still gets its report, with whatever stages produced.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from flatpilot.errors import InvalidInput
from flatpilot.scenario.output import check_output_folder, write_marker

__all__ = ["write_report", "scene_of", "summary_of"]


def _versions() -> dict:
    import numba
    import scipy

    import flatpilot

    return {"flatpilot": flatpilot.__version__, "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__}


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def summary_of(report) -> dict:
    """The machine-readable summary of a :class:`FlightReport` (what ``--json`` prints)."""
    s = report.scenario
    return _jsonable({
        "scenario": s.name, "source": s.source, "seed": s.seed, "status": report.status.name,
        "success": bool(report.status), "message": report.message, "metrics": report.metrics,
        "timings": report.timings, "waypoints": report.waypoints, "target": report.target,
        "report_dir": str(report.report_dir) if report.report_dir else None, "versions": _versions(),
    })


def scene_of(report, max_samples: int = 4000) -> dict:
    """The viewer's scene dictionary (see :mod:`flatpilot.viz.scene`) for a report."""
    if report.scenario.robot in ("unicycle", "car"):
        return _jsonable(_ground_scene(report, max_samples))
    world = report.world
    b = world.bounds
    scene = {
        "title": f"flatpilot - {report.scenario.name}",
        "bounds": [b.lower[0], b.upper[0], b.lower[1], b.upper[1], b.lower[2], b.upper[2]],
        "boxes": [[x.lower[0], x.upper[0], x.lower[1], x.upper[1], x.lower[2], x.upper[2]] for x in world.boxes()],
        "polytopes": [_polytope_mesh(p) for p in world.polytopes()],
        "markers": [{"name": "start", "position": list(report.scenario.mission.start), "radius": 0.3}],
        "status": report.message,
    }
    if report.target is not None:
        name = "pad" if report.scenario.mission.land else "goal"
        scene["markers"].append({"name": name, "position": report.target, "radius": 0.5 if report.scenario.mission.land else 0.3})
    from flatpilot.vehicles import preset

    params = preset(report.scenario.vehicle.preset)
    robot = {"name": report.scenario.vehicle.preset, "arm_length": params.arm_length, "frame": params.frame}
    if report.waypoints is not None:
        robot["path"] = report.waypoints
    if report.trajectory is not None:
        t = np.linspace(0.0, report.trajectory.duration, min(max_samples, 600))
        robot["planned"] = {"t": t, "p": report.trajectory.flat_outputs(t)[:, 0:3]}
    if report.result is not None:
        res = report.result
        keep = np.unique(np.linspace(0, len(res.time) - 1, min(max_samples, len(res.time))).astype(int))
        robot["flown"] = {"t": res.time[keep], "p": res.positions[keep], "q": res.states[keep, 6:10]}
    scene["robots"] = [robot]
    return _jsonable(scene)


_GROUND_HEIGHT = 0.4  # m, how tall the viewer draws a 2-D map's obstacles


def _rectangles(occupied):
    """Cover the True cells of a 2-D array with rectangles ``(i0, i1, j0, j1)`` (half-open).

    Runs along the second axis are merged with identical runs of the following rows, so walls
    and shelves come out as one rectangle each.
    """
    done, open_ = [], {}
    for i, row in enumerate(np.vstack([occupied, np.zeros((1, occupied.shape[1]), bool)])):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], row.astype(np.int8), [0]])))
        runs = set(zip(edges[::2].tolist(), edges[1::2].tolist()))
        for run in list(open_):
            if run not in runs:
                done.append((open_.pop(run), i, *run))
        for run in runs - set(open_):
            open_[run] = i
    return done


def _ground_scene(report, max_samples):
    grid, s = report.world, report.scenario
    res = grid.resolution
    lo = grid.origin
    hi = lo + np.array(grid.shape) * res
    boxes = [[lo[0] + i0 * res, lo[0] + i1 * res, lo[1] + j0 * res, lo[1] + j1 * res, 0.0, _GROUND_HEIGHT]
             for i0, i1, j0, j1 in _rectangles(grid.occupied)]
    lift = lambda xy: np.column_stack([xy, np.full(len(xy), 0.1)])  # noqa: E731
    scene = {
        "title": f"flatpilot - {s.name}", "bounds": [lo[0], hi[0], lo[1], hi[1], 0.0, 2.0], "boxes": boxes,
        "markers": [{"name": "start", "position": [*s.mission.start[:2], 0.0], "radius": 0.3},
                    {"name": "goal", "position": [*s.mission.goal[:2], 0.0], "radius": 0.3}],
        "status": report.message,
    }
    robot = {"name": s.robot, "arm_length": report.radius, "frame": "ground"}
    if report.waypoints is not None:
        robot["path"] = lift(report.waypoints)
    if report.result is not None:
        r = report.result
        keep = np.unique(np.linspace(0, len(r.time) - 1, min(max_samples, len(r.time))).astype(int))
        theta = r.states[keep, 2]
        quat = np.column_stack([np.zeros((len(keep), 2)), np.sin(theta / 2), np.cos(theta / 2)])
        robot["planned"] = {"t": r.time[keep], "p": lift(r.reference[keep])}
        robot["flown"] = {"t": r.time[keep], "p": lift(r.states[keep, :2]), "q": quat}
    scene["robots"] = [robot]
    return scene


def _polytope_mesh(poly) -> dict:
    from scipy.spatial import ConvexHull

    v = np.asarray(poly.vertices)
    hull = ConvexHull(v)
    return {"vertices": v, "faces": hull.simplices}


def _flight_csv(result, path):
    cols = ["t", "x", "y", "z", "vx", "vy", "vz", "qx", "qy", "qz", "qw", "p", "q", "r",
            "x_ref", "y_ref", "z_ref", "yaw_ref", "f1", "f2", "f3", "f4", "psi"]
    ref = result.references
    data = np.column_stack([result.time, result.states[:, :13], ref[:, 0:3], ref[:, 15], result.rotor_thrusts, result.psi])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")


def _ground_csv(result, path):
    cols = ["t", "x", "y", "theta", "v", "w", "x_ref", "y_ref", "parking"]
    data = np.column_stack([result.time, result.states, result.inputs, result.reference, result.parking])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")


def _write_contents(report, folder: Path, scenario_text: str | None, animation: bool):
    from flatpilot.viz.viewer import write_viewer
    from flatpilot.viz.world_plot import animate_scene, plot_scene, plot_tracking

    if scenario_text:
        (folder / "scenario.toml").write_text(scenario_text)
    if report.trajectory is not None:
        from flatpilot.trajectory import to_crazyflie_csv

        report.trajectory.save(folder / "trajectory.json")
        to_crazyflie_csv(report.trajectory, folder / "trajectory.csv")
    if report.comparison is not None:
        from flatpilot.scenario.pipeline import build_vehicle
        from flatpilot.viz.limits import plot_against_limits

        params, _ = build_vehicle(report.scenario.vehicle)
        plot_against_limits({"minimum snap": report.comparison, "time-optimal": report.trajectory}, params,
                            folder / "limits.png", max_speed=report.scenario.trajectory.v_max)
    scene = scene_of(report)
    plot_scene(scene, folder / "world.png")
    plot_tracking(scene, folder / "views.png")
    if report.result is not None:
        if report.scenario.robot in ("unicycle", "car"):
            _ground_csv(report.result, folder / "flight.csv")
        else:
            report.result.save(folder / "flight.npz")
            _flight_csv(report.result, folder / "flight.csv")
        report.result.plot(folder / "tracking.png")
        if animation:
            animate_scene(scene, folder / "flight.gif")
            if shutil.which("ffmpeg"):
                animate_scene(scene, folder / "flight.mp4")
    write_viewer(scene, folder / "index.html")


def write_report(report, out_dir, scenario_text: str | None = None, option: str = "--out",
                 animation: bool = True) -> Path:
    """Write the report folder ``out_dir`` (replacing an earlier flatpilot report there) and return it.

    The folder is written beside its target and renamed into place, so a failure leaves the old
    report (or nothing). Only a folder flatpilot owns is replaced (see
    :mod:`flatpilot.scenario.output`).

    Parameters
    ----------
    report : FlightReport
    out_dir : str or Path
    scenario_text : str, optional
        Written as ``scenario.toml``.
    option : str
        The option or key that named ``out_dir``, for error messages.
    animation : bool
        Write ``flight.gif`` (and ``flight.mp4``); the slowest part of the report.

    Raises
    ------
    InvalidInput
        When ``out_dir`` is a file, a folder holding anything flatpilot did not write, or cannot
        be written (nothing is overwritten).
    """
    out = check_output_folder(out_dir, option)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; a report is an ordinary folder
    except OSError as exc:
        raise InvalidInput(f"{option}: cannot write to {out.parent} ({exc.strerror})") from None
    try:
        report.report_dir = out
        t0 = time.perf_counter()
        _write_contents(report, tmp, scenario_text, animation)
        report.timings["report"] = round(time.perf_counter() - t0, 4)
        (tmp / "summary.json").write_text(json.dumps(summary_of(report), indent=2) + "\n")
        write_marker(tmp, os.listdir(tmp))
        _move_into_place(tmp, out, option)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        report.report_dir = None
        raise
    return out


def _move_into_place(tmp: Path, out: Path, option: str) -> None:
    """Rename ``tmp`` to ``out``; an existing ``out`` (checked again: still flatpilot's) is removed."""
    if not out.exists():
        tmp.rename(out)
        return
    check_output_folder(out, option)
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
    out.rename(old)  # onto the fresh empty folder: nothing of the user's has this name
    tmp.rename(out)
    shutil.rmtree(old, ignore_errors=True)

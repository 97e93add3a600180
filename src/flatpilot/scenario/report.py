"""The report folder of a flight, written atomically (a temporary folder, then one rename).

Contents: ``summary.json`` (status, message, metrics, stage timings, seed, versions),
``scenario.toml`` (what was flown), ``trajectory.json`` and ``trajectory.csv`` (Crazyflie /
Crazyswarm piecewise polynomial), ``flight.npz`` and ``flight.csv``, ``world.png`` (3-D world,
path, planned and flown trajectories), ``views.png`` (top and side views), ``tracking.png``
(position against the reference, error, ``Psi``, rotor thrusts), with ``animation`` ``flight.gif``
(and ``flight.mp4`` when ffmpeg is on the PATH), ``limits.png`` (with
``[trajectory] method = "time-optimal"``: speed and rotor thrusts of minimum snap and time-optimal
against the limits), and ``index.html``, the interactive viewer,
self-contained and offline, and the marker :data:`~flatpilot.output.MARKER` listing them.
A payload mission writes its own set (:mod:`flatpilot.scenario.payload_report`): the load's
trajectory, tension and cable angle, the cable and the load in the viewer.
A flight on estimates (``[estimation]``) adds ``estimation.png`` (estimate vs truth, errors in
their 3-sigma bands, NEES in its 95 % chi-square bounds), ``estimation.npz`` (times, truth,
estimate, covariance, error, NEES), for ground robots ``ellipses.png`` (the paths on the map with
the 3-sigma position ellipses), the estimate and its uncertainty outlines in the scene, and the
summary's ``estimation_rmse``, ``nees_mean`` and ``tracking_rmse`` (see :func:`summary_of`).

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
from flatpilot.output import check_output_folder, write_marker
from flatpilot.viz.scene import jsonable

__all__ = ["write_report", "scene_of", "summary_of", "preload"]


def _versions() -> dict:
    import numba
    import scipy

    import flatpilot

    return {"flatpilot": flatpilot.__version__, "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__}


def summary_of(report) -> dict:
    """The machine-readable summary of a :class:`FlightReport` (what ``--json`` prints).

    A flight on estimates adds ``estimation_rmse`` (m), ``nees_mean``, ``tracking_rmse`` (m) and
    ``estimation`` (``filter``, ``nees_dof``, the one-run 95 % chi-square ``nees_bounds`` and the
    fraction ``nees_inside`` of samples inside them).

    Parameters
    ----------
    report : FlightReport
        The flight.
    """
    s = report.scenario
    return jsonable({
        "scenario": s.name, "source": s.source, "seed": s.seed, "status": report.status.name,
        "success": bool(report.status), "message": report.message, "metrics": report.metrics,
        "timings": report.timings, "waypoints": report.waypoints, "target": report.target,
        "report_dir": str(report.report_dir) if report.report_dir else None, "versions": _versions(),
        **_estimation_summary(report),
    })


def _estimation_summary(report) -> dict:
    """The summary's estimation fields (none for a flight on the true state)."""
    if report.estimation is None:
        return {}
    from flatpilot.viz.estimation import nees_bounds

    data = _estimation_data(report)
    lo, hi = nees_bounds(int(data["dof"]))
    inside = float(np.mean((data["nees"] >= lo) & (data["nees"] <= hi)))
    m = report.metrics
    return {"estimation_rmse": m["estimation_rmse"], "nees_mean": m["nees_mean"], "tracking_rmse": m["tracking_rmse"],
            "estimation": {"filter": report.scenario.estimation.filter, "nees_dof": int(data["dof"]),
                           "nees_bounds": [lo, hi], "nees_inside": inside}}


def _estimation_data(report) -> dict:
    """Times, truth, estimate, covariance, error and NEES of a flight on estimates (``estimation.npz``)."""
    est = report.estimation
    if report.scenario.robot in ("unicycle", "car"):
        return {"t": est.times, "truth": est.truth, "estimate": est.estimates, "covariance": est.covariances,
                "error": est.errors(), "nees": est.nees(), "dof": 3}
    return {"t": est.simulation.time, "truth": est.simulation.states[:, 0:10], "estimate": est.estimates,
            "covariance": est.covariances, "error": est.errors, "nees": est.nees, "dof": est.errors.shape[-1]}


def _write_estimation(report, folder: Path, scene: dict) -> None:
    """``estimation.npz``, ``estimation.png`` and (ground robots) ``ellipses.png`` of a flight on estimates."""
    if report.estimation is None:
        return
    from flatpilot.viz.estimation import plot_ellipses, plot_estimate, plot_ground_estimate

    np.savez_compressed(folder / "estimation.npz", **_estimation_data(report))
    est = report.estimation
    if report.scenario.robot in ("unicycle", "car"):
        plot_ground_estimate(est, folder / "estimation.png")
        plot_ellipses(est.truth, est.estimates, est.covariances, folder / "ellipses.png",
                      every=max(1, len(est.truth) // 25), obstacles=scene["boxes"],
                      scale=_ellipse_scale(est.covariances[:, :2, :2], scene))
    else:
        plot_estimate(est, folder / "estimation.png")


def _ellipse_scale(covariances, scene) -> float:
    """How much the uncertainty ellipses are magnified to be seen in the scene's world."""
    from flatpilot.viz.estimation import magnification

    b = np.asarray(scene["bounds"], float)
    return magnification(covariances, float(np.linalg.norm(b[1::2] - b[0::2])))


def _estimate_in_scene(report, robot: dict, bounds, height: float | None = None) -> dict:
    """``robot`` with the filter's estimated path and its 3-sigma uncertainty outlines (ground robots
    at ``height``: 2-D ellipses; quadrotors: the principal sections of the 3-D ellipsoids)."""
    if report.estimation is None:
        return robot
    from flatpilot.viz import scene as build
    from flatpilot.viz.estimation import uncertainty_outlines

    est = report.estimation
    if height is not None:
        t, p, P = est.times, np.column_stack([est.estimates[:, :2], np.full(len(est.times), height)]), est.covariances
        scale = _ellipse_scale(P[:, :2, :2], {"bounds": bounds})
        outlines = uncertainty_outlines(p[:, :2], P[:, :2, :2], height=height, scale=scale)
    else:
        t, p, P = est.simulation.time, est.estimates[:, 0:3], est.covariances[:, 0:3, 0:3]
        scale = _ellipse_scale(P, {"bounds": bounds})
        outlines = uncertainty_outlines(p, P, scale=scale)
    if not np.any(P):  # a filter without covariance (the complementary filter): no outlines
        outlines = []
    keep = build.downsample_indices(t, 600)
    return build.robot_estimate(robot, t[keep], p[keep], outlines, scale=scale)


def scene_of(report, max_samples: int = 4000) -> dict:
    """The viewer's scene dictionary (see :mod:`flatpilot.viz.scene`) for a report.

    Parameters
    ----------
    report : FlightReport
        The flight (quadrotor or ground robot).
    max_samples : int, optional
        Most flown samples kept (planned: at most 600).
    """
    from flatpilot.viz import scene as build

    if report.payload is not None:
        from flatpilot.scenario.payload_report import payload_scene

        return payload_scene(report, max_samples)
    s = report.scenario
    res = report.result
    keep = None if res is None else np.unique(np.linspace(0, len(res.time) - 1, min(max_samples, len(res.time))).astype(int))
    if s.robot in ("unicycle", "car"):
        grid = report.world
        lo, hi = grid.origin, grid.origin + np.array(grid.shape) * grid.resolution
        lift = lambda xy: np.column_stack([xy, np.full(len(xy), 0.1)])  # noqa: E731
        planned = flown = None
        if res is not None:
            theta = res.states[keep, 2]
            quat = np.column_stack([np.zeros((len(keep), 2)), np.sin(theta / 2), np.cos(theta / 2)])
            planned = (res.time[keep], lift(res.reference[keep]))
            flown = (res.time[keep], lift(res.states[keep, :2]), quat)
        robot = build.robot(s.robot, report.radius, "ground", planned=planned, flown=flown,
                            path=None if report.waypoints is None else lift(report.waypoints))
        robot = _estimate_in_scene(report, robot, [lo[0], hi[0], lo[1], hi[1], 0.0, 2.0], height=0.1)
        return build.build_scene(
            f"flatpilot - {s.name}", [lo[0], hi[0], lo[1], hi[1], 0.0, 2.0],
            boxes=build.occupancy_boxes(grid.occupied, lo, grid.resolution, _GROUND_HEIGHT),
            markers=[build.marker("start", [*s.mission.start[:2], 0.0], 0.3),
                     build.marker("goal", [*s.mission.goal[:2], 0.0], 0.3)],
            robots=[robot], status=report.message)
    from flatpilot.vehicles import preset

    world, b = report.world, report.world.bounds
    markers = [build.marker("start", s.mission.start, 0.3)]
    if report.target is not None:
        markers.append(build.marker("pad" if s.mission.land else "goal", report.target, 0.5 if s.mission.land else 0.3))
    planned = None
    if report.trajectory is not None:
        t = np.linspace(0.0, report.trajectory.duration, min(max_samples, 600))
        planned = (t, report.trajectory.flat_outputs(t)[:, 0:3])
    params = preset(s.vehicle.preset)
    robot = build.robot(s.vehicle.preset, params.arm_length, params.frame, path=report.waypoints, planned=planned,
                        flown=None if res is None else (res.time[keep], res.positions[keep], res.states[keep, 6:10]))
    robot = _estimate_in_scene(report, robot, [b.lower[0], b.upper[0], b.lower[1], b.upper[1], b.lower[2], b.upper[2]])
    return build.build_scene(
        f"flatpilot - {s.name}", [b.lower[0], b.upper[0], b.lower[1], b.upper[1], b.lower[2], b.upper[2]],
        boxes=build.box_extents(world.boxes()), polytopes=[build.polytope_mesh(p.vertices) for p in world.polytopes()],
        markers=markers, robots=[robot], status=report.message)


_GROUND_HEIGHT = 0.4  # m, how tall the viewer draws a 2-D map's obstacles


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
    if report.payload is not None:
        from flatpilot.scenario.payload_report import write_payload_contents

        write_payload_contents(report, folder, animation)
        return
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
        _write_estimation(report, folder, scene)
        if animation:
            animate_scene(scene, folder / "flight.gif")
            if shutil.which("ffmpeg"):
                animate_scene(scene, folder / "flight.mp4")
    write_viewer(scene, folder / "index.html")


def preload() -> None:
    """Load what writing a report needs, ahead of it: the plotting modules, matplotlib's Agg canvas,
    3-D axes and fonts (a throwaway figure drawn once). Work for a wait (``fly(while_waiting=)``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from flatpilot.viz import flight, viewer, world_plot  # noqa: F401

    fig = Figure(figsize=(1.0, 1.0))
    FigureCanvasAgg(fig)
    fig.add_subplot(projection="3d").set_title("flatpilot")
    fig.canvas.draw()


def write_report(report, out_dir, scenario_text: str | None = None, option: str = "--out",
                 animation: bool = False) -> Path:
    """Write the report folder ``out_dir`` (replacing an earlier flatpilot report there) and return it.

    The folder is written beside its target and renamed into place, so a failure leaves the old
    report (or nothing). Only a folder flatpilot owns is replaced (see
    :mod:`flatpilot.output`).

    Parameters
    ----------
    report : FlightReport
    out_dir : str or Path
    scenario_text : str, optional
        Written as ``scenario.toml``.
    option : str
        The option or key that named ``out_dir``, for error messages.
    animation : bool
        Also write ``flight.gif`` (and ``flight.mp4``), the slowest part of the report (off by
        default: ``index.html`` animates the flight too).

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

"""The report folder of a payload mission (:mod:`flatpilot.scenario.payload_mission`).

Beside ``summary.json`` and ``scenario.toml`` (written by :func:`flatpilot.scenario.report.write_report`):
``load_trajectory.json`` (the planned load trajectory: piecewise polynomial and yaw),
``flight.npz`` and ``flight.csv`` (every step: load and quadrotor positions, tension, cable angle,
clearances), ``world.png`` and ``views.png`` (the world with the load's path, the quadrotor's
planned and flown trajectories and the load's flown path), ``tracking.png`` (load tracking,
tension and cable angle, :func:`flatpilot.viz.payload.plot_payload_flight`), ``flight.gif``
(with ``animation``) and ``index.html``, the viewer, which draws the cable and the load.

Examples
--------
>>> sorted(PAYLOAD_CSV_COLUMNS)[:3]
['cable_angle', 'clearance_cable', 'clearance_load']
"""

from __future__ import annotations

import json
import shutil

import numpy as np

__all__ = ["payload_scene", "write_payload_contents", "PAYLOAD_CSV_COLUMNS"]

#: Columns of ``flight.csv`` (SI units; the angle in rad, ``slack`` 1 where the cable is slack).
PAYLOAD_CSV_COLUMNS = ("t", "x_L", "y_L", "z_L", "vx_L", "vy_L", "vz_L", "x_Q", "y_Q", "z_Q", "qx", "qy", "qz", "qw",
                       "tension", "cable_angle", "slack", "x_L_ref", "y_L_ref", "z_L_ref",
                       "clearance_quadrotor", "clearance_load", "clearance_cable")


def payload_scene(report, max_samples: int = 4000) -> dict:
    """The viewer's scene (:mod:`flatpilot.viz.scene`) of a payload mission, the load on its cable included.

    Parameters
    ----------
    report : FlightReport
        A report whose ``payload`` is set.
    max_samples : int, optional
        Most flown samples kept (planned: at most 600).
    """
    from flatpilot.trajectory.payload_flatness import payload_flat_state
    from flatpilot.vehicles import preset
    from flatpilot.viz import scene as build

    s, outcome = report.scenario, report.payload
    world, b = report.world, report.world.bounds
    markers = [build.marker("start", s.mission.start, 0.3), build.marker("drop-off", outcome.goal, 0.3)]
    planned = flown = load = None
    ref, fl = outcome.reference, outcome.flight
    if ref is not None:
        t = ref.t0 + np.linspace(0.0, ref.duration, min(max_samples, 600))
        planned = (t - ref.t0, payload_flat_state(ref.load_outputs(t), outcome.params).quad_flat[:, :3])
    if fl is not None:
        keep = np.unique(np.linspace(0, len(fl.time) - 1, min(max_samples, len(fl.time))).astype(int))
        flown = (fl.time[keep], fl.quad_positions[keep], fl.states[keep, 12:16])
        load = (fl.time[keep], fl.states[keep, 0:3])
    path = report.waypoints if report.waypoints is not None else np.array([s.mission.start, outcome.goal])
    params = preset(s.vehicle.preset)
    robot = build.robot(s.vehicle.preset, params.arm_length, params.frame, path=path, planned=planned, flown=flown,
                        load=load, load_radius=max(outcome.params.load_radius, 1e-3))
    return build.build_scene(
        f"flatpilot - {s.name}", [b.lower[0], b.upper[0], b.lower[1], b.upper[1], b.lower[2], b.upper[2]],
        boxes=build.box_extents(world.boxes()), markers=markers, robots=[robot], status=report.message)


def write_payload_contents(report, folder, animation: bool) -> None:
    """Write the payload mission's files (module docstring) into ``folder``.

    Parameters
    ----------
    report : FlightReport
        A report whose ``payload`` is set.
    folder : pathlib.Path
        The (temporary) report folder.
    animation : bool
        Also write ``flight.gif`` (and ``flight.mp4`` when ffmpeg is on the PATH).
    """
    from flatpilot.viz.payload import plot_payload_flight
    from flatpilot.viz.viewer import write_viewer
    from flatpilot.viz.world_plot import animate_scene, plot_scene, plot_tracking

    outcome = report.payload
    if outcome.reference is not None:
        ref = outcome.reference
        (folder / "load_trajectory.json").write_text(json.dumps(
            {"format": "flatpilot-load-trajectory-1", "yaw": ref.yaw, "position": ref.position.to_dict()}) + "\n")
    scene = payload_scene(report)
    plot_scene(scene, folder / "world.png")
    plot_tracking(scene, folder / "views.png")
    fl = outcome.flight
    if fl is not None:
        np.savez_compressed(folder / "flight.npz", time=fl.time, states=fl.states, tension=fl.tension,
                            control=fl.control, rows=fl.rows, quad_positions=fl.quad_positions,
                            clearance=outcome.clearance, cable_length=fl.cable_length)
        data = np.column_stack([fl.time, fl.states[:, 0:6], fl.quad_positions, fl.states[:, 12:16], fl.tension,
                                fl.cable_angle, fl.slack.astype(float), fl.rows[:, 0:3], outcome.clearance.T])
        np.savetxt(folder / "flight.csv", data, delimiter=",", header=",".join(PAYLOAD_CSV_COLUMNS), comments="",
                   fmt="%.9g")
        plot_payload_flight(fl, folder / "tracking.png", title=f"{report.scenario.name}: {report.status.value}",
                            min_tension=outcome.min_tension)
        if animation:
            animate_scene(scene, folder / "flight.gif")
            if shutil.which("ffmpeg"):
                animate_scene(scene, folder / "flight.mp4")
    write_viewer(scene, folder / "index.html")

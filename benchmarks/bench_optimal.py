"""Time-optimal flight against minimum snap on the same rotor limits, on three courses.

For each course: time-optimal multiple shooting (:func:`flatpilot.optimal.time_optimal_waypoints`,
IPOPT) against (a) minimum snap scaled to the same limits (:func:`scale_to_limits`) and (b)
minimum snap with optimized durations (:func:`optimize_durations`) then scaled. Lap times, peak
rotor-thrust use (fraction of the plan's limit: exact held inputs for the time-optimal
trajectory, the feasibility maxima for minimum snap), solve times, and each trajectory flown by
the SE(3) controller on the crazyflie (flown time, RMSE, final error). The ``window`` course is
the built-in scenario's pruned path through its world, with the world's obstacles as clearance
constraints.

Run: ``python benchmarks/bench_optimal.py [--json FILE]`` (about a minute).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from flatpilot.control import SE3Controller
from flatpilot.optimal import time_optimal_waypoints
from flatpilot.optimal.waypoint_flight import scaled_min_snap
from flatpilot.sim import simulate
from flatpilot.trajectory import feasibility, optimize_durations, scale_to_limits
from flatpilot.trajectory.reference import Trajectory
from flatpilot.vehicles import Quadrotor, preset

THRUST_FRACTION = 0.9


def courses():
    """Name -> (waypoints (M, 3), world or None)."""
    from flatpilot.scenario.builtin import builtin_scenario
    from flatpilot.scenario.pipeline import plan

    window = plan(builtin_scenario("window"))
    return {
        "loop (5 waypoints)": (np.array([[0, 0, 1], [2, 0, 1.5], [2, 2, 1], [0, 2, 1.5], [0, 0, 1]], float), None),
        "slalom (6 waypoints)": (np.array([[0, 0, 1], [1.5, 1, 1], [3, -1, 1], [4.5, 1, 1], [6, -1, 1], [7.5, 0, 1]], float), None),
        f"window world ({len(window.waypoints)} waypoints)": (np.asarray(window.waypoints, float), window.world),
    }


def fly(trajectory, params) -> dict:
    flight = simulate(Quadrotor(params), SE3Controller(params), trajectory, duration=trajectory.duration + 2.0, dt=0.001)
    m = flight.metrics()
    return {"flown_status": flight.status.name, "rmse_m": m["position_rmse"],
            "final_error_m": float(np.linalg.norm(flight.positions[-1] - trajectory.evaluate([trajectory.duration])[0]))}


def run_course(name, waypoints, world, params) -> dict:
    limited = params.replace(rotor_thrust_max=THRUST_FRACTION * params.rotor_thrust_max)
    start = time.perf_counter()
    res = time_optimal_waypoints(waypoints, params, thrust_fraction=THRUST_FRACTION, world=world,
                                 radius=0.1 if world is not None else 0.0)
    ocp_wall = time.perf_counter() - start
    assert res, f"{name}: time-optimal plan failed: {res.reason}"
    rows = {"time-optimal": {"lap_s": res.lap_time, "solve_s": ocp_wall,
                             "peak_thrust_use": float(res.solution.inputs.max() / limited.rotor_thrust_max),
                             **fly(res.trajectory, params)}}

    start = time.perf_counter()
    scaled = scaled_min_snap(waypoints, limited, max_tilt=1.2)
    scaled_wall = time.perf_counter() - start
    assert abs(scaled.duration - res.warm_start.duration) < 1e-9 * scaled.duration
    rows["min-snap scaled"] = {"lap_s": scaled.duration, "solve_s": scaled_wall,
                               "peak_thrust_use": feasibility(scaled, limited).maxima["rotor_thrust"] / limited.rotor_thrust_max,
                               **fly(scaled, params)}

    start = time.perf_counter()
    allocation = optimize_durations(waypoints, scaled.durations, time_weight=1.0)
    optimized, _ = scale_to_limits(Trajectory(allocation.trajectory), limited)
    opt_wall = time.perf_counter() - start
    rows["min-snap optimized durations"] = {"lap_s": optimized.duration, "solve_s": opt_wall,
                                            "peak_thrust_use": feasibility(optimized, limited).maxima["rotor_thrust"] / limited.rotor_thrust_max,
                                            **fly(optimized, params)}
    # the same plan checked: the time-optimal lap is never slower than the scaled minimum snap
    assert rows["time-optimal"]["lap_s"] <= rows["min-snap scaled"]["lap_s"]
    for method, row in rows.items():
        assert row["flown_status"] == "COMPLETE", f"{name} {method}: {row['flown_status']}"
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the results to this file")
    args = parser.parse_args()
    params = preset("crazyflie")
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"vehicle: {params.name}, plans at {THRUST_FRACTION:.0%} of rotor_thrust_max = {params.rotor_thrust_max:.4g} N")
    results = {}
    for name, (W, world) in courses().items():
        rows = run_course(name, W, world, params)
        results[name] = rows
        print(f"\n{name}")
        print(f"  {'method':30s} {'lap s':>7s} {'vs scaled':>9s} {'solve s':>8s} {'peak thrust':>11s} {'RMSE cm':>8s} {'final cm':>8s}")
        ref = rows["min-snap scaled"]["lap_s"]
        for method, row in rows.items():
            print(f"  {method:30s} {row['lap_s']:7.3f} {row['lap_s'] / ref:9.2f} {row['solve_s']:8.2f} "
                  f"{row['peak_thrust_use']:11.2f} {100 * row['rmse_m']:8.2f} {100 * row['final_error_m']:8.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()

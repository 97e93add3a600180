"""Payload closed-loop speed: the quadrotor with a cable-suspended load, one vehicle and batches.

No peer we know of simulates a cable-suspended load (RotorPy, the closest, has none), so the
yardstick is flatpilot's own quadrotor SE(3) closed loop, timed in the same run: on a shared
machine absolute rates move with the load, the ratio much less.

Every payload run tracks a rest-to-rest minimum-derivative load trajectory (4 m, 6 s) with the
CDC 2013 cable controller and with the flatness-fed SE(3) law, hector parameters, 0.3 kg on 1 m,
1 kHz, rotor limits on, the control reference rows precomputed. The pair flies in the same
generic compiled loop as the quadrotor (plant kind ``payload``), through ``simulate_payload``;
each run is checked to complete, and its load to end within 0.5 m of the trajectory's end (the
flatness-fed SE(3) law leaves the swing undamped). Targets: >= 1 M steps/s for one vehicle, >= 3 M vehicle-steps/s in batches.

Planner (``--planner``): the window planner (IPOPT, exact derivatives) through a tall opening
(hummingbird, 0.1 kg on 0.5 m) and, by lowering the opening, with 0.1 kg on a 1 m cable through
openings of 1.3 m, 1.0 m and 0.9 m (the last lower than the cable), then the 0.9 m opening from
scratch by ``plan_by_lowering``: wall time, IPOPT iterations, status and certified clearances.

Run: ``python benchmarks/bench_payload.py [--planner]``; the numbers go to ``benchmarks/RESULTS.md``
(section Payload).
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from flatpilot.control import SE3Controller
from flatpilot.control.payload import CableController, PayloadSE3Controller
from flatpilot.sim import ExitStatus, simulate
from flatpilot.sim.payload import reference_rows, simulate_payload
from flatpilot.trajectory import min_snap_trajectory
from flatpilot.trajectory.payload_flatness import load_reference, payload_flat_state
from flatpilot.vehicles import Quadrotor, preset
from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad

DT = 1e-3


def best_of(fn, repeats=3):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def payload_rate(n_vehicles, steps, controller_class):
    p = PayloadParams(preset("hector"), load_mass=0.3, cable_length=1.0)
    sys = SuspendedLoad(p)
    ref = load_reference([[0, 0, 1], [2, 1, 1.5], [4, 0, 1]], [3.0, 3.0])
    t = np.minimum(np.arange(steps + 1) * DT, ref.duration)
    rows = reference_rows(ref, p, t)
    x0 = payload_flat_state(ref.load_outputs(t[:1]), p).states()[0]
    x0[6:9] = [0.2, 0.0, -np.sqrt(1 - 0.04)]  # a small swing to correct
    x = x0 if n_vehicles == 1 else np.tile(x0, (n_vehicles, 1))
    ctrl = controller_class(p)
    run = lambda: simulate_payload(sys, ctrl, rows, x, DT, every=steps)  # noqa: E731
    flight = run()
    end = ref.load_outputs(np.array([t[-1]]))[0, :3]
    assert np.all(np.atleast_1d(flight.status) == ExitStatus.COMPLETE), "a payload flight did not complete"
    if t[-1] >= ref.duration:
        assert np.all(np.linalg.norm(flight.states[-1][..., :3] - end, axis=-1) < 0.5), "the load missed the end"
    return n_vehicles * steps / best_of(run)


def quad_rate(n_vehicles, steps):
    p = preset("hector")
    quad = Quadrotor(p)
    traj = min_snap_trajectory([[0, 0, 2], [2, 1, 2.5], [4, 0, 2]], [3.0, 3.0])
    x0 = quad.hover_state([0.1, 0.0, 2.0])
    x = x0 if n_vehicles == 1 else np.tile(x0, (n_vehicles, 1))
    run = lambda: simulate(quad, SE3Controller(p), traj, duration=steps * DT, dt=DT,  # noqa: E731
                           initial_state=x, record_every=steps)
    assert np.all(run().status_codes == ExitStatus.COMPLETE), "a quadrotor flight did not complete"
    return n_vehicles * steps / best_of(run)


def planner():
    from flatpilot.trajectory.payload_window import plan_by_lowering, plan_through_window, window_world

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}")
    short = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=0.5, load_radius=0.05)
    plan = plan_through_window(short, window_world((-0.8, 0.6), (0.8, 2.2)), [-2.0, 0, 1.0], [2.0, 0, 1.0],
                               duration=5.0, quad_radius=0.25, vias=3, dt=0.05)
    _report("1.6 m opening, 0.5 m cable", plan)
    pair = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=1.0, load_radius=0.05)
    start, goal = np.array([-0.9, 0, 1.3]), np.array([3.5, 0, 1.3])
    from flatpilot.trajectory.spline import min_derivative
    guess = min_derivative(np.vstack([start, goal]), [3.0], order=7).evaluate(np.linspace(0, 3.0, 8)[1:-1])
    for top, iterations in ((2.5, 150), (2.2, 150), (2.1, 400)):
        world = window_world((-0.6, 1.2), (0.6, top), room_lower=(-3.5, -2.0, 0.0), room_upper=(4.5, 2.0, 3.5))
        plan = plan_through_window(pair, world, start, goal, duration=3.0, quad_radius=0.2, vias=6, dt=0.03,
                                   initial=guess, max_iter=iterations)
        _report(f"{top - 1.2:.1f} m opening, 1 m cable (warm start)", plan)
        if not plan:
            break
        guess = plan.vias
    plan = plan_by_lowering(pair, start, goal, opening_lower=(-0.6, 1.2), opening_upper=(0.6, 2.1), duration=3.0,
                            quad_radius=0.2, start_top=2.5, steps=2, vias=6, dt=0.03, max_iter=400,
                            room_lower=(-3.5, -2.0, 0.0), room_upper=(4.5, 2.0, 3.5))
    _report("0.9 m opening, plan_by_lowering, 2 steps", plan)


def _report(name, plan):
    cl = ", ".join(f"{k} {v:.3f}" for k, v in plan.clearance.items())
    print(f"{name:<40} {plan.status.name:<10} {plan.solve_time:7.1f} s {plan.iterations:4d} it  {cl}  {plan.reason}")


def loop_speed():
    """The closed-loop part: payload (both laws) beside the quadrotor SE(3) loop, rates and ratios."""
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}")
    cases = [("one vehicle", 1, 200_000), ("batch of 1,000", 1000, 2000), ("batch of 10,000", 10_000, 500)]
    print(f"{'case':<18} {'cable ctrl':>14} {'SE(3)+ff':>14} {'quad SE(3)':>14} {'cable/quad':>11}")
    for name, n, steps in cases:
        cable = payload_rate(n, steps, CableController)
        se3 = payload_rate(n, steps, PayloadSE3Controller)
        quad = quad_rate(n, steps)
        print(f"{name:<18} {cable / 1e6:>11.2f} M/s {se3 / 1e6:>11.2f} M/s {quad / 1e6:>11.2f} M/s {cable / quad:>10.2f}x")


if __name__ == "__main__":
    import sys

    planner() if "--planner" in sys.argv else loop_speed()

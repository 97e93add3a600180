"""Campaign throughput and memory: many randomized runs of a built-in scenario, planned once.

Runs the default campaign of ``flatpilot sweep SCENARIO`` (wind, gusts, mass and inertia, sensor
noise, start offset; :data:`flatpilot.campaigns.spec.DEFAULT_VARY`) with the local executor and
prints, per campaign size, the wall time of the flights, runs/s, vehicle-steps/s, the success
rate, the peak resident memory of the process, and where the time goes per run (drawing the run
table, building the per-vehicle rows and the seeded gusts, the batched ``simulate`` call, the
compiled reduction to metrics). Side by side, the yardstick: the same number of vehicle-steps
flown as one bare ``simulate`` batch of the nominal vehicle (no perturbation, no noise, no gusts,
no world guard) - the compiled loop alone; the ratio is what the campaign adds to it.

Run: ``python benchmarks/bench_campaigns.py [--scenario rubble] [--runs 10000 100000] [--batch 512]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import time
from concurrent.futures import Executor, Future

import numpy as np

from flatpilot.campaigns.runner import fly_runs, prepare_campaign, run_campaign
from flatpilot.campaigns.spec import default_campaign


def bare_loop(plan, vehicles: int) -> float:
    """Seconds of one ``simulate`` batch of the nominal vehicle, recorded as the campaign records."""
    from flatpilot.sim import simulate

    sim = plan.scenario.simulation
    x0 = plan.vehicle.hover_state(np.array(plan.scenario.mission.start, float),
                                  yaw=float(plan.trajectory.flat_outputs(np.zeros(1))[0, 15]))
    start = time.perf_counter()
    simulate(plan.vehicle, plan.controller, plan.trajectory, duration=plan.steps * sim.dt, dt=sim.dt,
             initial_state=np.tile(x0, (vehicles, 1)), record_every=plan.record_every)
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="rubble")
    parser.add_argument("--runs", type=int, nargs="+", default=[10000, 100000])
    parser.add_argument("--batch", type=int, default=512)
    parser.add_argument("--chunk", type=int, default=2048)
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.2f}")
    spec = default_campaign(args.scenario, runs=max(args.runs))
    start = time.perf_counter()
    plan = prepare_campaign(spec)
    sim = plan.scenario.simulation
    print(f"plan once: {time.perf_counter() - start:.2f} s; flight {plan.trajectory.duration:.2f} s + settle "
          f"{sim.settle_time} s at {1 / sim.dt:.0f} Hz = {plan.steps} steps, recorded every {plan.record_every}")
    fly_runs(plan, np.arange(8), batch=8)                                     # compile and warm up
    bare = bare_loop(plan, args.batch)
    bare_rate = args.batch * plan.steps / bare
    print(f"bare simulate, {args.batch} nominal vehicles: {bare:.2f} s, {bare_rate / 1e6:.3f} M vehicle-steps/s")
    for runs in args.runs:
        campaign = spec.replace(runs=runs)
        timings = {}
        start = time.perf_counter()
        result = run_campaign(campaign, plan=plan, chunk=args.chunk, batch=args.batch,
                              executor=_Timed(timings))
        wall = time.perf_counter() - start
        steps = runs * plan.steps
        assert result.metrics.shape[0] == runs and np.isfinite(result.metrics).all()
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"{runs:7d} runs: {wall:8.2f} s, {runs / wall:7.1f} runs/s, {steps / wall / 1e6:6.3f} M vehicle-steps/s "
              f"({steps / wall / bare_rate:.2f} x the bare loop), success {100 * result.column('success').mean():5.1f} %, "
              f"peak memory {peak:7.0f} MiB")
        print("         per run: " + ", ".join(f"{k} {1e6 * v / runs:8.1f} us" for k, v in timings.items())
              + f", rest {1e6 * (wall - sum(timings.values())) / runs:8.1f} us")


class _Timed(Executor):
    """The local executor, handing each task a dict of stage timings (``fly_runs(..., timings=)``)."""

    def __init__(self, timings):
        self.timings = timings

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        future.set_result(fn(*args, timings=self.timings, **kwargs))
        return future


if __name__ == "__main__":
    main()

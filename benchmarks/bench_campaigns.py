"""Campaign throughput and memory: many randomized runs of a built-in scenario, planned once.

Runs the default campaign of ``flatpilot sweep SCENARIO`` (wind, gusts, mass and inertia, sensor
noise, start offset; :data:`flatpilot.campaigns.spec.DEFAULT_VARY`) with the local executor and
prints the wall time of the flights, the vehicle-steps per second, the success rate and the peak
resident memory of the process. Metrics are reduced per run as batches finish, so memory stays
bounded by the batch, not the campaign. No peer offers batched Monte Carlo missions to compare
with; the yardstick is one ``flatpilot fly`` (the same scenario, one run).

Run: ``python benchmarks/bench_campaigns.py [--scenario rubble] [--runs 10000 100000] [--batch 256]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import time

from flatpilot.campaigns.runner import prepare_campaign, run_campaign
from flatpilot.campaigns.spec import default_campaign


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="rubble")
    parser.add_argument("--runs", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--chunk", type=int, default=2048)
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    spec = default_campaign(args.scenario, runs=max(args.runs))
    start = time.perf_counter()
    plan = prepare_campaign(spec)
    print(f"plan once: {time.perf_counter() - start:.2f} s; flight {plan.trajectory.duration:.2f} s + settle "
          f"{plan.scenario.simulation.settle_time} s at {1 / plan.scenario.simulation.dt:.0f} Hz")
    run_campaign(spec.replace(runs=8), plan=plan, chunk=8, batch=8)          # compile and warm up
    for runs in args.runs:
        campaign = spec.replace(runs=runs)
        start = time.perf_counter()
        result = run_campaign(campaign, plan=plan, chunk=args.chunk, batch=args.batch)
        wall = time.perf_counter() - start
        steps = runs * round((plan.trajectory.duration + plan.scenario.simulation.settle_time) / plan.scenario.simulation.dt)
        assert result.metrics.shape[0] == runs and (result.metrics == result.metrics).all()
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"{runs:7d} runs: {wall:8.2f} s, {steps / wall / 1e6:6.2f} M vehicle-steps/s, success "
              f"{100 * result.column('success').mean():5.1f} %, peak memory {peak:7.0f} MiB")


if __name__ == "__main__":
    main()

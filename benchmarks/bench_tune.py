"""Gain-tuning speed: flatpilot's batched particle swarm beside pyswarms driving RotorPy, one run.

Full instance (flatpilot only): 32 particles x 50 iterations x 4 flights of 10 s at 500 Hz,
32 million vehicle-steps, Crazyflie, for the hover PD (seed 001's controller) and Lee's SE(3);
wall time of the whole ``tune`` call (held-out validation included). Target: under 5 s. Each run
asserts it solved the problem: every held-out flight completed and the tuned gains track no worse
than the defaults; the peer's best RMSE is finite and tracks (below 1 m), as does flatpilot's.

Small instance, side by side: 4 particles x 2 iterations x 1 circle of 1 s at 500 Hz.
flatpilot tunes its SE(3) controller; the peer is ``pyswarms.single.GlobalBestPSO`` calling one
RotorPy ``Multirotor`` + ``SE3Control`` simulation per particle (its own ``step`` loop,
aerodynamics off, reference samples precomputed outside the timing). Both report vehicle-steps
per second and the ratio.

Run: ``python benchmarks/bench_tune.py [--executor local|process|dask|dask://HOST:PORT]``
(needs the ``bench`` extra for the peer; the peer is skipped with the reason when missing).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import tempfile
import time

import numpy as np

from flatpilot.tuning import TuningProblem, tune

DT = 0.002
FULL = dict(particles=32, iterations=50, scenario="tracking", scenario_count=4, flight_time=10.0, dt=DT,
            record_every=5, validation_count=4, seed=0)
SMALL = dict(particles=4, iterations=2, scenario="tracking", scenario_count=1, flight_time=1.0, dt=DT,
             record_every=5, validation_count=1, seed=0)


def vehicle_steps(settings) -> int:
    """Simulated vehicle-steps of the swarm (validation flights not counted)."""
    steps = int(round(settings["flight_time"] / settings["dt"]))
    return settings["particles"] * settings["iterations"] * settings["scenario_count"] * steps


def flatpilot_run(controller: str, settings: dict, executor: str):
    """Wall time (s) of one ``tune`` call, and its result."""
    tune(TuningProblem(controller=controller, **dict(settings, particles=2, iterations=1, flight_time=0.1)))
    t0 = time.perf_counter()
    result = tune(TuningProblem(controller=controller, **settings), executor=executor)
    return time.perf_counter() - t0, result


def check_tuned(result, label):
    """Assert the tuning ran to the end: every held-out flight completed, the tuned gains no worse."""
    v = result.validation
    assert np.all(v.default_status == 0) and np.all(v.tuned_status == 0), f"{label}: a held-out flight did not complete"
    assert np.all(np.isfinite(v.tuned_rmse)) and v.tuned_rmse.mean() <= v.default_rmse.mean() * (1 + 1e-9), \
        f"{label}: tuned gains track worse than the defaults"
    return v


@contextlib.contextmanager
def _elsewhere():
    """Run in a temporary working folder: pyswarms writes a ``report.log`` into the current one."""
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as folder:
        os.chdir(folder)
        try:
            yield
        finally:
            os.chdir(here)


def peer_rate(settings: dict) -> float | None:
    """Vehicle-steps per second of pyswarms + RotorPy on ``settings``, or None when not installed."""
    try:
        import pyswarms
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError as exc:
        print(f"  pyswarms + RotorPy: skipped ({exc})")
        return None
    from flatpilot.tuning.flights import tracking_set

    steps = int(round(settings["flight_time"] / DT))
    flights = tracking_set(settings["scenario_count"], settings["seed"], settings["flight_time"])
    samples = [[f.reference.update(k * DT) for k in range(steps)] for f in flights]

    def rmse(gains):
        ctrl = SE3Control(quad_params)
        ctrl.kp_pos, ctrl.kd_pos = gains[0:3], gains[3:6]
        ctrl.kp_att, ctrl.kd_att = gains[6], gains[7]
        total = 0.0
        for flat in samples:
            x0 = {"x": flat[0]["x"].copy(), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
                  "wind": np.zeros(3), "rotor_speeds": np.full(4, 1788.53)}
            vehicle = Multirotor(quad_params, initial_state=x0, aero=False)
            state, err = x0, 0.0
            for k in range(steps):
                state = vehicle.step(state, ctrl.update(k * DT, state, flat[k]), DT)
                err += float(np.sum((state["x"] - flat[min(k + 1, steps - 1)]["x"]) ** 2))
            total += np.sqrt(err / steps)
        return total / len(samples)

    default = np.array([6.5, 6.5, 15.0, 4.0, 4.0, 9.0, 310.0, 57.0])
    bounds = (default / 4.0, default * 4.0)
    swarm = pyswarms.single.GlobalBestPSO(settings["particles"], default.size,
                                          options={"c1": 1.49618, "c2": 1.49618, "w": 0.7298}, bounds=bounds)
    t0 = time.perf_counter()
    best, _ = swarm.optimize(lambda x: np.array([rmse(row) for row in x]), iters=settings["iterations"], verbose=False)
    seconds = time.perf_counter() - t0
    assert np.isfinite(best) and best < 1.0, f"pyswarms + RotorPy did not track the circle (RMSE {best:.3g} m)"
    return vehicle_steps(settings) / seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--executor", default="local")
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, executor {args.executor}")
    n = vehicle_steps(FULL)
    print(f"full instance: 32 particles x 50 iterations x 4 flights x 10 s at 500 Hz = {n / 1e6:.0f} M vehicle-steps")
    for controller in ("pd", "se3"):
        seconds, result = flatpilot_run(controller, FULL, args.executor)
        v = check_tuned(result, controller)
        print(f"  flatpilot {controller:4s} {seconds:7.1f} s  {n / seconds:12,.0f} vehicle-steps/s  "
              f"(target < 5 s)  held-out RMSE {v.default_rmse.mean():.4f} -> {v.tuned_rmse.mean():.4f} m")
    print("small instance: 4 particles x 2 iterations x 1 flight x 1 s at 500 Hz")
    seconds, small = flatpilot_run("se3", SMALL, args.executor)
    assert small.validation.tuned_rmse.mean() < 1.0, "flatpilot did not track the circle"
    ours = vehicle_steps(SMALL) / seconds
    print(f"  flatpilot se3          {ours:12,.0f} vehicle-steps/s")
    with _elsewhere():
        peer = peer_rate(SMALL)
    if peer:
        print(f"  pyswarms + RotorPy     {peer:12,.0f} vehicle-steps/s   ratio {ours / peer:,.0f}x")


if __name__ == "__main__":
    main()

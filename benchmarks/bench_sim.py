"""Closed-loop simulation speed, flatpilot beside RotorPy, in one process run.

One vehicle: flatpilot's compiled closed loop (hover PD, crazyflie, RK4 at 500 Hz) against
RotorPy's ``Multirotor`` + ``SE3Control`` stepped one control period at a time (its ``simulate``
loop; ``solve_ivp`` RK45 per step, aerodynamics off). Batches: flatpilot at 1,000 and 10,000
vehicles against RotorPy's ``BatchedMultirotor`` (RK4) + ``BatchedSE3Control`` on the CPU.

Run: ``python benchmarks/bench_sim.py`` (needs the ``bench`` extra and torch for the batched peer).
"""

from __future__ import annotations

import platform
import time

import numpy as np

from flatpilot.control import HoverPD
from flatpilot.sim import Hover, simulate
from flatpilot.vehicles import Quadrotor, preset

DT = 0.002


def best_of(fn, repeats=3):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def flatpilot_rate(n_vehicles: int, steps: int) -> float:
    p = preset("crazyflie")
    quad = Quadrotor(p)
    rng = np.random.default_rng(0)
    x0 = np.stack([quad.hover_state(rng.normal(0, 0.2, 3) + [0, 0, 1]) for _ in range(n_vehicles)])
    ctrl = HoverPD(p)
    ref = Hover([0.0, 0.0, 1.0])
    run = lambda: simulate(quad, ctrl, ref, duration=steps * DT, dt=DT, initial_state=x0)  # noqa: E731
    run()  # compile / load the cache outside the timing
    return n_vehicles * steps / best_of(run)


def rotorpy_single_rate(steps: int) -> float | None:
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError as exc:
        print(f"  RotorPy single: skipped ({exc})")
        return None
    x0 = {"x": np.array([0.1, 0.0, 1.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
          "wind": np.zeros(3), "rotor_speeds": np.full(4, 1788.53)}
    vehicle = Multirotor(quad_params, initial_state=x0, aero=False)
    ctrl = SE3Control(quad_params)
    flat = {"x": np.array([0, 0, 1.0]), "x_dot": np.zeros(3), "x_ddot": np.zeros(3), "x_dddot": np.zeros(3),
            "x_ddddot": np.zeros(3), "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0}

    def run():
        state = {k: v.copy() for k, v in x0.items()}
        for k in range(steps):
            u = ctrl.update(k * DT, state, flat)
            state = vehicle.step(state, u, DT)

    return steps / best_of(run, repeats=2)


def rotorpy_batch_rate(n_vehicles: int, steps: int) -> float | None:
    try:
        import torch
        from rotorpy.controllers.quadrotor_control import BatchedSE3Control
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams
    except ImportError as exc:
        print(f"  RotorPy batched: skipped ({exc})")
        return None
    dev = torch.device("cpu")
    params = BatchedMultirotorParams([quad_params] * n_vehicles, n_vehicles, dev)
    x0 = {"x": torch.tensor([[0.1, 0.0, 1.0]] * n_vehicles, dtype=torch.float64),
          "v": torch.zeros(n_vehicles, 3, dtype=torch.float64),
          "q": torch.tensor([[0, 0, 0, 1.0]] * n_vehicles, dtype=torch.float64),
          "w": torch.zeros(n_vehicles, 3, dtype=torch.float64),
          "wind": torch.zeros(n_vehicles, 3, dtype=torch.float64),
          "rotor_speeds": torch.full((n_vehicles, 4), 1788.53, dtype=torch.float64)}
    vehicle = BatchedMultirotor(params, n_vehicles, x0, dev, aero=False, integrator="rk4")
    ctrl = BatchedSE3Control(params, n_vehicles, dev)
    z3 = torch.zeros(n_vehicles, 3, dtype=torch.float64)
    flat = {"x": torch.tensor([[0, 0, 1.0]] * n_vehicles, dtype=torch.float64), "x_dot": z3, "x_ddot": z3,
            "x_dddot": z3, "x_ddddot": z3, "yaw": torch.zeros(n_vehicles, dtype=torch.float64),
            "yaw_dot": torch.zeros(n_vehicles, dtype=torch.float64)}

    def run():
        state = {k: v.clone() for k, v in x0.items()}
        for k in range(steps):
            u = ctrl.update(k * DT, state, flat)
            state = vehicle.step(state, u, DT)

    return n_vehicles * steps / best_of(run, repeats=2)  # the first repeat warms torch up


def main():
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print("one vehicle, closed loop, 500 Hz")
    ours = flatpilot_rate(1, 20_000)
    peer = rotorpy_single_rate(500)
    print(f"  flatpilot  {ours:12,.0f} steps/s")
    if peer:
        print(f"  RotorPy    {peer:12,.0f} steps/s   ratio {ours / peer:,.0f}x  (target >= 100x)")
    for n in (1_000, 10_000):
        print(f"batch of {n:,} vehicles")
        ours = flatpilot_rate(n, 500 if n == 1_000 else 100)
        peer = rotorpy_batch_rate(n, 50 if n == 1_000 else 10)
        print(f"  flatpilot  {ours:12,.0f} vehicle-steps/s  (target >= 2,000,000)")
        if peer:
            print(f"  RotorPy    {peer:12,.0f} vehicle-steps/s   ratio {ours / peer:,.0f}x  (target >= 100x)")


if __name__ == "__main__":
    main()

"""Closed-loop simulation speed: flatpilot's compiled loop beside RotorPy, in one process run.

SE(3) tracking (Lee controller) against RotorPy's SE3Control, with flatpilot's hover PD timed in
the same run as a yardstick.

Every run tracks the same moving reference (a 0.5 m circle at 1.5 rad/s with a yaw rate, all
derivatives up to snap) from a 0.1 m offset, crazyflie parameters, 500 Hz. Both sides fly the same
plant: RotorPy's aerodynamics on (rotor drag and inflow at the hubs) and first-order motor dynamics
(flatpilot's ``motor_dynamics=True``; RotorPy always has them).

- One vehicle: flatpilot's compiled closed loop (``SE3Controller``, rotor allocation, RK4) against
  RotorPy's ``Multirotor`` + ``SE3Control`` stepped one control period at a time (its ``simulate``
  loop: ``solve_ivp`` per step), flat outputs precomputed for both.
- Batches of 1,000 and 10,000: flatpilot against RotorPy's ``BatchedMultirotor`` (RK4) +
  ``BatchedSE3Control`` on the CPU (torch), flat outputs precomputed as tensors.

The cost of the extra physics is flatpilot's rate on the rigid body without motors (the plant before
aerodynamics), timed in the same run.

The hover PD on the same reference is timed in the same run as a yardstick: on a shared machine
the absolute rates move with the load, the SE(3)/hover ratio much less.

Run: ``python benchmarks/bench_sim.py`` (needs the ``bench`` extra; torch for the batched peer).
Ratios are printed; the numbers go to ``benchmarks/RESULTS.md`` (section Simulation). RotorPy is
timed on its second repeat (torch's first steps are slow).
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from flatpilot.control import HoverPD, SE3Controller
from flatpilot.sim import simulate
from flatpilot.vehicles import Quadrotor, preset

DT = 0.002


class Circle:
    """0.5 m circle at 1.5 rad/s, height 1 m, yaw rate 0.3 rad/s: the reference every run tracks."""

    r, w, h, yaw_rate = 0.5, 1.5, 1.0, 0.3
    duration = float("inf")

    def flat_outputs(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((t.size, 18))
        for k in range(5):
            ph = self.w * t + k * np.pi / 2
            out[:, 3 * k] = self.r * self.w**k * np.cos(ph)
            out[:, 3 * k + 1] = self.r * self.w**k * np.sin(ph)
        out[:, 2] = self.h
        out[:, 15], out[:, 16] = self.yaw_rate * t, self.yaw_rate
        return out


def best_of(fn, repeats=3):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def flatpilot_rate(n_vehicles: int, steps: int, controller=SE3Controller, physics: bool = True) -> float:
    """Vehicle-steps per second; ``physics``: aerodynamics and motor dynamics on (else the rigid body)."""
    p = preset("crazyflie") if physics else preset("crazyflie").without_aerodynamics()
    quad = Quadrotor(p, motor_dynamics=physics)
    x0 = np.tile(quad.hover_state([0.6, 0.0, 1.0]), (n_vehicles, 1))
    ctrl = controller(p)
    stride = 1 if n_vehicles == 1 else steps  # a batch keeps the first and last state only
    run = lambda: simulate(quad, ctrl, Circle(), duration=steps * DT, dt=DT,  # noqa: E731
                           initial_state=x0[0] if n_vehicles == 1 else x0, record_every=stride)
    run()  # compile / load the cache outside the timing
    return n_vehicles * steps / best_of(run)


def _flat_dicts(steps):
    rows = Circle().flat_outputs(np.arange(steps) * DT)
    names = {"x": slice(0, 3), "x_dot": slice(3, 6), "x_ddot": slice(6, 9), "x_dddot": slice(9, 12),
             "x_ddddot": slice(12, 15), "yaw": 15, "yaw_dot": 16, "yaw_ddot": 17}
    return [{k: (r[s].copy() if isinstance(s, slice) else float(r[s])) for k, s in names.items()} for r in rows]


def rotorpy_single_rate(steps: int) -> float | None:
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError as exc:
        print(f"  RotorPy single: skipped ({exc})")
        return None
    x0 = {"x": np.array([0.6, 0.0, 1.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
          "wind": np.zeros(3), "rotor_speeds": np.full(4, 1788.53)}
    vehicle = Multirotor(quad_params, initial_state=x0, aero=True)
    ctrl = SE3Control(quad_params)
    flats = _flat_dicts(steps)

    def run():
        state = {k: v.copy() for k, v in x0.items()}
        for k in range(steps):
            state = vehicle.step(state, ctrl.update(k * DT, state, flats[k]), DT)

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
    f64 = dict(dtype=torch.float64)
    params = BatchedMultirotorParams([quad_params] * n_vehicles, n_vehicles, dev)
    x0 = {"x": torch.tensor([[0.6, 0.0, 1.0]] * n_vehicles, **f64), "v": torch.zeros(n_vehicles, 3, **f64),
          "q": torch.tensor([[0, 0, 0, 1.0]] * n_vehicles, **f64), "w": torch.zeros(n_vehicles, 3, **f64),
          "wind": torch.zeros(n_vehicles, 3, **f64), "rotor_speeds": torch.full((n_vehicles, 4), 1788.53, **f64)}
    vehicle = BatchedMultirotor(params, n_vehicles, x0, dev, aero=True, integrator="rk4")
    ctrl = BatchedSE3Control(params, n_vehicles, dev)
    flats = []
    for d in _flat_dicts(steps):
        flats.append({k: (torch.tensor(np.tile(v, (n_vehicles, 1)), **f64) if isinstance(v, np.ndarray)
                          else torch.full((n_vehicles,), v, **f64)) for k, v in d.items()})

    def run():
        state = {k: v.clone() for k, v in x0.items()}
        for k in range(steps):
            state = vehicle.step(state, ctrl.update(k * DT, state, flats[k]), DT)

    return n_vehicles * steps / best_of(run, repeats=2)


def main():
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}")
    print("SE(3) tracking, one vehicle, closed loop, 500 Hz")
    ours = flatpilot_rate(1, 20_000)
    hover = flatpilot_rate(1, 20_000, HoverPD)
    rigid = flatpilot_rate(1, 20_000, physics=False)
    peer = rotorpy_single_rate(500)
    print(f"  flatpilot  {ours:12,.0f} steps/s   (hover PD in this run: {hover:,.0f}; rigid body without "
          f"motors {rigid:,.0f}: the aerodynamics and motors cost {rigid / ours:.2f}x)")
    if peer:
        print(f"  RotorPy    {peer:12,.0f} steps/s   ratio {ours / peer:,.0f}x  (target >= 100x)")
    for n in (1_000, 10_000):
        print(f"SE(3) tracking, batch of {n:,} vehicles")
        ours = flatpilot_rate(n, 1_000 if n == 1_000 else 200)
        hover = flatpilot_rate(n, 1_000 if n == 1_000 else 200, HoverPD)
        rigid = flatpilot_rate(n, 1_000 if n == 1_000 else 200, physics=False)
        peer = rotorpy_batch_rate(n, 50 if n == 1_000 else 10)
        print(f"  flatpilot  {ours:12,.0f} vehicle-steps/s  (target >= 2,000,000; hover PD in this run: {hover:,.0f}; "
              f"rigid body without motors {rigid:,.0f}: {rigid / ours:.2f}x)")
        if peer:
            print(f"  RotorPy    {peer:12,.0f} vehicle-steps/s   ratio {ours / peer:,.0f}x "
                  f"(hover PD {hover / peer:,.0f}x; target >= 100x)")


if __name__ == "__main__":
    main()

"""Closed-loop simulation speed: flatpilot's compiled loop beside RotorPy, in one process run.

SE(3) tracking (Lee controller) against RotorPy's SE3Control, with flatpilot's hover PD timed in
the same run as a yardstick.

Every run tracks the same moving reference (a 0.5 m circle at 1.5 rad/s with a yaw rate, all
derivatives up to snap) from a 0.1 m offset, 500 Hz; flatpilot flies the hummingbird preset
(``PRESET``), RotorPy its crazyflie.

- One vehicle: flatpilot's compiled closed loop (``SE3Controller``, rotor allocation, RK4) against
  RotorPy's ``Multirotor`` + ``SE3Control`` stepped one control period at a time (its ``simulate``
  loop: ``solve_ivp`` per step), flat outputs precomputed for both (flatpilot's rate when each
  call samples the circle is printed beside it).
- Batches of 1,000 and 10,000: flatpilot against RotorPy's ``BatchedMultirotor`` (RK4) +
  ``BatchedSE3Control`` on the CPU (torch), flat outputs precomputed as tensors.

The cost of the extra physics is flatpilot's rate on the rigid body without motors (the plant before
aerodynamics), timed in the same run.

The hover PD on the same reference is timed in the same run as a yardstick: on a shared machine
the absolute rates move with the load, the SE(3)/hover ratio much less. Every run asserts it solved
the problem: all vehicles ``COMPLETE``, final tracking error below 25 cm on both sides, and each
vehicle of a batch bit-identical to the single-vehicle flight. A per-step cost breakdown (one
thread) closes the run.

Run: ``python benchmarks/bench_sim.py`` (needs the ``bench`` extra; torch for the batched peer).
Ratios are printed; the numbers go to ``benchmarks/RESULTS.md`` (section Simulation). RotorPy is
timed on its second repeat (torch's first steps are slow).
"""

from __future__ import annotations

import os
import platform
import time

import numba as nb
import numpy as np
from numba import literally

from flatpilot.control import HoverPD, SE3Controller
from flatpilot.control.dispatch import call_controller, specialized
from flatpilot.kernels import LOOP_KERNEL
from flatpilot.sim import ExitStatus, simulate
from flatpilot.sim.integrate import quad_rk4_one
from flatpilot.sim.quadrotor_plant import actuate_speeds
from flatpilot.tuning.evaluate import SampledReference
from flatpilot.vehicles import Quadrotor, preset
from flatpilot.vehicles.quadrotor import derivative_kernel

DT = 0.002
#: flatpilot's vehicle. With motor dynamics on, the crazyflie preset's 0.05 s motor lag under the
#: default SE(3) gains loses the circle and crashes within 40 s (reported as CRASHED, no longer as
#: COMPLETE); the hummingbird (5 ms lag) tracks it to 2e-5 m.
PRESET = "hummingbird"
#: Final distance (m) to the circle below which a flight, ours or the peer's, counts as tracking it
#: (every run starts 0.1 m off; a batch of 1,000 flies 2 s, one of 10,000 0.4 s, the peer's 0.1 s
#: and 0.02 s: not yet converged, but not lost).
TRACKING = 0.25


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


def flatpilot_flight(n_vehicles: int, steps: int, controller=SE3Controller, motors: bool = True,
                     sampled: bool = True):
    """Vehicle-steps per second of one ``simulate`` call (best of 3) and its result.

    ``sampled``: the circle's flat outputs are computed once, outside the timing, as the peer's
    are (:class:`~flatpilot.tuning.evaluate.SampledReference`); otherwise every call samples them.
    """
    p = preset(PRESET)
    quad = Quadrotor(p, motor_dynamics=motors)
    x0 = np.tile(quad.hover_state([0.6, 0.0, 1.0]), (n_vehicles, 1))
    ctrl = controller(p)
    stride = 1 if n_vehicles == 1 else steps  # a batch keeps the first and last state only
    reference = SampledReference(Circle()) if sampled else None
    run = lambda: simulate(quad, ctrl, reference or Circle(), duration=steps * DT, dt=DT,  # noqa: E731
                           initial_state=x0[0] if n_vehicles == 1 else x0, record_every=stride)
    result = run()  # compile / load the cache outside the timing
    return n_vehicles * steps / best_of(run), result


def check_flight(result, steps, single=None):
    """Assert every vehicle completed and tracked; with ``single``, that each is bit-identical to it."""
    status = [result.status] if result.single else list(result.status)
    assert all(s is ExitStatus.COMPLETE for s in status), f"not every vehicle completed: {set(status)}"
    error = np.linalg.norm(np.atleast_2d(result.end_position) - Circle().flat_outputs(steps * DT)[0, :3], axis=-1)
    assert np.all(error < TRACKING), f"final tracking error {error.max():.3g} m"
    if single is not None:
        last = single.states[-1]
        assert np.array_equal(result.states_batch[-1], np.broadcast_to(last, result.states_batch[-1].shape)), \
            "batch differs from the single-vehicle path"
    return float(error.max())


@nb.njit(**LOOP_KERNEL)
def _controller_part(key, x, refs, gains, models, memory, out):
    """The controller kernel of ``key`` on every vehicle, compiled as in the loop (no reference counting)."""
    literally(key)
    for n in range(x.shape[0]):
        call_controller(key, x[n], refs[n], gains[n], models[n], memory, 0.0, out[n])


@nb.njit(**LOOP_KERNEL)
def _allocation_part(wrenches, plant, A_inv, speeds, thrusts, saturated):
    """The motor plant's actuation (allocation into commanded rotor speeds) on every vehicle."""
    for n in range(wrenches.shape[0]):
        saturated[n] = actuate_speeds(wrenches[n], plant, A_inv, speeds[n], thrusts[n])


@nb.njit(**LOOP_KERNEL)
def _rk4_part(x, u, plant, zeros, dt, out, work):
    """One RK4 step of every vehicle with motor dynamics, as the loop steps it."""
    for n in range(x.shape[0]):
        quad_rk4_one(x[n], u[n], plant, zeros[n], zeros[n], zeros[n], True, dt, out[n], work)


@nb.njit(**LOOP_KERNEL)
def _derivative_part(x, u, plant, zeros, out):
    """One state derivative of every vehicle with motor dynamics."""
    for n in range(x.shape[0]):
        derivative_kernel(x[n], u[n], plant, zeros[n], zeros[n], zeros[n], True, out[n])


def step_breakdown(n_vehicles: int = 2_000, repeats: int = 20):
    """CPU nanoseconds per vehicle-step of each part of the loop, one numba thread.

    Process CPU time, not wall time: on a shared machine it moves far less with the load. The
    parts run as loops over ``n_vehicles`` states near the benchmark's start, each kernel compiled
    as the closed loop compiles it (without reference counting); "loop overhead" is the whole
    loop (500 vehicles x 400 steps, one thread) minus the parts: guards, estimator, range check,
    reference and disturbance rows, records and the calls between them.
    """
    import numba

    from flatpilot.control.dispatch import controller_kind, memory_width
    from flatpilot.sim.quadrotor_plant import actuator_matrix, plant_row
    from flatpilot.vehicles.layout import PLANT_AERO

    p = preset(PRESET)
    quad = Quadrotor(p, motor_dynamics=True)
    ctrl = SE3Controller(p)
    rng = np.random.default_rng(0)
    x = np.tile(quad.hover_state([0.6, 0.0, 1.0]), (n_vehicles, 1))
    x[:, :3] += rng.normal(0, 0.05, (n_vehicles, 3))
    refs = np.ascontiguousarray(np.broadcast_to(Circle().flat_outputs(np.zeros(1)), (n_vehicles, 18)))
    gains = np.ascontiguousarray(np.broadcast_to(ctrl.gains_vector(), (n_vehicles, ctrl.gains_vector().size)))
    models = np.ascontiguousarray(np.broadcast_to(ctrl.packed_model(), (n_vehicles, ctrl.packed_model().size)))
    kind = controller_kind(ctrl)
    memory = np.zeros(memory_width(kind))
    out = np.empty((n_vehicles, 5))
    speeds, thrusts = np.empty((n_vehicles, 4)), np.empty((n_vehicles, 4))
    sat = np.empty(n_vehicles, dtype=np.bool_)
    row, A_inv = plant_row(quad), actuator_matrix(quad)
    zeros = np.zeros((n_vehicles, 3))
    u = np.full((n_vehicles, 4), 1800.0)
    x_next, work = np.empty_like(x), np.empty((5, x.shape[1]))
    rigid = quad.plant.copy()
    rigid[PLANT_AERO] = 0.0
    parts = {
        "SE(3) controller (drag feed-forward on)": lambda: specialized(_controller_part, (kind.key,), x, refs, gains,
                                                                       models, memory, out),
        "allocation (into commanded rotor speeds)": lambda: _allocation_part(out, row, A_inv, speeds, thrusts, sat),
        "RK4 step (4 derivatives, motors and aerodynamics on)": lambda: _rk4_part(x, u, quad.plant, zeros, DT, x_next,
                                                                                  work),
        "  one derivative, aerodynamics on": lambda: _derivative_part(x, u, quad.plant, zeros, x_next),
        "  one derivative, aerodynamics off": lambda: _derivative_part(x, u, rigid, zeros, x_next),
    }

    def cpu_ns(fn, reps, count):
        fn()
        best = float("inf")
        for _ in range(5):
            t0 = time.process_time()
            for _ in range(reps):
                fn()
            best = min(best, time.process_time() - t0)
        return best / (reps * count) * 1e9

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        timings = {name: cpu_ns(fn, repeats, n_vehicles) for name, fn in parts.items()}
        quad_x0 = np.tile(quad.hover_state([0.6, 0.0, 1.0]), (500, 1))
        whole = cpu_ns(lambda: simulate(quad, ctrl, Circle(), duration=400 * DT, dt=DT, initial_state=quad_x0,
                                        record_every=400), 1, 500 * 400)
        kernels = sum(timings[k] for k in list(parts)[:3])
        timings["loop overhead (guards, estimator, range check, rows, records)"] = whole - kernels
        timings["whole loop, one thread"] = whole
    finally:
        numba.set_num_threads(threads)
    return timings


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
        return state

    rate = steps / best_of(run, repeats=2)
    error = np.linalg.norm(run()["x"] - Circle().flat_outputs(steps * DT)[0, :3])
    assert error < 0.05, f"RotorPy did not track the circle (final error {error:.3g} m)"
    return rate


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
        return state

    rate = n_vehicles * steps / best_of(run, repeats=2)
    error = np.linalg.norm(run()["x"].numpy() - Circle().flat_outputs(steps * DT)[0, :3], axis=-1).max()
    assert error < TRACKING, f"RotorPy batched did not track the circle (final error {error:.3g} m)"
    return rate


def main():
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}")
    print("SE(3) tracking, one vehicle, closed loop, 500 Hz, motor dynamics on")
    ours, single = flatpilot_flight(1, 20_000)
    err = check_flight(single, 20_000)
    unsampled, _ = flatpilot_flight(1, 20_000, sampled=False)
    off, _ = flatpilot_flight(1, 20_000, motors=False)
    hover, _ = flatpilot_flight(1, 20_000, HoverPD)
    peer = rotorpy_single_rate(500)
    print(f"  flatpilot  {ours:12,.0f} steps/s  (target >= 1,000,000) final error {err:.2e} m  (motors off {off:,.0f}; "
          f"hover PD {hover:,.0f}; sampling the reference in each call {unsampled:,.0f})")
    if peer:
        print(f"  RotorPy    {peer:12,.0f} steps/s   ratio {ours / peer:,.0f}x  (target >= 100x)")
    for n in (1_000, 10_000):
        steps = 1_000 if n == 1_000 else 200
        print(f"SE(3) tracking, batch of {n:,} vehicles, motor dynamics on")
        ours, batch = flatpilot_flight(n, steps)
        _, reference = flatpilot_flight(1, steps)
        err = check_flight(batch, steps, single=reference)
        off, _ = flatpilot_flight(n, steps, motors=False)
        hover, _ = flatpilot_flight(n, steps, HoverPD)
        peer = rotorpy_batch_rate(n, 50 if n == 1_000 else 10)
        print(f"  flatpilot  {ours:12,.0f} vehicle-steps/s  (target >= 10,000,000; bit-identical to one vehicle; "
              f"final error {err:.2e} m; motors off {off:,.0f}; hover PD {hover:,.0f})")
        if peer:
            print(f"  RotorPy    {peer:12,.0f} vehicle-steps/s   ratio {ours / peer:,.0f}x "
                  f"(hover PD {hover / peer:,.0f}x; target >= 100x)")
    print("per vehicle-step cost, one thread, CPU time (ns)")
    timings = step_breakdown()
    for name, ns in timings.items():
        print(f"  {name:62s} {ns:8.1f}")
    print(f"  => {2e3 / timings['whole loop, one thread']:.1f} M vehicle-steps/s on 2 cores at this cost "
          f"(10 M needs <= 200 ns per vehicle-step per core)")


if __name__ == "__main__":
    main()

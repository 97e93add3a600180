"""Estimation speed: the batched closed loop flying on the MEKF, and ground-robot EKF beside filterpy.

- Closed loop: hummingbird, SE(3) control, a 0.5 m circle at 1.5 rad/s, 500 Hz, batches of
  1,000 vehicles for 2 s. ``flatpilot.sim.simulate`` (true state) is timed in the same run as the
  yardstick, then :func:`flatpilot.estimation.flight.fly_on_estimates` with ``"none"`` (the
  sensors' loop without a filter), the complementary filter and the MEKF (IMU every step,
  motion-capture fix at 100 Hz, magnetometer at 50 Hz, covariance every 10 ms). The four loops
  are timed in turn, three rounds, best of each, in wall-clock time and in the process's CPU
  time (all threads): on a machine shared with other jobs the CPU time still counts only this
  loop's work, so its ratios are the steadier figure.
- MEKF kernels alone: predict (state every step, covariance every 5th), a position fix every 5th
  step and a heading fix every 10th, one vehicle, in a compiled loop: ns per IMU step.
- Monte Carlo consistency: the run-averaged NEES against its 95 % chi-square bounds for the MEKF
  (40 hovers on the estimate) and the ground EKF and UKF (100 drives, odometry and GPS).
- Ground EKF: :class:`flatpilot.estimation.ekf.UnicycleEKF` on 1,000 robots at once (odometry
  prediction, a GPS fix and four landmarks every step) against filterpy's ``ExtendedKalmanFilter``
  doing the same one robot at a time: robot-steps per second.

Run: ``python benchmarks/bench_estimation.py`` (filterpy from the ``test`` extra). Results go to
``benchmarks/RESULTS.md`` (section Estimation); on a shared machine compare the ratios.
"""

from __future__ import annotations

import os
import platform
import time

import numba as nb
import numpy as np

from flatpilot.control import SE3Controller
from flatpilot.estimation.ekf import UnicycleEKF, landmark_model, motion_jacobians, unicycle_motion, wrap
from flatpilot.estimation.flight import fly_on_estimates
from flatpilot.estimation.mekf import (
    initial_covariance, mekf_propagate_covariance, mekf_propagate_state, mekf_update_heading, mekf_update_position,
    mekf_workspace,
)
from flatpilot.estimation.sensors import Odometry, RangeBearing
from flatpilot.sim import simulate
from flatpilot.vehicles import Quadrotor, preset

DT = 0.002
LANDMARKS = np.array([[2.0, 3.0], [6.0, -1.0], [-2.0, 4.0], [5.0, 5.0]])


class Circle:
    """0.5 m circle at 1.5 rad/s, height 1 m: the reference every closed-loop run tracks."""

    r, w, h = 0.5, 1.5, 1.0
    duration = float("inf")

    def flat_outputs(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((t.size, 18))
        for k in range(5):
            ph = self.w * t + k * np.pi / 2
            out[:, 3 * k] = self.r * self.w ** k * np.cos(ph)
            out[:, 3 * k + 1] = self.r * self.w ** k * np.sin(ph)
        out[:, 2] = self.h
        return out


def best_of(fn, repeats=3, clock=time.perf_counter):
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times)


def timed(fn):
    """Wall-clock and CPU seconds (all threads of this process) of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def closed_loop(n=1000, duration=2.0, rounds=3):
    """Vehicle-steps per wall second and per CPU second of each loop, best of ``rounds`` interleaved."""
    p = preset("hummingbird")
    quads, ctrl, ref = [Quadrotor(p)] * n, SE3Controller(p), Circle()
    x0 = np.tile(Quadrotor(p).hover_state([0.5, 0.0, 1.0]), (n, 1))
    x0[:, 4] = 0.75
    steps = n * duration / DT
    rows = {}
    runs = {"simulate (true state)": lambda: simulate(quads, ctrl, ref, duration=duration, initial_state=x0,
                                                       record_every=250)}
    for kind in ("none", "complementary", "mekf"):
        runs[f"fly_on_estimates {kind}"] = lambda kind=kind: fly_on_estimates(
            quads, ctrl, ref, duration=duration, initial_state=x0, estimator=kind, record_every=250, with_nees=False)
    for fn in runs.values():
        fn()  # compile / warm
    best = {name: [np.inf, np.inf] for name in runs}
    for _ in range(rounds):
        for name, fn in runs.items():
            best[name] = np.minimum(best[name], timed(fn))
    return {name: (steps / wall, steps / cpu) for name, (wall, cpu) in best.items()}


@nb.njit(cache=True)
def _kernel_loop(steps, x, P, noise, ws):
    gyro = np.array([0.01, -0.02, 0.03])
    accel = np.array([0.1, 0.0, 9.81])
    z = np.zeros(3)
    for k in range(steps):
        mekf_propagate_state(x, gyro, accel, 9.81, DT, ws)
        if k % 5 == 0:
            mekf_propagate_covariance(x, P, noise, ws)
            mekf_update_position(x, P, z, 1e-4, ws)
        if k % 10 == 0:
            mekf_propagate_covariance(x, P, noise, ws)
            mekf_update_heading(x, P, 0.0, 1e-3, ws)


def mekf_kernels(steps=200_000):
    x = np.zeros(16)
    x[9] = 1.0
    P = initial_covariance(0.1, 0.1, 0.05, 0.01, 0.05)
    noise = np.array([1e-6, 1e-4, 1e-10, 1e-8])
    ws = mekf_workspace()
    _kernel_loop(10, x, P, noise, ws)
    return best_of(lambda: _kernel_loop(steps, x, P, noise, ws), clock=time.process_time) / steps * 1e9


def ground_ekf(n=1000, steps=100, peer_robots=10):
    rng = np.random.default_rng(0)
    odo, rb = Odometry(0.05, 0.03, 0.03), RangeBearing(0.1, 0.03, 100.0, 10.0)
    u = np.column_stack([np.full(n, 1.0), 0.2 * rng.standard_normal(n)])
    z = rng.normal(size=(n, 2))
    zl = np.stack([np.full((n, 4), 4.0), rng.uniform(-1, 1, (n, 4))], axis=-1)
    P0 = np.diag([0.1, 0.1, 0.05]) ** 2

    def mine():
        f = UnicycleEKF(np.zeros((n, 3)), P0, odo, position_noise=0.5, landmarks=LANDMARKS, range_bearing=rb)
        for _ in range(steps):
            f.predict(u, 0.05)
            f.update_position(z)
            f.update_landmarks(zl)

    def peer():
        from filterpy.kalman import ExtendedKalmanFilter

        helper = UnicycleEKF(np.zeros(3), P0, odo)
        for i in range(peer_robots):
            ekf = ExtendedKalmanFilter(dim_x=3, dim_z=2)
            ekf.x, ekf.P = np.zeros(3), P0.copy()
            ekf.predict_x = lambda u_, ekf=ekf: setattr(ekf, "x", unicycle_motion(ekf.x[None], u_[None], 0.05)[0])
            for _ in range(steps):
                F, L = motion_jacobians(ekf.x[None], u[i][None], 0.05)
                ekf.F, ekf.Q = F[0], helper.process_noise(u[i][None], L)[0]
                ekf.predict(u[i])
                ekf.update(z[i], lambda x: np.eye(2, 3), lambda x: x[:2], R=np.eye(2) * 0.25)
                for j, lm in enumerate(LANDMARKS):
                    ekf.update(zl[i, j], lambda x, lm=lm: landmark_model(x[None], lm)[1][0],
                               lambda x, lm=lm: landmark_model(x[None], lm)[0][0], R=np.diag([0.01, 0.0009]),
                               residual=lambda a, b: np.array([a[0] - b[0], wrap(a[1] - b[1])]))

    return n * steps / best_of(mine), peer_robots * steps / best_of(peer, repeats=1)


def consistency_figures(runs=40):
    """Monte Carlo NEES of the MEKF (hover on its estimate, no fix latency) and the ground filters."""
    from flatpilot.estimation.consistency import consistency
    from flatpilot.estimation.flight import QuadSensors
    from flatpilot.estimation.sensors import PositionFix, odometry_samples, position_fixes
    from flatpilot.estimation.ukf import UnicycleUKF
    from flatpilot.sim import Hover

    p = preset("hummingbird")
    sensors = QuadSensors(position=PositionFix(rate=100.0, noise=0.002, latency=0.0, dropout=0.0))
    run = fly_on_estimates([Quadrotor(p)] * runs, SE3Controller(p), Hover([0.0, 0.0, 1.0]), duration=4.0,
                           sensors=sensors, seed=0, record_every=25)
    rows = {"MEKF (15 dof), hover, 4 s": consistency(run.nees_batch.T, 15)}
    rng = np.random.default_rng(0)
    m, steps, dt = 100, 300, 0.05
    t = np.arange(steps) * dt
    u = np.broadcast_to(np.stack([1.0 + 0.3 * np.sin(0.5 * t), 0.4 * np.sin(0.3 * t)], axis=1)[:, None],
                        (steps, m, 2)).copy()
    x = np.zeros((steps + 1, m, 3))
    for k in range(steps):
        x[k + 1] = unicycle_motion(x[k], u[k], dt)
    odo = Odometry(0.05, 0.03, 0.03)
    fix = PositionFix(rate=2.0, noise=0.3)
    u_meas = odometry_samples(u, odo, rng)
    z, valid = position_fixes(x[..., :2], dt, fix, rng)
    P0 = np.diag([0.2, 0.2, 0.1]) ** 2
    for cls in (UnicycleEKF, UnicycleUKF):
        f = cls(x[0] - rng.standard_normal((m, 3)) * np.sqrt(np.diag(P0)), P0, odo, position_noise=0.3)
        nees = []
        for k in range(steps):
            f.predict(u_meas[k], dt)
            if valid[k + 1].any():
                f.update_position(z[k + 1], valid[k + 1])
            e = x[k + 1] - f.x
            e[:, 2] = wrap(e[:, 2])
            nees.append(np.einsum("ni,ni->n", e, np.linalg.solve(f.P, e[..., None])[..., 0]))
        rows[f"{cls.__name__} (3 dof), odometry + GPS, 15 s"] = consistency(np.array(nees).T, 3)
    return rows


def main():
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}")
    rows = closed_loop()
    wall0, cpu0 = rows["simulate (true state)"]
    print(f"\nclosed loop, 1,000 vehicles x 2 s at 500 Hz on {nb.get_num_threads()} threads "
          "(vehicle-steps per wall second, per CPU second; ratios to simulate):")
    for name, (wall, cpu) in rows.items():
        print(f"  {name:32s} {wall / 1e6:6.2f} M  {wall / wall0:5.2f}x   {cpu / 1e6:6.2f} M/CPU-s  {cpu / cpu0:5.2f}x")
    print(f"\nMEKF kernels alone: {mekf_kernels():.0f} ns of CPU per IMU step (fix every 5th, heading every 10th)")
    mine, peer = ground_ekf()
    print(f"\nground EKF: flatpilot batched {mine:,.0f} robot-steps/s, filterpy {peer:,.0f} robot-steps/s, "
          f"ratio {mine / peer:.0f}x")
    print("\nMonte Carlo consistency (run-averaged NEES, 95 % two-sided chi-square bounds):")
    for name, r in consistency_figures().items():
        print(f"  {name:45s} mean {r['mean']:6.2f}  bounds [{r['bounds'][0]:.2f}, {r['bounds'][1]:.2f}]  "
              f"inside {100 * r['inside']:.0f} % of the time ({r['runs']} runs)")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

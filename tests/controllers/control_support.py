"""References and a wrench-level integrator shared by the controller tests."""

from __future__ import annotations

import numpy as np

from flatpilot.vehicles import Quadrotor, wrench_to_rotor_thrusts
from flatpilot.sim.integrate import rk4_step

#: The half turn about x that maps Lee et al.'s z-down frame to flatpilot's z-up one.
S_DOWN_TO_UP = np.diag([1.0, -1.0, -1.0])


class LeeHelix:
    """Lee et al. (2010) case (i), converted to z up: ``x_d = S [0.4 t, 0.4 sin(pi t), 0.6 cos(pi t)]``,
    ``b1d = S [cos(pi t), sin(pi t), 0] = [cos(-pi t), sin(-pi t), 0]``, so yaw ``-pi t``."""

    duration = float("inf")

    def flat_outputs(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = np.pi
        s, c = np.sin(w * t), np.cos(w * t)
        out = np.zeros((t.size, 18))
        down = np.zeros((t.size, 5, 3))
        down[:, 0] = np.stack([0.4 * t, 0.4 * s, 0.6 * c], -1)
        down[:, 1] = np.stack([0.4 + 0 * t, 0.4 * w * c, -0.6 * w * s], -1)
        for k in range(2, 5):  # d^k/dt^k of sin and cos
            sk = np.sin(w * t + k * np.pi / 2) * w**k
            ck = np.cos(w * t + k * np.pi / 2) * w**k
            down[:, k] = np.stack([0 * t, 0.4 * sk, 0.6 * ck], -1)
        out[:, :15] = (down @ S_DOWN_TO_UP).reshape(t.size, 15)
        out[:, 15], out[:, 16] = -w * t, -w
        return out


class Circle:
    """Horizontal circle of radius ``r`` (m) at height ``h`` (m), angular rate ``w`` (rad/s), yaw rate ``yaw_rate``."""

    def __init__(self, r=1.0, w=1.0, h=1.0, yaw_rate=0.0, duration=10.0):
        self.r, self.w, self.h, self.yaw_rate, self.duration = r, w, h, yaw_rate, duration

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


def fly_wrench(params, controller, reference, x0, duration, dt):
    """Fly on total thrust and moments with no rotor limits (rotor thrusts may be negative) and no
    aerodynamics, RK4 with the wrench held over each step, as Lee et al. simulate. Returns times (K,),
    states (K, 13), controller outputs (K, 5), references (K, 18)."""
    quad = Quadrotor(params.without_aerodynamics())
    steps = int(round(duration / dt))
    t = np.arange(steps + 1) * dt
    refs = reference.flat_outputs(t)
    xs, outs = np.empty((steps + 1, 13)), np.empty((steps + 1, 5))
    x = np.asarray(x0, dtype=float)
    for k in range(steps + 1):
        xs[k] = x
        outs[k] = controller.wrench(x, refs[k])
        if k < steps:
            f = wrench_to_rotor_thrusts(outs[k, :4], params)
            x = rk4_step(lambda s, u: quad.derivative(s, u), x, f, dt)
            x[6:10] /= np.linalg.norm(x[6:10])
    return t, xs, outs, refs

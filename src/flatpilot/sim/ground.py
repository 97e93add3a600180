"""Closed-loop runs of a unicycle-type ground robot: tracking a timed path, parking at a pose.

:func:`track_flat_reference` follows a timed path with the flat-output PD law on the dynamically
extended unicycle; :func:`park_at_pose` stabilizes a pose with the Aicardi Lyapunov law, backing
in when the goal is behind. Both integrate by RK4. The whole mission (map, A*, spline, timing,
tracking, parking) is :func:`flatpilot.scenario.ground_mission.fly_ground_mission`.

Units: m, s, rad. Poses ``[x, y, theta]``.

Examples
--------
>>> import numpy as np
>>> run = park_at_pose([0.0, 0.0, 0.0], [1.0, 0.5, 0.0])
>>> bool(np.hypot(*(run.states[-1, :2] - [1.0, 0.5])) < 1e-3)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flatpilot.control.ground import AicardiPoseController, FlatPDTracker, wrap_angle
from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.sim.integrate import rk4_step
from flatpilot.trajectory.timed_path import TimedPath
from flatpilot.vehicles.ground import ExtendedUnicycle, Unicycle

__all__ = ["TrackingRun", "ParkingRun", "track_flat_reference", "park_at_pose", "pose_errors"]


@dataclass(frozen=True, eq=False)
class TrackingRun:
    """A tracked timed path (:func:`track_flat_reference`).

    Attributes
    ----------
    time : numpy.ndarray, shape (K,)
        Times (s).
    states : numpy.ndarray, shape (K, 4)
        Extended unicycle states ``[x, y, theta, v]``.
    inputs : numpy.ndarray, shape (K - 1, 2)
        ``[a, w]`` at the start of each step (the law also acts inside the step).
    reference : numpy.ndarray, shape (K, 2)
        Planned positions at ``time``.
    """

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    reference: np.ndarray

    def errors(self) -> np.ndarray:
        """Distance between robot and reference (m), shape (K,)."""
        return np.linalg.norm(self.states[:, :2] - self.reference, axis=1)


@dataclass(frozen=True, eq=False)
class ParkingRun:
    """A pose-stabilization manoeuvre (:func:`park_at_pose`).

    Attributes
    ----------
    time : numpy.ndarray, shape (K,)
        Times from the manoeuvre's start (s).
    states : numpy.ndarray, shape (K, 3)
        Poses ``[x, y, theta]``.
    inputs : numpy.ndarray, shape (K - 1, 2)
        ``[v, w]`` at the start of each step.
    reverse : bool
        Whether the robot backed in.
    """

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    reverse: bool


def track_flat_reference(timed: TimedPath, start, *, tracker: FlatPDTracker | None = None,
                         dt: float = 0.01, estimator=None) -> TrackingRun:
    """Follow a timed path with the flat-output PD law on the dynamically extended unicycle (RK4).

    The reference is evaluated once at every half step, where RK4's stages fall, and the law
    runs at every stage (continuous feedback).

    Parameters
    ----------
    timed : TimedPath
        Reference ``(x_d, y_d)`` and derivatives.
    start : array_like, shape (3,) or (4,)
        Initial pose ``[x, y, theta]`` (at rest) or extended state ``[x, y, theta, v]``.
    tracker : FlatPDTracker, optional
        Default ``FlatPDTracker(kp=4, kd=4)``.
    dt : float, optional
        Step (s).
    estimator : object, optional
        With ``estimate(pose, inputs, dt) -> pose_hat`` (a
        :class:`flatpilot.estimation.ground.GroundEstimator`): the law reads the estimated pose
        (and its own speed state) once per step and its command is held over the step.

    Returns
    -------
    TrackingRun

    Examples
    --------
    >>> from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling
    >>> line = SplinePath.through([[0.0, 0.0], [4.0, 0.0]])
    >>> run = track_flat_reference(TimedPath(line, TimeScaling(4.0, 8.0)), [0.0, 0.3, 0.0])
    >>> bool(run.errors()[0] > 0.29 and run.errors()[-1] < 1e-2)        # 0.3 m offset removed
    True
    """
    tracker = FlatPDTracker(kp=4.0, kd=4.0) if tracker is None else tracker
    dt = check_positive("dt", dt)
    start = check_array("start", start)
    if start.shape not in ((3,), (4,)):
        raise InvalidInput(f"start: expected shape (3,) or (4,), got {start.shape}")
    model = ExtendedUnicycle()
    steps = int(math.ceil(timed.duration / dt))
    half = 0.5 * dt
    references = timed.planar_outputs(half * np.arange(2 * steps + 1))

    def command(state):
        k = int(round(state[-1] / half))
        return tracker.command(state[None, :4], *(r[k:k + 1] for r in references))[0]

    def closed_loop(state, _):
        return np.append(model.derivative(state[:4], command(state)), 1.0)

    x = np.concatenate([start, [0.0] * (5 - start.size)])      # time rides along as the last state
    states, inputs = [x], []
    seen = x.copy()
    for _ in range(steps):
        if estimator is None:
            inputs.append(command(x))
            x = rk4_step(closed_loop, x, None, dt)
        else:
            held = command(seen)
            inputs.append(held)
            x_prev = x
            x = rk4_step(lambda state, _: np.append(model.derivative(state[:4], held), 1.0), x, None, dt)
            seen = x.copy()
            seen[:3] = estimator.estimate(x[:3], [0.5 * (x_prev[3] + x[3]), held[1]], dt)
        states.append(x)
    states = np.array(states)
    return TrackingRun(time=states[:, 4], states=states[:, :4], inputs=np.array(inputs),
                       reference=references[0][::2])


def park_at_pose(pose, goal, *, law: AicardiPoseController | None = None, dt: float = 0.01,
                 max_time: float = 20.0, position_tol: float = 1e-3, heading_tol: float = 1e-2,
                 estimator=None) -> ParkingRun:
    """Drive a unicycle to a pose with Aicardi's Lyapunov law (RK4), backing in when the goal is behind.

    The direction is chosen once, from ``alpha`` at the start (backward when ``|alpha| > pi/2``),
    and kept, so the law's Lyapunov function decreases over the whole manoeuvre. The run stops
    within the tolerances, after ``max_time``, or once ``rho`` reaches the rounding level of the
    coordinates (``~1e-9`` m for metre-sized maps), where the polar angles lose their meaning.

    Parameters
    ----------
    pose, goal : array_like, shape (3,)
        Start and goal poses ``[x, y, theta]``; not the same position with different headings.
    law : AicardiPoseController, optional
        Default gains (1, 6, 8): near the goal ``rho`` decays at the rate ``k1`` and the angles at the
        roots of ``s^2 + k2 s + k1^2 k3`` (-2 and -4), so the heading settles first.
    dt : float, optional
        Step (s).
    max_time : float, optional
        Longest manoeuvre (s).
    position_tol, heading_tol : float, optional
        Stop within these (m, rad).
    estimator : object, optional
        As in :func:`track_flat_reference`: the law and the stopping test read the estimated pose
        once per step (starting from the estimator's latest estimate); the command is held.

    Returns
    -------
    ParkingRun

    Raises
    ------
    InvalidInput
        The pose on the goal position with another heading (the law cannot turn in place).

    Examples
    --------
    >>> run = park_at_pose([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])      # goal 1 m behind: back in
    >>> run.reverse, bool(run.states[-1, 0] < 1e-3), bool(np.all(run.inputs[:, 0] <= 0.0))
    (True, True, True)
    """
    law = AicardiPoseController(1.0, 6.0, 8.0) if law is None else law
    x = check_array("pose", pose, shape=(3,))
    goal = check_array("goal", goal, shape=(3,))
    dt = check_positive("dt", dt)
    max_time = check_positive("max_time", max_time)
    reverse = bool(abs(law.polar(x[None], goal)[1][0]) > np.pi / 2)
    law.command(x[None], goal, reverse=reverse)             # rejects a goal on top with another heading
    f = lambda x, _: Unicycle().derivative(x, law.command(x[None], goal, reverse=reverse)[0])  # noqa: E731
    floor = 1e6 * np.finfo(float).eps * (1.0 + np.abs(goal[:2]).max())
    states, inputs = [x], []
    seen = x if estimator is None else estimator.estimates[-1]
    for _ in range(int(math.ceil(max_time / dt))):
        position_error, heading_error = pose_errors(seen, goal)
        if (position_error < position_tol and heading_error < heading_tol) or position_error < floor:
            break
        inputs.append(law.command(seen[None], goal, reverse=reverse)[0])
        if estimator is None:
            x = rk4_step(f, x, None, dt)
            seen = x
        else:
            held = inputs[-1]
            x = rk4_step(lambda state, _: Unicycle().derivative(state, held), x, None, dt)
            seen = estimator.estimate(x, held, dt)
        states.append(x)
    states = np.array(states)
    return ParkingRun(time=dt * np.arange(len(states)), states=states, inputs=np.array(inputs).reshape(-1, 2),
                      reverse=reverse)


def pose_errors(pose, goal) -> tuple[float, float]:
    """Distance (m) and absolute heading error (rad, wrapped) from ``pose`` to ``goal``, both ``[x, y, theta]``.

    Parameters
    ----------
    pose, goal : array_like, shape (3,)
        Poses (m, m, rad).
    """
    return float(np.hypot(*(pose[:2] - goal[:2]))), float(abs(wrap_angle(pose[2] - goal[2])))

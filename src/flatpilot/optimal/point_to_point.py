"""Point-to-point optimal control: minimum-time or minimum-energy moves between two states.

For any :class:`~flatpilot.optimal.models.OCPModel` (the double integrator, the unicycle, the
kinematic car, the quadrotor), one phase of ``intervals`` shooting intervals:

- ``objective="time"``: ``min T`` with the input limits of the model;
- ``objective="energy"``: ``min integral |u|^2 dt`` over a fixed ``duration`` (the held inputs
  make it ``sum_k h |U_k|^2`` exactly).

Parking a ground robot (the notes' pose stabilization) is a move to a pose; the solution's
inputs are open-loop, flown closed loop by a tracking law.

Examples
--------
Turning a unicycle in place by 1 rad at 0.5 rad/s takes 2 s:

>>> import numpy as np
>>> from flatpilot.optimal.models import unicycle
>>> sol = optimal_move(unicycle(max_speed=1.0, max_turn_rate=0.5), [0, 0, 0], [0, 0, 1.0], intervals=20)
>>> bool(sol), round(sol.duration, 6)
(True, 2.0)
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.optimal.models import OCPModel, casadi_module
from flatpilot.optimal.shooting import MultipleShooting, OCPSolution

__all__ = ["optimal_move", "CarArcs"]


def optimal_move(model: OCPModel, start, goal, *, objective: str = "time", duration: float | None = None,
                 intervals: int = 40, guess_duration: float | None = None, guess_states=None, guess_inputs=None,
                 max_iter: int = 3000) -> OCPSolution:
    """Move ``model`` from ``start`` to ``goal`` in minimum time or with minimum input energy.

    Parameters
    ----------
    model : OCPModel
        Dynamics and input limits.
    start, goal : array_like, shape (n,)
        States at the two ends.
    objective : {"time", "energy"}, optional
        What to minimize.
    duration : float, optional
        The fixed duration (s) for ``objective="energy"``; not allowed with ``"time"``.
    intervals : int, optional
        Shooting intervals.
    guess_duration : float, optional
        Initial guess of the duration (s) for ``"time"``; 1 s by default.
    guess_states : array_like, shape (intervals + 1, n), optional
        Initial node states (a flat trajectory sampled at the nodes, say); the straight line
        from ``start`` to ``goal`` by default.
    guess_inputs : array_like, shape (intervals, m), optional
        Initial inputs; a tenth of each finite upper limit by default (not zero: at zero input
        the linearization of a nonholonomic model loses its steering directions).
    max_iter : int, optional
        IPOPT iteration limit.

    Returns
    -------
    OCPSolution
        Truthy when solved.
    """
    if not isinstance(model, OCPModel):
        raise InvalidInput(f"model: expected OCPModel, got {type(model).__name__}")
    x0 = check_array("start", start, shape=(model.state_dim,))
    xf = check_array("goal", goal, shape=(model.state_dim,))
    if objective not in ("time", "energy"):
        raise InvalidInput(f"objective: expected 'time' or 'energy', got {objective!r}")
    if objective == "energy":
        if duration is None:
            raise InvalidInput("duration: needed for objective='energy'")
        T = check_positive("duration", duration)
        ocp = MultipleShooting(model, [intervals])
        ocp.opti.subject_to(ocp.T[0] == T)
        ca = casadi_module()
        ocp.minimize(ca.sum2(ca.sum1(ocp.U**2) * ocp.interval_lengths()))
    else:
        if duration is not None:
            raise InvalidInput("duration: not used with objective='time' (the duration is what is minimized)")
        T = 1.0 if guess_duration is None else check_positive("guess_duration", guess_duration)
        ocp = MultipleShooting(model, [intervals])
        ocp.minimize(ocp.total_duration())
    ocp.fix_state(0, x0)
    ocp.fix_state(-1, xf)
    s = np.linspace(0.0, 1.0, ocp.node_count)[:, None]
    states = (1 - s) * x0 + s * xf if guess_states is None else guess_states
    if guess_inputs is None:
        upper = np.where(np.isfinite(model.input_upper), model.input_upper, 1.0)
        guess_inputs = np.tile(0.1 * upper, (ocp.node_count - 1, 1))
    return ocp.solve(durations=[T], states=states, inputs=guess_inputs, max_iter=max_iter)


class CarArcs:
    """A kinematic-car shooting solution as a timed reference of its flat outputs ``(x, y)``.

    With speed ``v`` and steering ``phi`` held over an interval the car drives a circular arc of
    curvature ``kappa = tan(phi) / L`` (a line when ``kappa = 0``), exactly:
    ``theta(t) = theta_k + kappa v t``, ``p' = v [cos theta, sin theta]``,
    ``p'' = kappa v^2 [-sin theta, cos theta]``; each interval starts from its node.

    Parameters
    ----------
    solution : OCPSolution
        Of :func:`optimal_move` on :func:`~flatpilot.optimal.models.kinematic_car`.
    wheelbase : float
        ``L`` (m), as in the model.
    """

    def __init__(self, solution: OCPSolution, wheelbase: float):
        self.times = np.asarray(solution.times, dtype=float)
        self.states = np.asarray(solution.states, dtype=float)
        self.inputs = np.asarray(solution.inputs, dtype=float)
        if self.states.shape[1] != 3 or self.inputs.shape[1] != 2:
            raise InvalidInput("solution: expected a kinematic-car solution (3 states, 2 inputs)")
        self.wheelbase = check_positive("wheelbase", wheelbase)

    @property
    def duration(self) -> float:
        """Total time (s)."""
        return float(self.times[-1])

    def planar_outputs(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration of ``(x, y)`` at times ``t`` (K,), each (K, 2); held outside."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.inputs.shape[0] - 1)
        tau = t - self.times[k]
        x0, y0, th0 = self.states[k].T
        v, phi = self.inputs[k].T
        kappa = np.tan(phi) / self.wheelbase
        th = th0 + kappa * v * tau
        turning = np.abs(kappa) > 1e-12
        safe = np.where(turning, kappa, 1.0)
        x = np.where(turning, x0 + (np.sin(th) - np.sin(th0)) / safe, x0 + v * tau * np.cos(th0))
        y = np.where(turning, y0 - (np.cos(th) - np.cos(th0)) / safe, y0 + v * tau * np.sin(th0))
        vel = v[:, None] * np.column_stack([np.cos(th), np.sin(th)])
        acc = (kappa * v**2)[:, None] * np.column_stack([-np.sin(th), np.cos(th)])
        end = t >= self.duration
        vel[end], acc[end] = 0.0, 0.0
        return np.column_stack([x, y]), vel, acc

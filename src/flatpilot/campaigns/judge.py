"""A batch of campaign flights reduced to per-run metrics in one compiled pass over the recorded rows.

For vehicle ``v`` the flown rows are ``0 .. end_step // record_every`` (the rows at or before the
time it stopped). Over them: tracking RMSE against the reference position, peak rotor thrust and
the minimum clearance, the smaller of the guard's clearance (:func:`flatpilot.sim.guards.clearance`:
obstacles, walls, ceiling) and, before the landing descent (``t < descent_start``), the height of
the centre above the floor. The goal error is the distance of the end position (the last valid
state, exact) from the target. A run succeeds when the flight is ``COMPLETE`` (no guard tripped:
the body sphere never touched an obstacle, wall or ceiling at any step) or touched down (met the
floor after ``descent_start`` slower than the touchdown speed:
:func:`flatpilot.scenario.pipeline.touchdown_mask`, the rule a single flight is judged by), its minimum clearance is
at least the radius (the floor before the descent, on the recorded rows) and its goal error is
within the tolerance.

Examples
--------
>>> import numpy as np
>>> from flatpilot.control import HoverPD
>>> from flatpilot.sim import Hover, simulate
>>> from flatpilot.sim.guards import pack_world
>>> from flatpilot.vehicles import Quadrotor, preset
>>> from flatpilot.world import Bounds, Box, World
>>> p = preset("crazyflie")
>>> world = World(Bounds([0, 0, 0], [4, 4, 4]), [Box([3, 0, 0], [4, 4, 4])])
>>> res = simulate([Quadrotor(p)], HoverPD(p), Hover([1.0, 2.0, 1.0]), duration=0.5, world=world)
>>> m = judge_batch(res, pack_world(world), 0.0, np.inf, np.array([1.0, 2.0, 1.0]), 0.1, 0.05)
>>> m[0, :2].tolist(), round(float(m[0, 4]), 6)        # status COMPLETE (0), success; 1 m above the floor
([0.0, 1.0], 1.0)
"""

from __future__ import annotations

import numba as nb
import numpy as np

from flatpilot.scenario.pipeline import touchdown_mask
from flatpilot.sim.guards import clearance
from flatpilot.sim.result import ExitStatus

__all__ = ["judge_batch"]

#: Metres a row's clearance bound must clear the minimum so far by for the row to be skipped.
_SKIP_MARGIN = 1e-9


def judge_batch(result, world: tuple, floor: float, descent_start: float, target, radius: float,
                tolerance: float, touchdown_speed: float = 0.0) -> np.ndarray:
    """Per-run metrics ``(N, 7)`` in the order of :data:`flatpilot.campaigns.runner.METRICS`.

    Parameters
    ----------
    result : SimulationResult
        A batch (its vehicle axis kept), recorded every ``record_every`` steps.
    world : tuple
        The guard's packed world (:func:`flatpilot.sim.guards.pack_world`).
    floor : float
        Height of the floor (m).
    descent_start : float
        Time (s) from which the floor is not an obstacle (``inf`` without a landing).
    target : array_like, shape (3,)
        Where the flight must end (m).
    radius : float
        Body-sphere radius (m).
    tolerance : float
        Goal tolerance (m).
    touchdown_speed : float
        Meeting the floor after ``descent_start`` at most this fast (m/s) is a landing (default 0: never).
    """
    states = np.ascontiguousarray(result.states_batch.swapaxes(0, 1))        # (N, M, n)
    thrusts = np.ascontiguousarray(result.thrusts_batch.swapaxes(0, 1))      # (N, M, 4)
    rows_time = np.ascontiguousarray(result.time)
    n = states.shape[0]
    last = np.searchsorted(rows_time, np.asarray(result.end_time) + 1e-12, side="right") - 1
    out = np.empty((n, 7))
    _reduce(states, thrusts, np.ascontiguousarray(result.refs), np.asarray(result.ref_index, np.int64), rows_time,
            last.astype(np.int64), *world, floor, descent_start, out)
    goal = np.linalg.norm(np.asarray(result.end_position) - np.asarray(target, float), axis=1)
    status = np.asarray(result.status_codes)
    out[:, 0] = status
    touchdown = touchdown_mask(status, result.end_time, result.end_velocity, descent_start, touchdown_speed)
    out[:, 1] = ((status == int(ExitStatus.COMPLETE)) | touchdown) & (out[:, 4] >= radius) & (goal <= tolerance)
    out[:, 3] = goal
    out[:, 6] = result.end_time
    return out


@nb.njit(cache=True, error_model="numpy", parallel=True)
def _reduce(states, thrusts, refs, ref_index, times, last, boxes, planes, faces, hulls, bounds, floor, descent_start,
            out):
    """RMSE (col 2), min clearance (col 4) and peak thrust (col 5) of every vehicle over its flown rows.

    The clearance is 1-Lipschitz in the point, so a row no closer to the last point where it was
    computed (clearance ``c``) than ``c - gap`` cannot lower the minimum ``gap`` so far: such rows
    are skipped (with a margin far above rounding), the minimum unchanged to the bit.
    """
    for v in nb.prange(states.shape[0]):
        ref = refs[ref_index[v]]
        sq, gap, peak = 0.0, np.inf, -np.inf
        cx, cy, cz, known = 0.0, 0.0, 0.0, -np.inf
        for r in range(last[v] + 1):
            px, py, pz = states[v, r, 0], states[v, r, 1], states[v, r, 2]
            ex, ey, ez = px - ref[r, 0], py - ref[r, 1], pz - ref[r, 2]
            sq += ex * ex + ey * ey + ez * ez
            dx, dy, dz = px - cx, py - cy, pz - cz
            if known - np.sqrt(dx * dx + dy * dy + dz * dz) - _SKIP_MARGIN < gap:
                known = clearance(px, py, pz, boxes, planes, faces, hulls, bounds)
                cx, cy, cz = px, py, pz
                gap = min(gap, known)
            if times[r] < descent_start:
                gap = min(gap, pz - floor)
            for i in range(thrusts.shape[2]):
                peak = max(peak, thrusts[v, r, i])
        out[v, 2] = np.sqrt(sq / (last[v] + 1))
        out[v, 4] = gap
        out[v, 5] = peak

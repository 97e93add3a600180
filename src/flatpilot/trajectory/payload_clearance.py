"""Clearance of the load-carrying quadrotor from box obstacles: sampled exactly, certified in continuous time.

Three bodies: the quadrotor's sphere (centre ``x_Q``, radius ``r_Q``), the load's sphere
(``x_L``, ``r_L``) and the cable, the segment ``[x_Q, x_L]``. A clearance is the distance to the
nearest box or world-bound face less the body's radius (the cable has none).

Certificate (:func:`certify_clearance`): the exact clearances at samples ``dt`` apart, less the
distance a body can move in half a step: the load moves at most ``max |v_L|`` and the quadrotor
at most the bound of :func:`flatpilot.trajectory.payload_feasibility.speed_bounds`, and every
point of the cable (a convex combination of the ends) at most the larger of the two. A distance
is 1-Lipschitz in the position, so the certified value holds at every instant.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory.payload_window import window_world
>>> from flatpilot.trajectory.payload_clearance import body_clearances
>>> world = window_world(opening_lower=(-0.6, 1.0), opening_upper=(0.6, 1.8))
>>> body_clearances(world, [[-1.0, 0, 2.0]], [[0.0, 0, 1.4]], 0.2, 0.05).round(3).ravel().tolist()
[0.75, 0.35, 0.317]
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.trajectory.payload_feasibility import speed_bounds
from flatpilot.trajectory.payload_flatness import payload_flat_state
from flatpilot.world import Box
from flatpilot.world.collision import segment_box_distance

__all__ = ["BODIES", "obstacle_boxes", "body_clearances", "certify_clearance"]

#: The bodies whose clearance is reported, in row order.
BODIES = ("quadrotor", "load", "cable")


def obstacle_boxes(world) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners of the world's box obstacles, each shape (B, 3).

    Parameters
    ----------
    world : World
        A world whose obstacles are all boxes.

    Raises
    ------
    InvalidInput
        For any obstacle that is not a box.
    """
    boxes = [o for o in world.obstacles if isinstance(o, Box)]
    if len(boxes) != len(world.obstacles):
        raise InvalidInput("world: the payload window planner handles box obstacles only")
    if not boxes:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.array([b.lower for b in boxes], float), np.array([b.upper for b in boxes], float)


def body_clearances(world, x_quad, x_load, quad_radius: float, load_radius: float) -> np.ndarray:
    """Sampled clearances (m) of the quadrotor sphere, the load sphere and the cable, shape (3, K).

    Distance to the nearest box obstacle or bound face, less the radius (exact per sample: the
    cable is the segment ``[x_Q, x_L]``, measured with the segment-box distance).

    Parameters
    ----------
    world : World
        Bounds and box obstacles.
    x_quad, x_load : array_like, shape (K, 3)
        Positions (m).
    quad_radius, load_radius : float
        Sphere radii (m).
    """
    xq = check_array("x_quad", x_quad, shape=(None, 3))
    xl = check_array("x_load", x_load, shape=xq.shape)
    lo, hi = obstacle_boxes(world)
    blo, bhi = np.asarray(world.bounds.lower, float), np.asarray(world.bounds.upper, float)
    out = np.empty((3, xq.shape[0]))
    inside = lambda p: np.minimum((p - blo).min(axis=1), (bhi - p).min(axis=1))  # noqa: E731
    if lo.shape[0]:
        dq = segment_box_distance(xq, xq, lo, hi).min(axis=1)
        dl = segment_box_distance(xl, xl, lo, hi).min(axis=1)
        dc = segment_box_distance(xq, xl, lo, hi).min(axis=1)
    else:
        dq = dl = dc = np.full(xq.shape[0], np.inf)
    out[0] = np.minimum(dq, inside(xq)) - quad_radius
    out[1] = np.minimum(dl, inside(xl)) - load_radius
    out[2] = np.minimum(dc, np.minimum(inside(xq), inside(xl)))
    return out


def certify_clearance(reference, params, world, quad_radius: float, dt: float) -> tuple[dict, float]:
    """Certified continuous-time clearance of each body (module text) and the motion allowance.

    Parameters
    ----------
    reference : LoadReference
        The load trajectory (tension nowhere zero).
    params : PayloadParams
        The pair.
    world : World
        Bounds and box obstacles.
    quad_radius : float
        The quadrotor's sphere (m).
    dt : float
        Sampling step of the exact clearances (s).

    Returns
    -------
    clearance : dict of str to float
        ``{"quadrotor", "load", "cable"}`` -> certified clearance (m).
    allowance : float
        The largest motion allowance subtracted (m).
    """
    n = max(int(np.ceil(reference.duration / dt)), 1) + 1
    t = reference.t0 + np.linspace(0.0, reference.duration, n)
    fs = payload_flat_state(reference.load_outputs(t), params)
    cl = body_clearances(world, fs.quad_flat[:, :3], fs.ref[:, :3], quad_radius, params.load_radius).min(axis=1)
    v_l, v_q = speed_bounds(reference.position, params)
    allow = np.array([v_q, v_l, max(v_q, v_l)]) * (reference.duration / (n - 1)) / 2
    return {name: float(c - m) for name, c, m in zip(BODIES, cl, allow)}, float(allow.max())

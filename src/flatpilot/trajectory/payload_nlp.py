"""The flatness map of the load-carrying quadrotor in CasADi's algebra, for exact NLP derivatives.

The same map as :func:`flatpilot.trajectory.payload_flatness.payload_flat_state`, written once
more symbolically so IPOPT gets exact first and second derivatives of everything a planner
constrains. Per time sample, from the load's position and its derivatives 0..6 (``x_L^(k)``,
m/s^k)::

    t = x_L'' + g e3,   u = t / |t|   (u^(k) by Leibniz on t = n u, n^2 = t . t)
    x_Q^(k) = x_L^(k) + L u^(k)                                   k = 0..4
    F = m_Q (x_Q'' + g e3) + m_L t    and F', F''                (thrust vector f b3)
    b3 = F / |F|,  y_b = unit(b3 x x_C),  x_b = y_b x b3         (and two derivatives each)
    W = vee(R^T R'),  W' = vee(R^T R'' - hat(W)^2),  M = J W' + W x J W
    rotor thrusts = A^-1 [|F|, M]

with ``x_C = (cos psi, sin psi, 0)`` for the constant heading ``psi``.

Clearance from a box, smoothly (:func:`separating_planes`): a convex body is at distance at least
``r`` from a box exactly when some plane ``n . x + d = 0`` with ``|n| <= 1`` has every box vertex
on its negative side (``n . v + d <= 0``) and the body at signed value ``>= r`` (for a sphere of
centre ``c``: ``n . c + d >= r_sphere + r``; for a segment: both endpoints ``>= r``). The plane
``(n, d)`` is a decision variable per body, box and sample; every constraint is smooth (bilinear).

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.payload import PayloadParams
>>> p = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=1.0)
>>> f = pair_flatness_function(p)
>>> x = np.zeros(21); x[2] = 1.0                       # hanging still, load at 1 m
>>> xq, tension2, rotors, thrust, snap = (np.asarray(v).ravel() for v in f(x))
>>> xq.tolist(), bool(np.allclose(rotors, p.hover_thrust))
([0.0, 0.0, 2.0], True)
"""

from __future__ import annotations

from math import comb

import numpy as np

from flatpilot.vehicles.payload import PayloadParams

__all__ = ["unit_derivatives_symbolic", "pair_flatness_function", "box_vertices", "separating_planes",
           "initial_planes"]


def unit_derivatives_symbolic(p):
    """``u = p / |p|`` and its derivatives, symbolically (any CasADi or numpy 3-vectors).

    Parameters
    ----------
    p : list of 3-vectors
        ``p`` and its first ``D`` time derivatives, ``p`` non-zero.

    Returns
    -------
    list of 3-vectors
        ``u, u', ..., u^(D)``.
    """
    import casadi as ca
    D = len(p) - 1
    n = [ca.sqrt(ca.dot(p[0], p[0]))]
    u = [p[0] / n[0]]
    for k in range(1, D + 1):
        s_k = sum(comb(k, j) * ca.dot(p[j], p[k - j]) for j in range(k + 1))
        rest = sum((comb(k, j) * n[j] * n[k - j] for j in range(1, k)), 0)
        n.append((s_k - rest) / (2 * n[0]))
        lower = sum(comb(k, j) * n[j] * u[k - j] for j in range(1, k + 1))
        u.append((p[k] - lower) / n[0])
    return u


def _vee(S):
    import casadi as ca
    return ca.vertcat(S[2, 1], S[0, 2], S[1, 0])


def pair_flatness_function(params: PayloadParams, yaw: float = 0.0):
    """A CasADi function ``x_L^(0..6) (21,) -> (x_Q, |x_L'' + g e3|^2, rotor thrusts (4,), f, x_Q^(4))``.

    Parameters
    ----------
    params : PayloadParams
        The pair (quadrotor mass, inertia, mixing; load mass; cable length).
    yaw : float, optional
        Constant heading (rad).

    Returns
    -------
    casadi.Function
        Named ``pair_flatness``; map it over samples with ``.map(K)``.
    """
    import casadi as ca
    quad, L, mL = params.quad, params.cable_length, params.load_mass
    g, mQ = quad.gravity, quad.mass
    X = ca.SX.sym("xL", 21)
    d = [X[3 * k:3 * k + 3] for k in range(7)]
    e3 = ca.DM([0.0, 0.0, 1.0])
    t = [d[2] + g * e3] + d[3:7]                      # t and derivatives 1..4
    u = unit_derivatives_symbolic(t)
    xq = [d[k] + L * u[k] for k in range(5)]
    F = [mQ * (xq[2] + g * e3) + mL * t[0], mQ * xq[3] + mL * t[1], mQ * xq[4] + mL * t[2]]
    zb = unit_derivatives_symbolic(F)
    xc = ca.DM([np.cos(yaw), np.sin(yaw), 0.0])
    v = [ca.cross(z, xc) for z in zb]
    yb = unit_derivatives_symbolic(v)
    xb = [ca.cross(yb[0], zb[0]), ca.cross(yb[1], zb[0]) + ca.cross(yb[0], zb[1]),
          ca.cross(yb[2], zb[0]) + 2 * ca.cross(yb[1], zb[1]) + ca.cross(yb[0], zb[2])]
    R, R1, R2 = (ca.horzcat(xb[k], yb[k], zb[k]) for k in range(3))
    w = _vee(R.T @ R1)
    W = ca.skew(w)
    w1 = _vee(R.T @ R2 - W @ W)
    J = ca.DM(quad.inertia)
    M = J @ w1 + ca.cross(w, J @ w)
    f = ca.sqrt(ca.dot(F[0], F[0]))
    rotors = ca.DM(np.linalg.inv(quad.mixing_matrix)) @ ca.vertcat(f, M)
    return ca.Function("pair_flatness", [X], [xq[0], ca.dot(t[0], t[0]), rotors, f, xq[4]])


def box_vertices(lower, upper) -> np.ndarray:
    """The eight corners of an axis-aligned box, shape (8, 3).

    Parameters
    ----------
    lower, upper : array_like, shape (3,)
        Box corners (m).
    """
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                     for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def separating_planes(planes, ends, vertices, margin):
    """Constraint rows (all ``>= 0``) that a plane separates a body from a box, see the module text.

    Parameters
    ----------
    planes : casadi.SX, shape (4, P)
        ``(n, d)`` of each plane.
    ends : list of casadi.SX, each (3, P)
        The body's points that must lie on the positive side (the centre of a sphere, or both
        ends of a segment).
    vertices : numpy.ndarray, shape (P, 8, 3)
        The box corners each plane must keep on its negative side.
    margin : numpy.ndarray, shape (P,)
        Wanted signed value of the body's points (sphere radius plus clearance, m).

    Returns
    -------
    casadi.SX, shape (len(ends) + 9, P)
        ``n . e + d - margin`` per end, ``-(n . v + d)`` per vertex, ``1 - |n|^2``.
    """
    import casadi as ca
    n, d = planes[0:3, :], planes[3, :]
    rows = [ca.sum1(n * e) + d - ca.DM(margin).T for e in ends]
    for i in range(8):
        rows.append(-(ca.sum1(n * ca.DM(vertices[:, i, :].T)) + d))
    rows.append(1 - ca.sum1(n * n))
    return ca.vertcat(*rows)


def initial_planes(points_a, points_b, lower, upper) -> np.ndarray:
    """Starting planes for :func:`separating_planes`: through the box point nearest the body.

    For each body (the segment ``[a, b]``; a point when ``a = b``) the body point nearest the
    box among 17 along the segment is projected on the box; the plane through the projection,
    normal towards the body point, supports the box. A body inside the box gets the plane of
    the box face it is nearest to.

    Parameters
    ----------
    points_a, points_b : array_like, shape (P, 3)
        Segment ends (m).
    lower, upper : array_like, shape (P, 3)
        The box of each plane (m).

    Returns
    -------
    numpy.ndarray, shape (4, P)
        ``(n, d)`` with ``|n| = 1``.
    """
    a, b = np.asarray(points_a, float), np.asarray(points_b, float)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    s = np.linspace(0.0, 1.0, 17)[:, None, None]
    pts = (1 - s) * a + s * b                                   # (17, P, 3)
    proj = np.clip(pts, lo, hi)
    k = np.argmin(np.linalg.norm(pts - proj, axis=-1), axis=0)
    idx = np.arange(a.shape[0])
    p, c = pts[k, idx], proj[k, idx]
    v = p - c
    dist = np.linalg.norm(v, axis=1)
    n = np.zeros_like(v)
    out = dist > 1e-9
    n[out] = v[out] / dist[out, None]
    # inside: the face of least penetration
    depth = np.concatenate([p - lo, hi - p], axis=1)[~out]         # (., 6)
    face = np.argmin(depth, axis=1)
    inner = np.zeros((face.size, 3))
    inner[np.arange(face.size), face % 3] = np.where(face < 3, -1.0, 1.0)
    n[~out] = inner
    c[~out] = np.where(face[:, None] < 3, lo[~out], hi[~out]) * np.abs(inner) + p[~out] * (1 - np.abs(inner))
    return np.vstack([n.T, -np.sum(n * c, axis=1)])

"""The symbolic pieces of the window planner's nonlinear program against independent numpy versions:
the flatness map in CasADi against :func:`payload_flat_state`, and the separating planes' start."""

import numpy as np

from flatpilot.trajectory.payload_flatness import load_reference, payload_flat_state
from flatpilot.trajectory.payload_nlp import box_vertices, initial_planes, pair_flatness_function
from flatpilot.vehicles import preset
from flatpilot.vehicles.payload import PayloadParams


def test_the_symbolic_flatness_map_equals_the_numeric_one():
    p = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=1.0)
    ref = load_reference([[0, 0, 1], [1, 0.5, 1.5], [2, -0.3, 0.8]], [1.2, 1.4], yaw=0.3)
    rows = ref.load_outputs(np.linspace(0, ref.duration, 57))
    fs = payload_flat_state(rows, p)
    xq, t2, rotors, thrust, snap = (np.asarray(v).T for v in pair_flatness_function(p, 0.3).map(57)(rows[:, :21].T))
    assert np.allclose(xq, fs.quad_flat[:, :3], atol=1e-12)
    assert np.allclose(p.load_mass * np.sqrt(t2.ravel()), fs.tension[0], rtol=1e-12)
    assert np.allclose(rotors, fs.rotor_thrusts, atol=1e-9 * p.weight)
    assert np.allclose(thrust.ravel(), fs.thrust, rtol=1e-12)
    assert np.allclose(snap, fs.quad_flat[:, 12:15], atol=1e-9 * np.abs(fs.quad_flat[:, 12:15]).max())


def test_initial_planes_support_the_box_and_measure_the_distance_of_outside_points():
    rng = np.random.default_rng(3)
    lo = rng.uniform(-1, 0, size=(300, 3))
    hi = lo + rng.uniform(0.1, 1.0, size=(300, 3))
    a = rng.uniform(-2, 2, size=(300, 3))
    b = a + rng.normal(size=(300, 3)) * 0.5
    for p0, p1 in ((a, a), (a, b)):
        planes = initial_planes(p0, p1, lo, hi)
        n, d = planes[:3].T, planes[3]
        assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
        corners = np.array([box_vertices(l, h) for l, h in zip(lo, hi)])          # (300, 8, 3)
        assert np.all(np.einsum("pvi,pi->pv", corners, n) + d[:, None] <= 1e-12)   # the box on the negative side
    dist = np.linalg.norm(a - np.clip(a, lo, hi), axis=1)
    planes = initial_planes(a, a, lo, hi)
    value = np.sum(planes[:3].T * a, axis=1) + planes[3]
    out = dist > 0
    assert np.allclose(value[out], dist[out])                                      # the plane attains the distance

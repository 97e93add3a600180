"""The quadrotor-with-load model against an independent constraint-force derivation, the paper's
equations, conservation laws, closed forms and the impact law."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flatpilot.errors import InvalidInput
from flatpilot.vehicles import preset
from flatpilot.vehicles.payload import (
    CABLE, CABLE_RATE, LOAD_POS, LOAD_VEL, OMEGA, QUAT, PayloadParams, SuspendedLoad, impact,
)

G = 9.81


def _system(load_mass=0.4, cable_length=0.8, drag=False, quad="hector"):
    q = preset(quad)
    if drag:
        q = q.replace(drag_coefficients=np.array([0.3, 0.2, 0.5]))
    return SuspendedLoad(PayloadParams(q, load_mass, cable_length, load_drag=0.15 if drag else 0.0))


def _random_taut_state(rng, sys):
    x = np.zeros(sys.state_dim)
    x[LOAD_POS] = rng.normal(size=3)
    x[LOAD_VEL] = rng.normal(size=3)
    q = rng.normal(size=3)
    q /= np.linalg.norm(q)
    w = rng.normal(size=3)
    x[CABLE], x[CABLE_RATE] = q, w - q * (q @ w)
    x[QUAT] = Rotation.random(random_state=rng.integers(1 << 31)).as_quat()
    x[OMEGA] = rng.normal(size=3)
    return x


def _lagrange_accelerations(sys, x, f, wind, fq, fl):
    """Cartesian coordinates (x_Q, x_L) and one holonomic constraint |x_L - x_Q|^2 = L^2, solved as a
    KKT system [M G^T; G 0][a; lam] = [F; -|v_L - v_Q|^2] (independent of the model's tension formula)."""
    p = sys.params
    mq, ml, L = p.quad.mass, p.load_mass, p.cable_length
    R = Rotation.from_quat(x[QUAT]).as_matrix()
    wrench = p.quad.mixing_matrix @ f
    vq = x[LOAD_VEL] - L * x[CABLE_RATE]
    d_q = -R @ np.diag(p.quad.drag_coefficients) @ R.T @ (vq - wind)
    d_l = -p.load_drag * (x[LOAD_VEL] - wind)
    F = np.concatenate([wrench[0] * R[:, 2] - mq * G * np.array([0, 0, 1]) + d_q + fq,
                        -ml * G * np.array([0, 0, 1]) + d_l + fl])
    r = L * x[CABLE]
    Gm = np.concatenate([-r, r])[None, :]
    K = np.zeros((7, 7))
    K[:6, :6] = np.diag([mq] * 3 + [ml] * 3)
    K[:6, 6:] = Gm.T
    K[6:, :6] = Gm
    rhs = np.concatenate([F, [-np.sum((L * x[CABLE_RATE]) ** 2)]])
    sol = np.linalg.solve(K, rhs)
    return sol[:3], sol[3:6], sol[6] * L  # a_Q, a_L, tension


def test_taut_dynamics_equal_an_independent_lagrange_multiplier_solution():
    rng = np.random.default_rng(1)
    sys = _system(drag=True)
    for _ in range(40):
        x = _random_taut_state(rng, sys)
        f = rng.uniform(0.5, 8.0, size=4)
        wind, fq, fl = rng.normal(size=(3, 3))
        d = sys.derivative(x, f, taut=True, wind=wind, force=fq, load_force=fl)
        a_q, a_l, T = _lagrange_accelerations(sys, x, f, wind, fq, fl)
        L = sys.params.cable_length
        assert np.allclose(d[LOAD_VEL], a_l, rtol=0, atol=1e-10)
        assert np.allclose(d[CABLE_RATE], (a_l - a_q) / L, rtol=0, atol=1e-10)
        assert np.isclose(sys.tension(x, f, wind=wind, force=fq, load_force=fl), max(T, 0.0),
                          atol=1e-10)


def test_taut_dynamics_satisfy_the_papers_equations():
    """(m_Q + m_L)(x_L'' + g e3) = (q . f b3 - m_Q L q'.q') q and m_Q L (q'' + (q'.q') q) = q x (q x f b3)."""
    rng = np.random.default_rng(2)
    sys = _system()
    p = sys.params
    mq, ml, L = p.quad.mass, p.load_mass, p.cable_length
    for _ in range(40):
        x = _random_taut_state(rng, sys)
        f = rng.uniform(0.5, 8.0, size=4)
        d = sys.derivative(x, f, taut=True)
        q, w = x[CABLE], x[CABLE_RATE]
        fb3 = (p.quad.mixing_matrix @ f)[0] * Rotation.from_quat(x[QUAT]).as_matrix()[:, 2]
        lhs = (mq + ml) * (d[LOAD_VEL] + [0, 0, G])
        assert np.allclose(lhs, (q @ fb3 - mq * L * w @ w) * q, atol=1e-10)
        assert np.allclose(mq * L * (d[CABLE_RATE] + (w @ w) * q), np.cross(q, np.cross(q, fb3)), atol=1e-10)


def test_zero_thrust_swing_conserves_energy_with_the_cable_taut():
    """No thrust, a spinning pendulum in free fall: tension m_Q m_L L |q'|^2 / (m_Q + m_L) > 0, energy constant."""
    sys = _system(load_mass=0.7, cable_length=1.2)
    x = sys.hover_state([0.0, 0.0, 50.0])
    x[CABLE] = np.array([0.6, 0.0, -0.8])
    x[CABLE_RATE] = [0.0, 2.0, 0.0]
    x[OMEGA] = [0.3, -0.2, 0.5]
    e0 = sys.energy(x)
    mu = sys.params.reduced_mass
    for _ in range(20):
        T = sys.tension(x, np.zeros(4))
        assert np.isclose(T, mu * 1.2 * np.sum(x[CABLE_RATE] ** 2), rtol=1e-9)
        x = sys.step(x, np.zeros(4), 1e-3, steps=100)
    assert abs(sys.energy(x) - e0) < 1e-7 * abs(e0)
    assert np.isclose(np.linalg.norm(x[CABLE]), 1.0, atol=1e-12)


def test_total_momentum_follows_thrust_and_gravity_through_slack_and_impacts():
    """Internal forces and impulses cancel: P(t) = P0 + (f b3 - (m_Q + m_L) g e3) t, whatever the cable does."""
    sys = _system(load_mass=0.3, cable_length=1.0)
    x = sys.hover_state([0.0, 0.0, 5.0])
    x[CABLE] = [0.3, 0.0, -0.5]           # slack
    x[CABLE_RATE] = [2.0, 1.0, -3.0]      # the load moving away: it will jerk the cable taut
    tilt = Rotation.from_rotvec([0.2, -0.1, 0.0])
    x[QUAT] = tilt.as_quat()
    f = 1.1 * sys.params.weight
    p0 = sys.momentum(x)
    taut_seen = slack_seen = False
    for k in range(1, 201):
        x = sys.step(x, np.full(4, f / 4), 1e-3, steps=10)
        taut = np.isclose(np.linalg.norm(x[CABLE]), 1.0, atol=1e-12)
        taut_seen, slack_seen = taut_seen or taut, slack_seen or not taut
        t = k * 1e-2
        expect = p0 + (f * tilt.as_matrix()[:, 2] - [0, 0, sys.params.weight]) * t
        assert np.allclose(sys.momentum(x), expect, atol=1e-9)
    assert taut_seen and slack_seen


def test_slack_load_falls_freely_and_the_quadrotor_flies_alone():
    sys = _system(load_mass=0.5, cable_length=2.0)
    x = sys.hover_state([0.0, 0.0, 0.0])
    x[CABLE] = [0.0, 0.0, -0.2]           # load 1.6 m above its taut position
    x[LOAD_VEL] = [0.5, 0.0, 0.0]
    x[CABLE_RATE] = [0.25, 0.0, 0.0]      # v_Q = v_L - L q' = 0
    f = sys.params.quad.weight            # the quadrotor alone hovers
    t = 0.3
    y = sys.step(x, np.full(4, f / 4), 1e-3, steps=300)
    assert np.allclose(y[LOAD_POS], x[LOAD_POS] + x[LOAD_VEL] * t - [0, 0, 0.5 * G * t * t], atol=1e-12)
    assert np.allclose(sys.quad_state(y)[:6], sys.quad_state(x)[:6], atol=1e-12)
    assert sys.tension(y, np.full(4, f / 4)) == 0.0


def test_an_upside_down_thrust_pushing_the_load_slackens_the_cable():
    """Inverted, thrust along -e3 with the load below: taut equations give T < 0, so the cable goes slack."""
    sys = _system()
    x = sys.hover_state([0.0, 0.0, 10.0])
    x[QUAT] = Rotation.from_rotvec([np.pi, 0, 0]).as_quat()
    f = np.full(4, 2.0)
    assert sys.derivative(x, f, taut=True)[LOAD_VEL][2] < -G  # a taut cable would have to push
    assert sys.tension(x, f) == 0.0
    d = sys.derivative(x, f)
    assert np.allclose(d[LOAD_VEL], [0, 0, -G])
    y = sys.step(x, f, 1e-3, steps=50)
    assert np.linalg.norm(y[CABLE]) < 1.0


def test_impact_law_conserves_momentum_and_removes_the_stretching_velocity():
    rng = np.random.default_rng(3)
    sys = _system(load_mass=0.6)
    p = sys.params
    for _ in range(30):
        x = _random_taut_state(rng, sys)
        w_r = rng.uniform(0.1, 3.0)
        x[CABLE_RATE] += w_r * x[CABLE]   # stretching relative velocity w = L w_r
        before = x.copy()
        P = impact(x, sys.plant)
        w = p.cable_length * w_r
        assert np.isclose(P, p.reduced_mass * w)
        assert np.allclose(sys.momentum(x), sys.momentum(before), atol=1e-12)
        assert abs(x[CABLE] @ x[CABLE_RATE]) < 1e-12
        q = x[CABLE]
        for vb, va in ((sys.quad_state(before)[3:6], sys.quad_state(x)[3:6]), (before[LOAD_VEL], x[LOAD_VEL])):
            assert np.allclose(va - q * (q @ va), vb - q * (q @ vb), atol=1e-12)   # orthogonal parts kept
        assert np.isclose(sys.energy(before) - sys.energy(x), 0.5 * p.reduced_mass * w * w, rtol=1e-9)
    y = _random_taut_state(rng, sys)
    y[CABLE_RATE] -= 0.5 * y[CABLE]      # approaching: no impulse
    z = y.copy()
    assert impact(z, sys.plant) == 0.0 and np.array_equal(z, y)


def test_zero_thrust_fall_loses_exactly_the_impact_energy():
    """Both bodies fall freely while slack (energy constant); the jerk removes mu w^2 / 2 (to the step's accuracy)."""
    sys = _system(load_mass=0.5, cable_length=1.0)
    x = sys.hover_state([0.0, 0.0, 20.0])
    x[CABLE] = [0.0, 0.0, -0.9]
    x[CABLE_RATE] = [0.0, 0.0, -1.0]        # load receding along the cable at 1 m/s
    e0 = sys.energy(x)
    y = sys.step(x, np.zeros(4), 1e-3, steps=200)   # comes taut after 0.1 s
    assert np.isclose(np.linalg.norm(y[CABLE]), 1.0)
    assert np.isclose(e0 - sys.energy(y), 0.5 * sys.params.reduced_mass * 1.0**2, rtol=1e-9)
    assert np.allclose(y[LOAD_VEL], sys.quad_state(y)[3:6], atol=1e-12)  # moving together, no swing


def test_motor_dynamics_hover_equilibrium():
    p = PayloadParams(preset("crazyflie"), load_mass=0.005, cable_length=0.3)
    sys = SuspendedLoad(p, motor_dynamics=True)
    x = sys.hover_state([0.0, 1.0, 1.0], yaw=0.4)
    w = x[19:23]
    y = sys.step(x, w, 2e-3, steps=500)
    assert np.abs(y - x).max() < 1e-12


@pytest.mark.parametrize("kwargs, key", [
    ({"load_mass": 0.0, "cable_length": 1.0}, "load_mass"),
    ({"load_mass": 0.2, "cable_length": -1.0}, "cable_length"),
    ({"load_mass": 0.2, "cable_length": 0.0}, "cable_length"),
    ({"load_mass": 2.0, "cable_length": 1.0}, "load_mass"),           # hector lifts 2 x 1.477 kg
    ({"load_mass": 0.2, "cable_length": 1.0, "load_radius": -0.1}, "load_radius"),
])
def test_bad_parameters_are_rejected_naming_the_key(kwargs, key):
    with pytest.raises(InvalidInput, match=key):
        PayloadParams(preset("hector"), **kwargs)

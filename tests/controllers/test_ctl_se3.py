"""Lee SE(3) controller: exact feed-forward, degenerate cases, and the published examples (Lee et al. 2010)."""

import numpy as np
import pytest
from hypothesis import given, strategies as st
from scipy.integrate import solve_ivp

from flatpilot.control import SE3Controller, SO3Controller
from flatpilot.geometry import rotmat_to_quat, quat_to_rotmat
from flatpilot.sim import Hover
from flatpilot.vehicles import Quadrotor, preset, wrench_to_rotor_thrusts

from control_support import LeeHelix, S_DOWN_TO_UP, fly_wrench

from flatpilot.control.se3 import LEE2010_GAINS as LEE  # k_x = 16 m, k_v = 5.6 m, k_R = 8.81, k_Omega = 2.54


def flatness_state(ref, m, g):
    """State on the reference from REFERENCES.md's flatness map (exact yaw rate), independent of the kernels."""
    a, j, psi, psi_dot = ref[6:9], ref[9:12], ref[15], ref[16]
    t = a + [0, 0, g]
    zb = t / np.linalg.norm(t)
    xc, yc = np.array([np.cos(psi), np.sin(psi), 0]), np.array([-np.sin(psi), np.cos(psi), 0])
    yb = np.cross(zb, xc) / np.linalg.norm(np.cross(zb, xc))
    xb = np.cross(yb, zb)
    hw = (j - zb.dot(j) * zb) / np.linalg.norm(t)
    p, q = -hw.dot(yb), hw.dot(xb)
    r = (psi_dot * yc.dot(yb) + p * xc.dot(zb)) / np.linalg.norm(np.cross(xc, zb))
    R = np.column_stack([xb, yb, zb])
    return np.concatenate([ref[0:6], rotmat_to_quat(R), [p, q, r]])


def test_hover_is_an_equilibrium_of_the_law():
    p = preset("hector")
    x = Quadrotor(p).hover_state([1.0, 2.0, 3.0], yaw=0.7)
    ref = Hover([1.0, 2.0, 3.0], yaw=0.7).flat_outputs(np.zeros(1))[0]
    np.testing.assert_allclose(SE3Controller(p).wrench(x, ref), [p.weight, 0, 0, 0, 0], atol=1e-12)


@pytest.mark.parametrize("cls", [SE3Controller, SO3Controller])
def test_on_the_reference_the_wrench_is_the_flatness_wrench(cls):
    """Zero error: thrust m |a + g e3| and moment J w' + w x J w, with w from the exact yaw-rate formula
    and w' by central differences of it."""
    p = preset("lee2010").without_aerodynamics()
    ctrl = cls(p)
    ref = LeeHelix()
    h = 1e-5
    for t in (0.3, 1.1, 2.45):
        rows = ref.flat_outputs(np.array([t - h, t, t + h]))
        xs = [flatness_state(r, p.mass, p.gravity) for r in rows]
        w_dot = (xs[2][10:13] - xs[0][10:13]) / (2 * h)
        w = xs[1][10:13]
        M = p.inertia @ w_dot + np.cross(w, p.inertia @ w)
        out = ctrl.wrench(xs[1], rows[1])
        F = p.mass * np.linalg.norm(rows[1][6:9] + [0, 0, p.gravity])
        np.testing.assert_allclose(out[:4], np.r_[F, M], rtol=1e-7, atol=1e-7)
        assert out[4] < 1e-14


def test_desired_rates_are_exact_derivatives_of_the_desired_attitude():
    """W_d = vee(R_d^T R_d') and W_d' against central differences of R_d(t) along a continuous-time
    closed loop (the feedback terms of F_d' and F_d'' included)."""
    p = preset("lee2010").without_aerodynamics()
    quad, ctrl, ref = Quadrotor(p.without_aerodynamics()), SE3Controller(p, **LEE), LeeHelix()

    def f(t, x):
        return quad.derivative(x, wrench_to_rotor_thrusts(ctrl.wrench(x, ref.flat_outputs(t)[0])[:4], p))

    sol = solve_ivp(f, (0.0, 0.8), quad.hover_state([0, 0, 0]), method="DOP853", rtol=1e-11, atol=1e-12,
                    dense_output=True)
    h = 1e-4
    for t in (0.2, 0.5, 0.7):
        (Rm, Wm, _), (R0, W, W1), (Rp, Wp, _) = (ctrl.desired(sol.sol(s), ref.flat_outputs(s)[0]) for s in (t - h, t, t + h))
        S = R0.T @ (Rp - Rm) / (2 * h)
        np.testing.assert_allclose(W, [S[2, 1], S[0, 2], S[1, 0]], atol=1e-6 * (1 + np.abs(W).max()))
        np.testing.assert_allclose(W1, (Wp - Wm) / (2 * h), atol=1e-5 * (1 + np.abs(W1).max()))
        assert np.abs(W).max() > 0.1 and np.abs(W1).max() > 0.1  # not a trivial case


def _degenerate_cases():
    p = preset("crazyflie")
    hover = Quadrotor(p).hover_state([0, 0, 1.0])
    free_fall = np.zeros(18)
    free_fall[8] = -p.gravity  # reference accelerating at -g: the desired force is exactly zero
    free_fall[9:15] = 1.0
    sideways = np.zeros(18)
    sideways[6] = 1e6  # desired force along +x, parallel to b1d for yaw 0
    sideways[9] = 3.0
    upside_down = hover.copy()
    upside_down[6:10] = [1.0, 0.0, 0.0, 0.0]
    return p, [(hover, free_fall), (hover, sideways), (upside_down, sideways), (upside_down, free_fall)]


@pytest.mark.parametrize("cls", [SE3Controller, SO3Controller])
def test_degenerate_thrust_direction_and_heading_give_finite_commands(cls):
    p, cases = _degenerate_cases()
    for x, ref in cases:
        out = cls(p).wrench(x, ref)
        assert np.all(np.isfinite(out)), (x, ref, out)


@given(st.lists(st.floats(-1e3, 1e3), min_size=13, max_size=13), st.lists(st.floats(-1e3, 1e3), min_size=18, max_size=18))
def test_any_finite_state_and_reference_give_finite_commands(x, ref):
    x = np.array(x)
    if np.linalg.norm(x[6:10]) < 1e-3:
        x[9] = 1.0
    p = preset("hummingbird")
    for cls in (SE3Controller, SO3Controller):
        assert np.all(np.isfinite(cls(p).wrench(x, np.array(ref))))


def test_default_gains_scale_with_mass_and_inertia():
    a, b = SE3Controller(preset("crazyflie")), SE3Controller(preset("lee2010").without_aerodynamics())
    assert a.k_x / preset("crazyflie").mass == pytest.approx(b.k_x / preset("lee2010").without_aerodynamics().mass)
    assert a.k_R / 1.43e-5 == pytest.approx(b.k_R / 0.0820)


# ---- Lee, Leok & McClamroch (CDC 2010), numerical example -------------------------------------------------
# The paper's frame is z down. With S = diag(1, -1, -1): x_up = S x_down, R_up = S R_down S, b1d_up = S b1d_down.
# Both cases are flown on total thrust and moments with no rotor limits (support.fly_wrench), as in the paper:
# case (ii) starts with negative total thrust (-42.6 N), and in case (i) the yaw moment through the small
# c_tau_f = 8.004e-4 m needs rotor thrusts of both signs, which a rotor-limited allocation cannot give.


def _decay_checks(t, ex, psi, rate, after, floor=1e-5):
    """||e_x|| envelope (max over 1 s windows) decays at least like exp(-rate t) after ``after`` s until it
    reaches ``floor`` (the zero-order hold's discretization error lies below), and Psi drops below 1 and
    stays there."""
    dt = t[1] - t[0]
    win = int(round(1.0 / dt))
    starts = np.arange(int(after / dt), t.size - win, win)
    env = np.array([ex[s:s + win].max() for s in starts])
    keep = np.flatnonzero(env > floor)
    assert keep.size >= 2
    starts, env = starts[keep], env[keep]
    slope = np.polyfit(t[starts], np.log(env), 1)[0]
    assert slope < -rate, slope
    assert np.all(np.diff(env) < 0)
    below = np.flatnonzero(psi < 1.0)
    assert below.size and np.all(psi[below[0]:] < 1.0)
    return slope, t[below[0]]


def test_lee2010_case_i_tracks_the_helix_exponentially():
    p = preset("lee2010").without_aerodynamics()
    ctrl = SE3Controller(p, **LEE)
    t, xs, outs, refs = fly_wrench(p, ctrl, LeeHelix(), Quadrotor(p).hover_state([0, 0, 0]), 10.0, 2e-3)
    ex = np.linalg.norm(xs[:, :3] - refs[:, :3], axis=1)
    assert ex[0] == pytest.approx(0.6)
    # down to the zero-order hold's O(dt) error along the helix (measured 9.6e-4 m at dt = 2 ms, halving with dt)
    slope, _ = _decay_checks(t, ex, outs[:, 4], rate=2.0, after=1.0, floor=5e-3)
    assert slope == pytest.approx(-LEE["k_v"] / (2 * p.mass), rel=0.15)  # the position loop's rate, 2.8 1/s
    assert ex[t > 5.0].max() < 2e-3
    assert outs[-500:, 4].max() < 1e-6


def test_lee2010_case_ii_recovers_from_nearly_upside_down():
    p = preset("lee2010").without_aerodynamics()
    R0 = np.array([[1, 0, 0], [0, -0.9995, -0.0314], [0, 0.0314, -0.9995]])
    U, _, Vt = np.linalg.svd(R0)
    R0 = U @ Vt  # re-orthonormalized
    R0_up = S_DOWN_TO_UP @ R0 @ S_DOWN_TO_UP
    np.testing.assert_allclose(R0_up, R0)  # this R(0) is its own image
    x0 = Quadrotor(p).hover_state([0, 0, 0])
    x0[6:10] = rotmat_to_quat(R0_up)
    t, xs, outs, refs = fly_wrench(p, SE3Controller(p, **LEE), Hover([0, 0, 0]), x0, 12.0, 2e-3)
    ex = np.linalg.norm(xs[:, :3], axis=1)
    assert outs[0, 4] == pytest.approx(1.9995, abs=1e-3)  # Psi(0): nearly 2, 178.2 degrees
    assert outs[0, 0] < 0  # the paper's controller starts with negative thrust
    slope, t_below = _decay_checks(t, ex, outs[:, 4], rate=2.0, after=2.0)
    assert slope == pytest.approx(-LEE["k_v"] / (2 * p.mass), rel=0.15)  # the position loop's rate, 2.8 1/s
    assert t_below < 1.0
    assert ex[-1] < 1e-6
    np.testing.assert_allclose(quat_to_rotmat(xs[-1, 6:10]), np.eye(3), atol=5e-3)  # upright again


def test_the_converted_lee_helix_is_the_library_helix_turned_by_the_conversion():
    """S maps the paper's helix to Helix(amplitude=(0.4, -0.6), rate=-pi): y, z and the heading reversed."""
    from flatpilot.trajectory.primitives import Helix

    t = np.linspace(0.0, 3.0, 301)
    np.testing.assert_allclose(LeeHelix().flat_outputs(t), Helix(amplitude=(0.4, -0.6), rate=-np.pi).flat_outputs(t),
                               atol=1e-12)


@pytest.mark.parametrize("cls", [SE3Controller, SO3Controller])
def test_drag_feed_forward_cancels_the_parasitic_drag_at_the_reference_velocity(cls):
    """With parasitic drag only (no rotor terms, so the rotor speeds do not enter), on the reference
    the thrust is ``(m (a + g e3) - R D(R^T v)) . R e3`` with ``D(u) = -|u| diag(c_D) u`` (closed form)."""
    from flatpilot.trajectory.flatness import flat_state

    c_D = np.array([0.02, 0.03, 0.05])
    p = preset("hummingbird").without_aerodynamics().replace(parasitic_drag=c_D)
    flat = LeeHelix().flat_outputs(np.linspace(0.0, 2.0, 21))
    states = flat_state(flat, p.without_aerodynamics()).states()
    out = cls(p).wrench(states, flat)
    for x, r, f in zip(states, flat, out[:, 0]):
        R = quat_to_rotmat(x[6:10])
        u = R.T @ r[3:6]
        D = R @ (-np.linalg.norm(u) * c_D * u)
        assert f == pytest.approx((p.mass * (r[6:9] + [0, 0, p.gravity]) - D) @ R[:, 2], rel=1e-12)
    assert np.abs(out[:, 0] - cls(p.without_aerodynamics()).wrench(states, flat)[:, 0]).max() > 1e-3


@pytest.mark.parametrize("cls", [SE3Controller, SO3Controller])
def test_on_the_reference_the_wrench_matches_the_trajectory_flatness_map(cls):
    """A second, independent implementation: flatpilot.trajectory.flatness gives state and wrench."""
    from flatpilot.trajectory.flatness import flat_state

    p = preset("hummingbird").without_aerodynamics()
    flat = LeeHelix().flat_outputs(np.linspace(0.0, 2.0, 41))
    fs = flat_state(flat, p)
    out = cls(p).wrench(fs.states(), flat)
    np.testing.assert_allclose(out[:, :4], fs.wrench, rtol=1e-9, atol=1e-10)
    assert out[:, 4].max() < 1e-14


def test_large_attitude_errors_keep_full_attitude_gain_and_the_law_stays_continuous():
    """Upside down (about x or y) Lee 2010's e_R is zero; here the moment is k_R about the rotation axis. Past
    90 degrees |e_R| = 1, continuous across 90 degrees, and below it the paper's sin(theta) n. (Position gains
    negligible, so the desired attitude is at rest and the moment is -k_R e_R alone.)"""
    from scipy.spatial.transform import Rotation

    p = preset("hummingbird")
    ctrl = SE3Controller(p, k_x=1e-12, k_v=1e-12)
    ref = Hover([0, 0, 1.0]).flat_outputs(np.zeros(1))[0]
    x = Quadrotor(p).hover_state([0, 0, 1.0])
    for axis in ("x", "y"):
        for deg, expected in ((180.0, 1.0), (150.0, 1.0), (90.0 + 1e-7, 1.0), (90.0 - 1e-7, 1.0), (60.0, np.sin(np.pi / 3))):
            x[6:10] = Rotation.from_euler(axis, deg, degrees=True).as_quat()
            M = ctrl.wrench(x, ref)[1:4]
            k = "xy".index(axis)
            assert abs(M[k]) == pytest.approx(ctrl.k_R * expected, rel=1e-6), (axis, deg)
            assert np.abs(np.delete(M, k)).max() < 1e-9 * ctrl.k_R
            if deg < 180.0:
                assert np.sign(M[k]) == -1.0  # back the short way

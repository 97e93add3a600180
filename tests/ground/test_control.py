"""Ground-robot controllers: Lyapunov pose laws and flat-output PD tracking."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.control.ground import AicardiPoseController, FlatPDTracker, SiegwartPoseController, wrap_angle
from flatpilot.errors import InvalidInput
from flatpilot.sim.integrate import rk4_step
from flatpilot.trajectory.timed_path import SplinePath, TimedPath, TimeScaling
from flatpilot.vehicles.ground import ExtendedUnicycle, Unicycle

GOAL = np.array([1.0, -2.0, 0.7])


def circle_of_starts(radius=2.0, positions=8, headings=8, shift=0.0):
    """Starts around GOAL; relative headings include facing the goal (0) and straight away (-pi)."""
    around = np.linspace(0.0, 2 * np.pi, positions, endpoint=False)
    offsets = np.linspace(-np.pi, np.pi, headings, endpoint=False) + shift
    phi, off = (a.ravel() for a in np.meshgrid(around, offsets))
    return np.column_stack([GOAL[0] + radius * np.cos(phi), GOAL[1] + radius * np.sin(phi), phi + np.pi + off])


def run_pose_law(law, starts, duration, dt):
    f = lambda x, _: Unicycle().derivative(x, law.command(x, GOAL))  # noqa: E731
    states = [starts]
    for _ in range(int(round(duration / dt))):
        states.append(rk4_step(f, states[-1], None, dt))
    return np.array(states)


def test_aicardi_converges_from_every_start_and_v_never_increases():
    law = AicardiPoseController(k1=1.0, k2=3.0, k3=2.0)
    starts = circle_of_starts()
    assert np.any(np.isclose(np.abs(law.polar(starts, GOAL)[1]), np.pi))      # goal straight behind
    states = run_pose_law(law, starts, duration=20.0, dt=5e-3)
    V = np.array([law.lyapunov(x, GOAL) for x in states])
    roundoff = 1e-12   # once rho ~ 1e-8 m, alpha and delta carry ~1e-8 rad of rounding from ~1 m coordinates
    assert np.all(np.diff(V, axis=0) <= 1e-12 * V[:-1] + roundoff)
    rho, alpha, delta = law.polar(states[-1], GOAL)
    assert rho.max() < 1e-4 and np.abs(alpha).max() < 1e-3 and np.abs(delta).max() < 1e-3
    assert np.abs(wrap_angle(states[-1, :, 2] - GOAL[2])).max() < 2e-3


def test_aicardi_lyapunov_derivative_closed_form():
    """V' = -k1 cos^2(alpha) rho^2 - k2 alpha^2 along the closed loop (chain rule vs formula).

    Away from |alpha| = pi, where the wrapped angle makes V non-differentiable (a maximum in alpha).
    """
    law = AicardiPoseController(k1=0.7, k2=2.0, k3=1.5)
    x = circle_of_starts(1.3, 5, 5, shift=0.1)
    h = 1e-6
    xdot = Unicycle().derivative(x, law.command(x, GOAL))
    numeric = (law.lyapunov(x + h * xdot, GOAL) - law.lyapunov(x - h * xdot, GOAL)) / (2 * h)
    rho, alpha, _ = law.polar(x, GOAL)
    np.testing.assert_allclose(numeric, -0.7 * np.cos(alpha) ** 2 * rho**2 - 2.0 * alpha**2, atol=1e-6)


def test_aicardi_is_safe_at_zero_alpha():
    law = AicardiPoseController()
    u = law.command([[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], goal=[0.0, 0.0, 0.0])
    assert np.all(np.isfinite(u))
    np.testing.assert_array_equal(u, [[1.0, 0.0], [0.0, 0.0]])       # ahead: straight in; at the goal: rest


@pytest.mark.parametrize("law", [AicardiPoseController(), SiegwartPoseController()], ids=type)
def test_goal_on_top_of_start_with_other_heading_is_rejected(law):
    with pytest.raises(InvalidInput, match=r"state\[1\]: on the goal position with heading off by 0.5 rad"):
        law.command([[5.0, 5.0, 0.0], [1.0, 2.0, 0.5]], goal=[1.0, 2.0, 0.0])


@pytest.mark.parametrize("gains, name", [((0.0, 1.0, 1.0), "k1"), ((1.0, -2.0, 1.0), "k2"), ((1.0, 1.0, 0.0), "k3")])
def test_aicardi_names_the_non_positive_gain(gains, name):
    with pytest.raises(InvalidInput, match=f"{name}: must be positive"):
        AicardiPoseController(*gains)


def test_siegwart_converges_without_reversing_from_every_start():
    law = SiegwartPoseController(3.0, 8.0, -1.5)                      # the book's gains
    starts = circle_of_starts()
    states = run_pose_law(law, starts, duration=8.0, dt=4e-3)
    speeds = np.array([law.command(x, GOAL)[:, 0] for x in states[:-1]])
    rho = law.polar(states[-1], GOAL)[0]
    assert rho.max() < 1e-6
    assert np.abs(wrap_angle(states[-1, :, 2] - GOAL[2])).max() < 1e-3
    for run in speeds.T:                                              # one direction of travel per run
        assert len(set(np.sign(run[np.abs(run) > 1e-9]))) == 1


def test_siegwart_drives_backward_to_a_goal_behind():
    law = SiegwartPoseController()
    start = np.array([[GOAL[0] + np.cos(GOAL[2]), GOAL[1] + np.sin(GOAL[2]), GOAL[2]]])   # goal 1 m behind
    states = run_pose_law(law, start, duration=6.0, dt=4e-3)
    speeds = np.array([law.command(x, GOAL)[0, 0] for x in states[:-1]])
    assert np.all(speeds <= 0) and speeds[0] == pytest.approx(-3.0)
    np.testing.assert_allclose(states[-1, 0], GOAL, atol=1e-6)


@pytest.mark.parametrize("gains, match", [
    ((0.0, 8.0, -1.5), r"k_rho: must be positive.*k_rho > 0"),
    ((3.0, 8.0, 0.5), r"k_beta: must be negative.*k_beta < 0"),
    ((3.0, 2.0, -1.5), r"k_alpha: must exceed k_rho.*k_alpha - k_rho > 0"),
    ((3.0, 4.0, -1.5), r"k_alpha \+ 5/3 k_beta - 2/pi k_rho = .* must be positive"),
])
def test_siegwart_conditions_name_the_gain(gains, match):
    with pytest.raises(InvalidInput, match=match):
        SiegwartPoseController(*gains)


def test_siegwart_weak_conditions_alone_on_request():
    law = SiegwartPoseController(3.0, 4.0, -1.5, keep_direction=False)
    assert law.direction_margin() < 0


@settings(max_examples=200, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5))
def test_siegwart_conditions_are_exactly_local_stability(k_rho, k_alpha, k_beta):
    conditions = k_rho > 0 and k_beta < 0 and k_alpha - k_rho > 0
    margin = 1e-6
    if min(abs(k_rho), abs(k_beta), abs(k_alpha - k_rho)) < margin:
        return
    J = _jacobian(k_rho, k_alpha, k_beta)
    assert bool(np.all(np.linalg.eigvals(J).real < 0)) == conditions
    if conditions:
        law = SiegwartPoseController(k_rho, k_alpha, k_beta, keep_direction=False)
        np.testing.assert_allclose(law.linearization(), J, atol=1e-6)
    else:
        with pytest.raises(InvalidInput):
            SiegwartPoseController(k_rho, k_alpha, k_beta, keep_direction=False)


def _jacobian(k_rho, k_alpha, k_beta):
    """Finite-difference Jacobian of the closed loop in (rho, alpha, beta) at the origin.

    rho' = -k_rho rho cos a, a' = k_rho sin a - k_alpha a - k_beta b, b' = -k_rho sin a.
    """
    def f(z):
        rho, a, b = z
        return np.array([-k_rho * rho * np.cos(a), k_rho * np.sin(a) - k_alpha * a - k_beta * b, -k_rho * np.sin(a)])
    h = 1e-7
    return np.column_stack([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(3)])


def tracking_run(tracker, x0, duration, dt, noise=0.0, seed=0):
    path = SplinePath.through([[0.0, 0.0], [3.0, 2.0], [6.0, 0.0], [9.0, 2.0]], start_heading=0.6)
    timed = TimedPath(path, TimeScaling(path.duration, duration, "quintic"))
    rng = np.random.default_rng(seed)
    model = ExtendedUnicycle()
    x = np.append(np.asarray(x0, dtype=float), 0.0)          # time rides along as the last state
    errors = []
    for _ in range(int(round(duration / dt))):
        measured_noise = noise * rng.standard_normal(4)

        def closed_loop(state, _):
            ref = timed.planar_outputs(state[-1:])
            u = tracker.command((state[:4] + measured_noise)[None], *ref)
            return np.append(model.derivative(state[:4], u[0]), 1.0)

        x = rk4_step(closed_loop, x, None, dt)
        errors.append(np.linalg.norm(x[:2] - timed.planar_outputs(x[-1:])[0][0]))
    return np.array(errors)


def test_pd_tracking_removes_an_initial_offset():
    errors = tracking_run(FlatPDTracker(kp=4.0, kd=4.0), [0.5, -0.4, 0.2, 0.0], duration=12.0, dt=0.01)
    assert errors[0] > 0.5
    assert errors[-200:].max() < 1e-3


def test_pd_tracking_is_robust_to_measurement_noise():
    errors = tracking_run(FlatPDTracker(kp=4.0, kd=4.0), [0.3, 0.3, 0.6, 0.0], duration=12.0, dt=0.01,
                          noise=0.01, seed=3)
    assert errors[-600:].max() < 0.05


def test_pd_on_the_reference_applies_the_feed_forward():
    tracker = FlatPDTracker(kp=(1.0, 2.0), kd=(3.0, 4.0))
    u = tracker.command([[0.0, 0.0, np.pi / 2, 2.0]], [[0.0, 0.0]], [[0.0, 2.0]], [[-2.0, 0.5]])
    np.testing.assert_allclose(u, [[0.5, 1.0]])        # a along the heading; w = (x'' normal) / v


@pytest.mark.parametrize("kwargs, match", [({"kp": -1.0}, r"kp \(x\): must be positive"),
                                           ({"kd": (1.0, 0.0)}, r"kd \(y\): must be positive"),
                                           ({"kp": (1.0, 2.0, 3.0)}, "kp: expected a number or a pair"),
                                           ({"min_speed": 0.0}, "min_speed")])
def test_pd_names_the_bad_gain(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        FlatPDTracker(**kwargs)

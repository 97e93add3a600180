"""Closed-loop flight: plan-then-fly, disturbances, batches with per-vehicle gains, bad input."""

import dataclasses

import numpy as np
import pytest

from flatpilot.control import HoverPD, SE3Controller, SO3Controller, check_reference
from flatpilot.errors import InvalidInput
from flatpilot.sim import Disturbances, simulate
from flatpilot.trajectory import min_snap_trajectory
from flatpilot.vehicles import Quadrotor, preset

from control_support import Circle

CF = preset("crazyflie")
#: The rigid body alone, for the tests of the control laws' exactness (the laws do not model drag).
RIGID = CF.without_aerodynamics()
WAYPOINTS = np.array([[0, 0, 1], [1, 0, 1.2], [1, 1, 1.0], [0, 1, 0.8], [0, 0, 1]], dtype=float)
#: Measured SE(3) position error bound with the disturbances of ``_windy`` (max over the flight: 0.068 m).
WIND_BOUND = 0.1


def _plan(speed=0.7):
    lengths = np.linalg.norm(np.diff(WAYPOINTS, axis=0), axis=1)
    return min_snap_trajectory(WAYPOINTS, lengths / speed, yaw=0.0)


def _windy():
    plant = CF  # wind acts through RotorPy's rotor drag
    dist = Disturbances(wind=[1.0, 0.5, 0.0], gust_std=0.5, position_noise=0.002, velocity_noise=0.01,
                        attitude_noise=0.005, rate_noise=0.02, seed=3)
    return Quadrotor(plant), dist


def test_plan_then_fly_min_snap_through_five_waypoints():
    traj = _plan()
    speed = np.linalg.norm(traj.flat_outputs(np.linspace(0, traj.duration, 500))[:, 3:6], axis=1)
    assert 0.8 < speed.mean() < 1.0 and speed.max() < 1.6  # about 1 m/s
    res = simulate(Quadrotor(RIGID), SE3Controller(RIGID), traj, dt=0.002)
    m = res.metrics()
    assert res.status and m["position_rmse"] < 0.01
    assert m["position_rmse"] < 2e-4 and m["max_position_error"] < 3e-4  # measured 6e-5 and 1.1e-4 m
    assert m["saturated_fraction"] == 0.0
    assert np.all(res.rotor_thrusts <= CF.rotor_thrust_max) and np.all(res.rotor_thrusts >= CF.rotor_thrust_min)
    # with RotorPy's rotor drag on, a law whose model leaves it out lags by centimetres at 1 m/s
    # (measured 4.6 cm); with the drag in its model the feed-forward cancels most of it (0.40 cm)
    blind = simulate(Quadrotor(CF), SE3Controller(RIGID), traj, dt=0.002).metrics()
    aware = simulate(Quadrotor(CF), SE3Controller(CF), traj, dt=0.002).metrics()
    assert 10 * m["max_position_error"] < aware["max_position_error"] < 0.01
    assert 0.02 < blind["max_position_error"] < 0.1 and aware["max_position_error"] < blind["max_position_error"] / 5


@pytest.mark.parametrize("cls", [HoverPD, SO3Controller, SE3Controller])
def test_with_wind_gusts_and_noise_every_controller_stays_finite(cls):
    quad, dist = _windy()
    res = simulate(quad, cls(CF), _plan(), dt=0.002, disturbances=dist)
    assert res.status
    assert np.all(np.isfinite(res.states)) and np.all(np.isfinite(res.wrench)) and np.all(np.isfinite(res.psi))
    assert res.metrics()["max_position_error"] < 0.3
    if cls is SE3Controller:
        assert res.metrics()["max_position_error"] < WIND_BOUND


@pytest.mark.parametrize("cls, scale", [(SE3Controller, {"k_x": 1.0, "k_v": 1.0}), (SO3Controller, {"kp_position": 1.0})])
def test_batch_with_per_vehicle_gains_equals_single_runs(cls, scale):
    quad = Quadrotor(CF)
    base = cls(CF)
    ctrls = [dataclasses.replace(base, **{k: getattr(base, k) * f for k in scale}) for f in (0.5, 1.0, 1.7)]
    ref = Circle(r=0.5, w=1.5, h=1.0, yaw_rate=0.3, duration=3.0)
    x0 = np.stack([quad.hover_state([0.5 + 0.1 * i, -0.1 * i, 1.0]) for i in range(3)])
    batch = simulate(quad, ctrls, ref, dt=0.002, initial_state=x0)
    for i, c in enumerate(ctrls):
        one = simulate(quad, c, ref, dt=0.002, initial_state=x0[i])
        np.testing.assert_array_equal(batch.states[:, i], one.states)
        np.testing.assert_array_equal(batch.wrench[:, i], one.wrench)
    assert not np.allclose(batch.states[:, 0], batch.states[:, 2])


def test_compiled_loop_records_what_the_python_entry_point_computes():
    res = simulate(Quadrotor(CF), SE3Controller(CF), Circle(r=0.5, w=1.5, duration=1.0), dt=0.002)
    out = SE3Controller(CF).wrench(res.states[::25], res.references[::25])
    np.testing.assert_allclose(out[:, :4], res.wrench[::25], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(out[:, 4], res.psi[::25], atol=1e-15)


# ---- bad input ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [0.0, -2.0, np.nan, np.inf])
@pytest.mark.parametrize("name", SE3Controller.gain_names)
def test_se3_bad_gain_values_name_the_gain(name, value):
    if name in SE3Controller.zero_allowed and value == 0.0:
        assert SE3Controller(CF, **{name: value}).gains_vector()[-1] == 0.0   # the integral switched off
        return
    with pytest.raises(InvalidInput, match=name):
        SE3Controller(CF, **{name: value})


@pytest.mark.parametrize("cls, name, value", [(SE3Controller, "k_R", [1.0, 2.0, 3.0]), (SO3Controller, "kp_attitude", [1.0, 2.0]),
                                              (SO3Controller, "kd_position", np.ones((3, 3))), (SO3Controller, "kp_position", [1.0, -1.0, 1.0])])
def test_wrong_shaped_or_signed_gains_name_the_gain(cls, name, value):
    with pytest.raises(InvalidInput, match=name):
        cls(CF, **{name: value})


def test_with_gains_vector_checks_the_length():
    with pytest.raises(InvalidInput, match="gains"):
        SE3Controller(CF).with_gains_vector([1.0, 2.0, 3.0])
    assert SE3Controller(CF).with_gains_vector([1.0, 2.0, 3.0, 4.0, 0.5]).k_Omega == 4.0


class _Ref:
    duration = 1.0

    def __init__(self, derivatives):
        self.derivatives = derivatives

    def flat_outputs(self, t):
        return np.zeros((np.size(t), 18))


@pytest.mark.parametrize("cls", [SE3Controller, SO3Controller])
def test_reference_without_jerk_and_snap_is_refused_by_name(cls):
    with pytest.raises(InvalidInput, match=r"needs position derivatives up to snap.*missing jerk, snap"):
        cls(CF).check_reference(_Ref(2))
    with pytest.raises(InvalidInput, match="missing snap"):
        check_reference(cls(CF), _Ref(3))
    cls(CF).check_reference(_Ref(4))
    cls(CF).check_reference(_plan())  # polynomial trajectories provide every derivative


def test_hover_pd_needs_only_acceleration_and_derivatives_must_be_an_integer():
    HoverPD(CF).check_reference(_Ref(2))
    with pytest.raises(InvalidInput, match="missing acceleration"):
        HoverPD(CF).check_reference(_Ref(1))
    check_reference(HoverPD(CF), _Ref(np.int64(2)))
    for bad in (5, -1, 2.0, True):
        with pytest.raises(InvalidInput, match="derivatives"):
            check_reference(HoverPD(CF), _Ref(bad))
    with pytest.raises(InvalidInput, match="flat_outputs"):
        check_reference(HoverPD(CF), object())


@pytest.mark.parametrize("cls", [SO3Controller, SE3Controller])
def test_recovery_from_a_torque_impulse_with_motor_dynamics(cls):
    """Hummingbird with first-order motors (5 ms): a 0.1 s body-torque kick while tracking a circle,
    then Psi and the position error settle again."""
    from flatpilot.sim import Impulse

    p = preset("hummingbird")
    quad = Quadrotor(p.without_aerodynamics(), motor_dynamics=True)
    kick = Disturbances(torque_impulses=(Impulse(start=2.0, duration=0.1, value=(0.05, -0.03, 0.0)),))
    res = simulate(quad, cls(p.without_aerodynamics()), Circle(r=0.5, w=1.0, h=1.0, duration=6.0), dt=0.002, disturbances=kick)
    assert res.status
    t, psi = res.time, res.psi
    err = np.linalg.norm(res.position_error, axis=1)
    assert psi[(t > 2.0) & (t < 2.3)].max() > 100 * psi[(t > 1.5) & (t < 2.0)].max()  # the kick is felt
    assert psi[t > 4.0].max() < 1e-4 and err[t > 5.0].max() < 0.01


@pytest.mark.parametrize("name", ["crazyflie", "hector", "lee2010", "hummingbird", "nanoplus"])
@pytest.mark.parametrize("cls", [SO3Controller, SE3Controller])
def test_default_gains_fly_every_preset(name, cls):
    """Defaults scale with mass and inertia: every preset (rotor limits on) flies the five-waypoint plan,
    to a millimetre on the rigid body and within a centimetre with its rotor drag, which the law's
    feed-forward cancels (measured 0.37-0.75 cm; 3.3-8.8 cm with a model that leaves drag out)."""
    p = preset(name)
    res = simulate(Quadrotor(p.without_aerodynamics()), cls(p.without_aerodynamics()), _plan(), dt=0.002)
    assert res.status and res.metrics()["position_rmse"] < 1e-3 and res.metrics()["saturated_fraction"] == 0.0
    res = simulate(Quadrotor(p), cls(p), _plan(), dt=0.002)
    assert res.status and res.metrics()["max_position_error"] < 0.01 and res.metrics()["saturated_fraction"] == 0.0


def _yaw_rotation(beta):
    c, s = np.cos(beta), np.sin(beta)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@pytest.mark.parametrize("cls", [SO3Controller, SE3Controller])
def test_commands_are_invariant_under_a_turn_of_the_world_about_z(cls):
    """Turning state and reference by beta about z (and the reference yaw by beta) and shifting them leaves
    thrust, body moments and Psi unchanged: no hidden world-frame sign."""
    from flatpilot.geometry import quat_to_rotmat, rotmat_to_quat

    rng = np.random.default_rng(4)
    ctrl = cls(preset("hummingbird"))
    for _ in range(20):
        x = np.r_[rng.normal(size=6), rotmat_to_quat(quat_to_rotmat(rng.normal(size=4))), rng.normal(size=3)]
        ref = rng.normal(size=18)
        beta, shift = rng.uniform(-np.pi, np.pi), rng.normal(size=3)
        Q = _yaw_rotation(beta)
        x2, ref2 = x.copy(), ref.copy()
        x2[0:3], x2[3:6] = Q @ x[0:3] + shift, Q @ x[3:6]
        x2[6:10] = rotmat_to_quat(Q @ quat_to_rotmat(x[6:10]))
        ref2[0:3] = Q @ ref[0:3] + shift
        for k in range(1, 5):
            ref2[3 * k:3 * k + 3] = Q @ ref[3 * k:3 * k + 3]
        ref2[15] += beta
        np.testing.assert_allclose(ctrl.wrench(x2, ref2), ctrl.wrench(x, ref), rtol=1e-9, atol=1e-11)


def test_wrench_batch_with_per_vehicle_gains_and_models_equals_row_by_row():
    from flatpilot.control import wrench_batch
    from flatpilot.sim.disturbances import mismatched_model

    rng = np.random.default_rng(2)
    ctrls = [SE3Controller(mismatched_model(CF, 1 + 0.1 * i), k_x=0.2 + 0.1 * i) for i in range(4)]
    x = np.tile(Quadrotor(CF).hover_state([0, 0, 1.0]), (4, 1))
    x[:, :6] += rng.normal(0, 0.1, (4, 6))
    refs = rng.normal(size=(4, 18))
    out = wrench_batch(ctrls, x, refs)
    for i, c in enumerate(ctrls):
        np.testing.assert_array_equal(out[i], c.wrench(x[i], refs[i]))
    with pytest.raises(InvalidInput, match="one controller class"):
        wrench_batch([ctrls[0], SO3Controller(CF)], x[:2], refs[:2])
    with pytest.raises(InvalidInput, match="states"):
        wrench_batch(ctrls, x[:3], refs)

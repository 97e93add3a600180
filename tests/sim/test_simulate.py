"""Closed-loop simulation: convergence, batches, statuses, disturbances, results, bad input."""

import numpy as np
import pytest

from flatpilot.control import HoverPD
from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.sim import Disturbances, ExitStatus, Hover, Impulse, SimulationResult, simulate
from flatpilot.vehicles import Quadrotor, preset

P = preset("crazyflie")
QUAD = Quadrotor(P)


def test_hover_pd_recovers_from_an_offset_and_holds_exactly():
    x0 = QUAD.hover_state([0.3, -0.2, 0.8], yaw=0.3)
    res = simulate(QUAD, HoverPD(P), Hover([0.0, 0.0, 1.0]), duration=6.0, dt=0.002, initial_state=x0)
    assert res.status is ExitStatus.COMPLETE
    assert np.linalg.norm(res.positions[-1] - [0, 0, 1]) < 1e-4
    assert np.allclose(res.rotor_thrusts[-1], P.hover_thrust, rtol=1e-3)
    m = res.metrics()
    assert m["final_position_error"] < 1e-4 and m["max_position_error"] > 0.35
    assert res.psi[-1] < 1e-8


def test_batch_with_per_vehicle_gains_equals_single_runs():
    rng = np.random.default_rng(0)
    n = 5
    x0 = np.stack([QUAD.hover_state(rng.normal(0, 0.3, 3) + [0, 0, 1]) for _ in range(n)])
    ctrls = [HoverPD(P, kp_position=np.full(3, kp)) for kp in np.linspace(4, 10, n)]
    ref = Hover([0.0, 0.0, 1.0])
    dist = Disturbances(wind=[1.0, 0, 0], gust_std=0.3, position_noise=1e-3, seed=4)
    batch = simulate(QUAD, ctrls, ref, duration=1.0, initial_state=x0, disturbances=dist)
    assert all(s is ExitStatus.COMPLETE for s in batch.status)
    # each vehicle of a disturbed batch draws its own gusts and noise; compare undisturbed runs
    quiet = simulate(QUAD, ctrls, ref, duration=1.0, initial_state=x0)
    for i in range(n):
        one = simulate(QUAD, ctrls[i], ref, duration=1.0, initial_state=x0[i])
        assert np.array_equal(one.states, quiet.states[:, i])
        assert np.array_equal(one.rotor_thrusts, quiet.rotor_thrusts[:, i])
    assert batch.states.shape == (501, n, 13)


def test_same_seed_same_flight_other_seed_other_flight():
    ref = Hover([0.0, 0.0, 1.0])
    kw = dict(wind=[2.0, 0.0, 0.0], gust_std=1.0, attitude_noise=0.01, rate_noise=0.05)
    a = simulate(QUAD, HoverPD(P), ref, duration=1.0, disturbances=Disturbances(seed=1, **kw))
    b = simulate(QUAD, HoverPD(P), ref, duration=1.0, disturbances=Disturbances(seed=1, **kw))
    c = simulate(QUAD, HoverPD(P), ref, duration=1.0, disturbances=Disturbances(seed=2, **kw))
    assert np.array_equal(a.states, b.states)
    assert not np.array_equal(a.states, c.states)
    assert a.status is ExitStatus.COMPLETE and np.all(np.isfinite(a.states))


def test_force_impulse_pushes_the_vehicle_and_it_comes_back():
    push = Disturbances(force_impulses=(Impulse(0.5, 0.1, (0.1, 0.0, 0.0)),))
    res = simulate(QUAD, HoverPD(P), Hover([0.0, 0.0, 1.0]), duration=5.0, disturbances=push)
    x = res.positions[:, 0]
    assert x[res.time < 0.5].max() < 1e-12 and x.max() > 0.01 and abs(x[-1]) < 1e-3


def test_divergence_and_nonfinite_commands_stop_with_a_status_and_no_nan():
    x0 = QUAD.hover_state([0.0, 0.0, 1.0])
    x0[10:13] = [2e4, 0.0, 0.0]
    res = simulate(QUAD, HoverPD(P), Hover([0.0, 0.0, 1.0]), duration=1.0, initial_state=x0)
    assert res.status is ExitStatus.DIVERGED and res.metrics()["end_time"] == 0.0
    assert np.all(np.isfinite(res.states))

    class FarAway:
        duration = 1.0

        def flat_outputs(self, t):
            out = np.zeros((len(t), 18))
            out[:, 0] = np.where(t > 0.5, 1e308, 0.0)
            return out

    res = simulate(QUAD, HoverPD(P), FarAway(), dt=0.01, track_limit=None)  # the command, not the guard
    assert res.status is ExitStatus.NONFINITE_COMMAND and np.isclose(res.end_time[0], 0.51)
    assert np.all(np.isfinite(res.states)) and np.all(np.isfinite(res.rotor_thrusts))


def test_motor_dynamics_closed_loop_holds_hover():
    quad = Quadrotor(P, motor_dynamics=True)
    x0 = quad.hover_state([0.1, 0.0, 1.0])
    res = simulate(quad, HoverPD(P), Hover([0.0, 0.0, 1.0]), duration=6.0, initial_state=x0)
    assert res.status is ExitStatus.COMPLETE and res.states.shape[1] == 17
    assert np.linalg.norm(res.positions[-1] - [0, 0, 1]) < 1e-3


def test_save_load_round_trip(tmp_path):
    res = simulate(QUAD, HoverPD(P), Hover([0.0, 0.0, 1.0]), duration=0.5, record_every=5)
    assert res.states.shape == (51, 13)
    back = SimulationResult.load(res.save(tmp_path / "flight.npz"))
    assert np.array_equal(back.states, res.states) and back.status is res.status and back.single
    (tmp_path / "junk.npz").write_bytes(b"not a result")
    with pytest.raises(FileFormatError, match="junk.npz"):
        SimulationResult.load(tmp_path / "junk.npz")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(dt=0.0), "dt"),
        (dict(dt=-1e-3), "dt"),
        (dict(duration=None), "duration"),
        (dict(initial_state=np.zeros(12)), "initial_state"),
        (dict(initial_state=np.zeros(13)), "quaternion"),
        (dict(record_every=0), "record_every"),
    ],
)
def test_bad_input_is_named(kwargs, message):
    args = dict(duration=1.0, dt=0.002)
    args.update(kwargs)
    with pytest.raises(InvalidInput, match=message):
        simulate(QUAD, HoverPD(P), Hover([0.0, 0.0, 1.0]), **args)


def test_mismatched_batch_sizes_are_named():
    with pytest.raises(InvalidInput, match="controller: has 2 entries; expected 1 or 3"):
        simulate(QUAD, [HoverPD(P)] * 2, [Hover([0, 0, 1.0])] * 3, duration=1.0)
    with pytest.raises(InvalidInput, match="kp_position"):
        HoverPD(P, kp_position=[1.0, -1.0, 1.0])


def test_a_shared_reference_is_evaluated_once_and_flown_by_all():
    calls = []

    class Counting:
        duration = 0.5

        def flat_outputs(self, t):
            calls.append(len(t))
            out = np.zeros((len(t), 18))
            out[:, 2] = 1.0
            return out

    ref = Counting()
    res = simulate(QUAD, HoverPD(P), [ref] * 6, dt=0.01)
    assert calls == [51] and res.refs.shape == (1, 51, 18) and np.array_equal(res.ref_index, np.zeros(6))
    assert res.references.shape == (51, 6, 18)


def test_a_reference_without_the_derivatives_a_controller_needs_is_refused():
    from flatpilot.control import SE3Controller

    class Waypoints:
        duration = 1.0
        derivatives = 2  # position, velocity, acceleration only

        def flat_outputs(self, t):
            return np.zeros((len(t), 18))

    with pytest.raises(InvalidInput, match=r"SE3Controller needs .* up to snap.*missing jerk, snap"):
        simulate(QUAD, SE3Controller(P), Waypoints())
    assert simulate(QUAD, HoverPD(P), Waypoints(), dt=0.01).status is ExitStatus.COMPLETE

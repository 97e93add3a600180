"""Costs against independent computations, and finite for crashed, lost and saturated flights."""

import numpy as np
import pytest

from flatpilot.control import HoverPD
from flatpilot.sim import Hover, simulate
from flatpilot.tuning.costs import CostModel, attitude_rmse, flight_costs, tracking_rmse
from flatpilot.tuning.flights import TuningFlight, attitude_step, tracking_set
from flatpilot.vehicles import Quadrotor, preset

P = preset("crazyflie")


def test_tracking_rmse_equals_the_simulators_metric_over_the_whole_flight():
    flights = tracking_set(3, seed=1, flight_time=1.5)
    res = simulate(Quadrotor(P), [HoverPD(P)] * 3, [f.reference for f in flights], duration=1.5, dt=0.01)
    np.testing.assert_allclose(tracking_rmse(res, np.full(3, 1.5)), res.metrics()["position_rmse"], rtol=1e-12)


def test_tracking_rmse_window_counts_only_the_early_rows():
    res = simulate(Quadrotor(P), HoverPD(P), Hover([0.0, 0.0, 1.0]), duration=1.0, dt=0.01,
                   initial_state=Quadrotor(P).hover_state([0.0, 0.0, 1.0]))
    res.states_batch[51:, 0, 0] += 3.0        # a jump after t = 0.5 s must not count
    assert tracking_rmse(res, [0.5])[0] < 1e-12


def test_attitude_rmse_starts_at_the_step_angle_and_is_zero_for_level_hover():
    step = attitude_step(0.3, axis=(1.0, 0.0, 0.0), duration=0.01)
    res = simulate(Quadrotor(P), [HoverPD(P)] * 2, Hover([0.0, 0.0, 1.0]), duration=0.01, dt=0.01,
                   initial_state=np.stack([step.initial_state, Quadrotor(P).hover_state([0.0, 0.0, 1.0])]))
    rms = attitude_rmse(res, [1e-6, 1e-6])                 # only the row at t = 0
    np.testing.assert_allclose(rms, [0.3, 0.0], atol=1e-12)


def test_attitude_rmse_measures_against_the_reference_heading():
    yawed = Quadrotor(P).hover_state([0.0, 0.0, 1.0], yaw=1.0)
    res = simulate(Quadrotor(P), HoverPD(P), Hover([0.0, 0.0, 1.0], yaw=1.0), duration=0.1, dt=0.01,
                   initial_state=yawed)
    assert attitude_rmse(res, [0.1])[0] < 1e-9


def test_crash_costs_are_finite_above_every_finished_flight_and_worse_when_earlier():
    """Soft gains stray slowly, wild ones fast, a vehicle launched out of the finite range diverges at once."""
    flight = tracking_set(1, seed=0, flight_time=3.0)
    quad = Quadrotor(P)
    x0 = np.stack([quad.hover_state([0.0, 0.0, 1.0])] * 4)
    x0[3, 2], x0[3, 5] = -1e6 + 50.0, -9e3       # leaves the finite range |p| <= 1e6 m in one step
    ctrls = [HoverPD(P), HoverPD(P, kp_position=0.01, kd_position=0.01),
             HoverPD(P, kp_attitude=1e6, kd_attitude=1e-3), HoverPD(P)]
    res = simulate(quad, ctrls, [flight[0].reference] * 4, duration=3.0, dt=0.01, initial_state=x0,
                   check_step=False, floor=None, track_limit=None)   # the wild gains are the point
    costs = flight_costs(res, flight, CostModel(crash_cost=100.0, lost_distance=1.0))[:, 0]
    assert list(res.status_codes) == [0, 0, 0, 2]
    assert np.all(np.isfinite(costs))
    assert costs[0] < 1.0
    assert 100.0 < costs[1] < costs[2] < costs[3] <= 200.0


def test_saturation_is_penalized_and_the_cost_capped():
    flight = [TuningFlight("hover", Hover([0.0, 0.0, 1.0]), 1.0)]
    res = simulate(Quadrotor(P), HoverPD(P), Hover([0.0, 0.0, 1.0]), duration=1.0, dt=0.01)
    res.saturated_fraction[:] = 0.5
    assert flight_costs(res, flight, CostModel(saturation_weight=0.2))[0, 0] == pytest.approx(0.1, abs=1e-9)
    assert flight_costs(res, flight, CostModel(saturation_weight=1e4, crash_cost=7.0))[0, 0] == 7.0


@pytest.mark.parametrize("field", ["attitude_weight", "saturation_weight", "crash_cost", "lost_distance"])
def test_negative_weights_rejected(field):
    with pytest.raises(ValueError, match=field):
        CostModel(**{field: -1.0})

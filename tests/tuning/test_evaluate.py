"""The swarm times the scenario set as one batched simulation, independent of how it is split."""

import numpy as np
import pytest

import flatpilot.tuning.evaluate as evaluate_module
from flatpilot.control import SE3Controller
from flatpilot.sim import simulate
from flatpilot.errors import InvalidInput
from flatpilot.tuning.costs import flight_costs
from flatpilot.tuning.evaluate import SwarmEvaluator
from flatpilot.tuning.flights import scenario_set
from flatpilot.vehicles import preset

P = preset("crazyflie")


def _evaluator():
    return SwarmEvaluator(SE3Controller(P), scenario_set("mixed", 2, seed=3, flight_time=1.5), dt=0.01)


def _swarm(n, seed=0):
    g = SE3Controller(P).gains_vector()
    return g * np.exp(np.random.default_rng(seed).uniform(-1.0, 1.0, (n, g.size)))


def test_one_simulate_call_for_the_whole_swarm(monkeypatch):
    calls = []

    def counting(*args, **kwargs):
        calls.append(len(args[2]))
        return simulate(*args, **kwargs)

    monkeypatch.setattr(evaluate_module, "simulate", counting)
    costs = _evaluator()(_swarm(5))
    assert calls == [5 * 3] and costs.shape == (5,)


def test_chunks_cost_the_same_bits_as_the_whole_swarm():
    ev, gains = _evaluator(), _swarm(7)
    whole = ev(gains)
    parts = np.concatenate([ev(gains[:2]), ev(gains[2:3]), ev(gains[3:])])
    np.testing.assert_array_equal(whole, parts)


def test_each_particle_flies_each_scenario_with_its_own_gains():
    ev, gains = _evaluator(), _swarm(3)
    flights = ev.flight_costs(gains)
    alone = np.stack([ev.flight_costs(g[None])[0] for g in gains])
    np.testing.assert_array_equal(flights, alone)
    assert flights.shape == (3, 3) and np.all(np.isfinite(flights))


def test_gain_rows_fly_the_same_bits_as_one_controller_per_particle():
    """The swarm is flown with one gains row per vehicle; a controller object each gives the same costs."""
    ev, gains = _evaluator(), _swarm(4, seed=5)
    S = len(ev.scenarios)
    controllers = [ev.template.with_gains_vector(row) for row in gains for _ in range(S)]
    hover = np.stack([s.initial_state if s.initial_state is not None else ev._start(s) for s in ev.scenarios])
    by_objects = simulate(ev.vehicle, controllers, [s.reference for s in ev.scenarios] * len(gains),
                          duration=ev.flight_time, dt=ev.dt, initial_state=np.tile(hover, (len(gains), 1)),
                          record_every=ev.record_every, check_step=False)
    np.testing.assert_array_equal(ev.flight_costs(gains), flight_costs(by_objects, ev.scenarios, ev.costs))


@pytest.mark.parametrize("column, value, name", [(0, -1.0, "k_x"), (3, 0.0, "k_Omega"), (4, -0.1, "k_i")])
def test_a_bad_gain_row_is_refused_naming_the_gain(column, value, name):
    gains = _swarm(3)
    gains[1, column] = value
    with pytest.raises(InvalidInput, match=name):
        _evaluator()(gains)


def test_zero_integral_gain_rows_are_flown():
    gains = _swarm(2)
    gains[:, 4] = 0.0
    assert np.all(np.isfinite(_evaluator()(gains)))

"""The swarm times the scenario set as one batched simulation, independent of how it is split."""

import numpy as np

import flatpilot.tuning.evaluate as evaluate_module
from flatpilot.control import SE3Controller
from flatpilot.sim import simulate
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
        calls.append(len(args[1]))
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

"""Tuning sets: reproducible from a seed, disjoint from the held-out flights, and trajectory files."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.trajectory import min_snap_trajectory, trapezoidal_durations
from flatpilot.tuning.flights import attitude_step, held_out_set, scenario_set, tracking_set


def _parameters(flights):
    return [flight.reference.flat_outputs(np.linspace(0.0, 2.0, 5)) for flight in flights]


def test_same_seed_same_flights_other_seed_other_flights():
    a, b, c = tracking_set(4, 7, 2.0), tracking_set(4, 7, 2.0), tracking_set(4, 8, 2.0)
    for x, y in zip(_parameters(a), _parameters(b)):
        np.testing.assert_array_equal(x, y)
    assert not np.allclose(_parameters(a)[0], _parameters(c)[0])


def test_held_out_flights_differ_from_the_tuning_flights():
    for x, y in zip(_parameters(tracking_set(4, 0, 2.0)), _parameters(held_out_set(4, 0, 2.0))):
        assert not np.allclose(x, y)


def test_every_flight_starts_at_one_metre_with_a_small_offset():
    for flight in tracking_set(8, 2, 3.0) + held_out_set(8, 2, 3.0):
        np.testing.assert_allclose(flight.reference.flat_outputs(np.zeros(1))[0, :3], [0.0, 0.0, 1.0], atol=1e-12)
        off = flight.start_offset
        np.testing.assert_allclose([np.linalg.norm(off[0:3]), np.linalg.norm(off[3:6]), 2 * np.linalg.norm(off[6:8])],
                                   [0.1, 0.1, 0.1], rtol=1e-12)


def test_tuning_flights_come_from_the_harder_half():
    radii = [f.reference.radius for seed in range(20) for f in tracking_set(1, seed, 1.0)]
    assert min(radii) >= 1.0 and max(radii) <= 1.5


def test_attitude_set_tilts_about_four_axes():
    steps = scenario_set("attitude", 1, 0, 3.0)
    assert [s.kind for s in steps] == ["attitude"] * 4
    angles = [2 * np.arccos(s.initial_state[9]) for s in steps]
    np.testing.assert_allclose(angles, 0.5, rtol=1e-12)


def test_trajectory_file_becomes_a_tuning_set(tmp_path):
    w = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.2], [1.0, 1.0, 1.0]])
    path = tmp_path / "path.json"
    min_snap_trajectory(w, trapezoidal_durations(w, v_max=1.0, a_max=1.0)).save(path)
    flights = scenario_set(str(path), 4, 0, 3.0)
    assert [f.name for f in flights] == ["path", "attitude-step"]
    np.testing.assert_allclose(flights[0].reference.flat_outputs(np.zeros(1))[0, :3], w[0], atol=1e-9)


@pytest.mark.parametrize("call, message", [
    (lambda: scenario_set("nowhere", 1, 0, 1.0), "scenario"),
    (lambda: tracking_set(0, 0, 1.0), "count"),
    (lambda: tracking_set(1, -1, 1.0), "seed"),
    (lambda: tracking_set(1, 0, 0.0), "flight_time"),
    (lambda: tracking_set(1, 0, 1.0, hardness=1.0), "hardness"),
    (lambda: attitude_step(axis=(0.0, 0.0, 0.0)), "axis"),
])
def test_bad_sets_named(call, message):
    with pytest.raises(InvalidInput, match=message):
        call()

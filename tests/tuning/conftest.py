"""Small, fast tuning problems shared by the tuning tests (100-200 Hz, flights of 1.5-3 s)."""

import pytest

from flatpilot.tuning import TuningProblem


@pytest.fixture
def small_problem():
    """6 particles x 3 iterations x (2 flights + an attitude step) of 1.5 s at 100 Hz."""
    return TuningProblem(controller="pd", particles=6, iterations=3, scenario_count=2, flight_time=1.5, dt=0.01,
                         record_every=1, validation_count=2, seed=4)

"""Bad input raises a flatpilot error that names the argument, before any work."""

import numpy as np
import pytest

from flatpilot.errors import FlatpilotError, InvalidInput
from flatpilot.trajectory import (
    Circle,
    Line,
    PiecewisePolynomial,
    Trajectory,
    flat_state,
    min_derivative,
    min_derivative_segment,
    min_snap_trajectory,
    optimize_durations,
)
from flatpilot.vehicles import preset

W3 = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0]]


@pytest.mark.parametrize("kwargs,name", [
    (dict(waypoints=[[0.0, 0, 0]], durations=[]), "waypoints"),
    (dict(waypoints=[1.0], durations=[]), "waypoints"),
    (dict(waypoints=W3, durations=[1.0, 0.0]), "durations"),
    (dict(waypoints=W3, durations=[1.0, -2.0]), "durations"),
    (dict(waypoints=W3, durations=[1.0]), "durations"),
    (dict(waypoints=W3, times=[0.0, 1.0, 1.0]), "times"),
    (dict(waypoints=W3, times=[0.0, 2.0, 1.0]), "times"),
    (dict(waypoints=W3, times=[0.0, 1.0]), "times"),
    (dict(waypoints=W3, durations=[1.0, 1.0], times=[0, 1, 2]), "durations, times"),
    (dict(waypoints=W3), "durations, times"),
    (dict(waypoints=[[0.0, 0], [1, np.nan]], durations=[1.0]), "waypoints"),
    (dict(waypoints=W3, durations=[1.0, np.inf]), "durations"),
    (dict(waypoints=W3, durations=[1.0, 1.0], order=0), "order"),
    (dict(waypoints=W3, durations=[1.0, 1.0], order=2.5), "order"),
    (dict(waypoints=W3, durations=[1.0, 1.0], order=99), "order"),
    (dict(waypoints=W3, durations=[1.0, 1.0], start="moving"), "start"),
    (dict(waypoints=W3, durations=[1.0, 1.0], start=np.zeros((1, 2))), "start"),
    (dict(waypoints=W3, durations=[1.0, 1.0], end=np.zeros((4, 3))), "end"),
    (dict(waypoints=W3, durations=[1.0, 1.0], fixed={(1, 4): [0, 0, 0]}), "fixed"),
    (dict(waypoints=W3, durations=[1.0, 1.0], fixed={(1, 0): [0, 0, 0]}), "fixed"),
    (dict(waypoints=W3, durations=[1.0, 1.0], fixed={(5, 1): [0, 0, 0]}), "fixed"),
    (dict(waypoints=W3, durations=[1.0, 1.0], fixed={(1, 1): [0, 0]}), "fixed"),
    (dict(waypoints=W3, durations=[1.0, 1.0], fixed={(0, 1): [1, 0, 0]}), "fixed"),   # contradicts rest start
    (dict(waypoints=W3, durations=[1.0, 1.0], start=[[1.0, 0, 0]], fixed={(0, 1): [2, 0, 0]}), "fixed"),
    (dict(waypoints=W3, durations=[1.0, 1.0], fixed=[1, 2]), "fixed"),
    (dict(waypoints=[0.0, 1.0], durations=[1.0], start="free", end="free"), "start, end"),
])
def test_min_derivative_rejects(kwargs, name):
    with pytest.raises(InvalidInput) as err:
        min_derivative(**kwargs)
    assert str(err.value).startswith(name) or name in str(err.value).split(":")[0]


def test_consistent_fixed_derivative_is_accepted():
    pp = min_derivative(W3, [1.0, 1.0], fixed={(0, 1): [0, 0, 0], (-1, 2): [0.0, 0, 0]})
    assert pp.n_segments == 2


def test_other_entry_points_validate():
    with pytest.raises(InvalidInput, match="^waypoints"):
        min_snap_trajectory([[0.0, 0], [1, 1]], [1.0])
    with pytest.raises(InvalidInput, match="^yaw"):
        min_snap_trajectory(W3, [1.0, 1.0], yaw=[0.0, 1.0])
    with pytest.raises(InvalidInput, match="^yaw"):
        min_snap_trajectory(W3, [1.0, 1.0], yaw="spin")
    with pytest.raises(InvalidInput, match="^end"):
        min_derivative_segment([[0.0, 0]], [[1.0]], 1.0)
    with pytest.raises(InvalidInput, match="^duration"):
        min_derivative_segment([[0.0]], [[1.0]], 0.0)
    with pytest.raises(InvalidInput, match="^time_weight"):
        optimize_durations(W3, [1.0, 1.0], time_weight=-1.0)
    with pytest.raises(InvalidInput, match="^flat"):
        flat_state(np.zeros((3, 17)), preset("hector"))
    with pytest.raises(InvalidInput, match="^position"):
        Trajectory(PiecewisePolynomial([1.0], np.zeros((1, 8, 2))))
    with pytest.raises(InvalidInput, match="^duration"):
        Line([0, 0, 0], [1, 1, 1], 0.0)
    with pytest.raises(InvalidInput, match="^period"):
        Circle([0, 0, 0], 1.0, 0.0)
    with pytest.raises(InvalidInput, match="^t"):
        Line([0, 0, 0], [1, 1, 1], 1.0).flat_outputs(np.zeros((2, 2)))
    with pytest.raises(InvalidInput, match="^t"):
        min_snap_trajectory(W3, [1.0, 1.0]).flat_outputs([0.0, np.nan])


def test_errors_are_value_errors_and_flatpilot_errors():
    with pytest.raises(ValueError):
        min_derivative([[0.0]], [])
    with pytest.raises(FlatpilotError):
        min_derivative([[0.0]], [])

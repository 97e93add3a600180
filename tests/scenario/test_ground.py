"""The ground-robot scenario: warehouse map, C-space search, tracking, parking, report."""

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from flatpilot.cli import main
from flatpilot.errors import InvalidInput
from flatpilot.scenario import builtin_scenario, parse_scenario
from flatpilot.scenario.pipeline import fly
from flatpilot.viz.scene import occupancy_rectangles


@given(arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12))))
def test_rectangles_cover_exactly_the_occupied_cells_once(occupied):
    count = np.zeros(occupied.shape, int)
    for i0, i1, j0, j1 in occupancy_rectangles(occupied):
        count[i0:i1, j0:j1] += 1
    assert np.array_equal(count, occupied.astype(int))


def test_warehouse_parks_in_the_bay_and_writes_a_report(tmp_path, capsys):
    out = tmp_path / "wh"
    assert main(["fly", "warehouse", "--animation", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "SUCCESS"
    assert summary["metrics"]["goal_error"] < 0.01 and summary["metrics"]["heading_error"] < 0.02
    assert summary["metrics"]["min_clearance"] > 0
    flight = np.loadtxt(out / "flight.csv", delimiter=",", skiprows=1)
    assert np.allclose(flight[-1, 1:3], [15.2, 6.5], atol=0.01)
    for name in ("index.html", "world.png", "tracking.png", "flight.gif"):
        assert (out / name).stat().st_size > 0


def test_ground_goal_in_a_shelf_is_bad_input():
    s = builtin_scenario("warehouse")
    import dataclasses

    s = s.replace(mission=dataclasses.replace(s.mission, goal=(2.8, 2.0, 0.0)))
    with pytest.raises(InvalidInput, match=r"mission.goal: \[2.8, 2.0, 0.0\] is inside an obstacle"):
        fly(s)


def test_ground_robot_on_a_3d_world_is_refused():
    s = parse_scenario('robot = "unicycle"\n[world]\nbuiltin = "rubble"\n[mission]\nstart = [1, 1, 0]\ngoal = [2, 2, 0]\n')
    with pytest.raises(InvalidInput, match="world.builtin: a ground robot needs a 2-D map"):
        fly(s)

"""``robot = "car"``: a kinematic car planned on a map and flown closed loop with its steering limit."""

import numpy as np
import pytest

from flatpilot.cli import main
from flatpilot.scenario import builtin_scenario, parse_scenario
from flatpilot.scenario.pipeline import fly


def test_warehouse_car_arrives_in_the_bay_within_its_steering_limit():
    scenario = builtin_scenario("warehouse-car")
    report = fly(scenario)
    assert report.status, report.message
    result = report.result
    assert np.abs(result.inputs[:, 1]).max() <= scenario.vehicle.max_steer + 1e-12
    assert report.metrics["min_clearance"] >= 0.0
    assert report.metrics["goal_error"] <= scenario.mission.landing_tolerance
    assert not result.parking.any()                      # a car cannot turn in place: no parking phase


@pytest.mark.parametrize("line, key", [("max_steer = 2.0", "max_steer"), ("wheelbase = -0.4", "wheelbase"),
                                       ("max_steer = 0", "max_steer")])
def test_bad_car_vehicles_exit_2(tmp_path, capsys, line, key):
    text = (f'robot = "car"\n[world]\nbuiltin = "warehouse"\n[vehicle]\n{line}\n'
            '[mission]\nstart = [1.0, 5.0, 0.0]\ngoal = [4.0, 5.0, 0.0]\n')
    with pytest.raises(Exception, match=key):
        parse_scenario(text, "car.toml")
    path = tmp_path / "car.toml"
    path.write_text(text)
    assert main(["fly", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()

"""The [estimation] table: parsing, bad input naming the key, and rubble flown on the MEKF."""

import pytest

from flatpilot.errors import InvalidInput
from flatpilot.scenario import parse_scenario

QUAD = "[mission]\nstart = [1.0, 1.0, 1.0]\ngoal = [2.0, 2.0, 1.0]\n"
GROUND = 'robot = "unicycle"\n[mission]\nstart = [1.0, 5.0, 0.0]\ngoal = [15.2, 6.5, 0.0]\n'


def test_estimation_table_parses_with_defaults_for_what_is_left_out():
    s = parse_scenario(QUAD + '[estimation]\nfilter = "ekf"\nposition_rate = 50\n')
    assert s.estimation.filter == "ekf" and s.estimation.position_rate == 50.0
    assert s.estimation.heading_noise is None
    assert parse_scenario(QUAD).estimation.filter == "none"
    g = parse_scenario(GROUND + '[estimation]\nfilter = "ukf"\nlandmarks = [[2, 3], [5, 5]]\n')
    assert g.estimation.landmarks == ((2.0, 3.0), (5.0, 5.0))


@pytest.mark.parametrize("text, message", [
    (QUAD + '[estimation]\nfilter = "ukf"\n', r"\[estimation\] filter: 'ukf' is not a filter for a quadrotor"),
    (GROUND + '[estimation]\nfilter = "complementary"\n', r"\[estimation\] filter: 'complementary' is not a filter for a unicycle"),
    (QUAD + '[estimation]\nfilter = "kalman"\n', r"\[estimation\] filter: expected one of"),
    (QUAD + '[estimation]\nposition_noise = -0.1\n', r"\[estimation\] position_noise"),
    (QUAD + '[estimation]\nposition_rate = 0\n', r"\[estimation\] position_rate"),
    (QUAD + '[estimation]\nheading_rate = 1000\n', r"\[estimation\] heading_rate: 1000 Hz is above the loop rate 500 Hz"),
    (QUAD + '[estimation]\nposition_dropout = 1.0\n', r"\[estimation\] position_dropout"),
    (QUAD + '[estimation]\nodometry_noise = [0.1]\n', r"\[estimation\] odometry_noise"),
    (QUAD + '[estimation]\nspeed = 1\n', r"\[estimation\] unknown key 'speed'"),
])
def test_bad_estimation_input_names_the_key(text, message):
    with pytest.raises(InvalidInput, match=message):
        parse_scenario(text, source="x.toml")


def test_rubble_on_the_mekf_lands_within_5_cm(rubble_ekf):
    """The built-in rubble-ekf: default sensors, the controller on the MEKF's estimate."""
    report, _ = rubble_ekf
    assert report.status, report.message
    m = report.metrics
    assert m["goal_error"] < 0.05
    # tracking: the crazyflie's rotor drag, which the SE(3) law does not model, costs ~8 cm RMSE on
    # rubble with or without the filter (the plain rubble flight: 8.7 cm); the estimate itself is mm-accurate
    assert m["estimation_rmse"] < 0.01 and m["tracking_rmse"] < 0.1
    assert 5.0 < m["nees_mean"] < 30.0
    assert report.estimation.estimates.shape[-1] == 16 and report.estimation.sigmas.shape[-1] == 15

"""Ground robots flying on their EKF/UKF estimate: missions succeed, the estimate is consistent."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.estimation.ground import GroundEstimator
from flatpilot.estimation.sensors import Odometry, PositionFix, RangeBearing
from flatpilot.scenario.ground_mission import fly_ground_mission
from flatpilot.world import OccupancyGrid

BEACONS = np.array([[0.5, 3.5], [3.5, 3.5], [2.0, 0.2], [3.8, 0.5]])


def _wall_map():
    occupied = np.zeros((40, 40), bool)
    occupied[18:22, :25] = True
    return OccupancyGrid(occupied, resolution=0.1)


@pytest.mark.parametrize("kind", ["ekf", "ukf"])
def test_mission_on_the_estimate_parks_within_tolerance(kind):
    est = GroundEstimator(kind, [0.5, 0.5, 0.0], odometry=Odometry(0.02, 0.02, 0.02),
                          gps=PositionFix(rate=5.0, noise=0.1), landmarks=BEACONS,
                          range_bearing=RangeBearing(0.02, 0.01, 6.0, 10.0), seed=3)
    result = fly_ground_mission(_wall_map(), [0.5, 0.5, 0.0], [3.5, 0.5, -np.pi / 2], footprint_radius=0.15,
                                estimator=est, position_tol=0.02, heading_tol=0.05)
    assert result.status.name == "COMPLETE"
    assert result.position_error < 0.05
    assert est.estimation_rmse() < 0.03
    assert 0.5 < np.mean(est.nees()) < 9.0           # 3 dof; a consistent filter averages about 3
    # the controller read the estimate, not the truth: the estimate differs from the truth
    assert np.abs(est.errors()[1:, :2]).max() > 1e-3


def test_noise_free_sensors_give_an_exact_estimate_in_the_loop():
    est = GroundEstimator("ekf", [0.5, 0.5, 0.0], odometry=Odometry(0.0, 0.0, 0.0),
                          gps=PositionFix(rate=20.0, noise=0.0), landmarks=BEACONS,
                          range_bearing=RangeBearing(0.0, 0.0, 6.0, 10.0), seed=3)
    fly_ground_mission(_wall_map(), [0.5, 0.5, 0.0], [3.5, 0.5, -np.pi / 2], footprint_radius=0.15,
                       estimator=est, position_tol=0.01, heading_tol=0.05)
    e = np.abs(est.errors())
    assert e[0].max() > 1e-2          # the initial estimate is off
    assert e[-100:].max() < 1e-3      # and converges (Euler prediction vs the RK4 truth bounds it)


def test_wrong_robot_and_missing_sensors_are_refused():
    with pytest.raises(InvalidInput, match="estimation.filter: 'mekf' is not a ground-robot filter"):
        GroundEstimator("mekf", [0, 0, 0])
    with pytest.raises(InvalidInput, match="GPS fixes or landmarks"):
        GroundEstimator("ekf", [0, 0, 0], gps=None)
    est = GroundEstimator("ekf", [0, 0, 0], gps=PositionFix(rate=200.0))
    with pytest.raises(InvalidInput, match="position.rate: 200.0 Hz is above the loop rate 100 Hz"):
        est.estimate([0, 0, 0], [0, 0], 0.01)


def test_warehouse_on_the_ekf_succeeds(warehouse_ekf):
    report, _ = warehouse_ekf
    assert report.status, report.message
    assert report.metrics["goal_error"] < 0.05
    assert report.metrics["estimation_rmse"] < 0.02 and report.metrics["tracking_rmse"] < 0.05

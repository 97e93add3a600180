"""Sensors and filters from a scenario's ``[estimation]`` table (:class:`flatpilot.scenario.schema.EstimationSpec`).

Keys left out keep the sensor models' defaults. The table is read by attribute, so this module
needs nothing from :mod:`flatpilot.scenario`.

Examples
--------
>>> from types import SimpleNamespace
>>> from flatpilot.estimation.setup import quad_sensors
>>> spec = SimpleNamespace(imu=None, position_rate=50.0, position_noise=0.01, position_latency=None,
...                        position_dropout=None, heading_rate=None, heading_noise=None)
>>> s = quad_sensors(spec, "crazyflie")
>>> s.position.rate, s.imu.source.split()[1]
(50.0, 'BMI088')
"""

from __future__ import annotations

from dataclasses import replace

from flatpilot.estimation.flight import QuadSensors
from flatpilot.estimation.sensors import IMU_PRESETS, HeadingFix, Odometry, PositionFix, RangeBearing, imu_for_preset

__all__ = ["quad_sensors", "ground_sensors"]


def _set(obj, spec, keys, where):
    changes = {field: getattr(spec, key) for key, field in keys.items() if getattr(spec, key, None) is not None}
    return replace(obj, where=where, **changes)


def quad_sensors(spec, preset: str) -> QuadSensors:
    """The quadrotor's IMU, position fix and magnetometer.

    Parameters
    ----------
    spec : EstimationSpec
        The ``[estimation]`` table.
    preset : str
        Vehicle preset (picks the default IMU).
    """
    imu = IMU_PRESETS[spec.imu] if spec.imu else imu_for_preset(preset)
    fix = _set(PositionFix(), spec, {"position_rate": "rate", "position_noise": "noise",
                                     "position_latency": "latency", "position_dropout": "dropout"},
               "[estimation] position")
    heading = _set(HeadingFix(), spec, {"heading_rate": "rate", "heading_noise": "noise"}, "[estimation] heading")
    return QuadSensors(imu=replace(imu, where="[estimation] imu"), position=fix, heading=heading)


def ground_sensors(spec):
    """``(odometry, gps, landmark sensor)`` of a ground robot (GPS-like defaults for the fix).

    Parameters
    ----------
    spec : EstimationSpec
        The ``[estimation]`` table.
    """
    v, w = spec.odometry_noise if spec.odometry_noise is not None else (0.02, 0.02)
    odometry = Odometry(v_noise=v, w_noise=w, slip=0.02 if spec.slip is None else spec.slip,
                        where="[estimation] odometry")
    gps = _set(PositionFix(rate=5.0, noise=0.1, latency=0.0, dropout=0.0), spec,
               {"position_rate": "rate", "position_noise": "noise", "position_latency": "latency",
                "position_dropout": "dropout"}, "[estimation] position")
    rb = _set(RangeBearing(), spec, {"range_noise": "range_noise", "bearing_noise": "bearing_noise",
                                     "max_range": "max_range", "landmark_rate": "rate"}, "[estimation] landmarks")
    return odometry, gps, rb

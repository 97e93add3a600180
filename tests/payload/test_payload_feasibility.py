"""Certified load-trajectory bounds against dense sampling; violations named."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.trajectory.payload_feasibility import (
    cable_angle_max, payload_feasibility, segment_norm_extrema, speed_bounds,
)
from flatpilot.trajectory.payload_flatness import load_reference, payload_flat_state
from flatpilot.vehicles import preset
from flatpilot.vehicles.payload import PayloadParams

P = PayloadParams(preset("hector"), load_mass=0.3, cable_length=1.0)


def _dense(ref, n=200_001):
    t = np.linspace(0, ref.duration, n)
    return payload_flat_state(ref.load_outputs(t), P)


@pytest.mark.parametrize("waypoints, durations", [
    ([[0, 0, 1], [1.5, 0.5, 1.8], [3, -0.5, 0.8], [4, 0, 1]], [1.2, 1.0, 1.3]),
    ([[0, 0, 2], [0.5, 0, 1.0], [1.0, 0, 2.0]], [0.9, 0.9]),
])
def test_certified_bounds_enclose_and_touch_dense_samples(waypoints, durations):
    ref = load_reference(waypoints, durations)
    s = _dense(ref)
    lo, hi = segment_norm_extrema(ref.position, 2, offset=[0, 0, 9.81])
    T = s.tension[0]
    assert P.load_mass * lo.min() <= T.min() + 1e-12 and T.min() - P.load_mass * lo.min() < 1e-6 * T.max()
    assert P.load_mass * hi.max() >= T.max() - 1e-12 and P.load_mass * hi.max() - T.max() < 1e-6 * T.max()
    ang = cable_angle_max(ref.position, 9.81)
    assert ang >= s.cable_angle.max() - 1e-12 and ang - s.cable_angle.max() < 1e-6
    v_l, v_q = speed_bounds(ref.position, P)
    assert v_l >= np.linalg.norm(s.ref[:, 3:6], axis=1).max() - 1e-12
    assert v_q >= np.linalg.norm(s.quad_flat[:, 3:6], axis=1).max()


def test_a_diving_load_goes_slack_and_is_reported():
    ref = load_reference([[0, 0, 2], [0, 0, 0.5], [0, 0, 2]], [0.5, 0.5])   # faster than free fall
    rep = payload_feasibility(ref, P, min_tension=0.2)
    assert not rep and "tension" in rep.violations and rep.min_tension < 0.2
    gentle = payload_feasibility(load_reference([[0, 0, 1], [2, 0, 1]], [3.0]), P, min_tension=0.2,
                                 max_cable_angle=0.05)
    assert gentle.violations == ["cable_angle"]


def test_bad_arguments_are_named():
    ref = load_reference([[0, 0, 1], [2, 0, 1]], [3.0])
    with pytest.raises(InvalidInput, match="min_tension"):
        payload_feasibility(ref, P, min_tension=-1)
    with pytest.raises(InvalidInput, match="reference"):
        payload_feasibility(ref.position, P)

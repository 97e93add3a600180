"""The payload controllers: exact on the reference, convergence from 60 degree cable angles at a
measured exponential rate, a step without slack, the stability conditions, the SE(3) comparison."""

import numpy as np
import pytest

from flatpilot.control.payload import (
    CableController, PayloadSE3Controller, hover_row, stability_conditions,
)
from flatpilot.errors import InvalidInput
from flatpilot.sim.payload import reference_rows, simulate_payload
from flatpilot.trajectory.payload_flatness import load_reference, payload_flat_state
from flatpilot.vehicles import preset
from flatpilot.vehicles.payload import CABLE, CABLE_RATE, PayloadParams, SuspendedLoad

DT = 1e-3


def _pair(name="hector", load_mass=0.3, cable_length=1.0):
    p = PayloadParams(preset(name), load_mass=load_mass, cable_length=cable_length)
    return p, SuspendedLoad(p)


def _swung(sys, angle, azimuth=0.0):
    x = sys.hover_state([0.0, 0.0, 1.0])
    x[CABLE] = [np.sin(angle) * np.cos(azimuth), np.sin(angle) * np.sin(azimuth), -np.cos(angle)]
    return x


@pytest.mark.parametrize("cls", [CableController, PayloadSE3Controller])
def test_on_the_reference_both_laws_give_the_flatness_wrench(cls):
    """Every error zero: the wrench is the feed-forward of the flatness map (thrust and moments)."""
    p, _ = _pair()
    ref = load_reference([[0, 0, 1], [1.5, 0.5, 1.4], [3, 0, 1]], [2.5, 2.5], yaw=0.4)
    fs = payload_flat_state(ref.load_outputs(np.linspace(0, 5, 41)), p)
    out = cls(p).wrench(fs.states(), fs.control_rows())
    assert np.allclose(out[:, 0], fs.thrust, rtol=1e-9)
    assert np.allclose(out[:, 1:4], fs.moments, atol=1e-9 * p.weight)
    assert np.allclose(out[:, 4], 0.0, atol=1e-12)


@pytest.mark.parametrize("name, load_mass, cable_length", [("hector", 0.3, 1.0), ("hummingbird", 0.1, 0.6),
                                                          ("crazyflie", 0.005, 0.4)])
@pytest.mark.parametrize("azimuth", [0.0, 2.0])
def test_sixty_degree_cable_angle_converges_exponentially(name, load_mass, cable_length, azimuth):
    """From rest with the cable 60 degrees off q_c: the load error decays at >= 1 /s (about 1.3 /s
    measured with the default gains), the cable stays taut, rotor limits in force."""
    p, sys = _pair(name, load_mass, cable_length)
    ctrl = CableController(p)
    row = hover_row(p, [0.0, 0.0, 1.0])
    x = _swung(sys, np.pi / 3, azimuth)
    assert stability_conditions(ctrl, x, row)
    fl = simulate_payload(sys, ctrl, np.tile(row, (16001, 1)), x, DT, every=100)
    assert fl.status
    e = fl.load_error
    starts = np.arange(4.0, 16.0, 2.0)             # envelope: the largest error in each 2 s window
    env = [e[(fl.time >= a) & (fl.time < a + 2.0)].max() for a in starts]
    rate = -np.polyfit(starts, np.log(env), 1)[0]
    assert rate > 1.0
    assert env[-1] < 1e-4 * env[0]
    assert not fl.slack.any() and fl.tension.min() > 0.0


def test_a_step_in_the_load_reference_settles_without_slack():
    p, sys = _pair()
    rows = np.tile(hover_row(p, [1.0, -0.5, 1.5]), (8001, 1))
    fl = simulate_payload(sys, CableController(p), rows, sys.hover_state([0.0, 0.0, 1.0]), DT, every=10)
    assert fl.status
    assert fl.load_error[fl.time >= 6.0].max() < 0.01
    assert not fl.slack.any()
    assert fl.tension.min() > 0.5 * p.load_mass * 9.81


def test_tracking_a_load_trajectory_and_damping_a_swing_versus_flatness_fed_se3():
    """Both follow a planned load trajectory from its exact start; after an unplanned swing
    the cable controller brings the load back, the quadrotor-position law leaves it swinging."""
    p, sys = _pair()
    ref = load_reference([[0, 0, 1], [2, 1, 1.5], [4, 0, 1]], [3.0, 3.0])
    t = np.arange(10001) * DT
    rows = reference_rows(ref, p, t)
    x0 = payload_flat_state(ref.load_outputs(t[:1]), p).states()[0]
    for ctrl in (CableController(p), PayloadSE3Controller(p)):
        fl = simulate_payload(sys, ctrl, rows, x0, DT, every=10)
        assert fl.load_error.max() < 5e-4             # the wrench is held over each 1 ms step
    swing = x0.copy()
    swing[CABLE_RATE] = [1.0, 0.0, 0.0]            # an unplanned push on the load (1 m/s)
    final = {}
    for ctrl in (CableController(p), PayloadSE3Controller(p)):
        fl = simulate_payload(sys, ctrl, rows, swing, DT, every=10)
        final[type(ctrl).__name__] = fl.load_error[fl.time >= 8.0].max()
    assert final["CableController"] < 0.01
    assert final["PayloadSE3Controller"] > 10 * final["CableController"]


def test_stability_conditions_name_what_fails():
    p, sys = _pair()
    ctrl = CableController(p)
    row = hover_row(p, [0.0, 0.0, 1.0])
    cond = stability_conditions(ctrl, _swung(sys, 0.3), row)
    assert cond and cond.failed is None and 0 < cond.psi_q < 0.05
    up = _swung(sys, 0.6 * np.pi)                   # beyond 90 degrees from q_c
    assert stability_conditions(ctrl, up, row).failed.startswith("Psi_q(0) < 1")
    fast = _swung(sys, 0.3)
    fast[CABLE_RATE] = [0.0, 2.0, 0.0]             # m_Q L |e_q'|^2 = 5.9 J > 2 k_q (1 - Psi_q) for k_q = 1
    assert stability_conditions(ctrl, fast, row)
    assert "k_q" in stability_conditions(CableController(p, k_q=1.0), fast, row).failed
    spin = _swung(sys, 0.1)
    spin[16:19] = [40.0, 0.0, 0.0]
    assert "k_R" in stability_conditions(ctrl, spin, row).failed


def test_bad_gains_and_models_are_rejected_naming_them():
    p, _ = _pair()
    with pytest.raises(InvalidInput, match="k_q"):
        CableController(p, k_q=-1.0)
    with pytest.raises(InvalidInput, match="k_x"):
        PayloadSE3Controller(p, k_x="soft")
    with pytest.raises(InvalidInput, match="model"):
        CableController(preset("hector"))
    with pytest.raises(InvalidInput, match="rows"):
        CableController(p).wrench(np.zeros(19), np.zeros(18))

"""Linear hover PD: small-step responses against the closed-loop eigenvalues implied by the gains."""

import numpy as np
import pytest
from scipy.linalg import expm

from flatpilot.control import HoverPD
from flatpilot.errors import InvalidInput
from flatpilot.sim import Hover, simulate
from flatpilot.vehicles import Quadrotor, preset

DT = 0.001


def _fly_step(offset, duration=4.0):
    p = preset("hummingbird").without_aerodynamics()  # the rigid body the linear analysis describes
    quad = Quadrotor(p)
    ctrl = HoverPD(p)
    x0 = quad.hover_state(np.array([0.0, 0.0, 1.0]) + offset)
    res = simulate(quad, ctrl, Hover([0.0, 0.0, 1.0]), duration=duration, dt=DT, initial_state=x0)
    return ctrl, res


def test_height_step_has_the_natural_frequency_and_damping_of_the_gains():
    ctrl, res = _fly_step([0.0, 0.0, 0.01])
    kp, kd = ctrl.kp_position[2], ctrl.kd_position[2]
    wn, zeta = np.sqrt(kp), kd / (2 * np.sqrt(kp))
    wd = wn * np.sqrt(1 - zeta**2)
    pole = ctrl.closed_loop_poles()["z"][0]
    assert abs(pole) == pytest.approx(wn) and -pole.real / abs(pole) == pytest.approx(zeta)
    t = res.time
    e = res.positions[:, 2] - 1.0
    predicted = 0.01 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    assert np.abs(e - predicted).max() < 2e-3 * 0.01
    # identify e'' + a e' + b e = 0 from the flown response alone
    ed, edd = np.gradient(e, t), np.gradient(np.gradient(e, t), t)
    a, b = np.linalg.lstsq(np.column_stack([ed, e])[5:-5], -edd[5:-5], rcond=None)[0]
    assert np.sqrt(b) == pytest.approx(wn, rel=3e-3)  # the held command lags by about dt / 2
    assert a / (2 * np.sqrt(b)) == pytest.approx(zeta, rel=3e-3)


def test_lateral_step_follows_the_poles_of_the_nested_loop():
    """x'' = g theta and theta'' = k_p_theta (theta_c - theta) - k_d_theta q with theta_c = a_c / g: the quartic
    s^4 + kd_t s^3 + kp_t s^2 + kp_t kd s + kp_t kp, whose eigen-solution the small step must follow."""
    ctrl, res = _fly_step([0.01, 0.0, 0.0], duration=3.0)
    g = preset("hummingbird").gravity
    kp, kd = ctrl.kp_position[0], ctrl.kd_position[0]
    kpt, kdt = ctrl.kp_attitude[1], ctrl.kd_attitude[1]
    A = np.array([[0, 1, 0, 0], [0, 0, g, 0], [0, 0, 0, 1], [-kpt * kp / g, -kpt * kd / g, -kpt, -kdt]])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(ctrl.closed_loop_poles()["x"]),
                               rtol=1e-9)
    predicted = np.array([(expm(A * t) @ [0.01, 0, 0, 0])[0] for t in res.time[::50]])
    assert np.abs(res.positions[::50, 0] - predicted).max() < 0.01 * 0.01


@pytest.mark.parametrize("bad", [{"kp_position": [1.0, -1.0, 1.0]}, {"kd_attitude": [1.0, np.nan, 1.0]},
                                 {"kp_attitude": [1.0, 2.0]}, {"kd_position": np.ones((3, 1))}, {"kp_position": 0.0}])
def test_bad_gains_name_the_gain(bad):
    name = next(iter(bad))
    with pytest.raises(InvalidInput, match=name):
        HoverPD(preset("crazyflie"), **bad)

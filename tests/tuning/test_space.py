"""The log-gain search space: round trips, tied axes, bounds and names."""

import numpy as np
import pytest

from flatpilot.control import HoverPD, SE3Controller
from flatpilot.errors import InvalidInput
from flatpilot.tuning.space import GainSpace
from flatpilot.vehicles import preset

P = preset("crazyflie")


def test_default_gains_sit_in_the_middle_of_log_bounds_and_round_trip():
    space = GainSpace.around(HoverPD(P), spread=4.0)
    z = space.to_position(space.template.gains_vector())
    lo, hi = space.search_bounds()
    np.testing.assert_allclose(z, 0.5 * (lo + hi), rtol=1e-12)
    np.testing.assert_allclose(space.to_gains(z[None])[0], space.template.gains_vector(), rtol=1e-12)


def test_x_and_y_share_one_variable():
    space = GainSpace.around(HoverPD(P), names=["kp_position"])
    assert space.labels == ("kp_position[xy]", "kp_position[z]")
    gains = space.to_gains(np.log([[2.0, 3.0]]))[0]
    np.testing.assert_allclose(gains[:3], [2.0, 2.0, 3.0])
    np.testing.assert_array_equal(gains[3:], HoverPD(P).gains_vector()[3:])        # untouched


def test_untied_axes_and_scalar_gains():
    assert GainSpace.around(HoverPD(P), names=["kd_attitude"], tie_xy=False).dimensions == 3
    assert GainSpace.around(SE3Controller(P)).labels == ("k_x", "k_v", "k_R", "k_Omega")


def test_a_switched_off_integral_is_tuned_only_when_given_bounds():
    assert GainSpace.around(SE3Controller(P, k_i=0.1)).labels == ("k_x", "k_v", "k_R", "k_Omega", "k_i")
    space = GainSpace.around(SE3Controller(P), bounds={"k_i": (0.01, 1.0)})
    assert space.labels[-1] == "k_i"
    gains = space.to_gains(np.log([[1.0, 1.0, 1.0, 1.0, 0.5]]))[0]
    assert gains[-1] == pytest.approx(0.5)
    with pytest.raises(InvalidInput, match="k_i is 0"):
        GainSpace.around(SE3Controller(P), names=["k_x", "k_i"])


def test_explicit_bounds_in_gain_units():
    space = GainSpace.around(SE3Controller(P), names=["k_x"], bounds={"k_x": (0.1, 2.0)})
    np.testing.assert_allclose(np.exp(space.search_bounds()), [[0.1], [2.0]])


@pytest.mark.parametrize("kwargs, message", [
    (dict(names=["k_p"]), "unknown gain 'k_p'"),
    (dict(names=[]), "no gain"),
    (dict(bounds={"k_x": (2.0, 1.0)}), "k_x has low 2.0 >= high 1.0"),
    (dict(bounds={"k_x": (0.0, 1.0)}), "must be > 0"),
    (dict(bounds={"k_z": (1.0, 2.0)}), "unknown gain 'k_z'"),
    (dict(bounds={"k_x": ([1.0, 2.0], 3.0)}), "expected a number"),
    (dict(spread=1.0), "spread"),
])
def test_bad_space_named(kwargs, message):
    with pytest.raises(InvalidInput, match=message):
        GainSpace.around(SE3Controller(P), **kwargs)

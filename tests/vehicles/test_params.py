"""Parameter sets: values from their sources, validation, TOML."""

import numpy as np
import pytest

from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.vehicles import QuadrotorParams, load_params, preset, preset_names


def test_presets_carry_their_source_values():
    cf = preset("crazyflie")  # RotorPy 3.0's crazyflie_params.py
    assert (cf.mass, cf.arm_length, cf.k_thrust, cf.frame, cf.motor_time_constant) == (0.030, 0.043, 2.3e-8, "x", 0.072)
    assert np.isclose(cf.rotor_thrust_max, 2.3e-8 * 2500**2)
    assert np.isclose(cf.torque_coefficient, 7.8e-10 / 2.3e-8)
    assert (cf.rotor_drag_coefficient, cf.induced_inflow_coefficient) == (10.2506e-07, 7.553e-07)
    hb = preset("hummingbird")
    assert np.array_equal(hb.parasitic_drag, [0.5e-2, 0.5e-2, 1e-2])
    assert (hb.rotor_drag_coefficient, hb.induced_inflow_coefficient, hb.translational_lift_coefficient) == (
        1.19e-04, 2.32e-04, 3.39e-3)
    hector = preset("hector")
    assert (hector.mass, hector.arm_length, hector.torque_coefficient) == (1.477, 0.263, 8e-4)
    assert np.allclose(np.diag(hector.inertia), [0.0115, 0.0115, 0.0218])
    assert "0.275" in hector.source and "0.01152" in hector.source
    lee = preset("lee2010")
    assert np.allclose(np.diag(lee.inertia), [0.0820, 0.0845, 0.1377]) and lee.torque_coefficient == 8.004e-4
    nano = preset("nanoplus")
    assert nano.inertia[0, 2] == 2.55e-6 and np.isclose(4 * nano.rotor_thrust_max, 2 * nano.weight)
    for name in preset_names():
        p = preset(name)
        assert p.thrust_to_weight > 1.5 and p.source
        assert p.has_rotor_aerodynamics and p.rotor_drag_coefficient > 0  # wind acts on every preset


def test_scaled_rotor_models_follow_geometric_similarity():
    """Presets without a published rotor model: k_thrust ~ d^4, k_d ~ d^3, c_D ~ d^2 from the Hummingbird,
    so the hover rotor speed and the rotor drag per newton of thrust come out as for similar rotors."""
    hb = preset("hummingbird")
    for name in ("hector", "lee2010", "nanoplus"):
        p = preset(name)
        s = p.arm_length / hb.arm_length
        assert np.isclose(p.k_thrust, hb.k_thrust * s**4) and np.isclose(p.rotor_drag_coefficient, hb.rotor_drag_coefficient * s**3)
        assert np.allclose(p.parasitic_drag, hb.parasitic_drag * s**2)
        assert np.isclose(p.k_thrust * p.rotor_speed_max**2, p.rotor_thrust_max)
        assert "scaled from the RotorPy Hummingbird" in p.source


def test_plus_frame_mixing_is_the_source_documents():
    p = preset("hector")
    d, c = p.arm_length, p.torque_coefficient
    f = np.array([1.0, 2.0, 3.0, 4.5])
    F, Mx, My, Mz = p.mixing_matrix @ f
    assert np.allclose([F, Mx, My, Mz], [f.sum(), d * (f[1] - f[3]), d * (f[2] - f[0]), c * (f[0] - f[1] + f[2] - f[3])])


@pytest.mark.parametrize(
    "change, message",
    [
        ({"mass": -1.0}, "mass"),
        ({"inertia": np.diag([1e-5, -1e-5, 1e-5])}, "positive-definite"),
        ({"inertia": [[1e-5, 1e-6, 0], [0, 1e-5, 0], [0, 0, 1e-5]]}, "symmetric"),
        ({"inertia": np.eye(2)}, "inertia"),
        ({"rotor_thrust_max": 0.01}, "cannot lift"),
        ({"rotor_thrust_min": 0.2}, "rotor_thrust_max"),
        ({"frame": "h"}, "frame"),
        ({"mass": float("nan")}, "mass"),
        ({"parasitic_drag": [0.0, -1e-3, 0.0]}, "parasitic_drag"),
        ({"rotor_drag_coefficient": -1e-6}, "rotor_drag_coefficient"),
        ({"k_thrust": None, "rotor_speed_min": None, "rotor_speed_max": None, "motor_time_constant": None}, "k_thrust"),
    ],
)
def test_invalid_parameters_are_named(change, message):
    with pytest.raises(InvalidInput, match=message):
        preset("crazyflie").replace(**change)


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(InvalidInput, match="crazyflie"):
        preset("crazyflie2")


def test_toml_round_trip_and_errors(tmp_path):
    good = tmp_path / "heavy.toml"
    good.write_text('preset = "crazyflie"\nmass = 0.035\n')
    p = load_params(good)
    assert p.mass == 0.035 and p.arm_length == 0.043
    full = tmp_path / "full.toml"
    d = preset("hector").to_dict()
    lines = []
    for k, v in d.items():
        lines.append(f"{k} = {v!r}".replace("'", '"'))
    full.write_text("\n".join(lines))
    q = load_params(full)
    assert np.allclose(q.inertia, preset("hector").inertia) and q.name == "hector"
    bad_key = tmp_path / "bad.toml"
    bad_key.write_text('preset = "crazyflie"\nmas = 0.035\n')
    with pytest.raises(InvalidInput, match="unknown key 'mas'"):
        load_params(bad_key)
    broken = tmp_path / "broken.toml"
    broken.write_text("mass = = 1\n")
    with pytest.raises(FileFormatError, match="broken.toml"):
        load_params(broken)


def test_parameters_are_immutable():
    p = preset("crazyflie")
    with pytest.raises(Exception):
        p.mass = 1.0
    with pytest.raises(ValueError):
        p.inertia[0, 0] = 1.0
    assert isinstance(p, QuadrotorParams)

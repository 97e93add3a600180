"""The ``[payload]`` scenario table: defaults, every bad value named by file, table and key, and
a load the rotors cannot lift refused before any work."""

import pytest

from flatpilot.errors import InvalidInput
from flatpilot.scenario import parse_scenario
from flatpilot.scenario.payload import build_payload

BASE = "[mission]\nstart = [1.0, 1.0, 1.0]\ngoal = [2.0, 2.0, 1.0]\n[vehicle]\npreset = 'hummingbird'\n"


def test_no_table_means_no_payload_and_an_empty_table_means_the_defaults():
    assert parse_scenario(BASE).payload is None
    spec = parse_scenario(BASE + "[payload]\n").payload
    assert (spec.mass, spec.cable_length, spec.load_radius, spec.controller) == (0.1, 1.0, 0.05, "cable")


def test_the_table_becomes_the_pair():
    s = parse_scenario(BASE + "[payload]\nmass = 0.2\ncable_length = 0.7\nload_radius = 0.08\ncontroller = 'se3'\n",
                       source="x.toml")
    p = build_payload(s)
    assert (p.load_mass, p.cable_length, p.load_radius, s.payload.controller) == (0.2, 0.7, 0.08, "se3")
    assert p.quad.name == "hummingbird"


@pytest.mark.parametrize(
    "table, message",
    [
        ("cable_length = 0", r"x.toml: \[payload\] cable_length: expected a positive number, got 0"),
        ("cable_length = -1.0", r"x.toml: \[payload\] cable_length: expected a positive number"),
        ("mass = 0", r"x.toml: \[payload\] mass: expected a positive number"),
        ("mass = -0.1", r"x.toml: \[payload\] mass: expected a positive number"),
        ("load_radius = -0.01", r"x.toml: \[payload\] load_radius: expected a non-negative number"),
        ("controller = 'pid'", r"x.toml: \[payload\] controller: expected one of cable, se3"),
        ("length = 1.0", r"x.toml: \[payload\] unknown key 'length'"),
    ],
)
def test_bad_payload_values_name_file_table_and_key(table, message):
    with pytest.raises(InvalidInput, match=message):
        parse_scenario(BASE + "[payload]\n" + table + "\n", source="x.toml")


@pytest.mark.parametrize("preset, mass", [("hummingbird", 4.65), ("hummingbird", 5.0), ("crazyflie", 0.03)])
def test_a_load_heavier_than_the_rotors_lift_is_refused(preset, mass):
    from flatpilot.vehicles import preset as get

    quad = get(preset)
    assert (quad.mass + mass) * quad.gravity >= 4 * quad.rotor_thrust_max     # the case is a real overload
    s = parse_scenario(BASE.replace("hummingbird", preset) + f"[payload]\nmass = {mass}\n", source="x.toml")
    with pytest.raises(InvalidInput, match=r"x.toml: \[payload\] mass: .* more than the rotors"):
        build_payload(s)


def test_a_load_just_inside_the_lift_is_accepted():
    from flatpilot.vehicles import preset as get

    quad = get("hummingbird")
    mass = 0.99 * 4 * quad.rotor_thrust_max / quad.gravity - quad.mass
    assert build_payload(parse_scenario(BASE + f"[payload]\nmass = {mass}\n")).load_mass == pytest.approx(mass)


def test_a_window_table_is_read_with_its_defaults_and_checked():
    opening = "[payload.window]\nopening_lower = [-0.5, 1.0]\nopening_upper = [0.5, 1.7]\n"
    w = parse_scenario(BASE + opening + "steps = 3\nstart_top = 2.4\n", source="x.toml").payload.window
    assert (w.opening_lower, w.opening_upper, w.steps, w.start_top) == ((-0.5, 1.0), (0.5, 1.7), 3, 2.4)
    assert (w.wall_x, w.vias, w.max_iter) == (0.0, 4, 150) and parse_scenario(BASE + "[payload]\n").payload.window is None
    for text, message in ((opening + "start_top = 1.5\n", r"\[payload.window\] start_top: expected at least the opening's top"),
                          (opening + "steps = -1\n", r"\[payload.window\] steps: expected a non-negative"),
                          ("[payload.window]\nopening_lower = [0.0]\n", r"\[payload.window\] opening_lower: expected a list of 2")):
        with pytest.raises(InvalidInput, match=message):
            parse_scenario(BASE + text, source="x.toml")

"""The gains TOML file: round trips for every controller, and named errors."""

import numpy as np
import pytest

from flatpilot.control import HoverPD, SE3Controller, SO3Controller
from flatpilot.errors import FileFormatError
from flatpilot.tuning.gains import load_gains, save_gains
from flatpilot.vehicles import preset

P = preset("crazyflie")


@pytest.mark.parametrize("cls", [HoverPD, SO3Controller, SE3Controller])
def test_round_trip_is_exact(tmp_path, cls):
    template = cls(P)
    g = template.gains_vector()
    ctrl = template.with_gains_vector(g * np.exp(np.linspace(-0.5, 0.5, g.size)))
    path = save_gains(tmp_path / "g.toml", ctrl, tuning={"cost": 0.1, "seed": 3, "scenario": "mixed"})
    back = load_gains(path, P)
    assert type(back) is cls
    np.testing.assert_array_equal(back.gains_vector(), ctrl.gains_vector())


def test_missing_gains_take_the_defaults_of_the_model(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text('format = "flatpilot-gains-1"\ncontroller = "se3"\n[gains]\nk_x = 0.5\n')
    ctrl = load_gains(path, preset("hector"), allow_vehicle_mismatch=True)  # format 1 records no vehicle
    assert ctrl.k_x == 0.5 and ctrl.k_v == SE3Controller(preset("hector")).k_v


@pytest.mark.parametrize("text, message", [
    ('format = "flatpilot-gains-1"\ncontroller = "pid"\n', "controller: expected one of pd, so3, se3"),
    ('format = "flatpilot-gains-1"\ncontroller = "pd"\n[gains]\nkp = 1.0\n', "unknown gain 'kp'"),
    ('format = "flatpilot-gains-1"\ncontroller = "pd"\n[gains]\nkp_position = [1.0, 2.0]\n', "kp_position"),
    ('format = "flatpilot-gains-1"\ncontroller = "pd"\n[gains]\nkp_position = -1.0\n', "positive"),
    ('format = "flatpilot-gains-1"\ncontroller = "pd"\ncolor = "red"\n', "unknown key 'color'"),
    ('controller = "pd"\n', "format"),
    ('controller = "pd\n', "not valid TOML"),
])
def test_bad_files_named(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=message) as info:
        load_gains(path, P)
    assert str(path) in str(info.value)


def test_missing_file_named(tmp_path):
    with pytest.raises(FileFormatError, match="none.toml: no such gains file"):
        load_gains(tmp_path / "none.toml", P)

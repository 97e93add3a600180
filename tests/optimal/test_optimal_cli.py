"""``flatpilot plan --optimal time`` and flying its trajectory with ``flatpilot fly --trajectory``."""

import json

import pytest

from flatpilot.cli import main

HOP = """
name = "hop"
[world]
builtin = "window"
[mission]
start = [1.5, 3.0, 1.0]
goal = [3.5, 3.5, 1.2]
[trajectory]
v_max = 2.0
[simulation]
settle_time = 1.0
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("optimal")
    (folder / "hop.toml").write_text(HOP)
    return folder


@pytest.fixture(scope="module")
def planned(folder):
    assert main(["plan", str(folder / "hop.toml"), "--optimal", "time", "--out", str(folder / "plan"), "--quiet"]) == 0
    return folder / "plan" / "trajectory.json"


def test_time_optimal_plan_is_faster_and_flies(folder, planned):
    data = json.loads(planned.read_text())
    assert data["derivatives"] == 4
    assert main(["fly", str(folder / "hop.toml"), "--out", str(folder / "minsnap"), "--quiet"]) == 0
    assert main(["fly", str(folder / "hop.toml"), "--trajectory", str(planned), "--out", str(folder / "flown"),
                 "--quiet"]) == 0
    fast = json.loads((folder / "flown" / "summary.json").read_text())
    slow = json.loads((folder / "minsnap" / "summary.json").read_text())
    assert fast["success"] and fast["metrics"]["end_time"] < slow["metrics"]["end_time"]


def test_fly_optimal_writes_the_limits_plot(folder):
    assert main(["fly", str(folder / "hop.toml"), "--optimal", "time", "--out", str(folder / "both"), "--quiet"]) == 0
    summary = json.loads((folder / "both" / "summary.json").read_text())
    assert summary["metrics"]["time_optimal"]["lap_time"] < summary["metrics"]["time_optimal"]["min_snap_time"]
    assert (folder / "both" / "limits.png").stat().st_size > 10_000


@pytest.mark.parametrize("make, word", [
    (lambda f: f.write_text("not json"), "JSON"),
    (lambda f: f.write_text('{"format": "something else"}'), "trajectory"),
])
def test_bad_trajectory_files(folder, make, word, capsys):
    bad = folder / "bad.json"
    make(bad)
    assert main(["fly", str(folder / "hop.toml"), "--trajectory", str(bad), "--out", str(folder / "never")]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err
    assert not (folder / "never").exists()


def test_a_trajectory_from_elsewhere_is_refused(folder, planned, capsys):
    other = folder / "other.toml"
    other.write_text(HOP.replace("start = [1.5, 3.0, 1.0]", "start = [1.5, 2.0, 1.0]"))
    assert main(["fly", str(other), "--trajectory", str(planned), "--out", str(folder / "never2")]) == 2
    assert "mission's start" in capsys.readouterr().err


def test_unknown_optimal_kind(folder, capsys):
    assert main(["plan", str(folder / "hop.toml"), "--optimal", "energy"]) == 2
    assert "--optimal" in capsys.readouterr().err

"""The command line as a user meets it: exit codes, one-line errors, the report folder."""

import json
import subprocess
import sys

import pytest

from flatpilot.cli import main


def run(*args, cwd=None):
    proc = subprocess.run([sys.executable, "-m", "flatpilot.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=600)
    return proc.returncode, proc.stdout, proc.stderr


def test_help_and_version():
    code, out, _ = run("--help")
    assert code == 0 and "fly" in out and "plan" in out
    code, out, _ = run("--version")
    assert code == 0 and out.startswith("flatpilot ")


def test_fly_writes_a_complete_report(tmp_path):
    out = tmp_path / "report"
    code, stdout, stderr = run("fly", "window", "--animation", "--out", str(out))
    assert code == 0, stderr
    assert f"report: {out}" in stdout and "success" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "SUCCESS" and summary["metrics"]["goal_error"] < 0.1
    assert set(summary["timings"]) >= {"search", "trajectory", "simulate"}
    for name in ("summary.json", "trajectory.json", "trajectory.csv", "flight.npz", "flight.csv", "world.png",
                 "views.png", "tracking.png", "flight.gif", "index.html", "scenario.toml"):
        assert (out / name).stat().st_size > 0, name
    assert not list(tmp_path.glob(".report.*")), "temporary folders left behind"


def test_by_default_every_file_but_the_animation_is_written(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["fly", "window", "--quiet", "--out", str(out)]) == 0
    for name in ("summary.json", "trajectory.json", "trajectory.csv", "flight.npz", "flight.csv", "world.png",
                 "views.png", "tracking.png", "index.html", "scenario.toml"):
        assert (out / name).stat().st_size > 0, name
    assert not list(out.glob("flight.gif")) and not list(out.glob("flight.mp4"))
    assert json.loads((out / "summary.json").read_text())["status"] == "SUCCESS"
    assert capsys.readouterr().out == ""


def test_json_summary_on_stdout(tmp_path):
    code, stdout, _ = run("--json", "fly", "window", "--out", str(tmp_path / "r"))
    assert code == 0 and json.loads(stdout)["success"] is True


def test_goal_in_an_obstacle_exits_2_with_one_line_naming_the_goal(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[world]\nbuiltin = "window"\n[mission]\nstart = [1.5, 3.0, 1.0]\ngoal = [5.0, 1.0, 1.0]\n')
    code, stdout, stderr = run("fly", str(bad), "--out", str(tmp_path / "r"))
    assert code == 2 and stderr.count("\n") == 1 and "mission.goal" in stderr and "Traceback" not in stderr
    assert not (tmp_path / "r").exists()


def test_unreachable_goal_exits_1_with_no_path_and_a_report(tmp_path, enclosed_goal_toml):
    scen = tmp_path / "closed.toml"
    scen.write_text(enclosed_goal_toml)
    code, stdout, stderr = run("fly", str(scen), "--out", str(tmp_path / "r"))
    assert code == 1 and "no path" in stdout
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["status"] == "NO_PATH" and (tmp_path / "r" / "index.html").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["fly", "no-such-scenario"], "unknown built-in 'no-such-scenario'"),
        (["fly", "missing.toml"], "no such file"),
        (["worlds", "atlantis"], "unknown name 'atlantis'"),
        (["view", "."], "no index.html"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_scenario_new_writes_a_template_that_flies(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    assert main(["scenario", "new", str(path), "--from", "window"]) == 0
    assert main(["scenario", "new", str(path)]) == 2  # exists: not overwritten
    assert main(["plan", str(path), "--out", str(tmp_path / "plan"), "--quiet"]) == 0
    assert (tmp_path / "plan" / "trajectory.csv").read_text().startswith("Duration,x^0")

"""``flatpilot tune`` through its parser: files written, resume, one-line errors with exit code 2."""

import argparse
import json

import pytest

from flatpilot.cli.tune import add_tune_parser, run_tune
from flatpilot.tuning import load_gains
from flatpilot.vehicles import preset

SMALL = ["--particles", "4", "--iterations", "2", "--scenarios", "1", "--flight-time", "1.0", "--dt", "0.01"]


def _run(argv):
    parser = argparse.ArgumentParser(prog="flatpilot")
    add_tune_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["tune", *argv])
    return args.func(args)


def test_tune_writes_gains_plots_and_checkpoint(tmp_path, capsys):
    out = tmp_path / "out"
    assert _run([*SMALL, "--controller", "se3", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["controller"] == "se3" and summary["best_cost"] <= summary["default_cost"]
    for name in ("gains.toml", "convergence.csv", "convergence.png", "comparison.png", "checkpoint.json"):
        assert (out / name).stat().st_size > 0
    assert type(load_gains(out / "gains.toml", preset("crazyflie"))).__name__ == "SE3Controller"


def test_resume_from_the_cli_reproduces_the_gains(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    assert _run([*SMALL, "--out", str(first), "--quiet"]) == 0
    assert _run(["--resume", str(first / "checkpoint.json"), "--out", str(second), "--quiet"]) == 0
    assert (first / "gains.toml").read_text() == (second / "gains.toml").read_text()


def test_resume_writes_into_the_checkpoint_folder(tmp_path, monkeypatch):
    """Without --out, a resumed run writes beside its checkpoint, not into flatpilot-out/."""
    monkeypatch.chdir(tmp_path)
    assert _run([*SMALL, "--out", "t", "--quiet"]) == 0
    first = (tmp_path / "t" / "gains.toml").read_text()
    (tmp_path / "t" / "gains.toml").unlink()
    assert _run(["--resume", "t/checkpoint.json", "--quiet"]) == 0
    assert (tmp_path / "t" / "gains.toml").read_text() == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t"]


@pytest.mark.parametrize("argv, message", [
    (["--gains", "kp_position,k_i"], "unknown gain 'k_i'"),
    (["nowhere"], "scenario"),
    (["--executor", "cloud"], "executor"),
    (["--resume", "missing.json"], "cannot read checkpoint"),
    (["--resume", "missing.json", "--particles", "3"], "drop --particles"),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, argv, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _run([*argv, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("argv", [["--controller", "pid"], ["--particles", "0"], ["--iterations", "0"]])
def test_bad_values_rejected_by_the_parser(capsys, argv):
    with pytest.raises(SystemExit) as info:
        _run(argv)
    assert info.value.code == 2 and argv[0] in capsys.readouterr().err


def test_run_tune_is_the_parser_default():
    parser = argparse.ArgumentParser(prog="flatpilot")
    assert add_tune_parser(parser.add_subparsers()).get_default("func") is run_tune

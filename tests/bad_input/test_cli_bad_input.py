"""The command line on bad input: exit 2 with one line naming what is wrong, nothing written,
nothing of the user's touched. In-process (``main(argv)``), plus a few real subprocesses."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cases import GROUND, GROUND_SCENARIOS, PAYLOAD, PAYLOAD_SCENARIOS, RAW_SCENARIOS, SCENARIOS, SENTINEL, scenario_text


def _one_error_line(err: str, fragment: str):
    assert err.count("\n") == 1 and err.startswith("flatpilot: error: "), err
    assert fragment in err, (fragment, err)


@pytest.mark.parametrize("case, changes, fragment, error", SCENARIOS, ids=[c[0] for c in SCENARIOS])
def test_fly_refuses_a_bad_scenario(cli, in_workspace, case, changes, fragment, error):
    path = in_workspace / f"{case}.toml"
    path.write_text(scenario_text(changes), encoding="utf-8")
    code, _, err = cli("fly", path.name, "--quiet")
    assert code == 2
    _one_error_line(err, fragment)


PLANNED = [c for c in SCENARIOS if c[0].startswith(("name-", "world-file", "mission-", "gains-file", "planner-"))]


@pytest.mark.parametrize("case, changes, fragment, error", PLANNED, ids=[c[0] for c in PLANNED])
def test_plan_refuses_a_bad_scenario(cli, in_workspace, case, changes, fragment, error):
    path = in_workspace / f"plan-{case}.toml"
    path.write_text(scenario_text(changes), encoding="utf-8")
    code, _, err = cli("plan", path.name, "--quiet")
    assert code == 2
    _one_error_line(err, fragment)


@pytest.mark.parametrize("case, changes, fragment, error", GROUND_SCENARIOS, ids=[c[0] for c in GROUND_SCENARIOS])
def test_fly_refuses_a_bad_ground_scenario(cli, in_workspace, case, changes, fragment, error):
    path = in_workspace / f"{case}.toml"
    path.write_text(scenario_text(changes, GROUND), encoding="utf-8")
    code, _, err = cli("fly", path.name, "--quiet")
    assert code == 2
    _one_error_line(err, fragment)


@pytest.mark.parametrize("case, changes, fragment, error", PAYLOAD_SCENARIOS, ids=[c[0] for c in PAYLOAD_SCENARIOS])
def test_fly_refuses_a_bad_payload_scenario(cli, in_workspace, case, changes, fragment, error):
    path = in_workspace / f"{case}.toml"
    path.write_text(scenario_text(changes, PAYLOAD), encoding="utf-8")
    code, _, err = cli("fly", path.name, "--quiet")
    assert code == 2
    _one_error_line(err, fragment)
    assert f"{case}.toml: " in err


@pytest.mark.parametrize("command", ["fly", "plan"])
@pytest.mark.parametrize("case, data, fragment, error", RAW_SCENARIOS, ids=[c[0] for c in RAW_SCENARIOS])
def test_a_file_that_is_no_scenario_is_named(cli, in_workspace, command, case, data, fragment, error):
    path = in_workspace / f"raw-{case.removeprefix('scenario-')}.toml"
    path.write_bytes(data)
    code, _, err = cli(command, path.name)
    assert code == 2
    _one_error_line(err, fragment)


OPTIONS = [
    *[(cmd, "--seed", v, "expected a non-negative integer") for cmd in ("fly", "plan", "worlds", "tune", "team")
      for v in ("-5", "abc", "1.5", "")],
    ("fly", "--memory-limit", "lots", "expected a memory size"),
    ("fly", "--memory-limit", "-1", "expected a memory size"),
    ("fly", "--memory-limit", "0", "expected a positive memory size"),
    ("plan", "--memory-limit", "5XB", "expected a memory size"),
    ("tune", "--particles", "0", "expected a positive integer"),
    ("tune", "--particles", "-3", "expected a positive integer"),
    ("tune", "--particles", "many", "expected a positive integer"),
    ("tune", "--iterations", "0", "expected a positive integer"),
    ("tune", "--iterations", "2.5", "expected a positive integer"),
    ("tune", "--workers", "0", "expected a positive integer"),
    ("tune", "--scenarios", "0", "expected a positive integer"),
    ("tune", "--flight-time", "0", "expected a positive number"),
    ("tune", "--flight-time", "-1", "expected a positive number"),
    ("tune", "--flight-time", "nan", "expected a positive number"),
    ("tune", "--flight-time", "inf", "expected a positive number"),
    ("tune", "--dt", "0", "expected a positive number"),
    ("tune", "--dt", "fast", "expected a positive number"),
    ("tune", "--controller", "pid", "invalid choice: 'pid'"),
    ("team", "--robots", "0", "expected a positive integer"),
    ("team", "--robots", "two", "expected a positive integer"),
    ("team", "--steps", "0", "expected a positive integer"),
    ("team", "--solver", "cplex", "invalid choice: 'cplex'"),
    ("team", "--time-limit", "0", "expected a positive number"),
    ("team", "--time-limit", "-5", "expected a positive number"),
    ("team", "--mip-gap", "-0.1", "expected a non-negative number"),
    ("team", "--mip-gap", "small", "expected a non-negative number"),
]


@pytest.mark.parametrize("command, option, value, fragment", OPTIONS, ids=[f"{c}{o}={v}" for c, o, v, _ in OPTIONS])
def test_a_bad_option_value_names_the_option(cli, command, option, value, fragment):
    code, _, err = cli(command, f"{option}={value}")
    assert code == 2
    last = err.strip().splitlines()[-1]
    assert f"error: argument {option}" in last and fragment in last, err


MISC = [
    (["fly", "no-such-scenario"], "unknown built-in 'no-such-scenario'"),
    (["fly", "missing.toml"], "no such file 'missing.toml'"),
    (["fly", "folder.json"], "folder.json: is a folder"),
    (["plan", "missing.toml"], "no such file 'missing.toml'"),
    (["plan", "payload"], "payload (built-in): [payload] a payload mission is planned and flown in one go"),
    (["worlds", "atlantis"], "atlantis"),
    (["view", "."], "no index.html"),
    (["view", "nowhere"], "nowhere: no index.html"),
    (["view", SENTINEL], f"{SENTINEL}: no index.html"),
    (["scenario", "new", "no/such/dir/x.toml"], "the folder no/such/dir does not exist"),
    (["scenario", "new", SENTINEL], f"{SENTINEL}: exists; pass --force"),
    (["scenario", "new", "folder.json"], "folder.json: is a folder"),
    (["scenario", "new", "fresh.toml", "--from", "atlantis"], "unknown built-in 'atlantis'"),
    (["scenario", "new", f"{SENTINEL}/x.toml"], f"the folder {SENTINEL} does not exist"),
    (["tune", "--resume", "missing.json"], "missing.json"),
    (["tune", "--resume", "room.json", "--controller", "so3"], "drop --controller"),
    (["tune", "nope.json", "--particles", "2"], "nope.json"),
    (["tune", "--vehicle", "zeppelin"], "zeppelin"),
    (["tune", "--gains", "kq"], "kq"),
    (["tune", "--executor", "carrier-pigeon"], "carrier-pigeon"),
    (["team", "nowhere"], "nowhere"),
    (["team", "../../escaped"], "SCENARIO: 'team-../../escaped'"),
    (["team", "--robots", "99", "--method", "miqp"], "99"),
    (["team", "--robots", "5000"], "5000"),
]


@pytest.mark.parametrize("argv, fragment", MISC, ids=[" ".join(a) for a, _ in MISC])
def test_everyday_mistakes_exit_2_with_one_line(cli, argv, fragment):
    code, _, err = cli(*argv)
    assert code == 2
    assert err.count("\n") == 1 and fragment in err and ": error: " in err, err


def test_unknown_commands_and_options_exit_2(cli):
    for argv in (["hover"], ["fly", "--speed", "3"], ["scenario"], ["scenario", "delete"], ["--colour"]):
        code, _, err = cli(*argv)
        assert code == 2 and "error:" in err.splitlines()[-1], argv


# --------------------------------------------------------------------------------------------
# --out: the data-loss cases. The workspace's sentinel and every user file must survive.
QUICK = {"fly": ["fly", "window"], "plan": ["plan", "window"], "team": ["team"],
         "tune": ["tune", "--particles", "2", "--iterations", "1", "--scenarios", "1", "--flight-time", "1"]}


@pytest.mark.parametrize("command", sorted(QUICK))
def test_out_naming_an_existing_file_is_refused(cli, command):
    code, _, err = cli(*QUICK[command], "--out", SENTINEL, "--quiet")
    assert code == 2 and "--out: " in err and f"{SENTINEL} exists and is not a folder" in err


@pytest.mark.parametrize("command", sorted(QUICK))
def test_out_under_a_file_is_refused(cli, command):
    code, _, err = cli(*QUICK[command], "--out", f"{SENTINEL}/report", "--quiet")
    assert code == 2 and "is a file, not a folder" in err and "--out" in err


@pytest.mark.parametrize("command", sorted(QUICK))
@pytest.mark.parametrize("contents", [{"summary.json": "{}", "thesis.tex": "work"}, {"notes.txt": "mine"},
                                      {".flatpilot-output": "{}", "data.csv": "1,2"}],
                         ids=["fake-summary", "user-file", "fake-marker"])
def test_out_folder_with_user_files_is_refused_and_left_alone(cli, in_workspace, command, contents):
    folder = in_workspace / f"results-{command}-{len(contents)}-{sorted(contents)[0].strip('.')}"
    folder.mkdir(exist_ok=True)
    for name, text in contents.items():
        (folder / name).write_text(text)
    code, _, err = cli(*QUICK[command], "--out", folder.name, "--quiet")
    assert code == 2 and str(folder) in err and "choose another folder" in err
    assert {p.name: p.read_text() for p in folder.iterdir()} == contents


def test_a_report_folder_a_user_added_a_file_to_is_not_replaced(cli, in_workspace):
    """A folder flatpilot made, with the marker, but also a file flatpilot did not write."""
    from flatpilot.output import claim_output_folder, record_outputs

    folder = claim_output_folder(in_workspace / "old-report")
    (folder / "summary.json").write_text("{}")
    record_outputs(folder, ["summary.json"])
    (folder / "my-analysis.ipynb").write_text("cells")
    code, _, err = cli("fly", "window", "--out", folder.name, "--quiet")
    assert code == 2 and "holds files flatpilot did not write (my-analysis.ipynb)" in err
    assert (folder / "my-analysis.ipynb").read_text() == "cells"


# --------------------------------------------------------------------------------------------
# A handful of real subprocesses: the console entry point, its streams and its exit status.
def _subprocess(args, cwd):
    return subprocess.run([sys.executable, "-m", "flatpilot.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def test_subprocess_seed_and_file_errors(workspace):
    proc = _subprocess(["fly", "--seed", "-5"], workspace)
    assert proc.returncode == 2 and "argument --seed" in proc.stderr and "Traceback" not in proc.stderr
    proc = _subprocess(["plan", "window", "--out", SENTINEL], workspace)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and SENTINEL in proc.stderr
    assert (workspace / SENTINEL).read_text() == "three years of work\n"


def test_subprocess_summary_json_folder_survives(tmp_path):
    """The reproduction: a folder with a summary.json and the user's thesis is not replaced."""
    results = tmp_path / "results"
    results.mkdir()
    (results / "summary.json").write_text("{}")
    (results / "thesis.tex").write_text("work")
    proc = _subprocess(["fly", "window", "--out", "results"], tmp_path)
    assert proc.returncode == 2 and "results" in proc.stderr and "Traceback" not in proc.stderr
    assert (results / "thesis.tex").read_text() == "work" and sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_subprocess_bad_scenario_name_writes_nowhere(tmp_path):
    scenario = tmp_path / "deep" / "s.toml"
    scenario.parent.mkdir()
    scenario.write_text(scenario_text({"": {"name": "../escaped"}}))
    proc = _subprocess(["fly", str(scenario), "--json"], scenario.parent)
    assert proc.returncode == 2 and "name: '../escaped'" in proc.stderr and proc.stdout == ""
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["deep", "s.toml"]


def test_subprocess_a_bug_is_exit_3_and_one_line(tmp_path):
    """Exit 3 is kept for bugs: a handler that raises something that is not an input error."""
    code = ("import sys, flatpilot.cli as c\n"
            "def boom(args):\n    raise ZeroDivisionError('x')\n"
            "c._COMMANDS['scenarios'] = boom\nsys.exit(c.main(['scenarios']))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3 and proc.stderr.count("\n") == 1 and "a bug in flatpilot" in proc.stderr


@pytest.mark.parametrize("command", ["scenarios", "worlds", "tune", "team"])
@pytest.mark.parametrize("exc, code, fragment", [
    (KeyboardInterrupt(), 130, "interrupted"),
    (PermissionError(13, "Permission denied", "/data/report"), 2, "error: /data/report: Permission denied"),
    (MemoryError(), 2, "error: out of memory"),
    ("infeasible", 1, "mission failed: no trajectory meets the limits"),
    ("solver", 1, "mission failed: the solver broke down"),
    ("missing", 2, "error: install the bench extra"),
    (ValueError("a bug"), 3, "internal error (a bug in flatpilot"),
], ids=["interrupt", "oserror", "memory", "infeasible", "solver", "dependency", "bug"])
def test_one_exit_code_map_for_every_subcommand(cli, monkeypatch, command, exc, code, fragment):
    """The same exception gives the same code and line from every subcommand."""
    import flatpilot.cli as cli_module
    from flatpilot.cli import team, tune
    from flatpilot.errors import InfeasibleProblem, MissingDependency, SolverError

    exc = {"infeasible": InfeasibleProblem("no trajectory meets the limits"), "solver": SolverError("the solver broke down"),
           "missing": MissingDependency("install the bench extra")}.get(exc, exc) if isinstance(exc, str) else exc

    def boom(args):
        raise exc

    monkeypatch.setitem(cli_module._COMMANDS, "scenarios", boom)
    monkeypatch.setitem(cli_module._COMMANDS, "worlds", boom)
    monkeypatch.setattr(tune, "_tune", boom)
    monkeypatch.setattr(team, "_team", boom)
    got, _, err = cli(command)
    assert got == code and err.count("\n") == 1 and fragment in err, err

"""``flatpilot sweep`` and ``flatpilot fly --replay`` from the command line, good and bad input."""

import json

import pytest

from flatpilot.cli import main

from campaign_support import HOP as SCENARIO



@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    (folder / "hop.toml").write_text(SCENARIO)
    (folder / "campaign.toml").write_text("""
[sweep]
scenario = "hop.toml"
runs = 6
seed = 2
keep_worst = 2
[sweep.vary]
wind_speed = { uniform = [0.0, 2.0] }
mass_scale = { normal = [1.0, 0.03] }
""")
    return folder


@pytest.fixture(scope="module")
def swept(campaign):
    out = campaign / "report"
    assert main(["sweep", str(campaign / "campaign.toml"), "--out", str(out), "--quiet"]) == 0
    return out


def test_sweep_writes_the_report(swept):
    summary = json.loads((swept / "summary.json").read_text())
    assert summary["runs"] == 6
    low, high = summary["success_rate_95"]
    assert low <= summary["success_rate"] <= high
    assert sum(summary["failure_modes"].values()) == 6
    assert len((swept / "runs.csv").read_text().splitlines()) == 7
    assert len(list((swept / "worst").glob("run-*.html"))) == 2
    assert "Worst runs" in (swept / "index.html").read_text()


def test_sweep_again_replaces_its_own_report(campaign, swept):
    assert main(["sweep", str(campaign / "campaign.toml"), "--out", str(swept), "--quiet", "--runs", "3"]) == 0
    assert json.loads((swept / "summary.json").read_text())["runs"] == 3


def test_replay_flies_one_run(campaign, swept, capsys):
    code = main(["fly", "--replay", str(swept), "1", "--out", str(campaign / "run1")])
    assert code in (0, 1)
    assert (campaign / "run1" / "summary.json").exists()
    assert "run 1 of" in capsys.readouterr().out


@pytest.mark.parametrize("argv, word", [
    (["sweep", "rubble", "--runs", "0"], "--runs"),
    (["sweep", "no-such-scenario"], "no-such-scenario"),
    (["sweep", "rubble", "--executor", "dask://127.0.0.1:9"], "127.0.0.1:9"),
    (["sweep", "rubble", "--executor", "threads"], "executor"),
    (["sweep", "--resume", "missing/checkpoint.json"], "checkpoint"),
    (["fly", "--replay", "nowhere", "1"], "summary.json"),
])
def test_bad_sweeps_exit_2(argv, word, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err


def test_bad_campaign_file_names_the_key(campaign, capsys):
    bad = campaign / "bad.toml"
    bad.write_text('[sweep]\nscenario = "hop.toml"\n[sweep.vary]\nwind_speed = { uniform = [3.0, 1.0] }\n')
    assert main(["sweep", str(bad), "--out", str(campaign / "never")]) == 2
    assert "wind_speed" in capsys.readouterr().err
    assert not (campaign / "never").exists()


def test_replay_bad_run_numbers(swept, capsys):
    assert main(["fly", "--replay", str(swept), "-1"]) == 2
    assert main(["fly", "--replay", str(swept), "99"]) == 2
    assert "runs 0.." in capsys.readouterr().err


def test_a_user_folder_is_never_touched(campaign, capsys):
    mine = campaign / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("work")
    assert main(["sweep", str(campaign / "campaign.toml"), "--out", str(mine)]) == 2
    assert (mine / "thesis.tex").read_text() == "work"
    assert sorted(p.name for p in mine.iterdir()) == ["thesis.tex"]

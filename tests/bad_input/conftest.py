"""Fixtures of the bad-input suite: a workspace of bad files, a snapshot of it, the CLI in-process."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from cases import SENTINEL  # the test folder is on the path (pytest's default import mode)


def _files(ws: Path):
    """Every world, map and gains file the cases reference (bad ones and good ones)."""
    from flatpilot.control import HoverPD, SE3Controller
    from flatpilot.tuning.gains import save_gains
    from flatpilot.vehicles import preset

    (ws / "folder.json").mkdir()
    (ws / "latin1.json").write_bytes('{"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "name": "caf\u00e9"}'.encode("latin-1"))
    (ws / "binary.json").write_bytes(bytes(range(256)))
    (ws / "broken.json").write_text('{"bounds": {"extents": [0, 10, 0, 6, 0, 4]},\n "blocks": [1, 2,]}\n')
    (ws / "list.json").write_text("[1, 2, 3]\n")
    (ws / "empty.json").write_text("{}\n")
    (ws / "inverted.json").write_text('{"bounds": {"extents": [0, 10, 0, 6, 0, 4]}, "blocks": [{"extents": [3, 2, 0, 1, 0, 1]}]}\n')
    (ws / "room.json").write_text('{"bounds": {"extents": [0, 10, 0, 6, 0, 4]}, "blocks": []}\n')
    (ws / "broken.toml").write_text('format = "flatpilot-world\n')
    (ws / "latin1.toml").write_bytes('format = "flatpilot-world"\nname = "caf\u00e9"\n'.encode("latin-1"))
    (ws / "latin1.map").write_bytes("type octile\nheight 1\nwidth 1\nmap\n\u00e9\n".encode("latin-1"))
    (ws / "bad_header.map").write_text("type hex\nheight 1\nwidth 1\nmap\n.\n")
    cf, hb = preset("crazyflie"), preset("hummingbird")
    save_gains(ws / "crazyflie_gains.toml", SE3Controller(cf), vehicle="crazyflie")
    save_gains(ws / "hummingbird_gains.toml", SE3Controller(hb), vehicle="hummingbird")
    save_gains(ws / "pd_gains.toml", HoverPD(cf), vehicle="crazyflie")
    good = (ws / "crazyflie_gains.toml").read_text()
    (ws / "unknown_gain.toml").write_text(good + "kq = 1.0\n")
    (ws / "no_mass_gains.toml").write_text("".join(line for line in good.splitlines(True) if not line.startswith("mass")))
    (ws / "v1_gains.toml").write_text('format = "flatpilot-gains-1"\ncontroller = "se3"\nvehicle = "crazyflie"\n[gains]\nk_x = 0.2\n')
    (ws / "corrupt_gains.toml").write_text('format = "flatpilot-gains-2"\ncontroller = \n')
    (ws / "latin1_gains.toml").write_bytes('format = "caf\u00e9"\n'.encode("latin-1"))
    (ws / "other_format.toml").write_text('format = "pid-gains"\ncontroller = "se3"\n')
    (ws / SENTINEL).write_text("three years of work\n")


@pytest.fixture(scope="session")
def workspace(tmp_path_factory):
    """A folder of bad (and a few good) input files, the user's sentinel file among them."""
    ws = tmp_path_factory.mktemp("bad-input")
    _files(ws)
    return ws


def snapshot(folder: Path) -> dict:
    """Every path under ``folder`` with a digest of its content (None for folders)."""
    return {str(p.relative_to(folder)): (None if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(folder.rglob("*"))}


@pytest.fixture
def in_workspace(workspace, monkeypatch):
    """Run in the workspace, with a fixed memory limit (the results must not depend on the machine)."""
    monkeypatch.chdir(workspace)
    monkeypatch.setenv("FLATPILOT_MEMORY_LIMIT", "8GiB")
    monkeypatch.delenv("FLATPILOT_DEBUG", raising=False)
    return workspace


@pytest.fixture
def cli(in_workspace, capsys):
    """``cli(*argv)``: run ``flatpilot`` in-process; returns (code, stdout, stderr), checking that the
    workspace is unchanged (no partial output, the sentinel intact) unless told what may appear."""

    def run(*argv, may_create=()):
        from flatpilot.cli import main

        before = snapshot(in_workspace)
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        after = snapshot(in_workspace)
        created = {k: v for k, v in after.items() if k not in before}
        assert {k: v for k, v in before.items()} == {k: after.get(k) for k in before}, "a file was changed or removed"
        assert all(any(k == m or k.startswith(m + "/") for m in may_create) for k in created), f"partial output: {created}"
        assert "Traceback" not in out + err
        return code, out, err

    return run

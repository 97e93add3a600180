"""The vendored MovingAI subset is the published files, unchanged, each with its provenance."""

import hashlib
import re
from pathlib import Path

VENDORED = Path(__file__).resolve().parents[1] / "data" / "movingai"


def test_vendored_files_match_their_recorded_hashes():
    table = dict(re.findall(r"^\| (\S+) \| \S+ \| ([0-9a-f]{64}) \|$", (VENDORED / "PROVENANCE.md").read_text(), re.M))
    present = {str(p.relative_to(VENDORED)) for p in VENDORED.glob("*d/*")}
    assert present == set(table) and len(table) == 6
    for name, digest in table.items():
        assert hashlib.sha256((VENDORED / name).read_bytes()).hexdigest() == digest, name

"""The sample campaign's outputs, pinned byte for byte.

Refactors must not change a single output byte. The hashes in
``tests/data/pinned/campaign_sha256.json`` were taken before the redesign of issue 11;
a change of the storage layout or of the report format updates them deliberately, in
the commit that makes the change. The output folder's own path (written into the
report's ``path`` fields) is replaced by ``OUT/`` before hashing.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from tests.helpers import REPO, cli_ok

PINNED = REPO / "tests" / "data" / "pinned" / "campaign_sha256.json"


@pytest.fixture(scope="module")
def campaign_out(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("campaign") / "out"
    cli_ok("campaign", REPO / "sample_logs", "-o", out, "--no-view")
    return out


def _digest(path: Path, out: Path) -> str:
    data = path.read_bytes().replace(str(out).encode() + b"/", b"OUT/")
    return hashlib.sha256(data).hexdigest()


def test_campaign_outputs_are_byte_identical_to_the_pinned_hashes(campaign_out):
    pinned = json.loads(PINNED.read_text())
    written = {p.name: _digest(p, campaign_out) for p in sorted(campaign_out.iterdir())
               if p.suffix in (".mcap", ".json", ".csv", ".md")}
    assert sorted(written) == sorted(pinned)
    changed = [name for name in pinned if written[name] != pinned[name]]
    assert changed == []

"""`fswlog repair`: what was lost is printed; bad input is one error line."""

from __future__ import annotations

from pathlib import Path

import pytest

from fswlog.mcap import read
from tests.helpers import cli, cli_ok, one_error_line
from tests.mcap.samples import write_sample


@pytest.fixture
def good(tmp_path) -> Path:
    p = tmp_path / "good.mcap"
    with open(p, "wb") as f:
        write_sample(f, n=200)
    return p


def test_existing_output_and_cli(tmp_path, good):
    out = tmp_path / "o.mcap"
    out.write_bytes(b"keep me")
    r = cli("repair", good, "-o", out)
    assert "exists" in one_error_line(r) and out.read_bytes() == b"keep me"
    r = cli("repair", good, "-o", out, "--force")
    assert r.exit_code == 0 and "nothing was lost" in r.stdout
    assert read(out).columns.keys() == read(good).columns.keys()
    r = cli("repair", tmp_path / "missing.mcap", "-o", tmp_path / "z.mcap")
    assert r.exit_code == 1 and r.stderr.startswith("error: ") and "Traceback" not in r.stderr
    assert not (tmp_path / "z.mcap").exists()


def test_a_truncated_file_names_the_loss(tmp_path, good):
    cut = tmp_path / "cut.mcap"
    raw = good.read_bytes()
    cut.write_bytes(raw[: len(raw) * 2 // 3])
    r = cli_ok("repair", cut, "-o", tmp_path / "fixed.mcap")
    assert "ends early at byte" in r.stdout
    assert cut.read_bytes() == raw[: len(raw) * 2 // 3]  # the input is not modified
    read(tmp_path / "fixed.mcap")  # valid


def test_output_option_is_required(good):
    r = cli("repair", good)
    assert r.exit_code == 2 and "Missing option '-o' / '--output'" in r.stderr

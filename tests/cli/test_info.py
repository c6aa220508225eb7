"""`fswlog info`: the text and JSON forms of fswlog.info.describe."""

from __future__ import annotations

import io
import json

from fswlog.info import describe, format_text
from tests.helpers import cli, cli_ok
from tests.mcap.samples import write_sample


def test_cli_info_text_and_json(tmp_path):
    buf = io.BytesIO()
    write_sample(buf)
    p = tmp_path / "s.mcap"
    p.write_bytes(buf.getvalue())
    assert json.loads(cli_ok("info", p, "--format", "json").stdout) == describe(p)
    assert cli_ok("info", p).stdout.strip() == format_text(describe(p))


def test_cli_info_of_a_missing_file_is_one_error_line(tmp_path):
    r = cli("info", tmp_path / "nope.mcap")
    assert r.exit_code == 1
    missing = tmp_path / "nope.mcap"
    assert r.stderr.strip() == f"error: {missing}: cannot read: No such file or directory"

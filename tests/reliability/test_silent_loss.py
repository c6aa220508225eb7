"""Issue #15: no data lost silently, no input overwritten — through the command line, with
files built by the tests."""

from __future__ import annotations

import gzip

import pytest

from tests.reliability.builders import cli, csv_text, good_csv, good_mcap, tree, weld_columns


def _with_note(n: int, stray: dict[int, str]) -> str:
    cols = weld_columns(n)
    lines = csv_text(cols).splitlines()
    out = [lines[0] + ",note"]
    for i, line in enumerate(lines[1:]):
        out.append(line + "," + stray.get(i, "ok"))
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("stray", [{99: '"tool changed'}, {99: '"a', 109: 'b"'}])
def test_stray_quote_does_not_drop_rows(tmp_path, stray):
    """Item 1: a stray quote in a text column is an error naming its line, not a log
    with rows missing."""
    src = tmp_path / "w.csv"
    src.write_text(_with_note(300, stray))
    r = cli("ingest", src, "-o", tmp_path / "w.mcap")
    assert r.exit_code == 1
    assert r.stderr.startswith(f"error: {src}: line 101: column 6: a quoted cell runs over")
    assert not (tmp_path / "w.mcap").exists()


def test_campaign_refuses_two_logs_with_one_stem(tmp_path):
    """Item 2: a.csv and a.csv.gz would write the same outputs: refused before any work."""
    d = tmp_path / "logs"
    d.mkdir()
    good_csv(d / "a.csv")
    (d / "a.csv.gz").write_bytes(gzip.compress((d / "a.csv").read_bytes()))
    good_csv(d / "b.csv", seed=1)
    r = cli("campaign", d, "-o", tmp_path / "out", "--jobs", "1")
    assert r.exit_code == 1 and "would both write this output" in r.stderr
    assert not (tmp_path / "out").exists() or tree(tmp_path / "out") == {}


def test_no_command_writes_over_its_inputs(tmp_path):
    """Item 5: --meta, --map and the sidecar experiment file are inputs too."""
    src = good_csv(tmp_path / "w.csv")
    meta = tmp_path / "w.toml"
    meta.write_text("[twin]\nK_i = 1000.0\n")
    before = meta.read_bytes()
    r = cli("ingest", src, "-o", meta, "--meta", meta, "--force")
    assert r.exit_code == 1 and "would overwrite the input" in r.stderr
    r = cli("replay", src, "-o", meta, "--force")  # the sidecar of w.csv
    assert r.exit_code == 1 and "would overwrite the input" in r.stderr
    assert meta.read_bytes() == before
    mp = tmp_path / "m.map.toml"
    mp.write_text("[columns]\n")
    r = cli("ingest", src, "-o", mp, "--map", mp, "--force")
    assert r.exit_code == 1 and "would overwrite the input" in r.stderr
    assert mp.read_text() == "[columns]\n"


def test_info_with_non_json_columns_metadata(tmp_path):
    """Item 14: non-JSON ``columns`` channel metadata is not an internal error."""
    from fswlog.info import _column_names

    assert _column_names({"columns": "[" * 3000}) is None
    assert _column_names({"columns": "not json"}) is None
    assert _column_names({"columns": '["a", "b"]'}) == ["a", "b"]
    r = cli("info", good_mcap(tmp_path))
    assert r.exit_code == 0


@pytest.mark.parametrize("value", ["9" * 5000, "[" * 3000 + "]" * 3000])
def test_huge_integers_and_deep_nesting_are_parameter_errors(tmp_path, value):
    """Item 14: in an experiment file, in --set and in MCAP metadata: exit 1, not 70."""
    from fswlog import params
    from fswlog.errors import ParameterError

    exp = tmp_path / "exp.toml"
    exp.write_text(f"[twin]\nK_i = {value}\n")
    src = good_csv(tmp_path / "w.csv")
    r = cli("ingest", src, "-o", tmp_path / "w.mcap", "--meta", exp)
    assert r.exit_code == 1 and r.stderr.startswith(f"error: {exp}: invalid TOML")
    r = cli("ingest", src, "-o", tmp_path / "w.mcap", "--set", f"twin.K_i={value}")
    assert r.exit_code == 1 and "--set twin.K_i: invalid TOML" in r.stderr
    with pytest.raises(ParameterError, match=r"\[twin\] K_i: invalid TOML"):
        params.from_metadata({"twin": {"K_i": value}})


def test_replay_keeps_the_source_attachment(tmp_path):
    """Item 11: what ``ingest --attach-source`` stored survives ``replay``."""
    from fswlog import mcap

    src = good_csv(tmp_path / "w.csv")
    assert cli("ingest", src, "-o", tmp_path / "w.mcap", "--attach-source").exit_code == 0
    r = cli("replay", tmp_path / "w.mcap", "-o", tmp_path / "r.mcap")
    assert r.exit_code == 0, r.stderr
    assert [a[0] for a in mcap.read(tmp_path / "r.mcap").attachments] == ["w.csv"]


def test_replay_rejects_what_read_rejects(tmp_path):
    """Item 12: a damaged summary (or any damage read refuses) is an error of replay too,
    and nothing is written."""
    from tests.mcap.samples import footer

    p = good_mcap(tmp_path)
    raw = bytearray(p.read_bytes())
    raw[footer(bytes(raw))[0] + 20] ^= 0x01
    p.write_bytes(bytes(raw))
    r = cli("replay", p, "-o", tmp_path / "r.mcap")
    assert r.exit_code == 1 and "summary CRC mismatch" in r.stderr
    assert not (tmp_path / "r.mcap").exists()
    assert not [x for x in tmp_path.iterdir() if x.name.startswith(".fswlog-")]


def test_csv_gz_bomb_stops_at_the_limit(tmp_path):
    """Item 13: repetitive rows that gunzip to far more than 64 × the file (and over
    256 MiB) are refused after the limit, not read into memory whole."""
    import zlib

    row = b"0.0,1.0,1000.0,8000.0,450.0\n"
    c = zlib.compressobj(9, zlib.DEFLATED, 31)
    block = row * ((16 << 20) // len(row))
    parts = [c.compress(b"time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n,"
                        b"temperature_c\n")]
    parts += [c.compress(block) for _ in range(24)]  # 384 MiB of rows
    src = tmp_path / "bomb.csv.gz"
    src.write_bytes(b"".join(parts) + c.flush())
    assert src.stat().st_size < 4 << 20
    r = cli("ingest", src, "-o", tmp_path / "b.mcap")
    assert r.exit_code == 1 and "decompression bomb" in r.stderr


def test_empty_weld_payloads_are_an_input_error(tmp_path):
    """Item 14: /weld messages without any field (empty payloads) are an error naming the
    file, not an internal error of the streaming replay."""
    from fswlog import schema
    from fswlog.mcap import Writer

    p = tmp_path / "e.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        sid = w.add_schema(schema.WELD, schema.file_descriptor_set())
        cid = w.add_channel("/weld", sid, metadata={"fswlog.role": "base"})
        w.write_messages(cid, [0, 10_000_000, 20_000_000], [b"", b"", b""])
        w.finish()
    r = cli("replay", p, "-o", tmp_path / "r.mcap")
    assert r.exit_code == 1 and r.stderr == f"error: {p}: channel /weld has no time_s field\n"


@pytest.mark.parametrize("value", ["1979-05-27", "{a = 1}", "07:32:00"])
def test_plant_values_of_other_types_are_parameter_errors(tmp_path, value):
    """Item 14: TOML dates and inline tables in [plant] (free-form scalars)."""
    from fswlog import params
    from fswlog.errors import ParameterError

    p = tmp_path / "e.toml"
    p.write_text(f"[plant]\ntc_rate = {value}\n")
    with pytest.raises(ParameterError, match=r"\[plant\] tc_rate: expected a number"):
        params.load(p)


def test_salvaged_replay_file_exports_every_row(tmp_path):
    """Item 4: a cut replay file (and its repaired copy) exports every /weld row, /replay
    empty after its loss (not cut to the shortest channel, not dropped), and a
    multi-rate signal is not held across the lost part; the loss is named per channel."""
    import numpy as np
    import pandas as pd

    src = good_csv(tmp_path / "w.csv", n=40000)
    assert cli("ingest", src, "-o", tmp_path / "w.mcap").exit_code == 0
    assert cli("replay", tmp_path / "w.mcap", "-o", tmp_path / "r.mcap").exit_code == 0
    raw = (tmp_path / "r.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(raw[: int(len(raw) * 0.7)])
    r = cli("repair", tmp_path / "cut.mcap", "-o", tmp_path / "fixed.mcap")
    assert r.exit_code == 0 and "s on /replay, " in r.stdout
    for name in ("cut.mcap", "fixed.mcap"):
        r = cli("export", tmp_path / name, "-o", tmp_path / f"{name}.csv")
        assert r.exit_code == 0, r.stderr
        assert "/replay holds " in r.stderr and "lost, not held" in r.stderr
        t = pd.read_csv(tmp_path / f"{name}.csv")
        assert len(t) == 40000 and "temperature_hat_replay_c" in t.columns
        last = int(np.flatnonzero(np.isfinite(t["temperature_hat_replay_c"]))[-1])
        assert 0 < last < 39999 and t["temperature_hat_replay_c"][last + 1:].isna().all()


def test_multi_rate_values_are_not_held_across_a_loss():
    """Item 4: a held value never bridges a dropout or a salvage gap."""
    import numpy as np

    from fswlog.dataset import WeldLog

    log = WeldLog(time_s=np.arange(0, 30, 0.01))
    log.sparse["temperature_c"] = (np.arange(0, 10, 0.1), np.full(100, 517.0))
    v, _held = log.signal("temperature_c")
    assert np.all(v[log.time_s <= 10.0] == 517.0)
    assert np.isnan(v[log.time_s > 12.0]).all()

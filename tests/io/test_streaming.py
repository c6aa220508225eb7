"""The streaming CSV reader (fswlog.io.streaming): every log it takes gives the bytes,
warnings, notes and summary of the whole-file reader; every log it does not take is read
whole, with the same result or error. Small pyarrow blocks make each log many batches,
so the state carried across batch boundaries is exercised."""

from __future__ import annotations

import gzip
import warnings
from pathlib import Path

import numpy as np
import pytest

from fswlog.errors import FswlogWarning, InputError
from fswlog.ingest import ingest
from fswlog.io import plan_table, streaming
from tests.helpers import DATA, write_canonical_csv

REPO = Path(__file__).resolve().parents[2]
SAMPLE_LOGS = sorted((REPO / "sample_logs").glob("*.csv.gz"))


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of a few dozen rows, reads of 1000 bytes, a small head."""
    monkeypatch.setattr(streaming, "STREAM_BLOCK_BYTES", 2048)
    monkeypatch.setattr(streaming, "READ_BYTES", 1000)
    monkeypatch.setattr(streaming, "HEAD_BYTES", 1 << 17)


def both(monkeypatch, src: Path, tmp: Path, **kw):
    """Ingest *src* read whole and streamed: (bytes, warnings, summary, streamed) each, or
    the error text."""
    out = {}
    for mode, least in (("whole", 1 << 62), ("stream", 0)):
        monkeypatch.setattr(streaming, "STREAM_MIN_BYTES", least)
        (tmp / mode).mkdir(exist_ok=True)
        dst = tmp / mode / "out.mcap"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                res = ingest(str(src), str(dst), force=True, **kw)
            except InputError as err:
                out[mode] = ("error", str(err))
                continue
        texts = [str(w.message) for w in caught if issubclass(w.category, FswlogWarning)]
        lines = [x.replace(f"{tmp / mode}", "") for x in res.summary_lines()]
        out[mode] = (dst.read_bytes(), texts, lines, res.streamed)
    assert not out["whole"][-1] if out["whole"][0] != "error" else True
    return out["whole"], out["stream"]


def same(monkeypatch, src, tmp, *, streamed=True, **kw):
    whole, stream = both(monkeypatch, src, tmp, **kw)
    assert stream[:3] == whole[:3]
    if whole[0] != "error":
        assert stream[3] is streamed
    return whole


def _write(path: Path, header: list[str], cols: list[list[str]], *, end: str = "\n",
           pre: str = "") -> Path:
    lines = [",".join(header)] + [",".join(row) for row in zip(*cols, strict=True)]
    path.write_text(pre + end.join(lines) + end, encoding="utf-8", newline="")
    return path


def _plausibility_log(path: Path, n: int = 4000) -> Path:
    """A log with zero stretches of speed and force (across block boundaries), a
    thermocouple at 10 Hz with a 3 s dropout, negative torque (folded), unmapped numeric
    and text columns (the text only late) and a trailing empty column."""
    rng = np.random.default_rng(7)
    t = np.arange(n) * 0.001
    speed = rng.normal(1000, 3, n)
    speed[300:1000] = 0.0  # 0.7 s standing
    speed[2000:2100] = 0.0  # too short
    speed[1500] = np.nan
    force = rng.normal(8300, 20, n)
    force[2500:3200] = 0.0
    torque = -np.abs(rng.normal(110, 2, n))
    temp = np.full(n, np.nan)
    temp[::100] = rng.normal(450, 5, len(temp[::100]))
    temp[500:3600] = np.nan  # dropout of 3.1 s
    cols = [t, torque, speed, force, temp]
    text = [""] * n
    text[3900] = "tool changed"
    rows = [[("" if np.isnan(v) else repr(float(v))) for v in c] for c in cols]
    rows.append([repr(float(x)) for x in rng.normal(0, 1, n)])
    rows.append(text)
    rows.append([""] * n)
    header = ["time_s", "spindle_torque_nm", "spindle_speed_rpm", "axial_force_n",
              "temperature_c", "aux", "note", ""]
    return _write(path, header, rows)


def test_the_sample_logs_stream_to_the_same_bytes(monkeypatch, tmp_path, small_blocks):
    for src in SAMPLE_LOGS[:4]:
        same(monkeypatch, src, tmp_path)


def test_fixtures_and_canonical_logs(monkeypatch, tmp_path, small_blocks):
    same(monkeypatch, DATA / "raw" / "canonical.csv", tmp_path)
    same(monkeypatch, DATA / "raw" / "canonical.csv.gz", tmp_path)
    src = tmp_path / "all.csv"
    write_canonical_csv(src, n=3000)
    same(monkeypatch, src, tmp_path)


def test_plausibility_warnings_across_blocks(monkeypatch, tmp_path, small_blocks):
    whole = same(monkeypatch, _plausibility_log(tmp_path / "p.csv"), tmp_path)
    text = "\n".join(whole[1])
    assert "spindle_speed_rpm is 0 over t = 0.3 s to 0.999 s" in text
    assert "axial_force_n is 0 over" in text
    assert "temperature_c has no sample over" in text
    notes = "\n".join(whole[2])
    assert "negative sign convention folded" in notes
    assert "/weld/extra (unmapped, kept): aux, note" in notes


def test_gzip_semicolons_units_comments_and_crlf(monkeypatch, tmp_path, small_blocks):
    raw = _plausibility_log(tmp_path / "p.csv").read_bytes()
    gz = tmp_path / "p.csv.gz"
    gz.write_bytes(gzip.compress(raw, mtime=0))
    same(monkeypatch, gz, tmp_path)
    n = 2000
    t = [f"{k * 0.001:.3f}".replace(".", ",") for k in range(n)]
    rows = [t, ["110,5"] * n, ["1000"] * n, [f"8300,{k % 10}" for k in range(n)]]
    header = ["time_s", "spindle_torque_nm", "spindle_speed_rpm", "axial_force_n"]
    src = tmp_path / "de.csv"
    src.write_text("# Versuch 11\r\nAnlage:\tKUKA\r\n" + ";".join(header) + "\r\n" + "".join(
        ";".join(r) + "\r\n" for r in zip(*rows, strict=True)), encoding="utf-8", newline="")
    whole = same(monkeypatch, src, tmp_path)
    assert any("delimiter ';'" in line for line in whole[2])
    whole = same(monkeypatch, DATA / "raw" / "foreign_de.csv", tmp_path,
                 mapping=str(DATA / "raw" / "foreign_de.map.toml"))
    assert any("kN" in line for line in whole[2])


def test_a_utf8_bom_and_text_beyond_ascii(monkeypatch, tmp_path, small_blocks):
    src = tmp_path / "b.csv"
    n = 1500
    rows = [[repr(k * 0.01) for k in range(n)], ["1.0"] * n, ["2.0"] * n, ["8300.0"] * n,
            ["Schweißen läuft"] * n]
    _write(src, ["time_s", "spindle_torque_nm", "spindle_speed_rpm", "axial_force_n",
                 "Kommentar"], rows, pre="\ufeff")
    same(monkeypatch, src, tmp_path)


def test_a_last_line_cut_short(monkeypatch, tmp_path, small_blocks):
    src = tmp_path / "cut.csv"
    n = 1500
    text = "time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n\n" + "".join(
        f"{k * 0.01!r},1.0,2.0,8300.5\n" for k in range(n)) + f"{n * 0.01!r},1.0,2.0,83."
    src.write_text(text)
    whole = same(monkeypatch, src, tmp_path)
    assert any("cut short" in w for w in whole[1])


@pytest.mark.parametrize("change, why", [
    (lambda lines: lines.insert(700, ""), "a blank line"),
    (lambda lines: lines.__setitem__(700, lines[700] + ',"x"'), "a quote"),
    (lambda lines: lines.__setitem__(700, lines[700].replace("2.0", "2.0\x00")), "NUL"),
])
def test_what_the_stream_does_not_take_is_read_whole(monkeypatch, tmp_path, small_blocks,
                                                     change, why):
    src = tmp_path / "x.csv"
    n = 1500
    lines = ["time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n,note"] + [
        f"{k * 0.01!r},1.0,2.0,8300.5," for k in range(n)]
    change(lines)
    src.write_text("\n".join(lines) + "\n")
    same(monkeypatch, src, tmp_path, streamed=False)
    assert plan_table(src) is None, why


def test_cp1252_and_a_force_in_kn_are_read_whole(monkeypatch, tmp_path, small_blocks):
    n = 1500
    src = tmp_path / "cp.csv"
    src.write_bytes(("time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n,T [°C]\n"
                     + "".join(f"{k * 0.01!r},1.0,2.0,8.3,450\n" for k in range(n))
                     ).encode("cp1252"))
    same(monkeypatch, src, tmp_path, streamed=False)


@pytest.mark.parametrize("bad, message", [
    (lambda k: f"{0.01 * (k if k != 900 else 800)!r},1.0,2.0,8300.5", "time goes backwards"),
    (lambda k: f"{k * 0.01!r},1.0,{'x' if k == 1200 else '2.0'},8300.5", "text 'x'"),
    (lambda k: f"{k * 0.01!r},1.0,2.0" if k == 1000 else f"{k * 0.01!r},1.0,2.0,8300.5",
     "3 fields"),
])
def test_errors_name_the_line_as_read_whole(monkeypatch, tmp_path, small_blocks, bad,
                                            message):
    src = tmp_path / "e.csv"
    src.write_text("time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n\n"
                   + "".join(bad(k) + "\n" for k in range(1500)))
    whole, stream = both(monkeypatch, src, tmp_path)
    assert whole[0] == "error" and message in whole[1]
    assert stream == whole


def test_a_file_that_changes_between_the_passes(tmp_path, monkeypatch, small_blocks):
    """Pass 2 reads the rows pass 1 checked from its copy; without the copy (read once,
    or not written) it parses the file again and refuses a file that changed."""
    monkeypatch.setattr(streaming, "STREAM_MIN_BYTES", 0)
    src = tmp_path / "c.csv"
    write_canonical_csv(src, n=1000)
    plan = plan_table(src)
    assert plan is not None and plan.n_rows == 1000 and plan.spill is not None
    write_canonical_csv(src, n=900)
    assert sum(len(b.time_s) for b in plan.blocks(256)) == 1000  # the copy
    assert plan.spill is None
    with pytest.raises(InputError, match="changed while it was read"):
        list(plan.blocks(256))


def test_without_a_spill_file_pass_2_parses_again(tmp_path, monkeypatch, small_blocks):
    monkeypatch.setattr(streaming, "STREAM_MIN_BYTES", 0)
    src = tmp_path / "c.csv"
    write_canonical_csv(src, n=1000)
    whole = streaming.plan_csv(str(src), spill=False)
    kept = streaming.plan_csv(str(src), spill_dir=str(tmp_path))
    assert whole is not None and whole.spill is None and kept is not None
    assert [p.name for p in tmp_path.iterdir()] == ["c.csv"]  # the copy has no name
    for a, b in zip(whole.blocks(300), kept.blocks(300), strict=True):
        np.testing.assert_array_equal(a.time_s, b.time_s)
        assert a.signals.keys() == b.signals.keys()
        for k in a.signals:
            np.testing.assert_array_equal(a.signals[k], b.signals[k])


def test_blocks_hold_every_row_once(tmp_path, monkeypatch, small_blocks):
    monkeypatch.setattr(streaming, "STREAM_MIN_BYTES", 0)
    src = tmp_path / "c.csv"
    cols = write_canonical_csv(src, n=2000)
    plan = plan_table(src)
    assert plan is not None
    blocks = list(plan.blocks(300))
    assert [len(b.time_s) for b in blocks] == [300] * 6 + [200]
    t = np.concatenate([b.time_s for b in blocks])
    np.testing.assert_array_equal(t, cols["time_s"])
    f = np.concatenate([b.signals["axial_force_n"] for b in blocks])
    np.testing.assert_array_equal(f, cols["axial_force_n"])


def test_a_streamed_ingest_imports_no_pandas(tmp_path):
    import subprocess
    import sys

    src = tmp_path / "w.csv"
    write_canonical_csv(src, n=2000)
    code = ("import sys\nfrom fswlog.io import streaming\nstreaming.STREAM_MIN_BYTES = 0\n"
            "from fswlog.ingest import ingest\n"
            f"r = ingest({str(src)!r}, {str(tmp_path / 'w.mcap')!r})\n"
            "print(r.streamed, 'pandas' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=tmp_path)
    assert out.stdout.split() == ["True", "False"]

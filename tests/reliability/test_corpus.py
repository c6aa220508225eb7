"""A corpus of bad inputs for every reader and command, and the "nothing lost" rules.

Weld logs come from real-time systems that crash, WLAN links that drop and spreadsheets
edited by hand. For each bad input fswlog must answer with ONE clear line on stderr
(``error: FILE: PLACE: what is wrong``), a non-zero exit code, no traceback, no output
file (partial or temporary), and the input untouched (every file in the test folder is
hashed before and after). Implausible but possible data (a standing spindle, a lifted
tool, a thermocouple gap, force in kN labelled N) is a warning, never an error, and
still ingests, replays and reports. A truncated MCAP is salvaged: ``replay``, ``report``
and ``export`` keep every complete chunk and warn about the lost part.

Every input is built in tmp_path (see builders.py). The commands run in
this process through click's CliRunner (fast); ``test_real_process`` runs two of them as
real processes to check what a shell sees. docs/bad-input.md is the user-facing table of
the same cases.

Unreadable files: as root, ``chmod 000`` does not stop reads, so
``test_unreadable_file`` makes ``open()`` raise PermissionError for that one path
(monkeypatch) — the error the operating system gives a normal user — and, when not run
as root, also tries a real ``chmod 000``.
"""

from __future__ import annotations

import builtins
import gzip
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from fswlog import dataset
from tests.reliability.builders import (
    TWIN_HEADER,
    assert_nothing_left,
    chunk_indexes,
    cli,
    csv_text,
    error_line,
    foreign_mcap,
    good_csv,
    good_mcap,
    temp_files,
    tree,
    warning_lines,
    weld_columns,
    write,
)

pytestmark = pytest.mark.filterwarnings("ignore::fswlog.errors.FswlogWarning")

#: Rows of the multi-chunk log (1 kHz, 40 s: several chunks per channel).
BIG_ROWS = 40_000


@pytest.fixture(scope="module")
def big(tmp_path_factory) -> bytes:
    """Bytes of an ingested 40 s, 1 kHz weld with a 10 Hz thermocouple (many chunks)."""
    d = tmp_path_factory.mktemp("big")
    src = write(d / "big.csv", csv_text(weld_columns(BIG_ROWS, 0.001, tc_every=100)))
    r = cli("ingest", src, "-o", d / "big.mcap")
    assert r.exit_code == 0, r.output
    raw = (d / "big.mcap").read_bytes()
    assert len([c for c in chunk_indexes(raw)]) >= 6
    return raw


# --- the corpus: (command line, what the error line must say) -------------------------------


@dataclass
class Bad:
    """One bad input: *make(tmp, big)* writes it and returns the command line and the
    texts the error line must hold (the file, the place, what is wrong)."""

    name: str
    make: Callable[[Path, bytes], tuple[list, list[str]]]
    allow: tuple[str, ...] = ()
    exit_code: int = 1


CORPUS: list[Bad] = []
REPORT_SUMMARY = (r"^\d+ file\(s\) failed",)


def bad(name: str, *, allow: tuple[str, ...] = (), exit_code: int = 1):
    def deco(fn):
        CORPUS.append(Bad(name, fn, allow, exit_code))
        return fn
    return deco


def _csv_with(tmp: Path, name: str, text: str | bytes) -> Path:
    return write(tmp / name, text)


def _rows(n: int = 40, **kw) -> list[str]:
    return csv_text(weld_columns(n, **kw)).splitlines()


def _ingest(src: Path, tmp: Path, *extra) -> list:
    return ["ingest", src, "-o", tmp / "out.mcap", *extra]


# MCAP -----------------------------------------------------------------------------------


@bad("mcap: 30-byte file (export)")
def _(tmp, big):
    p = write(tmp / "cut.mcap", big[:30])
    return ["export", p, "-o", tmp / "out.csv"], [
        str(p), "is truncated at byte 8 before any complete data"]


@bad("mcap: 30-byte file (report)", allow=REPORT_SUMMARY)
def _(tmp, big):
    p = write(tmp / "cut.mcap", big[:30])
    return ["report", "rmspe", p], [str(p), "is truncated at byte 8 before any complete data"]


@bad("mcap: flipped byte inside a compressed chunk (CRC)")
def _(tmp, big):
    raw = bytearray(big)
    ci = chunk_indexes(big)[3]
    data_start = ci.chunk_start_offset + ci.chunk_length - ci.compressed_size
    raw[data_start + ci.compressed_size // 2] ^= 0x5A
    p = write(tmp / "flip.mcap", bytes(raw))
    return ["replay", p, "-o", tmp / "out.mcap"], [
        f"{p}: record at byte {ci.chunk_start_offset}: chunk CRC mismatch: the file is corrupt"]


@bad("mcap: flipped byte near a compressed chunk's end (export)")
def _(tmp, big):
    """Here zstd's own frame check may see it before the CRC does: same answer."""
    raw = bytearray(big)
    ci = chunk_indexes(big)[-2]
    raw[ci.chunk_start_offset + ci.chunk_length - 20] ^= 0x01
    p = write(tmp / "flip.mcap", bytes(raw))
    return ["export", p, "-o", tmp / "out.csv"], [
        f"{p}: record at byte {ci.chunk_start_offset}: ", ": the file is corrupt"]


@bad("mcap: 0-byte file (info)")
def _(tmp, big):
    p = write(tmp / "empty.mcap", b"")
    return ["info", p], [f"{p}: is empty (0 bytes), not an MCAP file"]


@bad("mcap: a CSV named .mcap")
def _(tmp, big):
    p = write(tmp / "weld.mcap", TWIN_HEADER + "\n0,1,1,1\n")
    return ["replay", p, "-o", tmp / "out.mcap"], [
        f"{p}: is not an MCAP file (bad magic bytes at byte 0)"]


@bad("mcap: a folder named .mcap")
def _(tmp, big):
    (tmp / "dir.mcap").mkdir()
    return ["export", tmp / "dir.mcap", "-o", tmp / "out.csv"], [
        f"{tmp / 'dir.mcap'}: is a directory, not an MCAP file"]


@bad("mcap: missing file")
def _(tmp, big):
    return ["replay", tmp / "nope.mcap", "-o", tmp / "out.mcap"], [
        f"{tmp / 'nope.mcap'}: cannot read: No such file or directory"]


@bad("mcap: /weld channel of another schema")
def _(tmp, big):
    p = foreign_mcap(tmp / "acme.mcap", weld_schema="acme.Weld")
    return ["export", p, "-o", tmp / "out.csv"], [
        f"{p}: channel /weld has schema 'acme.Weld', not fswlog.WeldSample"]


@bad("mcap: /weld channel in JSON encoding")
def _(tmp, big):
    p = foreign_mcap(tmp / "acme.mcap", weld_encoding="json")
    return ["replay", p, "-o", tmp / "out.mcap"], [
        f"{p}: channel /weld has message encoding 'json'"]


@bad("mcap: protobuf payload that is not a WeldSample (corrupt wire format)")
def _(tmp, big):
    p = foreign_mcap(tmp / "acme.mcap", payload=lambda i, d: b"\xff\xff\xff" if i == 7 else d)
    return ["export", p, "-o", tmp / "out.csv"], [
        f"{p}: channel '/weld': undecodable message"]


@bad("mcap: protobuf payload that does not match the schema (packed where a double is)",
     allow=REPORT_SUMMARY)
def _(tmp, big):
    from fswlog import schema

    extra = schema.message_class(schema.EXTRA)
    p = foreign_mcap(tmp / "acme.mcap", payload=lambda i, d: extra(
        time_s=i * 0.01, values=[1.0, 2.0]).SerializeToString())
    return ["report", "rmspe", p], [
        f"{p}: channel '/weld': field 'spindle_torque_nm' (field 2) is encoded as a "
        "length-delimited field, but schema fswlog.WeldSample says double"]


@bad("mcap: /weld time going backwards (another tool)")
def _(tmp, big):
    from fswlog import schema

    cls = schema.message_class(schema.WELD)
    p = foreign_mcap(tmp / "acme.mcap", payload=lambda i, d: cls(
        time_s=0.05 if i == 8 else i * 0.01, spindle_torque_nm=20.0, spindle_speed_rpm=1000.0,
        axial_force_n=8000.0).SerializeToString())
    return ["export", p, "-o", tmp / "out.csv"], [
        f"{p}: channel /weld, message 9: time_s is not strictly increasing: t = 0.05 s after "
        "t = 0.07 s"]


@bad("mcap: no /weld channel at all")
def _(tmp, big):
    from mcap.writer import Writer

    p = tmp / "other.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start()
        c = w.register_channel("/imu", "json", 0)
        w.add_message(c, log_time=0, publish_time=0, data=b"{}")
        w.finish()
    return ["replay", p, "-o", tmp / "out.mcap"], [
        f"{p}: has no /weld channel: not an fswlog weld log (channels found: /imu)"]


# CSV and friends ------------------------------------------------------------------------


@bad("csv: empty time cell")
def _(tmp, big):
    rows = _rows()
    rows[6] = "," + rows[6].split(",", 1)[1]
    src = _csv_with(tmp, "w.csv", "\n".join(rows) + "\n")
    return _ingest(src, tmp), [f"{src}: line 7, column 'time_s': time_s is empty"]


@bad("csv: NaN time")
def _(tmp, big):
    rows = _rows()
    rows[6] = "nan," + rows[6].split(",", 1)[1]
    src = _csv_with(tmp, "w.csv", "\n".join(rows) + "\n")
    return _ingest(src, tmp), [
        f"{src}: line 7, column 'time_s': time_s is not a finite number (nan)"]


@bad("csv: text in a number column")
def _(tmp, big):
    rows = _rows()
    f = rows[5].split(",")
    f[1] = "n/a"
    rows[5] = ",".join(f)
    src = _csv_with(tmp, "w.csv", "\n".join(rows) + "\n")
    return _ingest(src, tmp), [
        f"{src}: line 6, column 'spindle_torque_nm': text 'n/a' in a number column"]


@bad("csv: duplicate timestamp")
def _(tmp, big):
    rows = _rows()
    rows[7] = rows[6].split(",", 1)[0] + "," + rows[7].split(",", 1)[1]
    src = _csv_with(tmp, "w.csv", "\n".join(rows) + "\n")
    return _ingest(src, tmp), [
        f"{src}: line 8, column 'time_s': duplicate time: t = 0.05 s here after t = 0.05 s "
        "on line 7"]


@bad("csv: non-monotonic timestamps")
def _(tmp, big):
    rows = _rows()
    rows[7], rows[8] = rows[8], rows[7]
    src = _csv_with(tmp, "w.csv", "\n".join(rows) + "\n")
    return _ingest(src, tmp), [f"{src}: line 9, column 'time_s': time goes backwards"]


@bad("csv: gapped timestamps, replayed")
def _(tmp, big):
    rows = _rows(200)
    src = _csv_with(tmp, "gap.csv", "\n".join(rows[:51] + rows[81:]) + "\n")
    out = tmp / "gap.mcap"
    assert cli("ingest", src, "-o", out).exit_code == 0  # ingest accepts it
    return ["replay", out, "-o", tmp / "out.mcap"], [
        f"{out}: timestamps are not uniform at the sample period 0.01 s",
        "worst step 0.31 s at t = 0.49 s (row 50 → 51)", "use --resample"]


@bad("csv: gap too long to resample")
def _(tmp, big):
    rows = _rows(100)
    src = _csv_with(tmp, "gap.csv", "\n".join(rows) + "\n1000000.0,20,1000,8000,\n")
    out = tmp / "gap.mcap"
    assert cli("ingest", src, "-o", out).exit_code == 0
    return ["replay", out, "-o", tmp / "out.mcap", "--resample"], [
        f"{out}: cannot resample: 1e+06 s at the sample period 0.01 s would be 1e+08 rows "
        "from 101; the longest gap is 999999 s at t = 0.99 s (row 100 → 101)"]


@bad("csv: missing required column")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", "time_s,spindle_torque_nm,spindle_speed_rpm\n0,1,1\n")
    return _ingest(src, tmp), [f"{src}: missing required signal axial_force_n",
                               "columns found: 'time_s', 'spindle_torque_nm'"]


@bad("csv: unknown unit")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", "time_s,spindle_torque_nm,spindle_speed_rpm,"
                                  "axial_force_n [furlong]\n0,1,1,1\n")
    return _ingest(src, tmp), [
        f"{src}: column 'axial_force_n [furlong]': unknown force unit 'furlong'"]


@bad("csv: 0-byte file")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", b"")
    return _ingest(src, tmp), [f"{src}: is empty (0 bytes)"]


@bad("csv: a directory")
def _(tmp, big):
    (tmp / "logs.csv").mkdir()
    return _ingest(tmp / "logs.csv", tmp), [f"{tmp / 'logs.csv'}: is a directory"]


@bad("csv: binary file named .csv")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", bytes(range(256)) * 8)
    return _ingest(src, tmp), [
        f"{src}: line 1: binary data, not a text CSV: NUL byte at byte offset 0"]


@bad("csv: MCAP bytes named .csv")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", big[:4096])
    return _ingest(src, tmp), [f"{src}: line ", "binary data, not a text CSV", "byte offset"]


@bad("csv: huge line without a line break")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", "time_s," + "x" * (2 << 20))
    return _ingest(src, tmp), [
        f"{src}: line 1: line is longer than 1 MiB without a line break"]


@bad("csv: a row with too few fields")
def _(tmp, big):
    rows = _rows()
    rows[9] = "0.085,20,1000"
    src = _csv_with(tmp, "w.csv", "\n".join(rows) + "\n")
    return _ingest(src, tmp), [f"{src}: line 10: 3 fields but the header (line 1) has 5"]


@bad("csv: neither UTF-8 nor cp1252")
def _(tmp, big):
    # Latin-1/cp1252 text is read since issue #12; a byte cp1252 does not define is not
    src = _csv_with(tmp, "w.csv", (TWIN_HEADER + ",T [°C]\n0,1,1,1,1\n").encode("latin-1")
                    + b"\x81\n")
    return _ingest(src, tmp), [f"{src}: line 3: neither UTF-8 nor cp1252 text (binary data?): "
                               f"invalid byte 0x81"]


@bad("csv: broken UTF-16 text")
def _(tmp, big):
    # UTF-16 with a byte-order mark is read since issue #12; a lone surrogate is refused
    src = _csv_with(tmp, "w.csv", (TWIN_HEADER + "\n0,1,1,1\n").encode("utf-16")
                    + b"\x00\xd8\n\x00")
    return _ingest(src, tmp), [f"{src}: broken UTF-16 text: "]


@bad("csv.gz: not gzip data")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv.gz", TWIN_HEADER + "\n0,1,1,1\n")
    return _ingest(src, tmp), [f"{src}: is named .gz but is not gzip data"]


@bad("csv.gz: cut short")
def _(tmp, big):
    z = gzip.compress(csv_text(weld_columns(500)).encode())
    src = _csv_with(tmp, "w.csv.gz", z[: len(z) // 2])
    return _ingest(src, tmp), [f"{src}: corrupt gzip data"]


@bad("csv: controller_active other than 0/1")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", TWIN_HEADER + ",controller_active\n0,1,1,1,0\n0.1,1,1,1,2\n")
    return _ingest(src, tmp), [
        f"{src}: line 3, column 'controller_active': controller_active must be 0 or 1, not 2.0"]


@bad("csv: header only")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", TWIN_HEADER + "\n")
    return _ingest(src, tmp), [f"{src}: no data rows after the header (line 1)"]


@bad("csv: duplicate column header")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", TWIN_HEADER + ",axial_force_n\n0,1,1,1,1\n")
    return _ingest(src, tmp), [f"{src}: duplicate column header 'axial_force_n'"]


@bad("csv: time in a unit too large for MCAP (1e300 s)")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", TWIN_HEADER + "\n0,20,1000,8000\n1e300,20,1000,8000\n")
    return _ingest(src, tmp), [f"{src}: column 'time_s': time_s spans 1e+300 s",
                               "is the time column in seconds?"]


@bad("raw: unknown file type")
def _(tmp, big):
    src = _csv_with(tmp, "w.xlsx", b"PK\x03\x04")
    return _ingest(src, tmp), [f"{src}: unknown file type .xlsx"]


@bad("parquet: not Parquet")
def _(tmp, big):
    src = _csv_with(tmp, "w.parquet", b"PAR1" + b"\x00garbage" * 64)
    return _ingest(src, tmp), [f"{src}: not a readable Parquet file"]


@bad("mat: not MATLAB")
def _(tmp, big):
    src = _csv_with(tmp, "w.mat", b"MATLAB 5.0 MAT-file" + b"\x07" * 200)
    return _ingest(src, tmp), [f"{src}: not a readable MATLAB file"]


@bad("mf4: not MDF")
def _(tmp, big):
    src = _csv_with(tmp, "w.mf4", TWIN_HEADER + "\n0,1,1,1\n")
    return _ingest(src, tmp), [f"{src}: not an MF4/MDF file"]


@bad("mf4: cut short (the logger crashed)")
def _(tmp, big):
    """asammdf's half-built object once printed a traceback from its __del__."""
    pytest.importorskip("asammdf")
    from tests.helpers import DATA

    raw = (DATA / "raw" / "foreign.mf4").read_bytes()
    src = _csv_with(tmp, "w.mf4", raw[: len(raw) // 2])
    return _ingest(src, tmp), [f"{src}: not a readable MF4/MDF file"]


@bad("map: source header not in the file")
def _(tmp, big):
    src = good_csv(tmp / "w.csv", n=20)
    m = write(tmp / "w.map.toml", '[columns]\naxial_force_n = "Kraft [kN]"\n')
    return _ingest(src, tmp, "--map", m), [
        f"{m}: [columns] axial_force_n: source header 'Kraft [kN]' is not a column of {src}"]


# experiment TOML -------------------------------------------------------------------------

TOML_CASES = [
    ("unknown key", "[twin]\nK_q = 1\n", "[twin] K_q: unknown key; known keys are friction"),
    ("unknown section", "[twins]\nK_i = 1\n", "[twins]: unknown section"),
    ("wrong type", '[twin]\nK_i = "fast"\n', "[twin] K_i: expected a number, got str 'fast'"),
    ("wrong type (bool)", '[controller]\nenabled = "yes"\n',
     "[controller] enabled: expected true or false, got str 'yes'"),
    ("negative gain", "[twin]\nK_p = -0.1\n",
     "[twin] K_p: must be ≥ 0 (a negative gain is not allowed), got -0.1"),
    ("n_min > n_max", "[controller]\nn_min_rpm = 3000\nn_max_rpm = 400\n",
     "[controller] n_max_rpm: must be ≥ n_min_rpm (3000), got 400.0"),
    ("sample period 0", "[experiment]\nsample_period_s = 0\n",
     "[experiment] sample_period_s: must be > 0, got 0.0"),
    ("sample period < 0", "[experiment]\nsample_period_s = -0.001\n",
     "[experiment] sample_period_s: must be > 0, got -0.001"),
    ("T_init above T_m", "[twin]\nT_init_c = 700\n",
     "[twin] T_init_c: must lie in [T_inf_c, T_m_c] = [25, 588] °C, got 700.0"),
    ("unknown alloy", '[experiment]\nalloy = "EN AW-7075"\n',
     "[experiment] alloy: unknown alloy 'EN AW-7075'; known alloys are"),
    ("NaN", "[twin]\nK_i = nan\n", "[twin] K_i: must be finite, got nan"),
    ("not TOML", "[twin\nK_i = 1\n", "invalid TOML: "),
]


def _toml_case(label: str, text: str, expect: str, command: str):
    def make(tmp, big):
        meta = write(tmp / "exp.toml", text)
        if command == "ingest":
            return _ingest(good_csv(tmp / "w.csv", n=20), tmp, "--meta", meta), [
                f"{meta}: {expect}"]
        mcap = good_mcap(tmp, n=20)
        return ["replay", mcap, "-o", tmp / "out.mcap", "--meta", meta], [f"{meta}: {expect}"]
    CORPUS.append(Bad(f"toml ({command}): {label}", make))


for _label, _text, _expect in TOML_CASES:
    _toml_case(_label, _text, _expect, "ingest")
_toml_case(*TOML_CASES[5], "replay")
_toml_case(*TOML_CASES[8], "replay")


@bad("--set: negative gain")
def _(tmp, big):
    mcap = good_mcap(tmp, n=20)
    return ["replay", mcap, "-o", tmp / "out.mcap", "--set", "twin.K_i=-1"], [
        "--set: [twin] K_i: must be ≥ 0 (a negative gain is not allowed), got -1.0"]


@bad("--set: unknown key")
def _(tmp, big):
    src = good_csv(tmp / "w.csv", n=20)
    return _ingest(src, tmp, "--set", "twin.Ki=800"), [
        "--set 'twin.Ki=800': unknown key 'Ki' in [twin]"]


# other commands -------------------------------------------------------------------------


@bad("export: unknown output format")
def _(tmp, big):
    mcap = good_mcap(tmp, n=20)
    return ["export", mcap, "-o", tmp / "out.xlsx"], [
        f"{tmp / 'out.xlsx'}: unknown export format '.xlsx'; use .csv or .parquet"]


@bad("export: output is the input (even with --force)")
def _(tmp, big):
    src = good_csv(tmp / "w.csv", n=20)
    return ["export", src, "-o", src, "--force"], [
        f"{src}: output would overwrite the input {src}"]


@bad("view --save: output is the input (even with --force)")
def _(tmp, big):
    mcap = good_mcap(tmp, n=20)
    return ["view", mcap, "--save", mcap, "--force"], [
        f"{mcap}: output would overwrite the input {mcap}"]


@bad("ingest: output folder missing")
def _(tmp, big):
    src = good_csv(tmp / "w.csv", n=20)
    return ["ingest", src, "-o", tmp / "nope" / "w.mcap"], [
        f"{tmp / 'nope' / 'w.mcap'}: output folder {tmp / 'nope'} does not exist"]


@bad("replay: a single row")
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", TWIN_HEADER + "\n0,20,1000,8000\n")
    mcap = tmp / "w.mcap"
    assert cli("ingest", src, "-o", mcap).exit_code == 0
    return ["replay", mcap, "-o", tmp / "out.mcap"], [
        f"{mcap}: needs at least two samples to know its sample period"]


@bad("report: no thermocouple", allow=REPORT_SUMMARY)
def _(tmp, big):
    src = _csv_with(tmp, "w.csv", "\n".join(
        ",".join(r.split(",")[:4]) for r in _rows(50)) + "\n")
    mcap = tmp / "w.mcap"
    assert cli("ingest", src, "-o", mcap).exit_code == 0
    return ["report", "rmspe", mcap], [
        f"{mcap}: has no thermocouple signal temperature_c"]


@bad("report: missing path", allow=REPORT_SUMMARY)
def _(tmp, big):
    return ["report", "steps", tmp / "nope.mcap"], [f"{tmp / 'nope.mcap'}: no such file"]


@bad("campaign: folder without weld logs")
def _(tmp, big):
    (tmp / "logs").mkdir()
    write(tmp / "logs" / "notes.txt.md", "nothing here")
    return ["campaign", tmp / "logs", "-o", tmp / "out", "-j", "1"], [
        f"{tmp / 'logs'}: holds no weld logs"]


@bad("campaign: a file instead of a folder")
def _(tmp, big):
    src = good_csv(tmp / "w.csv", n=20)
    return ["campaign", src, "-o", tmp / "out", "-j", "1"], [
        f"{src}: is not a folder of weld logs"]


@bad("simulate: bad experiment file")
def _(tmp, big):
    meta = write(tmp / "e.toml", "[controller]\nenabled = true\n")
    return ["simulate", "--experiment", meta, "-o", tmp / "sim"], [
        f"{meta}: [controller] T_set_c: a closed-loop simulation needs a set point"]


@bad("simulate: unknown [plant] key")
def _(tmp, big):
    meta = write(tmp / "e.toml", "[plant]\ntc_rate = 10\n")
    return ["simulate", "--experiment", meta, "-o", tmp / "sim"], [
        f"{meta}: [plant] tc_rate: unknown key"]


@bad("simulate: more samples than memory holds")
def _(tmp, big):
    return ["simulate", "--paper", "1", "-o", tmp / "sim", "--sample-period", "1e-9"], [
        "would be 1.11e+11 samples"]


@bad("info: a CSV")
def _(tmp, big):
    src = good_csv(tmp / "w.csv", n=20)
    return ["info", src], [f"{src}: is not an MCAP file (bad magic bytes at byte 0)"]


@bad("csv: a file name that is not UTF-8")
def _(tmp, big):
    src = good_csv(tmp / "w.csv", n=20)
    name = tmp / os.fsdecode(b"w\xff.csv")
    src.rename(name)
    return _ingest(name, tmp), [f"{tmp}/w\\xff.csv: the file name is not UTF-8 text (byte 0xff)"]


@bad("report: denormal time steps (5e-324 s)", allow=REPORT_SUMMARY)
def _(tmp, big):
    src = write(tmp / "den.csv", csv_text(weld_columns(400, 5e-324)))
    return ["report", "rmspe", src], [
        f"{src}: column 'time_s': time_s steps by 5e-324 s (mean step), less than MCAP's "
        "1 ns log-time resolution"]


def test_corpus_is_large_enough():
    assert len(CORPUS) >= 30
    assert len({c.name for c in CORPUS}) == len(CORPUS)


@pytest.mark.parametrize("case", CORPUS, ids=[c.name for c in CORPUS])
def test_bad_input(tmp_path, big, case):
    argv, expect = case.make(tmp_path, big)
    before = tree(tmp_path)
    r = cli(*argv)
    assert r.exit_code == case.exit_code, r.output
    line = error_line(r, allow=case.allow)
    for text in expect:
        assert text in line, f"{text!r} not in {line!r}"
    assert_nothing_left(before, tree(tmp_path))


def test_unreadable_file(tmp_path, monkeypatch):
    """No read permission. As root chmod does not stop reads, so open() is made to fail
    for this one path the way it fails for a user without the permission."""
    src = good_csv(tmp_path / "w.csv", n=20)
    before = tree(tmp_path)
    if os.geteuid() != 0:  # a real check where it can be done
        src.chmod(0)
        try:
            line = error_line(cli("ingest", src, "-o", tmp_path / "w.mcap"))
        finally:
            src.chmod(0o644)
        assert f"{src}: cannot read: permission denied" in line
    real_open = builtins.open

    def guarded_open(file, *args, **kwargs):
        if os.fspath(file) == str(src):
            raise PermissionError(13, "Permission denied", str(src))
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded_open)
    line = error_line(cli("ingest", src, "-o", tmp_path / "w.mcap"))
    assert line == f"error: {src}: cannot read: permission denied"
    monkeypatch.undo()
    assert_nothing_left(before, tree(tmp_path))


# --- bugs for the lead (fswlog/mcapio.py): these fail until mcapio is fixed ------------


def test_replay_of_a_30_byte_file_is_one_error_line(tmp_path, big):
    """BUG (mcapio.scan): the streaming replay's reader warns "truncated at byte 8 (no
    footer): kept 0 complete chunk(s)" where mcapio.read raises "is truncated at byte 8
    before any complete data", so `fswlog replay` of a 30-byte file prints a warning
    line, then "has no /weld samples to replay"."""
    p = write(tmp_path / "cut.mcap", big[:30])
    line = error_line(cli("replay", p, "-o", tmp_path / "out.mcap"))
    assert "is truncated at byte 8" in line


def test_mcapio_does_not_decode_a_packed_field_where_the_schema_has_a_double(tmp_path):
    """BUG (mcapio's vectorised decode): a packed field (wire type 2) whose number is an
    optional double in the schema comes back as a 2-D column (n × 2), where the protobuf
    library drops it. dataset.read_mcap now refuses such a /weld; mcapio.read itself
    should raise McapError (payload does not match the schema) or decode per schema."""
    from fswlog import mcap, schema
    from fswlog.errors import McapError

    extra = schema.message_class(schema.EXTRA)
    p = foreign_mcap(tmp_path / "acme.mcap", payload=lambda i, d: extra(
        time_s=i * 0.01, values=[1.0, 2.0]).SerializeToString())
    try:
        c = mcap.read(p)
    except McapError:
        return
    shapes = {k: v.shape for k, v in c.columns["/weld"].items()}
    assert all(len(s) == 1 for s in shapes.values()), shapes


def test_mcapio_says_when_it_drops_a_field_of_the_wrong_wire_type(tmp_path):
    """BUG (mcapio's slow path): spindle_torque_nm written as a varint (wire type 0)
    instead of a double is dropped without a word; the log then just "misses" the
    signal. It should be an McapError or a warning naming the field."""
    import struct
    import warnings

    from fswlog import mcap
    from fswlog.errors import McapError

    p = foreign_mcap(tmp_path / "acme.mcap", payload=lambda i, d: (
        b"\x09" + struct.pack("<d", i * 0.01) + b"\x10\x05"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            c = mcap.read(p)
        except McapError as err:
            assert "spindle_torque_nm" in str(err) or "field 2" in str(err)
            return
    said = [str(w.message) for w in caught]
    assert "spindle_torque_nm" in c.columns["/weld"] or any(
        "spindle_torque_nm" in s or "field 2" in s for s in said), said


def test_undecodable_message_error_says_where(tmp_path):
    """BUG (mcapio): "channel '/weld': undecodable message (…)" names no place; the
    record's byte offset (as for a CRC error) or the message's log time should be in it."""
    p = foreign_mcap(tmp_path / "acme.mcap", payload=lambda i, d: b"\xff\xff\xff" if i == 7
                     else d)
    line = error_line(cli("export", p, "-o", tmp_path / "out.csv"))
    assert "byte" in line or "log time" in line, line


def test_disk_full_error_names_the_output(tmp_path, monkeypatch):
    """BUG (mcapio.atomic_output): an OSError while the output is written (disk full,
    read-only folder) escapes as a bare OSError; the command line now maps it to one
    line, but without the output's name ("error: No space left on device"). The atomic
    writer should raise an FswlogError naming the output, as view and simulate do."""
    src = good_csv(tmp_path / "w.csv", n=50)
    out = tmp_path / "w.mcap"

    def full(log, stream, **kwargs):
        stream.write(b"partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("fswlog.ingest.write_mcap", full)
    line = error_line(cli("ingest", src, "-o", out))
    assert str(out) in line and "No space left on device" in line, line


def test_real_process(tmp_path, big):
    """What a shell sees: exit code and one stderr line, without CliRunner."""
    exe = Path(sys.executable).parent / "fswlog"
    empty = write(tmp_path / "w.csv", b"")
    raw = bytearray(big)
    ci = chunk_indexes(big)[2]
    raw[ci.chunk_start_offset + ci.chunk_length - 40] ^= 0xFF
    flip = write(tmp_path / "flip.mcap", bytes(raw))
    before = tree(tmp_path)
    for argv, expect in (
            (["ingest", empty, "-o", tmp_path / "w.mcap"], f"error: {empty}: is empty"),
            (["export", flip, "-o", tmp_path / "f.csv"], f"error: {flip}: record at byte")):
        r = subprocess.run([str(exe), *map(str, argv)], capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 1, r.stderr
        assert r.stderr.count("\n") == 1 and r.stderr.startswith(expect), r.stderr
        assert "Traceback" not in r.stderr and r.stdout == ""
    assert_nothing_left(before, tree(tmp_path))


# --- implausible but possible: warnings, never errors ---------------------------------------


def _with(cols, **changes):
    out = {k: v.copy() for k, v in cols.items()}
    for name, (lo, hi, value) in changes.items():
        out[name][lo:hi] = value
    return out


IMPLAUSIBLE = {
    # name: (columns, text the warning line must hold)
    "standing spindle (whole log)": (
        lambda c: _with(c, spindle_speed_rpm=(0, None, 0.0)),
        "spindle_speed_rpm is 0 in every row (t = 0 s to 3.99 s): the spindle is standing"),
    "standing spindle (a stretch)": (
        lambda c: _with(c, spindle_speed_rpm=(100, 200, 0.0)),
        "t = 1 s to 1.99 s, column 'spindle_speed_rpm': spindle_speed_rpm is 0 over "
        "t = 1 s to 1.99 s: spindle standing?"),
    "lifted tool": (
        lambda c: _with(c, axial_force_n=(150, 260, 0.0)),
        "t = 1.5 s to 2.59 s, column 'axial_force_n': axial_force_n is 0 over t = 1.5 s to "
        "2.59 s: tool lifted?"),
    "thermocouple gap": (
        lambda c: _with(c, temperature_c=(100, 350, np.nan)),
        "column 'temperature_c': temperature_c has no sample over t = 0.9 s to 3.5 s "
        "(2.6 s, between two samples; its median period is 0.1 s): thermocouple dropout?"),
    "force in kN labelled N": (
        lambda c: {**c, "axial_force_n": c["axial_force_n"] / 1000.0},
        "column 'axial_force_n': axial_force_n is labelled N but its median non-zero "
        "magnitude is 7.99981 N: looks like kN"),
}


@pytest.mark.parametrize("name", list(IMPLAUSIBLE))
def test_implausible_data_warns_and_still_ingests_replays_reports(tmp_path, name):
    change, expect = IMPLAUSIBLE[name]
    src = write(tmp_path / "w.csv", csv_text(change(weld_columns(400))))
    out = tmp_path / "w.mcap"
    r = cli("ingest", src, "-o", out)
    assert r.exit_code == 0, r.output
    warns = warning_lines(r)
    assert len(warns) == 1, r.stderr
    assert warns[0].startswith(f"warning: {src}: ") and expect in warns[0], warns[0]
    r = cli("replay", out, "-o", tmp_path / "r.mcap")
    assert r.exit_code == 0, r.output
    r = cli("report", "rmspe", tmp_path / "r.mcap", "--format", "json")
    assert r.exit_code == 0, r.output


def test_nan_and_empty_cells_are_samples_and_gaps(tmp_path):
    """A literal nan is a sample that is not finite (replay holds the last value); an
    empty cell is no sample (a multi-rate signal keeps its native samples)."""
    rows = _rows(100)
    f = rows[10].split(",")
    f[1] = "nan"
    rows[10] = ",".join(f)
    src = write(tmp_path / "w.csv", "\n".join(rows) + "\n")
    r = cli("ingest", src, "-o", tmp_path / "w.mcap")
    assert r.exit_code == 0 and not r.stderr, r.output
    assert "/weld/temperature_c: 10 native samples" in r.stdout
    r = cli("replay", tmp_path / "w.mcap", "-o", tmp_path / "r.mcap")
    assert r.exit_code == 0, r.output
    assert "1 step(s) used a held input" in r.stdout


def test_negative_torque_is_folded_with_a_note(tmp_path):
    cols = weld_columns(100)
    cols["spindle_torque_nm"] = -cols["spindle_torque_nm"]
    src = write(tmp_path / "w.csv", csv_text(cols))
    r = cli("ingest", src, "-o", tmp_path / "w.mcap")
    assert r.exit_code == 0 and not r.stderr, r.output
    assert ("note: spindle_torque_nm: negative sign convention folded to magnitude "
            "(100 of 100 values negative)") in r.stdout
    log = dataset.read_mcap(tmp_path / "w.mcap")
    assert np.array_equal(log.signals["spindle_torque_nm"], -cols["spindle_torque_nm"])


def test_cr_only_line_ends_are_read(tmp_path):
    """A spreadsheet's classic-Mac export (CR only) once read as one long line."""
    text = csv_text(weld_columns(50)).replace("\n", "\r")
    src = write(tmp_path / "w.csv", text)
    r = cli("ingest", src, "-o", tmp_path / "w.mcap")
    assert r.exit_code == 0, r.output
    assert "note: line ends are CR only" in r.stdout
    assert dataset.read_mcap(tmp_path / "w.mcap").n_rows == 50


def test_gapped_log_replays_with_resample(tmp_path):
    rows = _rows(200)
    src = write(tmp_path / "gap.csv", "\n".join(rows[:51] + rows[81:]) + "\n")
    assert cli("ingest", src, "-o", tmp_path / "gap.mcap").exit_code == 0
    assert cli("replay", tmp_path / "gap.mcap", "-o", tmp_path / "r.mcap").exit_code == 1
    r = cli("replay", tmp_path / "gap.mcap", "-o", tmp_path / "r.mcap", "--resample")
    assert r.exit_code == 0, r.output
    log = dataset.read_mcap(tmp_path / "r.mcap")
    assert log.n_rows == 200 and np.all(np.abs(np.diff(log.time_s) - 0.01) < 1e-12)


def test_epoch_milliseconds_labelled_seconds_keep_valid_log_times(tmp_path):
    """time_s = 1.7e12 (Unix ms in a column labelled s) once overflowed the nanosecond
    log times (a RuntimeWarning, garbage log times)."""
    cols = weld_columns(50)
    cols["time_s"] = 1.7e12 + cols["time_s"]
    src = write(tmp_path / "w.csv", csv_text(cols))
    r = cli("ingest", src, "-o", tmp_path / "w.mcap")
    assert r.exit_code == 0 and not r.stderr, r.output
    from fswlog import mcap

    c = mcap.read(tmp_path / "w.mcap")
    lt = c.columns["/weld"]["log_time_ns"]
    assert lt[0] == 0 and np.all(np.diff(lt.astype(np.int64)) > 0)
    assert c.channels[min(c.channels)].metadata["log_time_origin_s"] == repr(1.7e12)
    assert np.array_equal(c.columns["/weld"]["time_s"], cols["time_s"])


def test_foreign_mcap_keeps_what_is_usable_and_reports_the_rest(tmp_path):
    p = foreign_mcap(tmp_path / "acme.mcap", n=300)
    want = weld_columns(300)
    expect = ("kept /weld; left out 2 channels fswlog does not read: /status (schema "
              "acme.Status, json encoding, 30 messages); /camera/meta (schema (none), cbor "
              "encoding, 30 messages)")
    for argv in (["export", p, "-o", tmp_path / "a.csv"],
                 ["replay", p, "-o", tmp_path / "a.replay.mcap"],
                 ["report", "rmspe", p]):
        r = cli(*argv)
        assert r.exit_code == 0, r.output
        assert any(expect in w for w in warning_lines(r)), r.stderr
    import pyarrow.csv as pcsv

    t = pcsv.read_csv(tmp_path / "a.csv")
    for name in ("time_s", "spindle_torque_nm", "axial_force_n"):
        assert np.array_equal(t.column(name).to_numpy(), want[name])
    assert dataset.read_mcap(tmp_path / "a.replay.mcap").n_rows == 300


# --- truncated MCAP salvage ------------------------------------------------------------------


def _cut_mid_chunk(big: bytes) -> tuple[bytes, int]:
    ci = chunk_indexes(big)[len(chunk_indexes(big)) // 2]
    return big[: ci.chunk_start_offset + ci.chunk_length // 2], ci.chunk_start_offset


@pytest.mark.parametrize("command", ["replay", "report", "export"])
@pytest.mark.parametrize("cut", ["mid-chunk", "no footer/summary"])
def test_truncated_mcap_is_salvaged(tmp_path, big, command, cut):
    if cut == "mid-chunk":
        raw, _at = _cut_mid_chunk(big)
    else:
        import io

        from mcap.reader import make_reader

        s = make_reader(io.BytesIO(big)).get_summary()
        last = max(ci.chunk_start_offset + ci.chunk_length for ci in s.chunk_indexes)
        raw = big[:last]
    p = write(tmp_path / "cut.mcap", raw)
    digest = tree(tmp_path)["cut.mcap"]
    out = {"replay": tmp_path / "cut.replay.mcap", "export": tmp_path / "cut.csv"}.get(command)
    argv = {"replay": ["replay", p, "-o", out], "export": ["export", p, "-o", out],
            "report": ["report", "rmspe", p, "--format", "csv"]}[command]
    r = cli(*argv)
    assert r.exit_code == 0, r.output
    assert any("truncated" in w for w in warning_lines(r)), r.stderr
    assert "Traceback" not in r.stderr
    if command == "replay":
        rows = dataset.read_mcap(out).n_rows
    elif command == "export":
        rows = out.read_text().count("\n") - 1
    else:
        rows = None
        assert r.stdout.count("\n") >= 2 and "cut" in r.stdout
    if rows is not None:
        assert 0 < rows <= BIG_ROWS
        if cut == "mid-chunk":
            assert rows < BIG_ROWS
    assert tree(tmp_path)["cut.mcap"] == digest
    assert not temp_files(tmp_path)


# --- nothing lost: --force, atomic outputs, same bytes ---------------------------------------


def _writers(tmp: Path) -> dict[str, tuple[list, Path]]:
    """Per writing command: the command line and the output it writes."""
    src = good_csv(tmp / "w.csv", n=1000)  # 10 s: a weld phase longer than the dwell
    mcap = tmp / "w.mcap"
    assert cli("ingest", src, "-o", mcap).exit_code == 0
    logs = tmp / "logs"
    logs.mkdir()
    shutil.copy(src, logs / "a.csv")
    return {
        "ingest": (["ingest", src, "-o", tmp / "i.mcap"], tmp / "i.mcap"),
        "replay (streaming)": (["replay", mcap, "-o", tmp / "r.mcap"], tmp / "r.mcap"),
        "replay (in memory)": (["replay", src, "-o", tmp / "m.mcap"], tmp / "m.mcap"),
        "export csv": (["export", mcap, "-o", tmp / "e.csv"], tmp / "e.csv"),
        "export parquet": (["export", mcap, "-o", tmp / "e.parquet"], tmp / "e.parquet"),
        "view --save": (["view", mcap, "--save", tmp / "v.rrd", "-j", "1"], tmp / "v.rrd"),
        "simulate": (["simulate", "--paper", "3", "-o", tmp, "--duration", "2"],
                     tmp / "exp03_simulated.csv.gz"),
        "campaign": (["campaign", logs, "-o", tmp / "camp", "--no-view", "-j", "1"],
                     tmp / "camp" / "a.replay.mcap"),
    }


WRITERS = ["ingest", "replay (streaming)", "replay (in memory)", "export csv",
           "export parquet", "view --save", "simulate", "campaign"]


@pytest.mark.parametrize("name", WRITERS)
def test_existing_output_needs_force(tmp_path, name):
    argv, out = _writers(tmp_path)[name]
    r = cli(*argv)
    assert r.exit_code == 0, r.output
    before = tree(tmp_path)
    line = error_line(cli(*argv))
    assert "exists" in line and "use --force" in line, line
    assert_nothing_left(before, tree(tmp_path))
    r = cli(*argv, "--force")
    assert r.exit_code == 0, r.output
    assert out.exists() and not temp_files(tmp_path)


def test_campaign_refuses_before_any_work(tmp_path):
    """A second campaign into the same folder: one error line naming the first existing
    output and how many more there are, and nothing rewritten (not even rmspe.json)."""
    argv, _out = _writers(tmp_path)["campaign"]
    assert cli(*argv).exit_code == 0
    shutil.copy(tmp_path / "logs" / "a.csv", tmp_path / "logs" / "b.csv")
    before = tree(tmp_path)
    line = error_line(cli(*argv))
    assert line == (f"error: {tmp_path / 'camp' / 'a.mcap'}: exists (and 4 more of an earlier "
                    "run); use --force to overwrite")
    assert_nothing_left(before, tree(tmp_path))


def test_report_plot_overwrites_by_design(tmp_path):
    """`report --plot DIR` overwrites figures of the same name (documented in --help and
    docs/bad-input.md): figures are derived views, always re-creatable."""
    pytest.importorskip("matplotlib")
    src = good_csv(tmp_path / "w.csv", n=400)
    names = []
    for _ in range(2):
        r = cli("report", "rmspe", src, "--plot", tmp_path / "fig", "-j", "1")
        assert r.exit_code == 0, r.output
        names.append(sorted(p.name for p in (tmp_path / "fig").iterdir()))
    assert names[0] == names[1] and "w.png" in names[0]
    assert not temp_files(tmp_path)


@pytest.mark.parametrize("name", ["ingest", "replay (streaming)", "replay (in memory)",
                                  "export csv", "export parquet"])
def test_same_inputs_same_bytes(tmp_path, name):
    argv, out = _writers(tmp_path)[name]
    assert cli(*argv).exit_code == 0
    first = out.read_bytes()
    assert cli(*argv, "--force").exit_code == 0
    assert out.read_bytes() == first


#: (command, object, attribute replaced by a failing one, exception, exit code, message)
FAILURES = [
    ("ingest", "fswlog.ingest", "write_mcap", OSError(28, "No space left on device"), 1,
     "No space left on device"),
    ("ingest", "fswlog.ingest", "write_mcap", KeyboardInterrupt(), 130, "interrupted"),
    ("replay (streaming)", "fswlog.mcap.Writer", "finish",
     OSError(28, "No space left on device"), 1, "No space left on device"),
    ("replay (in memory)", "fswlog.replay", "write_mcap", RuntimeError("boom"), 70,
     "internal error: RuntimeError: boom"),
    ("export csv", "pyarrow.csv", "write_csv", OSError(28, "No space left on device"), 1,
     "No space left on device"),
    ("export parquet", "pyarrow.parquet.ParquetWriter", "write_table", KeyboardInterrupt(),
     130, "interrupted"),
    ("view --save", "rerun.RecordingStream", "flush", OSError(5, "Input/output error"), 1,
     "v.rrd: cannot write: Input/output error"),
    ("simulate", "os", "replace", OSError(28, "No space left on device"), 1,
     "exp03_simulated.csv.gz: cannot write: No space left on device"),
]


@pytest.mark.parametrize("name, target, attr, exc, exit_code, message", FAILURES,
                         ids=[f"{f[0]}: {type(f[3]).__name__}" for f in FAILURES])
def test_failure_while_writing_leaves_no_file(tmp_path, monkeypatch, name, target, attr, exc,
                                              exit_code, message):
    """The output is written to a temporary file and renamed at the end: a disk that
    fills up, a Ctrl-C or a bug half way leaves neither the output nor the temporary."""
    import importlib

    argv, out = _writers(tmp_path)[name]
    before = tree(tmp_path)
    mod_name, _, cls_name = target.rpartition(".")
    try:
        obj = importlib.import_module(target)
    except ImportError:
        obj = getattr(importlib.import_module(mod_name), cls_name)
    real = getattr(obj, attr)

    def failing(*args, **kwargs):
        stream = next((a for a in args if hasattr(a, "write") and hasattr(a, "tell")), None)
        if stream is not None:
            stream.write(b"partial output")  # something is on disk when it fails
        elif attr == "flush":  # let Rerun write the temporary file first
            real(*args, **kwargs)
        raise exc

    monkeypatch.setattr(obj, attr, failing)
    r = cli(*argv)
    monkeypatch.undo()
    assert r.exit_code == exit_code, r.output
    line = error_line(r, internal=exit_code == 70)
    assert message in line, line
    assert_nothing_left(before, tree(tmp_path))

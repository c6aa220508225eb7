"""`fswlog ingest` (and the info/export/replay steps after it): outputs, errors, exit codes."""

from __future__ import annotations

import hashlib
import json

import pytest

from tests.helpers import DATA, cli, one_error_line

run = cli  # the shared helper of tests/helpers.py


def test_ingest_info_export(tmp_path):
    out = tmp_path / "c.mcap"
    r = run("ingest", DATA / "raw" / "canonical.csv", "-o", out)
    assert r.exit_code == 0, r.output
    assert "wrote" in r.stdout and "/weld/temperature_c" in r.stdout
    r = run("info", out, "--format", "json")
    assert r.exit_code == 0
    d = json.loads(r.stdout)
    topics = {c["topic"]: c for c in d["channels"]}
    assert topics["/weld"]["samples"] == 20
    assert topics["/weld"]["rate_hz"] == pytest.approx(100.0)
    assert "provenance" in d["metadata"]
    r = run("export", out, "-o", tmp_path / "c.csv")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "c.csv").read_text().startswith("time_s,")


def test_existing_output_needs_force(tmp_path):
    out = tmp_path / "c.mcap"
    assert run("ingest", DATA / "raw" / "canonical.csv", "-o", out).exit_code == 0
    before = out.read_bytes()
    line = one_error_line(run("ingest", DATA / "raw" / "canonical.csv", "-o", out))
    assert "exists; use --force" in line and str(out) in line
    assert out.read_bytes() == before
    assert run("ingest", DATA / "raw" / "canonical.csv", "-o", out, "--force").exit_code == 0


@pytest.mark.parametrize("content, expect", [
    (b"", "is empty"),
    (b"time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n\n0,1,2,3\n0,1,2,3\n",
     "line 3, column 'time_s': duplicate time"),
    (b"time_s,spindle_torque_nm,spindle_speed_rpm\n0,1,2\n", "missing required signal"),
    (b"time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n\n0,1,x,3\n",
     "line 2, column 'spindle_speed_rpm': text 'x'"),
    (b"time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n [furlong]\n0,1,2,3\n", "furlong"),
    (b"\x00\x01\x02binary", "binary data"),
])
def test_bad_input_one_line_no_output(tmp_path, content, expect):
    src = tmp_path / "bad.csv"
    src.write_bytes(content)
    digest = hashlib.sha256(content).hexdigest()
    out = tmp_path / "bad.mcap"
    line = one_error_line(run("ingest", src, "-o", out))
    assert expect in line and str(src) in line
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.csv"]  # no partial/temp file
    assert hashlib.sha256(src.read_bytes()).hexdigest() == digest


def test_bad_experiment_file(tmp_path):
    meta = tmp_path / "e.toml"
    meta.write_text("[twin]\nK_i = -5\n")
    line = one_error_line(run("ingest", DATA / "raw" / "canonical.csv", "-o",
                              tmp_path / "c.mcap", "--meta", meta))
    assert f"{meta}: [twin] K_i: must be ≥ 0" in line


def test_info_on_not_mcap(tmp_path):
    line = one_error_line(run("info", DATA / "raw" / "canonical.csv"))
    assert "not an MCAP file" in line


def test_replay_output_passes_rerun_check(tmp_path):
    from tests.helpers import rerun_check

    out = tmp_path / "c.mcap"
    assert run("ingest", DATA / "raw" / "canonical.csv", "-o", out).exit_code == 0
    r = run("replay", out, "-o", tmp_path / "r.mcap", "--mode", "off")
    assert r.exit_code == 0, r.output
    chk = rerun_check(tmp_path / "r.mcap")
    assert chk.returncode == 0, chk.stdout + chk.stderr
    assert "/replay" in chk.stdout


# --- real lab exports (issue #12): each ingests unedited and equals the clean log ----------------

def _ingested(src, out, *args):
    from fswlog.dataset import read_mcap

    r = run("ingest", src, "-o", out, *args)
    assert r.exit_code == 0, r.output
    return read_mcap(out)


def _assert_same_weld(got, want):
    """The MCAP-read columns of two ingests are the same bits."""
    import numpy as np

    assert got.time_s.dtype == want.time_s.dtype
    assert np.array_equal(got.time_s.view(np.int64), want.time_s.view(np.int64))
    assert set(got.signals) == set(want.signals)
    for k, v in want.signals.items():
        assert np.array_equal(got.signals[k].view(np.int64), v.view(np.int64)), k
    assert set(got.sparse) == set(want.sparse)
    for k, (t, v) in want.sparse.items():
        gt, gv = got.sparse[k]
        assert np.array_equal(gt.view(np.int64), t.view(np.int64)), k
        assert np.array_equal(gv.view(np.int64), v.view(np.int64)), k


@pytest.fixture
def weld(tmp_path):
    from tests.helpers import REAL_MAP, RealWeld

    w = RealWeld()
    clean_dir = tmp_path / "clean"
    clean_dir.mkdir()
    src = clean_dir / "weld.csv"
    lines = ["Zeit,Drehmoment [Nm],Drehzahl [1/min],Kraft [kN],Temperatur [°C]"]
    lines += [f"{k / 1000:.3f},{w.torque[k]},{w.speed[k]},{w.force_kn[k]},{w.temp.get(k, '')}"
              for k in range(w.n)]
    src.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (clean_dir / "fswlog.map.toml").write_text(REAL_MAP, encoding="utf-8")
    w.clean = _ingested(src, tmp_path / "clean.mcap")
    w.dir = tmp_path / "messy"
    w.dir.mkdir()
    (w.dir / "fswlog.map.toml").write_text(REAL_MAP, encoding="utf-8")
    return w


@pytest.mark.parametrize("form", ["iso", "space_comma", "german", "epoch_s", "epoch_ms",
                                  "epoch_ns", "seconds"])
def test_real_export_clock_forms(weld, tmp_path, form):
    from tests.helpers import REAL_MAP

    src = weld.messy_csv(weld.dir / f"weld_{form}.csv", form=form)
    if form == "epoch_s":  # decimal epoch seconds are not detected: the map says so
        (weld.dir / f"weld_{form}.map.toml").write_text(
            REAL_MAP + '[units]\ntime_s = "epoch_s"\n', encoding="utf-8")
    got = _ingested(src, tmp_path / "m.mcap")
    _assert_same_weld(got, weld.clean)
    prov = got.metadata["provenance"]
    assert json.loads(prov["source_metadata"]) == {
        "Anlage": "KUKA KR500 FSW-Zelle 2", "Datum": "12.03.2024", "Bediener": "Müller"}
    if form != "seconds":
        assert prov["start_time"] == "2024-03-12T08:15:03.25"


@pytest.mark.parametrize("encoding", ["cp1252", "utf-16", "utf-8-sig"])
def test_real_export_encodings(weld, tmp_path, encoding):
    src = weld.messy_csv(weld.dir / "weld.txt", encoding=encoding)
    r = run("ingest", src, "-o", tmp_path / "m.mcap")
    assert r.exit_code == 0, r.output
    if encoding == "cp1252":
        assert "read as cp1252" in r.output
    from fswlog.dataset import read_mcap

    _assert_same_weld(read_mcap(tmp_path / "m.mcap"), weld.clean)


def test_forced_encoding_option(weld, tmp_path):
    src = weld.messy_csv(weld.dir / "weld.txt", encoding="latin-1")
    _assert_same_weld(_ingested(src, tmp_path / "m.mcap", "--encoding", "latin-1"),
                      weld.clean)


def test_real_export_thermocouple_in_its_own_file(weld, tmp_path):
    main = weld.messy_csv(weld.dir / "weld.csv", with_tc=False)
    tc = weld.tc_csv(weld.dir / "TC.csv")
    got = _ingested(main, tmp_path / "m.mcap", "--add", tc)
    _assert_same_weld(got, weld.clean)
    added = json.loads(got.metadata["provenance"]["added_files"])
    assert added[0]["source_file"] == "TC.csv"
    assert added[0]["aligned_by"] == "absolute date-times"


def test_added_file_in_seconds_with_offset(weld, tmp_path):
    import numpy as np

    main = weld.messy_csv(weld.dir / "weld.csv", form="seconds", with_tc=False)
    tc = weld.tc_csv(weld.dir / "TC.csv", form="seconds")
    got = _ingested(main, tmp_path / "m.mcap", "--add", tc)
    _assert_same_weld(got, weld.clean)
    shifted = _ingested(main, tmp_path / "s.mcap", "--add", tc, "--offset", "TC.csv=+0.42")
    t, _ = weld.clean.sparse["temperature_c"]
    assert np.array_equal(shifted.sparse["temperature_c"][0], t + 0.42)
    (weld.dir / "fswlog.map.toml").write_text(
        (weld.dir / "fswlog.map.toml").read_text() + '\n[files."TC.csv"]\noffset_s = 0.42\n')
    by_map = _ingested(main, tmp_path / "f.mcap", "--add", tc)
    assert np.array_equal(by_map.sparse["temperature_c"][0], t + 0.42)


def test_required_signal_missing_from_every_file(weld, tmp_path):
    main = weld.messy_csv(weld.dir / "weld.csv", with_tc=False)
    tc = weld.tc_csv(weld.dir / "TC.csv")
    text = main.read_text(encoding="utf-8").replace("Drehzahl", "Rpm")
    main.write_text(text, encoding="utf-8")
    line = one_error_line(run("ingest", main, "-o", tmp_path / "m.mcap", "--add", tc))
    assert "missing required signal spindle_speed_rpm in every file" in line
    assert not (tmp_path / "m.mcap").exists()


def test_bad_offset_is_a_usage_error(weld, tmp_path):
    main = weld.messy_csv(weld.dir / "weld.csv")
    r = run("ingest", main, "-o", tmp_path / "m.mcap", "--offset", "TC.csv")
    assert r.exit_code == 2 and "expected FILE=SECONDS" in r.output
    line = one_error_line(run("ingest", main, "-o", tmp_path / "m.mcap", "--offset",
                              "TC.csv=1"))
    assert "an offset needs a file to shift" in line
    tc = weld.tc_csv(weld.dir / "TC.csv")
    line = one_error_line(run("ingest", main, "-o", tmp_path / "m.mcap", "--add", tc,
                              "--offset", "tc2.csv=1"))
    assert "offset given for tc2.csv, which is not an added file (TC.csv)" in line
    assert not (tmp_path / "m.mcap").exists()


def test_real_export_parquet_timestamps(weld, tmp_path):
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    ns = weld.start_ns + weld.ms * 10**6
    temp = [float(weld.temp[k]) if k in weld.temp else None for k in range(weld.n)]
    table = pa.table({
        "Zeit": pa.array((ns // 1000).astype("datetime64[us]")),
        "Drehmoment [Nm]": np.array(weld.torque, dtype=float),
        "Drehzahl [1/min]": np.array(weld.speed, dtype=float),
        "Kraft [kN]": np.array(weld.force_kn, dtype=float),
        "Temperatur [°C]": pa.array(temp, type=pa.float64())})
    pq.write_table(table, weld.dir / "weld.parquet")
    got = _ingested(weld.dir / "weld.parquet", tmp_path / "m.mcap")
    _assert_same_weld(got, weld.clean)
    assert got.metadata["provenance"]["start_time"] == "2024-03-12T08:15:03.25"


def test_real_export_matlab_datenum(weld, tmp_path):
    import numpy as np
    import scipy.io

    days = 719529.0 + (weld.start_ns + weld.ms * 10**6) / 1e9 / 86400.0
    tc = [k for k in weld.temp]
    scipy.io.savemat(weld.dir / "weld.mat", {
        "Zeit": days, "Drehmoment": np.array(weld.torque, dtype=float),
        "Drehzahl": np.array(weld.speed, dtype=float),
        "Kraft": np.array(weld.force_kn, dtype=float)})
    (weld.dir / "weld.map.toml").write_text(
        (weld.dir / "fswlog.map.toml").read_text() + '\n[units]\naxial_force_n = "kN"\n')
    got = _ingested(weld.dir / "weld.mat", tmp_path / "m.mcap")
    assert np.array_equal(got.time_s, weld.clean.time_s)
    for k in ("spindle_torque_nm", "spindle_speed_rpm", "axial_force_n"):
        assert np.array_equal(got.signals[k], weld.clean.signals[k]), k
    assert len(tc) == len(weld.clean.sparse["temperature_c"][0])


def _write_tdms(path, weld, *, waveform):
    import numpy as np
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    props = {"unit_string": ""}
    wf = {}
    if waveform:
        wf = {"wf_start_time": np.datetime64(weld.start_ns, "ns").astype("datetime64[us]"),
              "wf_increment": 0.001}
    chans = []
    if not waveform:
        ns = weld.start_ns + weld.ms * 10**6
        chans.append(ChannelObject("Messung", "Zeit", ns.astype("datetime64[ns]")
                                   .astype("datetime64[us]")))
    for name, vals, unit in (("Drehmoment", weld.torque, "Nm"), ("Drehzahl", weld.speed, "1/min"),
                             ("Kraft", weld.force_kn, "kN")):
        chans.append(ChannelObject("Messung", name, np.array(vals, dtype=float),
                                   properties={**props, "unit_string": unit, **wf}))
    with TdmsWriter(str(path)) as w:
        w.write_segment([RootObject(properties={"Anlage": "KUKA KR500 FSW-Zelle 2"}),
                         GroupObject("Messung"), *chans])
    return path


#: One MAP file for the TDMS file and the thermocouple's CSV.
TDMS_MAP = """[columns]
time_s = ["Messung/Zeit", "Zeitstempel"]
spindle_torque_nm = "Messung/Drehmoment"
spindle_speed_rpm = "Messung/Drehzahl"
axial_force_n = "Messung/Kraft"
temperature_c = "TC1"
"""


@pytest.mark.parametrize("waveform", [True, False], ids=["waveform", "time-channel"])
def test_real_export_tdms(weld, tmp_path, waveform):
    pytest.importorskip("nptdms")
    src = _write_tdms(tmp_path / "weld.tdms", weld, waveform=waveform)
    (tmp_path / "fswlog.map.toml").write_text(TDMS_MAP, encoding="utf-8")
    tc = weld.tc_csv(tmp_path / "TC.csv")
    got = _ingested(src, tmp_path / "m.mcap", "--add", tc)
    _assert_same_weld(got, weld.clean)
    prov = got.metadata["provenance"]
    assert prov["source_format"] == "tdms"
    assert json.loads(prov["source_metadata"])["Anlage"] == "KUKA KR500 FSW-Zelle 2"
    assert prov["start_time"] == "2024-03-12T08:15:03.25"


def _messy_sample(src, main, tc):
    """The sample log as a robot cell and a thermocouple logger would export it: a
    metadata block, date-time clock, TABs and decimal commas in cp1252, and the
    thermocouple in its own file."""
    import gzip

    import numpy as np

    start = int(np.datetime64("2024-03-12T08:15:03.250", "ns").astype(np.int64))
    lines = [ln for ln in gzip.open(src, "rt", encoding="utf-8").read().splitlines()
             if not ln.startswith("#")]
    header = lines[0].split(",")
    ti = header.index("temperature_c")
    out = ["Anlage:\tKUKA KR500 FSW-Zelle 2", "Bediener:\tMüller", "",
           "\t".join(["Zeit"] + [h for i, h in enumerate(header) if i not in (0, ti)])]
    tc_out = ["Logger:;TC-08 °C", "Zeitstempel;TC1 [°C]"]
    for ln in lines[1:]:
        cells = ln.split(",")
        sec, _, frac = cells[0].partition(".")
        ns = start + int(sec) * 10**9 + int(frac.ljust(9, "0") or 0)
        stamp = str(np.datetime64(ns, "ns"))[:23]
        out.append("\t".join([stamp] + [c.replace(".", ",") for i, c in enumerate(cells)
                                        if i not in (0, ti)]))
        if cells[ti]:
            tc_out.append(f"{stamp};{cells[ti].replace('.', ',')}")
    main.write_bytes(("\r\n".join(out) + "\r\n").encode("cp1252"))
    tc.write_bytes(("\n".join(tc_out) + "\n").encode("cp1252"))


def test_messy_sample_log_gives_the_same_rmspe(tmp_path):
    from tests.helpers import REPO

    src = REPO / "sample_logs" / "exp01_simulated.csv.gz"
    exp = REPO / "sample_logs" / "exp01_simulated.toml"
    main, tc = tmp_path / "weld.txt", tmp_path / "TC.csv"
    _messy_sample(src, main, tc)
    (tmp_path / "fswlog.map.toml").write_text(
        '[columns]\ntime_s = ["Zeit", "Zeitstempel"]\ntemperature_c = "TC1"\n',
        encoding="utf-8")
    clean = _ingested(src, tmp_path / "clean.mcap")
    messy = _ingested(main, tmp_path / "messy.mcap", "--add", tc, "--meta", exp)
    _assert_same_weld(messy, clean)
    reports = []
    for name in ("clean.mcap", "messy.mcap"):
        r = run("report", "rmspe", tmp_path / name, "--format", "json")
        assert r.exit_code == 0, r.output
        d = json.loads(r.stdout)
        for e in d["experiments"]:
            e.pop("path")
        reports.append(d)
    assert '"rmspe_percent"' in json.dumps(reports[0])
    assert reports[0] == reports[1]


def test_an_experiment_force_in_kn_is_a_warning_line(tmp_path):
    meta = tmp_path / "e.toml"
    meta.write_text("[experiment]\naxial_force_n = 8.3\n")
    r = run("ingest", DATA / "raw" / "canonical.csv", "-o", tmp_path / "c.mcap", "--meta", meta)
    assert r.exit_code == 0, r.output
    assert (f"warning: {meta}: [experiment] axial_force_n: 8.3 N is below 100 N: looks like "
            f"kN (write 8.3 kN as 8300)") in r.stderr.splitlines()

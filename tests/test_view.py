"""fswlog.view: recordings read back from the .rrd file with rerun.chunk.RrdReader.

Every value is compared sample for sample with the WeldLog (or its MCAP file) it came
from; the blueprint is found as the file's blueprint store; nothing is shown (headless).
"""

from __future__ import annotations

import pickle
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from fswlog import params, view
from fswlog.dataset import WeldLog, load
from fswlog.errors import FswlogError, FswlogWarning, OutputExistsError, ParameterError
from fswlog.ingest import ingest
from fswlog.replay import replay_log, write_replay
from fswlog.signals import LOG_SIGNALS, REPLAY_SIGNALS

DATA = Path(__file__).resolve().parent / "data"
CANONICAL = DATA / "raw" / "canonical.csv"

# the 0.2 s fixtures are shorter than any dwell: phases.py says so, rightly
pytestmark = pytest.mark.filterwarnings("ignore:.*the force plateau")


# --- helpers -------------------------------------------------------------------------------


def scalars(path) -> dict[str, dict[str, np.ndarray]]:
    """entity → {"weld_time" (ns), "sample", "values"} of the recording's Scalars,
    sorted by weld_time (chunks concatenated)."""
    parts: dict[str, list] = {}
    for ch in RrdReader(str(path)).stream().to_chunks():
        b = ch.to_record_batch()
        if ch.is_static or "Scalars:scalars" not in b.schema.names:
            continue
        vals = np.array([x[0] for x in b.column("Scalars:scalars").to_pylist()], dtype=float)
        wt = np.array(b.column("weld_time").cast("int64").to_pylist(), dtype=np.int64)
        sm = (np.array(b.column("sample").to_pylist(), dtype=np.int64)
              if "sample" in b.schema.names else np.full(len(vals), -1))
        parts.setdefault(ch.entity_path, []).append((wt, sm, vals))
    out = {}
    for ent, ps in parts.items():
        wt = np.concatenate([p[0] for p in ps])
        sm = np.concatenate([p[1] for p in ps])
        vals = np.concatenate([p[2] for p in ps])
        order = np.lexsort((sm, wt))
        out[ent] = {"weld_time": wt[order], "sample": sm[order], "values": vals[order]}
    return out


def static_components(path) -> dict[str, dict[str, list]]:
    """entity → {component: first value} of the recording's static chunks."""
    out: dict[str, dict[str, list]] = {}
    for ch in RrdReader(str(path)).stream().to_chunks():
        if not ch.is_static:
            continue
        b = ch.to_record_batch()
        d = out.setdefault(ch.entity_path, {})
        for n in b.schema.names:
            if ":" in n:
                d[n] = b.column(n).to_pylist()[0]
    return out


def blueprint_rows(path) -> list[tuple[str, dict[str, list]]]:
    """(entity, {component: value}) of every chunk of the file's blueprint store."""
    r = RrdReader(str(path))
    bps = r.blueprints()
    assert len(bps) == 1, bps
    rows = []
    for ch in r.stream(store=bps[0]).to_chunks():
        b = ch.to_record_batch()
        rows.append((ch.entity_path, {n: b.column(n).to_pylist()[0]
                                      for n in b.schema.names if ":" in n}))
    return rows


def views(path) -> dict[str, dict[str, object]]:
    """Display name → {"class", "origin", "contents", "range"} of the blueprint's views."""
    rows = blueprint_rows(path)
    by_id: dict[str, dict[str, object]] = {}
    for ent, comp in rows:
        parts = ent.strip("/").split("/")
        if parts[0] != "view":
            continue
        d = by_id.setdefault(parts[1], {})
        if len(parts) == 2:
            d["name"] = comp["ViewBlueprint:display_name"][0]
            d["class"] = comp["ViewBlueprint:class_identifier"][0]
            d["origin"] = comp["ViewBlueprint:space_origin"][0]
        elif parts[2] == "ViewContents":
            d["contents"] = comp["ViewContents:query"]
        elif parts[2] == "ScalarAxis":
            d["range"] = comp["ScalarAxis:range"][0]
    return {d["name"]: d for d in by_id.values() if "name" in d}


def ns(t) -> np.ndarray:
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def same(a, b) -> bool:
    return bool(np.array_equal(np.asarray(a, float), np.asarray(b, float), equal_nan=True))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """canonical.csv ingested as exp01 (controller set point 500 °C), and its replay."""
    d = tmp_path_factory.mktemp("view")
    mcap = d / "exp01.mcap"
    ingest(str(CANONICAL), str(mcap),
           overrides=["experiment.id=exp01", "controller.T_set_c=500"])
    log, rep = replay_log(load(mcap))
    assert rep.mode == "closed_loop"
    replayed = d / "exp01.replay.mcap"
    write_replay(log, rep, str(replayed))
    return {"dir": d, "mcap": mcap, "replay": replayed}


@pytest.fixture(scope="module")
def saved(files):
    out = files["dir"] / "exp01.rrd"
    prepared = view.save([files["replay"]], out)
    return {"rrd": out, "prepared": prepared, "log": load(files["replay"])}


# --- the entity-path mapping ---------------------------------------------------------------


def test_entity_paths_follow_the_data_model():
    paths = {s.name: view.entity_path("exp01", s) for s in LOG_SIGNALS[1:] + REPLAY_SIGNALS[1:]}
    assert len(set(paths.values())) == len(paths)
    expected = {
        "temperature_c": "/exp01/temperature/measured",
        "temperature_hat_replay_c": "/exp01/temperature/twin",
        "temperature_hat_c": "/exp01/temperature/online_twin",
        "temperature_set_c": "/exp01/temperature/set",
        "spindle_torque_nm": "/exp01/torque/measured",
        "spindle_torque_model_nm": "/exp01/torque/model",
        "process_torque_model_nm": "/exp01/torque/process_model",
        "spindle_speed_rpm": "/exp01/speed/actual",
        "spindle_speed_set_rpm": "/exp01/speed/set",
        "spindle_speed_set_replay_rpm": "/exp01/speed/replay_set",
        "axial_force_n": "/exp01/force/actual",
        "axial_force_set_n": "/exp01/force/set",
        "soft_sensor_ill_conditioned": "/exp01/soft_sensor/ill_conditioned",
        "observer_saturated": "/exp01/soft_sensor/saturated",
        "controller_active": "/exp01/controller/active",
        "l1_sigma_hat_rpm": "/exp01/controller/sigma_hat",
        "welding_speed_mm_min": "/exp01/motion/welding_speed",
    }
    for name, path in expected.items():
        assert paths[name] == path
    assert view.entity_path("exp01", view.TEMPERATURE_ERROR) == "/exp01/temperature/error"
    twin = REPLAY_SIGNALS[1]
    assert view.entity_path("exp01", twin, "K_i_800") == "/exp01/temperature/twin_K_i_800"


def test_sanitise_and_experiment_root():
    assert view.sanitise("exp 01/a.b") == "exp_01_a_b"
    assert view.sanitise("…") == "log"
    assert view.experiment_root(WeldLog(time_s=np.zeros(1), path="/x/weld 3.replay.mcap")) \
        == "weld_3"
    assert view.experiment_root(WeldLog(time_s=np.zeros(1), path="run-7.csv.gz")) == "run-7"
    exp = params.with_overrides(params.Experiment(), ["experiment.id=Exp #2"])
    assert view.experiment_root(WeldLog(time_s=np.zeros(1), experiment=exp,
                                        path="a.mcap")) == "Exp_2"


def test_parse_compare():
    v = view.parse_compare("twin.K_i=800,1200")
    assert [x.suffix for x in v] == ["K_i_800", "K_i_1200"]
    assert [x.assignment for x in v] == ["twin.K_i=800", "twin.K_i=1200"]
    v = view.parse_compare(["twin.K_p=0.15", "controller.T_corr_k=-5,2.5"])
    assert [x.suffix for x in v] == ["K_p_0p15", "T_corr_k_m5", "T_corr_k_2p5"]
    with pytest.raises(ParameterError, match="expected section.key=V1,V2"):
        view.parse_compare("twin.K_i")
    with pytest.raises(ParameterError, match="expected section.key=V1,V2"):
        view.parse_compare("twin.K_i=800,")
    with pytest.raises(ParameterError, match=r"--compare 'twin.K_x=1': unknown key 'K_x'"):
        view.parse_compare("twin.K_x=1")
    with pytest.raises(ParameterError, match="given twice"):
        view.parse_compare("twin.K_i=800,800")


# --- a saved recording, sample for sample --------------------------------------------------


def test_every_signal_sample_for_sample(saved):
    log, got = saved["log"], scalars(saved["rrd"])
    rows = np.arange(log.n_rows)
    for s in LOG_SIGNALS[1:]:
        path = view.entity_path("exp01", s)
        if s.name in log.signals:
            e = got[path]
            assert same(e["values"], log.signals[s.name]), s.name
            assert np.array_equal(e["sample"], rows)
            assert np.array_equal(e["weld_time"], ns(log.time_s))
        elif s.name in log.sparse:
            t, v = log.sparse[s.name]
            e = got[path]
            assert len(e["values"]) == len(v) == 10  # native samples, not held rows
            assert same(e["values"], v)
            assert np.array_equal(e["weld_time"], ns(t))
            assert np.array_equal(e["sample"], np.searchsorted(log.time_s, t, "right") - 1)
        elif s.name == "temperature_set_c":  # not logged: [controller] T_set_c, constant
            assert np.all(got[path]["values"] == 500.0)
            assert np.array_equal(got[path]["sample"], rows)
        else:
            assert path not in got
    for s in REPLAY_SIGNALS[1:]:
        e = got[view.entity_path("exp01", s)]
        assert same(e["values"], log.replay[s.name]), s.name
        assert np.array_equal(e["sample"], rows)


def test_temperature_error_at_the_thermocouple_samples(saved):
    log, got = saved["log"], scalars(saved["rrd"])
    t, T = log.sparse["temperature_c"]
    r = np.searchsorted(log.time_s, t, "right") - 1
    e = got["/exp01/temperature/error"]
    assert np.array_equal(e["sample"], r)
    assert same(e["values"], log.replay["temperature_hat_replay_c"][r] - T)


def test_both_timelines_on_every_series(saved):
    for ch in RrdReader(str(saved["rrd"])).stream().to_chunks():
        if not ch.is_static:
            assert sorted(ch.timeline_names) == ["sample", "weld_time"], ch.entity_path
    kinds = {}
    for ch in RrdReader(str(saved["rrd"])).stream().to_chunks():
        if not ch.is_static:
            sch = ch.to_record_batch().schema
            kinds = {n: str(sch.field(n).type) for n in ("weld_time", "sample")}
            break
    assert kinds == {"weld_time": "duration[ns]", "sample": "int64"}


def test_styles_documents_and_events(saved):
    st = static_components(saved["rrd"])
    twin = st["/exp01/temperature/twin"]
    assert twin["SeriesLines:names"] == ["T̂ (replay)"]
    assert twin["SeriesLines:colors"] and twin["SeriesLines:widths"]
    assert st["/exp01/temperature/error"]["SeriesPoints:names"] == ["T̂ − T"]
    assert "SeriesLines:interpolation_mode" in st["/exp01/speed/replay_set"]
    info = st["/exp01/info"]
    assert info["TextDocument:media_type"] == ["text/markdown"]
    assert info["TextDocument:text"][0].startswith("# exp01")
    assert "stored replay, controller mode closed_loop" in info["TextDocument:text"][0]
    assert "| `twin.K_i` | 1000 |" in st["/exp01/parameters"]["TextDocument:text"][0]
    texts = []
    for ch in RrdReader(str(saved["rrd"])).stream().to_chunks():
        if ch.entity_path == "/exp01/events":
            b = ch.to_record_batch()
            texts += [x[0] for x in b.column("TextLog:text").to_pylist()]
            assert sorted(ch.timeline_names) == ["sample", "weld_time"]
    assert any(t.startswith("weld begins") for t in texts)
    assert "controller on (logged)" in texts


def test_blueprint_is_stored_in_the_file(saved):
    r = RrdReader(str(saved["rrd"]))
    assert [e.application_id for e in r.recordings()] == ["fswlog"]
    assert [e.application_id for e in r.blueprints()] == ["fswlog"]
    rows = dict(blueprint_rows(saved["rrd"]))
    assert rows["/time_panel"]["TimePanelBlueprint:timeline"] == ["weld_time"]
    v = views(saved["rrd"])
    temp = v["Temperature T, T̂ [°C]"]
    assert temp["class"] == "TimeSeries"
    assert {"/exp01/temperature/measured", "/exp01/temperature/twin",
            "/exp01/temperature/set"} <= set(temp["contents"])
    lo, hi = temp["range"]
    T = saved["log"].sparse["temperature_c"][1]
    assert lo <= np.nanmin(T) and hi >= np.nanmax(T)
    assert set(v["Error T̂ − T [K]"]["contents"]) == {"/exp01/temperature/error"}
    assert set(v["Spindle speed n, n_set [1/min]"]["contents"]) == {
        "/exp01/speed/actual", "/exp01/speed/set", "/exp01/speed/replay_set"}
    assert {"/exp01/torque/measured", "/exp01/torque/model"} <= set(
        v["Spindle torque: measured vs model [N·m]"]["contents"])
    assert "Axial force F_z [N]" in v
    assert v["Soft-sensor and controller flags [0/1]"]["range"] == [-0.05, 1.05]
    assert v["Experiment"]["class"] == "TextDocument"
    assert v["Phases and controller"]["class"] == "TextLog"


def test_save_is_headless(files, tmp_path, monkeypatch):
    def refuse(*_a, **_k):
        raise AssertionError("a viewer or server was started")

    for name in ("spawn", "connect_grpc", "serve_grpc"):
        monkeypatch.setattr(rr.RecordingStream, name, refuse)
    monkeypatch.setattr(rr, "serve_web_viewer", refuse)
    out = tmp_path / "h.rrd"
    view.save([files["replay"]], out)
    assert RrdReader(str(out)).recordings()
    assert [p.name for p in tmp_path.iterdir()] == ["h.rrd"]  # no temporary left


def test_output_exists_needs_force(files, tmp_path):
    out = tmp_path / "o.rrd"
    out.write_bytes(b"x")
    with pytest.raises(OutputExistsError, match="exists; use --force"):
        view.save([files["replay"]], out)
    view.save([files["replay"]], out, force=True)
    assert "/exp01/torque/measured" in scalars(out)


# --- replays: stored, on the fly, recomputed, compared ------------------------------------------


def test_raw_log_replayed_on_the_fly_twin_only(tmp_path):
    with pytest.warns(FswlogWarning, match="controller not replayed"):
        p = view.prepare(load(CANONICAL))
    assert (p.replay_source, p.replay_mode) == ("replayed", "off")
    assert p.root == "canonical"
    leaves = set(p.leaves())
    assert "temperature/twin" in leaves and "speed/replay_set" not in leaves
    out = tmp_path / "c.rrd"
    rec = view.build_recording([p])
    view.write_rrd(rec, out)
    ref, _ = replay_log(load(CANONICAL), mode="off")
    got = scalars(out)
    assert same(got["/canonical/temperature/twin"]["values"],
                ref.replay["temperature_hat_replay_c"])


def test_set_point_override_replays_the_controller():
    log = load(CANONICAL)
    p = view.prepare(log, overrides=["controller.T_set_c=500"])
    assert (p.replay_source, p.replay_mode) == ("replayed", "closed_loop")
    by = {s.leaf: s for s in p.series}
    assert np.all(by["temperature/set"].values == 500.0)
    ref, _ = replay_log(load(CANONICAL, overrides=["controller.T_set_c=500"]))
    assert same(by["speed/replay_set"].values, ref.replay["spindle_speed_set_replay_rpm"])
    assert log.replay is None  # the caller's log is untouched


def test_overrides_recompute_a_stored_replay(files):
    log = load(files["replay"])
    p = view.prepare(log, overrides=["twin.K_i=800"])
    assert p.replay_source == "recomputed"
    ref, _ = replay_log(load(files["mcap"], overrides=["twin.K_i=800"]))
    twin = next(s for s in p.series if s.leaf == "temperature/twin")
    assert same(twin.values, ref.replay["temperature_hat_replay_c"])
    assert not same(twin.values, log.replay["temperature_hat_replay_c"])


def test_compare_overlays_replays(files, tmp_path):
    out = tmp_path / "cmp.rrd"
    view.save([files["replay"]], out, compare="twin.K_i=800,1200")
    got = scalars(out)
    for k in (800, 1200):
        ref, _ = replay_log(load(files["mcap"], overrides=[f"twin.K_i={k}"]))
        e = got[f"/exp01/temperature/twin_K_i_{k}"]
        assert same(e["values"], ref.replay["temperature_hat_replay_c"])
        assert f"/exp01/torque/model_K_i_{k}" in got
        assert f"/exp01/temperature/error_K_i_{k}" in got
    assert same(got["/exp01/temperature/twin"]["values"],
                load(files["replay"]).replay["temperature_hat_replay_c"])  # stored kept
    temp = views(out)["Temperature T, T̂ [°C]"]["contents"]
    assert {"/exp01/temperature/twin_K_i_800", "/exp01/temperature/twin_K_i_1200"} <= set(temp)
    st = static_components(out)
    assert st["/exp01/temperature/twin_K_i_800"]["SeriesLines:names"] == [
        "T̂ (replay) [twin.K_i=800]"]


def test_campaign_is_one_recording_with_a_tab_per_experiment(files, tmp_path):
    out = tmp_path / "campaign.rrd"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FswlogWarning)
        prepared = view.save([files["replay"], files["mcap"], CANONICAL], out)
    assert [p.root for p in prepared] == ["exp01", "exp01_2", "canonical"]
    r = RrdReader(str(out))
    assert len(r.recordings()) == 1 and len(r.blueprints()) == 1
    got = scalars(out)
    for root in ("exp01", "exp01_2", "canonical"):
        assert f"/{root}/torque/measured" in got
    rows = dict(blueprint_rows(out))
    root_id = bytes(rows["/viewport"]["ViewportBlueprint:root_container"][0]).hex()
    containers = {ent.split("/")[-1].replace("-", ""): c for ent, c in rows.items()
                  if ent.startswith("/container/")}
    root = containers[root_id]
    assert root["ContainerBlueprint:container_kind"] == [1]  # tabs
    tab_names = [containers[c.split("/")[-1].replace("-", "")]
                 ["ContainerBlueprint:display_name"][0]
                 for c in root["ContainerBlueprint:contents"]]
    assert tab_names == ["exp01", "exp01", "canonical"]


# --- a WeldLog built by hand -----------------------------------------------------------------


def hand_log() -> WeldLog:
    t = np.round(np.arange(50) * 0.01, 10)
    n = len(t)
    tc_t = np.array([-0.05, 0.0, 0.1, 0.2, 0.3, 0.4])  # one sample before the log
    return WeldLog(
        time_s=t,
        signals={"spindle_torque_nm": np.linspace(20, 30, n),
                 "spindle_speed_rpm": np.full(n, 1000.0),
                 "axial_force_n": np.full(n, 8000.0),
                 "temperature_hat_c": np.linspace(400, 450, n)},
        sparse={"temperature_c": (tc_t, np.array([390.0, 400, 410, 420, np.nan, 440]))},
        replay={"temperature_hat_replay_c": np.linspace(401, 451, n),
                "spindle_torque_model_nm": np.linspace(21, 31, n)},
        experiment=params.with_overrides(params.Experiment(), ["experiment.id=hand"]),
        path="hand.mcap")


def test_build_recording_from_a_weldlog(tmp_path):
    log = hand_log()
    rec = view.build_recording([log])
    assert isinstance(rec, rr.RecordingStream)
    out = tmp_path / "hand.rrd"
    view.write_rrd(rec, out)
    got = scalars(out)
    assert same(got["/hand/temperature/online_twin"]["values"], log.signals["temperature_hat_c"])
    assert same(got["/hand/temperature/twin"]["values"], log.replay["temperature_hat_replay_c"])
    tc = got["/hand/temperature/measured"]
    assert same(tc["values"], log.sparse["temperature_c"][1])
    assert list(tc["sample"]) == [-1, 0, 10, 20, 30, 40]  # -1: weld_time only
    assert np.array_equal(tc["weld_time"], ns(log.sparse["temperature_c"][0]))
    err = got["/hand/temperature/error"]
    assert list(err["sample"]) == [0, 10, 20, 30, 40]
    t_hat = log.replay["temperature_hat_replay_c"]
    assert same(err["values"], t_hat[[0, 10, 20, 30, 40]] - [400, 410, 420, np.nan, 440])
    assert "/hand/speed/replay_set" not in got  # only what the stored replay has


def test_prepared_log_pickles():
    p = view.prepare(hand_log())
    q = pickle.loads(pickle.dumps(p))
    assert q.root == "hand" and q.leaves() == p.leaves()
    assert same(q.series[0].values, p.series[0].values)


def test_serve_over_grpc(files):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rec, uri, prepared = view.serve([files["replay"]], grpc_port=port)
    try:
        assert uri.startswith("rerun+http://") and f":{port}/" in uri
        assert prepared[0].root == "exp01"
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass  # something listens
    finally:
        rec.disconnect()


# --- MCAP straight into Rerun ----------------------------------------------------------------


def test_rerun_mcap_convert_decodes_the_weld_samples(tmp_path):
    mcap, rrd = tmp_path / "c.mcap", tmp_path / "c.rrd"
    ingest(str(CANONICAL), str(mcap))
    exe = Path(sys.executable).parent / "rerun"
    res = subprocess.run([str(exe), "mcap", "convert", str(mcap), "-o", str(rrd),
                          "--application-id", "fswlog_mcap"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    log = load(mcap)
    msgs: dict[str, list[dict]] = {}
    for ch in RrdReader(str(rrd)).stream().to_chunks():
        b = ch.to_record_batch()
        if "fswlog.WeldSample:message" in b.schema.names:
            msgs.setdefault(ch.entity_path, []).extend(
                x[0] for x in b.column("fswlog.WeldSample:message").to_pylist())
    weld = msgs["/weld"]
    assert len(weld) == log.n_rows == 20
    assert weld[0]["spindle_torque_nm"] == log.signals["spindle_torque_nm"][0]
    assert [m["spindle_speed_rpm"] for m in weld] == list(log.signals["spindle_speed_rpm"])
    assert weld[0]["temperature_c"] is None  # multi-rate: its own channel
    t, v = log.sparse["temperature_c"]
    tc = msgs["/weld/temperature_c"]
    assert [m["time_s"] for m in tc] == list(t)
    assert same([np.nan if m["temperature_c"] is None else m["temperature_c"] for m in tc], v)


def test_rerun_verifies_the_file_and_its_footer(saved):
    exe = Path(sys.executable).parent / "rerun"
    res = subprocess.run([str(exe), "rrd", "verify", "--check-footers", "true",
                          str(saved["rrd"])], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


def test_serve_refuses_a_port_in_use(files):
    with socket.socket() as s:
        s.bind(("0.0.0.0", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(FswlogError, match=f"cannot serve on port {port}"):
            view.serve([files["replay"]], grpc_port=port)

"""Helpers shared by the tests (import them: ``from tests.helpers import cli_ok``)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fswlog import params
from fswlog.errors import FswlogWarning, InputError

REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "tests" / "data"


def rerun_check(path) -> subprocess.CompletedProcess:
    """`rerun mcap check FILE` with the rerun CLI shipped in rerun-sdk."""
    exe = Path(sys.executable).parent / "rerun"
    return subprocess.run([str(exe), "mcap", "check", str(path)], capture_output=True,
                          text=True, timeout=120)


def cli(*args):
    """Run ``fswlog ARGS...`` in-process (click's CliRunner); returns the result."""
    from click.testing import CliRunner

    from fswlog.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


def one_error_line(result) -> str:
    """The single ``error: …`` line of a failed command (no traceback)."""
    assert result.exit_code != 0
    errors = [ln for ln in result.stderr.strip().splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, result.stderr
    assert "Traceback" not in result.stderr
    return errors[0]


def cli_ok(*args):
    """``cli(...)`` that must succeed (exit 0)."""
    r = cli(*args)
    assert r.exit_code == 0, r.output
    return r


# --- raw logs written in tmp_path (the io tests) ------------------------------------------------

#: The header of a CSV with the signals a twin replay needs.
TWIN_HEADER = "time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n"


def write_log(tmp_path: Path, text: str | bytes, name: str = "log.csv") -> Path:
    """Write *text* (UTF-8) or bytes to ``tmp_path / name``."""
    p = tmp_path / name
    p.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return p


def twin_rows(n: int = 5, start: float = 0.0) -> str:
    """*n* CSV rows under :data:`TWIN_HEADER`, 10 ms apart from *start* [s]."""
    return "".join(f"{start + k / 100!r},{20 + k},1000,8300\n" for k in range(n))


def read_raises(path, match, **kw) -> InputError:
    """``read_table(path, **kw)`` must raise an InputError matching *match* that names a
    file; returns it."""
    from fswlog.io import read_table

    with pytest.raises(InputError, match=match) as info:
        read_table(path, **kw)
    assert info.value.path is not None
    return info.value


def strict_warnings() -> Iterator[None]:
    """Fixture body: FswlogWarning and RuntimeWarning are errors unless a test expects
    them (``pytest.warns``). Use as ``_strict = pytest.fixture(autouse=True)(strict_warnings)``."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", FswlogWarning)
        warnings.simplefilter("error", RuntimeWarning)
        yield


# --- canonical logs (the dataset, ingest and export tests) ------------------------------------


def write_canonical_csv(path, n=500, seed=0, *, all_signals=True) -> dict[str, np.ndarray]:
    """Write a CSV with canonical headers (every signal, or the twin's four) of *n* rows
    of seeded noise, each value as ``repr``; returns the columns written."""
    rng = np.random.default_rng(seed)
    cols = {
        "time_s": np.arange(n) * 0.001,
        "spindle_torque_nm": rng.normal(110, 2, n),
        "spindle_speed_rpm": rng.normal(1000, 3, n),
        "axial_force_n": rng.normal(8300, 20, n),
    }
    if all_signals:
        cols.update({
            "spindle_speed_set_rpm": np.full(n, 1000.0),
            "axial_force_set_n": np.full(n, 8300.0),
            "temperature_c": rng.normal(450, 5, n),
            "temperature_hat_c": rng.normal(450, 5, n),
            "temperature_set_c": np.full(n, 530.0),
            "controller_active": (np.arange(n) > n // 2).astype(float),
            "welding_speed_mm_min": np.full(n, 200.0),
            "tool_position_mm": np.arange(n) * 0.01,
        })
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(n):
            f.write(",".join(repr(float(c[i])) for c in cols.values()) + "\n")
    return cols


# --- real lab exports of one weld (issue #12) ---------------------------------------------------

#: The weld's start, as a robot cell's PLC stamps it.
REAL_START = "2024-03-12T08:15:03.250"
#: Canonical name -> the German header of the cell's export.
REAL_HEADERS = {"time_s": "Zeit", "spindle_torque_nm": "Drehmoment [Nm]",
                "spindle_speed_rpm": "Drehzahl [1/min]", "axial_force_n": "Kraft [kN]",
                "temperature_c": "Temperatur [°C]"}
#: The MAP file every messy variant is read with (one for all files of the weld).
REAL_MAP = """[columns]
time_s = ["Zeit", "Zeitstempel"]
spindle_torque_nm = "Drehmoment"
spindle_speed_rpm = "Drehzahl"
axial_force_n = "Kraft"
temperature_c = ["Temperatur", "TC1"]
"""


class RealWeld:
    """One weld at 1 kHz (times k ms after :data:`REAL_START`) with a thermocouple at
    10 Hz with dropouts, as decimal text: the clean log and the ways a lab exports it."""

    def __init__(self, n: int = 1200, seed: int = 3) -> None:
        rng = np.random.default_rng(seed)
        self.n = n
        self.ms = np.arange(n, dtype=np.int64)
        self.torque = [f"{v:.2f}" for v in rng.normal(110, 2, n)]
        self.speed = [f"{v:.1f}" for v in rng.normal(1000, 3, n)]
        self.force_kn = [f"{v:.3f}" for v in rng.normal(8.3, 0.02, n)]
        tc = [k for k in range(0, n, 100) if k not in (300, 400, 900)]  # dropouts
        self.tc_rows = tc
        self.temp = {k: f"{v:.1f}" for k, v in zip(tc, rng.normal(420, 5, len(tc)), strict=True)}
        self.start_ns = int(np.datetime64(REAL_START, "ns").astype(np.int64))

    def clean_csv(self, path: Path) -> Path:
        """The clean log: canonical headers, seconds as ``k/1000`` text, force in N."""
        lines = ["time_s,spindle_torque_nm,spindle_speed_rpm,axial_force_n [kN],"
                 "temperature_c"]
        for k in range(self.n):
            lines.append(f"{k / 1000:.3f},{self.torque[k]},{self.speed[k]},{self.force_kn[k]},"
                         f"{self.temp.get(k, '')}")
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return path

    def stamp(self, k: int, form: str) -> str:
        """Row *k*'s time written in *form*."""
        ns = self.start_ns + int(self.ms[k]) * 10**6
        iso = str(np.datetime64(ns, "ns"))[:23]  # YYYY-MM-DDTHH:MM:SS.fff
        if form == "iso":
            return iso
        if form == "space_comma":
            return iso.replace("T", " ").replace(".", ",")
        if form == "german":
            d, t = iso.split("T")
            y, m, day = d.split("-")
            return f"{day}.{m}.{y} {t}"
        if form == "epoch_s":
            return f"{ns // 10**9}.{(ns // 10**6) % 1000:03d}"
        if form == "epoch_ms":
            return str(ns // 10**6)
        if form == "epoch_ns":
            return str(ns)
        if form == "seconds":
            return f"{k / 1000:.3f}"
        raise ValueError(form)

    def messy_csv(self, path: Path, *, form: str = "iso", delimiter: str = "\t",
                  decimal: str = ",", block: bool = True, with_tc: bool = True,
                  encoding: str = "utf-8") -> Path:
        """The cell's export: a metadata block, German headers, *delimiter*, *decimal*,
        the clock in *form*, written in *encoding*."""
        def num(text: str) -> str:
            return text.replace(".", decimal)

        names = ["time_s", "spindle_torque_nm", "spindle_speed_rpm", "axial_force_n"]
        if with_tc:
            names.append("temperature_c")
        lines = []
        if block:
            lines += [f"Anlage:{delimiter}KUKA KR500 FSW-Zelle 2", f"Datum:{delimiter}12.03.2024",
                      f"Bediener:{delimiter}Müller", ""]
        lines.append(delimiter.join(REAL_HEADERS[c] for c in names))
        for k in range(self.n):
            t = self.stamp(k, form)
            row = [num(t) if form in ("seconds", "epoch_s") else t, num(self.torque[k]),
                   num(self.speed[k]), num(self.force_kn[k])]
            if with_tc:
                row.append(num(self.temp.get(k, "")))
            lines.append(delimiter.join(row))
        path.write_bytes(("\r\n".join(lines) + "\r\n").encode(encoding))
        return path

    def tc_csv(self, path: Path, *, form: str = "iso", encoding: str = "cp1252") -> Path:
        """The thermocouple logger's own file: 10 Hz with dropouts, its own time header,
        ``;`` and a decimal comma."""
        lines = ["Logger:;TC-08 °C", "Zeitstempel;TC1 [°C]"]
        def stamp(k: int) -> str:
            s = self.stamp(k, form)
            return s.replace(".", ",") if form == "seconds" else s

        lines += [f"{stamp(k)};{self.temp[k].replace('.', ',')}" for k in self.tc_rows]
        path.write_bytes(("\n".join(lines) + "\n").encode(encoding))
        return path


#: How a test hands a raw log its mapping: ``--map``, ``<stem>.map.toml``, ``fswlog.map.toml``.
MAP_WAYS = ("option", "stem", "folder")


def write_mapped_weld(folder: Path, way: str, stem: str = "weld") -> tuple[Path, list[str]]:
    """Write *folder*/<stem>.csv, a :class:`RealWeld` with the cell's German headers (it
    reads only with :data:`REAL_MAP`), and its experiment file (``id = <stem>``);
    the mapping goes where *way* (one of :data:`MAP_WAYS`) says. Returns the log and the
    command-line arguments that pass the mapping (``--map FILE`` for ``option``)."""
    folder.mkdir(parents=True, exist_ok=True)
    w = RealWeld()
    src = folder / f"{stem}.csv"
    lines = [",".join(REAL_HEADERS.values())]
    lines += [f"{k / 1000:.3f},{w.torque[k]},{w.speed[k]},{w.force_kn[k]},{w.temp.get(k, '')}"
              for k in range(w.n)]
    src.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (folder / f"{stem}.toml").write_text(f'[experiment]\nid = "{stem}"\n', encoding="utf-8")
    return src, _place_mapping(REAL_MAP, folder, stem, way)


def _place_mapping(text: str, folder: Path, stem: str, way: str) -> list[str]:
    """Write the MAP file *text* where *way* says: beside *folder* (``option``; returns
    ``["--map", FILE]``), as ``<stem>.map.toml`` or ``fswlog.map.toml`` in *folder*."""
    args: list[str] = []
    if way == "option":
        elsewhere = folder.parent / f"{folder.name}-maps"
        elsewhere.mkdir(exist_ok=True)
        map_file = elsewhere / "cell2.toml"
        args = ["--map", str(map_file)]
    elif way == "stem":
        map_file = folder / f"{stem}.map.toml"
    elif way == "folder":
        map_file = folder / "fswlog.map.toml"
    else:
        raise ValueError(f"unknown way {way!r}; expected one of {MAP_WAYS}")
    map_file.write_text(text, encoding="utf-8")
    return args


def write_mapped_copy(src: str | Path, folder: Path, way: str) -> tuple[Path, list[str]]:
    """A copy of the canonical raw log *src* (e.g. from :func:`short_welds`) in *folder*
    with every header renamed to ``Kanal <name>``, so that it reads only with its
    mapping, and its experiment file; the mapping goes where *way* (one of
    :data:`MAP_WAYS`) says, as in :func:`write_mapped_weld`."""
    import gzip

    from fswlog.io.suffixes import log_stem

    src = Path(src)
    stem = log_stem(src.name)
    raw = gzip.decompress(src.read_bytes()) if src.name.endswith(".gz") else src.read_bytes()
    lines = raw.decode("utf-8").splitlines()
    k = next(i for i, ln in enumerate(lines) if ln and not ln.startswith("#"))
    names = lines[k].split(",")
    lines[k] = ",".join(f"Kanal {n}" for n in names)
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"{stem}.csv"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (folder / f"{stem}.toml").write_bytes((src.parent / f"{stem}.toml").read_bytes())
    text = "[columns]\n" + "".join(f'{n} = "Kanal {n}"\n' for n in names)
    return out, _place_mapping(text, folder, stem, way)


# --- short simulated welds (calibration and sweep tests) ------------------------------------

#: Plant settings of a short step weld: one n_set level, 4 s of weld phase.
SHORT_WELD = ("plant.first_level_s=4.0", "plant.pyramid=false", "plant.plunge_s=3.0",
              "plant.dwell_s=2.0")


def short_welds(out_dir: Path, numbers=(1, 2, 9), mismatch: str = "smooth") -> list[str]:
    """Short Table-1 welds simulated with the *mismatch* plant into *out_dir* (raw CSV +
    TOML); returns the CSV paths in the order of *numbers*."""
    from fswlog import params, simulate

    paths = []
    for n in numbers:
        exp = simulate.paper_experiment(n, mismatch)
        one_level = f"plant.n_last_rpm={exp.plant['n_first_rpm']}"
        exp = params.with_overrides(exp, [*SHORT_WELD, one_level])
        res = simulate.simulate(exp)
        csv, _toml = simulate.write_raw(res, out_dir, stem=f"exp{n:02d}", force=True)
        paths.append(str(csv))
    return paths


SAMPLE_LOGS = REPO / "sample_logs"


def decimated_exp01(tmp_path: Path, every: int) -> str:
    """exp01_simulated with every *every*-th base-clock row (every thermocouple sample
    kept on the row before it) and its experiment file at the matching sample period;
    the CSV's path."""
    df = pd.read_csv(SAMPLE_LOGS / "exp01_simulated.csv.gz", comment="#")
    rows = df.iloc[::every].copy()
    tc, t = df["temperature_c"].to_numpy(), df["time_s"].to_numpy()
    idx = np.flatnonzero(np.isfinite(tc))
    col = np.full(len(rows), np.nan)
    col[np.searchsorted(rows["time_s"].to_numpy(), t[idx], side="right") - 1] = tc[idx]
    rows["temperature_c"] = col  # every thermocouple sample kept
    out = tmp_path / f"exp01_{every}.csv"
    rows.to_csv(out, index=False)
    exp = params.load(SAMPLE_LOGS / "exp01_simulated.toml")
    exp = dataclasses.replace(exp, experiment=dataclasses.replace(
        exp.experiment, sample_period_s=0.001 * every))
    (tmp_path / f"exp01_{every}.toml").write_text(params.to_toml(exp))
    return str(out)


def write_multi_rate_torque_mcap(path: Path) -> Path:
    """A 300-row MCAP weld log whose spindle torque is multi-rate (every third row), so
    replay cannot stream it and falls back to the in-memory path."""
    import numpy as np

    from fswlog import dataset
    from fswlog.outputs import atomic_output

    n = 300
    log = dataset.WeldLog(time_s=np.arange(n) * 0.001)
    log.signals["spindle_speed_rpm"] = np.full(n, 1000.0)
    log.signals["axial_force_n"] = np.full(n, 8300.0)
    keep = np.arange(0, n, 3)
    log.sparse["spindle_torque_nm"] = (log.time_s[keep], np.full(len(keep), 110.0))
    with atomic_output(path) as f:
        dataset.write_mcap(log, f)
    return path

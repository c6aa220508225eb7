"""Regenerate the raw-log fixtures in this directory.

Run from anywhere: ``python tests/data/raw/make_fixtures.py``. Every file is small (a few
KB) and deterministic in content (the Parquet, MAT and MF4 writers stamp their own
version or date into headers, so those bytes may differ between runs; the values do not).

Files
-----
canonical.csv, canonical.csv.gz
    Canonical headers, repr() floats, two '#' comment lines, empty cells, a literal
    ``nan`` and ``inf``, a text and a numeric unmapped column.
foreign_de.csv (+ foreign_de.map.toml)
    German export: CRLF, ``;`` and decimal commas, German headers with units, force in
    kN, negative torque, a 10 Hz thermocouple on a 100 Hz base (empty cells between its
    samples), 2 s of data, an unmapped numeric and an unmapped text column.
canonical.parquet
    Canonical names; int64 set speed, boolean controller flag, a null temperature, a NaN
    temperature, a string column.
canonical.mat
    MATLAB v5: top-level vectors with canonical names, a scalar and a cellstr column.
foreign.mf4
    MF4 with channel units: group 0 at 100 Hz (Drehmoment [Nm], Drehzahl [1/min],
    Kraft [kN]), group 1 at 10 Hz (Temperatur [°C]).
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def de(x: float, digits: int) -> str:
    """A number the way a German export writes it."""
    return f"{x:.{digits}f}".replace(".", ",")


def canonical_csv() -> bytes:
    rng = np.random.default_rng(20201)
    header = ("time_s,spindle_torque_nm,spindle_speed_rpm,spindle_speed_set_rpm,"
              "axial_force_n,temperature_c,controller_active,operator_note,coolant_l_min")
    lines = ["# fswlog canonical CSV fixture", "# 100 Hz, 20 rows", header]
    for k in range(20):
        t = k * 0.01
        torque = float(20.0 + rng.random())
        n = float(1000.0 - rng.random() * 1e-3)
        n_set = 1000 if k < 10 else 990
        force = float(8300.0 + rng.standard_normal() * 10.0)
        temp = "" if k % 2 else repr(float(400.0 + rng.random() * 50.0))
        if k == 4:
            temp = "nan"
        if k == 8:
            temp = "inf"
        active = "1" if k >= 10 else "0"
        note = {0: "start", 10: "step n_set"}.get(k, "")
        coolant = "" if k == 3 else repr(float(rng.random() * 2.0))
        lines.append(",".join([repr(t), repr(torque), repr(n), str(n_set), repr(force), temp,
                               active, note, coolant]))
    return ("\n".join(lines) + "\n").encode()


def foreign_de_csv() -> bytes:
    header = ("Zeit [s];Drehmoment [Nm];Drehzahl [1/min];Drehzahl Soll [1/min];Kraft [kN];"
              "Temperatur [°C];Regler aktiv [-];Vorschub [mm/min];Kommentar")
    lines = ["# Export: Schweißroboter KUKA KR 500-2 MT", "# Versuch 11; EN AW-6082-T6", header]
    for k in range(200):
        n_set = 1000 if k < 100 else 990
        n = 1000 if k < 105 else 990
        cells = [
            de(k / 100, 2),
            de(-(25.0 + 0.01 * (k % 37)), 2),
            str(n),
            str(n_set),
            de(8.3 + 0.001 * (k % 7), 3),
            de(450.0 + 0.5 * (k // 10), 1) if k % 10 == 0 else "",
            "1" if k >= 100 else "0",
            "100,0",
            {0: "Start", 100: "Drehzahlsprung"}.get(k, ""),
        ]
        lines.append(";".join(cells))
    return ("\r\n".join(lines) + "\r\n").encode("utf-8")


FOREIGN_DE_MAP = """\
# Mapping for foreign_de.csv: German export of the robot cell.
[columns]
time_s = "Zeit [s]"
spindle_torque_nm = "Drehmoment [Nm]"
spindle_speed_rpm = "Drehzahl [1/min]"
spindle_speed_set_rpm = "Drehzahl Soll"   # the name alone also matches "Drehzahl Soll [1/min]"
axial_force_n = "Kraft [kN]"
temperature_c = "Temperatur [°C]"
controller_active = "Regler aktiv [-]"

[csv]
delimiter = ";"
decimal = ","
"""


def canonical_parquet(path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = 20
    t = np.arange(n) * 0.01
    temp = [400.0 + k for k in range(n)]
    temp[3] = None
    temp[5] = float("nan")
    table = pa.table({
        "time_s": pa.array(t),
        "spindle_torque_nm": pa.array(-(20.0 + 0.25 * np.arange(n))),
        "spindle_speed_rpm": pa.array(np.full(n, 1000.0)),
        "spindle_speed_set_rpm": pa.array(np.full(n, 1000, dtype=np.int64)),
        "axial_force_n": pa.array(8300.0 + np.arange(n, dtype=float)),
        "temperature_c": pa.array(temp, type=pa.float64()),
        "controller_active": pa.array([k >= 10 for k in range(n)]),
        "phase": pa.array(["plunge" if k < 5 else "weld" for k in range(n)]),
    })
    pq.write_table(table, path)


def canonical_mat(path: Path) -> None:
    import scipy.io

    n = 20
    scipy.io.savemat(path, {
        "time_s": np.arange(n) * 0.01,
        "spindle_torque_nm": -(20.0 + 0.5 * np.arange(n)),
        "spindle_speed_rpm": np.full(n, 1200.0),
        "axial_force_n": 7800.0 + np.arange(n, dtype=float),
        "temperature_c": 420.0 + np.arange(n, dtype=float),
        "fs_hz": 100.0,
        "phase": np.array(["weld"] * n, dtype=object),
    }, oned_as="column")


def foreign_mf4(path: Path) -> None:
    from asammdf import MDF, Signal

    t = np.arange(200) * 0.01
    t_slow = np.arange(20) * 0.1
    mdf = MDF(version="4.10")
    mdf.append([
        Signal(-(25.0 + 0.01 * (np.arange(200) % 37)), t, name="Drehmoment", unit="Nm"),
        Signal(np.full(200, 1000.0), t, name="Drehzahl", unit="1/min"),
        Signal(8.3 + 0.001 * (np.arange(200) % 7), t, name="Kraft", unit="kN"),
    ], comment="100 Hz")
    mdf.append([Signal(450.0 + 0.5 * np.arange(20), t_slow, name="Temperatur", unit="°C")],
               comment="10 Hz thermocouple")
    mdf.save(path, overwrite=True)
    mdf.close()


def write_text_fixtures(out: Path) -> None:
    """The text fixtures (byte-for-byte deterministic)."""
    csv_bytes = canonical_csv()
    (out / "canonical.csv").write_bytes(csv_bytes)
    (out / "canonical.csv.gz").write_bytes(gzip.compress(csv_bytes, mtime=0))
    (out / "foreign_de.csv").write_bytes(foreign_de_csv())
    (out / "foreign_de.map.toml").write_bytes(FOREIGN_DE_MAP.encode("utf-8"))


def write_binary_fixtures(out: Path) -> None:
    """The Parquet, MAT and MF4 fixtures."""
    canonical_parquet(out / "canonical.parquet")
    canonical_mat(out / "canonical.mat")
    foreign_mf4(out / "foreign.mf4")


def main(out: Path = HERE) -> None:
    write_text_fixtures(out)
    write_binary_fixtures(out)
    for p in sorted(out.iterdir()):
        if p.suffix != ".py":
            print(f"{p.name:24s} {p.stat().st_size:6d} bytes")


if __name__ == "__main__":
    main()

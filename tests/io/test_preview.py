"""fswlog.io.preview: what `fswlog inspect` reports."""

from __future__ import annotations

from fswlog.io.mapping import mapping_from_dict
from fswlog.io.preview import inspect_raw
from tests.helpers import REAL_MAP, RealWeld


def test_preview_of_a_messy_export(tmp_path):
    import tomllib

    src = RealWeld(n=200).messy_csv(tmp_path / "w.csv")
    p = inspect_raw(src, mapping=mapping_from_dict(tomllib.loads(REAL_MAP)))
    assert p.format == "csv" and p.rows == 200 and p.time_format == "iso8601"
    assert p.detected == {"encoding": "utf-8", "delimiter": "\t", "decimal": ",",
                          "header_line": "5"}
    assert [c.signal for c in p.columns] == ["time_s", "spindle_torque_nm",
                                             "spindle_speed_rpm", "axial_force_n",
                                             "temperature_c"]
    assert p.missing == [] and p.metadata["Anlage"] == "KUKA KR500 FSW-Zelle 2"
    assert p.to_dict()["columns"][3]["unit"] == "kN"
    assert any("header line: 5" in ln for ln in p.table_lines())

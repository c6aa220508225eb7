"""fswlog.report.records: defaults of the report records, JSON key order, picklability."""

from __future__ import annotations

import dataclasses
import math
import pickle

import pytest

from fswlog.report.records import (
    FORMATS,
    KINDS,
    CampaignReport,
    Description,
    FileError,
    ReportOptions,
    Skipped,
    Source,
    ThermocoupleStats,
)


def test_kinds_and_formats():
    assert KINDS == ("rmspe", "steps", "control")
    assert FORMATS == ("table", "csv", "json", "markdown")


def test_report_options_defaults():
    o = ReportOptions()
    assert (o.kind, o.window, o.overrides, o.kelvin, o.settle_s, o.plot, o.mapping) == \
        ("rmspe", None, (), False, 10.0, False, None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.kind = "steps"  # type: ignore[misc]


def test_source_is_explicit_unless_found_in_a_folder():
    assert Source("a.mcap").explicit is True
    assert Source("a.mcap", explicit=False).explicit is False


DESCRIPTION = Description(alloy="AA6082", joint_type="butt", simulated=False,
                          welding_speed_mm_min=400.0, welding_speed_source="experiment",
                          axial_force_n=8000.0, axial_force_source="logged",
                          n_set_min_rpm=900.0, n_set_max_rpm=1100.0)


def test_description_as_dict_keeps_the_field_order():
    d = DESCRIPTION.as_dict()
    assert list(d) == ["alloy", "joint_type", "simulated", "welding_speed_mm_min",
                       "welding_speed_source", "axial_force_n", "axial_force_source",
                       "n_set_min_rpm", "n_set_max_rpm"]
    assert d["welding_speed_mm_min"] == 400.0 and d["axial_force_source"] == "logged"


def test_thermocouple_stats_as_dict_keeps_the_field_order():
    t = ThermocoupleStats("logged", 120, 0.1, 2, 0.5, 0.3)
    assert list(t.as_dict().items()) == [
        ("thermocouple_source", "logged"), ("thermocouple_samples_in_window", 120),
        ("thermocouple_median_period_s", 0.1), ("thermocouple_dropouts", 2),
        ("thermocouple_dropout_s", 0.5), ("thermocouple_longest_gap_s", 0.3)]


def test_campaign_report_defaults_and_ok():
    r = CampaignReport("rmspe", ReportOptions())
    assert (r.files, r.errors, r.skipped, r.summary, r.figures, r.notes) == \
        ([], [], [], None, [], [])
    assert r.ok
    r.skipped.append(Skipped("b.mcap", "open loop"))
    assert r.ok  # a skipped file is not a failure
    r.errors.append(FileError("a.mcap", "a.mcap: cannot read"))
    assert not r.ok
    # the mutable defaults are not shared between reports
    assert CampaignReport("rmspe", ReportOptions()).errors == []


def test_records_are_picklable():
    for rec in (ReportOptions(window=(1.0, None), overrides=("twin.K_i=1",)), Source("x"),
                FileError("x", "m"), Skipped("x", "r"), DESCRIPTION,
                ThermocoupleStats("logged", 1, math.inf, 0, 0.0, 0.0)):
        assert pickle.loads(pickle.dumps(rec)) == rec

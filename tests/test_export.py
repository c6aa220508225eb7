"""fswlog.export: every channel on the base clock to CSV or Parquet, bit-exact round trips."""

from __future__ import annotations

import numpy as np
import pytest

from fswlog import dataset
from fswlog.export import export
from fswlog.ingest import ingest
from fswlog.signals import LOG_SIGNALS
from tests.helpers import write_canonical_csv


def test_csv_mcap_export_round_trip_is_bit_exact(tmp_path):
    src = tmp_path / "weld.csv"
    cols = write_canonical_csv(src)
    ingest(str(src), str(tmp_path / "w.mcap"))
    export(dataset.read_mcap(tmp_path / "w.mcap"), tmp_path / "out.csv")
    from fswlog.io import read_table

    back = read_table(str(tmp_path / "out.csv"))
    assert list(back.columns) == [s.name for s in LOG_SIGNALS]  # data-model order
    for name, v in cols.items():
        assert back.columns[name].view(np.uint64).tolist() == v.view(np.uint64).tolist(), name


def test_parquet_export_round_trip(tmp_path):
    import pyarrow.parquet as pq

    src = tmp_path / "weld.csv"
    cols = write_canonical_csv(src, all_signals=False)
    ingest(str(src), str(tmp_path / "w.mcap"))
    export(dataset.read_mcap(tmp_path / "w.mcap"), tmp_path / "out.parquet")
    t = pq.read_table(tmp_path / "out.parquet")
    for name, v in cols.items():
        assert np.array_equal(t.column(name).to_numpy(), v)


def test_unknown_export_format(tmp_path):
    from fswlog.errors import InputError
    from fswlog.export import export_format

    assert export_format("a.CSV") == "csv" and export_format("a.pq") == "parquet"
    with pytest.raises(InputError, match=r"unknown export format '\.xlsx'; use \.csv or "
                                         r"\.parquet"):
        export_format(str(tmp_path / "a.xlsx"))

"""fswlog.errors: messages with file and place, exit codes, pickling, warnings."""

from __future__ import annotations

import pickle
import warnings

import pytest

from fswlog.errors import (
    FswlogError,
    FswlogWarning,
    InputError,
    McapError,
    OutputExistsError,
    ParameterError,
    VerificationError,
    warn,
)


def test_message_names_file_and_place():
    assert str(InputError("bad", path="a.csv", where="line 3")) == "a.csv: line 3: bad"
    assert str(ParameterError("bad", where="[twin] K_i")) == "[twin] K_i: bad"
    assert str(FswlogError("bad")) == "bad"


def test_hierarchy_and_exit_codes():
    assert issubclass(McapError, InputError) and issubclass(InputError, FswlogError)
    assert issubclass(OutputExistsError, FswlogError)
    assert FswlogError.exit_code == 1 and VerificationError.exit_code == 3


@pytest.mark.parametrize("cls", [InputError, McapError, ParameterError, VerificationError])
def test_errors_survive_a_process_pool(cls):
    err = pickle.loads(pickle.dumps(cls("bad", path="w.mcap", where="byte 7")))
    assert type(err) is cls and (err.message, err.path, err.where) == ("bad", "w.mcap", "byte 7")


def test_warn_emits_an_fswlog_warning():
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        warn("odd", path="a.csv", where="line 2")
    assert len(rec) == 1 and isinstance(rec[0].message, FswlogWarning)
    assert str(rec[0].message) == "a.csv: line 2: odd"

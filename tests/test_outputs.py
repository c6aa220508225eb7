"""Tests of fswlog.outputs: atomic outputs leave the target or nothing, never a
temporary file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from fswlog.errors import OutputExistsError
from fswlog.outputs import atomic_output


def leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.startswith(".fswlog-"))


class TestAtomicOutput:
    def test_writes_and_renames(self, tmp_path):
        out = tmp_path / "out.mcap"
        with atomic_output(out) as f:
            f.write(b"abc")
            assert not out.exists()  # nothing at the final name before success
            assert len(leftovers(tmp_path)) == 1
        assert out.read_bytes() == b"abc"
        assert leftovers(tmp_path) == []

    def test_refuses_existing_without_force(self, tmp_path):
        out = tmp_path / "out.mcap"
        out.write_bytes(b"old")
        with pytest.raises(OutputExistsError,
                           match="^" + re.escape(f"{out}: exists; use --force to overwrite it")):
            with atomic_output(out) as f:
                f.write(b"new")  # pragma: no cover - never reached
        assert out.read_bytes() == b"old"
        assert leftovers(tmp_path) == []

    def test_overwrites_with_force(self, tmp_path):
        out = tmp_path / "out.mcap"
        out.write_bytes(b"old")
        with atomic_output(out, force=True) as f:
            f.write(b"new")
        assert out.read_bytes() == b"new"
        assert leftovers(tmp_path) == []

    @pytest.mark.parametrize("existing", [False, True])
    def test_body_raises_leaves_nothing(self, tmp_path, existing):
        out = tmp_path / "out.mcap"
        if existing:
            out.write_bytes(b"old")
        with pytest.raises(RuntimeError, match="boom"):
            with atomic_output(out, force=True) as f:
                f.write(b"partial")
                raise RuntimeError("boom")
        assert leftovers(tmp_path) == []
        if existing:
            assert out.read_bytes() == b"old"
        else:
            assert not out.exists()
        assert sorted(p.name for p in tmp_path.iterdir()) == (["out.mcap"] if existing else [])

    def test_keyboard_interrupt_leaves_nothing(self, tmp_path):
        out = tmp_path / "out.mcap"
        with pytest.raises(KeyboardInterrupt):
            with atomic_output(out):
                raise KeyboardInterrupt
        assert list(tmp_path.iterdir()) == []

    def test_missing_folder(self, tmp_path):
        out = tmp_path / "no" / "such" / "out.mcap"
        with pytest.raises(OutputExistsError, match=re.escape(
                f"{out}: output folder {out.parent} does not exist")):
            with atomic_output(out):
                pass  # pragma: no cover
        assert not (tmp_path / "no").exists()

    def test_directory_target(self, tmp_path):
        with pytest.raises(OutputExistsError, match=re.escape(f"{tmp_path}: is a directory")):
            with atomic_output(tmp_path, force=True):
                pass  # pragma: no cover

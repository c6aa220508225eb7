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


class TestIssue15:
    def test_two_writers_racing_for_a_new_output(self, tmp_path):
        """Item 6: exactly one of two writers of one new name wins."""
        from fswlog.outputs import atomic_path

        out = tmp_path / "race.mcap"
        a, b = atomic_path(out), atomic_path(out)
        ta, tb = a.__enter__(), b.__enter__()  # both checked before either finished
        Path(ta).write_bytes(b"a")
        Path(tb).write_bytes(b"b")
        a.__exit__(None, None, None)
        with pytest.raises(OutputExistsError, match="another process created it"):
            b.__exit__(None, None, None)
        assert out.read_bytes() == b"a"
        assert leftovers(tmp_path) == []

    def test_dangling_symlink_is_not_replaced_without_force(self, tmp_path):
        """Item 15."""
        out = tmp_path / "o.mcap"
        out.symlink_to(tmp_path / "nowhere")
        with pytest.raises(OutputExistsError):
            with atomic_output(out) as f:
                f.write(b"x")  # pragma: no cover
        assert out.is_symlink()

    def test_inputs_are_never_outputs(self, tmp_path):
        """Item 5: --force or not, through links too."""
        from fswlog.errors import InputError

        meta = tmp_path / "w.toml"
        meta.write_text("x = 1\n")
        (tmp_path / "link.toml").symlink_to(meta)
        for target in (meta, tmp_path / "link.toml"):
            with pytest.raises(InputError, match="would overwrite the input"):
                with atomic_output(target, force=True, inputs=[None, meta]) as f:
                    f.write(b"x")  # pragma: no cover
        assert meta.read_text() == "x = 1\n"

    def test_unique_outputs(self, tmp_path):
        """Item 2: a.csv and a.csv.gz would both write a.replay.mcap."""
        from fswlog.errors import InputError
        from fswlog.outputs import check_unique_outputs

        with pytest.raises(InputError, match="a.csv and .*a.csv.gz would both write"):
            check_unique_outputs([("a.csv", "o/a.replay.mcap"), ("a.csv.gz", "o/a.replay.mcap")])
        check_unique_outputs([("a.csv", "o/a.mcap"), ("b.csv", "o/b.mcap")])

    def test_stale_parts_of_dead_processes_are_removed(self, tmp_path):
        """Item 7: a temporary file left by a killed process goes at the next write."""
        import os
        import subprocess
        import sys

        dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout.strip()
        stale = tmp_path / f".fswlog-{dead}-{'0' * 32}.part"
        stale.write_bytes(b"x" * 100)
        os.utime(stale, (1, 1))
        old = tmp_path / f".fswlog-{'a' * 32}.part"  # fswlog 0.1 naming
        old.write_bytes(b"x")
        os.utime(old, (1, 1))
        live = tmp_path / f".fswlog-{os.getppid()}-{'1' * 32}.part"  # a running process
        live.write_bytes(b"x")
        os.utime(live, (1, 1))
        with atomic_output(tmp_path / "o.mcap") as f:
            f.write(b"x")
        assert not stale.exists() and not old.exists() and live.exists()

    def test_sigterm_removes_the_temporary_file(self, tmp_path):
        """Item 7: SIGTERM is handled like Ctrl-C."""
        import signal
        import subprocess
        import sys
        import time

        code = ("import time, sys\n"
                "from fswlog.cli._common import handle_errors\n"
                "from fswlog.outputs import atomic_output\n"
                "@handle_errors\n"
                "def run():\n"
                f"    with atomic_output({str(tmp_path / 'o.bin')!r}) as f:\n"
                "        f.write(b'x' * 1000)\n"
                "        print('ready', flush=True)\n"
                "        time.sleep(60)\n"
                "run()\n")
        p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=Path(__file__).parents[1])
        assert p.stdout is not None and p.stdout.readline().strip() == "ready"
        t0 = time.monotonic()
        p.send_signal(signal.SIGTERM)
        _out, err = p.communicate(timeout=30)
        assert time.monotonic() - t0 < 30
        assert p.returncode == 143 and "error: terminated" in err and "Traceback" not in err
        assert leftovers(tmp_path) == [] and not (tmp_path / "o.bin").exists()

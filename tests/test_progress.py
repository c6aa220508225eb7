"""fswlog.progress: tqdm bars on a terminal (a real pseudo-terminal), nothing otherwise."""

from __future__ import annotations

import fcntl
import io
import os
import struct
import subprocess
import sys
import termios

import pytest

from fswlog import progress
from fswlog.ingest import ingest
from tests.helpers import DATA, REPO

CANONICAL = DATA / "raw" / "canonical.csv"


def on_a_terminal(code: str) -> tuple[str, str]:
    """Run ``python -c code`` with stderr on a pseudo-terminal: (stdout, terminal text)."""
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 100 columns
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=slave, stdin=subprocess.DEVNULL, cwd=REPO)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 1 << 16)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, (out, b"".join(chunks))
    return out.decode(), b"".join(chunks).decode("utf-8", "replace")


@pytest.fixture(scope="module")
def mcap_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("progress") / "exp.mcap"
    ingest(str(CANONICAL), str(out))
    return out


def test_a_command_draws_a_bar_on_a_terminal(mcap_file):
    out, tty = on_a_terminal(
        "from fswlog import progress; progress.DELAY_S = 0\n"
        "from fswlog.cli import main\n"
        f"main(['info', {str(mcap_file)!r}], standalone_mode=False)")
    assert "reading exp.mcap:" in tty and "%|" in tty and "B/s" in tty
    assert "reading" not in out  # stdout stays the command's output
    assert "/weld" in out


def test_the_csv_parse_and_the_files_bar_on_a_terminal():
    out, tty = on_a_terminal(
        "from fswlog import progress; progress.enable(); progress.DELAY_S = 0\n"
        "from fswlog.io import read_table\n"
        f"read_table({str(CANONICAL)!r})\n"
        "bar = progress.FileBar('files')\n"
        "for i in (1, 2, 3): bar(i, 3, f'f{i}.csv')\n")
    assert "parsing canonical.csv" in tty
    assert "files" in tty and "3/3" in tty and "f3.csv" in tty
    assert "[1/3]" not in tty  # a bar, not the log lines


def test_nothing_when_not_a_terminal(mcap_file):
    fswlog = os.path.join(os.path.dirname(sys.executable), "fswlog")  # the entry point
    r = subprocess.run([fswlog, "info", str(mcap_file)], capture_output=True, text=True,
                       cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert "reading" not in r.stderr and "%|" not in r.stderr and "\r" not in r.stderr


def test_off_unless_enabled_and_lines_for_files_off_a_terminal():
    progress.enable(False)
    assert not progress.shown()
    with progress.task("x", 10) as t:
        t.update(5)  # a no-op
    s = io.StringIO()
    bar = progress.FileBar(stream=s)
    bar(1, 1, "only.csv")  # a single file: nothing
    bar(1, 2, "/a/b.csv")
    bar(2, 2, "/a/c.csv")
    assert s.getvalue() == "[1/2] b.csv …\n[2/2] c.csv …\n"

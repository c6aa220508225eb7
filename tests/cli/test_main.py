"""The `fswlog` group: lazy subcommands, a light --help, the fswlog.cli namespace."""

from __future__ import annotations

import subprocess
import sys


def test_help_is_fast_and_light():
    """`fswlog --help` must not import numpy, pandas, numba, rerun or scipy."""
    code = ("import sys; from fswlog.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "heavy = [m for m in ('numpy', 'pandas', 'numba', 'rerun', 'scipy') "
            "if m in sys.modules]\nprint('HEAVY', heavy)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "HEAVY []" in r.stdout, r.stdout + r.stderr
    for name in ("ingest", "replay", "report", "simulate", "export", "info"):
        assert name in r.stdout


def test_cli_is_installed_under_the_fswlog_namespace(tmp_path):
    """cli/ is installed as fswlog.cli; no top-level module named cli exists."""
    code = ("import importlib.util, fswlog.cli, fswlog.schemas, pathlib\n"
            "print(importlib.util.find_spec('cli') is None)\n"
            "print(pathlib.Path(fswlog.cli.__file__).parent.name)\n"
            "print((pathlib.Path(fswlog.schemas.__file__).parent / 'fswlog.proto').is_file())")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=tmp_path)
    assert r.stdout.split() == ["True", "cli", "True"], r.stdout + r.stderr

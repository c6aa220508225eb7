"""fswlog.version: the version string is the installed package's."""

from __future__ import annotations

from importlib.metadata import version

import fswlog
from fswlog.version import __version__


def test_version_is_the_installed_metadata():
    assert __version__ == version("fswlog")


def test_the_package_exports_the_same_version():
    assert fswlog.__version__ == __version__

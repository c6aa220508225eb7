"""fswlog command line (installed as ``fswlog.cli``)."""
from .main import main

__all__ = ["main"]

"""The fswlog version, written into every file fswlog writes (provenance, MCAP library).

A module of its own so that library modules can import it without importing the
package's top level (which imports them lazily for :func:`fswlog.read`).
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]

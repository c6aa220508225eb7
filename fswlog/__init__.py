"""fswlog: friction stir welding logs, a torque-based temperature soft sensor (digital
twin) and an L1 adaptive temperature controller, replayed offline.

The top level stays light (no numpy, pandas, numba or rerun import) so that the command
line starts instantly; heavy modules are imported where they are used.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from .errors import (
    FswlogError,
    FswlogWarning,
    InputError,
    McapError,
    OutputExistsError,
    ParameterError,
    VerificationError,
)
from .version import __version__

if TYPE_CHECKING:
    import pandas as pd


def read(path: str | os.PathLike[str], **kwargs: Any) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a weld log (MCAP written by fswlog, or a raw CSV/Parquet/MAT/MF4 file) into a
    :class:`pandas.DataFrame` on the base clock (zero-order hold), canonical column names,
    replay outputs included when present.

    Keyword arguments are those of :func:`fswlog.dataset.load` (``meta``, ``mapping``,
    ``overrides``, ``drop``).

    Returns
    -------
    (DataFrame, dict)
        The table and the metadata (experiment parameters, provenance, replay record).
    """
    from .dataset import read as _read  # numpy, pyarrow: not at import of fswlog

    return _read(path, **kwargs)


__all__ = [
    "__version__",
    "read",
    "FswlogError",
    "FswlogWarning",
    "InputError",
    "McapError",
    "OutputExistsError",
    "ParameterError",
    "VerificationError",
]

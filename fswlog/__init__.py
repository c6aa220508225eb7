"""fswlog: friction stir welding logs, a torque-based temperature soft sensor (digital
twin) and an L1 adaptive temperature controller, replayed offline.

The top level stays light (no numpy, pandas, numba or rerun import) so that the command
line starts instantly; heavy modules are imported where they are used.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (  # noqa: E402
    FswlogError,
    FswlogWarning,
    InputError,
    McapError,
    OutputExistsError,
    ParameterError,
    VerificationError,
)


def read(path, **kwargs):
    """Read a weld log (MCAP written by fswlog, or a raw CSV/Parquet/MAT/MF4 file) into a
    :class:`pandas.DataFrame` on the base clock (zero-order hold), canonical column names,
    replay outputs included when present.

    Returns
    -------
    (DataFrame, dict)
        The table and the metadata (experiment parameters, provenance, replay record).
    """
    from .dataset import read as _read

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

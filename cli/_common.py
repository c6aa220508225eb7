"""Shared pieces of the command layer: error mapping, warnings, common options.

The command layer parses, calls the library, prints and maps fswlog's own errors to one
line on stderr and an exit code. It holds no algorithm.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable
from typing import Any, TextIO, TypeVar

import click

from fswlog import progress
from fswlog.errors import FswlogError, FswlogWarning
from fswlog.params import calibration_assignments
from fswlog.progress import FileBar

#: Exit codes: 0 ok, 1 bad input or parameters (or the system refused a read or write:
#: disk full, read-only folder), 2 usage error (click), 3 verification failed,
#: 70 internal error (a bug: please report it).
EXIT_INTERNAL = 70

#: A click command function, as the option decorators take and return it.
F = TypeVar("F", bound=Callable[..., Any])


def _show_warning(message: Warning | str, category: type[Warning], filename: str,  # noqa: ARG001
                  lineno: int, file: TextIO | None = None, line: str | None = None) -> None:
    """``warnings.showwarning`` for the command line: one line on stderr."""
    if issubclass(category, FswlogWarning):
        click.echo(f"warning: {message}", err=True)
    else:  # a third-party warning: one line, not a stack
        click.echo(f"warning: {category.__name__}: {message}", err=True)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so every output's temporary file is removed."""


def _on_sigterm(signum: int, frame: object) -> None:  # noqa: ARG001
    raise Terminated


def handle_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Run a command; turn FswlogError into one stderr line and its exit code. SIGTERM
    is handled like Ctrl-C (temporary files removed; exit 143)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        progress.enable()  # bars on long work, drawn on a terminal only
        warnings.showwarning = _show_warning
        warnings.simplefilter("default")
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, _on_sigterm)
        try:
            return func(*args, **kwargs)
        except FswlogError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(err.exit_code)
        except OSError as err:  # the system refused (disk full, read-only folder, ...)
            if os.environ.get("FSWLOG_DEBUG"):
                raise
            name = f"{err.filename}: " if err.filename else ""
            click.echo(f"error: {name}{err.strerror or err}", err=True)
            sys.exit(1)
        except Terminated:
            click.echo("error: terminated", err=True)
            sys.exit(128 + signal.SIGTERM)
        except KeyboardInterrupt:
            click.echo("error: interrupted", err=True)
            sys.exit(130)
        except click.exceptions.Exit:
            raise
        except click.ClickException:
            raise
        except Exception as err:  # noqa: BLE001 - last line of defence, no traceback
            if os.environ.get("FSWLOG_DEBUG"):
                raise
            click.echo(f"error: internal error: {type(err).__name__}: {err} "
                       "(set FSWLOG_DEBUG=1 for a traceback, and please report it)", err=True)
            sys.exit(EXIT_INTERNAL)

    return wrapper


def set_option(func: F) -> F:
    return click.option(
        "--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
        help="Override one parameter of the experiment file, e.g. --set twin.K_i=800 or "
             "--set material.A_mpa=300 (repeatable). A parameter without effect under the "
             "chosen model (material.mu under twin.friction = seed) is warned about.")(func)


def calibration_option(func: F) -> F:
    return click.option(
        "--calibration", type=click.Path(dir_okay=False), metavar="CAL.toml",
        help="Apply a calibration (an experiment-file fragment from `fswlog calibrate`) "
             "before any --set; recorded with the results.")(func)


def with_calibration(calibration: str | None, overrides: tuple[str, ...]) -> tuple[str, ...]:
    """*overrides* preceded by the ``--set`` assignments of the calibration file (a bad
    file raises ParameterError, mapped by :func:`handle_errors`)."""
    if not calibration:
        return tuple(overrides)
    return calibration_assignments(calibration) + tuple(overrides)


def meta_option(func: F) -> F:
    return click.option(
        "--meta", type=click.Path(dir_okay=False), metavar="EXP.toml",
        help="Experiment file with the weld's parameters. Default: the parameters stored "
             "in the MCAP file, or EXP.toml next to a raw log (same stem).")(func)


def map_option(func: F) -> F:
    return click.option(
        "--map", "mapping", type=click.Path(dir_okay=False), metavar="MAP.toml",
        help="Column mapping for a raw log (see docs/mapping.md): [columns] canonical_name = "
             "\"source header\", [units], [csv], [files]. Default: <stem>.map.toml next to "
             "the log, else fswlog.map.toml in its folder.")(func)


def encoding_option(func: F) -> F:
    return click.option(
        "--encoding", metavar="CODEC",
        help="Text encoding of a CSV log, e.g. utf-8, cp1252, utf-16 (default: a byte-order "
             "mark, else UTF-8, else cp1252).")(func)


def add_option(func: F) -> F:
    return click.option(
        "--add", multiple=True, type=click.Path(dir_okay=False), metavar="FILE",
        help="Another file of the same weld (e.g. the thermocouple logger's), merged at its "
             "native times (repeatable).")(func)


def offset_option(func: F) -> F:
    return click.option(
        "--offset", "offsets", multiple=True, metavar="FILE=SECONDS",
        help="Shift an --add file's clock, e.g. --offset TC.csv=+0.42 (repeatable).")(func)


def parse_offsets(values: tuple[str, ...] | list[str]) -> dict[str, float]:
    """``--offset NAME=SECONDS`` values as file name -> offset [s].

    Raises
    ------
    click.BadParameter
        For a value without ``=`` or with a number that is not one.
    """
    out: dict[str, float] = {}
    for v in values:
        name, sep, num = v.rpartition("=")
        try:
            if not sep or not name:
                raise ValueError
            out[os.path.basename(name)] = float(num)
        except ValueError:
            raise click.BadParameter(f"{v!r}: expected FILE=SECONDS, e.g. TC.csv=+0.42",
                                     param_hint="--offset") from None
    return out


def force_option(func: F) -> F:
    return click.option("--force", is_flag=True,
                        help="Overwrite the output file if it exists.")(func)


def echo(text: str = "") -> None:
    click.echo(text)


def note(text: str) -> None:
    """Progress and notes go to stderr so stdout stays machine-readable."""
    click.echo(text, err=True)


def jobs_option(func: F) -> F:
    return click.option(
        "-j", "--jobs", type=click.IntRange(min=0), default=0, show_default=True,
        metavar="N", help="Files processed in parallel (0 = one per core; 1 = serial). "
                          "The results are the same either way.")(func)


def scheduler_option(func: F) -> F:
    return click.option(
        "--scheduler", metavar="ADDRESS", envvar="FSWLOG_SCHEDULER", default=None,
        help="Run the per-file work on the Dask cluster whose scheduler listens at ADDRESS "
             "(e.g. tcp://10.0.0.5:8786; default: $FSWLOG_SCHEDULER) instead of --jobs "
             "local processes. Inputs and outputs must be on storage the workers share. "
             "Needs the dask extra.")(func)


#: The multi-file progress callback of the commands (``--jobs``): a tqdm bar on a
#: terminal, one line per file otherwise.
ProgressBar = FileBar

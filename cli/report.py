"""``fswlog report rmspe | steps | control``: parse, call :mod:`fswlog.report`, print."""

from __future__ import annotations

import shutil
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import click

from ._common import (
    ProgressBar,
    calibration_option,
    echo,
    handle_errors,
    jobs_option,
    map_option,
    note,
    scheduler_option,
    set_option,
    with_calibration,
)

if TYPE_CHECKING:
    from fswlog.report import CampaignReport, FileError, FileReport, OnResult, Skipped


def _window(ctx: click.Context, param: click.Parameter,
            value: str | None) -> tuple[float | None, float | None] | None:
    if value is None:
        return None
    from fswlog.errors import ParameterError
    from fswlog.report import parse_window

    try:
        return parse_window(value)
    except ParameterError as err:
        raise click.BadParameter(err.message) from err


def _formats(ctx: click.Context, param: click.Parameter, value: str) -> tuple[str, ...]:
    from fswlog.errors import ParameterError
    from fswlog.style import parse_formats

    try:
        return parse_formats(value)
    except ParameterError as err:
        raise click.BadParameter(err.message) from err


def _common_options(func: Callable[..., Any]) -> Callable[..., Any]:
    func = click.option(
        "--columns", type=click.Choice(["compact", "all"]), default=None,
        help="Columns: the essential ones and as many more as fit the terminal width "
             "(COLUMNS), or all of them, wrapped into blocks that fit. Default: compact "
             "for the table, all for markdown.")(func)
    func = click.option(
        "--precision", type=click.Choice(["rounded", "full"]), default="rounded",
        show_default=True,
        help="Numbers rounded to what they mean (times to the sample period, "
             "temperatures to 0.1 K, RMSPE to 0.01 %) in every format, or every digit.")(func)
    func = click.option(
        "--plot-format", "plot_formats", default="png", show_default=True,
        callback=_formats, metavar="png,svg,pdf",
        help="Figure formats, comma-separated: PNG at 300 dpi, SVG and PDF as vector "
             "graphics with embedded fonts.")(func)
    func = click.option(
        "--plot", "plot_dir", type=click.Path(file_okay=False), metavar="DIR",
        help="Write a figure per experiment (<id>.png: T, T̂, T̂ − T, n_set and n, phases; "
             "steps: steady windows and settling times; control: evaluation window, "
             "deviation band, saturation) and, for rmspe, campaign.png into DIR (created "
             "if needed; files of the same name are overwritten).")(func)
    func = set_option(func)
    func = map_option(func)
    func = calibration_option(func)
    func = scheduler_option(func)
    func = jobs_option(func)
    func = click.option(
        "--window", callback=_window, metavar="START:END",
        help="Evaluate over START–END seconds instead of the weld phase; either side may "
             "be empty (20: or :80 = to the log's end / from its start).")(func)
    func = click.option(
        "--format", "fmt", type=click.Choice(["table", "csv", "json", "markdown"]),
        default="table", show_default=True,
        help="Output on stdout. The phases found go to stderr, except with json.")(func)
    func = click.argument("paths", nargs=-1, required=True, type=click.Path())(func)
    return func


def _on_result(fmt: str) -> OnResult:
    """Print each file's outcome on stderr as soon as it is known: the window and the
    phases found (not with json: they are in the document), notes, skips, errors."""
    from fswlog import report as lib

    def show(r: FileReport | FileError | Skipped) -> None:
        if isinstance(r, lib.FileReport):
            if fmt != "json":
                note(lib.describe_file(r))
            for text in r.notes:
                note(f"note: {r.id}: {text}")
        elif isinstance(r, lib.Skipped):
            note(f"skipped {r.path}: {r.reason}")
        else:
            click.echo(f"error: {r.message}", err=True)

    return show


def _finish(rep: CampaignReport, fmt: str, plot_dir: str | None, text: dict[str, Any]
            ) -> None:
    from fswlog import report as lib

    if plot_dir:
        for p in lib.write_figures(rep, plot_dir, text["plot_formats"]):
            note(f"wrote {p}")
    echo(lib.format_rows(rep, fmt, precision=text["precision"], columns=text["columns"],
                         width=shutil.get_terminal_size().columns))
    for remark in rep.notes:
        note(f"note: {remark}")
    if rep.errors:
        note(f"{len(rep.errors)} file(s) failed (see the error lines above); "
             f"{len(rep.files)} reported")
        sys.exit(1)


@click.group()
def report() -> None:
    """RMSPE and error statistics of the soft sensor, step responses, control performance.

    PATHS are MCAP files, raw logs (with their experiment TOML beside them) or folders of
    them: a folder yields its *.mcap and the raw logs (.csv, .csv.gz, .parquet, .mat,
    .mf4) without an .mcap of the same stem, sorted by name. A log without replay
    channels is replayed on the fly; with --set, a stored replay is recomputed.
    """


@report.command("rmspe")
@_common_options
@click.option("--kelvin", is_flag=True,
              help="RMSPE relative to T + 273.15 K instead of T in °C (eq. A1, the paper).")
@handle_errors
def rmspe_cmd(paths, fmt, window, jobs, scheduler, mapping, calibration, overrides, plot_dir, kelvin, **text):
    """RMSPE (eq. A1) and the error statistics of T̂ − T per experiment, over the weld
    phase at the thermocouple's native samples, with a campaign summary."""
    from fswlog import report as lib
    from fswlog.parallel import open_workers

    overrides = with_calibration(calibration, overrides)
    with open_workers(jobs, scheduler=scheduler) as workers:
        rep = lib.rmspe(paths, window=window, overrides=overrides, kelvin=kelvin,
                        plot=bool(plot_dir), progress=ProgressBar(),
                        on_result=_on_result(fmt), jobs=workers, mapping=mapping)
    _finish(rep, fmt, plot_dir, text)


@report.command("steps")
@_common_options
@handle_errors
def steps_cmd(paths, fmt, window, jobs, scheduler, mapping, calibration, overrides, plot_dir, **text):
    """Step responses of the step-response welds: per n_set step the steady states of T
    and T̂, the steady-state error, settling times and delays. In a folder,
    closed-loop welds are skipped."""
    from fswlog import report as lib
    from fswlog.parallel import open_workers

    overrides = with_calibration(calibration, overrides)
    with open_workers(jobs, scheduler=scheduler) as workers:
        rep = lib.steps(paths, window=window, overrides=overrides, plot=bool(plot_dir),
                        progress=ProgressBar(), on_result=_on_result(fmt), jobs=workers, mapping=mapping)
    _finish(rep, fmt, plot_dir, text)


@report.command("control")
@_common_options
@click.option("--settle", "settle_s", type=click.FloatRange(min=0.0), default=10.0,
              show_default=True, metavar="SECONDS",
              help="Time after the controller switches on that the deviations leave out.")
@handle_errors
def control_cmd(paths, fmt, window, jobs, scheduler, mapping, calibration, overrides, plot_dir, settle_s, **text):
    """Control performance of the closed-loop welds: T − T_set and T̂ − T_set after
    activation and settling, n_set undershoot, saturation, oscillation, T_corr. Uses the
    logged n_set and T̂ where logged, else the replay's; an open-loop log with a set
    point is a shadow replay ("shadow: not applied"). In a folder, welds without a
    controller are skipped."""
    from fswlog import report as lib
    from fswlog.parallel import open_workers

    overrides = with_calibration(calibration, overrides)
    with open_workers(jobs, scheduler=scheduler) as workers:
        rep = lib.control(paths, window=window, overrides=overrides, settle_s=settle_s,
                          plot=bool(plot_dir), progress=ProgressBar(),
                          on_result=_on_result(fmt), jobs=workers, mapping=mapping)
    _finish(rep, fmt, plot_dir, text)

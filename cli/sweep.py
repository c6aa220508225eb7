"""``fswlog sweep``: parse, call :func:`fswlog.sweep.sweep`, print."""

from __future__ import annotations

import click

from fswlog import sweep as lib
from fswlog.parallel import open_workers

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


@click.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path())
@click.option("--grid", "grid", multiple=True, required=True, metavar="SECTION.KEY=V1,V2,…",
              help="One axis of the grid (repeatable), e.g. --grid twin.K_i=600,1000,1500.")
@calibration_option
@set_option
@map_option
@jobs_option
@scheduler_option
@click.option("--kind", type=click.Choice(list(lib.KINDS)), default="rmspe", show_default=True,
              help="rmspe: the soft sensor's error; control: T − T_set of closed-loop welds "
                   "(controller.* combinations of simulated welds are simulated again with "
                   "the plant).")
@click.option("--format", "fmt", type=click.Choice(list(lib.FORMATS)), default="table",
              show_default=True, help="Output on stdout.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False), metavar="DIR",
              help="Write DIR/sweep.png: the mean score per combination as a line (one "
                   "parameter) or a heat map (two), the best one marked.")
@handle_errors
def sweep(paths, grid, calibration, overrides, mapping, jobs, scheduler, kind, fmt, plot_dir):
    """RMSPE and mean error of every combination of the --grid values over every weld
    (one row per combination and weld, as `report rmspe --set` gives it alone), a
    summary per combination (mean and worst RMSPE, mean error) and the best one."""
    base = with_calibration(calibration, overrides)
    with open_workers(jobs, scheduler=scheduler) as workers:
        result = lib.sweep(list(paths), grid, base=base, jobs=workers, kind=kind,
                           progress=ProgressBar(), mapping=mapping)
    for r in result.rows:
        if r.error:
            click.echo(f"error: {r.error}", err=True)
    echo(lib.format_sweep(result, fmt, kind))
    if plot_dir:
        for path in lib.write_figure(result, plot_dir, kind=kind):
            note(f"wrote {path}")

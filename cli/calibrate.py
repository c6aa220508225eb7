"""``fswlog calibrate correction | spindle``: parse, call :mod:`fswlog.calibrate`, print."""

from __future__ import annotations

import click

from fswlog import calibrate as lib
from fswlog.parallel import open_workers
from fswlog.params import CORRECTION_MODELS

from ._common import (
    calibration_option,
    echo,
    force_option,
    handle_errors,
    jobs_option,
    map_option,
    note,
    scheduler_option,
    set_option,
    with_calibration,
)


@click.group()
def calibrate() -> None:
    """Calibrate the twin to a machine and a process; writes an experiment-file fragment
    (CAL.toml) that --calibration applies in report and sweep."""


@calibrate.command("correction")
@click.argument("welds", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="CAL.toml", help="The calibration fragment to write.")
@click.option("--model", type=click.Choice(list(CORRECTION_MODELS)), default="linear",
              show_default=True, help="Torque-correction submodel ΔM(v, F_z).")
@click.option("--cross-validate", is_flag=True,
              help="Also fit leave-one-out and show each weld's held-out figures.")
@click.option("--format", "fmt", type=click.Choice(["table", "json"]), default="table",
              show_default=True, help="Output on stdout.")
@calibration_option
@set_option
@map_option
@jobs_option
@scheduler_option
@force_option
@handle_errors
def correction(welds, output, model, cross_validate, fmt, calibration, overrides, mapping,
               jobs, scheduler, force):
    """Fit a torque correction ΔM(v, F_z) of the twin on WELDS (thermocouple, weld phase
    only, as `report rmspe`), per alloy where the data allow."""
    base = with_calibration(calibration, overrides)
    with open_workers(jobs, scheduler=scheduler) as workers:
        fit = lib.fit_correction(list(welds), model=model, cross_validate=cross_validate,
                                 overrides=base, jobs=workers, mapping=mapping)
    lib.write_fragment(lib.correction_fragment(fit), output, force=force)
    note(f"wrote {output}")
    for text in fit.notes:
        note(f"note: {text}")
    echo(lib.format_correction(fit, fmt))


@calibrate.command("spindle")
@click.argument("air_runs", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="CAL.toml", help="The calibration fragment to write.")
@map_option
@force_option
@handle_errors
def spindle(air_runs, output, mapping, force):
    """Fit the idle-torque table and the rotating inertia from AIR_RUNS (the spindle
    turning in air through speed steps and ramps, e.g. `fswlog simulate --air-run`)."""
    fit = lib.fit_spindle(list(air_runs), mapping=mapping)
    lib.write_fragment(lib.spindle_fragment(fit, len(air_runs)), output, force=force)
    note(f"wrote {output}")
    echo(lib.format_spindle(fit))

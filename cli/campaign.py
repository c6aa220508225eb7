"""``fswlog campaign``."""

from __future__ import annotations

import shutil
import sys

import click

from ._common import (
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
@click.argument("folder", type=click.Path())
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(file_okay=False),
              metavar="OUT_DIR", help="Folder for the ingested, replayed and report files.")
@calibration_option
@set_option
@map_option
@click.option("--no-view", is_flag=True, help="Skip the Rerun recording.")
@jobs_option
@scheduler_option
@click.option("--force", is_flag=True, help="Overwrite files from an earlier run in OUT_DIR.")
@handle_errors
def campaign(folder, out_dir, calibration, overrides, mapping, no_view, jobs, scheduler, force):
    """Run the whole pipeline over FOLDER (e.g. sample_logs): ingest every raw log with
    its experiment file, replay the twin (and the controller on closed-loop welds), print
    the RMSPE report and write OUT_DIR/rmspe.{json,md,csv} and OUT_DIR/campaign.rrd."""
    from fswlog import campaign as lib
    from fswlog import report

    overrides = with_calibration(calibration, overrides)
    res = lib.run(folder, out_dir, overrides=overrides, force=force, view=not no_view,
                  progress=note, jobs=jobs, scheduler=scheduler, mapping=mapping)
    for e in res.errors:
        click.echo(f"error: {e}", err=True)
    if res.report is not None:
        for r in res.report.errors:
            click.echo(f"error: {r.message}", err=True)
        echo(report.format_rows(res.report, "table", width=shutil.get_terminal_size().columns))
        for text in res.report.notes:
            note(f"note: {text}")
    for p in res.outputs:
        note(f"wrote {p}")
    if not res.ok:
        sys.exit(1)

"""``fswlog export``."""

from __future__ import annotations

import click

from fswlog.export import export_path

from ._common import (
    add_option,
    echo,
    force_option,
    handle_errors,
    map_option,
    offset_option,
    parse_offsets,
)


@click.command()
@click.argument("file", type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="OUT.csv|OUT.parquet", help="Table to write (format from the extension).")
@click.option("--hold/--no-hold", default=True, show_default=True,
              help="Put multi-rate signals (e.g. a 10 Hz thermocouple) on the base clock by "
                   "zero-order hold, or keep their native samples only (empty cells between).")
@map_option
@add_option
@offset_option
@force_option
@handle_errors
def export(file, output, hold, mapping, add, offsets, force):
    """Export every channel of FILE (MCAP, or a raw log) on the base clock to CSV or
    Parquet, with canonical column names and the replay outputs when present.

    Multi-rate signals are put on the base clock by zero-order hold (the value a
    real-time system would have seen); the number of held rows is reported. A raw log
    is read as by ``fswlog ingest`` (--map, --add, --offset).
    """
    n_rows, held = export_path(file, output, force=force, hold=hold, mapping=mapping,
                               add=add, offsets_s=parse_offsets(offsets))
    echo(f"wrote {output}: {n_rows} rows")
    for name, n in held.items():
        echo(f"  {name}: {n} rows held (zero-order hold)")

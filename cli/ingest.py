"""``fswlog ingest``."""

from __future__ import annotations

import click

from fswlog.ingest import ingest as run

from ._common import (
    add_option,
    echo,
    encoding_option,
    force_option,
    handle_errors,
    map_option,
    offset_option,
    parse_offsets,
    set_option,
)


@click.command()
@click.argument("raw", type=click.Path(dir_okay=True))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="OUT.mcap", help="MCAP file to write.")
@click.option("--meta", type=click.Path(dir_okay=False), metavar="EXP.toml",
              help="Experiment file. Default: <stem>.toml next to RAW, else the defaults.")
@map_option
@click.option("--delimiter", help="CSV delimiter (default: detected among , ; TAB |).")
@click.option("--decimal", type=click.Choice([".", ","]),
              help="CSV decimal mark (default: detected).")
@encoding_option
@add_option
@offset_option
@click.option("--attach-source", is_flag=True, help="Store the raw file as an MCAP attachment.")
@set_option
@force_option
@handle_errors
def ingest(raw, output, meta, mapping, delimiter, decimal, encoding, add, offsets,
           attach_source, overrides, force):
    """Convert a raw weld log RAW (CSV, Parquet, MAT, MF4, TDMS) into MCAP.

    Headers that are canonical names (spindle_torque_nm, spindle_speed_rpm, axial_force_n,
    ...) need no mapping; units in headers ("Kraft [kN]", "T [°C]") are converted. Signals
    with empty cells (e.g. a 10 Hz thermocouple) keep their native samples. Columns that
    map to nothing are kept in /weld/extra. Parameters and provenance are stored as
    metadata. Files of other sensors of the same weld (--add) are merged at their native
    times. The same input gives byte-identical output.
    """
    res = run(raw, output, meta=meta, mapping=mapping, delimiter=delimiter, decimal=decimal,
              encoding=encoding, add=add, offsets_s=parse_offsets(offsets),
              overrides=overrides, attach_source=attach_source, force=force)
    for line in res.summary_lines():
        echo(line)

"""``fswlog ingest``."""

from __future__ import annotations

import click

from fswlog.ingest import ingest as run

from ._common import echo, force_option, handle_errors, set_option


@click.command()
@click.argument("raw", type=click.Path(dir_okay=True))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="OUT.mcap", help="MCAP file to write.")
@click.option("--meta", type=click.Path(dir_okay=False), metavar="EXP.toml",
              help="Experiment file. Default: <stem>.toml next to RAW, else the defaults.")
@click.option("--map", "mapping", type=click.Path(dir_okay=False), metavar="MAP.toml",
              help="Column mapping: [columns] canonical_name = \"source header\", optional "
                   "[units] canonical_name = \"kN\".")
@click.option("--delimiter", help="CSV delimiter (default: detected among , ; TAB |).")
@click.option("--decimal", type=click.Choice([".", ","]),
              help="CSV decimal mark (default: detected).")
@click.option("--attach-source", is_flag=True, help="Store the raw file as an MCAP attachment.")
@set_option
@force_option
@handle_errors
def ingest(raw, output, meta, mapping, delimiter, decimal, attach_source, overrides, force):
    """Convert a raw weld log RAW (CSV, Parquet, MAT, MF4) into MCAP.

    Headers that are canonical names (spindle_torque_nm, spindle_speed_rpm, axial_force_n,
    ...) need no mapping; units in headers ("Kraft [kN]", "T [°C]") are converted. Signals
    with empty cells (e.g. a 10 Hz thermocouple) keep their native samples. Columns that
    map to nothing are kept in /weld/extra. Parameters and provenance are stored as
    metadata. The same input gives byte-identical output.
    """
    res = run(raw, output, meta=meta, mapping=mapping, delimiter=delimiter, decimal=decimal,
              overrides=overrides, attach_source=attach_source, force=force)
    for line in res.summary_lines():
        echo(line)
